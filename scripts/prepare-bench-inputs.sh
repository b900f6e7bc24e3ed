#!/usr/bin/env bash
# Writes the benchmark inputs (hint lists as .csv, left images as .ppm) from
# the real scenes of ../shared/data, so that the benchmarks need no OpenCV and
# can run on a GPU machine without the data set.
#
#   scripts/prepare-bench-inputs.sh [VHX_BINARY] [DATA_DIR] [OUT_DIR]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
vhx=${1:-$here/build/vhx}
data=${2:-$here/../shared/data}
out=${3:-$here/build/bench-inputs}
[ -x "$vhx" ] || { echo "prepare-bench-inputs: $vhx is not built" >&2; exit 1; }
[ -f "$data/scenes.tsv" ] || { echo "prepare-bench-inputs: no scenes.tsv in $data" >&2; exit 1; }
data=$(cd "$data" && pwd)
mkdir -p "$out"
list=$(mktemp)
trap 'rm -f "$list"' EXIT
# teddy (450x375) and KITTI 000046 (1242x375), plus two sizes between for the size sweep
awk -F'\t' -v OFS='\t' -v d="$data" '
  $1 ~ /^(middlebury2003\/teddy|kitti2015\/000046_10|middlebury2014\/Motorcycle_Q|sceneflow\/A-0032-0006)$/ {
    $2 = d "/" $2; $3 = d "/" $3; $4 = d "/" $4; if ($6 != "-") $6 = d "/" $6; print }' \
  "$data/scenes.tsv" > "$list"
# VIO-like: corners with the default noise; 560 on teddy as the paper's frame, 600 on KITTI
"$vhx" hints --scenes "$list" --hints keypoints --count 560 --out "$out/kp560" --format csv --with-images
"$vhx" hints --scenes "$list" --hints keypoints --count 600 --out "$out/kp600" --format csv
# LiDAR-like: uniform samples of the ground truth, 1%, 2%, 5% (23,000 hints on KITTI) and 10%
for p in 1 2 5 10; do
  "$vhx" hints --scenes "$list" --hints lidar --density "$p%" --out "$out/lidar$p" --format csv
done
echo "benchmark inputs written to $out"
