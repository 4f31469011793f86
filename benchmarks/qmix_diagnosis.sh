#!/usr/bin/env bash
# Why does MQF-QMIX not learn 2A2L? Short runs (6 000 environment steps, learning from
# 1 000, seed 0) of mqf_qmix with one change each, plus MQF-VDN as the reference, logging
# SB3's train/q_mean (the mean predicted Q_tot of the sampled batches) every 10 agent
# episodes and a 10-episode greedy evaluation every 1 000 steps. Writes
# docs/results/qmix_diagnosis.md: per variant, Q_tot at the last log and the evaluations.
# Each variant takes about 5 minutes on one core; OMP_NUM_THREADS=1, run VARIANTS in parallel
# by hand if you have more cores.
set -euo pipefail
cd "$(dirname "$0")/.."
LOGS=${LOGS:-logs/qmix_diag}
mkdir -p "$LOGS"
run() { name=$1 algo=$2; shift 2
  [ -f "$LOGS/$name.log" ] && grep -q "model saved" "$LOGS/$name.log" && return
  .venv/bin/sb3-mqf train --algo "$algo" --env LandmarkCapture-2A2L-v0 -n 6000 --seed 0 -f "$LOGS/$name" \
    --eval-freq 1000 --eval-episodes 10 --no-progress --verbose 1 --log-interval 10 \
    --hyperparams learning_starts:1000 "$@" > "$LOGS/$name.log" 2>&1
}
KW="net_arch=[256, 256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, n_action_samples=1000"
run vdn mqf
run default mqf_qmix
run clip10 mqf_qmix max_grad_norm:10
run clip10_lr5e-4 mqf_qmix max_grad_norm:10 learning_rate:0.0005
run huber_clip10 mqf_qmix loss:"'huber'" max_grad_norm:10
run double_q mqf_qmix double_q:True
run twin_critics mqf_qmix "policy_kwargs:dict($KW, n_critics=2)"
run lr1e-4 mqf_qmix learning_rate:0.0001
run tau1e-3 mqf_qmix tau:0.001
run embed8 mqf_qmix "mixer_kwargs:dict(embed_dim=8, hypernet_embed=16)"
run double_q_tau1e-3_clip10 mqf_qmix double_q:True tau:0.001 max_grad_norm:10
.venv/bin/python - "$LOGS" <<'PY'
import csv, re, sys
from pathlib import Path

import yaml

logs = Path(sys.argv[1])
rows = [
    "| variant | overrides of zoo_configs/mqf_qmix.yml (or mqf.yml) | Q_tot at step 2 000 / at the end "
    "| greedy team reward at 1 000, 2 000, ..., 6 000 steps |",
    "|---|---|---|---|",
]
for log in sorted(logs.glob("*.log"), key=lambda p: (p.stem != "vdn", p.stem != "default", p.stem)):
    text = log.read_text()
    if "model saved" not in text:
        continue  # unfinished
    # SB3's log table: total_timesteps (agent transitions, 2 per environment step) and train/q_mean
    q_at = {}
    for block in re.split(r"^-+$", text, flags=re.M):
        steps, q = re.search(r"total_timesteps\s*\|\s*(\d+)", block), re.search(r"q_mean\s*\|\s*(\S+)", block)
        if steps and q:
            q_at[int(steps.group(1)) // 2] = float(q.group(1))
    first = next((q for steps, q in sorted(q_at.items()) if steps >= 2000), float("nan"))
    last = q_at[max(q_at)] if q_at else float("nan")
    run = next(logs.glob(f"{log.stem}/*/*/config.yml")).parent
    command = yaml.safe_load((run / "config.yml").read_text())["command"]
    change = command.split("learning_starts:1000", 1)[1].strip() or "-"
    rewards = [f"{float(r['reward_mean']):.2f}" for r in csv.DictReader((run / "evaluations.csv").open())]
    rows.append(f"| {log.stem} | `{change}` | {first:.1f} / {last:.1f} | {', '.join(rewards)} |")
out = Path("docs/results/qmix_diagnosis.md")
out.write_text(
    "MQF on 2A2L, 6 000 environment steps, learning from 1 000, seed 0 (`bash benchmarks/qmix_diagnosis.sh`).\n"
    "Q_tot: SB3's `train/q_mean`, the mean predicted mixed value of the training batches.\n\n"
    + "\n".join(rows) + "\n"
)
print(out.read_text())
PY
