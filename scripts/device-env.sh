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
B=.devcarry/build
export LD_LIBRARY_PATH=$PWD/.devcarry/lib:${LD_LIBRARY_PATH:-}
export VHX_BENCH_INPUTS=$PWD/.devcarry/bench-inputs
pack_logs() { tar czf "$OUT/logs.tgz" -C "$LOG" . 2>/dev/null; }
