"""Playing a policy's team episodes: SB3's ``evaluate_policy`` for the multi-agent layouts.

SB3's ``evaluate_policy`` counts one episode per VecEnv index and sums each
index's own rewards. On the agents layout an index is an agent, so it returns
per-agent returns, ``n_agents`` of them for every team episode. The functions
here count each copy's team episode once, from ``info["episode"]`` of the
copy's first index, where both layouts write it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from pettingzoo.utils.env import ParallelEnv
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.evaluation import evaluate_policy as sb3_evaluate_policy
from stable_baselines3.common.vec_env import VecEnv

from sb3_mqf.common.utils import indices_per_copy
from sb3_mqf.common.vec_env.parallel_env import EPISODE_KEYS

__all__ = ["collect_episodes", "evaluate_policy", "record_evaluation", "refuse_parallel_env"]


def collect_episodes(
    model: BaseAlgorithm,
    env: VecEnv,
    n_episodes: int,
    deterministic: bool = True,
    on_episode: Callable[[list[dict[str, Any]]], None] | None = None,
) -> dict[str, np.ndarray]:
    """Play ``n_episodes`` episodes and return each one's team return, length and metrics.

    Works on every layout: an episode's record is ``info["episode"]`` of the
    copy's first VecEnv index, as ``make_vec_env`` writes it. As SB3's
    ``evaluate_policy`` does, copy ``c`` plays ``(n_episodes + c) // n_copies``
    episodes, so fast-ending episodes are not over-represented.

    :param model: the trained algorithm
    :param env: a VecEnv of the layout the model was trained on
    :param n_episodes: episodes to play
    :param deterministic: greedy actions (the paper's test episodes)
    :param on_episode: called with the copy's infos (one per VecEnv index, with
        ``terminal_observation``) at the last step of each episode counted, to
        look at how episodes end beyond their metrics
    :return: ``{"reward": [n], "length": [n], <metric>: [n], ...}``
    """
    per_copy = indices_per_copy(env)
    n_copies = env.num_envs // per_copy
    targets = np.array([(n_episodes + c) // n_copies for c in range(n_copies)])
    counts = np.zeros(n_copies, dtype=int)
    records: list[dict[str, float]] = []
    obs = env.reset()
    while (counts < targets).any():
        actions, _ = model.predict(obs, deterministic=deterministic)  # type: ignore[arg-type]
        obs, _, _, infos = env.step(actions)
        for copy in range(n_copies):
            episode = infos[copy * per_copy].get("episode")
            if episode is not None and counts[copy] < targets[copy]:
                counts[copy] += 1
                records.append({k: float(v) for k, v in episode.items() if k != "t"})
                if on_episode is not None:
                    on_episode(infos[copy * per_copy : (copy + 1) * per_copy])
    metric_names = sorted({k for r in records for k in r} - set(EPISODE_KEYS))
    out = {
        "reward": np.array([r["r"] for r in records]),
        "length": np.array([r["l"] for r in records]),
    }
    for name in metric_names:
        out[name] = np.array([r.get(name, np.nan) for r in records])
    return out


def evaluate_policy(
    model: BaseAlgorithm,
    env: gym.Env | VecEnv,
    n_eval_episodes: int = 10,
    deterministic: bool = True,
    return_episode_rewards: bool = False,
) -> tuple[float, float] | tuple[list[float], list[int]]:
    """SB3's ``evaluate_policy`` over team episodes: what it returns, counted per env copy.

    :param model: the trained algorithm
    :param env: a VecEnv of either layout (``make_vec_env``); any other env (a single-agent
        one) is handed to SB3's own ``evaluate_policy``
    :param n_eval_episodes: team episodes to play
    :param deterministic: greedy actions
    :param return_episode_rewards: return the lists of episode returns and lengths instead
        of the mean and standard deviation of the returns
    :return: ``(mean, std)`` of the team returns, or ``(returns, lengths)``
    """
    if n_eval_episodes < 1:
        raise ValueError(f"n_eval_episodes must be >= 1, got {n_eval_episodes}")
    refuse_parallel_env("evaluate_policy", env, getattr(model, "layout", "agents"))
    if not isinstance(env, VecEnv) or getattr(env, "layout", None) is None:
        return sb3_evaluate_policy(
            model, env, n_eval_episodes, deterministic, return_episode_rewards=return_episode_rewards
        )
    episodes = collect_episodes(model, env, n_eval_episodes, deterministic)
    if return_episode_rewards:
        return [float(r) for r in episodes["reward"]], [int(n) for n in episodes["length"]]
    return float(np.mean(episodes["reward"])), float(np.std(episodes["reward"]))


def refuse_parallel_env(user: str, env: Any, layout: str | None = None) -> None:
    """One line for a bare PettingZoo env where a VecEnv is wanted (``common`` does not build envs).

    :param layout: the model's layout, if known
    :raises TypeError: naming ``make_vec_env`` and the layout
    """
    if isinstance(env, ParallelEnv):
        layout_text = repr(layout) if layout is not None else "model.layout"
        raise TypeError(
            f"{user} plays a VecEnv; build one of {env!r} with "
            f"sb3_mqf.envs.make_vec_env(lambda: env, layout={layout_text})"
        )


def record_evaluation(logger: Any, episodes: dict[str, np.ndarray]) -> None:
    """Log an evaluation's means under SB3's ``eval/`` keys, and each scenario metric beside them."""
    for name, values in episodes.items():
        key = {"reward": "mean_reward", "length": "mean_ep_length"}.get(name, name)
        logger.record(f"eval/{key}", float(np.mean(values)))
