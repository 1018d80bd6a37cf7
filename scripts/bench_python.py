"""The cost of calling nullspace from Python (docs/python.md § Speed).

    python scripts/bench_python.py [--repeat 7] [--only step|sim|run]

Times, on this machine, --repeat times each (median, and the spread min–max):
- Controller.step(q, qd) from Python against the same step in a Rust loop (Controller._step_loop:
  the same build, no call, no conversion): the difference is what Python adds;
- Simulation.step(tau) from Python against the same engine step in a Rust loop;
- Scene.run against the CLI's `scene run`, like for like: the same scene, no recording, no
  CSV, at two durations (SHORT and LONG simulated seconds), the two sides interleaved. Two
  figures of each side's real-time factor:
  * "difference": (LONG − SHORT) / (wall(LONG) − wall(SHORT)), the wall time of the whole
    call (Python: `scene.run(...)`; CLI: the process), so that what both do once (process
    start, loading and checking the scene, Python's thread and return) cancels and only
    the cost per simulated second is left;
  * "own clock": the run's own real-time factor of its LONG run (the summary's
    `real_time_factor`: simulated time over the runner's wall time, from the runner's start
    to its end), Python's `run.summary`, the CLI's printed `real-time factor` line.
  The ratio Python / CLI is taken per repeat (its median and spread are given).
"""

import argparse
import os
import re
import statistics
import subprocess
import time
from pathlib import Path

import numpy as np

import nullspace

ROOT = Path(__file__).resolve().parents[1]
LWR = ROOT / "robots" / "lwr4.urdf"
CASE2 = ROOT / "scenes" / "case2_engine_msr.toml"
Q = np.array([1.17, 0.1, 0.4, -1.57, 0.0, 1.57, 2.09])
CONFIG = {
    "controller": {"kind": "priority", "inverse": "pseudo"},
    "tasks": [
        {"kind": "position", "frame": "tool", "kp": 100.0, "kd": 20.0},
        {"kind": "null_space_impedance", "variant": "eq32", "md": {"diagonal": 3.0},
         "bd": 8.0, "kd": 4.0},
    ],
}


def stats(values):
    """(median, min, max) of `values`."""
    return statistics.median(values), min(values), max(values)


def spread(values, scale=1.0, fmt="{:.2f}"):
    """`median (min–max)` of `values` × `scale`."""
    m, lo, hi = (v * scale for v in stats(values))
    return f"{fmt.format(m)} ({fmt.format(lo)}–{fmt.format(hi)})"


def controller_step(repeat, n=20000):
    model = nullspace.RobotModel.from_urdf(str(LWR), "tool")
    c = nullspace.Controller(model, CONFIG)
    c.set_reference(0, position=[0.0, -0.39, 0.61])
    c.set_reference(1, joints=Q)
    qd, tau_msr = np.full(7, 0.1), np.zeros(7)

    def python():
        step = c.step
        t = time.perf_counter()
        for _ in range(n):
            step(Q, qd, tau_msr)
        return (time.perf_counter() - t) / n

    python()
    pairs = [(python(), c._step_loop(Q, qd, n)) for _ in range(repeat)]
    return [p for p, _ in pairs], [r for _, r in pairs]


def sim_step(repeat, n=3000):
    scene = nullspace.Scene.load(str(CASE2))
    tau = scene.model.gravity(scene.q0)

    def python():
        sim = scene.simulation(duration=n * scene.dt)
        t = time.perf_counter()
        for _ in range(n):
            sim.step(tau)
        return (time.perf_counter() - t) / n

    def rust():
        sim = scene.simulation(duration=n * scene.dt)
        return sim._step_loop(tau, n)

    pairs = [(python(), rust()) for _ in range(repeat)]
    return [p for p, _ in pairs], [r for _, r in pairs]


SHORT, LONG = 2.0, 12.0


def scene_run(repeat):
    """Per repeat: (Python's, the CLI's) real-time factor by difference and by own clock."""
    scene = nullspace.Scene.load(str(CASE2))
    target = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
    cli = os.environ.get("NULLSPACE_SCENE_BIN", str(Path(target) / "release" / "scene"))

    def python(duration):
        t = time.perf_counter()
        run = scene.run(duration=duration)
        return time.perf_counter() - t, run.summary["real_time_factor"]

    def command(duration):
        t = time.perf_counter()
        out = subprocess.run([cli, "run", str(CASE2), "--no-record", "--duration", str(duration)],
                             check=True, capture_output=True, text=True).stdout
        wall = time.perf_counter() - t
        factor = re.search(r"^real-time factor\s+([0-9.]+)×", out, re.M)
        return wall, float(factor.group(1))

    python(SHORT), command(SHORT)  # warm the caches
    rows = []
    for _ in range(repeat):
        (p_short, _), (c_short, _) = python(SHORT), command(SHORT)
        (p_long, p_own), (c_long, c_own) = python(LONG), command(LONG)
        p_diff = (LONG - SHORT) / (p_long - p_short)
        c_diff = (LONG - SHORT) / (c_long - c_short)
        rows.append((p_diff, c_diff, p_own, c_own))
    return rows


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=7)
    p.add_argument("--only", choices=["step", "sim", "run"])
    args = p.parse_args()
    us = dict(scale=1e6)
    if args.only in (None, "step"):
        py, rs = controller_step(args.repeat)
        print(f"Controller.step: Python {spread(py, **us)} µs, Rust loop {spread(rs, **us)} µs, "
              f"Python adds {spread([a - b for a, b in zip(py, rs)], **us)} µs")
    if args.only in (None, "sim"):
        py, rs = sim_step(args.repeat)
        print(f"Simulation.step: Python {spread(py, **us)} µs, Rust loop {spread(rs, **us)} µs, "
              f"Python adds {spread([a - b for a, b in zip(py, rs)], **us)} µs")
    if args.only in (None, "run"):
        rows = scene_run(args.repeat)
        f3 = dict(fmt="{:.3f}")
        for name, i in [("difference", 0), ("own clock", 2)]:
            py, cli = [r[i] for r in rows], [r[i + 1] for r in rows]
            ratio = [a / b for a, b in zip(py, cli)]
            print(f"Scene.run ({name}, {SHORT:g} s and {LONG:g} s of case2_engine_msr, "
                  f"--repeat {args.repeat}): Python {spread(py)}× real time, "
                  f"CLI {spread(cli)}×, Python / CLI {spread(ratio, **f3)}")


if __name__ == "__main__":
    main()
