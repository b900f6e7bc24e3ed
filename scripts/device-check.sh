#!/usr/bin/env bash
# Runs on the GPU machine: the GPU tests, the Python module's tests,
# compute-sanitizer (memcheck and racecheck on a subset), the CPU-vs-CUDA soak
# and the benchmarks, from a build made elsewhere (carried in .devcarry/).
# Logs go to $OUT. Each step is time-boxed; set SKIP_<STEP>=1 to leave one out.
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
} 2>&1 | tee "$OUT/machine.txt"
step tests
timeout ${TEST_TIMEOUT:-200} $B/tests/vhx_tests --gtest_brief=1 > "$OUT/tests-core.log" 2>&1; echo "vhx_tests rc=$?"
tail -3 "$OUT/tests-core.log"
timeout ${TEST_TIMEOUT:-200} $B/tests/vhx_cuda_tests --gtest_brief=1 > "$OUT/tests-cuda.log" 2>&1; echo "vhx_cuda_tests rc=$?"
tail -3 "$OUT/tests-cuda.log"
grep -E "FAILED|Failure" -A6 "$OUT/tests-core.log" "$OUT/tests-cuda.log" | head -60
if [ "${SKIP_PYTHON:-0}" = 0 ]; then
  step python
  timeout 150 bash scripts/device-python.sh; echo "python rc=$?"
fi
if [ "${SKIP_SANITIZER:-0}" = 0 ]; then
  step memcheck
  VHX_TEST_QUICK=1 timeout ${MEMCHECK_TIMEOUT:-150} compute-sanitizer --tool memcheck --leak-check full --error-exitcode 9 \
    $B/tests/vhx_cuda_tests --gtest_brief=1 --gtest_filter="${MEMCHECK_FILTER:--*TwoGigabytes*}" > "$OUT/memcheck-cuda.log" 2>&1; echo "memcheck cuda rc=$?"
  tail -3 "$OUT/memcheck-cuda.log"
  VHX_TEST_QUICK=1 timeout ${MEMCHECK_TIMEOUT:-150} compute-sanitizer --tool memcheck --error-exitcode 9 \
    $B/tests/vhx_tests --gtest_brief=1 --gtest_filter='*cuda*:GuidanceCuda*' > "$OUT/memcheck-core.log" 2>&1; echo "memcheck core (incl. stereo) rc=$?"
  tail -3 "$OUT/memcheck-core.log"
  step racecheck
  VHX_TEST_QUICK=1 timeout ${RACECHECK_TIMEOUT:-150} compute-sanitizer --tool racecheck --error-exitcode 9 \
    $B/tests/vhx_cuda_tests --gtest_brief=1 --gtest_filter="${RACECHECK_FILTER:--*TwoGigabytes*:*Threads*}" > "$OUT/racecheck-cuda.log" 2>&1; echo "racecheck rc=$?"
  tail -3 "$OUT/racecheck-cuda.log"
fi
if [ "${SKIP_SOAK:-0}" = 0 ]; then
  step soak
  timeout ${SOAK_TIMEOUT:-300} $B/vhx_soak --cases ${SOAK_CASES:-10000} --minutes ${SOAK_MINUTES:-2} \
    --phase1-seconds ${SOAK_PHASE1_SECONDS:-0} \
    > "$OUT/soak.log" 2>&1; echo "soak rc=$?"
  grep -E "^phase|DIFF|vhx_soak" "$OUT/soak.log" | head -20
  tail -2 "$OUT/soak.log"
fi
if [ "${SKIP_BENCH:-0}" = 0 ]; then
  step bench
  timeout ${BENCH_TIMEOUT:-200} $B/bench/vhx_bench --benchmark_filter="${BENCH_FILTER:-cuda}" --benchmark_min_time=${BENCH_MIN_TIME:-0.1} \
    --benchmark_out="$OUT/bench.json" --benchmark_out_format=json > "$OUT/bench.txt" 2>&1; echo "bench rc=$?"
  grep -E "cuda|gpu:" "$OUT/bench.txt" | cut -c1-140
fi
step done
