"""Resolving the env an algorithm is given: an env id becomes a VecEnv of the layout it needs."""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.vec_env import VecEnv


def resolve_env(env: Any, layout: str, algo: str, seed: int | None = None) -> Any:
    """Build a layout from an env id, or check that a given VecEnv has the layout ``algo`` needs.

    :param env: an env id (multi-agent scenario id or gymnasium id), a VecEnv, or ``None`` (loading)
    :param layout: ``"agents"`` or ``"central"``
    :param algo: algorithm name, for error messages
    :param seed: seed used when building from an id
    :raises ValueError: a VecEnv of the other layout
    """
    if isinstance(env, str):
        from sb3_mqf.envs.vec_env import make_vec_env

        return make_vec_env(env, n_envs=1, layout=layout, seed=seed)
    if isinstance(env, VecEnv):
        found = getattr(env, "layout", None) if hasattr(env, "n_agents") else None
        if found is not None and found != layout:
            raise ValueError(
                f"{algo} needs the {layout!r} layout, got a VecEnv with the {found!r} layout: "
                f"build it with make_vec_env(env_id, layout={layout!r})"
            )
    return env
