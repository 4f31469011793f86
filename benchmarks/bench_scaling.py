"""Time one MQF and one CQF gradient step against the number of agents.

N agents with 2-D actions each; batch 512, 1 000 sampled actions, 3 x 256 tanh,
polynomial rank 2. MQF's per-agent basis stays at C(2 + 2, 2) = 6 terms while CQF's
joint basis has C(2 + 2N, 2N) terms. The replay buffer is filled with random steps of
a synthetic one-step game, then ``train`` is timed (median over repeats).

Run: ``nice -n 10 .venv/bin/python benchmarks/bench_scaling.py`` (writes
``results/benchmarks/bench_scaling.json`` and ``docs/img/scaling.png``).
"""

from __future__ import annotations

import argparse
import json
import math
import time
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import torch as th
from gymnasium import spaces
from pettingzoo import ParallelEnv

from sb3_mqf import CQF, MQF
from sb3_mqf.envs import make_vec_env

#: The warm-up fills the replay buffer with random actions on purpose.
warnings.filterwarnings("ignore", message="learning_starts=")

OBS_DIM = 4


class RandomGame(ParallelEnv):
    """One-step game with random observations and rewards: only the update's cost matters here."""

    metadata = {"name": "random_game_v0", "render_modes": []}

    def __init__(self, n_agents: int = 2):
        self.possible_agents = [f"agent_{i}" for i in range(n_agents)]
        self.agents: list[str] = []
        self.render_mode = None
        self._rng = np.random.default_rng(0)

    def observation_space(self, agent):
        return spaces.Box(-1.0, 1.0, (OBS_DIM,), np.float32)

    def action_space(self, agent):
        return spaces.Box(-1.0, 1.0, (2,), np.float32)

    def _obs(self):
        return {a: self._rng.uniform(-1, 1, OBS_DIM).astype(np.float32) for a in self.possible_agents}

    def reset(self, seed=None, options=None):
        self.agents = list(self.possible_agents)
        return self._obs(), {a: {} for a in self.agents}

    def step(self, actions):
        rewards = {a: float(self._rng.normal()) for a in self.agents}
        out = (self._obs(), rewards, dict.fromkeys(self.agents, True), dict.fromkeys(self.agents, False))
        self.agents = []
        return (*out, {a: {} for a in self.possible_agents})


def time_gradient_step(cls, n_agents: int, layout: str, steps: int, repeats: int) -> float:
    """Median seconds of one gradient step (batch 512) after filling the buffer with random steps."""
    env = make_vec_env(lambda: RandomGame(n_agents), n_envs=1, layout=layout, seed=0)
    per_step = env.num_envs  # SB3 timesteps per environment step
    model = cls(
        "MlpQFunctional",
        env,
        learning_starts=10**9,
        batch_size=512,
        policy_kwargs=dict(net_arch=[256, 256, 256], n_action_samples=1000),
        seed=0,
        # MQF's figures in docs/benchmarks.md were measured with one network for all agents.
        **({"share_parameters": True} if cls is MQF else {}),
    )
    model.learn(1024 * per_step)  # random actions only: fills the buffer
    model.train(gradient_steps=2, batch_size=512)  # warm-up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        model.train(gradient_steps=steps, batch_size=512)
        times.append((time.perf_counter() - start) / steps)
    env.close()
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, nargs="+", default=[2, 4, 8, 16])
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", default="results/benchmarks/bench_scaling.json")
    parser.add_argument("--png", default="docs/img/scaling.png")
    parser.add_argument("--plot-only", action="store_true", help="redraw the PNG from --out")
    args = parser.parse_args()
    th.set_num_threads(1)
    rows = json.loads(Path(args.out).read_text()) if args.plot_only else []
    for n in [] if args.plot_only else args.agents:
        mqf = time_gradient_step(MQF, n, "agents", args.steps, args.repeats)
        cqf = time_gradient_step(CQF, n, "central", args.steps, args.repeats)
        rows.append(
            dict(
                n_agents=n,
                mqf_ms=1e3 * mqf,
                cqf_ms=1e3 * cqf,
                mqf_terms=6,
                cqf_terms=math.comb(2 + 2 * n, 2 * n),
            )
        )
        print(f"N={n}: MQF {1e3 * mqf:.1f} ms, CQF {1e3 * cqf:.1f} ms", flush=True)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    if not args.plot_only:
        Path(args.out).write_text(json.dumps(rows, indent=2))
    print("| agents | MQF ms / step | CQF ms / step | CQF / MQF | MQF terms per agent | CQF joint terms |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        ratio = r["cqf_ms"] / r["mqf_ms"]
        print(
            f"| {r['n_agents']} | {r['mqf_ms']:.1f} | {r['cqf_ms']:.1f} | {ratio:.2f} | {r['mqf_terms']} | {r['cqf_terms']} |"
        )
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ns = [r["n_agents"] for r in rows]
    ax.plot(ns, [r["mqf_ms"] for r in rows], "o-", label="MQF (per-agent basis, 6 terms)")
    ax.plot(ns, [r["cqf_ms"] for r in rows], "s-", label="CQF (joint basis)")
    ax.set_xlabel("agents (2-D actions each)")
    ax.set_ylabel("ms per gradient step")
    ax.set_title("batch 512, 1000 sampled actions, 3 x 256", fontsize=9)
    ax.set_xticks(ns)
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    Path(args.png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.png, dpi=120)


if __name__ == "__main__":
    main()
