#!/usr/bin/env bash
# The next device call (bench/README.md, "The next call"), within CALL_S
# seconds (default 500), on what scripts/device-next-build.sh builds, in
# this order: main's whole CUDA suite (the 2 GB case included) and the
# CUDA cases of vhx_tests; the data-set A/B of the two tools (and the CPU
# backend); main's benchmarks (twice) and stamps' stage times (once); a
# short soak (2,000 cases, phase 2 beside them); memcheck over
# vhx_cuda_tests and racecheck of the graph and Lin 3D kernels; ncu of
# main's graph and Lin 3D kernels; the Python tests. Each step runs only
# while time is left.
set -u
CALL_S=${CALL_S:-500}
export OUT=${OUT:-/tmp/vhx-out}
source scripts/device-env.sh
left() { echo $(( CALL_S - SECONDS )); }
nvidia-smi --query-gpu=name,driver_version,clocks.sm,clocks.max.sm --format=csv | tee "$LOG/machine.txt"
M=.devcarry/main
cap() { local l=$(( $(left) - 5 )); echo $(( l < $1 ? (l > 1 ? l : 1) : $1 )); }  # a step's timeout
# The CUDA suites first: they compare the kernels with the CPU reference,
# which has changed since they last ran on a GPU.
if [ "$(left)" -gt 30 ]; then
  timeout "$(cap 90)" $M/tests/vhx_cuda_tests --gtest_brief=1 > "$OUT/main-cuda.log" 2>&1
  echo "main vhx_cuda_tests rc=$?"; grep -E "^\[  (PASSED|FAILED) |tests ran" "$OUT/main-cuda.log"
  grep -E "Failure" -A6 "$OUT/main-cuda.log" | head -30
fi
if [ "$(left)" -gt 20 ]; then
  timeout "$(cap 40)" $M/tests/vhx_tests --gtest_brief=1 --gtest_filter='*cuda*:*Cuda*:Math.*' > "$OUT/main-tests.log" 2>&1
  echo "main vhx_tests (CUDA and Math cases) rc=$?"; grep -E "^\[  (PASSED|FAILED) |tests ran" "$OUT/main-tests.log"
fi
pack_logs
# The data-set A/B of the two tools (and the CPU backend).
[ "$(left)" -gt 60 ] && timeout 45 bash scripts/device-dataset-ab.sh .devcarry/bench-inputs 1500 \
  old:.devcarry/cli/old/vhx new:.devcarry/cli/new/vhx 2>&1 | tee "$OUT/dataset-ab.txt"
pack_logs
GF='graph/cuda/(teddy450x375/kp560/R8|kitti1242x375/(kp600/R20|lidar5/R8|lidar5/R20|lidar1/R8))(/cuda-graph)?/(fused|staged)/manual|graph/cuda/kitti1242x375/lidar5/R8/batch64/manual|graph/cuda/kitti1242x375/kp600/R20/batch(64|256)(/staged)?/manual|linear/cuda/kitti1242x375/(kp600|lidar5)/tiles8,16(/batch64)?/manual'
SF='graph/cuda/(teddy450x375/kp560/R8|kitti1242x375/(kp600/R20|lidar5/R8|lidar1/R8))/fused/manual'
# Run 1, the stamps, then run 2 where time is left (a short call gets one
# interleaved round and the stage times).
for run in 1 2; do
  [ "$(left)" -gt $(( run == 1 ? 30 : 90 )) ] && timeout 20 $M/bench/vhx_bench --benchmark_filter="$GF" \
    --benchmark_min_time=0.05 2>/dev/null | grep -E "^(graph|linear)" |
    awk -v t=main$run '{print t, $1, $2, $3}' | tee -a "$LOG/bench.txt"
  [ "$run" = 1 ] && [ "$(left)" -gt 25 ] && timeout 20 .devcarry/stamps/bench/vhx_bench --benchmark_filter="$SF" \
    --benchmark_min_time=0.05 2>/dev/null | grep -E "^graph" | tee -a "$LOG/stamps.txt"
  pack_logs
done
# A short soak: 2,000 random cases against the CPU reference, with phase 2
# (1 minute of random frames through one workspace) beside them.
if [ -x .devcarry/soak/vhx_soak ] && [ "$(left)" -gt 150 ]; then
  timeout 90 .devcarry/soak/vhx_soak --cases 2000 --minutes 1 --concurrent --threads 14 > "$LOG/soak.log" 2>&1
  echo "soak rc=$?"; grep -E "^phase|vhx_soak:" "$LOG/soak.log" | head -6
fi
# The pinned-memory test pins memory twice on purpose, and another test
# plants an API error: memcheck's API-error reports are off.
if [ "$(left)" -gt 120 ]; then
  VHX_TEST_QUICK=1 timeout 50 compute-sanitizer --tool memcheck --report-api-errors no --error-exitcode 9 \
    $M/tests/vhx_cuda_tests --gtest_brief=1 --gtest_filter='-*TwoGigabytes*' > "$LOG/memcheck.log" 2>&1
  echo "memcheck rc=$?"; grep -E "ERROR SUMMARY" "$LOG/memcheck.log"
fi
if [ "$(left)" -gt 170 ]; then
  # (The two block-a-frame tests took 5 and 30 s under racecheck on an
  # H200, twenty-eighth session.)
  VHX_TEST_QUICK=1 timeout 120 compute-sanitizer --tool racecheck --error-exitcode 9 $M/tests/vhx_cuda_tests \
    --gtest_brief=1 --gtest_filter='*BothGraphPipelines*:*DenseFramesAtEvery*:*ManyEdges*:*ABlockAFrame*:*LinearFused*:*LinearWarp*' > "$LOG/racecheck.log" 2>&1
  echo "racecheck rc=$?"; grep -E "RACECHECK SUMMARY" "$LOG/racecheck.log"
fi
pack_logs
for f in graph/cuda/teddy450x375/kp560/R8/fused/manual graph/cuda/kitti1242x375/kp600/R20/fused/manual \
  graph/cuda/kitti1242x375/lidar5/R8/fused/manual 'linear/cuda/kitti1242x375/kp600/tiles8,16/manual'; do
  [ "$(left)" -gt 80 ] && PROFILE_TIMEOUT=25 ncu_kernels main $M/bench/vhx_bench "$f"
done
pack_logs
l=$(( $(left) - 3 )); [ "$l" -gt 20 ] && B=.devcarry/py timeout "$l" bash scripts/device-python.sh
pack_logs
exit 0
