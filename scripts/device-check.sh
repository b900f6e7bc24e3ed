#!/usr/bin/env bash
# Runs on the GPU machine: the GPU tests, compute-sanitizer (memcheck and
# racecheck) and the benchmarks, from a build made elsewhere (carried in
# .devcarry/). Logs go to $OUT.
set -u
OUT=${OUT:-/tmp/vhx-out}
mkdir -p "$OUT"
B=.devcarry/build
export LD_LIBRARY_PATH=$PWD/.devcarry/lib:${LD_LIBRARY_PATH:-}
export VHX_BENCH_INPUTS=$PWD/.devcarry/bench-inputs
step() { echo "=== $* ($(date +%T))"; }
{
  step machine
  nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.sm,clocks.max.sm --format=csv
  nvcc --version | tail -2
  compute-sanitizer --version | head -1
} 2>&1 | tee "$OUT/machine.txt"
step tests
timeout 300 $B/tests/vhx_tests --gtest_brief=1 > "$OUT/tests-core.log" 2>&1; echo "vhx_tests rc=$?"
tail -3 "$OUT/tests-core.log"
timeout 300 $B/tests/vhx_cuda_tests --gtest_brief=1 > "$OUT/tests-cuda.log" 2>&1; echo "vhx_cuda_tests rc=$?"
tail -3 "$OUT/tests-cuda.log"
grep -E "FAILED|Failure" -A5 "$OUT/tests-core.log" "$OUT/tests-cuda.log" | head -40
if [ "${SKIP_SANITIZER:-0}" = 0 ]; then
  step memcheck
  VHX_TEST_QUICK=1 timeout 400 compute-sanitizer --tool memcheck --leak-check full --error-exitcode 9 \
    $B/tests/vhx_cuda_tests --gtest_brief=1 --gtest_filter=-*TwoGigabytes* > "$OUT/memcheck-cuda.log" 2>&1; echo "memcheck cuda rc=$?"
  tail -4 "$OUT/memcheck-cuda.log"
  VHX_TEST_QUICK=1 timeout 300 compute-sanitizer --tool memcheck --error-exitcode 9 \
    $B/tests/vhx_tests --gtest_brief=1 --gtest_filter='*cuda*:GuidanceCuda*' > "$OUT/memcheck-core.log" 2>&1; echo "memcheck core rc=$?"
  tail -4 "$OUT/memcheck-core.log"
  step racecheck
  VHX_TEST_QUICK=1 timeout 400 compute-sanitizer --tool racecheck --error-exitcode 9 \
    $B/tests/vhx_cuda_tests --gtest_brief=1 --gtest_filter=-*TwoGigabytes*:*Threads* > "$OUT/racecheck-cuda.log" 2>&1; echo "racecheck rc=$?"
  tail -4 "$OUT/racecheck-cuda.log"
fi
if [ "${SKIP_PYTHON:-0}" = 0 ]; then
  step python
  timeout 240 bash scripts/device-python.sh; echo "python rc=$?"
fi
if [ "${SKIP_SOAK:-0}" = 0 ]; then
  step soak
  timeout ${SOAK_TIMEOUT:-300} $B/vhx_soak --cases ${SOAK_CASES:-10000} --minutes ${SOAK_MINUTES:-2} \
    > "$OUT/soak.log" 2>&1; echo "soak rc=$?"
  grep -E "^phase|DIFF|vhx_soak" "$OUT/soak.log" | head -20
  if [ "${SKIP_SANITIZER:-0}" = 0 ]; then
    timeout 200 compute-sanitizer --tool memcheck --error-exitcode 9 $B/vhx_soak --cases 40 \
      --minutes 0.2 --max-side 300 > "$OUT/soak-memcheck.log" 2>&1; echo "soak memcheck rc=$?"
    tail -3 "$OUT/soak-memcheck.log"
  fi
fi
if [ "${SKIP_BENCH:-0}" = 0 ]; then
  step bench
  timeout 400 $B/bench/vhx_bench --benchmark_filter="${BENCH_FILTER:-.}" --benchmark_min_time=${BENCH_MIN_TIME:-0.3} \
    --benchmark_out="$OUT/bench.json" --benchmark_out_format=json > /tmp/bench.txt 2>&1; echo "bench rc=$?"
  grep -E "cuda|gpu:" /tmp/bench.txt | cut -c1-150
fi
if [ "${SKIP_NCU:-0}" = 0 ]; then
  step ncu
  for f in ${NCU_CASES:-'graph/cuda/kitti1242x375/kp600/R20/manual_time' 'graph/cuda/kitti1242x375/lidar5/R20/manual_time' 'linear/cuda/kitti1242x375/kp600/tiles8,16/manual_time' 'graph/cuda/teddy450x375/kp560/R8/manual_time'}; do
    name=$(echo "$f" | tr '/,' '__')
    timeout 120 ncu --clock-control none --metrics gpu__time_duration.sum --print-summary per-kernel \
      $B/bench/vhx_bench --benchmark_filter="^$f\$" --benchmark_min_time=0.001 > "/tmp/ncu-$name.txt" 2>&1
    echo "--- $f" | tee -a "$OUT/ncu.txt"
    awk '/^  [a-zA-Z].*Invocations/ {n=$0; sub(/\(.*/, "", n); gsub(/^ +/, "", n)} /gpu__time_duration.sum/ {print substr(n, 1, 60), $3, $4, $5}' "/tmp/ncu-$name.txt" | tee -a "$OUT/ncu.txt"
  done
fi
step done
