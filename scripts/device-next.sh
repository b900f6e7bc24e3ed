#!/usr/bin/env bash
# The next device call (bench/README.md, "The next call"), within CALL_S
# seconds (default 570): ownearly's smoke tests, main's whole CUDA suite
# (before any benchmark), the Lin 3D tests of lin/div (and lin/skip where
# carried), then the pending fused-kernel changes (own, ownearly, and
# ownstamps where carried) and lindiv against main, ownearly's whole suite,
# sanitizers, the data-set A/B of two vhx tools (.devcarry/cli, where
# carried) and the Python tests. Shorter calls leave out, in turn, the
# stamps build (CALL_S < 450), then own and linskip (< 300); below 200 only
# main's whole CUDA suite and the Python tests, then, while time is left,
# ownearly's smoke tests, lindiv's Lin 3D tests, one pair of benchmark runs
# and the data-set A/B. Needs
# what scripts/device-next-build.sh builds; the sixteenth session carried .devcarry/{main,own,ownearly,lin,lib,
# bench-inputs,py,cli} (57 MiB: lin/skip and ownstamps left out).
set -u
CALL_S=${CALL_S:-570}  # the whole call ends within this
export OUT=${OUT:-/tmp/vhx-out}
SF='*BothGraphPipelines*:*ManyEdges*:*TooFewEdges*:*InPlace*:*FrameUnderCudaGraph*'
GF='graph/cuda/(teddy450x375/kp560/R8|kitti1242x375/(kp600/R20|lidar5/R8|lidar5/R20|lidar1/R8))(/cuda-graph)?/fused/manual'
export LD_LIBRARY_PATH=$PWD/.devcarry/lib:${LD_LIBRARY_PATH:-} VHX_BENCH_INPUTS=$PWD/.devcarry/bench-inputs
if [ "$CALL_S" -lt 200 ]; then
  # The least that says whether main is sound as one binary (its whole CUDA
  # suite, then the Python tests), then, each while time is left, whether
  # ownearly and lindiv may land (their tests, one interleaved pair of
  # benchmark runs against main) and the data-set A/B.
  left() { echo $(( CALL_S - SECONDS )); }
  timeout 60 .devcarry/main/tests/vhx_cuda_tests --gtest_filter='-*TwoGigabytes*' > "$OUT/main-cuda.log" 2>&1
  echo "main vhx_cuda_tests rc=$?"; grep -E "^\[  (PASSED|FAILED|SKIPPED) |tests ran" "$OUT/main-cuda.log"
  grep -E "Failure" -A6 "$OUT/main-cuda.log" | head -30
  l=$(left); [ "$l" -gt 75 ] && l=75
  [ "$l" -gt 20 ] && B=.devcarry/py timeout "$l" bash scripts/device-python.sh
  [ "$(left)" -gt 35 ] && SMOKE_FILTER="$SF" SMOKE_TIMEOUT=30 B=.devcarry/ownearly bash scripts/device-smoke.sh
  [ "$(left)" -gt 20 ] && timeout 20 .devcarry/lin/div/tests/vhx_cuda_tests --gtest_filter='*Linear*' 2>&1 | tail -3
  for run in 1 2; do
    for p in "main:$GF|linear/cuda" "ownearly:$GF" "lin/div:linear/cuda"; do
      [ "$(left)" -gt 22 ] || continue
      timeout 20 .devcarry/${p%%:*}/bench/vhx_bench --benchmark_filter="${p#*:}" --benchmark_min_time=0.05 \
        2>/dev/null | grep -E "^(graph|linear)" | awk -v t="${p%%:*}$run" '{print t, $1, $2, $3}'
    done
  done
  l=$(( $(left) - 3 ))
  [ "$l" -gt 15 ] && [ -x .devcarry/cli/new/vhx ] && timeout "$l" bash scripts/device-dataset-ab.sh \
    .devcarry/bench-inputs 600 old:.devcarry/cli/old/vhx new:.devcarry/cli/new/vhx
  exit 0
fi
SMOKE_FILTER="$SF" SMOKE_TIMEOUT=50 B=.devcarry/ownearly bash scripts/device-smoke.sh
# main's whole CUDA suite next (the pinned host path among it; main has never
# run as one binary on a GPU), before any benchmark; later, the data-set A/B
# of two vhx tools (.devcarry/cli).
EXTRA=0
timeout 100 .devcarry/main/tests/vhx_cuda_tests --gtest_filter='-*TwoGigabytes*' > "$OUT/main-cuda.log" 2>&1
echo "main vhx_cuda_tests rc=$?"; grep -E "^\[  (PASSED|FAILED|SKIPPED) |tests ran" "$OUT/main-cuda.log"
grep -E "Failure" -A6 "$OUT/main-cuda.log" | head -30
timeout 60 .devcarry/main/tests/vhx_tests --gtest_filter='*cuda*:*Cuda*' > "$OUT/main-tests.log" 2>&1
echo "main vhx_tests (CUDA cases) rc=$?"; grep -E "^\[  (PASSED|FAILED) |tests ran" "$OUT/main-tests.log"
[ -x .devcarry/cli/new/vhx ] && EXTRA=45
O="stereo/cuda|$GF|graph/cuda/kitti1242x375/kp600/R20/batch256"
# Short calls leave out the stamps build (a diagnostic).
STAMPS=()
[ "$CALL_S" -ge 450 ] && STAMPS=("ownstamps:.devcarry/ownstamps/bench/vhx_bench@$GF")
# Shorter still: only main, ownearly and lindiv.
OWN=() SKIP=()
[ "$CALL_S" -ge 300 ] && [ -x .devcarry/own/bench/vhx_bench ] && OWN=("own:.devcarry/own/bench/vhx_bench@$O")
[ "$CALL_S" -ge 300 ] && [ -x .devcarry/lin/skip/bench/vhx_bench ] && SKIP=("linskip:.devcarry/lin/skip/bench/vhx_bench@linear/cuda")
[ -x .devcarry/ownstamps/bench/vhx_bench ] || STAMPS=()
for v in skip:vhx_cuda_tests div:vhx_cuda_tests div:vhx_tests; do
  d=.devcarry/lin/${v%%:*} t=${v#*:}
  [ -x "$d/tests/$t" ] || continue
  timeout 40 $d/tests/$t --gtest_filter='*Linear*:Math.*' > "$OUT/lin-${v/:/-}.log" 2>&1
  echo "lin $v *Linear* rc=$?"; tail -1 "$OUT/lin-${v/:/-}.log"; grep -E "FAILED|Failure" -A5 "$OUT/lin-${v/:/-}.log" | head -20
done
BENCH_FILTER="stereo/cuda|linear/cuda|$GF|graph/cuda/kitti1242x375/kp600/R20/batch256" TOTAL=$(( CALL_S - SECONDS - 60 - EXTRA )) \
  B=.devcarry/ownearly TEST_BUILDS=".devcarry/ownearly" CUDA_TEST_FILTER='-*TwoGigabytes*' \
  TEST_TIMEOUT=70 SAN_LIMIT=35 \
  SANITIZE="racecheck:.devcarry/ownearly/tests/vhx_cuda_tests:*BothGraphPipelines*:*ManyEdges* memcheck:.devcarry/ownearly/tests/vhx_cuda_tests:*ManyEdges*:*TooFew*:*InPlace* racecheck:.devcarry/lin/div/tests/vhx_cuda_tests:*LinearFused* memcheck:.devcarry/main/tests/vhx_cuda_tests:*Pinned*" \
  bash scripts/device-ab.sh main:.devcarry/main/bench/vhx_bench "${OWN[@]}" \
  ownearly:.devcarry/ownearly/bench/vhx_bench@"$O" "${SKIP[@]}" lindiv:.devcarry/lin/div/bench/vhx_bench@'linear/cuda' \
  "${STAMPS[@]}"
if [ "$EXTRA" -gt 0 ]; then
  timeout 45 bash scripts/device-dataset-ab.sh .devcarry/bench-inputs 1500 \
    old:.devcarry/cli/old/vhx new:.devcarry/cli/new/vhx 2>&1 | tee "$OUT/dataset-ab.txt"
fi
# Python last, in what is left.
left=$(( CALL_S - SECONDS )); [ $left -gt 20 ] && B=.devcarry/py timeout $left bash scripts/device-python.sh
