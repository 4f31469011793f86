#!/usr/bin/env bash
# Does MQF-QMIX learn once its mixer reads a standardised global state?
#
# Runs of MQF-VDN (mqf), MQF-QMIX with the state standardisation (mqf_qmix, the default),
# the same with the standardised state scaled by 0.1 (qmix_scale01), MQF-QMIX on the raw
# concatenated observations (normalize_state:False) and pymarl's QMIX recipe
# (mqf_qmix_pymarl), and MQF-QMIX with softmax mixing weights that bound its gain
# (qmix_softmax, mixer_kwargs weights='softmax') on 2A2L, plus one seed each of VDN and QMIX on 2A1W, in the order listed
# at the bottom (the first ten were run for results/qmix/diagnosis.md).
#
# Every run logs SB3's train/q_mean (the mean predicted Q_tot of the training batches) to
# <folder>/train_logs/<job>.log, evaluates greedily every 2 000 steps on 10 episodes (2A1W:
# 10 000 steps, 5 episodes) and is then evaluated by `sb3-mqf evaluate -n 50` (2A1W: -n 10).
# MEASURE below plays 20 greedy episodes of the final model (5 on 2A1W) and writes
# <run>/returns.json: the discounted team return G_0 of an episode; the discounted
# return-to-go G_t of its steps, with the rewards continued 300 steps past the time limit
# (the value Q_tot estimates, since the targets bootstrap through time limits); the model's
# own Q_tot of the greedy actions on the same states; the agents' sum_i Q_i; and the mixer's
# gain dQ_tot/dQ_i (VDN: 1). TABLE writes <OUT>/summary.md from all runs. Model files,
# replay buffers and checkpoints are deleted afterwards.
#
#   bash benchmarks/qmix_diagnosis.sh                # every job, JOBS=2 at a time
#   bash benchmarks/qmix_diagnosis.sh 2a2l:vdn:0 ... # some jobs: <scenario>:<variant>:<seed>
#
# One 2A2L run (20 000 steps, 1 000 action samples, one gradient step per step) takes about
# 10 minutes on one core. OMP_NUM_THREADS=1 and nice are set here.
set -euo pipefail
cd "$(dirname "$0")/.."
export OUT=${OUT:-results/qmix}
export PY=${PY:-.venv/bin/python} SB3MQF=${SB3MQF:-.venv/bin/sb3-mqf}
export N_2A2L=${N_2A2L:-20000} N_2A1W=${N_2A1W:-20000}
JOBS=${JOBS:-2}

export KW="net_arch=[256, 256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, n_action_samples=1000"

one() {  # <scenario>:<variant>:<seed>
  IFS=: read -r scen variant seed <<< "$1"
  case $scen in
    2a2l) env=LandmarkCapture-2A2L-v0 n=$N_2A2L freq=2000 episodes=10 final=50
          # epsilon 1 -> 0.05 over the first 5 000 steps (see results/qmix/diagnosis.md)
          common=(learning_starts:1000 exploration_fraction:$(awk "BEGIN{print 5000/$N_2A2L}")) ;;
    2a1w) env=MultiWalkerLegs-2A1W-v0 n=$N_2A1W freq=10000 episodes=5 final=10 common=(learning_starts:1000) ;;
  esac
  case $variant in
    vdn) algo=mqf extra=() ;;
    qmix) algo=mqf_qmix extra=() ;;
    qmix_raw) algo=mqf_qmix extra=(normalize_state:False) ;;
    pymarl) algo=mqf_qmix_pymarl extra=() ;;
    qmix_scale01) algo=mqf_qmix extra=("policy_kwargs:dict($KW, state_norm_scale=0.1)") ;;
    qmix_softmax) algo=mqf_qmix extra=("mixer_kwargs:dict(weights='softmax')") ;;
  esac
  dir=$OUT/$scen/$variant
  mkdir -p "$dir/train_logs"
  log=$dir/train_logs/${variant}_seed$seed.log
  if ! { [ -f "$log" ] && grep -q "model saved" "$log"; }; then
    OMP_NUM_THREADS=1 nice -n 10 $SB3MQF train --algo "$algo" --env "$env" -n "$n" --seed "$seed" \
      -f "$dir" --eval-freq "$freq" --eval-episodes "$episodes" --no-progress --verbose 1 --log-interval 10 \
      --hyperparams "${common[@]}" "${extra[@]}" > "$log" 2>&1
  fi
  run=$(grep -o '^[^ ]*: trained [0-9]* env steps' "$log" | tail -1 | cut -d: -f1)
  [ -f "$run/final_evaluation.json" ] ||
    OMP_NUM_THREADS=1 nice -n 10 $SB3MQF evaluate "$run" -n "$final" >> "$log" 2>&1
  [ -f "$run/returns.json" ] || OMP_NUM_THREADS=1 nice -n 10 "$PY" -c "$MEASURE" "$run" >> "$log" 2>&1
  [ -f "$run/returns.json" ] && rm -rf "$run"/*.zip "$run"/replay_buffer.pkl "$run"/checkpoint*
}
export -f one

export MEASURE=$(cat <<'PY'
import json, sys
from pathlib import Path

import numpy as np
import torch as th
import yaml

from sb3_mqf import MQF
from sb3_mqf.envs.env_util import make_vec_env

run = Path(sys.argv[1])
config = yaml.safe_load((run / "config.yml").read_text())
env_id = config["env"]
model = MQF.load(run / f"{env_id}.zip", device="cpu")
walker = env_id.startswith("MultiWalker")
limit, extra, episodes = (500, 0, 5) if walker else (50, 300, 20)
env = make_vec_env(env_id, layout="agents", seed=10_000, env_kwargs=dict(max_cycles=limit + extra))
n_agents, gamma, weight = model.n_agents, model.gamma, 1.0  # MQF learns the plain sum of rewards
model.policy.set_training_mode(False)
g0, g_t, q_t, agent_sum, gain = [], [], [], [], []
for _ in range(episodes):
    obs, rewards, preds, sums, gains = env.reset(), [], [], [], []
    for _ in range(limit + extra):
        actions, _ = model.predict(obs, deterministic=True)
        o = th.as_tensor(obs, dtype=th.float32).reshape(1, n_agents, -1)
        a = th.as_tensor(model.policy.scale_action(actions), dtype=th.float32).reshape(1, n_agents, -1)
        with th.no_grad():
            agent_qs = model.policy.q_values(o, a)  # [1, critics, N]
        agent_qs.requires_grad_(True)
        q_tot = model.policy.mix(agent_qs, o.reshape(1, -1))
        (grad,) = th.autograd.grad(q_tot.sum(), agent_qs)
        preds.append(q_tot.mean().item())
        sums.append(agent_qs.sum(-1).mean().item())
        gains.append(grad.mean().item())
        obs, reward, done, _ = env.step(actions)
        rewards.append(weight * float(np.sum(reward)))
        if done.any():
            break
    r = np.asarray(rewards)
    disc = gamma ** np.arange(len(r))
    g0.append(float((r[:limit] * disc[:limit]).sum()))
    for t in range(min(limit, len(r))):
        g_t.append(float((r[t:] * disc[: len(r) - t]).sum()))
        q_t.append(preds[t])
        agent_sum.append(sums[t])
        gain.append(gains[t])
out = dict(
    episodes=episodes, extra_steps=extra, gamma=gamma,
    discounted_return_G0=float(np.mean(g0)), return_to_go_mean=float(np.mean(g_t)),
    q_tot_greedy_mean=float(np.mean(q_t)),
    agent_q_sum_mean=float(np.mean(agent_sum)),  # sum_i Q_i(s_i, a_i)
    mixer_gain_mean=float(np.mean(gain)),  # dQ_tot / dQ_i, mean over agents and states (VDN: 1)
)
(run / "returns.json").write_text(json.dumps(out, indent=2) + "\n")
print(json.dumps(out))
PY
)

export TABLE=$(cat <<'PY'
import csv, json, re, sys
from pathlib import Path

import yaml

out = Path(sys.argv[1])
rows = [
    "| scenario | variant | seed | steps | greedy team reward (50 ep.) | last eval (10 ep.) "
    "| Q_tot (train/q_mean, last 10 logs) | Q_tot on greedy states | G_0 | G_t (to go) "
    "| sum_i Q_i | mixer gain |",
    "|---|---|---|---|---|---|---|---|---|---|---|---|",
]
for config_path in sorted(out.glob("*/*/*/*/config.yml")):
    run = config_path.parent
    scen, variant = run.parts[-4], run.parts[-3]
    config = yaml.safe_load(config_path.read_text())
    seed = config.get("seed")
    log = out / scen / variant / "train_logs" / f"{variant}_seed{seed}.log"
    qs = [float(q) for q in re.findall(r"q_mean\s*\|\s*(\S+)", log.read_text())] if log.exists() else []
    q_train = sum(qs[-10:]) / len(qs[-10:]) if qs else float("nan")
    evals = list(csv.DictReader((run / "evaluations.csv").open())) if (run / "evaluations.csv").exists() else []
    last = float(evals[-1]["reward_mean"]) if evals else float("nan")
    steps = int(evals[-1]["timesteps"]) if evals else 0
    fe = run / "final_evaluation.json"
    final = json.loads(fe.read_text())["metrics"]["reward"] if fe.exists() else None
    ret = json.loads((run / "returns.json").read_text()) if (run / "returns.json").exists() else {}
    nan = float("nan")
    rows.append(
        f"| {scen} | {variant} | {seed} | {steps} | "
        + (f"{final['mean']:.2f} ± {final['ci95']:.2f}" if final else "-")
        + f" | {last:.2f} | {q_train:.2f} | {ret.get('q_tot_greedy_mean', nan):.2f} | "
        f"{ret.get('discounted_return_G0', nan):.2f} | {ret.get('return_to_go_mean', nan):.2f} | "
        f"{ret.get('agent_q_sum_mean', nan):.2f} | {ret.get('mixer_gain_mean', nan):.2f} |"
    )
(out / "summary.md").write_text("\n".join(rows) + "\n")
print("\n".join(rows))
PY
)

if [ $# -eq 0 ]; then
  set -- 2a2l:vdn:0 2a2l:qmix:0 2a2l:vdn:1 2a2l:qmix:1 2a2l:vdn:2 2a2l:qmix:2 \
    2a2l:pymarl:0 2a2l:qmix_scale01:0 2a1w:vdn:0 2a1w:qmix:0 \
    2a2l:pymarl:1 2a2l:pymarl:2 2a2l:qmix_scale01:1 2a2l:qmix_scale01:2 2a2l:qmix_raw:0
fi
printf '%s\n' "$@" | xargs -P "$JOBS" -I{} bash -c 'one {}'
"$PY" -c "$TABLE" "$OUT"
