"""Landmark capturing (2A2L, 5A5L) on mpe2's particle-world core.

This module also holds the pieces that both MPE scenarios of the paper share
(landmark capturing here, predator-prey in :mod:`sb3_mqf.envs.predator_prey`):

* :class:`ClassicWorld`, an mpe2 :class:`~mpe2._mpe_utils.core.World` whose
  physics step is vectorised with numpy and integrates in the order of the
  original OpenAI MPE that the paper used (damp, add force, clip speed, then
  move), with an optional square arena;
* :func:`to_mpe_action`, the map from the paper's 2-D ``[-1, 1]`` action onto
  mpe2's 5-dim continuous action;
* :class:`MPEParallelEnv`, a PettingZoo :class:`~pettingzoo.ParallelEnv` that
  drives a world and a scenario directly.

Why not mpe2's ``SimpleEnv``: it is an AEC environment (a parallel one would
be an ``aec_to_parallel`` conversion, which costs a Python round trip per
agent and per step), it registers scripted agents such as the prey as
PettingZoo agents, and it offers no hook for episode metrics. The scenarios
remain :class:`~mpe2._mpe_utils.scenario.BaseScenario` subclasses on mpe2's
``World``, ``Agent`` and ``Landmark``, and the action semantics are exactly
``SimpleEnv``'s continuous ones.
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from mpe2._mpe_utils.core import Agent, Entity, Landmark, World
from mpe2._mpe_utils.scenario import BaseScenario
from pettingzoo import ParallelEnv

__all__ = [
    "ClassicWorld",
    "LandmarkCaptureEnv",
    "LandmarkCaptureScenario",
    "MPEParallelEnv",
    "MPEScenario",
    "has_perfect_matching",
    "landmark_capture_2a2l",
    "landmark_capture_5a5l",
    "max_matching_size",
    "to_mpe_action",
]

#: Default force multiplier of mpe2's ``SimpleEnv`` (and of the original MPE)
#: for agents whose ``accel`` is ``None``.
DEFAULT_SENSITIVITY = 5.0


def to_mpe_action(actions: np.ndarray) -> np.ndarray:
    """Map 2-D actions in ``[-1, 1]`` onto mpe2's 5-dim continuous actions.

    mpe2 reads a continuous movement action as ``[noop, -x, +x, -y, +y]`` in
    ``[0, 1]`` and applies the force ``([+x] - [-x], [+y] - [-y]) * accel``.
    The paper's agents output a signed 2-D action; splitting each axis into
    its negative and positive part keeps the force identical to
    ``clip(action, -1, 1) * accel``.

    :param actions: array of shape ``(..., 2)``; values outside ``[-1, 1]``
        are clipped first.
    :return: array of shape ``(..., 5)``: ``[0, max(-ax, 0), max(ax, 0),
        max(-ay, 0), max(ay, 0)]``.
    """
    a = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
    if a.shape[-1] != 2:
        raise ValueError(f"expected actions of shape (..., 2), got {a.shape}")
    out = np.zeros(a.shape[:-1] + (5,), dtype=np.float64)
    out[..., 1] = np.maximum(-a[..., 0], 0.0)
    out[..., 2] = np.maximum(a[..., 0], 0.0)
    out[..., 3] = np.maximum(-a[..., 1], 0.0)
    out[..., 4] = np.maximum(a[..., 1], 0.0)
    return out


def mpe_action_to_force(mpe_actions: np.ndarray, accel: np.ndarray) -> np.ndarray:
    """Force of mpe2's continuous ``SimpleEnv._set_action`` for 5-dim actions.

    :param mpe_actions: array ``(n, 5)`` as built by :func:`to_mpe_action`.
    :param accel: array ``(n,)`` of force multipliers (``agent.accel``, or
        :data:`DEFAULT_SENSITIVITY` where that is ``None``).
    :return: array ``(n, 2)`` of forces.
    """
    u = np.stack(
        [mpe_actions[:, 2] - mpe_actions[:, 1], mpe_actions[:, 4] - mpe_actions[:, 3]],
        axis=1,
    )
    return u * accel[:, None]


def max_matching_size(adjacent: np.ndarray) -> int:
    """Size of a maximum bipartite matching (Kuhn's augmenting paths).

    :param adjacent: boolean array ``(n_left, n_right)``; ``adjacent[i, j]``
        says that left node ``i`` (a landmark) may be matched to right node
        ``j`` (an agent).
    :return: the largest number of left nodes that can each be given a
        distinct right node.
    """
    adjacent = np.asarray(adjacent, dtype=bool)
    n_left, n_right = adjacent.shape
    match_of_right = np.full(n_right, -1, dtype=np.int64)

    def augment(left: int, seen: np.ndarray) -> bool:
        for right in np.flatnonzero(adjacent[left]):
            if seen[right]:
                continue
            seen[right] = True
            if match_of_right[right] < 0 or augment(int(match_of_right[right]), seen):
                match_of_right[right] = left
                return True
        return False

    return sum(augment(left, np.zeros(n_right, dtype=bool)) for left in range(n_left))


def has_perfect_matching(adjacent: np.ndarray) -> bool:
    """Whether every left node (landmark) gets a distinct right node (agent).

    :param adjacent: boolean array ``(n_left, n_right)``, see
        :func:`max_matching_size`.
    """
    adjacent = np.asarray(adjacent, dtype=bool)
    return max_matching_size(adjacent) == adjacent.shape[0]


class ClassicWorld(World):
    """mpe2 world with a vectorised step in the original MPE's order.

    mpe2 moves an entity with its old velocity before adding the force of the
    step; the original MPE (used by the paper's reference implementation)
    damps the velocity, adds the force, clips the speed and then moves. This
    class restores that order so that an action acts on the position in the
    same step, and computes all pairwise contact forces with one numpy
    broadcast instead of mpe2's Python double loop. The contact model (a
    softplus penetration of margin ``contact_margin`` times
    ``contact_force``) is mpe2's.

    Scripted agents keep mpe2's convention: ``action_callback(agent, world)``
    returns an :class:`~mpe2._mpe_utils.core.Action` whose ``u`` is the force.
    Motor and communication noise are not modelled (no scenario here uses
    them), and agents are silent (``dim_c`` stays 0).

    :param bound: half-width of a square arena, or ``None`` for the open plane
        of mpe2. With a bound, an entity's centre is kept within
        ``bound - size`` on each axis (its rim touches the wall) and the
        velocity component pointing out of the arena is zeroed: a hard,
        inelastic wall. The reference used soft walls at the same place; a
        hard wall cannot be tunnelled through at high speed and needs no
        extra contact parameters.
    """

    def __init__(self, bound: float | None = None) -> None:
        super().__init__()
        if bound is not None and not bound > 0:
            raise ValueError(f"bound must be positive or None, got {bound!r}")
        self.bound = bound

    def step(self) -> None:
        """Advance the world by ``dt``: scripted actions, forces, integration."""
        for agent in self.scripted_agents:
            callback = agent.action_callback
            assert callback is not None
            agent.action = callback(agent, self)

        entities = self.entities
        pos = np.array([e.state.p_pos for e in entities], dtype=np.float64)
        vel = np.array([e.state.p_vel for e in entities], dtype=np.float64)
        force = np.zeros_like(pos)
        for i, agent in enumerate(self.agents):
            if agent.movable:
                force[i] += agent.action.u
        force += self.contact_forces(entities, pos)

        movable = np.array([e.movable for e in entities], dtype=bool)
        mass = np.array([e.mass for e in entities], dtype=np.float64)
        max_speed = np.array(
            [np.inf if e.max_speed is None else e.max_speed for e in entities], dtype=np.float64
        )
        new_vel = vel * (1.0 - self.damping) + force / mass[:, None] * self.dt
        speed = np.sqrt(np.sum(np.square(new_vel), axis=1))
        too_fast = speed > max_speed
        new_vel[too_fast] *= (max_speed[too_fast] / speed[too_fast])[:, None]
        new_pos = pos + new_vel * self.dt

        if self.bound is not None:
            size = np.array([e.size for e in entities], dtype=np.float64)
            limit = (self.bound - size)[:, None]
            above = new_pos > limit
            below = new_pos < -limit
            new_pos = np.clip(new_pos, -limit, limit)
            new_vel = np.where(above, np.minimum(new_vel, 0.0), new_vel)
            new_vel = np.where(below, np.maximum(new_vel, 0.0), new_vel)

        for i in np.flatnonzero(movable):
            entities[i].state.p_pos = new_pos[i]
            entities[i].state.p_vel = new_vel[i]

    def contact_forces(self, entities: list[Entity], pos: np.ndarray) -> np.ndarray:
        """Sum of mpe2's pairwise contact forces on each entity.

        :param entities: the world's entities, in ``self.entities`` order.
        :param pos: their positions, ``(n, 2)``.
        :return: forces ``(n, 2)``; zero for entities that do not collide or
            cannot move.
        """
        force = np.zeros_like(pos)
        colliders = np.flatnonzero([e.collide for e in entities])
        if colliders.size < 2:
            return force
        p = pos[colliders]
        size = np.array([entities[i].size for i in colliders], dtype=np.float64)
        delta = p[:, None, :] - p[None, :, :]
        dist = np.sqrt(np.sum(np.square(delta), axis=2))
        # Self-pairs (and exactly coincident entities, where the direction is
        # undefined) exert no force.
        dist[dist == 0.0] = np.inf
        dist_min = size[:, None] + size[None, :]
        k = self.contact_margin
        penetration = np.logaddexp(0.0, -(dist - dist_min) / k) * k
        pair_force = self.contact_force * delta / dist[:, :, None] * penetration[:, :, None]
        movable = np.array([entities[i].movable for i in colliders], dtype=bool)
        force[colliders] = np.where(movable[:, None], pair_force.sum(axis=1), 0.0)
        return force


class MPEScenario(BaseScenario, ABC):
    """mpe2 scenario with vectorised observations and rewards.

    Subclasses implement :meth:`observations` and :meth:`rewards` for all
    policy agents at once (one numpy computation over agents and landmarks);
    mpe2's per-agent :meth:`observation` and :meth:`reward` are derived from
    them so the scenario stays usable with mpe2 tooling.
    """

    @abstractmethod
    def observations(self, world: World) -> np.ndarray:
        """Observations of all policy agents, ``(n_agents, obs_dim)``."""

    @abstractmethod
    def rewards(self, world: World) -> tuple[np.ndarray, list[dict[str, Any]]]:
        """Rewards ``(n_agents,)`` of the current state and per-agent step infos."""

    def observation(self, agent: Agent, world: World) -> np.ndarray:
        return self.observations(world)[world.policy_agents.index(agent)]

    def reward(self, agent: Agent, world: World) -> float:
        return float(self.rewards(world)[0][world.policy_agents.index(agent)])


class MPEParallelEnv(ParallelEnv):
    """PettingZoo parallel environment over a :class:`ClassicWorld`.

    Policy agents (those without ``action_callback``) are the PettingZoo
    agents; scripted agents move through the world's physics only. Each agent
    acts with ``Box(-1, 1, (2,), float32)``, mapped through
    :func:`to_mpe_action` onto mpe2's continuous action. Episodes end by
    truncation after ``max_cycles`` steps (MPE tasks have no terminal state),
    and at that step every agent's info holds ``"episode_metrics"``.

    Team reward per step is ``team_reward_weight * sum(agent rewards)``.

    :param scenario: the scenario; it builds the world in ``make_world``.
    :param world: the world built by ``scenario``.
    :param max_cycles: episode length in steps.
    :param render_mode: ``None`` or ``"rgb_array"``.
    """

    metadata: dict[str, Any] = {
        "render_modes": ["rgb_array"],
        "render_fps": 10,
        "is_parallelizable": True,
        "name": "mpe_parallel",
    }

    #: Weight that turns the sum of agent rewards into the team reward.
    team_reward_weight: float = 1.0

    #: Side of the square ``rgb_array`` frame in pixels.
    frame_size: int = 700

    def __init__(
        self,
        scenario: MPEScenario,
        world: World,
        max_cycles: int,
        render_mode: str | None = None,
    ) -> None:
        super().__init__()
        if int(max_cycles) != max_cycles or max_cycles < 1:
            raise ValueError(f"max_cycles must be a positive integer, got {max_cycles!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.scenario = scenario
        self.world = world
        self.max_cycles = int(max_cycles)
        self.render_mode = render_mode
        self.np_random, _ = seeding.np_random(None)
        self.scenario.reset_world(self.world, self.np_random)

        self._policy_agents = list(self.world.policy_agents)
        self.possible_agents = [agent.name for agent in self._policy_agents]
        if len(set(self.possible_agents)) != len(self.possible_agents):
            raise ValueError(f"agent names must be unique, got {self.possible_agents}")
        self.agents: list[str] = []
        obs_dim = self.scenario.observations(self.world).shape[1]
        self.observation_spaces = {
            name: spaces.Box(-np.inf, np.inf, shape=(obs_dim,), dtype=np.float32)
            for name in self.possible_agents
        }
        self.action_spaces = {
            name: spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32) for name in self.possible_agents
        }
        self.state_space = spaces.Box(
            -np.inf, np.inf, shape=(obs_dim * len(self.possible_agents),), dtype=np.float32
        )
        self._accel = np.array(
            [DEFAULT_SENSITIVITY if a.accel is None else a.accel for a in self._policy_agents],
            dtype=np.float64,
        )
        self.steps = 0
        self._screen: Any = None

    # -- PettingZoo API ----------------------------------------------------

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self.action_spaces[agent]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        if seed is not None:
            self.np_random, _ = seeding.np_random(seed)
        self.scenario.reset_world(self.world, self.np_random)
        self.agents = self.possible_agents[:]
        self.steps = 0
        self._reset_metrics()
        obs = self.scenario.observations(self.world).astype(np.float32)
        return {name: obs[i] for i, name in enumerate(self.agents)}, {name: {} for name in self.agents}

    def step(
        self, actions: dict[str, Any]
    ) -> tuple[
        dict[str, np.ndarray],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        if not self.agents:
            raise RuntimeError("the episode is over (no live agents): call reset() before step()")
        missing = [name for name in self.agents if name not in actions]
        if missing:
            raise ValueError(f"actions are missing for agents {missing}; live agents: {self.agents}")
        act = np.stack([np.asarray(actions[name], dtype=np.float64).reshape(-1) for name in self.agents])
        if act.shape[1] != 2:
            raise ValueError(f"each action must have 2 values (x, y force), got shape {act.shape[1:]}")
        force = mpe_action_to_force(to_mpe_action(act), self._accel)
        for agent, u in zip(self._policy_agents, force, strict=True):
            agent.action.u = u
            agent.action.c = np.zeros(self.world.dim_c)

        self.world.step()
        rewards, infos = self.scenario.rewards(self.world)
        self._update_metrics(infos)
        self._after_rewards(infos)
        self.steps += 1

        truncated = self.steps >= self.max_cycles
        names = self.agents
        obs = self.scenario.observations(self.world).astype(np.float32)
        observations = {name: obs[i] for i, name in enumerate(names)}
        reward_dict = {name: float(rewards[i]) for i, name in enumerate(names)}
        terminations = {name: False for name in names}
        truncations = {name: truncated for name in names}
        info_dict = {name: dict(infos[i]) for i, name in enumerate(names)}
        if truncated:
            metrics = self._episode_metrics()
            for info in info_dict.values():
                info["episode_metrics"] = dict(metrics)
            self.agents = []
        return observations, reward_dict, terminations, truncations, info_dict

    def state(self) -> np.ndarray:
        """Concatenated observations of all agents (as mpe2's ``SimpleEnv``)."""
        return self.scenario.observations(self.world).astype(np.float32).reshape(-1)

    def render(self) -> np.ndarray | None:
        """Draw the world; an ``(H, W, 3)`` ``uint8`` frame in ``rgb_array`` mode."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        import pygame

        if self._screen is None:
            self._screen = pygame.Surface((self.frame_size, self.frame_size))
        screen = self._screen
        screen.fill((255, 255, 255))
        cam = self._camera_range()
        half = self.frame_size / 2

        def to_px(xy: np.ndarray) -> tuple[float, float]:
            return (half + xy[0] / cam * half, half - xy[1] / cam * half)

        self._draw_background(screen, to_px, half / cam)
        for entity in self._draw_order():
            x, y = to_px(entity.state.p_pos)
            radius = max(entity.size * half / cam, 1.0)
            color = tuple(int(c) for c in np.clip(entity.color * 255, 0, 255))
            pygame.draw.circle(screen, color, (x, y), radius)
            pygame.draw.circle(screen, (0, 0, 0), (x, y), radius, 1)
        frame = pygame.surfarray.array3d(screen)
        return np.ascontiguousarray(np.transpose(frame, (1, 0, 2)), dtype=np.uint8)

    def close(self) -> None:
        self._screen = None

    # -- hooks for subclasses ----------------------------------------------

    def _camera_range(self) -> float:
        """Half-width of the rendered square in world units."""
        extent = max(float(np.max(np.abs(e.state.p_pos))) + e.size for e in self.world.entities)
        return max(1.0, extent * 1.05)

    def _draw_order(self) -> list[Entity]:
        """Entities in drawing order (landmarks below agents)."""
        return list(self.world.landmarks) + list(self.world.agents)

    def _draw_background(self, screen: Any, to_px: Any, px_per_unit: float) -> None:
        """Draw scenario decorations below the entities (nothing by default)."""

    def _reset_metrics(self) -> None:
        """Clear the episode accumulators."""

    def _update_metrics(self, infos: list[dict[str, Any]]) -> None:
        """Accumulate one step's infos into the episode metrics."""

    def _after_rewards(self, infos: list[dict[str, Any]]) -> None:
        """Change the world after rewards are computed (e.g. respawn)."""

    def _episode_metrics(self) -> dict[str, float]:
        """Metrics reported at the episode's last step."""
        return {}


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
        if int(n_agents) != n_agents or n_agents < 1:
            raise ValueError(f"n_agents must be a positive integer, got {n_agents!r}")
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
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        self.n_agents = int(n_agents)
        self.landmark_layout = landmark_layout
        self.agent_size = float(agent_size)
        self.landmark_size = float(landmark_size)
        self.success_radius = float(success_radius)
        self.capture_threshold = float(capture_threshold)
        self.reward_scale = float(reward_scale)
        self.circle_radius = float(circle_radius)

    def make_world(self) -> ClassicWorld:
        world = ClassicWorld(bound=None)
        world.agents = []
        for i in range(self.n_agents):
            agent = Agent()
            agent.name = f"agent_{i}"
            agent.collide = True
            agent.silent = True
            agent.size = self.agent_size
            agent.color = np.array([0.25, 0.25, 0.75])
            world.agents.append(agent)
        world.landmarks = []
        for i in range(self.n_agents):
            landmark = Landmark()
            landmark.name = f"landmark_{i}"
            landmark.collide = False
            landmark.movable = False
            landmark.size = self.landmark_size
            landmark.color = np.array([0.75, 0.25, 0.25])
            world.landmarks.append(landmark)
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
    team_reward_weight: float = 1.0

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


def landmark_capture_2a2l(
    success_radius: float = 0.10, max_cycles: int = 50, render_mode: str | None = None, **kwargs: Any
) -> LandmarkCaptureEnv:
    """``LandmarkCapture-2A2L-v0``: 2 agents (size 0.2), 2 random landmarks."""
    return LandmarkCaptureEnv(
        n_agents=2,
        max_cycles=max_cycles,
        render_mode=render_mode,
        **{
            "landmark_layout": "random",
            "agent_size": 0.2,
            "landmark_size": 0.05,
            "success_radius": success_radius,
            **kwargs,
        },
    )


def landmark_capture_5a5l(
    success_radius: float = 0.10, max_cycles: int = 50, render_mode: str | None = None, **kwargs: Any
) -> LandmarkCaptureEnv:
    """``LandmarkCapture-5A5L-v0``: 5 agents (size 0.15), 5 landmarks fixed on a circle of radius 0.5."""
    return LandmarkCaptureEnv(
        n_agents=5,
        max_cycles=max_cycles,
        render_mode=render_mode,
        **{
            "landmark_layout": "circle",
            "agent_size": 0.15,
            "landmark_size": 0.05,
            "success_radius": success_radius,
            "circle_radius": 0.5,
            **kwargs,
        },
    )
