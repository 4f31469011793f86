"""Training throughput on LandmarkCapture-2A2L-v0: environment steps per second, same update ratio.

Why: the paper compares MQF with IQF and the DDPG family on sample efficiency;
this measures what each costs in wall-clock per environment step when all of
them do the same amount of learning: one gradient step on a minibatch of 512
per environment step, after the same number of random warm-up steps. Every
algorithm keeps its own paper architecture (QF family 3 x 256 tanh with 1000
sampled actions and one network per agent; IDDPG / CDDPG 2 x 256; MADDPG
3 x 256 ReLU, one actor and critic per agent).

One environment step is one step of the single env copy (both agents act), so
on the agents layout it is two SB3 timesteps. Runs are interleaved (every
algorithm once per repeat, in a rotated order) so that load on the shared
machine hits all of them alike; the table reports medians over repeats.

Run::

    nice -n 10 .venv/bin/python benchmarks/bench_throughput.py --warmup 2000 --steps 3000 --repeats 3

Results go to ``results/benchmarks/bench_throughput.json`` (rewritten after every run)
and a Markdown table is printed at the end.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
import warnings
from pathlib import Path
from typing import Any

import stable_baselines3
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_mqf import CDDPG, IDDPG, IQF, MADDPG, MQF
from sb3_mqf.envs import make_vec_env

#: The warm-up fills the replay buffer with random actions on purpose.
warnings.filterwarnings("ignore", message="learning_starts=")

ENV_ID = "LandmarkCapture-2A2L-v0"
ALGOS = ("MQF-VDN", "IQF", "IDDPG", "CDDPG", "MADDPG")
RESULTS = Path(__file__).resolve().parent.parent / "docs" / "results" / "bench_throughput.json"


def make_model(algo: str, warmup: int, batch_size: int, seed: int) -> tuple[BaseAlgorithm, int]:
    """Build ``algo`` on its layout with one gradient step per environment step.

    :param algo: one of :data:`ALGOS`
    :param warmup: environment steps of uniformly random actions before learning
    :param batch_size: minibatch size of every gradient step
    :param seed: random seed
    :return: the model and the number of SB3 timesteps per environment step
    """
    layout = "central" if algo == "CDDPG" else "agents"
    env = make_vec_env(ENV_ID, n_envs=1, layout=layout, seed=seed)
    per_step = env.num_envs  # SB3 counts one timestep per VecEnv index
    common: dict[str, Any] = dict(
        learning_starts=warmup * per_step,
        batch_size=batch_size,
        train_freq=1,
        gradient_steps=1,
        seed=seed,
        device="cpu",
    )
    if algo == "MQF-VDN":
        model = MQF("MlpQFunctional", env, mixer="vdn", share_parameters=False, **common)
    elif algo == "IQF":
        model = IQF("MlpQFunctional", env, share_parameters=False, **common)
    elif algo == "IDDPG":
        model = IDDPG("MlpPolicy", env, **common)
    elif algo == "CDDPG":
        model = CDDPG("MlpPolicy", env, **common)
    elif algo == "MADDPG":
        model = MADDPG("MlpPolicy", env, **common)
    else:
        raise ValueError(f"unknown algo {algo!r}; valid: {list(ALGOS)}")
    return model, per_step


def measure(algo: str, warmup: int, steps: int, batch_size: int, seed: int) -> dict[str, float]:
    """Fill the buffer with ``warmup`` random steps, then time ``steps`` training steps.

    :return: seconds and environment steps per second of the timed part
    """
    model, per_step = make_model(algo, warmup, batch_size, seed)
    model.learn(warmup * per_step)
    updates_before = model._n_updates
    start = time.perf_counter()
    model.learn(steps * per_step, reset_num_timesteps=False)
    seconds = time.perf_counter() - start
    updates = model._n_updates - updates_before
    if updates != steps:
        raise RuntimeError(f"{algo}: expected {steps} gradient steps in the timed part, got {updates}")
    return {"seconds": seconds, "env_steps_per_s": steps / seconds, "gradient_steps": updates}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--warmup", type=int, default=2000, help="random environment steps before learning")
    parser.add_argument("--steps", type=int, default=3000, help="timed environment steps of training")
    parser.add_argument("--batch-size", type=int, default=512)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--algos", nargs="+", default=list(ALGOS), choices=ALGOS)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args()
    th.set_num_threads(1)

    runs: list[dict[str, Any]] = []
    meta = {
        "env": ENV_ID,
        "warmup_env_steps": args.warmup,
        "timed_env_steps": args.steps,
        "batch_size": args.batch_size,
        "update_ratio": "1 gradient step per environment step",
        "torch": th.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "torch_threads": th.get_num_threads(),
    }
    for repeat in range(args.repeats):
        shift = repeat % len(args.algos)
        for algo in args.algos[shift:] + args.algos[:shift]:
            result = measure(algo, args.warmup, args.steps, args.batch_size, seed=repeat)
            runs.append({"algo": algo, "repeat": repeat, **result})
            print(f"repeat {repeat} {algo:8s} {result['env_steps_per_s']:7.1f} env steps/s", flush=True)
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(json.dumps({"meta": meta, "runs": runs}, indent=2) + "\n")

    medians = {
        algo: statistics.median(r["env_steps_per_s"] for r in runs if r["algo"] == algo)
        for algo in args.algos
    }
    ref = medians.get("IDDPG")
    print("\n| algorithm | env steps / s (median) | runs | vs IDDPG |")
    print("|---|---|---|---|")
    for algo in args.algos:
        values = ", ".join(f"{r['env_steps_per_s']:.1f}" for r in runs if r["algo"] == algo)
        ratio = f"{medians[algo] / ref:.2f}" if ref else "-"
        print(f"| {algo} | {medians[algo]:.1f} | {values} | {ratio} |")


if __name__ == "__main__":
    main()
