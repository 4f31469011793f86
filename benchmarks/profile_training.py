"""Where a training run's time goes: cProfile of MQF and IQF on LandmarkCapture-2A2L-v0.

Paper settings (3 x 256 tanh, one network per agent, batch 512, 1 000 sampled actions,
one gradient step per environment step). After ``--warmup`` random environment steps,
``--steps`` environment steps of training are profiled and split into environment
stepping, acting (greedy evaluation + exploration), replay sampling, the gradient
update (targets, loss, backward, Adam, soft target update) and logging.

Run: ``nice -n 10 .venv/bin/python benchmarks/profile_training.py``
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time

import torch as th

from sb3_mqf import IQF, MQF
from sb3_mqf.envs import make_vec_env

#: (label, module path fragment, function name); cumulative times, nested parts subtracted below.
PARTS = (
    ("environment stepping", "vec_env/base_vec_env.py", "step"),
    ("acting", "sb3_mqf/qf/qf.py", "predict"),
    ("replay sampling", "stable_baselines3/common/buffers.py", "sample"),
    ("gradient update", "sb3_mqf/qf/qf.py", "train"),
    ("logging", "stable_baselines3/common/off_policy_algorithm.py", "dump_logs"),
)


def cumulative(stats: pstats.Stats, fragment: str, name: str) -> float:
    return sum(
        v[3] for (path, _, func), v in stats.stats.items() if fragment in path and func.lstrip("_") == name
    )


def profile(cls, warmup: int, steps: int) -> dict[str, float]:
    env = make_vec_env("LandmarkCapture-2A2L-v0", n_envs=1, seed=0)
    n = env.n_agents
    model = cls(
        "MlpQFunctional", env, learning_starts=warmup * n, batch_size=512, share_parameters=False, seed=0
    )
    model.learn(warmup * n + 2 * n)
    profiler = cProfile.Profile()
    start = time.perf_counter()
    profiler.enable()
    model.learn(steps * n, reset_num_timesteps=False)
    profiler.disable()
    total = time.perf_counter() - start
    stats = pstats.Stats(profiler)
    parts = {label: cumulative(stats, fragment, name) for label, fragment, name in PARTS}
    parts["gradient update"] -= parts["replay sampling"]  # sampling happens inside train
    parts["other"] = total - sum(parts.values())
    parts["total"] = total
    return parts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--warmup", type=int, default=1000)
    parser.add_argument("--steps", type=int, default=500)
    args = parser.parse_args()
    th.set_num_threads(1)
    results = {cls.__name__: profile(cls, args.warmup, args.steps) for cls in (MQF, IQF)}
    labels = [label for label, *_ in PARTS] + ["other"]
    print(f"| part | {' | '.join(results)} |")
    print("|---|" + "---|" * len(results))
    for label in labels:
        cells = [
            f"{100 * r[label] / r['total']:.1f}% ({1e3 * r[label] / args.steps:.1f} ms)"
            for r in results.values()
        ]
        print(f"| {label} | {' | '.join(cells)} |")
    speeds = [f"{args.steps / r['total']:.1f}" for r in results.values()]
    print(f"| env steps / s | {' | '.join(speeds)} |")


if __name__ == "__main__":
    main()
