"""Scene.load / run from Python is `scene run`: the same CSV byte for byte, the trace's
columns, the summary's figure names."""

import subprocess

import numpy as np
import pytest

import nullspace
from conftest import CASE2, ROOT

SCENES = ["case2_engine_msr", "case1_dls", "avoid_forearm", "handover"]


@pytest.mark.parametrize("name", SCENES)
def test_csv_is_the_cli_csv_byte_for_byte(scene_bin, tmp_path, name):
    path = ROOT / "scenes" / f"{name}.toml"
    cli, ours = tmp_path / "cli.csv", tmp_path / "python.csv"
    subprocess.run(
        [scene_bin, "run", str(path), "--no-record", "--csv", str(cli), "--duration", "1.5"],
        cwd=ROOT, check=True, capture_output=True,
    )
    run = nullspace.Scene.load(str(path)).run(csv=str(ours), duration=1.5)
    assert ours.read_bytes() == cli.read_bytes()
    # The trace holds the CSV's columns, in order, with its values.
    header = cli.read_text().splitlines()[0].split(",")
    assert list(run.trace) == header
    table = np.loadtxt(cli, delimiter=",", skiprows=1)
    for i, column in enumerate(header):
        assert np.array_equal(run.trace[column], table[:, i]) or np.allclose(
            run.trace[column], table[:, i], rtol=1e-15, atol=0, equal_nan=True
        ), column


def test_overrides_and_summary(tmp_path):
    scene = nullspace.Scene.load(str(CASE2), set={"tasks.0.kp": 50, "controller.inverse": "pseudo"})
    assert scene.overrides == ["tasks.0.kp=50", "controller.inverse=pseudo"]
    assert scene.name == "case2_engine_msr" and scene.dt == 0.001
    run = scene.run(duration=0.2)
    s = run.summary
    for name in ["sim_time", "task1_err_max", "task2_err_rms", "tool_err_max", "tau_max",
                 "contact_time", "wall_time", "real_time_factor"]:
        assert name in s, name
    assert s["sim_time"] == pytest.approx(0.199)  # t of the last row
    assert len(run.trace["t"]) == 200
    assert run.stopped is None
    assert "tool position error max" in run.summary_table
    assert isinstance(run.events, list)


def test_to_pandas():
    pd = pytest.importorskip("pandas")
    run = nullspace.Scene.load(str(CASE2)).run(duration=0.05)
    df = run.to_pandas()
    assert isinstance(df, pd.DataFrame) and list(df.columns) == list(run.trace)


def test_recording_is_written(tmp_path):
    rrd = tmp_path / "run.rrd"
    nullspace.Scene.load(str(CASE2)).run(save=str(rrd), duration=0.1)
    assert rrd.stat().st_size > 0


def test_sweep_rows():
    rows = nullspace.sweep(str(CASE2), vary={"tasks.0.kp": [50, 100]}, duration=0.1, jobs=2)
    assert [r["run"] for r in rows] == [0, 1]
    assert [r["tasks.0.kp"] for r in rows] == [50, 100]
    assert all(r["error"] is None for r in rows)
    assert rows[0]["tool_err_max"] != rows[1]["tool_err_max"]


def test_compare_one_recording(tmp_path):
    rrd = tmp_path / "cmp.rrd"
    other = ROOT / "scenes" / "case2_engine_nomsr.toml"
    runs = nullspace.compare([str(CASE2), str(other)], save=str(rrd), duration=0.1)
    assert [r.name for r in runs] == ["case2_engine_msr", "case2_engine_nomsr"]
    assert [r.label for r in runs] == [r.name for r in runs]
    assert rrd.stat().st_size > 0
    assert "case2_engine_nomsr" in nullspace.summary_table_of(runs)


def test_run_labels_title_the_summary_columns(tmp_path):
    # As `scene compare` titles its columns: by the run's name in the recording (its prefix,
    # else the scene's name); settable.
    scene = nullspace.Scene.load(str(CASE2))
    rec = nullspace.Recording(str(tmp_path / "two.rrd"))
    ours = scene.run(duration=0.05, recording=rec, prefix="ours")
    sim = scene.simulation(duration=0.05, recording=rec, prefix="python")
    while not sim.done:
        sim.step()
    mine = sim.finish()
    rec.close()
    assert (ours.label, mine.label) == ("ours", "python")
    assert scene.run(duration=0.05).label == "case2_engine_msr"
    header = nullspace.summary_table_of([ours, mine]).splitlines()[0].split()
    assert header == ["ours", "python"]
    mine.label = "python PD"
    assert "python PD" in nullspace.summary_table_of([ours, mine]).splitlines()[0]
    assert mine.summary_table.splitlines()[0].strip() == "python PD"
    assert mine.name == "case2_engine_msr"


def test_trace_columns_are_made_once_and_read_only():
    run = nullspace.Scene.load(str(CASE2)).run(duration=0.05)
    t = run.trace["t"]
    assert run.trace["t"] is t and len(t) == 50
    with pytest.raises(ValueError):
        t[0] = 1.0
    d = run.trace
    d.pop("t")
    assert "t" in run.trace  # each access, a new dict of the same arrays
