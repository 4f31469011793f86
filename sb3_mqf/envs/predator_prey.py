"""Predator-prey (S-PP and IC-PP) on mpe2's particle-world core.

Three learning predators chase one scripted prey among two obstacle
landmarks in a walled arena (paper section 4.1, "Predator-Prey", adapted from
MPE's ``simple_tag``). Only the predators are PettingZoo agents: the prey is
an mpe2 agent with an ``action_callback`` (a scripted agent), so it lives in
``world.agents`` for the physics but not in ``world.policy_agents``, which is
what :class:`~sb3_mqf.envs.mpe.MPEParallelEnv` exposes.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from mpe2._mpe_utils.core import Action, Agent, Landmark, World

from sb3_mqf.envs.mpe import ClassicWorld, MPEParallelEnv, MPEScenario, make_entity
from sb3_mqf.envs.scenario_env import check_positive_int, finite_number

__all__ = [
    "PredatorPreyEnv",
    "PredatorPreyScenario",
    "predator_prey_icpp",
    "predator_prey_spp",
]

VARIANTS = ("spp", "icpp")


class PredatorPreyScenario(MPEScenario):
    """Three predators, one scripted prey, two obstacles, a walled arena.

    Entities (sizes, speeds and start areas of the reference):

    * predators ``predator_0..2``: size 0.075, accel 3, max speed 1.0,
      start uniform in ``[-1, 1]^2``, clipped into the arena (where the
      reference's walls would push them within a few steps);
    * prey: size 0.05, max speed 1.3, start uniform in ``[-0.8, 0.8]^2``;
    * two landmarks: size 0.2, collide, fixed, uniform in ``[-0.9, 0.9]^2``.

    Prey policy (the reference heuristic): sample ``n_prey_samples`` points
    uniformly in the unit disk around the prey, reject those whose straight
    path (checked at 5 evenly spaced waypoints) leaves ``|x| > 0.9`` on an
    axis or passes within collision distance of a predator, and move towards
    the one that maximises the summed distance to the predators; the chosen
    offset itself is the force (so the prey's force has norm at most 1). If
    every sample is rejected the prey applies no force. The samples are one
    numpy batch drawn from the environment's ``np_random``.

    Predator reward per step: ``-distance_penalty * distance to the prey``,
    plus ``capture_reward``

    * S-PP: to each predator colliding with the prey, when at least 2
      predators collide with it;
    * IC-PP: when at least one predator collides with the prey, to every
      predator that collides with it or has it within ``view_radius``.

    A *capture* is a step at which the bonus is paid (S-PP: 2 or more
    colliding predators; IC-PP: 1 or more). After a capture the prey
    respawns with the reference's timing: the step that pays the bonus leaves
    it where it was caught (that step's observations show it there, velocity
    unchanged) and marks a respawn as pending (:attr:`respawn_pending`); at
    the start of the next step, inside the prey's own move (its
    ``action_callback``, :meth:`prey_move`), it is placed uniformly in
    ``[-0.8, 0.8]^2`` keeping its velocity, plans its flight from there, and
    the physics step proceeds. The next step's reward is therefore computed
    at the new place, so one capture is never paid twice. ``reset_world``
    clears a pending respawn. A *3-predator capture* is a
    capture in which all 3 predators are paid: in S-PP all 3 collide, in IC-PP
    all 3 collide or see the prey (the reference logs the paid predators of
    each capture).

    Collision means centre distance strictly below the sum of radii.

    Predator observation (16): own velocity (2), own position (2), relative
    positions of the 2 landmarks (4), of the 2 other predators (4) and of the
    prey (2), and the prey's velocity (2).

    :param variant: ``"spp"`` or ``"icpp"``.
    :param view_radius: IC-PP view radius of a predator.
    :param capture_reward: bonus per paid predator.
    :param distance_penalty: weight of the distance-to-prey penalty.
    :param arena_bound: half-width of the square arena (hard walls).
    :param n_prey_samples: candidate points of the prey's heuristic.
    """

    n_predators = 3
    n_landmarks = 2
    #: Waypoints checked along each candidate path of the prey.
    n_waypoints = 5
    #: The prey rejects candidate paths leaving ``|x| > prey_limit``.
    prey_limit = 0.9
    #: Respawn and start area of the prey.
    prey_spawn = 0.8

    def __init__(
        self,
        variant: str = "spp",
        view_radius: float = 0.5,
        capture_reward: float = 10.0,
        distance_penalty: float = 0.1,
        arena_bound: float = 0.95,
        n_prey_samples: int = 100,
    ) -> None:
        if variant not in VARIANTS:
            raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}")
        if not (finite_number(view_radius) and view_radius >= 0):
            raise ValueError(f"view_radius must be a non-negative number, got {view_radius!r}")
        if not finite_number(capture_reward):
            raise ValueError(f"capture_reward must be finite, got {capture_reward!r}")
        if not (finite_number(distance_penalty) and distance_penalty >= 0):
            raise ValueError(f"distance_penalty must be a non-negative number, got {distance_penalty!r}")
        if not (finite_number(arena_bound) and arena_bound > self.prey_spawn + 0.05):
            raise ValueError(
                f"arena_bound must exceed the prey's spawn area ({self.prey_spawn}) plus its size, got {arena_bound!r}"
            )
        self.n_prey_samples = check_positive_int("n_prey_samples", n_prey_samples)
        self.variant = variant
        self.view_radius = float(view_radius)
        self.capture_reward = float(capture_reward)
        self.distance_penalty = float(distance_penalty)
        self.arena_bound = float(arena_bound)
        self.np_random: np.random.Generator = np.random.default_rng()
        #: Whether the prey is to respawn at the start of the next step.
        self.respawn_pending = False

    # -- world ---------------------------------------------------------------

    def make_world(self) -> ClassicWorld:
        world = ClassicWorld(bound=self.arena_bound)
        predators = [
            make_entity(
                Agent,
                f"predator_{i}",
                collide=True,
                silent=True,
                size=0.075,
                accel=3.0,
                max_speed=1.0,
                color=np.array([0.95 - 0.3 * i, 0.05 + 0.3 * i, 0.05 + 0.3 * i]),
            )
            for i in range(self.n_predators)
        ]
        prey = make_entity(
            Agent,
            "prey",
            collide=True,
            silent=True,
            size=0.05,
            max_speed=1.3,
            color=np.array([0.35, 0.85, 0.35]),
            action_callback=self.prey_move,
        )
        world.agents = [*predators, prey]
        world.landmarks = [
            make_entity(
                Landmark,
                f"landmark_{i}",
                collide=True,
                movable=False,
                size=0.2,
                color=np.array([0.25, 0.25, 0.25]),
            )
            for i in range(self.n_landmarks)
        ]
        return world

    def reset_world(self, world: World, np_random: np.random.Generator) -> None:
        self.np_random = np_random
        self.respawn_pending = False
        for agent in world.agents:
            if agent.action_callback is None:
                limit = self.arena_bound - agent.size
                agent.state.p_pos = np.clip(np_random.uniform(-1.0, 1.0, world.dim_p), -limit, limit)
            else:
                agent.state.p_pos = np_random.uniform(-self.prey_spawn, self.prey_spawn, world.dim_p)
            agent.state.p_vel = np.zeros(world.dim_p)
            agent.state.c = np.zeros(world.dim_c)
        for landmark in world.landmarks:
            landmark.state.p_pos = np_random.uniform(-0.9, 0.9, world.dim_p)
            landmark.state.p_vel = np.zeros(world.dim_p)

    @staticmethod
    def predators(world: World) -> list[Agent]:
        return world.policy_agents

    @staticmethod
    def prey(world: World) -> Agent:
        return world.scripted_agents[0]

    def respawn_prey(self, world: World) -> None:
        """Put the prey uniformly in ``[-0.8, 0.8]^2``; its velocity is kept."""
        prey = self.prey(world)
        prey.state.p_pos = self.np_random.uniform(-self.prey_spawn, self.prey_spawn, world.dim_p)

    # -- prey policy ---------------------------------------------------------

    def prey_move(self, prey: Agent, world: World) -> Action:
        """The prey's ``action_callback``: a pending respawn first, then :meth:`prey_policy`.

        :class:`~sb3_mqf.envs.mpe.ClassicWorld` calls it at the start of its
        step, before it reads the positions it integrates, so a respawned prey
        moves (and collides) from its new place in this very step.
        """
        if self.respawn_pending:
            self.respawn_pending = False
            self.respawn_prey(world)
        return self.prey_policy(prey, world)

    def prey_policy(self, prey: Agent, world: World) -> Action:
        """Flee to the reachable sampled point farthest (summed) from the predators."""
        n = self.n_prey_samples
        length = np.sqrt(self.np_random.uniform(0.0, 1.0, n))
        angle = 2.0 * np.pi * self.np_random.uniform(0.0, 1.0, n)
        offsets = length[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1)  # (n, 2)
        fractions = np.arange(1, self.n_waypoints + 1) / self.n_waypoints
        waypoints = prey.state.p_pos + fractions[:, None, None] * offsets[None, :, :]  # (w, n, 2)

        out_of_bounds = (np.abs(waypoints) > self.prey_limit).any(axis=(0, 2))
        predators = self.predators(world)
        pred_pos = np.array([p.state.p_pos for p in predators])  # (k, 2)
        pred_size = np.array([p.size for p in predators])
        gaps = np.sqrt(
            np.sum(np.square(waypoints[:, :, None, :] - pred_pos[None, None, :, :]), axis=3)
        )  # (w, n, k)
        hits = (gaps < pred_size + prey.size).any(axis=(0, 2))
        scores = gaps[-1].sum(axis=1)
        valid = ~(out_of_bounds | hits)

        action = Action()
        action.c = np.zeros(world.dim_c)
        if valid.any():
            best = np.flatnonzero(valid)[np.argmax(scores[valid])]
            action.u = offsets[best].copy()
        else:
            action.u = np.zeros(world.dim_p)
        return action

    # -- observations and rewards -------------------------------------------

    def observations(self, world: World) -> np.ndarray:
        predators = self.predators(world)
        prey = self.prey(world)
        pos = np.array([p.state.p_pos for p in predators])  # (3, 2)
        vel = np.array([p.state.p_vel for p in predators])
        landmark_pos = np.array([lm.state.p_pos for lm in world.landmarks])
        k = len(predators)
        rel_landmarks = (landmark_pos[None, :, :] - pos[:, None, :]).reshape(k, -1)
        rel_all = pos[None, :, :] - pos[:, None, :]  # [i, j] = pos_j - pos_i
        others = ~np.eye(k, dtype=bool)
        rel_others = rel_all[others].reshape(k, -1)
        rel_prey = prey.state.p_pos[None, :] - pos
        prey_vel = np.broadcast_to(prey.state.p_vel, (k, 2))
        return np.concatenate([vel, pos, rel_landmarks, rel_others, rel_prey, prey_vel], axis=1)

    def rewards(self, world: World) -> tuple[np.ndarray, list[dict[str, Any]]]:
        predators = self.predators(world)
        prey = self.prey(world)
        pos = np.array([p.state.p_pos for p in predators])
        size = np.array([p.size for p in predators])
        dist = np.sqrt(np.sum(np.square(pos - prey.state.p_pos), axis=1))
        colliding = dist < size + prey.size
        n_colliding = int(colliding.sum())
        if self.variant == "spp":
            captured = n_colliding >= 2
            paid = colliding & captured
        else:
            captured = n_colliding >= 1
            paid = (colliding | (dist <= self.view_radius)) & captured
        rewards = -self.distance_penalty * dist + self.capture_reward * paid
        capture_3 = bool(captured and paid.all())
        infos = [
            {
                "prey_distance": float(dist[i]),
                "colliding": bool(colliding[i]),
                "capture": bool(captured),
                "capture_3": capture_3,
            }
            for i in range(len(predators))
        ]
        return rewards, infos


class PredatorPreyEnv(MPEParallelEnv):
    """Predator-prey (S-PP or IC-PP) as a PettingZoo parallel environment.

    Agents ``predator_0..2`` act with ``Box(-1, 1, (2,), float32)`` (force
    ``action * 3``) and observe 16 values (see :class:`PredatorPreyScenario`);
    the prey is scripted and not an agent. Episodes are truncated after
    ``max_cycles`` steps (50 in the paper) and never terminate.

    The arena: mpe2 has no walls, so :class:`ClassicWorld` clips every
    entity's centre to ``arena_bound - size`` and zeroes the outward velocity
    (the reference had soft walls whose faces sit at ``+-0.95``).

    Episode metrics (in every agent's info at the last step, under
    ``"episode_metrics"``): ``{"captures": captures in the episode,
    "captures_3": captures paying all 3 predators}``. Per-step infos carry
    ``prey_distance``, ``colliding``, ``capture`` and ``capture_3``.

    :param variant: ``"spp"`` or ``"icpp"``.
    :param max_cycles: episode length.
    :param render_mode: ``None`` or ``"rgb_array"``.
    :param scenario_kwargs: passed to :class:`PredatorPreyScenario`
        (``view_radius``, ``capture_reward``, ``distance_penalty``,
        ``arena_bound``, ``n_prey_samples``).
    """

    metadata: dict[str, Any] = {**MPEParallelEnv.metadata, "name": "predator_prey"}

    def __init__(
        self,
        variant: str = "spp",
        max_cycles: int = 50,
        render_mode: str | None = None,
        **scenario_kwargs: Any,
    ) -> None:
        scenario = PredatorPreyScenario(variant, **scenario_kwargs)
        super().__init__(scenario, scenario.make_world(), max_cycles, render_mode)
        self.scenario: PredatorPreyScenario = scenario
        self._captures = 0
        self._captures_3 = 0

    def _reset_metrics(self) -> None:
        self._captures = 0
        self._captures_3 = 0

    def _update_metrics(self, infos: list[dict[str, Any]]) -> None:
        if infos[0]["capture"]:
            self._captures += 1
            self._captures_3 += int(infos[0]["capture_3"])

    def _after_rewards(self, infos: list[dict[str, Any]]) -> None:
        # The prey stays where it was caught for this step's observations and
        # respawns at the start of the next step (PredatorPreyScenario.prey_move).
        if infos[0]["capture"]:
            self.scenario.respawn_pending = True

    def _episode_metrics(self) -> dict[str, float]:
        return {"captures": float(self._captures), "captures_3": float(self._captures_3)}

    def _camera_range(self) -> float:
        return 1.0

    def _draw_background(self, screen: Any, to_px: Any, px_per_unit: float) -> None:
        import pygame

        b = self.scenario.arena_bound
        left, top = to_px(np.array([-b, b]))
        side = 2 * b * px_per_unit
        pygame.draw.rect(screen, (0, 0, 0), pygame.Rect(left, top, side, side), 2)
        if self.scenario.variant == "icpp":
            for predator in self.world.policy_agents:
                pygame.draw.circle(
                    screen,
                    (200, 200, 200),
                    to_px(predator.state.p_pos),
                    self.scenario.view_radius * px_per_unit,
                    1,
                )


def predator_prey_spp(max_cycles: int = 50, render_mode: str | None = None, **kwargs: Any) -> PredatorPreyEnv:
    """``PredatorPrey-SPP-v0``: standard predator-prey (2+ colliding predators are paid)."""
    return PredatorPreyEnv("spp", max_cycles=max_cycles, render_mode=render_mode, **kwargs)


def predator_prey_icpp(
    max_cycles: int = 50, render_mode: str | None = None, **kwargs: Any
) -> PredatorPreyEnv:
    """``PredatorPrey-ICPP-v0``: increased-cooperation predator-prey (colliding or viewing predators are paid)."""
    return PredatorPreyEnv("icpp", max_cycles=max_cycles, render_mode=render_mode, **kwargs)
