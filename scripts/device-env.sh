# Sourced by the scripts that run on the GPU machine (device-check.sh,
# device-ab.sh): where their logs go and the build they run, carried in
# .devcarry/ (build/, lib/ with Debian's libbenchmark, bench-inputs/).
#
# The device tool brings back at most 8 files from $OUT: the logs are written
# to $LOG and packed into $OUT/logs.tgz after every step (pack_logs), so that
# a run cut off part-way still returns what it had.
OUT=${OUT:-/tmp/vhx-out}
LOG=${LOG:-/tmp/vhx-logs}
mkdir -p "$OUT" "$LOG"
B=${B:-.devcarry/build}  # the build whose tests run (B=.devcarry/other for another)
export LD_LIBRARY_PATH=$PWD/.devcarry/lib:${LD_LIBRARY_PATH:-}
export VHX_BENCH_INPUTS=$PWD/.devcarry/bench-inputs
pack_logs() { tar czf "$OUT/logs.tgz" -C "$LOG" . 2>/dev/null; }

# Per-kernel times (ncu) of a few calls of one benchmark case:
#   ncu_kernels TAG BINARY FILTER   (log $LOG/ncu-TAG-<filter>.csv, medians printed)
# A stereo case makes 7 launches a call (one matcher launch for every path),
# and few calls at this min_time: skip none of its launches.
ncu_kernels() {
  local tag=$1 bin=$2 f=$3 name skip=40
  name=$(echo "$f" | tr -c 'A-Za-z0-9\n' _)
  case "$f" in stereo*) skip=0 ;; esac  # a matcher call is 7 launches
  timeout ${PROFILE_TIMEOUT:-60} ncu --csv --launch-skip $skip --launch-count ${PROFILE_COUNT:-24} \
    --metrics gpu__time_duration.sum,dram__throughput.avg.pct_of_peak_sustained_elapsed,sm__throughput.avg.pct_of_peak_sustained_elapsed \
    "$bin" --benchmark_filter="$f" --benchmark_min_time=0.01 > "$LOG/ncu-$tag-$name.csv" 2> "$LOG/ncu-$tag-$name.err"
  echo "ncu $tag $f rc=$?"
  python3 - "$LOG/ncu-$tag-$name.csv" <<'PY'
import csv, sys, collections
rows = [r for r in csv.reader(open(sys.argv[1])) if len(r) > 10]
if not rows: sys.exit()
h = rows[0]; k = h.index("Kernel Name"); m = h.index("Metric Name"); v = h.index("Metric Value")
agg = collections.OrderedDict()
for r in rows[1:]:
    agg.setdefault((r[k][:40], r[m]), []).append(float(r[v].replace(",", "")))
for (kn, mn), vals in agg.items():
    print(f"  {kn:40s} {mn[:28]:28s} n={len(vals):2d} median={sorted(vals)[len(vals)//2]:.1f}")
PY
}

# Where one kernel's time goes (ncu sections: launch, occupancy, warp stall
# reasons, memory): ncu_detail TAG BINARY FILTER KERNEL_REGEX
ncu_detail() {
  local tag=$1 bin=$2 f=$3 k=$4 name
  name=$(echo "$f-$k" | tr -c 'A-Za-z0-9\n' _)
  timeout ${PROFILE_TIMEOUT:-60} ncu -k "regex:$k" --launch-skip ${DETAIL_SKIP:-4} --launch-count ${DETAIL_COUNT:-4} \
    --section LaunchStats --section Occupancy --section WarpStateStats --section SpeedOfLight \
    --section MemoryWorkloadAnalysis --section SchedulerStats --print-details all \
    "$bin" --benchmark_filter="$f" --benchmark_min_time=0.01 > "$LOG/ncud-$tag-$name.txt" 2>&1
  echo "ncu detail $tag $f $k rc=$?"
  grep -E "Duration|Registers Per|Block Size|Grid Size|Achieved Occupancy|Stall|Warp Cycles Per Issued|Issue Slots Busy|DRAM Throughput|L1/TEX Hit|L2 Hit|Memory Throughput|No Eligible" \
    "$LOG/ncud-$tag-$name.txt" | head -${DETAIL_LINES:-90}
}
