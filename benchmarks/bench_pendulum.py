"""QF against SB3's TD3 and DDPG on Pendulum-v1: greedy return and wall-clock per step.

Why: QF replaces the actor of TD3/DDPG by a max over sampled actions; this checks
that it learns Pendulum as well, at a comparable cost per environment step, under
the same update ratio, batch, width and exploration noise. Runs are interleaved
seed by seed (all algorithms for seed 0, then seed 1, ...) so that noise from a
shared machine hits every algorithm alike.

Run (the full benchmark, ~9 runs)::

    nice -n 10 .venv/bin/python benchmarks/bench_pendulum.py --steps 20000 --seeds 0 1 2

Results go to ``results/benchmarks/bench_pendulum.json`` (rewritten after every run, so a
partial run keeps what it finished) and a Markdown table is printed at the end.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import stable_baselines3
import torch as th
from stable_baselines3 import DDPG, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.noise import NormalActionNoise

from sb3_mqf import QF

ENV_ID = "Pendulum-v1"
NET_ARCH = [256, 256]
NOISE_SIGMA = 0.1
QF_VARIANTS = {"QF-legendre3": ("legendre", 3), "QF-polynomial2": ("polynomial", 2)}
ALGOS = (*QF_VARIANTS, "TD3", "DDPG")
# Picked by a 1-seed, reduced-budget comparison of the two QF variants (see docs/benchmarks.md).
DEFAULT_ALGOS = ("QF-polynomial2", "TD3", "DDPG")


def make_model(algo: str, seed: int, learning_starts: int, batch_size: int) -> BaseAlgorithm:
    """Build one algorithm with the shared settings (update ratio, batch, width, noise)."""
    env = Monitor(gym.make(ENV_ID))
    n_actions = int(np.prod(env.action_space.shape))
    noise = NormalActionNoise(np.zeros(n_actions), np.full(n_actions, NOISE_SIGMA))
    common: dict[str, Any] = dict(
        learning_starts=learning_starts,
        batch_size=batch_size,
        train_freq=1,
        gradient_steps=1,
        action_noise=noise,
        seed=seed,
        device="cpu",
        verbose=0,
    )
    if algo in QF_VARIANTS:
        basis, rank = QF_VARIANTS[algo]
        return QF(
            "MlpQFunctional",
            env,
            learning_rate=1e-3,  # as examples/quickstart.py; TD3/DDPG's default is 1e-3 too
            exploration_initial_eps=0.0,
            exploration_final_eps=0.0,
            policy_kwargs=dict(net_arch=NET_ARCH, basis=basis, rank=rank),
            **common,
        )
    cls = {"TD3": TD3, "DDPG": DDPG}[algo]
    return cls("MlpPolicy", env, policy_kwargs=dict(net_arch=NET_ARCH), **common)


class PeriodicEval(BaseCallback):
    """Greedy evaluation every ``every`` steps; keeps its own time so it can be left out of the per-step cost."""

    def __init__(self, eval_env: gym.Env, every: int, n_episodes: int):
        super().__init__()
        self.eval_env = eval_env
        self.every = every
        self.n_episodes = n_episodes
        self.curve: list[dict[str, float]] = []
        self.eval_seconds = 0.0

    def evaluate(self) -> float:
        start = time.perf_counter()
        mean, std = evaluate_policy(
            self.model, self.eval_env, n_eval_episodes=self.n_episodes, deterministic=True
        )
        self.eval_seconds += time.perf_counter() - start
        self.curve.append(dict(step=self.num_timesteps, mean=float(mean), std=float(std)))
        return float(mean)

    def _on_step(self) -> bool:
        if self.every > 0 and self.num_timesteps % self.every == 0:
            self.evaluate()
        return True


def run_one(algo: str, seed: int, args: argparse.Namespace) -> dict[str, Any]:
    """Train one (algorithm, seed), evaluate along the way and at the end, and time it."""
    model = make_model(algo, seed, args.learning_starts, args.batch_size)
    eval_env = Monitor(gym.make(ENV_ID))
    eval_env.reset(seed=10_000 + seed)
    callback = PeriodicEval(eval_env, args.eval_every, args.eval_episodes)
    start = time.perf_counter()
    model.learn(args.steps, callback=callback)
    seconds = time.perf_counter() - start - callback.eval_seconds
    if not callback.curve or callback.curve[-1]["step"] != model.num_timesteps:
        callback.evaluate()
    final = callback.curve[-1]
    return dict(
        algo=algo,
        seed=seed,
        steps=int(model.num_timesteps),
        final_mean_return=final["mean"],
        final_std_return=final["std"],
        train_seconds=seconds,
        seconds_per_step=seconds / model.num_timesteps,
        curve=callback.curve,
    )


def summarise(runs: list[dict[str, Any]], algos: list[str]) -> list[dict[str, Any]]:
    """Per algorithm: mean and spread over seeds of the final return and of the seconds per step."""
    rows = []
    for algo in algos:
        mine = [r for r in runs if r["algo"] == algo]
        if not mine:
            continue
        returns = [r["final_mean_return"] for r in mine]
        per_step = [r["seconds_per_step"] for r in mine]
        curve_steps = sorted({p["step"] for r in mine for p in r["curve"]})
        curve = {
            str(s): statistics.fmean(p["mean"] for r in mine for p in r["curve"] if p["step"] == s)
            for s in curve_steps
        }
        rows.append(
            dict(
                algo=algo,
                n_seeds=len(mine),
                return_mean=statistics.fmean(returns),
                return_std=statistics.pstdev(returns),
                returns=returns,
                ms_per_step=1e3 * statistics.fmean(per_step),
                mean_return_by_step=curve,
            )
        )
    return rows


def markdown(summary: list[dict[str, Any]], runs: list[dict[str, Any]], reference: str) -> str:
    """Table of the summary; time ratios to ``reference`` are taken per seed (same seed block, same load), then averaged."""
    ref_time = {r["seed"]: r["seconds_per_step"] for r in runs if r["algo"] == reference}
    steps = sorted({int(s) for r in summary for s in r["mean_return_by_step"]})
    head = (
        "| algorithm | seeds | final return (mean +- std over seeds) | per-seed returns "
        f"| ms / env step (mean; per seed) | time / {reference}'s (per-seed mean) |"
    )
    head += "".join(f" return @ {s} |" for s in steps)
    lines = [head, "|" + "---|" * (6 + len(steps))]
    for r in summary:
        mine = [x for x in runs if x["algo"] == r["algo"]]
        ratios = [x["seconds_per_step"] / ref_time[x["seed"]] for x in mine if x["seed"] in ref_time]
        ratio = f"{statistics.fmean(ratios):.2f}x" if ratios else "-"
        per_seed = ", ".join(f"{x:.0f}" for x in r["returns"])
        per_seed_ms = ", ".join(f"{1e3 * x['seconds_per_step']:.1f}" for x in mine)
        row = (
            f"| {r['algo']} | {r['n_seeds']} | {r['return_mean']:.1f} +- {r['return_std']:.1f} | {per_seed} "
            f"| {r['ms_per_step']:.1f}; {per_seed_ms} | {ratio} |"
        )
        row += "".join(f" {r['mean_return_by_step'].get(str(s), float('nan')):.0f} |" for s in steps)
        lines.append(row)
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="environment steps per run")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--algos", nargs="+", choices=ALGOS, default=list(DEFAULT_ALGOS))
    parser.add_argument("--learning-starts", type=int, default=1_000)
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--eval-every", type=int, default=5_000, help="0: evaluate only at the end")
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--out", type=Path, default=Path("results/benchmarks/bench_pendulum.json"))
    parser.add_argument("--table-only", action="store_true", help="print the table of an existing --out JSON")
    args = parser.parse_args()
    if args.table_only:
        data = json.loads(args.out.read_text())
        algos = data["meta"]["command_args"]["algos"]
        print(markdown(data["summary"], data["runs"], reference=algos[0]))
        return
    th.set_num_threads(1)
    meta = dict(
        command_args=vars(args) | {"out": str(args.out)},
        machine=f"{platform.machine()}, {platform.processor() or 'cpu'}, torch {th.__version__} "
        f"({th.get_num_threads()} thread), SB3 {stable_baselines3.__version__}, Python {platform.python_version()}",
        settings=dict(
            env=ENV_ID,
            net_arch=NET_ARCH,
            noise_sigma_scaled=NOISE_SIGMA,
            train_freq=1,
            gradient_steps=1,
            qf="lr 1e-3, 1 coefficient net, 1000 action samples, tanh; eps-greedy off",
            td3_ddpg="SB3 defaults (lr 1e-3, ReLU) except net_arch, learning_starts, noise",
        ),
    )
    runs: list[dict[str, Any]] = []
    args.out.parent.mkdir(parents=True, exist_ok=True)
    for seed in args.seeds:  # interleaved: every algorithm for this seed before the next seed
        for algo in args.algos:
            run = run_one(algo, seed, args)
            runs.append(run)
            print(
                f"{algo} seed {seed}: return {run['final_mean_return']:.1f}, "
                f"{1e3 * run['seconds_per_step']:.2f} ms/step, curve "
                + ", ".join(f"{p['step']}:{p['mean']:.0f}" for p in run["curve"]),
                flush=True,
            )
            summary = summarise(runs, args.algos)
            args.out.write_text(json.dumps(dict(meta=meta, summary=summary, runs=runs), indent=2) + "\n")
    print()
    print(markdown(summarise(runs, args.algos), runs, reference=args.algos[0]))


if __name__ == "__main__":
    main()
