"""Mixers: per-agent Q-values of one joint transition -> ``Q_tot``.

MQF trains per-agent Q-functionals on the team reward through a mixer
(paper eq. (9)-(10)). Both mixers here are monotonic in every ``Q_i``
(``dQ_tot / dQ_i >= 0``), which is what makes decentralised greedy execution
and the decentralised max in the target valid: the max of ``Q_tot`` over joint
actions is reached at each agent's own argmax.

The global state the mixers condition on is the concatenation of all agents'
observations of the copy (``observations.reshape(B, -1)`` of a
:class:`~sb3_mqf.common.buffers.JointReplayBufferSamples` batch): the replay
buffer stores observations only, not the env's ``state()``. VDN ignores it.
"""

from __future__ import annotations

from typing import Any

import torch as th
from torch import nn
from torch.nn import functional as F


def _check_agent_qs(agent_qs: th.Tensor, n_agents: int) -> None:
    if agent_qs.dim() < 2 or agent_qs.shape[-1] != n_agents:
        raise ValueError(
            f"agent_qs must have shape [B, ..., n_agents={n_agents}], got {list(agent_qs.shape)}"
        )


class VDNMixer(nn.Module):
    """Value decomposition (Sunehag et al., 2018): ``Q_tot = sum_i Q_i``.

    :param n_agents: number of agents, to check the input's last dimension
    :param state_dim: size of the global state; unused (VDN ignores the state),
        taken so that every mixer is built with the same arguments
    """

    def __init__(self, n_agents: int, state_dim: int = 0):
        super().__init__()
        if n_agents < 1:
            raise ValueError(f"n_agents must be >= 1, got {n_agents}")
        self.n_agents = n_agents
        self.state_dim = state_dim

    def forward(self, agent_qs: th.Tensor, states: th.Tensor | None = None) -> th.Tensor:
        """Sum the agents' Q-values.

        :param agent_qs: ``[B, ..., n_agents]`` Q-values of the agents' actions
        :param states: global states, ignored
        :return: ``[B, ..., 1]``
        """
        _check_agent_qs(agent_qs, self.n_agents)
        return agent_qs.sum(dim=-1, keepdim=True)


class QMixMixer(nn.Module):
    """QMIX mixing network (Rashid et al., 2018), as in pymarl.

    ``Q_tot = w2(s) . elu(W1(s)^T q + b1(s)) + V(s)``, where the hypernetworks
    ``W1``, ``w2`` give weights through ``abs`` (non-negative, hence ``Q_tot``
    monotonic in every ``Q_i``: ELU is increasing), ``b1`` is a linear
    state-dependent bias and ``V`` a two-layer state value with no sign
    constraint.

    :param n_agents: number of agents mixed
    :param state_dim: size of the global state the hypernetworks read
    :param embed_dim: width of the mixing layer
    :param hypernet_embed: hidden width of the weight hypernetworks
    """

    def __init__(self, n_agents: int, state_dim: int, embed_dim: int = 32, hypernet_embed: int = 64):
        super().__init__()
        for name, value in (
            ("n_agents", n_agents),
            ("state_dim", state_dim),
            ("embed_dim", embed_dim),
            ("hypernet_embed", hypernet_embed),
        ):
            if value < 1:
                raise ValueError(f"{name} must be >= 1, got {value}")
        self.n_agents = n_agents
        self.state_dim = state_dim
        self.embed_dim = embed_dim
        self.hyper_w1 = nn.Sequential(
            nn.Linear(state_dim, hypernet_embed), nn.ReLU(), nn.Linear(hypernet_embed, n_agents * embed_dim)
        )
        self.hyper_w2 = nn.Sequential(
            nn.Linear(state_dim, hypernet_embed), nn.ReLU(), nn.Linear(hypernet_embed, embed_dim)
        )
        self.hyper_b1 = nn.Linear(state_dim, embed_dim)
        self.hyper_v = nn.Sequential(nn.Linear(state_dim, embed_dim), nn.ReLU(), nn.Linear(embed_dim, 1))

    def forward(self, agent_qs: th.Tensor, states: th.Tensor) -> th.Tensor:
        """Mix the agents' Q-values conditioned on the global state.

        :param agent_qs: ``[B, ..., n_agents]`` Q-values of the agents' actions
        :param states: ``[B, ..., state_dim]`` global states, same leading dims
        :return: ``[B, ..., 1]``
        """
        _check_agent_qs(agent_qs, self.n_agents)
        if states is None or states.shape[:-1] != agent_qs.shape[:-1] or states.shape[-1] != self.state_dim:
            got = None if states is None else list(states.shape)
            raise ValueError(
                f"states must have shape {[*agent_qs.shape[:-1], self.state_dim]} to match agent_qs "
                f"{list(agent_qs.shape)}, got {got}"
            )
        lead = agent_qs.shape[:-1]
        w1 = th.abs(self.hyper_w1(states)).view(*lead, self.n_agents, self.embed_dim)
        hidden = F.elu(th.einsum("...n,...ne->...e", agent_qs, w1) + self.hyper_b1(states))
        w2 = th.abs(self.hyper_w2(states))
        return (hidden * w2).sum(dim=-1, keepdim=True) + self.hyper_v(states)


MIXERS: dict[str, type[nn.Module]] = {"vdn": VDNMixer, "qmix": QMixMixer}


def make_mixer(name: str, n_agents: int, state_dim: int, **kwargs: Any) -> nn.Module:
    """Build a mixer by name.

    :param name: ``"vdn"`` or ``"qmix"``
    :param n_agents: number of agents mixed
    :param state_dim: size of the global state (by default the concatenated
        observations of all agents: ``n_agents * obs_dim``)
    :param kwargs: mixer options (``embed_dim``, ``hypernet_embed`` for QMIX; none for VDN)
    :return: the mixer module
    :raises ValueError: unknown name, or options the mixer does not take
    """
    if name not in MIXERS:
        raise ValueError(f"unknown mixer {name!r}; valid mixers: {sorted(MIXERS)}")
    if name == "vdn" and kwargs:
        raise ValueError(f"the vdn mixer takes no options, got {sorted(kwargs)}")
    allowed = {"embed_dim", "hypernet_embed"}
    unknown = sorted(set(kwargs) - allowed)
    if unknown:
        raise ValueError(f"unknown options {unknown} for mixer {name!r}; valid options: {sorted(allowed)}")
    return MIXERS[name](n_agents, state_dim, **kwargs)
