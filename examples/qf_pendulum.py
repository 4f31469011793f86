"""Quick start: train QF on Pendulum-v1 and print a greedy evaluation.

Run: ``.venv/bin/python examples/qf_pendulum.py`` (about a minute on a laptop CPU).
"""

import argparse

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.noise import NormalActionNoise

from sb3_mqf import QF


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", "--n-timesteps", type=int, default=5_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    th.set_num_threads(1)
    model = QF(
        "MlpQFunctional",
        "Pendulum-v1",
        learning_rate=1e-3,
        learning_starts=1_000,
        batch_size=128,
        action_noise=NormalActionNoise(np.zeros(1), np.full(1, 0.1)),
        exploration_initial_eps=0.0,
        exploration_final_eps=0.0,
        policy_kwargs=dict(net_arch=[256, 256], basis="legendre", rank=3),
        seed=args.seed,
        verbose=1,
    )
    model.learn(args.n_timesteps, progress_bar=True)
    mean, std = evaluate_policy(
        model, Monitor(gym.make("Pendulum-v1")), n_eval_episodes=10, deterministic=True
    )
    print(
        f"QF on Pendulum-v1 after {args.n_timesteps} steps: mean return {mean:.1f} +- {std:.1f} over 10 episodes"
    )


if __name__ == "__main__":
    main()
