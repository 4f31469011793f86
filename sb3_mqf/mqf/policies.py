"""Policy of MQF: per-agent Q-functionals plus the mixer that trains them together."""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.type_aliases import Schedule

from sb3_mqf.common.mixers import RunningStateNorm, make_mixer
from sb3_mqf.qf.policies import QFunctionalPolicy


class MixedQFunctionalPolicy(QFunctionalPolicy):
    """Q-functionals of all agents and a mixer ``Q_tot = f_s(Q_1, ..., Q_N)``.

    Acting is decentralised (each agent's greedy action under its own ``Q_i``);
    the mixer and its target only enter training. They live in the policy so that
    one optimizer updates agents and mixer together and ``save``/``load`` keep both.

    :param mixer: ``"vdn"`` or ``"qmix"``
    :param mixer_kwargs: mixer options (``embed_dim``, ``hypernet_embed`` for QMIX)
    :param state_dim: size of the global state given to the mixer; by default the
        concatenated observations of all agents (``n_agents * obs_dim``)
    :param normalize_state: standardise the state with running statistics
        (:class:`~sb3_mqf.common.mixers.RunningStateNorm`) before the mixer and
        its target read it; the statistics change only through
        :meth:`update_state_norm`, which MQF calls on each training batch
    :param state_norm_clip: bound of the standardised state's components
    :param state_norm_scale: factor on the standardised, clipped state

    Other parameters: see :class:`~sb3_mqf.qf.policies.QFunctionalPolicy`.
    """

    def __init__(
        self,
        observation_space: spaces.Box,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        mixer: str = "vdn",
        mixer_kwargs: dict[str, Any] | None = None,
        state_dim: int | None = None,
        normalize_state: bool = False,
        state_norm_clip: float = 5.0,
        state_norm_scale: float = 1.0,
        **kwargs: Any,
    ):
        self.mixer_name = mixer
        self.mixer_kwargs = dict(mixer_kwargs or {})
        self._state_dim = state_dim
        self.normalize_state = bool(normalize_state)
        self.state_norm_clip = float(state_norm_clip)
        self.state_norm_scale = float(state_norm_scale)
        super().__init__(observation_space, action_space, lr_schedule, **kwargs)

    @property
    def state_dim(self) -> int:
        return self._state_dim if self._state_dim is not None else self.n_agents * self.obs_dim

    def _build(self, lr_schedule: Schedule) -> None:
        self.mixer = make_mixer(self.mixer_name, self.n_agents, self.state_dim, **self.mixer_kwargs)
        self.mixer_target = self.frozen_copy(
            make_mixer(self.mixer_name, self.n_agents, self.state_dim, **self.mixer_kwargs), self.mixer
        )
        self.state_norm = (
            RunningStateNorm(self.state_dim, clip=self.state_norm_clip, scale=self.state_norm_scale)
            if self.normalize_state
            else None
        )
        super()._build(lr_schedule)

    def trained_parameters(self) -> list[th.nn.Parameter]:
        return [*super().trained_parameters(), *self.mixer.parameters()]

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            mixer=self.mixer_name,
            mixer_kwargs=self.mixer_kwargs,
            state_dim=self._state_dim,
            normalize_state=self.normalize_state,
            state_norm_clip=self.state_norm_clip,
            state_norm_scale=self.state_norm_scale,
        )
        return data

    def update_state_norm(self, states: th.Tensor) -> None:
        """Merge training states ``[B, state_dim]`` into the state statistics (no-op without them)."""
        if self.state_norm is not None:
            self.state_norm.update(states)

    def mix(self, agent_qs: th.Tensor, states: th.Tensor, target: bool = False) -> th.Tensor:
        """``Q_tot`` ``[..., 1]`` of agent values ``[..., n_agents]`` and global states ``[B, state_dim]``.

        Leading dimensions after the batch (e.g. twin critics) share the batch row's state.
        With ``normalize_state`` the states are standardised first (same statistics for
        the mixer and its target).
        """
        if self.state_norm is not None:
            states = self.state_norm(states)
        states = states.reshape(states.shape[0], *([1] * (agent_qs.dim() - 2)), -1)
        states = states.expand(*agent_qs.shape[:-1], states.shape[-1])
        return (self.mixer_target if target else self.mixer)(agent_qs, states)


MlpMixedQFunctional = MixedQFunctionalPolicy
MlpQFunctional = MixedQFunctionalPolicy
MlpPolicy = MixedQFunctionalPolicy
