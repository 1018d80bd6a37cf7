#!/usr/bin/env bash
# Side-by-side timing of our controller step against TSID's, and of our engine step and
# whole step against MuJoCo's `mj_step`, on robots/lwr4.urdf (issue 37); optional rows for
# pink and mink (velocity IK, no dynamics). Run from anywhere; not part of the build, the
# tests or .ci/run (a few minutes).
#
#   scripts/bench_vs_peers.sh
#
# 1. Installs the peers from PyPI into a venv of its own,
#    ${XDG_CACHE_HOME:-~/.cache}/nullspace/peers-venv (once): TSID 1.7.1 with Pinocchio
#    3.4.0 — the newest pair with a binary wheel. tsid 1.9.0 and 1.10.0 depend on `libtsid`,
#    which PyPI has as a source package only (pip compiles TSID then), and take the newest
#    `pin` (4.1.0), whose libraries the wheel was not built against. The 1.7.1 wheel carries
#    its own libtsid.so, linked against libpinocchio_*.so.3.4.0, coal 3.0.1, boost 1.87,
#    urdfdom 4.0 and (through urdfdom) tinyxml2 10: those are pinned (`pin==3.4.0`,
#    `coal-library==3.0.1`, `cmeel-urdfdom<5`, `cmeel-tinyxml2==10.0.0`; cmeel-boost 1.87
#    follows from pin's own pin). Its Python module is misplaced (site-packages/tsid/tsid):
#    the harness is C++, as TSID is used in a controller anyway. MuJoCo 4.2.0 (`mujoco`,
#    whose wheel ships its C headers and libmujoco), pink (`pin-pink`), mink, quadprog.
# 2. Builds the harnesses against the venv's libraries (cached by source hash):
#    benches/peers/tsid.cpp (g++ -O3, never -march=native: see bench_vs_pinocchio.sh) and
#    benches/peers/mujoco.c (gcc -O3), and ours, benches/peers/ours.rs
#    (`cargo bench --bench vs_peers --no-run`).
# 3. Writes the shared states (benches/peers/peers.py: N random states inside the joint
#    ranges, N near a limit and moving towards it, each with its target) and MuJoCo's model
#    (the URDF as MuJoCo imports it plus the capsule on link 4).
# 4. ROUNDS rounds, the order alternating, each running TSID's harness and our controller
#    twin on the same states (PASSES passes, every call timed alone), then MuJoCo's harness
#    and our engine twin (PASSES × STEPS steps each); then pink and mink once.
# 5. Prints the checks and the tables: medians and p99 of all calls, the ratio of medians,
#    and "best process" (the ratio of each side's quietest process: its lowest process
#    median), as bench_vs_pinocchio.sh does.
#
# What is compared (docs/performance.md, "Against TSID and MuJoCo"): our pose task (level 1)
# and configuration task (level 2, strictly below: in the pose task's null space) against
# TSID's SE3 task (weight 1) and posture (weight 1e-3) in ONE weighted level, which trades
# the two instead of keeping the pose exact. The same gains on both (pose kp 100, kd 20;
# posture kp 10, kd 2√10). Ours bounds: position (0.05 rad margin), velocity, torque, with a
# viability box (`LimitsConfig::all`); TSID's: TaskJointPosVelAccBounds (the same position
# and velocity limits, |q̈| ≤ 50 rad/s², viability on) or TaskJointBounds, with
# TaskActuationBounds (the URDF efforts).
#
# Environment: ROUNDS (default 6), PASSES (10), N (1000 states per set), STEPS (2000),
# SEED (1), PEERS_VENV, CARGO_TARGET_DIR; PEERS_OUT (a folder: the harnesses' outputs are
# kept there, and `peers.py report PEERS_OUT TSID_V MUJOCO_V` prints the tables again);
# PEERS_CORIOLIS (implicit | explicit: our engine's `[engine] coriolis`, default the engine's
# default, implicit).
set -euo pipefail

ROUNDS=${ROUNDS:-6}
PASSES=${PASSES:-10}
N=${N:-1000}
STEPS=${STEPS:-2000}
SEED=${SEED:-1}
CACHE=${XDG_CACHE_HOME:-$HOME/.cache}/nullspace
VENV=${PEERS_VENV:-$CACHE/peers-venv}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
cd "$ROOT"
URDF=robots/lwr4.urdf
TOOL=tool
PY="$VENV/bin/python"

# --- the peers, from PyPI ---
PINS=("tsid==1.7.1" "pin==3.4.0" "coal-library==3.0.1" "cmeel-urdfdom>=4,<5"
  "cmeel-tinyxml2==10.0.0" "cmeel-eigen" "mujoco==4.2.0" "pin-pink" "mink" "quadprog")
STAMP="$VENV/.nullspace-$(echo "${PINS[*]}" | sha1sum | cut -c1-12)"
if [ ! -e "$STAMP" ]; then
  echo "installing the peers into $VENV (pip: ${PINS[*]})" >&2
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install -q "${PINS[@]}" >&2
  touch "$STAMP"
fi
SITE=$("$PY" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
PREFIX="$SITE/cmeel.prefix"
MJ="$SITE/mujoco"
[ -e "$PREFIX/include/tsid/config.hh" ] || { echo "no TSID headers under $PREFIX" >&2; exit 1; }
MJLIB=$(ls "$MJ"/libmujoco.so.* | head -1)
version() { "$VENV/bin/pip" show "$1" 2>/dev/null | sed -n 's/^Version: //p'; }
TSID_V="TSID $(version tsid), Pinocchio $(version pin)"
MJ_V="MuJoCo $(version mujoco)"

# --- the harnesses ---
BIN="$CACHE/peers-bin"
mkdir -p "$BIN"
HASH=$(cat benches/peers/tsid.cpp "$STAMP" 2>/dev/null | sha1sum | cut -c1-12)
TSID_H="$BIN/tsid-$HASH"
if [ ! -x "$TSID_H" ]; then
  echo "building benches/peers/tsid.cpp (g++ -O3)" >&2
  ${CXX:-g++} -std=c++17 -O3 -DNDEBUG \
    -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
    -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION \
    -DPINOCCHIO_WITH_HPP_FCL -DPINOCCHIO_WITH_URDFDOM \
    -I"$PREFIX/include" -I"$PREFIX/include/eigen3" \
    benches/peers/tsid.cpp -o "$TSID_H.tmp" \
    -L"$PREFIX/lib" -Wl,-rpath,"$PREFIX/lib" \
    -ltsid -lpinocchio_parsers -lpinocchio_default -lpinocchio_collision -lcoal -leiquadprog \
    -lurdfdom_model -lboost_filesystem -lboost_serialization 2>"$BIN/tsid-build.log" ||
    { tail -30 "$BIN/tsid-build.log" >&2; exit 1; }
  mv "$TSID_H.tmp" "$TSID_H"
fi
HASH=$(cat benches/peers/mujoco.c "$STAMP" | sha1sum | cut -c1-12)
MJ_H="$BIN/mujoco-$HASH"
if [ ! -x "$MJ_H" ]; then
  echo "building benches/peers/mujoco.c (gcc -O3)" >&2
  ${CC:-gcc} -std=c11 -O3 -D_POSIX_C_SOURCE=200809L -I"$MJ/include" benches/peers/mujoco.c \
    -o "$MJ_H.tmp" "$MJLIB" -Wl,-rpath,"$MJ" -lm
  mv "$MJ_H.tmp" "$MJ_H"
fi
echo "building benches/peers/ours.rs (cargo bench --bench vs_peers --no-run)" >&2
OURS=$(cargo bench --bench vs_peers --no-run --message-format=json 2>/dev/null |
  python3 -c 'import json, sys
for line in sys.stdin:
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m["target"]["name"] == "vs_peers" and m.get("executable"):
        print(m["executable"])')
[ -x "$OURS" ] || { echo "cargo bench --bench vs_peers --no-run failed" >&2; exit 1; }

# --- inputs ---
if [ -n "${PEERS_OUT:-}" ]; then
  OUT=$PEERS_OUT
  mkdir -p "$OUT"
  rm -f "$OUT"/*.[0-9]*
else
  OUT=$(mktemp -d)
  trap 'rm -rf "$OUT"' EXIT
fi
"$PY" benches/peers/peers.py states "$URDF" "$N" "$SEED" "$OUT/states"
"$PY" benches/peers/peers.py mjcf "$URDF" "$OUT/press.xml" 2>"$OUT/mjcf.err" ||
  { cat "$OUT/mjcf.err" >&2; exit 1; }

# --- run, interleaved ---
run() { # NAME ROUND COMMAND...
  local name=$1 r=$2
  shift 2
  "$@" >"$OUT/$name.$r" 2>"$OUT/$name.err" || { echo "$name failed:" >&2; tail -5 "$OUT/$name.err" >&2; exit 1; }
}
echo "$TSID_V; $MJ_V vs nullspace $(git rev-parse --short HEAD 2>/dev/null || echo '?'); $ROUNDS rounds × $PASSES passes, $N states per set, $STEPS steps per pass; $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
for r in $(seq 1 "$ROUNDS"); do
  if [ $((r % 2)) -eq 1 ]; then
    run tsid "$r" "$TSID_H" "$URDF" "$TOOL" "$OUT/states" "$PASSES"
    run ours_ctrl "$r" "$OURS" controller "$URDF" "$TOOL" "$OUT/states" "$PASSES"
    run mujoco "$r" "$MJ_H" "$OUT/press.xml" "$STEPS" "$PASSES"
    run ours_engine "$r" "$OURS" engine "$URDF" "$TOOL" "$STEPS" "$PASSES"
  else
    run ours_ctrl "$r" "$OURS" controller "$URDF" "$TOOL" "$OUT/states" "$PASSES"
    run tsid "$r" "$TSID_H" "$URDF" "$TOOL" "$OUT/states" "$PASSES"
    run ours_engine "$r" "$OURS" engine "$URDF" "$TOOL" "$STEPS" "$PASSES"
    run mujoco "$r" "$MJ_H" "$OUT/press.xml" "$STEPS" "$PASSES"
  fi
done
"$PY" benches/peers/peers.py ik "$URDF" "$TOOL" "$OUT/states" 1 >"$OUT/ik.1" 2>"$OUT/ik.err" ||
  { echo "pink/mink rows failed (optional):" >&2; grep -v 'urdf_parser\|Unknown geometry\|Could not parse' "$OUT/ik.err" | tail -3 >&2; rm -f "$OUT/ik.1"; }
"$PY" benches/peers/peers.py report "$OUT" "$TSID_V" "$MJ_V"
