"""Your own controller in our engine: a Python PD (computed torque) stepping scene.simulation() holds the
Case II pose while the Rapier forearm presses on the arm."""

import numpy as np

import nullspace
from conftest import CASE2


def pressed_pose():
    """Where our controller holds the arm when the forearm comes (t = 10 s)."""
    run = nullspace.Scene.load(str(CASE2)).run(duration=10.0)
    return np.array([run.trace[f"q{i}"][-1] for i in range(1, 8)])


def test_python_pd_holds_the_pose_while_the_forearm_presses(tmp_path):
    q_d = pressed_pose()
    scene = nullspace.Scene.load(str(CASE2), set={"robot.q0": q_d.tolist()})
    model = scene.model
    kp, kd = 400.0, 40.0
    sim = scene.simulation(save=str(tmp_path / "pd.rrd"), duration=19.0)
    contacts, worst = 0, 0.0
    while not sim.done:
        s = sim.state()
        q, qd = s["q"], s["qd"]
        worst = max(worst, float(np.max(np.abs(q - q_d))))
        contacts += bool(s["contacts"])
        # Computed torque: the joint PD through M(q) (a plain PD of these gains would be
        # unstable at 1 kHz on the light wrist), plus C q̇ + g.
        qdd = kp * (q_d - q) - kd * qd
        sim.step(model.crba(q) @ qdd + model.nonlinear_effects(q, qd))
    run = sim.finish()
    assert run.stopped is None
    assert len(run.trace["t"]) == 19000
    # The forearm pressed for seconds, with tens of newtons …
    assert run.summary["contact_time"] > 3.0, run.summary
    assert run.summary["contact_peak"] > 5.0, run.summary
    assert contacts > 3000
    # … and the pose held: every joint within 0.05 rad, tau_ext seen by the sensor.
    assert worst < 0.05, worst
    assert run.summary["tau_ext_peak"] > 1.0
    assert (tmp_path / "pd.rrd").stat().st_size > 0


def test_state_and_step_with_our_controller():
    scene = nullspace.Scene.load(str(CASE2))
    sim = scene.simulation(duration=0.01)
    s = sim.state()
    assert s["t"] == 0.0 and np.allclose(s["q"], scene.q0)
    assert set(s) == {"t", "q", "qd", "tau_ext", "tau_msr", "contacts"}
    steps = 0
    while not sim.done:
        sim.step()  # ours
        steps += 1
    assert steps == 10 and sim.t == 0.01
    ours = sim.finish()
    cli = scene.run(duration=0.01)
    for column in cli.trace:
        if column not in ("wall_time",):
            assert np.array_equal(ours.trace[column], cli.trace[column], equal_nan=True), column


def test_one_recording_for_two_controllers(tmp_path):
    scene = nullspace.Scene.load(str(CASE2))
    rec = nullspace.Recording(str(tmp_path / "both.rrd"))
    scene.run(duration=0.05, recording=rec, prefix="ours")
    sim = scene.simulation(duration=0.05, recording=rec, prefix="python")
    model = scene.model
    while not sim.done:
        sim.step(model.gravity(sim.q))
    sim.finish()
    rec.close()
    assert (tmp_path / "both.rrd").stat().st_size > 0
