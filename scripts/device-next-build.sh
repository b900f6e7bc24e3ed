#!/usr/bin/env bash
# Builds, on this machine, what scripts/device-next.sh carries: main (the
# checkout), the benchmarks of stamps (main + docs/pending/gpu-stamps.patch)
# through scripts/device-variants.sh, the soak (.devcarry/soak), and two
# builds of the vhx tool for the data-set A/B: .devcarry/cli/new (the
# checkout) and .devcarry/cli/old (CLI_OLD, default 06bf3c9: one batching
# thread that copies every frame), built in a worktree under /tmp. About 9
# minutes on the 2 cores from a fresh checkout.
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH=/usr/local/cuda/bin:$PATH
CLI_OLD=${CLI_OLD:-06bf3c9}
bash scripts/device-variants.sh stamps:docs/pending/gpu-stamps.patch
B=.devcarry/build
rm -rf .devcarry/cli .devcarry/stamps/tests .devcarry/div32 .devcarry/oneblock  # stamps: its benchmarks only
mkdir -p .devcarry/cli/new .devcarry/cli/old .devcarry/soak
cp "$B/vhx" .devcarry/cli/new/
cp "$B/vhx_soak" .devcarry/soak/ && strip .devcarry/soak/vhx_soak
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
du -sch .devcarry/{main,stamps,soak,lib,bench-inputs,py,cli} | tail -1
echo 'carry: [".devcarry/main", ".devcarry/stamps", ".devcarry/soak", ".devcarry/lib", ".devcarry/bench-inputs", ".devcarry/py", ".devcarry/cli"]'
echo 'call: CALL_S=500 bash scripts/device-next.sh'
