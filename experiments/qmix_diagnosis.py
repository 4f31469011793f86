"""The QMIX diagnosis's measurements (experiments/qmix_diagnosis.sh, results/qmix/diagnosis.md).

    python experiments/qmix_diagnosis.py measure RUN   # RUN/returns.json from 20 greedy episodes (2A1W: 5)
    python experiments/qmix_diagnosis.py table OUT     # OUT/summary.md over every run under OUT

``measure`` plays the final model greedily and writes the discounted team return G_0 of an
episode; the discounted return-to-go G_t of its steps, with the rewards continued 300 steps past
the time limit (the value Q_tot estimates, since the targets bootstrap through time limits); the
model's own Q_tot of the greedy actions on the same states; the agents' sum_i Q_i; and the mixer's
gain dQ_tot/dQ_i (VDN: 1). ``table`` puts them beside the training log's train/q_mean and the
evaluations.
"""

from __future__ import annotations

import csv
import json
import re
import sys
from pathlib import Path

import numpy as np
import torch as th
import yaml

from sb3_mqf import MQF
from sb3_mqf.envs.env_util import make_vec_env


def measure(path: str) -> None:
    """``<run>/returns.json``: what Q_tot estimates against what it predicts, on greedy episodes."""
    run = Path(path)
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
        episodes=episodes,
        extra_steps=extra,
        gamma=gamma,
        discounted_return_G0=float(np.mean(g0)),
        return_to_go_mean=float(np.mean(g_t)),
        q_tot_greedy_mean=float(np.mean(q_t)),
        agent_q_sum_mean=float(np.mean(agent_sum)),  # sum_i Q_i(s_i, a_i)
        mixer_gain_mean=float(np.mean(gain)),  # dQ_tot / dQ_i, mean over agents and states (VDN: 1)
    )
    (run / "returns.json").write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps(out))


def table(path: str) -> None:
    """``<out>/summary.md``: one row per run under ``<out>/<scenario>/<variant>/``."""
    out = Path(path)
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
        evals = (
            list(csv.DictReader((run / "evaluations.csv").open()))
            if (run / "evaluations.csv").exists()
            else []
        )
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


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] not in ("measure", "table"):
        sys.exit("usage: python experiments/qmix_diagnosis.py measure RUN | table OUT")
    {"measure": measure, "table": table}[sys.argv[1]](sys.argv[2])
