#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/) with clang++ -fsanitize=fuzzer,address,undefined in their
# own build directory and runs each for a fixed number of runs, seeded from the repository's own
# data: the real TiM telegrams (cola_b, pcapng), the real PCD files and what fuzz_seeds
# --generated writes with the project's writers (scan_io, recording, modbus, detect_params,
# cell_yaml), the cell example and the regression inputs of tests/data/fuzz/<target>/.
# Exit status 0 = no crash, no leak, no sanitizer report, no property violation.
#
#   tools/fuzz.sh                 # 200000 runs per target
#   RUNS=1000000 tools/fuzz.sh    # longer
#   FRESH=1 tools/fuzz.sh         # forget the corpus grown by earlier runs
# Env: RUNS, JOBS (build parallelism, default 2), BUILD_DIR (default ../build-fuzz beside the
# project). The seed capture is tests/data/real's TiM recording. The corpus grown by
# a run is kept in BUILD_DIR/fuzz/work/corpus and reused by the next run unless FRESH=1.
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/../build-fuzz}
runs=${RUNS:-200000}
jobs=${JOBS:-2}
capture=$root/tests/data/real/sick_scan_xd_tim_cola_b_test.pcapng

[[ -f $capture ]] || { echo "fuzz.sh: $capture not found" >&2; exit 2; }
command -v clang++ >/dev/null || { echo "fuzz.sh: clang++ not found" >&2; exit 2; }

launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ "${launcher[@]}" \
  -DSTEVEDORE_BUILD_FUZZ=ON -DSTEVEDORE_BUILD_TESTS=OFF -DSTEVEDORE_BUILD_BENCH=OFF >/dev/null
targets=(cola_b pcapng scan_io recording modbus detect_params cell_yaml)
build_start=$(date +%s)
cmake --build "$build" -j "$jobs" --target "${targets[@]/%/_fuzz}" fuzz_seeds
echo "fuzz.sh: build took $(($(date +%s) - build_start)) s"

work=$build/fuzz/work
rm -rf "$work/seeds" "$work/artifacts"
[[ ${FRESH:-0} == 1 ]] && rm -rf "$work/corpus"
for t in "${targets[@]}"; do mkdir -p "$work/seeds/$t" "$work/corpus/$t"; done
mkdir -p "$work/artifacts"
"$build/fuzz/fuzz_seeds" "$capture" "$work/seeds/cola_b"
cp "$capture" "$work/seeds/pcapng/"
"$build/fuzz/fuzz_seeds" --generated "$work/seeds"
cp "$root"/tests/data/real/*.pcd "$work/seeds/scan_io/"
cp "$root/deploy/cell.example.yaml" "$work/seeds/cell_yaml/"
for t in "${targets[@]}"; do  # the inputs that crashed a target once
  [[ -d $root/tests/data/fuzz/$t ]] && cp "$root/tests/data/fuzz/$t"/* "$work/seeds/$t/"
done

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

run() {  # target max_len
  local target=$1 max_len=$2 log=$work/$1.log start end
  start=$(date +%s)
  if ! "$build/fuzz/$target" -runs="$runs" -seed=1 -max_len="$max_len" -print_final_stats=1 \
      -artifact_prefix="$work/artifacts/$target-" "$work/corpus/${target%_fuzz}" \
      "$work/seeds/${target%_fuzz}" >"$log" 2>&1; then
    tail -n 40 "$log" >&2
    echo "fuzz.sh: $target FAILED (log: $log, artifacts: $work/artifacts)" >&2
    exit 1
  fi
  end=$(date +%s)
  echo "fuzz.sh: $target clean: $(grep -Eo 'stat::number_of_executed_units: *[0-9]+' "$log" |
    grep -Eo '[0-9]+$') runs in $((end - start)) s, $(grep -Eo 'cov: [0-9]+' "$log" | tail -1)," \
    "corpus $(ls "$work/corpus/${target%_fuzz}" | wc -l) files"
}

run cola_b_fuzz 16384
run pcapng_fuzz 65536
run scan_io_fuzz 16384
run recording_fuzz 16384
run modbus_fuzz 1024  # one loopback connection an input, still ~3000 runs/s
run detect_params_fuzz 4096
run cell_yaml_fuzz 8192
