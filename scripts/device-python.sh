#!/usr/bin/env bash
# On the GPU machine: builds the vhx Python module against that machine's
# Python (3.12, with PyTorch, CuPy, pybind11 and pytest) from the carried
# static libraries in .devcarry/build, then runs python/tests there.
set -u
OUT=${OUT:-/tmp/vhx-out}
B=${B:-.devcarry/build}  # B=.devcarry/py: the static libraries and generated/ only
py=python3
dst=/tmp/vhx-py/vhx
mkdir -p "$dst"
suffix=$($py -c "import sysconfig; print(sysconfig.get_config_var('EXT_SUFFIX'))")
echo "python: $($py --version), pybind11 $($py -m pybind11 --version 2>/dev/null)"
c++ -O2 -shared -fPIC -std=c++17 $($py -m pybind11 --includes) python/vhx_module.cpp \
  -I include -I . -I $B/generated -I /usr/local/cuda/include -DVHX_PY_WITH_CUDA=1 -DVHX_PY_VERSION='"0.1.0"' \
  $B/libvhx_io.a $B/libvhx.a -L/usr/local/cuda/lib64 -lcudart_static -lrt -ldl -lpthread \
  -o "$dst/_vhx$suffix" || { echo "python module: build failed"; exit 1; }
cp python/vhx/__init__.py "$dst/"
PYTHONPATH=/tmp/vhx-py PYTHONUNBUFFERED=1 $py -m pytest -q -p no:cacheprovider -rs python/tests 2>&1 | tee "$OUT/python-tests.log" | tail -12
