"""What more sampled actions cost: MQF's gradient step and acting at 1 000 and 10 000 candidates.

Why: the walker scenarios score 10 000 sampled actions per greedy evaluation where the
particle scenarios score 1 000. The target's max over ``[batch, agents, samples]`` values
is taken in blocks that stay in cache (``values_per_block``);
this measures the training step and the acting step at both sizes, blocked and in one
piece (``values_per_block=None``), in one process and interleaved, on LandmarkCapture-2A2L
at the paper's sizes (3 x 256 tanh, one network per agent, batch 512).

Run::

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_samples.py --repeats 31 --steps 5 --calls 100

Results go to ``results/benchmarks/bench_samples.json`` (``--output``) and a Markdown table is printed.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
import warnings
from pathlib import Path

import torch as th

import sb3_mqf
from sb3_mqf import MQF
from sb3_mqf.envs import make_vec_env
from sb3_mqf.qf.policies import DEFAULT_VALUES_PER_BLOCK

#: The warm-up fills the replay buffer with random actions on purpose.
warnings.filterwarnings("ignore", message="learning_starts=")

ENV_ID = "LandmarkCapture-2A2L-v0"
RESULTS = Path(__file__).resolve().parent.parent / "docs" / "results" / "bench_samples.json"


def make_model(n_samples: int, block: int | None, warmup: int) -> MQF:
    """MQF at the paper's 2A2L sizes with a buffer of ``warmup`` random env steps and no update yet."""
    env = make_vec_env(ENV_ID, n_envs=1, seed=0)
    policy_kwargs = dict(net_arch=[256, 256, 256], n_action_samples=n_samples, values_per_block=block)
    model = MQF(
        "MlpQFunctional",
        env,
        learning_starts=warmup * env.num_envs,
        batch_size=512,
        share_parameters=False,
        policy_kwargs=policy_kwargs,
        seed=0,
    )
    model.learn(warmup * env.num_envs)
    return model


def time_train(model: MQF, steps: int) -> float:
    """Seconds per gradient step."""
    start = time.perf_counter()
    model.train(gradient_steps=steps, batch_size=512)
    return (time.perf_counter() - start) / steps


def time_act(model: MQF, calls: int) -> float:
    """Seconds per exploring (fresh candidate set) action of one env copy."""
    obs = model.get_env().reset()
    start = time.perf_counter()
    for _ in range(calls):
        model.policy.predict(obs, deterministic=False)
    return (time.perf_counter() - start) / calls


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--steps", type=int, default=20, help="gradient steps per timing")
    parser.add_argument("--calls", type=int, default=200, help="acting calls per timing")
    parser.add_argument("--warmup", type=int, default=600, help="random env steps filling the buffer")
    parser.add_argument("--output", type=Path, default=RESULTS, help="where the JSON goes")
    args = parser.parse_args()
    th.set_num_threads(1)
    configs = {
        "1000 blocked": (1000, DEFAULT_VALUES_PER_BLOCK),
        "10000 blocked": (10_000, DEFAULT_VALUES_PER_BLOCK),
        "1000 one piece": (1000, None),
        "10000 one piece": (10_000, None),
    }
    models = {name: make_model(n, block, args.warmup) for name, (n, block) in configs.items()}
    train: dict[str, list[float]] = {name: [] for name in configs}
    act: dict[str, list[float]] = {name: [] for name in configs}
    names = list(configs)
    # Training and acting are timed in separate loops (a gradient step evicts what acting keeps in
    # cache), each configuration right after the others in every repeat, so that a ratio of two
    # timings of one repeat compares them under the same load; the medians of these paired ratios
    # are what the table reports.
    for timings, time_one, count in ((train, time_train, args.steps), (act, time_act, args.calls)):
        for repeat in range(args.repeats):
            for name in names[repeat % len(names) :] + names[: repeat % len(names)]:
                timings[name].append(time_one(models[name], count))
    result = {
        name: {"train_ms": 1e3 * statistics.median(train[name]), "act_ms": 1e3 * statistics.median(act[name])}
        for name in names
    }
    for kind in ("blocked", "one piece"):
        for key, timings in (("train", train), ("act", act)):
            ratios = [
                big / small
                for big, small in zip(timings[f"10000 {kind}"], timings[f"1000 {kind}"], strict=True)
            ]
            quartiles = statistics.quantiles(ratios, n=4)
            result[f"10000 {kind}"][f"{key}_ratio"] = statistics.median(ratios)
            result[f"10000 {kind}"][f"{key}_ratio_quartiles"] = [quartiles[0], quartiles[2]]
    meta = {
        "env": ENV_ID,
        "library": str(Path(sb3_mqf.__file__).parent),  # which install of the package was timed
        "threads": th.get_num_threads(),
        "torch": th.__version__,
        "python": platform.python_version(),
        "repeats": args.repeats,
        "steps": args.steps,
        "calls": args.calls,
    }
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps({"meta": meta, "results": result}, indent=2))
    print("| samples | max | train step ms | x 1000 (quartiles) | act ms | x 1000 (quartiles) |")
    print("|---|---|---|---|---|---|")
    for name in names:
        n, kind = name.split(" ", 1)
        r = result[name]
        ratio = {key: ratio_cell(r, key) for key in ("train", "act")}
        print(
            f"| {n} | {kind} | {r['train_ms']:.1f} | {ratio['train']} | {r['act_ms']:.2f} | {ratio['act']} |"
        )


def ratio_cell(result: dict, key: str) -> str:
    """``median (q1-q3)`` of the paired ratios, ``1`` for the reference row."""
    if f"{key}_ratio" not in result:
        return "1"
    low, high = result[f"{key}_ratio_quartiles"]
    return f"{result[f'{key}_ratio']:.2f} ({low:.2f}-{high:.2f})"


if __name__ == "__main__":
    main()
