#!/usr/bin/env bash
# The main job, small enough for a laptop (a few minutes on 2 cores): set up, train MQF on
# LandmarkCapture-2A2L-v0 for two seeds at a short budget, evaluate greedily, plot the
# learning curve. The paper's full-budget commands are in docs/pipeline.md.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
ENV=LandmarkCapture-2A2L-v0
LOGS=${LOGS:-logs/quickstart}
.venv/bin/sb3-mqf train --algo mqf --env "$ENV" -n "${STEPS:-3000}" --seeds 0 1 --n-jobs 2 -f "$LOGS" \
  --eval-freq 250 --hyperparams learning_starts:500 batch_size:128 \
  "policy_kwargs:dict(net_arch=[64, 64], activation_fn=nn.Tanh, n_action_samples=200)"
.venv/bin/sb3-mqf evaluate --algo mqf --env "$ENV" -f "$LOGS" -n 100
.venv/bin/sb3-mqf plot --env "$ENV" -f "$LOGS" -o "$LOGS/mqf_2a2l.png"
echo "learning curve: $LOGS/mqf_2a2l.png"
