#!/usr/bin/env bash
# On the GPU machine: data-set throughput of two builds of the vhx tool,
# `vhx expand --hints-dir --backend cuda` (graph, R = 20, colour gate), run
# interleaved (A B A B), with and without the flush to disk, on N hard links
# of the KITTI 000046 frame (600 VIO-like hints as CSV, colour PPM: the page
# cache serves the reads). Checks that both builds write what the last
# build's CPU backend writes.
#   scripts/device-dataset-ab.sh INPUTS_DIR N tag:VHX [tag:VHX ...]
set -u
inputs=$1 n=$2
shift 2
OUT=${OUT:-/tmp/vhx-out}
work=$(mktemp -d)
hints=$inputs/kp600/kitti2015/000046_10.csv
image=$inputs/kp560/kitti2015/000046_10.left.ppm
[ -f "$hints" ] && [ -f "$image" ] || { echo "dataset-ab: $hints or $image missing"; exit 1; }
mkdir -p "$work/in" "$work/img"
for i in $(seq -f %05g 1 "$n"); do
  ln "$hints" "$work/in/f$i.csv"
  ln "$image" "$work/img/f$i.ppm"
done
sum() {  # tag: the checksum of 3 outputs, or a line saying they are missing
  local f=("$work/out/f00001.pfm" "$work/out/f00777.pfm" "$work/out/f$(printf %05d "$n").pfm")
  [ "$n" -ge 777 ] || f=("$work/out/f00001.pfm" "$work/out/f$(printf %05d "$n").pfm")
  if ls "${f[@]}" > /dev/null 2>&1; then cat "${f[@]}" | md5sum; else echo "missing outputs ($1)"; fi > "$work/sum-$1"
}
echo "dataset-ab: $n KITTI frames, $(nproc) cores, $(nvidia-smi --query-gpu=name --format=csv,noheader | head -1)"
for run in 1 2; do
  for flush in fsync no-fsync; do
    for pair in "$@"; do
      tag=${pair%%:*} vhx=${pair#*:}
      extra=()
      [ "$flush" = no-fsync ] && extra=(--no-fsync)
      rm -rf "$work/out"
      line=$(timeout 60 "$vhx" expand --hints-dir "$work/in" --out-dir "$work/out" \
        --images-dir "$work/img" --radius 20 --backend cuda "${extra[@]}" 2>&1 | tail -2 |
        sed 's/ -> .*//' | paste -sd ' ')  # the time line (a tool that has it) and the summary
      echo "$tag $flush run$run: $line"
      if [ "$run" = 1 ] && [ "$flush" = fsync ]; then
        sum "$tag"
      fi
    done
  done
done
# The CPU backend of the last build, once, as the reference.
last=${*: -1}
rm -rf "$work/out"
echo "cpu reference: $(timeout 60 "${last#*:}" expand --hints-dir "$work/in" --out-dir "$work/out" \
  --images-dir "$work/img" --radius 20 --no-fsync 2>&1 | tail -2 | sed 's/ -> .*//' | paste -sd ' ')"
sum cpu
sums=$(cat "$work"/sum-* | sort -u | wc -l)
[ "$sums" = 1 ] && echo "dataset-ab: outputs identical across builds and the CPU (3 frames compared)" ||
  echo "dataset-ab: OUTPUTS DIFFER across builds or from the CPU"
rm -rf "$work"
