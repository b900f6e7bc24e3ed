#!/usr/bin/env bash
# Runs on the GPU machine: the GPU tests, the Python module's tests,
# compute-sanitizer (memcheck and racecheck on a subset), the CPU-vs-CUDA soak
# and the benchmarks, from a build made elsewhere (carried in .devcarry/).
# Logs go to $LOG, packed into $OUT/logs.tgz. Each step is time-boxed; set SKIP_<STEP>=1 to leave one out.
set -u
. scripts/device-env.sh
step() { pack_logs; echo "=== $* ($(date +%T))"; }
{
  step machine
  nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.sm,clocks.max.sm --format=csv
  nvcc --version | tail -2
} 2>&1 | tee "$LOG/machine.txt"
if [ "${SKIP_TESTS:-0}" = 0 ]; then
  step tests
  for t in vhx_tests vhx_cuda_tests; do
    timeout ${TEST_TIMEOUT:-200} $B/tests/$t > "$LOG/$t.log" 2>&1; echo "$t rc=$?"
    echo "  $(grep -c '^\[       OK \]' "$LOG/$t.log") ok, $(grep -c '^\[  FAILED  \]' "$LOG/$t.log") failed lines, $(grep -c '^\[  SKIPPED \]' "$LOG/$t.log") skipped; last: $(grep '^\[ RUN' "$LOG/$t.log" | tail -1)"
    tail -2 "$LOG/$t.log"
  done
  grep -E "FAILED|Failure" -A6 "$LOG/vhx_tests.log" "$LOG/vhx_cuda_tests.log" | head -60
fi
if [ "${SKIP_PYTHON:-0}" = 0 ]; then
  step python
  OUT=$LOG timeout 150 bash scripts/device-python.sh; echo "python rc=$?"
fi
if [ "${SKIP_SANITIZER:-0}" = 0 ]; then
  step memcheck
  VHX_TEST_QUICK=1 timeout ${MEMCHECK_TIMEOUT:-150} compute-sanitizer --tool memcheck --leak-check full --error-exitcode 9 \
    $B/tests/vhx_cuda_tests --gtest_brief=1 --gtest_filter="${MEMCHECK_FILTER:--*TwoGigabytes*}" > "$LOG/memcheck-cuda.log" 2>&1; echo "memcheck cuda rc=$?"
  tail -3 "$LOG/memcheck-cuda.log"
  VHX_TEST_QUICK=1 timeout ${MEMCHECK_TIMEOUT:-150} compute-sanitizer --tool memcheck --error-exitcode 9 \
    $B/tests/vhx_tests --gtest_brief=1 --gtest_filter='*cuda*:GuidanceCuda*' > "$LOG/memcheck-core.log" 2>&1; echo "memcheck core (incl. stereo) rc=$?"
  tail -3 "$LOG/memcheck-core.log"
  step racecheck
  VHX_TEST_QUICK=1 timeout ${RACECHECK_TIMEOUT:-150} compute-sanitizer --tool racecheck --error-exitcode 9 \
    $B/tests/vhx_cuda_tests --gtest_brief=1 --gtest_filter="${RACECHECK_FILTER:--*TwoGigabytes*:*Threads*}" > "$LOG/racecheck-cuda.log" 2>&1; echo "racecheck rc=$?"
  tail -3 "$LOG/racecheck-cuda.log"
fi
if [ "${SKIP_SOAK:-0}" = 0 ]; then
  step soak
  timeout ${SOAK_TIMEOUT:-300} $B/vhx_soak --cases ${SOAK_CASES:-10000} --minutes ${SOAK_MINUTES:-2} \
    --phase1-seconds ${SOAK_PHASE1_SECONDS:-0} \
    > "$LOG/soak.log" 2>&1; echo "soak rc=$?"
  grep -E "^phase|DIFF|vhx_soak" "$LOG/soak.log" | head -20
  tail -2 "$LOG/soak.log"
fi
if [ "${SKIP_DATASET:-0}" = 0 ]; then
  step dataset
  timeout ${DATASET_TIMEOUT:-120} scripts/bench-dataset.sh $B/vhx .devcarry/bench-inputs ${DATASET_FRAMES:-3000} /tmp/vhx-dataset 2>&1 | tee "$LOG/dataset.log"
  rm -rf /tmp/vhx-dataset
fi
if [ "${SKIP_BENCH:-0}" = 0 ]; then
  step bench
  # Which GPU the benchmark binary sees (its header), and how many CUDA cases it registered.
  $B/bench/vhx_bench --benchmark_filter=guidance/cpu/downsample_nearest --benchmark_min_time=0.01 2>&1 | grep -E "^gpu|^vhx" | head -3
  echo "cuda cases: $($B/bench/vhx_bench --benchmark_list_tests --benchmark_filter=cuda 2>/dev/null | wc -l)"
  timeout ${BENCH_TIMEOUT:-200} $B/bench/vhx_bench --benchmark_filter="${BENCH_FILTER:-cuda}" --benchmark_min_time=${BENCH_MIN_TIME:-0.1} \
    --benchmark_out="$LOG/bench.json" --benchmark_out_format=json > "$LOG/bench.txt" 2>&1; echo "bench rc=$?"
  grep -E "cuda|gpu:" "$LOG/bench.txt" | cut -c1-140
  if [ -x .devcarry/old/vhx_bench ]; then  # an earlier build, for a same-machine comparison
    step bench-old
    timeout ${BENCH_TIMEOUT:-200} .devcarry/old/vhx_bench --benchmark_filter="${BENCH_OLD_FILTER:-${BENCH_FILTER:-cuda}}" \
      --benchmark_min_time=${BENCH_MIN_TIME:-0.1} --benchmark_out="$LOG/bench-old.json" \
      --benchmark_out_format=json > "$LOG/bench-old.txt" 2>&1; echo "bench-old rc=$?"
    grep -E "cuda|gpu:" "$LOG/bench-old.txt" | cut -c1-140
  fi
fi
if [ "${SKIP_PROFILE:-1}" = 0 ]; then
  # Per-kernel times (ncu) of a few calls of each profiled case, new build and
  # (when carried) the earlier one.
  step profile
  for pair in "new:$B/bench/vhx_bench" "old:.devcarry/old/vhx_bench"; do
    tag=${pair%%:*}; bin=${pair#*:}
    [ -x "$bin" ] || continue
    for f in ${PROFILE_FILTERS:-graph/cuda/kitti1242x375/kp600/R20/manual_time$ graph/cuda/kitti1242x375/lidar5/R8/manual_time$ graph/cuda/kitti1242x375/kp600/R20/batch64/manual_time$ linear/cuda/kitti1242x375/kp600/tiles8,16/manual_time$}; do
      ncu_kernels "$tag" "$bin" "$f"
    done
  done
fi
if [ "${SOAK_BACKGROUND:-0}" = 1 ]; then
  # The soak detached, to outlive this command on a machine kept warm for the
  # next one, which collects it with SOAK_COLLECT=1 (/tmp/vhx-soak.log).
  step soak-background
  # SOAK_THREADS: phase 1's CPU threads (default all cores; fewer leaves cores
  # to what this machine runs beside it).
  # SOAK_CONCURRENT=1: phase 2 beside phase 1 (vhx_soak --concurrent).
  setsid nohup $B/vhx_soak --cases ${SOAK_CASES:-10000} --minutes ${SOAK_MINUTES:-10} \
    --phase1-seconds ${SOAK_PHASE1_SECONDS:-0} --threads ${SOAK_THREADS:-0} \
    $([ "${SOAK_CONCURRENT:-0}" = 1 ] && echo --concurrent) \
    > /tmp/vhx-soak.log 2>&1 < /dev/null &
  echo "soak started in the background, pid $!"
fi
if [ "${SOAK_COLLECT:-0}" = 1 ]; then
  step soak-collect
  if [ ! -f /tmp/vhx-soak.log ]; then
    echo "no background soak on this machine (a fresh one)"
  else
    # SOAK_DEADLINE: the epoch second to stop waiting at (default: 540 s from now).
    deadline=${SOAK_DEADLINE:-$(( $(date +%s) + 540 ))}
    while pgrep -x vhx_soak > /dev/null && [ "$(date +%s)" -lt "$deadline" ]; do sleep 5; done
    pgrep -x vhx_soak > /dev/null && echo "soak still running; its log so far:"
    cp /tmp/vhx-soak.log "$LOG/soak.log"
    grep -E "^phase|DIFF|vhx_soak|memory" /tmp/vhx-soak.log | head -30
    tail -3 /tmp/vhx-soak.log
  fi
fi
step done
