"""What the paper's scenarios share as PettingZoo parallel environments.

Every agent of every scenario acts with ``Box(-1, 1, (2,), float32)``, observes
a flat ``float32`` vector, and frames are drawn off-screen (``rgb_array``
only). :class:`ScenarioEnv` holds those spaces and the argument checks, so that
the particle world (:mod:`sb3_mqf.envs.mpe`) and the walker legs
(:mod:`sb3_mqf.envs.multiwalker_legs`) reject bad input with the same messages.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

__all__ = ["ScenarioEnv", "StepReturn", "check_positive_int", "finite_number"]

#: What ``ParallelEnv.step`` returns: observations, rewards, terminations, truncations, infos.
StepReturn = tuple[
    dict[str, np.ndarray],
    dict[str, float],
    dict[str, bool],
    dict[str, bool],
    dict[str, dict[str, Any]],
]


def finite_number(value: Any) -> bool:
    """Whether ``value`` is a finite real number (not a string, a bool or ``nan``): an env argument
    given as ``--env-kwargs key:abc`` arrives as the string ``"abc"``."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def check_positive_int(name: str, value: Any) -> int:
    """``value`` as an ``int``; a ``ValueError`` naming ``name`` unless it is a positive integer."""
    if not finite_number(value) or int(value) != value or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


class ScenarioEnv(ParallelEnv):
    """A ParallelEnv whose agents share one flat observation Box and the 2-D action Box.

    Subclasses call :meth:`_set_agents` once they know their agents and read the
    actions of a step with :meth:`_stack_actions`.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "is_parallelizable": True}

    #: What the two action values drive, for the message on a wrongly shaped action.
    action_meaning = "x, y force"

    def _check_render_mode(self, render_mode: str | None) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )

    def _set_agents(self, names: list[str], obs_dim: int) -> None:
        """Set ``possible_agents`` and their spaces; no episode runs until ``reset``."""
        self.possible_agents = list(names)
        self.agents: list[str] = []
        self.observation_spaces = {
            name: spaces.Box(-np.inf, np.inf, shape=(obs_dim,), dtype=np.float32) for name in names
        }
        self.action_spaces = {name: spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32) for name in names}

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self.action_spaces[agent]

    def _stack_actions(self, actions: dict[str, Any], dtype: type) -> np.ndarray:
        """The live agents' actions as ``(n_agents, 2)`` rows in agent order.

        :raises RuntimeError: when the episode is over
        :raises ValueError: when an agent's action is missing or has not 2 values
        """
        if not self.agents:
            raise RuntimeError("the episode is over (no live agents): call reset() before step()")
        missing = [name for name in self.agents if name not in actions]
        if missing:
            raise ValueError(f"actions are missing for agents {missing}; live agents: {self.agents}")
        act: np.ndarray = np.stack(
            [np.asarray(actions[name], dtype=dtype).reshape(-1) for name in self.agents]
        )
        if act.shape[1] != 2:
            raise ValueError(
                f"each action must have 2 values ({self.action_meaning}), got shape {act.shape[1:]}"
            )
        return act

    def _can_render(self) -> bool:
        """Whether a frame can be drawn; warns (as gymnasium envs do) when no render mode was set."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return False
        return True
