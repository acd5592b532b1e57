#!/usr/bin/env bash
# Times every plane segmenter at its defaults and with its cost parameters at their upper
# bounds on a full LMS4000 sweep (1200 profiles, ~1 M points), for docs/segmenters.md
# ("Cost bounds"):
#   bench/segmenter_cost_bounds.sh BUILD_DIR [METHOD ...]
# One line per run: method, settings, exit code, the segmenter's own total [ms], segments,
# wall time and peak memory of the process, load average when it ended.
set -uo pipefail
build=$(cd "$1" && pwd)
shift
cli=$build/apps/stevedore/stevedore
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$cli" simulate --scene standard --seed 1 --profiles 1200 --colour --out "$work" >/dev/null || exit 1
scan=$work/scan.ply

run() {
  local m=$1
  shift
  local args=() p
  for p in "$@"; do args+=(--param "$p"); done
  /usr/bin/time -f "%e s wall, %M KB peak" "$cli" segment --method "$m" "$scan" "${args[@]}" \
    >"$work/log" 2>&1
  local rc=$?
  printf '%s | %s | rc %s | %s ms | %s | %s | load %s\n' "$m" "${*:-defaults}" "$rc" \
    "$(grep -o 'total [0-9.]*' "$work/log" | tail -1 | cut -d' ' -f2)" \
    "$(head -1 "$work/log" | grep -o '[0-9]* segments')" "$(tail -1 "$work/log")" \
    "$(cut -d' ' -f1 /proc/loadavg)"
}

declare -A worst=(
  [ransac]="max_planes=200 max_iterations=10000 score_sample=1000 min_inliers=3 min_remaining_fraction=0 probability=0.999999"
  [region_growing]="neighbours=100 normal_radius_m=0.05 threads=256"
  [conditional_euclidean]="radius_m=0.025 normal_radius_m=0.05 min_cluster_size=1 threads=256"
  [difference_of_normals]="small_radius_m=0.05 large_radius_m=0.15 cluster_tolerance_m=0.025 min_cluster_size=1 threshold=1 threads=256"
  [supervoxel]="voxel_resolution_m=0.008 seed_resolution_m=4 min_segment_size=1"
  [color_region_growing]="neighbours=100 radius_m=0.05 min_segment_size=1 threads=256"
  [grg]="mask_radius=12 mask_frame_step=1 mask_point_step=2 threads=256"
  [graph_segmentation]="normal_radius_m=0.05 edge_cut_m=10 min_size=1 threads=256"
  [segment_growing]="neighbours=100 majority_radius_m=0.2 normal_radius_m=0.05 min_segment_size=1 threads=256"
)
methods=("$@")
((${#methods[@]})) || methods=(ransac region_growing conditional_euclidean difference_of_normals
  supervoxel color_region_growing grg graph_segmentation segment_growing)
for m in "${methods[@]}"; do
  run "$m"
  # shellcheck disable=SC2086 # the settings are words
  run "$m" ${worst[$m]}
done
