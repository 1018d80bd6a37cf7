#!/usr/bin/env bash
# A/B timing of two builds of a criterion benchmark binary, run alternately (A, B, A, B, …) so
# that a change in the machine's load falls on both; then the same benchmarks' instruction
# counts per call under callgrind (load-independent).
#
#   scripts/bench_ab.sh build COMMIT OUT        # OUT = COMMIT's `engine` bench binary
#   scripts/bench_ab.sh time A B ROUNDS REGEX   # criterion, alternately; median B/A per bench
#   scripts/bench_ab.sh count BIN REGEX FN      # Ir per call of FN (callgrind) in BIN's REGEX
#
# `build` checks COMMIT out into a detached worktree ($WT, default /tmp/bench-COMMIT), builds
# its `engine` bench (CARGO_TARGET_DIR as set; the bench profile) and copies the binary to OUT.
# The binary reads robots/ and scenes/ of that worktree: keep it while you time.
# `time` runs each binary ROUNDS times with `--warm-up-time $WARM --measurement-time $MEAS`
# (default 1 s and 3 s), criterion's output under $CRITERION_HOME (default /tmp/bench-ab/A|B,
# so neither run compares itself with the other), and prints every round's medians, then per
# benchmark the median over the rounds of the round's ratio B/A and the ratios' range; with
# PAIR="NUM DEN" (two benchmark names) also NUM/DEN within each run.
# `count` runs BIN under callgrind twice, for $PROFILE s (default 2) and 3× that of
# `--profile-time`, and prints the calls of FN (a demangled symbol, e.g.
# nullspace::sim::world::SimWorld::step) and its inclusive instructions in each
# (scripts/callgrind_per_call.py), then their differences' ratio: the instructions per call in
# the timed loop alone (the set-up, the same in both runs but for a few instructions, cancels).
# With CALLER=REGEX one run, counting only FN's calls from functions matching it (for the arm
# benches, whose closure, inlined into criterion's `Bencher::iter`, calls SimWorld::step
# itself: CALLER='Bencher').
#
# The soft-contact and joint-loss comparisons of docs/contact.md and docs/engine.md:
#   scripts/bench_ab.sh build 3ae5669 /tmp/engine-3ae5669   # before the soft contact of issue 33
#   scripts/bench_ab.sh build 044840a /tmp/engine-044840a   # before the joint losses of issue 36
#   scripts/bench_ab.sh build HEAD /tmp/engine-head
#   scripts/bench_ab.sh time /tmp/engine-3ae5669 /tmp/engine-head 5 \
#       '^sim/(engine_step_case2|engine_step_case2_soft|full_step_case2)$'
#   scripts/bench_ab.sh time /tmp/engine-044840a /tmp/engine-head 5 \
#       '^sim/(engine_step_arm_4substeps|engine_step_case2)$'
#   PAIR='sim/engine_step_damped_arm_4substeps sim/engine_step_arm_4substeps' \
#   scripts/bench_ab.sh time /tmp/engine-head /tmp/engine-head 5 \
#       '^sim/engine_step_(damped_)?arm_4substeps$'   # A = B: the damped arm against the arm
#   scripts/bench_ab.sh count /tmp/engine-head '^sim/engine_step_case2_soft$' \
#       nullspace::sim::world::SimWorld::step
#   CALLER=Bencher scripts/bench_ab.sh count /tmp/engine-044840a \
#       '^sim/engine_step_arm_4substeps$' nullspace::sim::world::SimWorld::step
#   CALLER=Bencher scripts/bench_ab.sh count /tmp/engine-head '^sim/engine_step_case2$' \
#       engine::press_step   # the whole iteration of a press bench
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)

build() {
  local commit=$1 out=$2 wt=${WT:-/tmp/bench-$1} exe
  [ -d "$wt" ] || git -C "$here/.." worktree add --detach "$wt" "$commit" >&2
  # Commits before the Python package (0fcbf8e) lack the two dependencies that give every
  # shared dependency the features it has today: add them and take today's Cargo.lock (the
  # same versions), so that only this crate is compiled again and both builds run the same
  # dependency code.
  if ! grep -q '^num-complex' "$wt/Cargo.toml"; then
    sed -i 's/^rand_distr = .*/&\nnum-complex = "0.4"\nnum-integer = "0.1"/' "$wt/Cargo.toml"
    cp "$here/../Cargo.lock" "$wt/Cargo.lock"
    echo "$wt: num-complex, num-integer and Cargo.lock as in $(git -C "$here/.." rev-parse --short HEAD)" >&2
  fi
  exe=$(cd "$wt" && cargo bench --bench engine --no-run --message-format=json \
    | python3 -c 'import json,sys
for l in sys.stdin:
    m = json.loads(l)
    if m.get("reason") == "compiler-artifact" and m["target"]["name"] == "engine" and m.get("executable"):
        print(m["executable"])')
  cp "$exe" "$out"
  echo "$out: engine bench of $(git -C "$wt" rev-parse --short HEAD) (worktree $wt)"
}

# One criterion run of binary $1 on regex $2 into $3: "name median_ns" lines.
run_once() {
  CRITERION_HOME=$3 "$1" --bench --warm-up-time "${WARM:-1}" --measurement-time "${MEAS:-3}" \
    --noplot "$2" 2>/dev/null | python3 -c '
import re, sys
unit = {"ps": 1e-3, "ns": 1.0, "µs": 1e3, "us": 1e3, "ms": 1e6, "s": 1e9}
name = None
for line in sys.stdin:
    s = line.strip()
    m = re.match(r"^(\S+)\s+time:\s+\[(.*)\]", s)
    if m:
        name, times = m.group(1), m.group(2)
    elif s.startswith("time:") and name:
        times = s[s.index("[") + 1:s.index("]")]
    else:
        if s and not s[0].isspace() and "/" in s and " " not in s:
            name = s
        continue
    v = times.split()
    print(name, float(v[2]) * unit[v[3]])
'
}

time_ab() {
  local a=$1 b=$2 rounds=$3 regex=$4 home=${CRITERION_HOME:-/tmp/bench-ab} log
  log=$(mktemp)
  echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
  for r in $(seq 1 "$rounds"); do
    for side in A B; do
      local bin=$a; [ $side = B ] && bin=$b
      run_once "$bin" "$regex" "$home/$side" | while read -r n t; do
        echo "$r $side $n $t" | tee -a "$log"
      done
    done
  done
  echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
  python3 - "$log" <<'EOF'
import collections, os, statistics, sys
t = collections.defaultdict(dict)
for line in open(sys.argv[1]):
    r, side, name, ns = line.split()
    t[name][(int(r), side)] = float(ns)
print("| bench | A median (µs) | B median (µs) | B/A per round | median B/A | range |")
print("|---|---|---|---|---|---|")
for name, v in t.items():
    rounds = sorted({r for r, _ in v if (r, "A") in v and (r, "B") in v})
    ratios = [v[(r, "B")] / v[(r, "A")] for r in rounds]
    a = statistics.median(v[(r, "A")] for r in rounds) / 1e3
    b = statistics.median(v[(r, "B")] for r in rounds) / 1e3
    print(f"| {name} | {a:.1f} | {b:.1f} | {' '.join(f'{x:.3f}' for x in ratios)} "
          f"| {statistics.median(ratios):.3f} | {min(ratios):.3f}–{max(ratios):.3f} |")
pair = os.environ.get("PAIR", "").split()
if len(pair) == 2:  # NUM DEN: their ratio within each run (same binary, same minute)
    runs = sorted({k for v in t.values() for k in v})
    r = [t[pair[0]][k] / t[pair[1]][k] for k in runs if k in t[pair[0]] and k in t[pair[1]]]
    print(f"\n{pair[0]} / {pair[1]} within each run: {' '.join(f'{x:.3f}' for x in r)}; "
          f"median {statistics.median(r):.3f}, range {min(r):.3f}–{max(r):.3f}")
EOF
  rm -f "$log"
}

count() {
  local bin=$1 regex=$2 fn=$3 t1=${PROFILE:-2} t out line
  local -a calls ir
  if [ -n "${CALLER:-}" ]; then  # only FN's calls from functions matching $CALLER: one run
    # of criterion's shortest measurement (10 samples), not --profile-time (a few iterations)
    out=$(mktemp /tmp/callgrind.XXXXXX)
    CRITERION_HOME=${CRITERION_HOME:-/tmp/bench-ab}/count valgrind --tool=callgrind \
      --callgrind-out-file="$out" "$bin" --bench --warm-up-time 0.01 --measurement-time 0.01 \
      --sample-size 10 --noplot "$regex" >/dev/null 2>&1   # at least 55 timed iterations
    echo "$bin $regex $fn from $CALLER: $(python3 "$here/callgrind_per_call.py" "$out" "$fn" "$CALLER")"
    [ -n "${KEEP:-}" ] && echo "kept $out" || rm -f "$out"
    return
  fi
  # Two runs, of t1 and 3 t1 seconds: the set-up before the timed loop (the benchmarks' own
  # steps to reach their state, the other benchmarks' set-up) is the same in both, so the
  # differences of calls and instructions are the timed loop's alone.
  for t in "$t1" $((3 * t1)); do
    out=$(mktemp /tmp/callgrind.XXXXXX)
    CRITERION_HOME=${CRITERION_HOME:-/tmp/bench-ab}/count valgrind --tool=callgrind \
      --callgrind-out-file="$out" "$bin" --bench --profile-time "$t" "$regex" >/dev/null 2>&1
    line=$(python3 "$here/callgrind_per_call.py" "$out" "$fn")
    calls+=("$(echo "$line" | cut -d' ' -f1)"); ir+=("$(echo "$line" | cut -d' ' -f3)")
    rm -f "$out"
  done
  if [ "${calls[1]}" -le "${calls[0]}" ]; then
    echo "$bin $regex: both runs made ${calls[0]} / ${calls[1]} calls of $fn (valgrind on a" \
      "loaded machine: few iterations); raise PROFILE or use CALLER" >&2
    return 1
  fi
  echo "$bin $regex $fn: ${calls[0]} / ${calls[1]} calls, ${ir[0]} / ${ir[1]} Ir;" \
    "the timed loop: $(( (ir[1] - ir[0]) / (calls[1] - calls[0]) )) Ir per call"
}

case ${1:-} in
  build) build "$2" "$3" ;;
  time) time_ab "$2" "$3" "$4" "$5" ;;
  count) count "$2" "$3" "$4" ;;
  *) sed -n '2,40p' "$0"; exit 2 ;;
esac
