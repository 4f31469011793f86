#!/usr/bin/env bash
# The main job, small enough for a laptop (about 4 minutes on an idle 2-core machine): set up, train MQF on
# LandmarkCapture-2A2L-v0 for two seeds in parallel (settings: scripts/quickstart.yml, the
# paper's entry with a shorter warm-up and epsilon decay), evaluate each greedily over 100
# episodes, print a per-seed table and the mean over seeds beside the paper, and plot the
# learning curves. The paper's full-budget commands are in docs/pipeline.md.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
ENV=LandmarkCapture-2A2L-v0
LOGS=${LOGS:-logs/quickstart}
SB3_MQF=.venv/bin/sb3-mqf
$SB3_MQF train --algo mqf --env "$ENV" --conf-file scripts/quickstart.yml --seeds 0 1 --n-jobs 2 \
  -f "$LOGS" --eval-freq 1000 --eval-episodes 20
for run in "$LOGS"/mqf/"$ENV"_*/; do
  $SB3_MQF evaluate "$run" -n 100 > /dev/null
done
.venv/bin/python - "$LOGS" <<'PY'
import json, sys, pathlib, yaml
print("\nGreedy evaluation of each seed's final model, 100 episodes, mean +- 95% CI over episodes")
print(f"{'seed':>4}  {'team reward':>16}  {'success':>14}")
for run in sorted(pathlib.Path(sys.argv[1]).glob("mqf/*/final_evaluation.json")):
    seed = yaml.safe_load((run.parent / "config.yml").read_text())["seed"]
    m = json.loads(run.read_text())["metrics"]
    r, s = m["reward"], m["success"]
    print(f"{seed:>4}  {r['mean']:7.2f} +- {r['ci95']:5.2f}  {s['mean']:5.2f} +- {s['ci95']:5.2f}")
PY
echo
$SB3_MQF report -f "$LOGS" --env "$ENV" --table 1 --paper
$SB3_MQF plot --env "$ENV" -f "$LOGS" --metric success -o "$LOGS/mqf_2a2l_success.png"
$SB3_MQF plot --env "$ENV" -f "$LOGS" -o "$LOGS/mqf_2a2l.png"
