#!/usr/bin/env bash
# Installs what is missing, builds vhx (with CUDA when /usr/local/cuda exists)
# and runs its demo: a synthetic stereo scene, hints at its corners, both
# expansions, a table and pictures in vhx-demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DVHX_BUILD_TESTS=OFF -DVHX_BUILD_BENCH=OFF > /dev/null
cmake --build build --target vhx_cli
./build/vhx demo --out vhx-demo "$@"
