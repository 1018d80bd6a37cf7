#!/usr/bin/env bash
# Side-by-side timing of our dynamics kernels against Pinocchio's C++ (issue 22).
#
#   scripts/bench_vs_pinocchio.sh [URDF[:TOOL_FRAME] ...]
#
# With no argument: robots/lwr4.urdf (tool frame `tool`) and the Panda of robots/panda/
# (tool frame `panda_hand_tcp`). Joints off the chain from the root to the tool frame (the
# Panda's fingers) are held at zero on both sides: our loader lumps their links into the
# hand, the harness locks them (Pinocchio's `buildReducedModel`).
# Run from the repository root. Not part of the build or the tests.
#
# 1. Installs Pinocchio's C++ headers and libraries from its pip packages (`pin`,
#    `cmeel-eigen`, `cmeel-urdfdom-headers`) into a venv under ~/.cache/nullspace/pinocchio
#    (once), and builds benches/pinocchio/harness.cpp against them with -O3 (never
#    -march=native: objects built with it crash against the packaged libraries).
# 2. Builds our twin, benches/pinocchio/ours.rs (`cargo bench --bench vs_pinocchio`).
# 3. For each URDF: ROUNDS rounds, each running Pinocchio's harness and ours one after the
#    other (the order alternating), each process timing BATCHES batches of CALLS calls of
#    RNEA, CRBA and the full cycle, interleaved. The statistic of both sides is the median
#    of all their batches (ns per call); a load on the machine hits both sides alike.
#    Before timing, both sides' τ, M (upper triangle), tool Jacobian, J̇q̇ and nle are
#    compared (relative 1e-9).
#
# Pinocchio's CRBA fills the upper triangle of M, ours both; Pinocchio's CRBA line is the
# faster of its two conventions (LOCAL, the default, and WORLD); its full-cycle line the
# faster of the sequence of calls and the one-pass `computeAllTerms` (same outputs, checked).
# Our full cycle takes the tool's J̇q̇ from the nonlinear effects' forward pass (every body's
# velocity and acceleration at q̈ = 0, body frames); the "world rates" line is the same cycle
# with the world-frame rates of every body (`forward_kinematics_derivatives`), as our
# controller runs it, against the same Pinocchio cycle.
#
# The ratio is of those medians. "best process" is the ratio of each side's quietest
# process (the lowest of its processes' medians): on a machine whose core is at times shared
# with other work, our code (more instructions per clock cycle) slows more than Pinocchio's,
# and a slow minute can cover one robot's rounds; the two columns apart say that happened.
#
# Environment: ROUNDS (default 10), BATCHES (5), CALLS (20000), CARGO_TARGET_DIR,
# PINOCCHIO_CACHE (~/.cache/nullspace/pinocchio).
set -euo pipefail

ROUNDS=${ROUNDS:-10}
BATCHES=${BATCHES:-5}
CALLS=${CALLS:-20000}
CACHE=${PINOCCHIO_CACHE:-$HOME/.cache/nullspace/pinocchio}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
cd "$ROOT"

# --- robots ---
robots=("$@")
if [ ${#robots[@]} -eq 0 ]; then
  robots=(robots/lwr4.urdf:tool)
  panda=robots/panda/example-robot-data/robots/panda_description/urdf/panda.urdf
  [ -e "$panda" ] && robots+=("$panda:panda_hand_tcp")
fi

# --- Pinocchio from pip, and the C++ harness ---
mkdir -p "$CACHE"
if [ ! -x "$CACHE/venv/bin/python" ] || ! "$CACHE/venv/bin/python" -c 'import cmeel' 2>/dev/null; then
  echo "installing Pinocchio (pip: pin cmeel-eigen cmeel-urdfdom-headers) into $CACHE/venv" >&2
  python3 -m venv "$CACHE/venv"
  "$CACHE/venv/bin/pip" install -q pin cmeel-eigen cmeel-urdfdom-headers >&2
fi
PREFIX=$("$CACHE/venv/bin/python" -c 'import cmeel; print(cmeel.__path__[0] + ".prefix")' 2>/dev/null ||
  echo "$CACHE/venv/lib/python3*/site-packages/cmeel.prefix")
PREFIX=$(echo $PREFIX)
[ -d "$PREFIX/include/pinocchio" ] || { echo "no Pinocchio headers under $PREFIX" >&2; exit 1; }
PIN_VERSION=$("$CACHE/venv/bin/pip" show pin 2>/dev/null | sed -n 's/^Version: //p')
HASH=$(cat benches/pinocchio/harness.cpp | sha1sum | cut -c1-12)
HARNESS="$CACHE/harness-$HASH"
if [ ! -x "$HARNESS" ]; then
  echo "building benches/pinocchio/harness.cpp (g++ -O3, about 2 minutes)" >&2
  ${CXX:-g++} -std=c++17 -O3 -DNDEBUG \
    -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
    -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12 \
    -DPINOCCHIO_WITH_URDFDOM -DPINOCCHIO_URDFDOM_HEADERS_MAJOR_VERSION=3 \
    -DPINOCCHIO_URDFDOM_HEADERS_MINOR_VERSION=0 -DPINOCCHIO_URDFDOM_HEADERS_PATCH_VERSION=0 \
    -I"$PREFIX/include" -I"$PREFIX/include/eigen3" \
    -I"$PREFIX/include/urdfdom_headers" -I"$PREFIX/include/urdfdom" \
    benches/pinocchio/harness.cpp -o "$HARNESS.tmp" \
    -L"$PREFIX/lib" -Wl,-rpath,"$PREFIX/lib" \
    -lpinocchio_parsers -lpinocchio_default -lurdfdom_model \
    -lboost_filesystem -lboost_serialization
  mv "$HARNESS.tmp" "$HARNESS"
fi

# --- ours ---
echo "building benches/pinocchio/ours.rs (cargo bench --bench vs_pinocchio --no-run)" >&2
OURS=$(cargo bench --bench vs_pinocchio --no-run --message-format=json 2>/dev/null |
  python3 -c 'import json, sys
for line in sys.stdin:
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m["target"]["name"] == "vs_pinocchio" and m.get("executable"):
        print(m["executable"])')
[ -x "$OURS" ] || { echo "cargo bench --bench vs_pinocchio --no-run failed" >&2; exit 1; }

# --- run, interleaved ---
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
echo "Pinocchio ${PIN_VERSION:-?} (pip, C++ -O3) vs nullspace; median of $((ROUNDS * BATCHES)) batches × $CALLS calls per side, interleaved; $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
for spec in "${robots[@]}"; do
  urdf=${spec%%:*}
  tool=tool
  [ "$spec" != "$urdf" ] && tool=${spec#*:}
  : >"$OUT/pin" ; : >"$OUT/ours"
  for r in $(seq 1 "$ROUNDS"); do
    if [ $((r % 2)) -eq 1 ]; then
      "$HARNESS" "$urdf" "$tool" "$CALLS" "$BATCHES" >>"$OUT/pin" 2>"$OUT/pin.err" || { cat "$OUT/pin.err" >&2; exit 1; }
      "$OURS" "$urdf" "$tool" "$CALLS" "$BATCHES" >>"$OUT/ours"
    else
      "$OURS" "$urdf" "$tool" "$CALLS" "$BATCHES" >>"$OUT/ours"
      "$HARNESS" "$urdf" "$tool" "$CALLS" "$BATCHES" >>"$OUT/pin" 2>"$OUT/pin.err" || { cat "$OUT/pin.err" >&2; exit 1; }
    fi
  done
  python3 - "$urdf" "$OUT/pin" "$OUT/ours" "$BATCHES" <<'EOF'
import statistics, sys
urdf, pin_file, ours_file, batches = sys.argv[1:]
batches = int(batches)
def parse(path):
    times, checks = {}, {}
    for line in open(path):
        w = line.split()
        if w[0] == "check":
            checks.setdefault(w[1], [float(x) for x in w[2:]])
        else:
            times.setdefault(w[0], []).append(float(w[1]))
    return times, checks
(pt, pc), (ot, oc) = parse(pin_file), parse(ours_file)
for name in pc:
    a, b = pc[name], oc[name]
    scale = max(1.0, max(abs(x) for x in a))
    err = max(abs(x - y) for x, y in zip(a, b)) / scale if len(a) == len(b) else float("inf")
    if err > 1e-9:
        sys.exit(f"{urdf}: {name} differs from Pinocchio's (relative {err:.1e})")
med = statistics.median
# Each process printed `batches` lines per kernel, processes one after the other: the
# lowest of the processes' medians is the figure of the side's quietest process.
best = lambda xs: min(med(xs[i:i + batches]) for i in range(0, len(xs), batches))
def pick(stat, times, names):
    return min(stat(times[n]) for n in names)
rows = [("RNEA", ["rnea"], ["rnea"]),
        ("CRBA", ["crba", "crba_world"], ["crba"]),
        ("full cycle", ["cycle", "cycle_all_terms"], ["cycle"]),
        ("  world rates", ["cycle", "cycle_all_terms"], ["cycle_world_rates"])]
print(f"\n{urdf} (results agree with Pinocchio's to 1e-9)")
print(f"  {'kernel':<13} {'Pinocchio':>11} {'nullspace':>11} {'ratio':>7}   {'best process':>12}")
for name, pins, ours in rows:
    p, o = pick(med, pt, pins), pick(med, ot, ours)
    pb, ob = pick(best, pt, pins), pick(best, ot, ours)
    print(f"  {name:<13} {p/1000:>9.3f}µs {o/1000:>9.3f}µs {o/p:>6.2f}×   {ob/pb:>11.2f}×")
EOF
done
