"""What both layouts need from a PettingZoo ``ParallelEnv``: checks, team reward, episode records.

Conventions shared with the scenarios:

- ``team_return_weight`` (attribute of the ``ParallelEnv``, 1.0 when absent): the
  REPORTED team return per step ``= team_return_weight * sum(agent rewards)`` (0.5 on
  the walker legs, whose two legs both carry their walker's reward). A report
  convention only: what team-reward learners train on is the plain sum, the paper's
  "sum of agents' rewards".
- ``info["episode_metrics"] = {name: float}`` in the agents' infos at the step
  an episode ends (success, captures, ...).

Episode record, the same in both layouts: at the step a copy's episode ends,
``info["episode"] = {"r": team return, "l": length, "t": seconds since the
VecEnv was built, **episode_metrics}`` (the metrics flat next to ``r``, ``l``
and ``t``, so that SB3's ``ep_info_buffer`` holds them and
``rollout/ep_rew_mean`` is the team return). A metric named ``success`` is
also copied to ``info["is_success"]`` so that SB3 logs
``rollout/success_rate``. Each copy's episode is reported once, at its first
VecEnv index (see :func:`sb3_mqf.common.utils.indices_per_copy`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo.utils.env import ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper

#: Keys SB3's ``Monitor`` puts in ``info["episode"]``; metrics may not reuse them.
EPISODE_KEYS = ("r", "l", "t")

BLACK_DEATH_HINT = (
    "The agents layout (and the central layout) need every agent of `possible_agents` in every step of "
    "an episode. Wrap the ParallelEnv with `supersuit.black_death_v3(env)` so that finished agents stay "
    "in the episode with zero observations and zero rewards."
)


#: Env families with a continuous-action switch: module prefix of the raw env, the argument to pass.
CONTINUOUS_ACTION_ARGS = (
    ("mpe2.", "continuous_actions=True"),
    ("pettingzoo.mpe.", "continuous_actions=True"),
    ("pettingzoo.butterfly.pistonball.", "continuous=True"),
)


def continuous_action_hint(env: ParallelEnv) -> str:
    """`` (mpe2 envs take `continuous_actions=True`)`` for a family that has the switch, else ``""``."""
    module = type(getattr(env, "unwrapped", env)).__module__
    for prefix, argument in CONTINUOUS_ACTION_ARGS:
        if module.startswith(prefix):
            return f" ({prefix.rstrip('.')} envs take `{argument}`)"
    return ""


def check_parallel_env(env: ParallelEnv) -> tuple[list[str], spaces.Box, spaces.Box]:
    """Check that ``env`` fits the layouts and return its agents and per-agent spaces.

    The layouts stack agents along one axis, so every agent must have the same
    ``Box`` observation space and the same ``Box`` action space (Q-functionals
    and DDPG need continuous actions).

    :param env: the PettingZoo ``ParallelEnv`` to check (not reset here)
    :return: ``(agent_names, observation_space, action_space)`` with the names in
        ``possible_agents`` order and the spaces shared by all agents
    :raises TypeError: when ``env`` is not a ``ParallelEnv``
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
            hint = continuous_action_hint(env) if kind == "action" else ""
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


def check_agents_present(env: ParallelEnv, names: Sequence[str], present: Sequence[str], when: str) -> None:
    """Raise a clear error, with :data:`BLACK_DEATH_HINT`, when agents are missing from ``present``.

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
            + BLACK_DEATH_HINT
        )


def team_return_weight_of(env: ParallelEnv) -> float:
    """The env's ``team_return_weight`` (1.0 when it has none).

    :param env: the ParallelEnv (wrappers forward attribute look-ups)
    :return: the factor in ``reported team return = weight * sum(agent rewards)``
    """
    return float(getattr(env, "team_return_weight", 1.0))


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
    clash = [k for k in metrics if k in EPISODE_KEYS]
    if clash:
        raise ValueError(f"episode metrics {clash} clash with SB3's episode keys {EPISODE_KEYS}; rename them")
    info["episode"].update(metrics)
    if "success" in metrics:
        info["is_success"] = bool(metrics["success"])


class NonFiniteEnvError(ValueError):
    """An env returned NaN or inf (a ``ValueError``, so callers that caught that still do)."""


def check_finite(
    env: ParallelEnv, observations: Mapping[str, Any], rewards: Mapping[str, Any] | None, when: str
) -> None:
    """Refuse NaN or infinite observations and rewards: trained on, they turn every weight into NaN.

    :param env: the environment, for the message
    :param observations: each agent's observation
    :param rewards: each agent's reward (``None`` after a reset)
    :param when: where in the episode, for the message (``"after reset"``, ``"at step 12"``)
    :raises NonFiniteEnvError: one line naming the env, the agent, the field and the step
    """
    for field, values in (("observation", observations), ("reward", rewards or {})):
        for agent, value in values.items():
            if not np.all(np.isfinite(value)):
                raise NonFiniteEnvError(
                    f"{type(env).__name__} returned a non-finite {field} for agent {agent!r} {when} "
                    f"({np.asarray(value).ravel()[:6].tolist()}): fix the env or wrap it, e.g. with "
                    "supersuit.clip_reward_v0 / an observation wrapper"
                )


class TruncationFlagWrapper(BaseParallelWrapper):
    """Write ``TimeLimit.truncated`` into each agent's info before SuperSuit merges the flags.

    SuperSuit merges terminations and truncations into ``dones`` and never sets
    ``TimeLimit.truncated``, so SB3 would treat every time-limit cut as
    terminal. This wrapper, under SuperSuit, sets
    ``info["TimeLimit.truncated"] = truncated and not terminated`` per agent at
    every step, as SB3's ``DummyVecEnv`` does for gymnasium envs; the flag
    survives SuperSuit's info plumbing, in-process or in worker processes. It
    also refuses agents that leave an episode early (SuperSuit's own assertion
    does not say what to do), and NaN or infinite observations and rewards
    (:func:`check_finite`).

    :param env: the ParallelEnv of one copy
    """

    def __init__(self, env: ParallelEnv):
        super().__init__(env)
        self._names = list(env.possible_agents)
        self._steps = 0

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
        obs, infos = self.env.reset(seed=seed, options=options)
        check_agents_present(self.env, self._names, list(obs), "after reset")
        check_finite(self.env, obs, None, "after reset")
        self._steps = 0
        return obs, {a: dict(infos.get(a, {})) for a in self._names}

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        self._steps += 1
        check_agents_present(self.env, self._names, list(obs), "in a step")
        check_finite(self.env, obs, rewards, f"at step {self._steps} of the episode")
        new_infos = {}
        for agent in self._names:
            info = dict(infos.get(agent, {}))
            info["TimeLimit.truncated"] = bool(truncs.get(agent, False)) and not bool(terms.get(agent, False))
            new_infos[agent] = info
        episode_over = all(bool(terms.get(a, False)) or bool(truncs.get(a, False)) for a in self._names)
        if not episode_over:
            check_agents_present(self.env, self._names, list(self.env.agents), "while the episode goes on")
        return obs, rewards, terms, truncs, new_infos
