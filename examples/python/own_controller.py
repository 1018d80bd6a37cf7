"""Your own controller and ours in the same scene, one recording, both summaries side by side.

Case II (scenes/case2_engine_msr.toml): the tool moves along a line for 10 s, then a Rapier
forearm presses on the arm's link 4 (10–18.5 s). Ours is the scene's controller (position
task + null-space impedance with τ_msr, Eq. 32); yours is a resolved-acceleration Cartesian
PD in Python (a joint PD towards q0 in the null space, τ = M q̈ + C q̇ + g, no τ_msr), written
with nullspace.RobotModel's dynamics, stepping scene.simulation().

    python examples/python/own_controller.py [--duration 20] [--save recordings/own_controller.rrd]

Then `rerun recordings/own_controller.rrd` shows both runs side by side ("ours", "python").
"""

import argparse
import time
from pathlib import Path

import numpy as np

import nullspace

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "scenes" / "case2_engine_msr.toml"
# The scene's line (Eq. 54) and its quintic time law over 10 s.
START, END, T_LINE = np.array([0.0, -0.39, 0.61]), np.array([0.085, -0.085, 0.597]), 10.0


def line(t):
    """x_d, ẋ_d of the scene's line at t."""
    s = min(max(t / T_LINE, 0.0), 1.0)
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    rate = (30 * s**2 - 60 * s**3 + 30 * s**4) / T_LINE if t < T_LINE else 0.0
    return START + (END - START) * shape, (END - START) * rate


class CartesianPD:
    """Resolved acceleration: q̈ = J⁺(ẍ_d + K_d(ẋ_d − ẋ) + K_p(x_d − x) − J̇q̇) + N(K_q(q0 − q) − D_q q̇),
    τ = M q̈ + C q̇ + g, without τ_ext information (no sensor)."""

    def __init__(self, model, q0, kp=100.0, kd=20.0, kq=16.0, dq=8.0):
        self.model, self.q0 = model, np.asarray(q0)
        self.kp, self.kd, self.kq, self.dq = kp, kd, kq, dq

    def __call__(self, t, q, qd):
        m = self.model
        x = m.frame_pose(q, "tool")[:3, 3]
        j = m.frame_jacobian(q, "tool")[:3]
        jdqd = m.frame_bias_acceleration(q, qd, "tool")[:3]
        x_d, v_d = line(t)
        j_pinv = np.linalg.pinv(j)
        xdd = self.kp * (x_d - x) + self.kd * (v_d - j @ qd) - jdqd
        null = np.eye(m.nv) - j_pinv @ j
        qdd = j_pinv @ xdd + null @ (self.kq * (self.q0 - q) - self.dq * qd)
        return m.crba(q) @ qdd + m.nonlinear_effects(q, qd)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=20.0)
    p.add_argument("--save", default=str(ROOT / "recordings" / "own_controller.rrd"))
    args = p.parse_args()

    scene = nullspace.Scene.load(str(SCENE))
    recording = nullspace.Recording(args.save, app="nullspace/own_controller")

    wall = time.perf_counter()
    ours = scene.run(duration=args.duration, recording=recording, prefix="ours")
    ours_wall = time.perf_counter() - wall

    controller = CartesianPD(scene.model, scene.q0)
    sim = scene.simulation(duration=args.duration, recording=recording, prefix="python")
    wall = time.perf_counter()
    while not sim.done:
        s = sim.state()
        sim.step(controller(s["t"], s["q"], s["qd"]))
    mine = sim.finish()
    mine_wall = time.perf_counter() - wall
    recording.close()

    print(nullspace.summary_table_of([ours, mine]))
    print(f"wall time: ours {ours_wall:.2f} s (scene.run), python {mine_wall:.2f} s (sim.step loop)")
    for name in ["tool_err_max", "contact_peak", "tau_ext_peak", "tau_max"]:
        print(f"{name:>14}: ours {ours.summary[name]:.4g}, python {mine.summary[name]:.4g}")
    print(f"recording: rerun {args.save}")


if __name__ == "__main__":
    main()
