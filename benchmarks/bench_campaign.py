"""Campaign throughput: environment steps per second of a run built exactly as ``sb3-mqf train`` builds it.

Why: the campaign's runs are CPU-hours; this measures one run's speed in its learning phase
(after the YAML's warm-up), with the zoo's own YAML entry, env and model, so a change to any
layer (acting, env adapters, the gradient step) shows in the figure a campaign run gets.

Each run (``algo:env_id``, optionally ``|key:value,key:value`` overrides of its YAML entry) is
timed ``--repeats`` times, interleaved, in one process and one thread; ``--profile`` prints the
top of a cProfile of one timing instead.

Run::

    OMP_NUM_THREADS=1 nice .venv/bin/python benchmarks/bench_campaign.py \\
        --runs mqf:MultiWalkerLegs-2A1W-v0 "mqf:MultiWalkerLegs-2A1W-v0|n_envs:5" --steps 3000
"""

from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import statistics
import time
import warnings

import torch as th

from sb3_mqf.common.utils import indices_per_copy
from sb3_mqf.zoo.build import build_model, build_vec_env, prepare

warnings.filterwarnings("ignore", message="learning_starts=")


def build(algo: str, env_id: str, seed: int, overrides: list[str]) -> tuple[object, int, int]:
    """The model of ``sb3-mqf train --algo algo --env env_id``, its warm-up in SB3 timesteps and
    the SB3 timesteps of one environment step (one step of one copy: ``n_agents`` on the agents layout)."""
    hyperparams, _ = prepare(algo, env_id, overrides or None)
    venv = build_vec_env(algo, env_id, hyperparams, int(hyperparams.get("n_envs", 1)), seed)
    model = build_model(algo, hyperparams, venv, seed)
    per_env_step = indices_per_copy(venv)
    return model, int(hyperparams.get("learning_starts", 0)) * per_env_step, per_env_step


def time_learning(
    algo: str, env_id: str, steps: int, seed: int, overrides: list[str], profile: bool
) -> float:
    """Environment steps (summed over copies) per second over ``steps`` of them after the warm-up."""
    model, warmup, per_env_step = build(algo, env_id, seed, overrides)
    model.learn(warmup + model.n_envs)  # the warm-up and one step of every copy
    profiler = cProfile.Profile() if profile else None
    start = time.perf_counter()
    if profiler:
        profiler.enable()
    model.learn(steps * per_env_step, reset_num_timesteps=False)
    if profiler:
        profiler.disable()
        pstats.Stats(profiler).sort_stats("cumulative").print_stats(35)
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", nargs="+", required=True, help="algo:env_id[|key:value,...]")
    parser.add_argument("--steps", type=int, default=3000, help="learning-phase env steps timed")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--hyperparams", nargs="*", default=[], help="overrides for every run")
    parser.add_argument("--profile", action="store_true")
    args = parser.parse_args()
    th.set_num_threads(1)
    runs = []
    for run in args.runs:
        pair, _, extra = run.partition("|")
        algo, env_id = pair.split(":", 1)
        runs.append((run, algo, env_id, args.hyperparams + [kv for kv in extra.split(",") if kv]))
    if args.profile:
        for _, algo, env_id, overrides in runs:
            time_learning(algo, env_id, args.steps, args.seed, overrides, profile=True)
        return
    speeds: dict[str, list[float]] = {run[0]: [] for run in runs}
    for repeat in range(args.repeats):
        for name, algo, env_id, overrides in runs[repeat % len(runs) :] + runs[: repeat % len(runs)]:
            speed = time_learning(algo, env_id, args.steps, args.seed, overrides, profile=False)
            speeds[name].append(speed)
            print(f"{name}: {speed:.1f} env-steps/s", flush=True)
    print(json.dumps({k: round(statistics.median(v), 1) for k, v in speeds.items()}, indent=1))


if __name__ == "__main__":
    main()
