"""Cost of evaluating K candidate actions per state: QF's greedy step against an MLP critic Q(s, a).

Why: a Q-functional predicts the basis coefficients once per state, so K actions
cost one ``[B, n_terms] @ [n_terms, K]`` product on top of the network, while an
SB3-style critic ``Q(s, a)`` needs a full forward pass per (state, action) pair,
B * K rows. This measures both, and the coefficient network alone, to check the
two claims made for Q-functionals: QF at least 200x faster than the critic at K = 1000, and
QF's greedy step under 2x its network's forward pass.

Timed (all under ``torch.no_grad()``, one thread, float32, CPU):

- (a) ``policy.greedy(obs)``: draws the shared set of K actions, evaluates their
  basis, runs the coefficient network and takes the argmax;
- (b) ``create_mlp(obs_dim + act_dim, 1, net_arch)`` (SB3's critic body, same width
  and activation) on every (state, sampled action) pair, then the argmax per state,
  in chunks of at most ``--chunk-rows`` rows to bound memory. When B * K exceeds
  ``--critic-max-rows`` only the first ``critic-max-rows // K`` states are evaluated
  and the time is scaled by ``B / states`` (chunks are independent, so the cost is
  linear in the number of states); the table says when that happened;
- (c) ``policy.coefficients(obs)``: the coefficient network alone.

Run::

    nice -n 10 .venv/bin/python benchmarks/bench_action_eval.py
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from collections.abc import Callable

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import create_mlp
from torch import nn

from sb3_mqf.qf.policies import MlpQFunctional


def timeit(fn: Callable[[], object], repeats: int, warmup: int = 2) -> tuple[float, float, float]:
    """Median, min and max wall-clock seconds of ``fn`` over ``repeats`` calls after ``warmup`` calls."""
    return timeit_interleaved({"fn": fn}, repeats, warmup)["fn"]


def timeit_interleaved(
    fns: dict[str, Callable[[], object]], repeats: int, warmup: int = 2
) -> dict[str, tuple[float, float, float]]:
    """Like :func:`timeit` for several functions called round-robin.

    Why: on a shared machine the load drifts; interleaving makes a ratio of two
    functions see the same drift, which sequential timing does not.
    """
    for _ in range(warmup):
        for fn in fns.values():
            fn()
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    return {name: (statistics.median(t), min(t), max(t)) for name, t in times.items()}


def make_policy(obs_dim: int, act_dim: int, rank: int, k: int, net_arch: list[int]) -> MlpQFunctional:
    """QF's policy for a box observation and a [-1, 1]^d action space (polynomial basis)."""
    obs_space = spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
    act_space = spaces.Box(-1.0, 1.0, (act_dim,), np.float32)
    return MlpQFunctional(
        obs_space,
        act_space,
        lambda _: 1e-3,
        net_arch=net_arch,
        activation_fn=nn.Tanh,
        basis="polynomial",
        rank=rank,
        n_action_samples=k,
    ).eval()


def critic_argmax(
    critic: nn.Module, obs: th.Tensor, k: int, act_dim: int, chunk_rows: int
) -> tuple[th.Tensor, th.Tensor]:
    """Best of K shared uniform actions per state by a forward pass of ``critic`` on each (s, a) pair."""
    actions = 2.0 * th.rand(k, act_dim) - 1.0
    states_per_chunk = max(1, chunk_rows // k)
    values, best = [], []
    for chunk in obs.split(states_per_chunk):
        n = chunk.shape[0]
        pairs = th.cat(
            [chunk.unsqueeze(1).expand(n, k, chunk.shape[-1]), actions.expand(n, k, act_dim)], dim=-1
        )
        q = critic(pairs.reshape(n * k, -1)).reshape(n, k)
        v, i = q.max(dim=1)
        values.append(v)
        best.append(i)
    return actions[th.cat(best)], th.cat(values)


def greedy_single_critic(policy: MlpQFunctional, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
    """``policy.greedy`` minus its ``min`` over the critic dimension (a no-op with one critic).

    Why: a diagnostic; it shows what that reduction over ``[B, 1, 1, K]`` costs.
    """
    actions, features = policy.sampler.sample()
    q = policy.coefficients(obs) @ features
    q = q[:, 0] if q.shape[1] == 1 else q.amin(dim=1)
    values, best = q.max(dim=-1)
    return actions[best], values


def bench_case(
    act_dim: int, k: int, rank: int, args: argparse.Namespace
) -> dict[str, float | int | str | bool]:
    """Time (a), (b) and (c) for one (action dim, K) and return the row of the table."""
    th.manual_seed(0)
    policy = make_policy(args.obs_dim, act_dim, rank, k, args.net_arch)
    critic = nn.Sequential(*create_mlp(args.obs_dim + act_dim, 1, args.net_arch, nn.Tanh)).eval()
    obs = th.randn(args.batch, args.obs_dim)
    obs_qf = obs.reshape(args.batch, 1, args.obs_dim)
    critic_states = min(args.batch, max(1, args.critic_max_rows // k))
    obs_critic = obs[:critic_states]
    with th.no_grad():
        qf = timeit_interleaved(
            {
                "greedy": lambda: policy.greedy(obs_qf),
                "greedy_no_min": lambda: greedy_single_critic(policy, obs_qf),
                "coef": lambda: policy.coefficients(obs_qf),
                "sample": lambda: policy.sampler.sample(),
            },
            args.repeats,
        )
        greedy, coef, sample = qf["greedy"], qf["coef"], qf["sample"]
        critic_t = timeit(
            lambda: critic_argmax(critic, obs_critic, k, act_dim, args.chunk_rows),
            args.critic_repeats,
            warmup=1,
        )
    scale = args.batch / critic_states
    critic_s = critic_t[0] * scale
    return dict(
        act_dim=act_dim,
        rank=rank,
        n_terms=policy.basis.n_terms,
        k=k,
        greedy_ms=1e3 * greedy[0],
        greedy_range=f"{1e3 * greedy[1]:.2f}-{1e3 * greedy[2]:.2f}",
        greedy_no_min_ms=1e3 * qf["greedy_no_min"][0],
        coef_ms=1e3 * coef[0],
        sample_ms=1e3 * sample[0],
        critic_ms=1e3 * critic_s,
        critic_states=critic_states,
        critic_extrapolated=critic_states < args.batch,
        critic_vs_qf=critic_s / greedy[0],
        qf_vs_coef=greedy[0] / coef[0],
    )


def bench_einsum(args: argparse.Namespace) -> list[tuple[int, float, float]]:
    """Coefficient network (stacked-weight einsum) against the same MLP built from ``nn.Linear``.

    Why: ``BatchedMlp`` stacks member weights to batch twin critics and agents;
    with one member the einsum is pure overhead, which matters most at batch 1 (acting).
    """
    policy = make_policy(args.obs_dim, 2, 2, 1000, args.net_arch)
    linear = nn.Sequential(*create_mlp(args.obs_dim, policy.basis.n_terms, args.net_arch, nn.Tanh)).eval()
    rows = []
    with th.no_grad():
        for batch in (1, 256, args.batch):
            obs = th.randn(batch, 1, args.obs_dim)
            flat = obs[:, 0]
            reps = args.repeats * (10 if batch == 1 else 1)
            t = timeit_interleaved(
                {"coef": lambda o=obs: policy.coefficients(o), "linear": lambda f=flat: linear(f)}, reps
            )
            rows.append((batch, 1e3 * t["coef"][0], 1e3 * t["linear"][0]))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=512, help="states B")
    parser.add_argument("--obs-dim", type=int, default=16)
    parser.add_argument("--net-arch", type=int, nargs="+", default=[256, 256, 256])
    parser.add_argument("--repeats", type=int, default=30, help="timed calls of the QF functions")
    parser.add_argument("--critic-repeats", type=int, default=3, help="timed calls of the MLP critic")
    parser.add_argument(
        "--chunk-rows", type=int, default=65_536, help="max (state, action) rows per critic pass"
    )
    parser.add_argument(
        "--critic-max-rows",
        type=int,
        default=1_048_576,
        help="above B * K = this, time the critic on fewer states and scale linearly",
    )
    args = parser.parse_args()
    th.set_num_threads(1)
    cases = [(2, 1_000, 2), (2, 10_000, 2), (6, 1_000, 2)]  # (action dim, K, rank)
    rows = []
    for act_dim, k, rank in cases:
        row = bench_case(act_dim, k, rank, args)
        rows.append(row)
        print(f"done d={act_dim} K={k}: {row}", flush=True)

    print(
        f"\nMachine: {platform.machine()}, Python {platform.python_version()}, torch {th.__version__}, "
        f"{th.get_num_threads()} thread. B = {args.batch}, obs dim {args.obs_dim}, "
        f"net {' x '.join(map(str, args.net_arch))} tanh, polynomial basis, median of {args.repeats} "
        f"(critic: {args.critic_repeats}) timed calls.\n"
    )
    print(
        "| action dim | rank | terms | K | (a) QF greedy ms (min-max) | (c) coef net ms | (a)/(c) "
        "| sample + basis ms | (b) MLP critic ms | (b)/(a) | (a') greedy without critic-min ms | (a')/(c) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        note = f" (timed on {r['critic_states']} states, scaled)" if r["critic_extrapolated"] else ""
        print(
            f"| {r['act_dim']} | {r['rank']} | {r['n_terms']} | {r['k']} | {r['greedy_ms']:.2f} ({r['greedy_range']}) "
            f"| {r['coef_ms']:.2f} | {r['qf_vs_coef']:.2f}x | {r['sample_ms']:.3f} | {r['critic_ms']:.0f}{note} "
            f"| {r['critic_vs_qf']:.0f}x | {r['greedy_no_min_ms']:.2f} | {r['greedy_no_min_ms'] / r['coef_ms']:.2f}x |"
        )

    print("\nCoefficient network (einsum over stacked weights, 1 member) vs the same MLP from nn.Linear:\n")
    print("| batch | BatchedMlp ms | nn.Linear MLP ms | ratio |")
    print("|---|---|---|---|")
    for batch, coef_ms, linear_ms in bench_einsum(args):
        print(f"| {batch} | {coef_ms:.3f} | {linear_ms:.3f} | {coef_ms / linear_ms:.2f}x |")


if __name__ == "__main__":
    main()
