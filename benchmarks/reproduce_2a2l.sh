#!/usr/bin/env bash
# Reduced-budget reproduction of the paper's 2A2L column (Table 1): every method,
# 3 seeds, 10 000 environment steps (2% of the paper's 500 000), learning from
# step 1 000 (paper: 10 000), greedy evaluation every 1 000 steps over 10 episodes.
# All other hyperparameters are the paper's (zoo_configs/<algo>.yml).
# Then benchmarks/collect_2a2l.sh evaluates every run and writes the table and curves.
set -euo pipefail
cd "$(dirname "$0")/.."
ENV=LandmarkCapture-2A2L-v0
LOGS=${LOGS:-logs/reproduce}
STEPS=${STEPS:-10000}
OUT=docs/results/2a2l
mkdir -p "$OUT"
for algo in mqf iqf iddpg maddpg_team maddpg cddpg cqf mqf_qmix; do
  .venv/bin/sb3-mqf train --algo "$algo" --env "$ENV" -n "$STEPS" --seeds 0 1 2 --n-jobs 2 \
    -f "$LOGS" --eval-freq 1000 --eval-episodes 10 --no-progress --hyperparams learning_starts:1000
  # keep the small evaluation logs (not the models) under docs/results as runs finish
  for run in "$LOGS/$algo/${ENV}"_*/; do
    dest="$OUT/$algo/$(basename "$run")"; mkdir -p "$dest"
    cp "$run"/evaluations.* "$run"/config.yml "$dest"/
  done
done
bash benchmarks/collect_2a2l.sh
