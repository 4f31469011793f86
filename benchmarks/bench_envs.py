"""Steps per second of the six scenarios with random actions, and their frames.

Usage::

    python benchmarks/bench_envs.py                # speed table (Markdown)
    python benchmarks/bench_envs.py --steps 5000   # longer measurement
    python benchmarks/bench_envs.py --frames       # write docs/img/scenario_<id>.png

A "step" is one joint step of the parallel environment (every agent acts
once); resets are included in the time, action sampling is not (actions are
pre-drawn), so the figure is the simulator's cost as a learner sees it.
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np

from sb3_mqf.envs import ENV_IDS, make_env

DOCS_IMG = Path(__file__).resolve().parents[1] / "docs" / "img"


def steps_per_second(env_id: str, n_steps: int, seed: int = 0) -> float:
    """Joint steps per second of ``env_id`` under uniform random actions."""
    env = make_env(env_id)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    n_agents = len(env.possible_agents)
    actions = rng.uniform(-1.0, 1.0, size=(n_steps, n_agents, 2)).astype(np.float32)
    start = time.perf_counter()
    for t in range(n_steps):
        if not env.agents:
            env.reset()
        env.step({agent: actions[t, i] for i, agent in enumerate(env.agents)})
    elapsed = time.perf_counter() - start
    env.close()
    return n_steps / elapsed


def write_frames(out_dir: Path, warmup_steps: int = 15, seed: int = 0) -> list[Path]:
    """Render one frame per scenario after a few random steps; return the PNG paths."""
    import imageio.v3 as iio

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for env_id in ENV_IDS:
        env = make_env(env_id, render_mode="rgb_array")
        env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        for _ in range(warmup_steps):
            env.step({a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents})
        frame = env.render()
        path = out_dir / f"scenario_{env_id}.png"
        iio.imwrite(path, frame)
        paths.append(path)
        env.close()
    return paths


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=3000, help="joint steps per environment")
    parser.add_argument(
        "--repeats", type=int, default=3, help="measurements per environment (best is reported)"
    )
    parser.add_argument("--frames", action="store_true", help="write docs/img/scenario_<id>.png instead")
    args = parser.parse_args()
    if args.frames:
        for path in write_frames(DOCS_IMG):
            print(path)
        return
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}")
    print(f"{args.steps} joint steps, random actions, best of {args.repeats}\n")
    print("| env id | agents | steps/s | agent-steps/s |")
    print("|---|---|---|---|")
    for env_id in ENV_IDS:
        best = max(steps_per_second(env_id, args.steps, seed=r) for r in range(args.repeats))
        n_agents = len(make_env(env_id).possible_agents)
        print(f"| {env_id} | {n_agents} | {best:,.0f} | {best * n_agents:,.0f} |")


if __name__ == "__main__":
    main()
