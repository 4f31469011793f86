"""Building the VecEnv an algorithm runs on, from a scenario id, a gymnasium id or an env factory."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
from pettingzoo.utils.env import AECEnv, ParallelEnv
from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

from sb3_mqf.common.vec_env import LAYOUTS, make_agents_vec_env, make_central_vec_env
from sb3_mqf.envs.registry import ENV_IDS, make_env

__all__ = ["make_vec_env", "resolve_env"]


def make_vec_env(
    env: str | Callable[..., ParallelEnv],
    n_envs: int = 1,
    layout: str = "agents",
    seed: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
    vec_env_cls: type[DummyVecEnv] | type[SubprocVecEnv] | None = None,
    monitor_dir: str | None = None,
) -> VecEnv:
    """Build an SB3 VecEnv from a multi-agent env id or ``ParallelEnv`` factory.

    :param env: a scenario id of :data:`~sb3_mqf.envs.registry.ENV_IDS` (built with
        ``make_env(id, **env_kwargs)``), a registered gymnasium id (single-agent:
        returns SB3's own ``make_vec_env``, in which both layouts coincide, so
        ``layout`` is only validated), or a factory returning a PettingZoo
        ``ParallelEnv`` (called as ``env(**env_kwargs)``, as SB3 calls env factories)
    :param n_envs: number of copies of the environment (so the agents layout
        has ``n_envs * n_agents`` VecEnv indices, the central one ``n_envs``)
    :param layout: ``"agents"`` (one index per agent per copy, copy-major) or
        ``"central"`` (one joint agent per copy)
    :param seed: base seed; copy ``c`` is reset with ``seed + c``. ``None``:
        the agents layout draws a random base seed so that its copies still
        differ; the central layout leaves each copy to its own seeding
    :param env_kwargs: keyword arguments for the env constructor
    :param vec_env_cls: ``DummyVecEnv`` (default, one process) or
        ``SubprocVecEnv`` (see :func:`~sb3_mqf.common.vec_env.make_agents_vec_env`
        for how the agents layout uses worker processes)
    :param monitor_dir: folder for SB3 monitor CSV files, one per copy
    :return: a :class:`~sb3_mqf.common.vec_env.MultiAgentVecEnv` (agents), a
        :class:`~sb3_mqf.common.vec_env.CentralVecEnv` (central) or SB3's VecEnv
        (gymnasium id)
    :raises ValueError: unknown layout, unknown env id, bad ``n_envs`` or
        ``vec_env_cls``, or an env the layouts cannot hold (see
        :func:`~sb3_mqf.common.vec_env.check_parallel_env`)
    """
    if layout not in LAYOUTS:
        raise ValueError(f"unknown layout {layout!r}; valid layouts: {list(LAYOUTS)}")
    if n_envs < 1:
        raise ValueError(f"n_envs must be >= 1, got {n_envs}")
    if vec_env_cls not in (None, DummyVecEnv, SubprocVecEnv):
        raise ValueError(f"vec_env_cls must be DummyVecEnv or SubprocVecEnv, got {vec_env_cls!r}")
    env_kwargs = dict(env_kwargs or {})

    if isinstance(env, str):
        env_id = env
        if env_id in ENV_IDS:

            def factory() -> ParallelEnv:
                return make_env(env_id, **env_kwargs)

        elif env_id in gym.envs.registry:
            return sb3_make_vec_env(
                env_id,
                n_envs=n_envs,
                seed=seed,
                env_kwargs=env_kwargs,
                vec_env_cls=vec_env_cls,
                monitor_dir=monitor_dir,
            )
        else:
            raise ValueError(
                f"unknown env id {env_id!r}; known multi-agent ids: {list(ENV_IDS)} "
                "(registered gymnasium ids also work)"
            )
    elif callable(env):
        env_id = getattr(env, "__name__", type(env).__name__)

        def factory() -> ParallelEnv:
            return env(**env_kwargs)

    else:
        raise TypeError(
            f"env must be an env id or a factory returning a ParallelEnv, got {type(env).__name__}"
        )

    if layout == "agents":
        return make_agents_vec_env(factory, n_envs, seed, vec_env_cls, monitor_dir, env_id=env_id)
    return make_central_vec_env(factory, n_envs, seed, vec_env_cls, monitor_dir)


def resolve_env(env: Any, layout: str, algo: str, seed: int | None = None) -> Any:
    """Build a layout from an env id or a ``ParallelEnv``, or check that a given VecEnv has the layout ``algo`` needs.

    As SB3 wraps a gymnasium env in a one-copy ``DummyVecEnv``, a PettingZoo
    ``ParallelEnv`` instance becomes a one-copy VecEnv of ``layout`` around that very env.

    :param env: an env id (multi-agent scenario id or gymnasium id), a ``ParallelEnv``,
        a VecEnv, or ``None`` (loading)
    :param layout: ``"agents"`` or ``"central"``
    :param algo: algorithm name, for error messages
    :param seed: seed used when building from an id
    :raises ValueError: a VecEnv of the other layout, SuperSuit's VecEnv, or a PettingZoo AEC env
    """
    if isinstance(env, str):
        return make_vec_env(env, n_envs=1, layout=layout, seed=seed)
    if isinstance(env, ParallelEnv):
        return make_vec_env(lambda: env, n_envs=1, layout=layout, seed=seed)
    if isinstance(env, AECEnv):
        raise ValueError(
            f"{algo} needs a PettingZoo ParallelEnv, got the AEC env {env!r}: "
            "build the env's parallel_env() (or pettingzoo.utils.conversions.aec_to_parallel)"
        )
    if isinstance(env, VecEnv):
        if not hasattr(env, "n_agents") and type(env.unwrapped).__module__.startswith("supersuit."):
            raise ValueError(
                f"{algo} cannot take SuperSuit's concat_vec_envs_v1 VecEnv: it ends an episode at a time "
                "limit as at a terminal state and reports no team episodes; build the same copies with "
                f"sb3_mqf.envs.make_vec_env(lambda: <your ParallelEnv>, n_envs=N, layout={layout!r})"
            )
        found = getattr(env, "layout", None) if hasattr(env, "n_agents") else None
        if found is not None and found != layout:
            raise ValueError(
                f"{algo} needs the {layout!r} layout, got a VecEnv with the {found!r} layout: "
                f"build it with make_vec_env(env_id, layout={layout!r})"
            )
    return env
