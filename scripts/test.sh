#!/usr/bin/env bash
# Installs what is missing, then builds and tests vhx: CPU only (no CUDA
# anywhere); the CPU tests again under AddressSanitizer + UBSan; with the CUDA
# backend when a CUDA compiler is present (its GPU tests skip, saying so,
# where there is no GPU). Installs the CPU and CUDA builds and compiles
# examples/downstream against each installed package (and with the shared
# CUDA runtime). Replays the fuzzers' kept crashes and fuzzes every parser for
# a fixed time (VHX_FUZZ_SECONDS, default 20 s each). Checks the formatting.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
jobs=$(nproc)
root=$PWD
work=${VHX_TEST_DIR:-$root/build-test}
mkdir -p "$work"

check_format() {
  local files
  files=$(git ls-files '*.h' '*.cpp' '*.cu')
  if ! clang-format --dry-run --Werror $files > "$work/format.log" 2>&1; then
    echo "test: these files are not clang-formatted (run: clang-format -i \$(git ls-files '*.h' '*.cpp' '*.cu')):"
    grep -o '^[^:]*' "$work/format.log" | sort -u | head -20
    return 1
  fi
  echo "test: formatting ok"
}

# No thread_local objects in the library, the tool or the Python module:
# glibc aborts the process when it cannot register one's destructor (out of
# memory), so per-thread buffers hang on detail::ThreadSlot. A line may opt
# out with the comment "vhx-lint: thread_local allowed".
check_thread_local() {
  local hits
  hits=$(git ls-files 'core/*' 'cpu/*' 'kernels/*' 'io/*' 'eval/*' 'apps/*' 'python/*' 'include/*' |
    grep -E '\.(h|hpp|cpp|cu|cuh)$' | xargs grep -nE '^[^/]*\bthread_local\b' |
    grep -v 'vhx-lint: thread_local allowed' || true)
  if [ -n "$hits" ]; then
    echo "test: thread_local objects in library code (use detail::ThreadSlot, core/detail/thread_slot.h):"
    echo "$hits"
    return 1
  fi
  echo "test: no thread_local objects in library code"
}

# Debian's Python (with its numpy and pytest) for the Python module, also
# where another python3 comes first on the PATH.
py_opts=()
[ -x /usr/bin/python3 ] && py_opts=(-DPython_EXECUTABLE=/usr/bin/python3)

build_and_test() {  # name, cmake options...
  local name=$1
  shift
  echo "=== $name: configure, build, test"
  cmake -S . -B "$work/$name" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX="$work/$name-install" "${py_opts[@]}" "$@" > "$work/$name-configure.log"
  grep -E "vhx:" "$work/$name-configure.log" || true
  cmake --build "$work/$name" -j "$jobs"
  (cd "$work/$name" && ctest --output-on-failure -j "$jobs" --timeout 600)
  cmake --install "$work/$name" > /dev/null
  echo "=== $name: downstream project against the installed package"
  cmake -S examples/downstream -B "$work/$name-downstream" -G Ninja -DCMAKE_PREFIX_PATH="$work/$name-install" > /dev/null
  cmake --build "$work/$name-downstream"
  "$work/$name-downstream/vhx_downstream"
}

# The consumer picks the CUDA runtime: the downstream project again with the
# shared one, and a check that it is the one linked.
downstream_shared_cudart() {
  echo "=== cuda: downstream project with VHX_CUDA_RUNTIME=Shared"
  cmake -S examples/downstream -B "$work/cuda-downstream-shared" -G Ninja \
    -DCMAKE_PREFIX_PATH="$work/cuda-install" -DVHX_CUDA_RUNTIME=Shared > /dev/null
  cmake --build "$work/cuda-downstream-shared"
  # ldd's output is captured before it is searched: `ldd | grep -q` under
  # pipefail fails whenever grep exits before ldd has written its last line
  # (SIGPIPE), about one run in four on the build VM.
  local shared static
  shared=$(ldd "$work/cuda-downstream-shared/vhx_downstream")
  static=$(ldd "$work/cuda-downstream/vhx_downstream")
  if [[ $shared != *libcudart* ]]; then
    echo "test: VHX_CUDA_RUNTIME=Shared did not link the shared CUDA runtime"
    return 1
  fi
  if [[ $static == *libcudart* ]]; then
    echo "test: the default (Static) linked the shared CUDA runtime"
    return 1
  fi
  LD_LIBRARY_PATH=/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-} "$work/cuda-downstream-shared/vhx_downstream"
}

# The CPU tests under AddressSanitizer and UndefinedBehaviorSanitizer (any
# report fails the run). Not installed.
sanitized_tests() {
  echo "=== asan+ubsan: configure, build, test (CPU)"
  cmake -S . -B "$work/asan" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DVHX_WITH_CUDA=OFF \
    -DVHX_SANITIZE=ON -DVHX_BUILD_BENCH=OFF -DVHX_WITH_PYTHON=OFF > "$work/asan-configure.log"
  cmake --build "$work/asan" -j "$jobs"
  (cd "$work/asan" && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ctest --output-on-failure -j "$jobs" --timeout 900)
}

# The tool built without OpenCV (a Jetson or container with none): the core
# library, the I/O layer's own formats and the commands that need no more.
without_opencv() {
  echo "=== no-opencv: the vhx tool without OpenCV"
  cmake -S . -B "$work/no-opencv" -G Ninja -DCMAKE_BUILD_TYPE=Release -DVHX_WITH_CUDA=OFF \
    -DVHX_WITH_OPENCV=OFF -DVHX_BUILD_BENCH=OFF -DVHX_WITH_PYTHON=OFF > "$work/no-opencv-configure.log"
  cmake --build "$work/no-opencv" -j "$jobs" --target vhx_cli
  (cd "$work/no-opencv" && ctest --output-on-failure -R vhx_cli_without_opencv)
}

check_format
check_thread_local
build_and_test cpu -DVHX_WITH_CUDA=OFF
without_opencv
sanitized_tests
echo "=== fuzz: kept crashes replayed, every parser fuzzed for ${VHX_FUZZ_SECONDS:-20} s"
VHX_FUZZ_DIR="$work/fuzz" scripts/fuzz.sh
if [ -x /usr/local/cuda/bin/nvcc ] || command -v nvcc > /dev/null; then
  build_and_test cuda -DVHX_WITH_CUDA=ON
  downstream_shared_cudart
else
  echo "=== cuda: skipped (no CUDA compiler on this machine)"
fi
echo "test: all green"
