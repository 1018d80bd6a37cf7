#!/usr/bin/env bash
# Issue 34's "a step with SSM ≤ 1.1× the same step without", robust to a shared machine:
# the speed_separation bench's SSM_RATIO mode times one window (3.5–5 s, 1500 steps) of
# scenes/ssm_approach.toml and one of its _nossm twin alternately, PAIRS times (default 21),
# and prints the median ratio of the pairs with its quartiles and range
# (benches/speed_separation.rs). Usage: scripts/bench_ssm_ratio.sh [PAIRS]
set -euo pipefail
cd "$(dirname "$0")/.."
pairs="${1:-21}"
bin=$(cargo bench --bench speed_separation --no-run --message-format=json 2>/dev/null |
    grep -o '"executable":"[^"]*speed_separation[^"]*"' | tail -1 | cut -d'"' -f4)
if [ -z "$bin" ]; then
    echo "bench_ssm_ratio: the speed_separation bench did not build" >&2
    exit 1
fi
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg) on $(nproc) cores"
SSM_RATIO="$pairs" "$bin"
