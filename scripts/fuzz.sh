#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan + UBSan), replays every kept
# regression input, then fuzzes each target for VHX_FUZZ_SECONDS seconds
# (default 20) from its seed corpus. Prints each target's execution count.
# A longer run: VHX_FUZZ_SECONDS=600 scripts/fuzz.sh
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${VHX_FUZZ_SECONDS:-20}
work=${VHX_FUZZ_DIR:-$PWD/build-test/fuzz}
mkdir -p "$work"
CC=clang CXX=clang++ cmake -S . -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DVHX_WITH_CUDA=OFF -DVHX_BUILD_FUZZERS=ON -DVHX_BUILD_TESTS=OFF -DVHX_BUILD_BENCH=OFF \
  -DVHX_BUILD_APPS=OFF > "$work/configure.log"
cmake --build "$work/build" -j "$(nproc)" > "$work/build.log"
# ASan's leak checker stays on; an allocation over 1.1 GiB (the readers' cap
# is 1 GiB) counts as a finding.
opts=(-rss_limit_mb=3072 -malloc_limit_mb=1100 -timeout=10)
status=0
for bin in "$work"/build/fuzz/fuzz_*; do
  t=$(basename "$bin")
  reg=fuzz/regressions/$t
  if [ -d "$reg" ] && [ -n "$(ls -A "$reg")" ]; then
    if ! "$bin" "${opts[@]}" "$reg"/* > "$work/$t-regressions.log" 2>&1; then
      echo "fuzz: $t fails on a kept regression input (log: $work/$t-regressions.log)"
      status=1
      continue
    fi
  fi
  corpus=$work/corpus/$t
  mkdir -p "$corpus"
  cp -n fuzz/corpus/"$t"/* "$corpus"/ 2>/dev/null || true
  if ! "$bin" "${opts[@]}" -max_total_time="$secs" -print_final_stats=1 \
    -artifact_prefix="$work/$t-" "$corpus" > "$work/$t.log" 2>&1; then
    echo "fuzz: $t found a crash; input saved as $work/$t-crash-*; keep it in $reg/ once fixed"
    tail -30 "$work/$t.log"
    status=1
    continue
  fi
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$work/$t.log" | grep -o '[0-9]*$' || echo '?')
  echo "fuzz: $t ok, $runs executions in ${secs}s, corpus $(ls "$corpus" | wc -l) inputs"
done
exit $status
