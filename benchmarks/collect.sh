#!/usr/bin/env bash
# After benchmarks/reproduce.sh: the final greedy evaluation of every run of ENV_ID
# (EPISODES, default 100, test seed 1000), its small logs into results/reduced_budget/<scenario>/,
# its columns of the paper's table beside ours (report.md) and the learning curves of the
# team reward and of each METRIC:
#
#   benchmarks/collect.sh ENV_ID METRIC...      e.g. benchmarks/collect.sh PredatorPrey-SPP-v0 captures
#
# Then `sb3-mqf report -f results/reduced_budget --paper` renders the tables over every scenario.
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 1 ] || { sed -n 2,8p "$0"; exit 2; }
ENV=$1; shift
LOGS=${LOGS:-logs/reproduce}
EPISODES=${EPISODES:-100}
OUT=${OUT:-results/reduced_budget/$(benchmarks/scenario_dir.sh "$ENV")}
for run in "$LOGS"/*/"${ENV}"_*/; do
  [ -f "$run/$ENV.zip" ] || { echo "skip $run (no final model)"; continue; }
  [ -f "$run/final_evaluation.json" ] || .venv/bin/sb3-mqf evaluate "$run" -n "$EPISODES" --seed 1000 > /dev/null
  algo=$(basename "$(dirname "$run")")
  dest="$OUT/$algo/$(basename "$run")"; mkdir -p "$dest"
  cp "$run"/evaluations.* "$run"/config.yml "$run"/final_evaluation.json "$dest"/
done
.venv/bin/sb3-mqf report -f "$OUT" --paper --env "$ENV" -o "$OUT/report.md"
for metric in reward "$@"; do
  .venv/bin/sb3-mqf plot -f "$OUT" --env "$ENV" --metric "$metric" -o "$OUT/curves_$metric.png"
done
