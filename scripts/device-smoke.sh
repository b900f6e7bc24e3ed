#!/usr/bin/env bash
# A device call's first step: the graph pipelines' CUDA tests of build $B,
# within a short limit, so that a hang or a failure shows before the
# benchmarks run. Log in $OUT/smoke.log.
set -u
OUT=${OUT:-/tmp/vhx-out}
B=${B:-.devcarry/build}
mkdir -p "$OUT"
# The real frames of the pipelines' test (and the benchmark library), as
# device-env.sh sets them for the other device scripts.
export VHX_BENCH_INPUTS=${VHX_BENCH_INPUTS:-$PWD/.devcarry/bench-inputs}
export LD_LIBRARY_PATH=$PWD/.devcarry/lib:${LD_LIBRARY_PATH:-}
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader
timeout ${SMOKE_TIMEOUT:-90} "$B/tests/vhx_cuda_tests" \
  --gtest_filter="${SMOKE_FILTER:-*BothGraphPipelines*:*FrameUnderCudaGraph*:*TooFewEdges*:*InPlace*}" \
  > "$OUT/smoke.log" 2>&1
rc=$?
echo "smoke $B rc=$rc"
grep -E "^\[  (PASSED|FAILED) |OK \]|FAILED|Failure|note" "$OUT/smoke.log" | head -30
exit $rc
