#!/usr/bin/env python3
"""Per-cycle task errors of a long run, from its CSV (`scene run ... --csv FILE.csv`).

Usage: python3 scripts/long_run_cycles.py FILE.csv [PERIOD_S]

Cuts the run into cycles of PERIOD_S seconds (default 30, the period of
scenes/long_contacts.toml) and prints, per cycle: the contact interval (first and last step
with contact_active = 1), the peak contact force, the largest main-task error (task1_err)
during the contact and after it (from the end of the contact to the end of the cycle), the
largest task1_err over the whole cycle, the largest task2_err, and the largest tool
orientation error, the angle 2·asin(‖ε‖) of (ori_eta, ori_eps1..3). Pure Python (no numpy).
"""

import csv
import math
import sys


def main() -> None:
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    period = float(sys.argv[2]) if len(sys.argv) == 3 else 30.0
    cycles: dict = {}
    with open(sys.argv[1], newline="") as f:
        for row in csv.DictReader(f):
            t = float(row["t"])
            k = int(t // period)
            c = cycles.setdefault(
                k,
                {"rows": [], "contact": None, "fmax": 0.0},
            )
            e1 = float(row["task1_err"])
            e2 = float(row["task2_err"])
            eps = math.sqrt(sum(float(row[f"ori_eps{i}"]) ** 2 for i in (1, 2, 3)))
            ori = 2.0 * math.asin(min(1.0, eps))
            active = float(row["contact_active"]) > 0.5
            force = math.sqrt(sum(float(row[f"contact_f{a}"]) ** 2 for a in "xyz"))
            c["rows"].append((t, e1, e2, ori, active))
            if active:
                c["contact"] = (c["contact"][0] if c["contact"] else t, t)
                c["fmax"] = max(c["fmax"], force)
    print(
        "cycle  contact (s)        peak F (N)  task1 max during  task1 max after  "
        "task1 max cycle  task2 max  orientation max (rad)"
    )
    worst = {"during": [], "after": [], "cycle": [], "ori": []}
    for k in sorted(cycles):
        c = cycles[k]
        rows = c["rows"]
        span = c["contact"]
        during = [e1 for (t, e1, _, _, _) in rows if span and span[0] <= t <= span[1]]
        after = [e1 for (t, e1, _, _, _) in rows if span and t > span[1]]
        e1max = max(r[1] for r in rows)
        e2max = max(r[2] for r in rows)
        orimax = max(r[3] for r in rows)
        d = max(during) if during else float("nan")
        a = max(after) if after else float("nan")
        contact = f"{span[0]:7.3f}–{span[1]:7.3f}" if span else "  none         "
        print(
            f"{k + 1:5d}  {contact}  {c['fmax']:10.2f}  {d:16.3e}  {a:15.3e}  "
            f"{e1max:15.3e}  {e2max:9.3e}  {orimax:.3e}"
        )
        worst["during"].append(d)
        worst["after"].append(a)
        worst["cycle"].append(e1max)
        worst["ori"].append(orimax)
    full = [k for k in sorted(cycles) if cycles[k]["contact"]]
    if len(full) >= 2:
        first, last = full[0] - min(cycles), full[-1] - min(cycles)
        for name in ("during", "after", "cycle", "ori"):
            a, b = worst[name][first], worst[name][last]
            print(f"last/first contact cycle, {name}: {b / a:.3f}" if a else "")


if __name__ == "__main__":
    main()
