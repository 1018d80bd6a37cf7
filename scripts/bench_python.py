"""The cost of calling nullspace from Python (docs/python.md § Speed).

    python scripts/bench_python.py [--repeat 5]

Times, on this machine, each best of --repeat:
- Controller.step(q, qd) from Python against the same step in a Rust loop (Controller._step_loop:
  the same build, no call, no conversion): the difference is what Python adds;
- Simulation.step(tau) from Python against the same engine step in a Rust loop;
- Scene.run against the CLI's `scene run --no-record` (real-time factor of each).
"""

import argparse
import os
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


def best(f, repeat):
    return min(f() for _ in range(repeat))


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
    return best(python, repeat), best(lambda: c._step_loop(Q, qd, n), repeat)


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

    return best(python, repeat), best(rust, repeat)


def scene_run(repeat, duration=10.0):
    scene = nullspace.Scene.load(str(CASE2))
    target = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
    cli = os.environ.get("NULLSPACE_SCENE_BIN", str(Path(target) / "release" / "scene"))

    def python():
        t = time.perf_counter()
        scene.run(duration=duration)
        return time.perf_counter() - t

    def command():
        t = time.perf_counter()
        subprocess.run([cli, "run", str(CASE2), "--no-record", "--duration", str(duration)],
                       check=True, capture_output=True)
        return time.perf_counter() - t

    return duration / best(python, repeat), duration / best(command, repeat)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=5)
    args = p.parse_args()
    py, rs = controller_step(args.repeat)
    print(f"Controller.step: Python {py * 1e6:.2f} µs, Rust loop {rs * 1e6:.2f} µs, "
          f"Python adds {(py - rs) * 1e6:.2f} µs")
    py, rs = sim_step(args.repeat)
    print(f"Simulation.step: Python {py * 1e6:.2f} µs, Rust loop {rs * 1e6:.2f} µs, "
          f"Python adds {(py - rs) * 1e6:.2f} µs")
    py, cli = scene_run(args.repeat)
    print(f"Scene.run: {py:.2f}× real time; scene run --no-record: {cli:.2f}× "
          f"(Python / CLI = {py / cli:.3f})")


if __name__ == "__main__":
    main()
