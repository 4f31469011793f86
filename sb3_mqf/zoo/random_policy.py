"""A uniform random policy's scores: the lower anchor of the normalised scores of ``report``.

Normalised score = ``(score - random) / (paper's best - random)`` per scenario
(Agarwal et al., 2021, normalise the same way). The random policy draws every
agent's action uniformly from its Box, on the agents layout, and plays
:data:`EPISODES` test episodes on :data:`SEED` (as ``evaluate``'s final
numbers). ``report`` measures it once per scenario and keeps it in
``<log_folder>/random_policy.json``, so a committed results folder carries the
anchors its tables used.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.files import atomic_write

__all__ = ["RANDOM_SCORES", "UniformRandomPolicy", "cached_random_scores", "random_policy_scores"]

#: The file, in the log folder, holding the measured scores.
RANDOM_SCORES = "random_policy.json"

#: Test episodes and seed of the measurement (walker episodes are up to 500 steps: fewer).
EPISODES, WALKER_EPISODES, SEED = 1000, 100, 1000


class UniformRandomPolicy:
    """Acts uniformly at random in the action Box of every VecEnv row; ``predict`` as SB3's."""

    def __init__(self, action_space: Any, seed: int = 0):
        self.low, self.high = action_space.low, action_space.high
        self.rng = np.random.default_rng(seed)

    def predict(self, obs: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, None]:
        shape = (len(obs), *self.low.shape)
        return self.rng.uniform(self.low, self.high, size=shape).astype(np.float32), None


def random_policy_scores(
    env_id: str, n_episodes: int, seed: int, env_kwargs: dict[str, Any]
) -> dict[str, float]:
    """Mean team reward and metrics of the random policy over ``n_episodes`` episodes."""
    from sb3_mqf.common.evaluation import collect_episodes
    from sb3_mqf.zoo.build import build_vec_env

    env = build_vec_env("iqf", env_id, {"env_kwargs": env_kwargs}, 10, seed)
    try:
        episodes = collect_episodes(UniformRandomPolicy(env.action_space, seed), env, n_episodes)  # type: ignore[arg-type]
    finally:
        env.close()
    return {name: float(np.nanmean(values)) for name, values in episodes.items()}


def cached_random_scores(folder: str | Path, envs: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """The random policy's scores of ``envs`` (env id -> the runs' ``env_kwargs``), measured on first use.

    :raises ZooError: when the cache file is not readable JSON
    """
    path = Path(folder) / RANDOM_SCORES
    try:
        cache = json.loads(path.read_text()) if path.is_file() else {}
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ZooError(f"{path} is damaged ({exc}); delete it and it is measured again") from None
    missing = [env for env in envs if env not in cache]
    for env in missing:
        n = WALKER_EPISODES if env.startswith("MultiWalker") else EPISODES
        print(f"measuring a uniform random policy on {env} ({n} episodes, seed {SEED})", file=sys.stderr)
        scores = random_policy_scores(env, n, SEED, envs[env])
        cache[env] = {"episodes": n, "seed": SEED, "env_kwargs": envs[env], "metrics": scores}
    if missing:
        text = json.dumps(cache, indent=2, sort_keys=True) + "\n"
        atomic_write(path, lambda tmp: tmp.write_text(text))
    return cache
