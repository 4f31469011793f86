"""MQF on mpe2's ``simple_spread_v3`` (continuous actions): train, then compare greedy team returns.

Run: ``.venv/bin/python examples/mqf_simple_spread.py`` (see docs/multi_agent.md for the figures).
"""

import argparse

import numpy as np
import torch as th
from mpe2 import simple_spread_v3

from sb3_mqf import MQF
from sb3_mqf.envs import make_vec_env


def spread():
    return simple_spread_v3.parallel_env(N=3, continuous_actions=True, max_cycles=25)


def greedy_team_return(model: MQF, n_episodes: int, seed: int) -> tuple[float, float]:
    """Mean and standard deviation of the greedy team return over ``n_episodes`` episodes."""
    env = make_vec_env(spread, n_envs=1, seed=seed)
    obs, returns = env.reset(), []
    while len(returns) < n_episodes:
        actions, _ = model.predict(obs, deterministic=True)
        obs, _, _, infos = env.step(actions)
        returns += [info["episode"]["r"] for info in infos if "episode" in info]
    env.close()
    return float(np.mean(returns)), float(np.std(returns))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", "--env-steps", type=int, default=10_000, help="environment steps")
    parser.add_argument("--mixer", default="vdn", choices=["vdn", "qmix"])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    th.set_num_threads(1)
    env = make_vec_env(spread, n_envs=1, seed=args.seed)
    model = MQF(
        "MlpQFunctional",
        env,
        mixer=args.mixer,
        learning_rate=1e-3,
        learning_starts=1_000 * env.n_agents,  # agent transitions: 1 000 environment steps
        batch_size=256,
        exploration_fraction=0.2,
        policy_kwargs=dict(net_arch=[128, 128]),
        share_parameters=True,  # one network for all agents, as the run in docs/multi_agent.md
        seed=args.seed,
    )
    before = greedy_team_return(model, 20, seed=100)
    model.learn(args.env_steps * env.n_agents, progress_bar=True)
    after = greedy_team_return(model, 20, seed=100)
    print(f"MQF-{args.mixer.upper()} on simple_spread_v3 (N=3), {args.env_steps} environment steps")
    print(
        f"greedy team return over 20 episodes: before {before[0]:.1f} +- {before[1]:.1f}, after {after[0]:.1f} +- {after[1]:.1f}"
    )


if __name__ == "__main__":
    main()
