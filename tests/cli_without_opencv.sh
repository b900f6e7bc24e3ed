#!/usr/bin/env bash
# The vhx tool built without OpenCV: expand (one file and a folder), stereo and
# info work on the built-in formats (CSV, PFM, NPY, binary PPM/PGM); the evaluation
# commands refuse with one line that says why. Usage: cli_without_opencv.sh VHX
set -u
vhx=$1
t=$(mktemp -d)
trap 'rm -rf "$t"' EXIT
failed=0
check() {  # description, command...
  local what=$1
  shift
  if "$@" > "$t/out.txt" 2> "$t/err.txt"; then
    echo "ok: $what"
  else
    echo "FAILED: $what (exit $?)"; cat "$t/err.txt"; failed=1
  fi
}
# A 40x30 map with hints on a plane d = 10 + 0.1 c.
{
  echo "# vhx hints rows=30 cols=40"
  for r in 2 9 16 23; do for c in 3 11 19 27 35; do
    echo "$r,$c,$(awk -v c=$c 'BEGIN { printf "%.1f", 10 + 0.1 * c }')"; done; done
} > "$t/h.csv"
check "expand graph CSV -> PFM" "$vhx" expand --hints "$t/h.csv" --out "$t/g.pfm" --radius 9 --stats "$t/g.json"
check "the graph output is a 40x30 PFM" grep -q "^40 30$" "$t/g.pfm"
check "the graph expansion filled pixels" grep -Eq '"filled": *[1-9]' "$t/g.json"
check "expand linear CSV -> NPY" "$vhx" expand --hints "$t/h.csv" --method linear --out "$t/l.npy"
mkdir -p "$t/in/a" "$t/out"
cp "$t/h.csv" "$t/in/a/f1.csv"; cp "$t/h.csv" "$t/in/f2.csv"
check "expand a folder" "$vhx" expand --hints-dir "$t/in" --out-dir "$t/out" --radius 9
check "the folder's outputs exist" test -s "$t/out/a/f1.pfm" -a -s "$t/out/f2.pfm"
check "the folder's output equals the single-file output" cmp "$t/out/f2.pfm" "$t/g.pfm"
# A stereo pair as binary PGM: a random texture, the right image the left one
# shifted by 4 columns.
python3 - "$t" <<'PY'
import random, sys
random.seed(7)
rows = [[random.randrange(256) for _ in range(68)] for _ in range(48)]
for name, shift in (("l.pgm", 0), ("r.pgm", 4)):
    with open(sys.argv[1] + "/" + name, "wb") as f:
        f.write(b"P5\n64 48\n255\n" + bytes(v for row in rows for v in row[shift:shift + 64]))
PY
check "stereo on a PGM pair" "$vhx" stereo --left "$t/l.pgm" --right "$t/r.pgm" --max-disparity 16 --out "$t/d.pfm" --stats "$t/d.json"
check "the stereo output is a 64x48 PFM" grep -q "^64 48$" "$t/d.pfm"
check "the stereo output finds the 4-pixel shift" python3 - "$t/d.pfm" <<'PY'
import struct, sys
data = open(sys.argv[1], "rb").read()
head = data.split(b"\n", 3)
w, h = map(int, head[1].split()); little = float(head[2]) < 0
d = struct.unpack(("<" if little else ">") + "%df" % (w * h), head[3][: 4 * w * h])
valid = sorted(v for v in d if v > 0)
assert len(valid) > w * h // 2, "fewer than half the pixels are valid"
assert abs(valid[len(valid) // 2] - 4.0) < 0.5, "median disparity %g, expected 4" % valid[len(valid) // 2]
PY
check "info" "$vhx" info
for cmd in demo eval metrics hints; do
  if "$vhx" "$cmd" > "$t/out.txt" 2> "$t/err.txt"; then
    echo "FAILED: vhx $cmd succeeded in a build without OpenCV"; failed=1
  elif grep -q "built without OpenCV" "$t/err.txt" && [ "$(wc -l < "$t/err.txt")" = 1 ]; then
    echo "ok: vhx $cmd refuses: $(cat "$t/err.txt")"
  else
    echo "FAILED: vhx $cmd: unexpected message"; cat "$t/err.txt"; failed=1
  fi
done
exit $failed
