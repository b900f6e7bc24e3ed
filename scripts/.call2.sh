set -u
export OUT=${OUT:-/tmp/vhx-out}
source scripts/device-env.sh
M=.devcarry/main
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader
timeout 100 $M/tests/vhx_cuda_tests --gtest_brief=1 > $OUT/cuda.log 2>&1; echo "vhx_cuda_tests rc=$?"; grep -E "^\[  (PASSED|FAILED) " $OUT/cuda.log; grep -E "Failure" -A8 $OUT/cuda.log | head -40
timeout 40 $M/tests/vhx_tests --gtest_brief=1 --gtest_filter='*cuda*:*Cuda*:Math.*' > $OUT/tests.log 2>&1; echo "vhx_tests rc=$?"; grep -E "^\[  (PASSED|FAILED) " $OUT/tests.log; grep -E "Failure" -A8 $OUT/tests.log | head -20
F='graph/cuda/(teddy450x375/kp560/R8(/staged|/batch64)?|kitti1242x375/(kp600/R20(/staged|/batch16|/batch64|/batch256|/thrust-sort)?|lidar5/R8(/staged|/thrust-sort)?|lidar5/R20(/staged)?|lidar1/R8(/staged)?))/manual'
for run in 1 2; do for t in oldtail main; do
  timeout 40 .devcarry/$t/bench/vhx_bench --benchmark_filter="$F" --benchmark_min_time=0.05 2>/dev/null | grep -E "^graph" | awk -v t=$t$run '{print t, $1, $2, $3}'
done; done | tee $OUT/ab.txt
VHX_TEST_QUICK=1 timeout 60 compute-sanitizer --tool racecheck --error-exitcode 9 $M/tests/vhx_cuda_tests --gtest_brief=1 --gtest_filter='*BothGraphPipelines*:*ManyEdges*' > $OUT/racecheck.log 2>&1; echo "racecheck rc=$?"; grep -E "RACECHECK SUMMARY" $OUT/racecheck.log
