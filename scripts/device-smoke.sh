#!/usr/bin/env bash
# A device call's first step: the graph pipelines' CUDA tests of build $B,
# within a short limit, so that a hang or a failure shows before the
# benchmarks run. Log in $OUT/smoke.log.
set -u
OUT=${OUT:-/tmp/vhx-out}
B=${B:-.devcarry/build}
mkdir -p "$OUT"
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader
timeout ${SMOKE_TIMEOUT:-90} "$B/tests/vhx_cuda_tests" \
  --gtest_filter="${SMOKE_FILTER:-*BothGraphPipelines*:*FrameUnderCudaGraph*:*TooFewEdges*:*InPlace*}" \
  > "$OUT/smoke.log" 2>&1
rc=$?
echo "smoke $B rc=$rc"
grep -E "^\[  (PASSED|FAILED) |OK \]|FAILED|Failure|note" "$OUT/smoke.log" | head -30
exit $rc
