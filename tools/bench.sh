#!/usr/bin/env bash
# Runs every benchmark of the Release build in build/ and prints medians.
#   tools/bench.sh [FILTER]     FILTER: a Google Benchmark filter, e.g. Normals
# bench_segmenters is its own program (a Markdown table per run): 3 repetitions, 300 profiles.
# bench_service_load runs the real stevedored: 1, 4 and 8 clients for 20 s each.
# bench_plc too: PLC poll latency / throughput against a bare libmodbus server, 5 runs of 1 s.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${STEVEDORE_BUILD_DIR:-build}
cmake --build "$build" >/dev/null
for b in "$build"/bench/bench_*; do
  [ -x "$b" ] || continue
  echo "== $(basename "$b")"
  if [ "$(basename "$b")" = bench_service_load ]; then
    [ -n "${1:-}" ] || "$b" --clients 1,4,8 --seconds 20
    continue
  fi
  if [ "$(basename "$b")" = bench_plc ]; then  # its own program: a table of medians
    [ -n "${1:-}" ] || "$b" --runs 5 --seconds 1
    continue
  fi
  if [ "$(basename "$b")" = bench_segmenters ]; then
    [ -n "${1:-}" ] || "$b" --reps 3 --profiles 300
    continue
  fi
  "$b" --benchmark_repetitions=5 --benchmark_report_aggregates_only=true \
       ${1:+--benchmark_filter="$1"} 2>&1 | grep -E "median|^Benchmark|^-|Run on|CPU"
done
