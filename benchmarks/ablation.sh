#!/usr/bin/env bash
# The ablation (benchmarks/ablation_arms.txt) on one scenario: each arm for BUDGET env steps, seeds
# 0..SEEDS-1 interleaved across arms (seed 0 of each, then seed 1, ...), JOBS (default 2) cells at a
# time under nice, one thread each. Cells are benchmarks/reproduce_cell.sh with the arm's ARM, LABEL
# and HYPERPARAMS; those already in $OUT (default results/ablation) are skipped, stopped ones resumed.
#
#   benchmarks/ablation.sh ENV_ID BUDGET SEEDS [ARM ...]          e.g. ... LandmarkCapture-5A5L-v0 50000 3 a_mse p_huber
#   benchmarks/ablation.sh --list ENV_ID BUDGET SEEDS [ARM ...]   the cells left, without running them
#   benchmarks/ablation.sh --cell ENV_ID BUDGET ARM SEED          one cell
#
# Arms A, P, IQF and IQF-authors are the presets themselves: run them here, or pass their folders
# (results/reproduction, results/authors_settings) to the report. Then
#   sb3-mqf report -f results/ablation [results/reproduction ...] --env ENV_ID --against MQF-authors MQF
#   sb3-mqf plot -f results/ablation [results/reproduction ...] --env ENV_ID
set -euo pipefail
cd "$(dirname "$0")/.."
export OUT=${OUT:-results/ablation} LOGS=${LOGS:-logs/ablation}
arm_line() {  # the fields of ARM's line: algo, label, hyperparams
  awk -F'|' -v arm="$1" '!/^#/ { name = $1; gsub(/^ +| +$/, "", name); if (name == arm) { print; found = 1 } }
    END { if (!found) exit 1 }' benchmarks/ablation_arms.txt
}
trim() { sed -E 's/^ +| +$//g' <<< "$1"; }
if [ "${1:-}" = --cell ]; then
  [ $# -eq 5 ] || { sed -n 2,15p "$0"; exit 2; }
  line=$(arm_line "$4") || { echo "ablation: no arm $4 in benchmarks/ablation_arms.txt" >&2; exit 2; }
  IFS='|' read -r _ algo label hyperparams <<< "$line"
  ARM=$4 LABEL=$(trim "$label") HYPERPARAMS=$(trim "$hyperparams") \
    exec benchmarks/reproduce_cell.sh "$2" "$(trim "$algo")" "$5" "$3"
fi
list=0
if [ "${1:-}" = --list ]; then list=1; shift; fi
[ $# -ge 3 ] || { sed -n 2,15p "$0"; exit 2; }
ENV=$1 BUDGET=$2 SEEDS=$3
shift 3
arms=("$@")
[ ${#arms[@]} -gt 0 ] || mapfile -t arms < <(awk -F'|' '!/^#/ && NF > 2 { gsub(/ /, "", $1); print $1 }' benchmarks/ablation_arms.txt)
for arm in "${arms[@]}"; do
  arm_line "$arm" > /dev/null || { echo "ablation: no arm $arm in benchmarks/ablation_arms.txt" >&2; exit 2; }
done
scenario=$(benchmarks/scenario_dir.sh "$ENV")
cells() {
  for ((seed = 0; seed < SEEDS; seed++)); do
    for arm in "${arms[@]}"; do
      [ -f "$OUT/$scenario/$arm/seed$seed/final_evaluation.json" ] || echo "$ENV $BUDGET $arm $seed"
    done
  done
}
if [ $list = 1 ]; then cells; exit 0; fi
cells | nice xargs -P "${JOBS:-2}" -L 1 "$0" --cell
