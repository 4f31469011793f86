#!/usr/bin/env bash
# Reduced-budget reproduction of one scenario of the paper's tables:
#
#   benchmarks/reproduce.sh ENV_ID STEPS LEARNING_STARTS EVAL_FREQ ALGO...
#   e.g. benchmarks/reproduce.sh LandmarkCapture-2A2L-v0 10000 1000 1000 mqf iqf iddpg
#
# Trains each ALGO with seeds $SEEDS (default 0 1 2) for STEPS environment steps, learning
# from LEARNING_STARTS (the paper: 10 000), with a greedy evaluation every EVAL_FREQ steps
# over $EVAL_EPISODES (default 10) episodes; every other hyperparameter is the paper's (zoo_configs/<algo>.yml).
# The small evaluation logs (not the models) are copied to results/reduced_budget/<scenario>/ as each
# algorithm finishes, so a stopped study keeps what it measured. Then benchmarks/collect.sh.
# N_JOBS (default 2) runs seeds in parallel; with N_JOBS=1, set OMP_NUM_THREADS to share cores.
# LOGS (default logs/reproduce) and OUT (default results/reduced_budget/<scenario>) keep a second budget apart.
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 5 ] || { sed -n 2,12p "$0"; exit 2; }
ENV=$1 STEPS=$2 STARTS=$3 EVAL_FREQ=$4; shift 4
LOGS=${LOGS:-logs/reproduce}
SEEDS=${SEEDS:-0 1 2}
N_JOBS=${N_JOBS:-2}
OUT=${OUT:-results/reduced_budget/$(benchmarks/scenario_dir.sh "$ENV")}
for algo in "$@"; do
  # shellcheck disable=SC2086
  .venv/bin/sb3-mqf train --algo "$algo" --env "$ENV" -n "$STEPS" --seeds $SEEDS --n-jobs "$N_JOBS" \
    -f "$LOGS" --eval-freq "$EVAL_FREQ" --eval-episodes "${EVAL_EPISODES:-10}" --no-progress --verbose 0 \
    --hyperparams learning_starts:"$STARTS"
  for run in "$LOGS/$algo/${ENV}"_*/; do
    dest="$OUT/$algo/$(basename "$run")"; mkdir -p "$dest"
    cp "$run"/evaluations.* "$run"/config.yml "$dest"/
  done
done
