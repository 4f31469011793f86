"""Landmark capturing (2A2L, 5A5L): N agents cover N landmarks (paper section 4.1).

A scenario on the particle-world engine of :mod:`sb3_mqf.envs.mpe`. Success
needs every landmark covered by a *distinct* agent, which is a maximum
bipartite matching between landmarks and the agents within reach of them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from mpe2._mpe_utils.core import Agent, Landmark, World
from scipy.sparse import csr_array
from scipy.sparse.csgraph import maximum_bipartite_matching

from sb3_mqf.envs.mpe import ClassicWorld, MPEParallelEnv, MPEScenario, make_entity
from sb3_mqf.envs.scenario_env import check_positive_int, finite_number

__all__ = [
    "LandmarkCaptureEnv",
    "LandmarkCaptureScenario",
    "has_perfect_matching",
    "landmark_capture_2a2l",
    "landmark_capture_5a5l",
    "max_matching_size",
]


def max_matching_size(adjacent: np.ndarray) -> int:
    """Size of a maximum bipartite matching (SciPy's Hopcroft-Karp).

    :param adjacent: boolean array ``(n_left, n_right)``; ``adjacent[i, j]``
        says that left node ``i`` (a landmark) may be matched to right node
        ``j`` (an agent).
    :return: the largest number of left nodes that can each be given a
        distinct right node.
    """
    graph = csr_array(np.asarray(adjacent, dtype=bool))
    return int(np.count_nonzero(maximum_bipartite_matching(graph, perm_type="column") >= 0))


def has_perfect_matching(adjacent: np.ndarray) -> bool:
    """Whether every left node (landmark) gets a distinct right node (agent).

    :param adjacent: boolean array ``(n_left, n_right)``, see
        :func:`max_matching_size`.
    """
    adjacent = np.asarray(adjacent, dtype=bool)
    return max_matching_size(adjacent) == adjacent.shape[0]


class LandmarkCaptureScenario(MPEScenario):
    """N agents cover N landmarks (paper section 4.1, "Landmark Capturing").

    Reward of an agent per step: ``exp(-d**2 / reward_scale)`` where ``d`` is
    the distance to its nearest landmark if that is at most
    ``capture_threshold``, else the sum of its distances to all landmarks.
    The sum makes an agent far from every landmark prefer the middle ground
    until it commits to one landmark, which is what makes the agents
    negotiate who captures which landmark. Agents collide with each other
    (collisions are counted in the infos, not penalised); landmarks do not
    collide.

    Observation of an agent: its velocity and the positions of all landmarks
    relative to it, ``2 + 2 * n_landmarks`` values (no own position).

    :param n_agents: number of agents (and landmarks).
    :param landmark_layout: ``"random"`` (uniform in ``[-1, 1]^2`` each
        episode) or ``"circle"`` (fixed on a circle of radius
        ``circle_radius`` at angles ``2 pi i / n``).
    :param agent_size: agent radius.
    :param landmark_size: landmark radius (drawing only: landmarks do not
        collide).
    :param success_radius: an agent within this distance of a landmark covers
        it for the success metric.
    :param capture_threshold: nearest-landmark distance under which the reward
        uses that distance alone.
    :param reward_scale: ``c`` of ``exp(-d**2 / c)``.
    :param circle_radius: radius of the ``"circle"`` layout.
    """

    def __init__(
        self,
        n_agents: int,
        landmark_layout: str = "random",
        agent_size: float = 0.2,
        landmark_size: float = 0.05,
        success_radius: float = 0.10,
        capture_threshold: float = 0.15,
        reward_scale: float = 0.1,
        circle_radius: float = 0.5,
    ) -> None:
        self.n_agents = check_positive_int("n_agents", n_agents)
        if landmark_layout not in ("random", "circle"):
            raise ValueError(f"landmark_layout must be 'random' or 'circle', got {landmark_layout!r}")
        for name, value in (
            ("agent_size", agent_size),
            ("landmark_size", landmark_size),
            ("success_radius", success_radius),
            ("capture_threshold", capture_threshold),
            ("reward_scale", reward_scale),
            ("circle_radius", circle_radius),
        ):
            if not (finite_number(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        self.landmark_layout = landmark_layout
        self.agent_size = float(agent_size)
        self.landmark_size = float(landmark_size)
        self.success_radius = float(success_radius)
        self.capture_threshold = float(capture_threshold)
        self.reward_scale = float(reward_scale)
        self.circle_radius = float(circle_radius)

    def make_world(self) -> ClassicWorld:
        world = ClassicWorld(bound=None)
        world.agents = [
            make_entity(
                Agent,
                f"agent_{i}",
                collide=True,
                silent=True,
                size=self.agent_size,
                color=np.array([0.25, 0.25, 0.75]),
            )
            for i in range(self.n_agents)
        ]
        world.landmarks = [
            make_entity(
                Landmark,
                f"landmark_{i}",
                collide=False,
                movable=False,
                size=self.landmark_size,
                color=np.array([0.75, 0.25, 0.25]),
            )
            for i in range(self.n_agents)
        ]
        return world

    def reset_world(self, world: World, np_random: np.random.Generator) -> None:
        for agent in world.agents:
            agent.state.p_pos = np_random.uniform(-1.0, 1.0, world.dim_p)
            agent.state.p_vel = np.zeros(world.dim_p)
            agent.state.c = np.zeros(world.dim_c)
        n = len(world.landmarks)
        for i, landmark in enumerate(world.landmarks):
            if self.landmark_layout == "circle":
                angle = 2.0 * np.pi * i / n
                landmark.state.p_pos = self.circle_radius * np.array([np.cos(angle), np.sin(angle)])
            else:
                landmark.state.p_pos = np_random.uniform(-1.0, 1.0, world.dim_p)
            landmark.state.p_vel = np.zeros(world.dim_p)

    def distances(self, world: World) -> np.ndarray:
        """Agent-to-landmark distances, ``(n_agents, n_landmarks)``."""
        agent_pos = np.array([a.state.p_pos for a in world.agents])
        landmark_pos = np.array([lm.state.p_pos for lm in world.landmarks])
        return np.sqrt(np.sum(np.square(agent_pos[:, None, :] - landmark_pos[None, :, :]), axis=2))

    def observations(self, world: World) -> np.ndarray:
        agent_pos = np.array([a.state.p_pos for a in world.agents])
        agent_vel = np.array([a.state.p_vel for a in world.agents])
        landmark_pos = np.array([lm.state.p_pos for lm in world.landmarks])
        relative = landmark_pos[None, :, :] - agent_pos[:, None, :]
        return np.concatenate([agent_vel, relative.reshape(len(agent_pos), -1)], axis=1)

    def rewards(self, world: World) -> tuple[np.ndarray, list[dict[str, Any]]]:
        dist = self.distances(world)
        nearest = dist.min(axis=1)
        d = np.where(nearest <= self.capture_threshold, nearest, dist.sum(axis=1))
        rewards = np.exp(-np.square(d) / self.reward_scale)

        agent_pos = np.array([a.state.p_pos for a in world.agents])
        size = np.array([a.size for a in world.agents])
        gap = np.sqrt(np.sum(np.square(agent_pos[:, None, :] - agent_pos[None, :, :]), axis=2))
        touching = gap < size[:, None] + size[None, :]
        np.fill_diagonal(touching, False)
        collisions = touching.sum(axis=1)

        within = dist <= self.success_radius
        # Most steps have no agent on any landmark: skip the matching then.
        covered = max_matching_size(within.T) if within.any() else 0
        infos = [
            {
                "on_landmark": bool(within[i].any()),
                "collisions": int(collisions[i]),
                "covered_landmarks": int(covered),
            }
            for i in range(len(rewards))
        ]
        return rewards, infos

    def success(self, world: World) -> bool:
        """Every landmark has a distinct agent within ``success_radius``."""
        return has_perfect_matching((self.distances(world) <= self.success_radius).T)


class LandmarkCaptureEnv(MPEParallelEnv):
    """Landmark capturing as a PettingZoo parallel environment.

    Agents are ``agent_0 ... agent_{n-1}``; each acts with
    ``Box(-1, 1, (2,), float32)`` (force ``action * 5``, mpe2's default
    sensitivity, as in the reference) and observes ``2 + 2 n`` values (see
    :class:`LandmarkCaptureScenario`). Episodes are truncated after
    ``max_cycles`` steps (50 in the paper) and never terminate.

    Episode metric (in every agent's info at the last step, under
    ``"episode_metrics"``): ``{"success": 1.0 or 0.0}``; success means that at
    the last step every landmark has a *distinct* agent within
    ``success_radius`` (a bipartite matching, so two agents on one landmark
    do not cover two landmarks). Per-step infos carry ``on_landmark``,
    ``collisions`` (other agents this agent overlaps) and
    ``covered_landmarks`` (size of the maximum such matching).

    :param n_agents: number of agents and landmarks.
    :param max_cycles: episode length.
    :param render_mode: ``None`` or ``"rgb_array"``.
    :param scenario_kwargs: passed to :class:`LandmarkCaptureScenario`
        (``landmark_layout``, ``agent_size``, ``landmark_size``,
        ``success_radius``, ``capture_threshold``, ``reward_scale``,
        ``circle_radius``).
    """

    metadata: dict[str, Any] = {**MPEParallelEnv.metadata, "name": "landmark_capture"}

    def __init__(
        self,
        n_agents: int = 2,
        max_cycles: int = 50,
        render_mode: str | None = None,
        **scenario_kwargs: Any,
    ) -> None:
        scenario = LandmarkCaptureScenario(n_agents, **scenario_kwargs)
        super().__init__(scenario, scenario.make_world(), max_cycles, render_mode)
        self.scenario: LandmarkCaptureScenario = scenario

    def _episode_metrics(self) -> dict[str, float]:
        return {"success": float(self.scenario.success(self.world))}


def landmark_capture_2a2l(**kwargs: Any) -> LandmarkCaptureEnv:
    """``LandmarkCapture-2A2L-v0``: 2 agents (size 0.2), 2 landmarks placed at random each episode."""
    return LandmarkCaptureEnv(**{"n_agents": 2, "landmark_layout": "random", "agent_size": 0.2, **kwargs})


def landmark_capture_5a5l(**kwargs: Any) -> LandmarkCaptureEnv:
    """``LandmarkCapture-5A5L-v0``: 5 agents (size 0.15), 5 landmarks fixed on a circle of radius 0.5."""
    return LandmarkCaptureEnv(
        **{"n_agents": 5, "landmark_layout": "circle", "agent_size": 0.15, "circle_radius": 0.5, **kwargs}
    )
