#!/usr/bin/env bash
# A short device call that compares benchmark binaries on one GPU, each
# run twice, interleaved (A B C A B C: the spread between a binary's two
# runs is the noise the differences are read against), then checks the
# build in .devcarry/build: its CUDA test cases of vhx_tests, the stereo
# and scan cases of vhx_cuda_tests, racecheck of the stereo and graph cases
# and memcheck of them, within TOTAL seconds.
#
#   TOTAL=170 bash scripts/device-ab.sh new:.devcarry/build/bench/vhx_bench \
#     old:.devcarry/old/vhx_bench alt:.devcarry/alt/vhx_bench
#
# Prints a table of real time (us) per case and run; logs in $OUT/logs.tgz.
# BENCH_FILTER (default '(stereo|graph|linear)/cuda') picks the cases;
# PROFILE adds ncu per-kernel times (below).
set -u
T0=$(date +%s)
TOTAL=${TOTAL:-170}
left() { echo $(( T0 + TOTAL - $(date +%s) )); }
. scripts/device-env.sh
F=${BENCH_FILTER:-'(stereo|graph|linear)/cuda'}
[ $# -ge 1 ] || { echo "usage: $0 tag:binary [tag:binary ...]" >&2; exit 2; }
pack() { pack_logs; echo "=== $* ($(( $(date +%s) - T0 )) s)"; }
nvidia-smi --query-gpu=name,driver_version,clocks.sm,clocks.max.sm --format=csv | tee "$LOG/machine.txt"
tags=()
for run in 1 2; do
  for pair in "$@"; do
    tag=${pair%%:*}$run bin=${pair#*:}
    tags+=("$tag")
    timeout 30 "$bin" --benchmark_filter="$F" --benchmark_min_time=0.05 \
      --benchmark_out="$LOG/bench-$tag.json" --benchmark_out_format=json > "$LOG/bench-$tag.txt" 2>&1
    echo "bench $tag ($bin) rc=$?"
  done
done
table() {
python3 - "$LOG" "${tags[@]}" <<'PY'
import json, sys
log, tags = sys.argv[1], sys.argv[2:]
def load(t):
    try:
        return {b["name"].replace("/manual_time", ""): b["real_time"]
                for b in json.load(open(f"{log}/bench-{t}.json"))["benchmarks"]}
    except (OSError, ValueError, KeyError):
        return {}
runs = {t: load(t) for t in tags}
tags = [t for t in tags if runs[t]]
if not tags:
    sys.exit("no benchmark results")
print("case".ljust(58) + "".join(t.rjust(9) for t in tags))
for k in runs[tags[0]]:
    print(k[:58].ljust(58) + "".join(f"{runs[t][k]:9.1f}" if k in runs[t] else " " * 9 for t in tags))
PY
}
table
pack bench
timeout 40 $B/tests/vhx_tests --gtest_filter='*cuda*:*Cuda*' > "$LOG/vhx_tests.log" 2>&1
echo "vhx_tests (CUDA cases) rc=$?"; tail -2 "$LOG/vhx_tests.log"
timeout 50 $B/tests/vhx_cuda_tests --gtest_filter='*Stereo*:*Scan*' > "$LOG/vhx_cuda_tests.log" 2>&1
echo "vhx_cuda_tests (stereo, scans) rc=$?"; tail -2 "$LOG/vhx_cuda_tests.log"
grep -E "FAILED|Failure" -A6 "$LOG"/vhx_*tests.log | head -30
pack tests
# PROFILE="tag:filter ...": per-kernel times (ncu) of those cases, for the
# binary of that tag.
for pf in ${PROFILE:-}; do
  ptag=${pf%%:*} pfil=${pf#*:}
  for pair in "$@"; do
    [ "${pair%%:*}" = "$ptag" ] && ncu_kernels "$ptag" "${pair#*:}" "$pfil"
  done
done
# PROFILE_DETAIL="tag:filter:kernel_regex ...": where those kernels' time goes.
for pd in ${PROFILE_DETAIL:-}; do
  dtag=${pd%%:*} rest=${pd#*:}; dfil=${rest%%:*} dk=${rest#*:}
  for pair in "$@"; do
    [ "${pair%%:*}" = "$dtag" ] && ncu_detail "$dtag" "${pair#*:}" "$dfil" "$dk"
  done
done
[ -n "${PROFILE:-}${PROFILE_DETAIL:-}" ] && pack profile
r=$(( $(left) - 30 )); [ $r -ge 10 ] || r=1
VHX_TEST_QUICK=1 timeout $r compute-sanitizer --tool racecheck --error-exitcode 9 $B/tests/vhx_tests \
  --gtest_brief=1 --gtest_filter='*Stereo*cuda*:*GraphRules*cuda*' > "$LOG/racecheck-stereo.log" 2>&1
echo "racecheck (stereo, graph) rc=$? (limit $r s)"; tail -2 "$LOG/racecheck-stereo.log"
r=$(( $(left) - 12 )); [ $r -ge 10 ] || r=1
VHX_TEST_QUICK=1 timeout $r compute-sanitizer --tool memcheck --error-exitcode 9 $B/tests/vhx_tests \
  --gtest_brief=1 --gtest_filter='*Stereo*cuda*:*GraphRules*cuda*' > "$LOG/memcheck-core.log" 2>&1
echo "memcheck rc=$? (limit $r s)"; tail -2 "$LOG/memcheck-core.log"
pack done
