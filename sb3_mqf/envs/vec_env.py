"""PettingZoo ``ParallelEnv`` -> Stable-Baselines3 ``VecEnv``: the two layouts.

One multi-agent environment with homogeneous ``Box`` spaces becomes an SB3
``VecEnv`` in one of two layouts (see ``design.md``, "one environment, two
layouts"):

``"agents"`` (IQF, MQF, IDDPG, MADDPG)
    SuperSuit's ``pettingzoo_env_to_vec_env_v1`` per copy, concatenated by
    SuperSuit's ``ConcatVecEnv`` (or its worker-process variant) under its SB3
    wrapper, exactly as ``concat_vec_envs_v1`` assembles them, except that each
    copy is built by its own factory call: ``concat_vec_envs_v1`` clones one env
    object with ``cloudpickle``, which fails on Box2D envs (``SwigPyObject``)
    and makes copies that replay the same episodes. Every agent of every copy
    is one VecEnv index, copy-major, ``index = copy * n_agents + agent``
    (agents in ``possible_agents`` order). :class:`MultiAgentVecEnv` wraps
    SuperSuit's SB3 wrapper and adds what it leaves out (time-limit flag,
    seeding, team episode statistics).

``"central"`` (CQF, CDDPG)
    One index per copy: :class:`CentralEnv` concatenates the agents'
    observations and actions and returns the team reward; the copies run in
    SB3's own ``DummyVecEnv`` / ``SubprocVecEnv`` with ``Monitor``, under a thin
    :class:`CentralVecEnv` that carries the multi-agent attributes.

Conventions shared with the scenarios:

- ``team_reward_weight`` (attribute of the ``ParallelEnv``, 1.0 when absent):
  team reward per step ``= team_reward_weight * sum(agent rewards)``.
- ``info["episode_metrics"] = {name: float}`` in the agents' infos at the step
  an episode ends (success, captures, ...).

Episode statistics, the same in both layouts: at the step a copy's episode
ends, ``info["episode"] = {"r": team return, "l": length, "t": seconds since
the VecEnv was built, **episode_metrics}`` (the metrics flat next to ``r``, ``l``
and ``t``, so that SB3's ``ep_info_buffer`` holds them and ``rollout/ep_rew_mean``
is the team return). A metric named ``success`` is also copied to
``info["is_success"]`` so that SB3 logs ``rollout/success_rate``. In the agents
layout these keys are set ONLY in the info of the copy's first agent index
(``copy * n_agents``), so that SB3 counts every episode once.

Truncation: SuperSuit merges terminations and truncations into ``dones`` and
never sets ``TimeLimit.truncated``, so SB3 would treat every time-limit cut as
terminal. Before SuperSuit sees the env, :class:`_TruncationFlagWrapper` writes
``info["TimeLimit.truncated"] = truncated and not terminated`` per agent at
every step, as SB3's ``DummyVecEnv`` does for gymnasium envs; the flag
survives SuperSuit's info plumbing, in-process or in worker processes.

Seeding (agents layout): SuperSuit's SB3 wrapper drops the seed given to
``reset`` and never forwards SB3's ``VecEnv.seed``, so an env that seeds itself
in its constructor would run the same episodes in every copy.
:class:`MultiAgentVecEnv` therefore always seeds the first reset: copy ``c``
gets ``seed + c`` (a fresh random base seed when none was given, as SB3's
``VecEnv.seed(None)`` draws one); later resets continue each copy's own random
stream. The central layout uses SB3's own seeding, which also gives copy ``c``
``seed + c``.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import supersuit as ss
from gymnasium import spaces
from pettingzoo.utils.env import ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper
from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
from stable_baselines3.common.monitor import Monitor, ResultsWriter
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvObs, VecEnvStepReturn
from supersuit.vector import MakeCPUAsyncConstructor, MarkovVectorEnv
from supersuit.vector.sb3_vector_wrapper import SB3VecEnvWrapper

LAYOUTS = ("agents", "central")

#: Keys SB3's ``Monitor`` puts in ``info["episode"]``; metrics may not reuse them.
_EPISODE_KEYS = ("r", "l", "t")

_BLACK_DEATH_HINT = (
    "The agents layout (and the central layout) need every agent of `possible_agents` in every step of "
    "an episode. Wrap the ParallelEnv with `supersuit.black_death_v3(env)` so that finished agents stay "
    "in the episode with zero observations and zero rewards."
)


# ---------------------------------------------------------------------------
# Validation shared by both layouts
# ---------------------------------------------------------------------------


def check_parallel_env(env: ParallelEnv) -> tuple[list[str], spaces.Box, spaces.Box]:
    """Check that ``env`` fits the layouts and return its agents and per-agent spaces.

    The layouts stack agents along one axis, so every agent must have the same
    ``Box`` observation space and the same ``Box`` action space (Q-functionals
    and DDPG need continuous actions).

    :param env: the PettingZoo ``ParallelEnv`` to check (not reset here)
    :return: ``(agent_names, observation_space, action_space)`` with the names in
        ``possible_agents`` order and the spaces shared by all agents
    :raises ValueError: on no agents, a non-``Box`` space, or agents with
        different spaces; the message names the agent and both spaces
    """
    if not isinstance(env, ParallelEnv):
        raise TypeError(f"expected a PettingZoo ParallelEnv, got {type(env).__name__}")
    names = list(env.possible_agents)
    if not names:
        raise ValueError(f"{type(env).__name__} has no agents in `possible_agents`")
    first = names[0]
    obs_space, act_space = env.observation_space(first), env.action_space(first)
    for kind, space in (("observation", obs_space), ("action", act_space)):
        if not isinstance(space, spaces.Box):
            hint = " (mpe2 envs take `continuous_actions=True`)" if kind == "action" else ""
            raise ValueError(
                f"agent {first!r} has {kind} space {space} ({type(space).__name__}); the multi-agent layouts "
                f"need a continuous Box {kind} space{hint}"
            )
    for agent in names[1:]:
        for kind, space, ref in (
            ("observation", env.observation_space(agent), obs_space),
            ("action", env.action_space(agent), act_space),
        ):
            if space != ref:
                raise ValueError(
                    f"agent {agent!r} has {kind} space {space}, but agent {first!r} has {ref}; all agents must "
                    f"share one {kind} space (pad them, e.g. with supersuit.pad_observations_v0 / "
                    "pad_action_space_v0)"
                )
    return names, obs_space, act_space


def _check_agents_present(env: ParallelEnv, names: Sequence[str], present: Sequence[str], when: str) -> None:
    """Raise a clear error when agents are missing from ``present``.

    :param env: the environment, for the message
    :param names: the expected agents (``possible_agents``)
    :param present: the agents the env currently reports
    :param when: where in the episode this was seen, for the message
    """
    active = set(present)
    missing = [a for a in names if a not in active]
    if missing:
        raise ValueError(
            f"{type(env).__name__}: agents {missing} are not active {when} (active: {list(present)}). "
            + _BLACK_DEATH_HINT
        )


def team_reward_weight_of(env: ParallelEnv) -> float:
    """The env's ``team_reward_weight`` (1.0 when it has none).

    :param env: the ParallelEnv (wrappers forward attribute look-ups)
    :return: the factor in ``team reward = weight * sum(agent rewards)``
    """
    return float(getattr(env, "team_reward_weight", 1.0))


def find_episode_metrics(infos: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    """The scenario metrics of an ending episode: the first ``"episode_metrics"`` among ``infos``.

    :param infos: the infos of one copy's agents at its last step
    :return: ``{name: value}``, empty when the env reports none
    """
    for info in infos:
        metrics = info.get("episode_metrics")
        if metrics is not None:
            return {str(k): float(v) for k, v in metrics.items()}
    return {}


def add_episode_metrics(info: dict[str, Any], metrics: Mapping[str, float]) -> None:
    """Put ``metrics`` into ``info["episode"]`` (and ``success`` into ``info["is_success"]``).

    The single place where both layouts attach scenario metrics to SB3's episode
    record, so that loggers and callbacks find them in the same keys.

    :param info: an info dict that already holds ``info["episode"]``
    :param metrics: scenario metrics of the episode
    :raises ValueError: when a metric is named like one of SB3's keys ``r``, ``l``, ``t``
    """
    clash = [k for k in metrics if k in _EPISODE_KEYS]
    if clash:
        raise ValueError(
            f"episode metrics {clash} clash with SB3's episode keys {_EPISODE_KEYS}; rename them"
        )
    info["episode"].update(metrics)
    if "success" in metrics:
        info["is_success"] = bool(metrics["success"])


class _TruncationFlagWrapper(BaseParallelWrapper):
    """Write ``TimeLimit.truncated`` into each agent's info before SuperSuit merges the flags.

    Also refuses agents that leave an episode early (SuperSuit's own assertion
    does not say what to do).

    :param env: the ParallelEnv of one copy
    """

    def __init__(self, env: ParallelEnv):
        super().__init__(env)
        self._names = list(env.possible_agents)

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
        obs, infos = self.env.reset(seed=seed, options=options)
        _check_agents_present(self.env, self._names, list(obs), "after reset")
        return obs, {a: dict(infos.get(a, {})) for a in self._names}

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        _check_agents_present(self.env, self._names, list(obs), "in a step")
        new_infos = {}
        for agent in self._names:
            info = dict(infos.get(agent, {}))
            info["TimeLimit.truncated"] = bool(truncs.get(agent, False)) and not bool(terms.get(agent, False))
            new_infos[agent] = info
        episode_over = all(bool(terms.get(a, False)) or bool(truncs.get(a, False)) for a in self._names)
        if not episode_over:
            _check_agents_present(self.env, self._names, list(self.env.agents), "while the episode goes on")
        return obs, rewards, terms, truncs, new_infos


# ---------------------------------------------------------------------------
# agents layout
# ---------------------------------------------------------------------------


def _random_seed() -> int:
    """A base seed from OS entropy, drawn as SB3's ``VecEnv.seed(None)`` draws one."""
    return int(np.random.SeedSequence().generate_state(1, dtype=np.uint32)[0] >> 1)


class MultiAgentVecEnv(VecEnvWrapper):
    """The agents layout: one VecEnv index per agent per copy, ``index = copy * n_agents + agent``.

    Wraps SuperSuit's ``SB3VecEnvWrapper`` (built by :func:`make_vec_env`) and adds
    the multi-agent bookkeeping: seeding per copy, team episode statistics in
    ``info["episode"]`` on each copy's first agent index, and the attributes
    below. ``TimeLimit.truncated`` comes from the env wrapper that
    :func:`make_vec_env` puts under SuperSuit.

    :param venv: SuperSuit's SB3 VecEnv over ``n_copies`` copies of the env
    :param agent_names: the agents in ``possible_agents`` order (agent index order)
    :param team_reward_weight: factor of the team reward, ``weight * sum(agent rewards)``
    :param monitor_dir: folder for SB3-style ``monitor.csv`` files, one per copy
        (``r``, ``l``, ``t`` columns, as SB3's ``load_results`` reads them); ``None`` for none
    :param env_id: name written in the monitor files' headers
    """

    layout = "agents"

    def __init__(
        self,
        venv: VecEnv,
        agent_names: Sequence[str],
        team_reward_weight: float = 1.0,
        monitor_dir: str | None = None,
        env_id: str = "",
    ):
        n_agents = len(agent_names)
        if venv.num_envs % n_agents != 0:
            raise ValueError(f"num_envs={venv.num_envs} is not a multiple of n_agents={n_agents}")
        # Attributes needed by VecEnv.__init__ (it calls get_attr("render_mode")).
        self.agent_names = list(agent_names)
        self.n_agents = n_agents
        self.n_copies = venv.num_envs // n_agents
        self.team_reward_weight = float(team_reward_weight)
        super().__init__(venv)
        self._pending_seed: int | None = None
        self._pending_options: dict[str, Any] | None = None
        self._seeded_once = False
        self._t_start = time.time()
        self._ep_returns = np.zeros(self.n_copies, dtype=np.float64)
        self._ep_lengths = np.zeros(self.n_copies, dtype=np.int64)
        self._writers: list[ResultsWriter] | None = None
        if monitor_dir is not None:
            os.makedirs(monitor_dir, exist_ok=True)
            self._writers = [
                ResultsWriter(
                    os.path.join(monitor_dir, str(c)), header={"t_start": self._t_start, "env_id": env_id}
                )
                for c in range(self.n_copies)
            ]

    # -- index helpers -----------------------------------------------------

    def copy_indices(self, copy: int) -> np.ndarray:
        """The VecEnv indices of one copy's agents, in agent order.

        :param copy: copy number in ``[0, n_copies)``
        :return: ``copy * n_agents + arange(n_agents)``
        """
        return copy * self.n_agents + np.arange(self.n_agents)

    # -- seeding and reset ---------------------------------------------------

    def seed(self, seed: int | None = None) -> list[int | None]:
        """Seed the next reset: copy ``c`` gets ``seed + c``.

        :param seed: base seed; ``None`` draws one from OS entropy (as SB3 does)
        :return: the seed used by each VecEnv index (equal for a copy's agents)
        """
        if seed is None:
            seed = _random_seed()
        self._pending_seed = int(seed)
        return [self._pending_seed + i // self.n_agents for i in range(self.num_envs)]

    def set_options(self, options: list[dict] | dict | None = None) -> None:
        """Options for the next reset, passed to every copy's ``reset(options=...)``.

        :param options: one dict for all copies, or one per VecEnv index (SB3's
            form) that must then be equal: SuperSuit passes a single options
            dict to all copies
        :raises ValueError: when the per-index options differ
        """
        if isinstance(options, list):
            if any(o != options[0] for o in options):
                raise ValueError(
                    "the agents layout resets all copies with the same options; got different ones"
                )
            options = options[0] if options else None
        self._pending_options = options

    def reset(self) -> VecEnvObs:
        """Reset every copy; the first reset is always seeded (see :meth:`seed`).

        SuperSuit's SB3 wrapper ignores seeds and options, so the reset goes to
        the gymnasium-style vector env under it, which gives copy ``c`` ``seed + c``.
        """
        if self._pending_seed is None and not self._seeded_once:
            self.seed(None)
        seed, self._pending_seed = self._pending_seed, None
        options, self._pending_options = self._pending_options, None
        self._seeded_once = True
        obs, reset_infos = self.venv.venv.reset(seed=seed, options=options)
        self.venv.reset_infos = self.reset_infos = list(reset_infos)
        self._ep_returns[:] = 0.0
        self._ep_lengths[:] = 0
        return obs

    # -- stepping ----------------------------------------------------------

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        team = self.team_reward_weight * rewards.reshape(self.n_copies, self.n_agents).sum(
            axis=1, dtype=np.float64
        )
        self._ep_returns += team
        self._ep_lengths += 1
        # SuperSuit resets a copy exactly when all of its agents are done.
        copy_done = np.asarray(dones, dtype=bool).reshape(self.n_copies, self.n_agents).all(axis=1)
        elapsed = round(time.time() - self._t_start, 6)
        for copy in np.flatnonzero(copy_done):
            first = int(copy) * self.n_agents
            episode = {
                "r": round(float(self._ep_returns[copy]), 6),
                "l": int(self._ep_lengths[copy]),
                "t": elapsed,
            }
            if self._writers is not None:  # SB3's monitor columns only: r, l, t
                self._writers[copy].write_row(dict(episode))
            infos[first]["episode"] = episode
            add_episode_metrics(infos[first], find_episode_metrics(infos[first : first + self.n_agents]))
            self._ep_returns[copy] = 0.0
            self._ep_lengths[copy] = 0
        return obs, rewards, np.asarray(dones, dtype=bool), infos

    # -- attributes of the copies --------------------------------------------

    def _copy_envs(self) -> list[ParallelEnv]:
        """The ParallelEnv of each copy, when the copies run in this process."""
        vec_envs = getattr(self.venv.venv, "vec_envs", None)
        if vec_envs is None:
            raise AttributeError(
                "the copies run in worker processes (vec_env_cls=SubprocVecEnv); their attributes cannot be "
                "read or written from here: build the env with the default vec_env_cls to use them"
            )
        return [v.par_env for v in vec_envs]

    def _copies_of(self, indices: VecEnvIndices) -> list[int]:
        return [i // self.n_agents for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """Attribute of each index's copy (one value per VecEnv index, shared by a copy's agents).

        :param attr_name: attribute of the ParallelEnv (``render_mode`` also works with workers)
        :param indices: VecEnv indices, all by default
        """
        if attr_name == "render_mode":
            return [self.venv.render_mode for _ in self._get_indices(indices)]
        envs = self._copy_envs()
        return [getattr(envs[c], attr_name) for c in self._copies_of(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set an attribute on the copies of ``indices`` (a copy is set once for all its agents).

        :param attr_name: attribute of the ParallelEnv
        :param value: new value
        :param indices: VecEnv indices, all by default
        """
        envs = self._copy_envs()
        for c in sorted(set(self._copies_of(indices))):
            setattr(envs[c], attr_name, value)

    def env_method(
        self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs
    ) -> list[Any]:
        """Call a ParallelEnv method once per VecEnv index (a copy's agents share one env).

        :param method_name: method of the ParallelEnv
        :param indices: VecEnv indices, all by default
        """
        envs = self._copy_envs()
        return [
            getattr(envs[c], method_name)(*method_args, **method_kwargs) for c in self._copies_of(indices)
        ]

    def close(self) -> None:
        if self._writers is not None:
            for writer in self._writers:
                writer.close()
        self.venv.close()


# ---------------------------------------------------------------------------
# central layout
# ---------------------------------------------------------------------------


def _tile_box(space: spaces.Box, n: int) -> spaces.Box:
    """``n`` copies of a Box, flattened and concatenated."""
    low = np.tile(space.low.reshape(-1), n)
    high = np.tile(space.high.reshape(-1), n)
    return spaces.Box(low=low, high=high, dtype=space.dtype)


class CentralEnv(gym.Env):
    """The central layout of one ParallelEnv: one joint agent.

    Observation: the agents' (flattened) observations concatenated in
    ``possible_agents`` order; action: the agents' actions concatenated in the
    same order (bounds concatenated too); reward: the team reward
    ``team_reward_weight * sum(agent rewards)``; ``terminated`` when any agent
    terminated; ``truncated`` when any agent was truncated and none
    terminated. ``info["agent_infos"]`` holds the agents' infos and, at the
    last step, ``info["episode_metrics"]`` the scenario metrics.

    :param env: the ParallelEnv with homogeneous Box spaces
    """

    def __init__(self, env: ParallelEnv):
        super().__init__()
        self.agent_names, self.agent_observation_space, self.agent_action_space = check_parallel_env(env)
        self.par_env = env
        self.n_agents = len(self.agent_names)
        self.team_reward_weight = team_reward_weight_of(env)
        self.observation_space = _tile_box(self.agent_observation_space, self.n_agents)
        self.action_space = _tile_box(self.agent_action_space, self.n_agents)
        self.metadata = getattr(env, "metadata", {})
        self.render_mode = getattr(env, "render_mode", None)

    def _joint_obs(self, obs: Mapping[str, np.ndarray], when: str) -> np.ndarray:
        _check_agents_present(self.par_env, self.agent_names, list(obs), when)
        parts = [np.asarray(obs[a], dtype=self.observation_space.dtype).reshape(-1) for a in self.agent_names]
        return np.concatenate(parts)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        obs, infos = self.par_env.reset(seed=seed, options=options)
        return self._joint_obs(obs, "after reset"), {"agent_infos": infos}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        per_agent = np.asarray(action, dtype=self.agent_action_space.dtype).reshape(
            self.n_agents, *self.agent_action_space.shape
        )
        obs, rewards, terms, truncs, infos = self.par_env.step(
            {a: per_agent[i] for i, a in enumerate(self.agent_names)}
        )
        reward = self.team_reward_weight * float(sum(rewards.get(a, 0.0) for a in self.agent_names))
        terminated = any(bool(terms.get(a, False)) for a in self.agent_names)
        truncated = not terminated and any(bool(truncs.get(a, False)) for a in self.agent_names)
        info: dict[str, Any] = {"agent_infos": infos}
        if terminated or truncated:
            info["episode_metrics"] = find_episode_metrics([infos.get(a, {}) for a in self.agent_names])
        else:
            _check_agents_present(
                self.par_env, self.agent_names, list(self.par_env.agents), "while the episode goes on"
            )
        return self._joint_obs(obs, "in a step"), reward, terminated, truncated, info

    def state(self) -> np.ndarray:
        """The wrapped env's global ``state()``."""
        return self.par_env.state()

    def render(self) -> Any:
        return self.par_env.render()

    def close(self) -> None:
        self.par_env.close()


class CentralVecEnv(VecEnvWrapper):
    """SB3 VecEnv of :class:`CentralEnv` copies (one index per copy) with the multi-agent attributes.

    Adds the scenario metrics to the ``info["episode"]`` records of SB3's
    ``Monitor`` (see :func:`add_episode_metrics`), so that both layouts report
    episodes in the same keys.

    :param venv: SB3 VecEnv over ``Monitor(CentralEnv(...))`` copies
    :param agent_names: the agents in concatenation order
    :param agent_observation_space: one agent's observation space
    :param agent_action_space: one agent's action space
    :param team_reward_weight: factor of the team reward
    """

    layout = "central"

    def __init__(
        self,
        venv: VecEnv,
        agent_names: Sequence[str],
        agent_observation_space: spaces.Box,
        agent_action_space: spaces.Box,
        team_reward_weight: float = 1.0,
    ):
        super().__init__(venv)
        self.agent_names = list(agent_names)
        self.n_agents = len(self.agent_names)
        self.n_copies = venv.num_envs
        self.agent_observation_space = agent_observation_space
        self.agent_action_space = agent_action_space
        self.team_reward_weight = float(team_reward_weight)

    def reset(self) -> VecEnvObs:
        return self.venv.reset()

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        for idx in np.flatnonzero(dones):
            if "episode" in infos[idx]:
                add_episode_metrics(infos[idx], infos[idx].get("episode_metrics", {}))
        return obs, rewards, dones, infos


# ---------------------------------------------------------------------------
# the constructor
# ---------------------------------------------------------------------------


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

    :param env: a scenario id of ``sb3_mqf.envs.registry.ENV_IDS`` (built with
        ``registry.make_env(id, **env_kwargs)``), a registered gymnasium id
        (single-agent: returns SB3's own ``make_vec_env``, in which both layouts
        coincide, so ``layout`` is only validated), or a factory returning a
        PettingZoo ``ParallelEnv`` (called as ``env(**env_kwargs)``, as SB3 calls
        env factories)
    :param n_envs: number of copies of the environment (so the agents layout
        has ``n_envs * n_agents`` VecEnv indices, the central one ``n_envs``)
    :param layout: ``"agents"`` (one index per agent per copy, copy-major) or
        ``"central"`` (one joint agent per copy)
    :param seed: base seed; copy ``c`` is reset with ``seed + c``. ``None``:
        the agents layout draws a random base seed so that its copies still
        differ; the central layout leaves each copy to its own seeding
    :param env_kwargs: keyword arguments for the env constructor
    :param vec_env_cls: ``DummyVecEnv`` (default, one process) or
        ``SubprocVecEnv``; for the agents layout ``SubprocVecEnv`` runs each copy
        in its own SuperSuit worker process (one copy per process keeps the
        seeds ``seed + c``: SuperSuit's seeds overlap when a process holds
        several copies; SuperSuit keeps a single copy in this process)
    :param monitor_dir: folder for SB3 monitor CSV files, one per copy
    :return: a :class:`MultiAgentVecEnv` (agents), a :class:`CentralVecEnv`
        (central) or SB3's VecEnv (gymnasium id)
    :raises ValueError: unknown layout, unknown env id, bad ``n_envs`` or
        ``vec_env_cls``, or an env the layouts cannot hold (see
        :func:`check_parallel_env`)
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
        from sb3_mqf.envs import registry  # lazy: sb3_mqf.envs imports this module

        known = list(registry.ENV_IDS)
        if env_id in known:

            def factory() -> ParallelEnv:
                return registry.make_env(env_id, **env_kwargs)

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
                f"unknown env id {env_id!r}; known multi-agent ids: {known} (registered gymnasium ids also work)"
            )
    elif callable(env):
        env_id = getattr(env, "__name__", type(env).__name__)

        def factory() -> ParallelEnv:
            return env(**env_kwargs)

    else:
        raise TypeError(
            f"env must be an env id or a factory returning a ParallelEnv, got {type(env).__name__}"
        )

    probe = factory()
    agent_names, obs_space, act_space = check_parallel_env(probe)
    weight = team_reward_weight_of(probe)

    if layout == "agents":
        probe_obs, _ = probe.reset(seed=seed)
        _check_agents_present(probe, agent_names, list(probe_obs), "after reset")
        probe.close()

        def make_copy() -> MarkovVectorEnv:
            return ss.pettingzoo_env_to_vec_env_v1(_TruncationFlagWrapper(factory()))

        # What concat_vec_envs_v1 does, but with one factory call per copy: it would clone one env
        # object with cloudpickle, which fails on Box2D envs (SwigPyObject) and yields identical clones.
        num_cpus = n_envs if vec_env_cls is SubprocVecEnv else 0
        concat = MakeCPUAsyncConstructor(num_cpus)([make_copy] * n_envs, obs_space, act_space)
        sb3_venv = SB3VecEnvWrapper(concat)
        venv = MultiAgentVecEnv(sb3_venv, agent_names, weight, monitor_dir=monitor_dir, env_id=env_id)
        venv.seed(seed)
        return venv

    probe.close()

    def make_central(rank: int) -> Callable[[], gym.Env]:
        def _init() -> gym.Env:
            path = os.path.join(monitor_dir, str(rank)) if monitor_dir is not None else None
            if monitor_dir is not None:
                os.makedirs(monitor_dir, exist_ok=True)
            return Monitor(CentralEnv(factory()), filename=path)

        return _init

    inner = (vec_env_cls or DummyVecEnv)([make_central(i) for i in range(n_envs)])
    venv = CentralVecEnv(inner, agent_names, obs_space, act_space, weight)
    if seed is not None:
        venv.seed(seed)
    return venv
