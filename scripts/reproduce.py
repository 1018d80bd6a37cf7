#!/usr/bin/env python3
"""Runs the paper's simulation study (Section 7) and prints the numbers of
docs/reproduction.md and docs/contact.md.

    cargo build --release --bin scene
    python3 scripts/reproduce.py                 # runs every scene, writes out/reproduction/
    python3 scripts/reproduce.py --no-run        # only re-reads the CSVs already there
    python3 scripts/reproduce.py --check         # and compares the docs' tables with them

`--check` finds every table row of docs/*.md whose first cell is the label of a row printed
here (and has as many cells) and compares their numbers, each to the digits the document
prints; it lists the rows that differ and exits with 1 if any does (0 rows found is an
error too).

Each scene is run with `scene run SCENE --no-record --csv OUT/NAME.csv --plot OUT/NAME/`,
the overlays with `scene compare A B ... --no-record --plot OUT/compare_*/`, the observer
gains with `scene sweep case2_*_observer.toml --vary tau_msr.observer_gain=... --csv`
(OUT/observer_*/runs/run_NNNN.csv, OUT/observer_*/summary.csv); the measures
are computed from the CSVs (the columns of the CSV interface). Python's
standard library only.
"""

import argparse
import contextlib
import csv
import glob
import io
import math
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASE1 = ["case1_dls", "case1_damped", "case1_posture"]
CASE2 = [
    "case2_ideal_msr",
    "case2_ideal_observer",
    "case2_ideal_nomsr",
    "case2_engine_msr",
    "case2_engine_observer",
    "case2_engine_nomsr",
]
# The soft-tissue twins of the engine scenes (docs/contact.md § Soft-tissue contact), and the
# same with friction μ = 0.5 on the soft forearm (`--set obstacles.0.friction=0.5`, the rigid
# contact's `engine.obstacle_friction`), as NAME_mu05.
SOFT = ["case2_engine_msr_soft", "case2_engine_observer_soft", "case2_engine_nomsr_soft"]
# Columns of docs/contact.md's soft table, in its order.
SOFT_TABLE = [
    "case2_engine_msr", "case2_engine_msr_soft", "case2_engine_msr_soft_mu05", "case2_ideal_msr",
    "case2_engine_observer", "case2_engine_observer_soft", "case2_engine_observer_soft_mu05",
    "case2_engine_nomsr", "case2_engine_nomsr_soft", "case2_engine_nomsr_soft_mu05",
]
# `scene compare` runs whose overlays docs/reproduction.md and docs/contact.md show.
COMPARE = {
    "compare_case1": ["case1_dls", "case1_damped", "case1_posture"],
    "compare_contact_models": ["case2_ideal_msr", "case2_engine_msr", "case2_ideal_nomsr", "case2_engine_nomsr"],
    "compare_tau_msr_ideal": ["case2_ideal_msr", "case2_ideal_observer", "case2_ideal_nomsr"],
    "compare_tau_msr_engine": ["case2_engine_msr", "case2_engine_observer", "case2_engine_nomsr"],
    "compare_soft_case2": ["case2_engine_msr", "case2_engine_msr_soft", "case2_ideal_msr"],
}
EPSILON = 0.01  # ε of Eq. (31) in the Case I scenes
N = 7


def load(path):
    with open(path, newline="") as f:
        rows = csv.reader(f)
        header = next(rows)
        cols = {h: [] for h in header}
        for r in rows:
            for h, v in zip(header, r):
                cols[h].append(float(v))
    return cols


def window(d, t0, t1):
    return [i for i, t in enumerate(d["t"]) if t0 <= t < t1]


def rms_joint_speed(d, idx):
    s = sum(sum(d[f"qd{j}"][i] ** 2 for j in range(1, N + 1)) for i in idx)
    return math.sqrt(s / len(idx))


def peak_to_peak(d, idx):
    return max(max(d[f"q{j}"][i] for i in idx) - min(d[f"q{j}"][i] for i in idx) for j in range(1, N + 1))


def zero_crossings(d, idx, j):
    """Sign changes of q̇_j: twice the oscillation frequency times the window."""
    x = [d[f"qd{j}"][i] for i in idx]
    return sum(1 for a, b in zip(x, x[1:]) if a * b < 0)


def max_abs(d, col, idx):
    return max(abs(d[col][i]) for i in idx)


def pos_err(d, i):
    return math.sqrt(sum((d[f"ee_{a}d"][i] - d[f"ee_{a}"][i]) ** 2 for a in "xyz"))


def ori_angle(d, i):
    """Rotation angle of the orientation error, 2 acos|η| (rad)."""
    return 2.0 * math.acos(min(1.0, abs(d["ori_eta"][i])))


def case1(out):
    print("## Case I (Figs. 1-2)\n")
    print("| measure | " + " | ".join(CASE1) + " |")
    print("|---|" + "---|" * len(CASE1))
    rows = {}
    for name in CASE1:
        d = load(os.path.join(out, name + ".csv"))
        t = d["t"]
        sigma = d["task3_sigma"]
        first = next(i for i, s in enumerate(sigma) if s < EPSILON)
        late = window(d, 10.0, 20.0)
        tail = window(d, 15.0, 20.0)
        settle = window(d, 7.0, 20.0)
        after = window(d, 7.0, 1e9)
        moving = [i for i in after if math.sqrt(sum(d[f"qd{j}"][i] ** 2 for j in range(1, N + 1))) > 1e-2]
        tau_all = max(max_abs(d, f"tau{j}", range(len(t))) for j in range(1, N + 1))
        tau_before = max(max_abs(d, f"tau{j}", window(d, 0, 5.0)) for j in range(1, N + 1))
        tau_after = max(max_abs(d, f"tau{j}", after) for j in range(1, N + 1))
        rows[name] = {
            "σ₃ < ε first at (s)": f"{t[first]:.3f}",
            "task-3 error just before (rad)": f"{d['task3_err'][first - 1]:.2e}",
            "task-3 error at 20 s (rad)": f"{d['task3_err'][-1]:.5f}",
            "mean task-3 error 10–20 s (rad)": f"{sum(d['task3_err'][i] for i in late) / len(late):.5f}",
            "σ₃ at 20 s": f"{sigma[-1]:.2e}",
            "RMS ‖q̇‖ 10–20 s (rad/s)": f"{rms_joint_speed(d, late):.2e}",
            "peak-to-peak q 15–20 s (rad)": f"{peak_to_peak(d, tail):.2e}",
            "sign changes of q̇₁ 10–20 s": f"{zero_crossings(d, late, 1)}",
            "last ‖q̇‖ > 0.01 rad/s at (s)": f"{t[moving[-1]]:.2f}" if moving else "—",
            "task-1 error max after 7 s (m)": f"{max(d['task1_err'][i] for i in after):.1e}",
            "task-2 error max after 7 s": f"{max(d['task2_err'][i] for i in after):.1e}",
            "max ‖τ‖∞ 0–5 s (N·m)": f"{tau_before:.2f}",
            "max ‖τ‖∞ whole run (N·m)": f"{tau_all:.1f}",
            "max ‖τ‖∞ after 7 s (N·m)": f"{tau_after:.1f}",
        }
    for key in rows[CASE1[0]]:
        print(f"| {key} | " + " | ".join(rows[n][key] for n in CASE1) + " |")
    dls = float(rows["case1_dls"]["RMS ‖q̇‖ 10–20 s (rad/s)"])
    for other in CASE1[1:]:
        r = dls / float(rows[other]["RMS ‖q̇‖ 10–20 s (rad/s)"])
        print(f"\nRMS ‖q̇‖ ratio, 10–20 s, DLS / {other.split('_')[1]}: {r:.3g}")
    print()


def contact_interval(d):
    on = [i for i, c in enumerate(d["contact_active"]) if c > 0.5]
    return (on[0], on[-1]) if on else (None, None)


def case2(out):
    print("## Case II (Figs. 3-4) and the contact models\n")
    names = [n for n in CASE2 if os.path.exists(os.path.join(out, n + ".csv"))]
    print("| measure | " + " | ".join(n.replace("case2_", "") for n in names) + " |")
    print("|---|" + "---|" * len(names))
    rows = {}
    for name in names:
        d = load(os.path.join(out, name + ".csv"))
        t = d["t"]
        i0, i1 = contact_interval(d)
        before = window(d, 0.0, t[i0])
        during = list(range(i0, i1 + 1))
        hold = window(d, 12.5, 16.0)
        post = window(d, t[i1] + 2.0, 1e9)
        e = [pos_err(d, i) for i in range(len(t))]
        back = next((i for i in range(i1, len(t)) if all(x < 1e-4 for x in e[i:])), None)
        ang = [ori_angle(d, i) for i in range(len(t))]
        ns = d["task2_err"]
        ns_peak = max(ns[i] for i in during)
        ns_rest = max(ns[i] for i in window(d, 10.0, t[i0]))
        rec = next((i for i in range(i1, len(t)) if all(x < ns_rest + 0.1 * (ns_peak - ns_rest) for x in ns[i:])), None)
        fmag = [math.sqrt(d["contact_fx"][i] ** 2 + d["contact_fy"][i] ** 2 + d["contact_fz"][i] ** 2) for i in range(len(t))]
        fhold = [fmag[i] for i in hold]
        ext = [[d[f"tau_ext{j}"][i] for j in range(1, N + 1)] for i in range(len(t))]
        msr = [[d[f"tau_msr{j}"][i] for j in range(1, N + 1)] for i in range(len(t))]
        peak_ext = max(max(abs(x) for x in ext[i]) for i in range(len(t)))
        settled = [i for i in during if t[i] >= t[i0] + 0.05]  # past the first 50 ms of contact
        peak_ext_settled = max(max(abs(x) for x in ext[i]) for i in settled)
        onset = sum(1 for i in during if fmag[i] > 1.5 * max(fmag[k] for k in settled))
        dev_hold = max(max(abs(a - b) for a, b in zip(ext[i], msr[i])) for i in hold)
        ext_hold = max(max(abs(x) for x in ext[i]) for i in hold)
        tau_lo = min(min(d[f"tau{j}"]) for j in range(1, N + 1))
        tau_hi = max(max(d[f"tau{j}"]) for j in range(1, N + 1))
        per_joint = " / ".join(f"{max_abs(d, f'tau_ext{j}', range(len(t))):.1f}" for j in range(1, N + 1))
        rows[name] = {
            "contact (s)": f"{t[i0]:.2f}–{t[i1]:.2f}",
            "main-task error max before contact (m)": f"{max(e[i] for i in before):.1e}",
            "main-task error max during contact (m)": f"{max(e[i] for i in during):.1e}",
            "main-task error max from contact end + 2 s (m)": f"{max(e[i] for i in post):.1e}",
            "main-task error < 1e-4 m for good from (s)": f"{t[back]:.2f}" if back is not None else "never",
            "orientation error max during contact (°)": f"{math.degrees(max(ang[i] for i in during)):.2f}",
            "orientation error at 25 s (°)": f"{math.degrees(ang[-1]):.3f}",
            "null-space deflection ‖q_d − q‖ max (rad)": f"{ns_peak:.3f}",
            "‖q_d − q‖ back within 10 % from (s)": f"{t[rec]:.2f}" if rec is not None else "never",
            "‖q_d − q‖ at 25 s (rad)": f"{ns[-1]:.1e}",
            "contact force peak (N)": f"{max(fmag):.1f}",
            "contact force peak after the first 50 ms (N)": f"{max(fmag[i] for i in settled):.1f}",
            "steps above 1.5× that peak (impact)": f"{onset}",
            "contact force mean, hold 12.5–16 s (N)": f"{sum(fhold) / len(fhold):.1f}",
            "peak ‖τ_ext‖∞ (N·m)": f"{peak_ext:.2f}",
            "peak ‖τ_ext‖∞ after the first 50 ms (N·m)": f"{peak_ext_settled:.2f}",
            "peak |τ_ext,j| j = 1…7 (N·m)": per_joint,
            "max ‖τ_ext − τ_msr‖∞ / max ‖τ_ext‖∞, hold": f"{dev_hold:.2g} / {ext_hold:.2f}",
            "joint torque range (N·m)": f"{tau_lo:.1f} … {tau_hi:.1f}",
        }
    for key in rows[names[0]]:
        print(f"| {key} | " + " | ".join(rows[n][key] for n in names) + " |")
    print()


def soft(out):
    """docs/contact.md's table of the rigid, soft (with and without friction) and ideal runs."""
    print("## Soft-tissue contact (docs/contact.md)\n")
    names = [n for n in SOFT_TABLE if os.path.exists(os.path.join(out, n + ".csv"))]
    print("| measure | " + " | ".join(n.replace("case2_", "") for n in names) + " |")
    print("|---|" + "---|" * len(names))
    rows = {}
    for name in names:
        d = load(os.path.join(out, name + ".csv"))
        t = d["t"]
        i0, i1 = contact_interval(d)
        during = list(range(i0, i1 + 1))
        hold = window(d, 12.5, 16.0)
        settled = [i for i in during if t[i] >= t[i0] + 0.05]
        e = [pos_err(d, i) for i in range(len(t))]
        fmag = [math.sqrt(d["contact_fx"][i] ** 2 + d["contact_fy"][i] ** 2 + d["contact_fz"][i] ** 2) for i in range(len(t))]
        ext = [[d[f"tau_ext{j}"][i] for j in range(1, N + 1)] for i in range(len(t))]
        msr = [[d[f"tau_msr{j}"][i] for j in range(1, N + 1)] for i in range(len(t))]
        at14 = window(d, 14.0, 14.0005)[0]
        rows[name] = {
            "contact (s)": f"{t[i0]:.2f}–{t[i1]:.2f}",
            "contact force peak (N)": f"{max(fmag):.1f}",
            "contact force peak after 50 ms (N)": f"{max(fmag[i] for i in settled):.1f}",
            "contact force mean, hold (N)": f"{sum(fmag[i] for i in hold) / len(hold):.1f}",
            "peak ‖τ_ext‖∞ (N·m)": f"{max(max(abs(x) for x in r) for r in ext):.2f}",
            "τ_ext at 14 s, joints 1–4 (N·m)": " / ".join(f"{ext[at14][j]:.2f}" for j in range(4)),
            "null-space deflection ‖q_d − q‖ max (rad)": f"{max(d['task2_err'][i] for i in during):.3f}",
            "main-task error max during contact (m)": f"{max(e[i] for i in during):.1e}",
            "main-task error max, hold (m)": f"{max(e[i] for i in hold):.1e}",
            "max ‖τ_ext − τ_msr‖∞ / max ‖τ_ext‖∞, hold (N·m)":
                f"{max(max(abs(a - b) for a, b in zip(ext[i], msr[i])) for i in hold):.2g} / "
                f"{max(max(abs(x) for x in ext[i]) for i in hold):.2f}",
        }
    for key in rows[names[0]]:
        print(f"| {key} | " + " | ".join(rows[n][key] for n in names) + " |")
    print()


OBSERVER_GAINS = [20.0, 50.0, 200.0, 500.0]


def observer_dir(out, model):
    return os.path.join(out, f"observer_{model}")


def observer_csv(out, model, gain):
    """The CSV of the observer sweep's run with gain `gain` (`scene sweep --csv`: runs
    numbered in the order of --vary)."""
    return os.path.join(observer_dir(out, model), "runs", f"run_{OBSERVER_GAINS.index(gain):04d}.csv")


def observer_sweep(out):
    print("## Observer gain (scene sweep case2_*_observer --vary tau_msr.observer_gain=K,...)\n")
    print("| K_O (1/s) | max error during contact, ideal (mm) | engine (mm) | max |τ_ext − τ_msr|, 14–16 s, ideal (N·m) | engine (N·m) |")
    print("|---|---|---|---|---|")
    for gain in OBSERVER_GAINS:
        cells = []
        devs = []
        for model in ["ideal", "engine"]:
            d = load(observer_csv(out, model, gain))
            i0, i1 = contact_interval(d)
            cells.append(f"{1e3 * max(pos_err(d, i) for i in range(i0, i1 + 1)):.3g}")
            hold = window(d, 14.0, 16.0)
            devs.append(f"{max(abs(d[f'tau_ext{j}'][i] - d[f'tau_msr{j}'][i]) for i in hold for j in range(1, N + 1)):.3f}")
        print(f"| {gain:g} | " + " | ".join(cells + devs) + " |")
    print()


# A number as a document prints it: its decimals and exponent give its precision.
NUMBER = re.compile(r"-?\d+(?:\.(\d+))?(?:e([-+]?\d+))?")


def numbers(cell):
    """The numbers of a table cell, each with half a unit of its last printed digit."""
    cell = cell.replace("−", "-").replace("**", "")
    cell = re.sub(r"\(.*?\)", "", cell)
    out = []
    for m in NUMBER.finditer(cell):
        decimals = len(m.group(1) or "")
        exponent = int(m.group(2) or 0)
        out.append((float(m.group(0)), 0.5 * 10.0 ** (exponent - decimals)))
    return out


def same_cell(doc, now):
    d, n = numbers(doc), numbers(now)
    return len(d) == len(n) and all(
        abs(x - y) <= max(ex, ey) * (1 + 1e-9) for (x, ex), (y, ey) in zip(d, n))


def check_docs(printed):
    """Compares the docs' table rows that carry a printed row's label (see the module doc)."""
    rows = {}
    for line in printed.splitlines():
        if line.startswith("| ") and not line.startswith("|---"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            rows.setdefault(cells[0], []).append(cells[1:])
    checked, wrong = 0, []
    for path in sorted(glob.glob(os.path.join(ROOT, "docs", "*.md"))):
        for k, line in enumerate(open(path, encoding="utf-8"), 1):
            if not line.startswith("| "):
                continue
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            label = cells[0].replace("**", "")
            candidates = [r for r in rows.get(label, []) if len(r) == len(cells) - 1]
            if label in ("measure", "K_O (1/s)") or not candidates:
                continue
            checked += 1
            if not any(all(same_cell(d, n) for d, n in zip(cells[1:], r)) for r in candidates):
                wrong.append(f"{os.path.relpath(path, ROOT)}:{k}: {label}\n  docs: {cells[1:]}\n  now:  {candidates[0]}")
    print(f"checked {checked} table rows of docs/*.md against the numbers above", file=sys.stderr)
    for w in wrong:
        print(w, file=sys.stderr)
    return checked > 0 and not wrong


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scene", default=os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")), "release", "scene"))
    p.add_argument("--out", default=os.path.join(ROOT, "out", "reproduction"))
    p.add_argument("--no-run", action="store_true", help="only read the CSVs already in --out")
    p.add_argument("--check", action="store_true", help="compare the docs' tables with the numbers")
    a = p.parse_args()
    os.makedirs(a.out, exist_ok=True)
    if not a.no_run:
        for name in CASE1 + CASE2:
            cmd = [a.scene, "run", os.path.join(ROOT, "scenes", name + ".toml"), "--no-record",
                   "--csv", os.path.join(a.out, name + ".csv"), "--plot", os.path.join(a.out, name)]
            print("$", " ".join(os.path.relpath(c, ROOT) if c.startswith(ROOT) else c for c in cmd), file=sys.stderr)
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        for name, extra in [(n, []) for n in SOFT] + [(n + "_mu05", ["--set", "obstacles.0.friction=0.5"]) for n in SOFT]:
            scene = name.removesuffix("_mu05")
            cmd = [a.scene, "run", os.path.join(ROOT, "scenes", scene + ".toml"), "--no-record",
                   "--csv", os.path.join(a.out, name + ".csv"), *extra]
            print("$", " ".join(os.path.relpath(c, ROOT) if c.startswith(ROOT) else c for c in cmd), file=sys.stderr)
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        for model in ["ideal", "engine"]:
            gains = ",".join(str(g) for g in OBSERVER_GAINS)
            cmd = [a.scene, "sweep", os.path.join(ROOT, "scenes", f"case2_{model}_observer.toml"),
                   "--vary", f"tau_msr.observer_gain={gains}", "--csv", "--out", observer_dir(a.out, model)]
            print("$", " ".join(os.path.relpath(c, ROOT) if c.startswith(ROOT) else c for c in cmd), file=sys.stderr)
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        for folder, names in COMPARE.items():
            cmd = [a.scene, "compare", *(os.path.join(ROOT, "scenes", n + ".toml") for n in names),
                   "--no-record", "--plot", os.path.join(a.out, folder)]
            print("$", " ".join(os.path.relpath(c, ROOT) if c.startswith(ROOT) else c for c in cmd), file=sys.stderr)
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        case1(a.out)
        case2(a.out)
        soft(a.out)
        observer_sweep(a.out)
    print(printed.getvalue(), end="")
    if a.check and not check_docs(printed.getvalue()):
        sys.exit(1)


if __name__ == "__main__":
    main()
