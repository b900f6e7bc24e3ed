#!/usr/bin/env bash
# Data-set throughput of `vhx expand --hints-dir`: N frames made from one
# prepared bench input (hard links, so the files are distinct but the page
# cache holds them: reads come from memory; writes are flushed to the disk
# (fsync) unless --no-fsync, so the two kinds of run tell the disk's share),
# expanded on the CPU (all cores) and, where there is a GPU, in CUDA batches.
# Usage: scripts/bench-dataset.sh VHX INPUTS_DIR [N] [WORK]
#   INPUTS_DIR: from scripts/prepare-bench-inputs.sh; its kp600/kitti2015/000046_10.csv
#   and kp560/kitti2015/000046_10.left.ppm are used. Prints one line per run.
set -euo pipefail
vhx=$1
inputs=$2
n=${3:-2000}
work=${4:-$(mktemp -d)}
hints=$inputs/kp600/kitti2015/000046_10.csv
image=$inputs/kp560/kitti2015/000046_10.left.ppm
[ -f "$hints" ] && [ -f "$image" ] || { echo "bench-dataset: $hints or $image missing"; exit 1; }
rm -rf "$work/in" "$work/img" "$work"/out-* "$work"/first-*
mkdir -p "$work/in" "$work/img"
for i in $(seq -f %05g 1 "$n"); do
  ln "$hints" "$work/in/f$i.csv"
  ln "$image" "$work/img/f$i.ppm"
done
echo "bench-dataset: $n KITTI frames (1242x375, 600 VIO-like hints as CSV, colour PPM), $(nproc) cores, outputs PFM under $work"
run() {  # tag, options...: expands the set, keeps f00001 of the output, frees the rest
  local tag=$1
  shift
  echo "$tag: $("$vhx" expand --hints-dir "$work/in" --out-dir "$work/out-$tag" "$@" | tail -1)"
}
keep() {  # tag: keep the first output for comparisons, remove the rest (disk)
  cp "$work/out-$1/f00001.pfm" "$work/first-$1.pfm"
  rm -rf "$work/out-$1"
}
run cpu-graph --images-dir "$work/img" --radius 20
run cpu-graph --images-dir "$work/img" --radius 20   # again: every output is complete, all skipped
keep cpu-graph
if [ "${DATASET_CPU_EXTRA:-1}" = 1 ]; then  # 0: only the CPU runs the comparisons need
  run cpu-graph-nofsync --images-dir "$work/img" --radius 20 --no-fsync
  keep cpu-graph-nofsync
  run cpu-graph-1job --images-dir "$work/img" --radius 20 --jobs 1
  keep cpu-graph-1job
fi
run cpu-linear --method linear
keep cpu-linear
if nvidia-smi -L > /dev/null 2>&1; then
  run cuda-graph --images-dir "$work/img" --radius 20 --backend cuda
  keep cuda-graph
  run cuda-graph-nofsync --images-dir "$work/img" --radius 20 --backend cuda --no-fsync
  keep cuda-graph-nofsync
  run cuda-graph-batch64 --images-dir "$work/img" --radius 20 --backend cuda --batch 64
  keep cuda-graph-batch64
  run cuda-linear --method linear --backend cuda
  keep cuda-linear
  cmp "$work/first-cpu-graph.pfm" "$work/first-cuda-graph.pfm" && cmp "$work/first-cpu-linear.pfm" "$work/first-cuda-linear.pfm" &&
    echo "cpu and cuda outputs equal (f00001, graph and linear)"
fi
