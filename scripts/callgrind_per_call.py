#!/usr/bin/env python3
"""Instructions per call of one function in a callgrind output file.

    python3 scripts/callgrind_per_call.py callgrind.out.N 'nullspace::sim::world::SimWorld::step' [CALLER]

Prints the number of calls, the inclusive instruction count (Ir) over them and Ir per call.
The inclusive cost is summed over the call sites of the function (callgrind's `calls=` lines
and the cost line after each), leaving out its calls to itself, so the run's set-up outside the
function (building the world, criterion's own work) does not count. Made for benchmark binaries
run under `valgrind --tool=callgrind BIN --bench --profile-time S FILTER`, where the number of
iterations depends on the wall time but the cost per call does not. With CALLER (a regular
expression), only the calls from functions whose name it matches count (e.g. `closure` for a
benchmark that calls the function from its timed closure, leaving out the set-up's calls).
"""

import re
import sys

NAME = re.compile(r"^\((\d+)\)(?: (.*))?$")


def resolve(names, spec):
    """`(id) name` defines id, `(id)` refers to it; uncompressed names stand for themselves."""
    m = NAME.match(spec)
    if not m:
        return spec
    if m.group(2) is not None:
        names[m.group(1)] = m.group(2)
    return names.get(m.group(1), spec)


def same(name, target):
    """`name` is `target`, maybe with the legacy Rust mangling's hash (`::h0123…`) after it."""
    return name is not None and (name == target or re.fullmatch(re.escape(target) + r"::h[0-9a-f]{16}", name) is not None)


def per_call(path, target, caller=None):
    names = {}
    current = None
    callee = None
    pending = None  # calls count of the call line whose cost line comes next
    calls = 0
    cost = 0
    with open(path, errors="replace") as f:
        for line in f:
            line = line.rstrip("\n")
            if line.startswith("fn="):
                current = resolve(names, line[3:])
            elif line.startswith("cfn="):
                callee = resolve(names, line[4:])
            elif line.startswith("calls="):
                pending = int(line[6:].split()[0])
            elif pending is not None and line and (line[0].isdigit() or line[0] in "+-*"):
                if same(callee, target) and not same(current, target) and (
                    caller is None or re.search(caller, current or "")
                ):
                    calls += pending
                    cost += int(line.split()[1])
                pending = None
    return calls, cost


def main():
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__.strip().splitlines()[2].strip())
    calls, cost = per_call(sys.argv[1], sys.argv[2], sys.argv[3] if len(sys.argv) == 4 else None)
    if calls == 0:
        sys.exit(f"{sys.argv[1]}: no call of {sys.argv[2]}")
    print(f"{calls} calls, {cost} Ir, {cost / calls:.0f} Ir/call")


if __name__ == "__main__":
    main()
