#!/usr/bin/env bash
# On the GPU machine: the data-set tool's two backends side by side,
# `vhx expand --hints-dir ... --no-fsync` with --backend cpu (every core)
# and --backend cuda (GPU batches, three batch sizes), on N hard links of
# the KITTI 000046 frame with its colour PPM, for VIO-like hints (kp600,
# R = 20) and LiDAR-like ones (lidar5: 23,288 hints, R = 8). Two rounds,
# interleaved; checks that every run writes what the CPU backend writes.
#   scripts/device-dataset-backends.sh VHX INPUTS_DIR N_VIO N_LIDAR
set -u
vhx=$1 inputs=$2 n_vio=$3 n_lidar=$4
work=$(mktemp -d)
image=$inputs/kp560/kitti2015/000046_10.left.ppm
echo "dataset-backends: $(nproc) cores, $(nvidia-smi --query-gpu=name --format=csv,noheader | head -1)"
for set in kp600:20:$n_vio lidar5:8:$n_lidar; do
  name=${set%%:*} rest=${set#*:}
  radius=${rest%%:*} n=${rest#*:}
  hints=$inputs/$name/kitti2015/000046_10.csv
  [ -f "$hints" ] && [ -f "$image" ] || { echo "dataset-backends: $hints or $image missing"; continue; }
  rm -rf "$work/in" "$work/img"
  mkdir -p "$work/in" "$work/img"
  for i in $(seq -f %05g 1 "$n"); do
    ln "$hints" "$work/in/f$i.csv"
    ln "$image" "$work/img/f$i.ppm"
  done
  for run in 1 2; do
    for how in cpu cuda:8 cuda:32 cuda:128; do
      args=(--backend "${how%%:*}")
      [ "$how" != cpu ] && args+=(--batch "${how#*:}")
      rm -rf "$work/out"
      line=$(timeout 120 "$vhx" expand --hints-dir "$work/in" --out-dir "$work/out" \
        --images-dir "$work/img" --radius "$radius" --no-fsync "${args[@]}" 2>&1 | tail -2 |
        sed 's/ -> .*//' | paste -sd ' ')
      sum=$(cat "$work/out/f00001.pfm" "$work/out/f$(printf %05d "$n").pfm" 2> /dev/null | md5sum | cut -c1-8)
      echo "$name R=$radius $n frames, $how, run $run: $line [outputs $sum]"
    done
  done
done
rm -rf "$work"
