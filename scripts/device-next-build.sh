#!/usr/bin/env bash
# Builds, on this machine, what scripts/device-next.sh carries: main and the
# own / ownearly / ownstamps builds (scripts/device-variants.sh), then the
# Lin 3D builds lin/skip (docs/pending/gpu-linskip.patch: its benchmarks
# and vhx_cuda_tests) and lin/div (gpu-lindiv.patch: benchmarks and both test
# programs), and drops the tests of own and ownstamps (device-next.sh runs
# only their benchmarks) so that the carry fits 64 MiB.
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH=/usr/local/cuda/bin:$PATH
bash scripts/device-variants.sh own:docs/pending/gpu-own.patch \
  ownearly:docs/pending/gpu-ownearly.patch ownstamps:docs/pending/gpu-ownstamps.patch
B=.devcarry/build
rm -rf .devcarry/lin .devcarry/own/tests .devcarry/ownstamps/tests
for v in skip:docs/pending/gpu-linskip.patch div:docs/pending/gpu-lindiv.patch; do
  t=${v%%:*} p=${v#*:} d=.devcarry/lin/${v%%:*}
  git apply "$p"
  if cmake --build "$B" -j"$(nproc)" > /dev/null; then
    mkdir -p "$d/bench" "$d/tests"
    cp "$B/bench/vhx_bench" "$d/bench/"
    cp "$B/tests/vhx_cuda_tests" "$d/tests/"
    [ "$t" = skip ] || cp "$B/tests/vhx_tests" "$d/tests/"
    strip "$d"/*/*
  else
    echo "device-next-build: $p did not build" >&2
  fi
  git apply -R "$p"
done
cmake --build "$B" -j"$(nproc)" > /dev/null  # back to the checkout's objects
du -sch .devcarry/{main,own,ownearly,ownstamps,lin,lib,bench-inputs,py} | tail -1
echo 'carry: [".devcarry/main", ".devcarry/own", ".devcarry/ownearly", ".devcarry/ownstamps", ".devcarry/lin", ".devcarry/lib", ".devcarry/bench-inputs", ".devcarry/py"]'
echo 'call: CALL_S=570 bash scripts/device-next.sh'
