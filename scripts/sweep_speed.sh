#!/bin/bash
# 16-run sweep of the 25-s Case II scene against the same 16 runs one after the other
# (docs/sweeps.md, Speed): wall and CPU time, max RSS, and the load (uptime) beside them.
set -e
BIN=${CARGO_TARGET_DIR:-target}/release/scene  # run from the repository root after cargo build --release
OUT=/tmp/sweep_speed
rm -rf $OUT; mkdir -p $OUT
echo "uptime before sweep: $(uptime)"
/usr/bin/time -f "sweep wall %e s user %U s sys %S s maxrss %M kB" $BIN sweep scenes/case2_engine_msr.toml --vary tasks.1.bd=log:2:64:16 --jobs 2 --out $OUT/sweep > $OUT/sweep_stdout.txt 2> $OUT/sweep.txt
echo "uptime after sweep: $(uptime)"
VALUES=$(python3 -c "import csv;r=list(csv.DictReader(open('$OUT/sweep/summary.csv')));print(' '.join(x['tasks.1.bd'] for x in r))")
start=$(date +%s.%N)
i=0
for v in $VALUES; do
  /usr/bin/time -f "single $i bd=$v wall %e s user %U s sys %S s maxrss %M kB" $BIN run scenes/case2_engine_msr.toml --no-record --set tasks.1.bd=$v > /dev/null 2>> $OUT/single.txt
  i=$((i+1))
done
end=$(date +%s.%N)
echo "singles total wall: $(python3 -c "print($end-$start)") s"
echo "uptime after singles: $(uptime)"
cat $OUT/sweep.txt $OUT/single.txt
python3 - <<PY
import re
s=open('$OUT/single.txt').read()
w=[float(x) for x in re.findall(r'wall ([0-9.]+) s',s)]
u=[float(a)+float(b) for a,b in re.findall(r'user ([0-9.]+) s sys ([0-9.]+) s',s)]
t=open('$OUT/sweep.txt').read()
sw=float(re.search(r'sweep wall ([0-9.]+)',t).group(1))
su=sum(float(x) for x in re.search(r'user ([0-9.]+) s sys ([0-9.]+) s',t).groups())
print(f"singles: sum wall {sum(w):.2f} s, sum cpu {sum(u):.2f} s; sweep wall {sw:.2f} s cpu {su:.2f} s")
print(f"ratio sweep wall / (sum single wall / 2) = {sw/(sum(w)/2):.3f}")
print(f"ratio sweep cpu / sum single cpu = {su/sum(u):.3f}")
PY
