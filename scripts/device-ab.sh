#!/usr/bin/env bash
# A short device call that compares benchmark binaries on one GPU, each
# run twice, interleaved (A B C A B C: the spread between a binary's two
# runs is the noise the differences are read against), then checks the
# build in .devcarry/build: its CUDA test cases of vhx_tests, the stereo
# and scan cases of vhx_cuda_tests, racecheck of the stereo and graph cases
# and memcheck of them, within TOTAL seconds.
#
#   TOTAL=170 bash scripts/device-ab.sh new:.devcarry/build/bench/vhx_bench \
#     old:.devcarry/old/vhx_bench alt:.devcarry/alt/vhx_bench@'linear/cuda'
#
# (tag:binary@filter runs only those cases of that binary.)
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
    tag=${pair%%:*}$run bin=${pair#*:} f=$F
    case "$bin" in *@*) f=${bin#*@} bin=${bin%%@*} ;; esac  # tag:binary@filter: its own cases
    tags+=("$tag")
    timeout ${BENCH_RUN_TIMEOUT:-30} "$bin" --benchmark_filter="$f" --benchmark_min_time=0.05 \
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
keys = list(dict.fromkeys(k for t in tags for k in runs[t]))  # every case, first seen first
for k in keys:
    print(k[:58].ljust(58) + "".join(f"{runs[t][k]:9.1f}" if k in runs[t] else " " * 9 for t in tags))
PY
}
table
pack bench
# TEST_BUILDS: the builds whose tests run (default $B); the sanitizers below
# run $B's.
for tb in ${TEST_BUILDS:-$B}; do
  tn=$(basename "$tb")
  timeout ${TEST_TIMEOUT:-40} $tb/tests/vhx_tests --gtest_filter="${TEST_FILTER:-*cuda*:*Cuda*}" > "$LOG/vhx_tests-$tn.log" 2>&1
  echo "$tb vhx_tests (CUDA cases) rc=$?"; tail -2 "$LOG/vhx_tests-$tn.log"
  timeout ${TEST_TIMEOUT:-50} $tb/tests/vhx_cuda_tests --gtest_filter="${CUDA_TEST_FILTER:-*Stereo*:*Scan*}" > "$LOG/vhx_cuda_tests-$tn.log" 2>&1
  echo "$tb vhx_cuda_tests rc=$?"; tail -2 "$LOG/vhx_cuda_tests-$tn.log"
  grep -E "FAILED|Failure" -A6 "$LOG"/vhx_*tests-$tn.log | head -30
done
pack tests
# PROFILE="tag:filter ...": per-kernel times (ncu) of those cases, for the
# binary of that tag.
for pf in ${PROFILE:-}; do
  ptag=${pf%%:*} pfil=${pf#*:}
  for pair in "$@"; do
    pb=${pair#*:}
    [ "${pair%%:*}" = "$ptag" ] && ncu_kernels "$ptag" "${pb%%@*}" "$pfil"
  done
done
# PROFILE_DETAIL="tag:filter:kernel_regex ...": where those kernels' time goes.
for pd in ${PROFILE_DETAIL:-}; do
  dtag=${pd%%:*} rest=${pd#*:}; dfil=${rest%%:*} dk=${rest#*:}
  for pair in "$@"; do
    pb=${pair#*:}
    [ "${pair%%:*}" = "$dtag" ] && ncu_detail "$dtag" "${pb%%@*}" "$dfil" "$dk"
  done
done
[ -n "${PROFILE:-}${PROFILE_DETAIL:-}" ] && pack profile
# SANITIZE="tool:binary:gtest_filter ..." (default: racecheck, then memcheck,
# of $B's stereo and graph CUDA cases); each gets an equal share of the time
# left (less 12 s), at most SAN_LIMIT s.
SANITIZE=${SANITIZE:-"racecheck:$B/tests/vhx_tests:*Stereo*cuda*:*GraphRules*cuda* memcheck:$B/tests/vhx_tests:*Stereo*cuda*:*GraphRules*cuda*"}
set -f; set -- $SANITIZE; set +f
n=$#
for sp in "$@"; do
  tool=${sp%%:*} rest=${sp#*:}; sbin=${rest%%:*} sfil=${rest#*:}
  r=$(( ($(left) - 12) / n )); n=$(( n - 1 ))
  [ $r -le ${SAN_LIMIT:-600} ] || r=${SAN_LIMIT:-600}; [ $r -ge 10 ] || r=1
  sname=$tool-$(basename "$(dirname "$(dirname "$sbin")")")-$(basename "$sbin")
  VHX_TEST_QUICK=1 timeout $r compute-sanitizer --tool $tool --error-exitcode 9 "$sbin" \
    --gtest_brief=1 --gtest_filter="$sfil" > "$LOG/$sname.log" 2>&1
  echo "$tool $sbin $sfil rc=$? (limit $r s)"; tail -2 "$LOG/$sname.log"
  pack_logs
done
pack done
