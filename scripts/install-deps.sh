#!/usr/bin/env bash
# Installs what vhx needs on Debian 12 (as root), only what is missing.
# The CUDA toolkit is not a Debian package here: when /usr/local/cuda exists
# the CUDA backend is built too.
set -euo pipefail
pkgs=(build-essential cmake ninja-build pkg-config git
      libeigen3-dev libnanoflann-dev
      libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev libopencv-calib3d-dev
      libgtest-dev libbenchmark-dev clang-format
      clang libclang-rt-14-dev
      python3-dev pybind11-dev python3-numpy python3-pytest)
missing=()
for p in "${pkgs[@]}"; do
  # Compared whole, not through `| grep -q` (which can fail under pipefail).
  [ "$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)" = "install ok installed" ] || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "install-deps: installing ${missing[*]}"
  sudo_cmd=""
  [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}" > /dev/null
fi
echo "install-deps: all dependencies present"
