#!/usr/bin/env bash
# Builds, on this machine, what scripts/device-next.sh carries (57 MiB of the
# 64 allowed): main, own and ownearly (scripts/device-variants.sh; the tests
# of own are dropped, device-next.sh runs only its benchmarks); lin/div
# (docs/pending/gpu-lindiv.patch, which contains linskip: its benchmarks and
# both test programs); and two builds of the vhx tool for the data-set A/B,
# .devcarry/cli/new (the checkout) and .devcarry/cli/old (CLI_OLD, default
# 1ed3f99: before the pinned batch buffers), built in a worktree under /tmp.
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH=/usr/local/cuda/bin:$PATH
CLI_OLD=${CLI_OLD:-1ed3f99}
bash scripts/device-variants.sh own:docs/pending/gpu-own.patch ownearly:docs/pending/gpu-ownearly.patch
B=.devcarry/build
rm -rf .devcarry/lin .devcarry/own/tests .devcarry/ownstamps .devcarry/cli
d=.devcarry/lin/div
git apply docs/pending/gpu-lindiv.patch
if cmake --build "$B" -j"$(nproc)" > /dev/null; then
  mkdir -p "$d/bench" "$d/tests"
  cp "$B/bench/vhx_bench" "$d/bench/"
  cp "$B/tests/vhx_cuda_tests" "$B/tests/vhx_tests" "$d/tests/"
  strip "$d"/*/*
else
  echo "device-next-build: gpu-lindiv.patch did not build" >&2
fi
git apply -R docs/pending/gpu-lindiv.patch
cmake --build "$B" -j"$(nproc)" > /dev/null  # back to the checkout's objects
mkdir -p .devcarry/cli/new .devcarry/cli/old
cp "$B/vhx" .devcarry/cli/new/
old=/tmp/vhx-cli-old
if [ ! -x "$old/build/vhx" ] || [ "$(git -C "$old" rev-parse HEAD 2>/dev/null)" != "$(git rev-parse "$CLI_OLD")" ]; then
  git worktree remove --force "$old" 2> /dev/null || rm -rf "$old"
  git worktree prune
  git worktree add -q --detach "$old" "$CLI_OLD"
  cmake -S "$old" -B "$old/build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CUDA_ARCHITECTURES=90 \
    -DVHX_WITH_CUDA=ON -DVHX_WITH_OPENCV=OFF -DVHX_BUILD_TESTS=OFF -DVHX_BUILD_BENCH=OFF \
    -DVHX_WITH_PYTHON=OFF > /dev/null
  cmake --build "$old/build" -j"$(nproc)" --target vhx > /dev/null
fi
cp "$old/build/vhx" .devcarry/cli/old/
strip .devcarry/cli/*/vhx
du -sch .devcarry/{main,own,ownearly,lin,lib,bench-inputs,py,cli} | tail -1
echo 'carry: [".devcarry/main", ".devcarry/own", ".devcarry/ownearly", ".devcarry/lin", ".devcarry/lib", ".devcarry/bench-inputs", ".devcarry/py", ".devcarry/cli"]'
echo 'call: CALL_S=570 bash scripts/device-next.sh'
