"""Ctrl-C stops a long run cleanly: `KeyboardInterrupt` is raised within a bounded time and
what was recorded is written (the CSV's rows up to the stop, the recording). The run is a
subprocess that gets a real SIGINT once it has started."""

import json
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import nullspace
from conftest import CASE2, ROOT

# A run far longer than the test (one simulated hour, about two minutes of wall time):
# only the interruption ends it.
LONG = 3600.0
# From SIGINT to the process's exit: a hang detector, not a speed check (Python checks for
# signals every 50 ms; the run stops at its next step, then writes the CSV and the
# recording: 0.1–0.5 s measured with eight busy processes on the 2 cores).
BOUND = 120.0

RUN = textwrap.dedent(
    """
    import sys, nullspace
    scene = nullspace.Scene.load(sys.argv[1])
    print("loaded", flush=True)
    try:
        scene.run(csv=sys.argv[2], save=sys.argv[3], duration=float(sys.argv[4]))
    except KeyboardInterrupt:
        print("KeyboardInterrupt", flush=True)
        sys.exit(130)
    print("finished", flush=True)
    """
)

SWEEP = textwrap.dedent(
    """
    import sys, nullspace
    print("loaded", flush=True)
    try:
        nullspace.sweep(sys.argv[1], vary={"tasks.0.kp": [50, 100, 150, 200]}, jobs=2,
                        duration=float(sys.argv[2]))
    except KeyboardInterrupt:
        print("KeyboardInterrupt", flush=True)
        sys.exit(130)
    print("finished", flush=True)
    """
)


def interrupt(args, started, timeout=120.0):
    """Starts `python -c args`, waits until `started()` (the run is under way), sends SIGINT;
    returns (exit status, stdout, stderr, seconds from SIGINT to exit)."""
    # SIGINT at its default in the child, as under a terminal: a shell without job control
    # starts background jobs with SIGINT ignored, the child inherits that, and Python then
    # installs no KeyboardInterrupt handler (a CI launched with `… &` did; the run finished).
    p = subprocess.Popen([sys.executable, "-c", *args], cwd=ROOT, text=True,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        assert p.stdout.readline().strip() == "loaded"
        deadline = time.monotonic() + timeout
        while not started():
            assert p.poll() is None, p.communicate()
            assert time.monotonic() < deadline, "the run did not start"
            time.sleep(0.05)
        sent = time.monotonic()
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=BOUND)
        return p.returncode, out, err, time.monotonic() - sent
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate()


def test_ctrl_c_stops_a_run_and_writes_the_csv_and_the_recording(tmp_path):
    csv, rrd = tmp_path / "long.csv", tmp_path / "long.rrd"
    # Started: the CSV has rows past its first buffer (8 KiB).
    code, out, err, took = interrupt(
        [RUN, str(CASE2), str(csv), str(rrd), str(LONG)],
        lambda: csv.exists() and csv.stat().st_size > 64 * 1024,
    )
    assert code == 130 and out.splitlines()[-1] == "KeyboardInterrupt", (code, out, err)
    assert took < BOUND

    # The CSV: the header, then every row up to the stop, each complete, one per step.
    scene = nullspace.Scene.load(str(CASE2))
    lines = csv.read_text().splitlines()
    assert lines[0].split(",") == scene.columns
    table = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
    assert table.shape[1] == len(scene.columns)
    rows = table.shape[0]
    assert 64 * 1024 // len(lines[1]) <= rows < LONG / scene.dt
    assert np.allclose(np.diff(table[:, 0]), scene.dt)
    # … and they are the rows of a run of that length, byte for byte.
    whole = tmp_path / "whole.csv"
    scene.run(csv=str(whole), duration=rows * scene.dt)
    assert csv.read_bytes() == whole.read_bytes()

    # The recording: a Rerun file (its magic), with the run's steps when Rerun's reader is
    # installed (tests/read_rrd.py, as .ci/run installs it).
    data = rrd.read_bytes()
    assert data[:4] in (b"RRF2", b"RRF1", b"RRIS") and len(data) > 64 * 1024, data[:16]
    try:
        import rerun  # noqa: F401
    except ImportError:
        return
    summary = subprocess.run([sys.executable, str(ROOT / "tests" / "read_rrd.py"), str(rrd)],
                             check=True, capture_output=True, text=True).stdout
    t_max = max(e["t_max"] or 0.0 for e in json.loads(summary)["entities"].values())
    assert t_max == pytest.approx(table[-1, 0], abs=2 * scene.dt)


def test_ctrl_c_stops_a_sweep():
    # A sweep writes nothing while it runs: started = two seconds after it printed `loaded`.
    t0 = time.monotonic()
    code, out, err, took = interrupt([SWEEP, str(CASE2), str(LONG)],
                                     lambda: time.monotonic() - t0 > 2.0)
    assert code == 130 and out.splitlines()[-1] == "KeyboardInterrupt", (code, out, err)
    assert took < BOUND
