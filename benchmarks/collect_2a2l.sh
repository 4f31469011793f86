#!/usr/bin/env bash
# After benchmarks/reproduce_2a2l.sh: final greedy evaluation of every run (100 episodes),
# the small logs (evaluations, configs, final evaluations; not the models) into
# docs/results/2a2l/, the paper-side-by-side table and the learning curves.
set -euo pipefail
cd "$(dirname "$0")/.."
ENV=LandmarkCapture-2A2L-v0
LOGS=${LOGS:-logs/reproduce}
EPISODES=${EPISODES:-100}
OUT=docs/results/2a2l
for run in "$LOGS"/*/"${ENV}"_*/; do
  [ -f "$run/$ENV.zip" ] || { echo "skip $run (no final model)"; continue; }
  [ -f "$run/final_evaluation.json" ] || .venv/bin/sb3-mqf evaluate "$run" -n "$EPISODES" --seed 1000 > /dev/null
  algo=$(basename "$(dirname "$run")")
  dest="$OUT/$algo/$(basename "$run")"; mkdir -p "$dest"
  cp "$run"/evaluations.* "$run"/config.yml "$run"/final_evaluation.json "$dest"/
done
.venv/bin/sb3-mqf report -f "$LOGS" --paper --table 1 -o "$OUT/report.md"
.venv/bin/sb3-mqf plot -f "$LOGS" --env "$ENV" -o "$OUT/curves_team_reward.png"
.venv/bin/sb3-mqf plot -f "$LOGS" --env "$ENV" --metric success -o "$OUT/curves_success.png"
