#!/usr/bin/env bash
# Builds, on this machine, what a device call compares: the test and
# benchmark binaries of the checkout (tag main) and of the checkout with each
# pending patch applied, for sm_90, stripped, into .devcarry/<tag>/{tests,bench};
# the static libraries for scripts/device-python.sh into .devcarry/py;
# Debian's libbenchmark into .devcarry/lib; the benchmark inputs into
# .devcarry/bench-inputs (once). Then prints the carry list and a
# scripts/device-ab.sh call.
#
#   bash scripts/device-variants.sh                      # main + every docs/pending/*.patch
#   bash scripts/device-variants.sh ldg:docs/pending/gpu-ldg.patch
#
# A patch is applied to the working tree, built and reverted; the tree must
# have no uncommitted change to the files it touches. The CUDA build lives in
# .devcarry/build (the first build takes about 6 minutes on 2 cores, each
# variant about one more).
set -euo pipefail
cd "$(dirname "$0")/.."
B=.devcarry/build
DATA=${VHX_DATA:-../shared/data}
variants=("$@")
if [ ${#variants[@]} -eq 0 ]; then
  for p in docs/pending/*.patch; do
    [ -e "$p" ] || continue
    t=$(basename "$p" .patch)
    variants+=("${t#gpu-}:$p")
  done
fi
for v in "${variants[@]}"; do
  p=${v#*:}
  git apply --check "$p" || { echo "device-variants: $p does not apply to the checkout" >&2; exit 1; }
done
if [ ! -f "$B/build.ninja" ]; then
  cmake -S . -B "$B" -G Ninja -DCMAKE_BUILD_TYPE=Release -DVHX_WITH_CUDA=ON -DVHX_WITH_OPENCV=OFF \
    -DCMAKE_CUDA_ARCHITECTURES=90 > /dev/null
fi
take() {  # copy the build's binaries to .devcarry/$1
  local d=.devcarry/$1
  rm -rf "$d"
  mkdir -p "$d/bench" "$d/tests"
  cp "$B/tests/vhx_cuda_tests" "$d/tests/"
  cp "$B/tests/vhx_tests" "$d/tests/"
  cp "$B/bench/vhx_bench" "$d/bench/"
  strip "$d"/*/*
  echo "device-variants: $1 -> $d ($(du -sh "$d" | cut -f1))"
}
cmake --build "$B" -j"$(nproc)" > /dev/null
take main
mkdir -p .devcarry/py .devcarry/lib
cp "$B/libvhx.a" "$B/libvhx_io.a" .devcarry/py/
cp -r "$B/generated" .devcarry/py/
cp -a /usr/lib/x86_64-linux-gnu/libbenchmark.so.1* .devcarry/lib/
for v in "${variants[@]}"; do
  t=${v%%:*} p=${v#*:}
  git apply "$p"
  if cmake --build "$B" -j"$(nproc)" > /dev/null; then
    take "$t"
  else
    echo "device-variants: $t ($p) did not build" >&2
  fi
  git apply -R "$p"
done
cmake --build "$B" -j"$(nproc)" > /dev/null  # back to the checkout's objects
if [ ! -d .devcarry/bench-inputs ]; then
  cmake -S . -B build-cpu -G Ninja -DCMAKE_BUILD_TYPE=Release -DVHX_WITH_CUDA=OFF > /dev/null
  cmake --build build-cpu --target vhx -j"$(nproc)" > /dev/null
  scripts/prepare-bench-inputs.sh build-cpu/vhx "$DATA" .devcarry/bench-inputs > /dev/null
fi
tags=(main)
for v in "${variants[@]}"; do tags+=("${v%%:*}"); done
carry=""
for t in "${tags[@]}"; do carry+="\".devcarry/$t\", "; done
echo "carry: [${carry}\".devcarry/lib\", \".devcarry/bench-inputs\", \".devcarry/py\"]"
echo "total: $(du -sch $(printf '.devcarry/%s ' "${tags[@]}") .devcarry/lib .devcarry/bench-inputs .devcarry/py | tail -1 | cut -f1) (the carry limit is 64 MiB)"
args=""
for t in "${tags[@]}"; do [ "$t" = main ] || args+="$t:.devcarry/$t/bench/vhx_bench "; done
echo "call: B=.devcarry/main CUDA_TEST_FILTER='-*TwoGigabytes*' TEST_TIMEOUT=150 bash scripts/device-ab.sh ${args}main:.devcarry/main/bench/vhx_bench; B=.devcarry/py bash scripts/device-python.sh"
