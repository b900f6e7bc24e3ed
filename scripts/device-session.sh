#!/usr/bin/env bash
# One device call that does everything scripts/device-check.sh can, within
# TOTAL seconds (default 530, under the device tool's 10-minute limit):
#   1. the soak starts in the background (SOAK_PHASE1 s of seeded CPU-vs-CUDA
#      cases, then SOAK_MINUTES of random frames through one workspace);
#   2. beside it, the correctness steps: the C++ tests, the Python tests,
#      memcheck and racecheck (their results do not depend on timing);
#   3. once the soak has ended, on a quiet GPU: the benchmarks (new and, when
#      carried, old), ncu per-kernel times and the data-set run.
# Logs: $OUT/logs.tgz (packed after every step).
#
# The full soak issue 9 asks for (10,000 cases and 10 minutes) outlasts one
# call, even with its phases concurrent (SOAK_CONCURRENT=1, about 10 minutes
# in all instead of 12 to 13). SOAK_KEEP=1 leaves the soak running when this call ends (no waiting,
# no measurements); a second call within the machine's 30 s idle window
# collects it:
#   SOAK_KEEP=1 SOAK_PHASE1=0 SOAK_MINUTES=10 SOAK_THREADS=14 TOTAL=560 RESERVE=0 \
#     bash scripts/device-session.sh
#   SKIP_TESTS=1 SKIP_PYTHON=1 SKIP_SANITIZER=1 SKIP_SOAK=1 SKIP_DATASET=1 \
#     SKIP_BENCH=1 SOAK_COLLECT=1 bash scripts/device-check.sh
set -u
T0=$(date +%s)
TOTAL=${TOTAL:-530}
RESERVE=${RESERVE:-190}  # seconds kept for the measurements at the end
OUT=${OUT:-/tmp/vhx-out}
export OUT LOG=${LOG:-/tmp/vhx-logs}
left() { echo $(( T0 + TOTAL - $(date +%s) )); }
# A timeout of at least 1 s: `timeout 0` would mean no limit at all.
limit() { local s=$1; [ "$s" -ge 1 ] || s=1; echo "$s"; }
check() { bash scripts/device-check.sh 2>&1 | grep -v "^\s*File "; }
export MEMCHECK_FILTER=${MEMCHECK_FILTER:-'-*TwoGigabytes*:*PendingError*'}

export BENCH_MIN_TIME=${BENCH_MIN_TIME:-0.05} BENCH_FILTER=${BENCH_FILTER:-cuda} \
  BENCH_OLD_FILTER=${BENCH_OLD_FILTER:-'(graph|linear)/cuda'} BENCH_TIMEOUT=${BENCH_TIMEOUT:-50}
# BENCH_FIRST=1: the benchmarks first, on a quiet GPU, then the soak and the
# rest (the end then skips them; BENCH_AT_END=0 skips them there too, for a
# call that only collects a soak and then runs ncu and the data set). With the soak's phases concurrent
# (SOAK_CONCURRENT=1), the call's device time is then about the benchmarks
# plus the soak, not plus the soak's two phases in turn.
if [ "${BENCH_FIRST:-0}" = 1 ]; then
  SKIP_TESTS=1 SKIP_PYTHON=1 SKIP_SANITIZER=1 SKIP_SOAK=1 SKIP_DATASET=1 check
  echo "elapsed $(( $(date +%s) - T0 )) s"
fi

# SOAK_START=0: no new soak (a call that collects one left running and then
# measures: SOAK_START=0 SKIP_TESTS=1 SKIP_PYTHON=1 SKIP_SANITIZER=1).
[ "${SOAK_START:-1}" = 1 ] && SKIP_TESTS=1 SKIP_PYTHON=1 SKIP_SANITIZER=1 SKIP_SOAK=1 SKIP_DATASET=1 SKIP_BENCH=1 \
  SOAK_BACKGROUND=1 SOAK_PHASE1_SECONDS=${SOAK_PHASE1:-150} SOAK_MINUTES=${SOAK_MINUTES:-2.5} \
  SOAK_THREADS=${SOAK_THREADS:-8} check

SKIP_SOAK=1 SKIP_DATASET=1 SKIP_BENCH=1 TEST_TIMEOUT=${TEST_TIMEOUT:-90} \
  MEMCHECK_TIMEOUT=${MEMCHECK_TIMEOUT:-60} RACECHECK_TIMEOUT=${RACECHECK_TIMEOUT:-45} \
  timeout "$(limit $(( $(left) - RESERVE - 10 )))" bash scripts/device-check.sh 2>&1 | grep -v "^\s*File "
bash tests/cli_without_opencv.sh .devcarry/build/vhx 2>&1 | tail -2
echo "elapsed $(( $(date +%s) - T0 )) s"

if [ "${SOAK_KEEP:-0}" = 1 ]; then
  # Wait for the soak until TOTAL; if it is still running then, leave it.
  SKIP_TESTS=1 SKIP_PYTHON=1 SKIP_SANITIZER=1 SKIP_SOAK=1 SKIP_DATASET=1 SKIP_BENCH=1 \
    SOAK_COLLECT=1 SOAK_DEADLINE=$(( T0 + TOTAL )) check
  pgrep -x vhx_soak > /dev/null && echo "soak left running for the next call (SOAK_COLLECT=1)"
  echo "elapsed $(( $(date +%s) - T0 )) s"
  tar czf "$OUT/logs.tgz" -C "$LOG" .
  exit 0
fi

# Wait for the soak, but leave the measurements RESERVE seconds.
SKIP_TESTS=1 SKIP_PYTHON=1 SKIP_SANITIZER=1 SKIP_SOAK=1 SKIP_DATASET=1 SKIP_BENCH=1 \
  SOAK_COLLECT=1 SOAK_DEADLINE=$(( T0 + TOTAL - RESERVE )) check
pkill -x vhx_soak 2>/dev/null && echo "soak stopped: out of time"
echo "elapsed $(( $(date +%s) - T0 )) s"

SKIP_BENCH=$([ "${BENCH_AT_END:-$(( 1 - ${BENCH_FIRST:-0} ))}" = 1 ] && echo 0 || echo 1) SKIP_TESTS=1 SKIP_PYTHON=1 SKIP_SANITIZER=1 SKIP_SOAK=1 SKIP_PROFILE=0 \
  PROFILE_TIMEOUT=${PROFILE_TIMEOUT:-15} DATASET_TIMEOUT=${DATASET_TIMEOUT:-30} \
  DATASET_FRAMES=${DATASET_FRAMES:-600} timeout "$(limit "$(left)")" bash scripts/device-check.sh 2>&1 | grep -v "^\s*File "
echo "elapsed $(( $(date +%s) - T0 )) s"
tar czf "$OUT/logs.tgz" -C "$LOG" .
