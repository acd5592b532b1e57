#!/usr/bin/env bash
# Runs every benchmark (Release build in build/) with 5 repetitions and prints medians.
#   tools/bench.sh [FILTER]     e.g. tools/bench.sh Normals
set -euo pipefail
cd "$(dirname "$0")/.."
build=${STEVEDORE_BUILD_DIR:-build}
cmake --build "$build" >/dev/null
for b in "$build"/bench/bench_*; do
  [ -x "$b" ] || continue
  echo "== $(basename "$b")"
  "$b" --benchmark_repetitions=5 --benchmark_report_aggregates_only=true \
       ${1:+--benchmark_filter="$1"} 2>&1 | grep -E "median|^Benchmark|^-|Run on|CPU"
done
