"""A sweep of the position task's gains on every core, plotted with matplotlib if installed.

    python examples/python/sweep_gains.py [--duration 12] [--png sweep_gains.png]

Runs scenes/case2_engine_msr.toml once per (K_P, K_D) pair of a 3 × 3 grid (critically
damped and not), prints the tool error and the peak torque of each run, and plots the tool
error against K_P, one line per K_D.
"""

import argparse
import time
from pathlib import Path

import nullspace

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "scenes" / "case2_engine_msr.toml"


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=12.0)
    p.add_argument("--jobs", type=int, default=None)
    p.add_argument("--png", default="sweep_gains.png")
    args = p.parse_args()

    kps, kds = [50.0, 100.0, 200.0], [10.0, 20.0, 30.0]
    wall = time.perf_counter()
    rows = nullspace.sweep(
        str(SCENE),
        vary={"tasks.0.kp": kps, "tasks.0.kd": kds},
        duration=args.duration,
        jobs=args.jobs,
    )
    wall = time.perf_counter() - wall
    print(f"{'kp':>6} {'kd':>6} {'tool_err_max (m)':>18} {'tau_max (N·m)':>14}  error")
    for r in rows:
        print(f"{r['tasks.0.kp']:>6} {r['tasks.0.kd']:>6} {r['tool_err_max']:>18.3e}"
              f" {r['tau_max']:>14.2f}  {r['error'] or ''}")
    print(f"{len(rows)} runs of {args.duration} s in {wall:.1f} s wall")

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no figure")
        return
    fig, ax = plt.subplots(figsize=(6, 4))
    for kd in kds:
        sel = [r for r in rows if r["tasks.0.kd"] == kd]
        ax.plot([r["tasks.0.kp"] for r in sel], [r["tool_err_max"] for r in sel], "o-",
                label=f"K_D = {kd:g}")
    ax.set_xlabel("K_P of the position task")
    ax.set_ylabel("tool position error max (m)")
    ax.set_yscale("log")
    ax.set_title("case2_engine_msr: sweep of the position gains")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.png, dpi=120)
    print(f"figure: {args.png}")


if __name__ == "__main__":
    main()
