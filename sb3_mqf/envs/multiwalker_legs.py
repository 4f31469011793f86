"""Multiwalker with each walker split into two leg agents (2A1W, 4A2W).

PettingZoo's ``sisl.multiwalker_v9`` makes each bipedal walker one agent
with a 4-D action ``[hip1, knee1, hip2, knee2]`` and a 31-dim observation.
The paper (section 4.1, "Multi-Walker Environment") splits every walker into
two agents, one per leg, so that the legs of one walker must coordinate as
well as the walkers.

This environment drives multiwalker_v9's simulator
(:class:`pettingzoo.sisl.multiwalker.multiwalker_base.MultiWalkerEnv`, the
object inside ``multiwalker_v9.parallel_env``) directly rather than through
its AEC and ``aec_to_parallel`` layers, for two reasons: those layers report
the ``max_cycles`` cut as a *termination* (an algorithm would then not
bootstrap through a time limit), and they add a Python round trip per walker
and per step. The physics, rewards and end conditions are multiwalker_v9's.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
from pettingzoo.sisl.multiwalker.multiwalker_base import (  # noqa: E402
    FPS,
    VIEWPORT_H,
    VIEWPORT_W,
    MultiWalkerEnv,
)

from sb3_mqf.envs.scenario_env import ScenarioEnv, StepReturn, check_positive_int, finite_number  # noqa: E402

__all__ = ["LEG_OBS_INDICES", "MultiWalkerLegsEnv", "multiwalker_legs_2a1w", "multiwalker_legs_4a2w"]

#: Walker observation indices seen by each leg: the walker's global part
#: (0 hull angle, 1 hull angular velocity, 2-3 hull velocity x/y, 30 package
#: angle) then the leg's own part (hip angle, hip speed, knee angle, knee
#: speed, ground contact): leg 0 = walker indices 4-8, leg 1 = 9-13.
LEG_OBS_INDICES = np.array(
    [
        [0, 1, 2, 3, 30, 4, 5, 6, 7, 8],
        [0, 1, 2, 3, 30, 9, 10, 11, 12, 13],
    ],
    dtype=np.int64,
)


class MultiWalkerLegsEnv(ScenarioEnv):
    """Multiwalker where every leg is an agent.

    Agents ``walker_{w}_leg_{l}`` (``l`` 0 or 1, leg ``l`` of walker ``w``)
    act with ``Box(-1, 1, (2,), float32)`` = (hip torque, knee torque) and
    observe the 10 values of :data:`LEG_OBS_INDICES`. Both legs of a walker
    receive that walker's reward, termination and truncation.

    Episodes terminate when a walker falls, the package falls or moves back
    past the start, or the package reaches the end of the terrain (all
    multiwalker_v9's rules, with ``terminate_on_fall``: one fall ends the
    episode for everybody); they are truncated after ``max_cycles`` steps.

    Terrain length: 30 by default. The paper's table lists 100, but the
    reference runs (``tl-30`` in their names) used 30, and only 30 matches
    the paper's reported returns: the forward reward is
    ``forward_reward * 130 / 30`` per unit of package travel, so carrying
    the package to the end earns about 101 per walker-team with terrain 30
    (paper: MQF 94.6 on 2A1W, 91.3 on 4A2W) and about 800 with terrain 100.

    Reported team return per step: ``team_return_weight * sum(agent rewards)``
    with ``team_return_weight = 0.5``: each walker's reward is carried by its two
    legs, and the paper reports the sum over walkers. Team-reward learners
    (MQF, CQF, ...) train on the plain sum over legs, as the paper and the
    authors' code (``R_total = Rs.sum(...)``) do.

    Episode metrics (in every agent's info at the step where the episode
    ends, under ``"episode_metrics"``): ``{"balanced": 1.0 if no walker fell
    and the package was not dropped else 0.0, "fell": 1.0 if a walker
    fell else 0.0}``. Per-step infos carry ``fell`` and ``package_dropped``
    (booleans, for the leg's walker and the package).

    :param n_walkers: number of walkers (2 agents each).
    :param terrain_length: terrain length in terrain steps.
    :param max_cycles: episode length limit (a truncation).
    :param forward_reward: reward per unit of package progress (scaled by
        130 / 30 inside multiwalker).
    :param position_noise: noise on neighbour/package positions.
    :param angle_noise: noise on the package angle.
    :param shared_reward: multiwalker's reward sharing between walkers.
    :param terminate_reward: reward to every walker when the episode fails.
    :param fall_reward: extra reward of a walker that falls.
    :param vary_start: give every episode its own start. multiwalker rebuilds its
        walkers at each reset with the seed of the last seeded reset, so the random
        push a walker gets at the start is the same in every episode until the next
        seeded reset (the terrain does change). ``False`` keeps that (the paper's
        runs had it); ``True`` draws each unseeded reset's walker seed from the
        env's generator, so one seed still fixes every episode.
    :param render_mode: ``None`` or ``"rgb_array"``.
    """

    metadata: dict[str, Any] = {**ScenarioEnv.metadata, "render_fps": FPS, "name": "multiwalker_legs"}
    action_meaning = "hip, knee"

    #: Each walker's reward is carried by two legs: the reported team return halves the sum over legs.
    team_return_weight: float = 0.5

    def __init__(
        self,
        n_walkers: int = 1,
        terrain_length: int = 30,
        max_cycles: int = 500,
        forward_reward: float = 5.0,
        position_noise: float = 0.0,
        angle_noise: float = 0.0,
        shared_reward: bool = False,
        terminate_reward: float = -100.0,
        fall_reward: float = -10.0,
        vary_start: bool = False,
        render_mode: str | None = None,
    ) -> None:
        super().__init__()
        self.n_walkers = check_positive_int("n_walkers", n_walkers)
        # The start pad is 20 terrain steps and the goal is 10 before the end.
        if not finite_number(terrain_length) or int(terrain_length) != terrain_length or terrain_length < 25:
            raise ValueError(f"terrain_length must be an integer >= 25, got {terrain_length!r}")
        self.max_cycles = check_positive_int("max_cycles", max_cycles)
        if not all(finite_number(n) and n >= 0 for n in (position_noise, angle_noise)):
            raise ValueError(
                f"noise levels must be non-negative numbers, got position_noise={position_noise!r}, angle_noise={angle_noise!r}"
            )
        self._check_render_mode(render_mode)
        self.terrain_length = int(terrain_length)
        self.vary_start = bool(vary_start)
        self.render_mode = render_mode
        self.walker_env = MultiWalkerEnv(
            n_walkers=self.n_walkers,
            position_noise=position_noise,
            angle_noise=angle_noise,
            forward_reward=forward_reward,
            terminate_reward=terminate_reward,
            fall_reward=fall_reward,
            shared_reward=shared_reward,
            terminate_on_fall=True,
            remove_on_fall=True,
            terrain_length=self.terrain_length,
            max_cycles=self.max_cycles,
            render_mode=render_mode,
        )
        self._set_agents(
            [f"walker_{w}_leg_{leg}" for w in range(self.n_walkers) for leg in range(2)],
            LEG_OBS_INDICES.shape[1],
        )
        self.state_space = self.walker_env.state_space
        self.steps = 0
        self._fell = False
        self._dropped = False

    # -- PettingZoo API ------------------------------------------------------

    @staticmethod
    def split_observations(walker_obs: np.ndarray) -> np.ndarray:
        """Leg observations ``(n_walkers, 2, 10)`` from walker observations ``(n_walkers, 31)``."""
        return np.asarray(walker_obs, dtype=np.float32)[:, LEG_OBS_INDICES]

    def _observations(self) -> dict[str, np.ndarray]:
        walker_obs = np.stack([np.asarray(o, dtype=np.float32) for o in self.walker_env.last_obs])
        legs = self.split_observations(walker_obs).reshape(2 * self.n_walkers, -1)
        return {name: legs[i] for i, name in enumerate(self.possible_agents)}

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        if seed is not None:
            self.walker_env._seed(seed=seed)
        elif self.vary_start:  # reset() seeds the new walkers with seed_val
            self.walker_env.seed_val = int(self.walker_env.np_random.integers(2**31 - 1))
        self.walker_env.reset()
        self.agents = self.possible_agents[:]
        self.steps = 0
        self._fell = False
        self._dropped = False
        return self._observations(), {name: {} for name in self.agents}

    def step(self, actions: dict[str, Any]) -> StepReturn:
        # a live episode has all agents (a fall ends it for everybody), in possible_agents order
        leg_actions = self._stack_actions(actions, np.float32)
        # Leg l of walker w drives columns (2l, 2l + 1), its (hip, knee), of the walker's 4-D action.
        walker_actions = np.clip(leg_actions, -1.0, 1.0).reshape(self.n_walkers, 4)
        for w in range(self.n_walkers):
            self.walker_env.step(walker_actions[w], w, w == self.n_walkers - 1)
        self.steps += 1

        env = self.walker_env
        fallen = np.asarray(env.fallen_walkers, dtype=bool)
        dropped = bool(env.game_over or env.package.position.x < 0)
        self._fell = self._fell or bool(fallen.any())
        self._dropped = self._dropped or dropped
        walker_rewards = np.asarray(env.last_rewards, dtype=np.float64)
        walker_done = np.asarray(env.last_dones, dtype=bool)
        truncated = self.steps >= self.max_cycles

        observations = self._observations()
        rewards: dict[str, float] = {}
        terminations: dict[str, bool] = {}
        truncations: dict[str, bool] = {}
        infos: dict[str, dict[str, Any]] = {}
        for i, name in enumerate(self.possible_agents):
            w = i // 2
            rewards[name] = float(walker_rewards[w])
            terminations[name] = bool(walker_done[w])
            truncations[name] = bool(truncated and not walker_done[w])
            infos[name] = {"fell": bool(fallen[w]), "package_dropped": dropped}
        ended = [name for name in self.agents if terminations[name] or truncations[name]]
        if ended:
            # multiwalker ends all walkers together (terminate_on_fall, shared
            # package, shared clock), so the episode is over for everybody.
            metrics = {
                "balanced": float(not (self._fell or self._dropped)),
                "fell": float(self._fell),
            }
            for info in infos.values():
                info["episode_metrics"] = dict(metrics)
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        """multiwalker's global state: walkers' 24 body values and the package pose.

        :raises RuntimeError: after a fall, when multiwalker has removed the
            fallen walker's body and the state is undefined.
        """
        if any(walker.hull is None for walker in self.walker_env.walkers):
            raise RuntimeError("state() is undefined after a walker fell (its body is removed): call reset()")
        return self.walker_env.state()

    def render(self) -> np.ndarray | None:
        """An ``(H, W, 3)`` ``uint8`` frame in ``rgb_array`` mode; never opens a window."""
        if not self._can_render():
            return None
        import pygame

        env = self.walker_env
        if env.screen is None:
            # multiwalker opens a display window for its screen; an off-screen
            # surface of the same size gives the same frame without one.
            env.screen = pygame.Surface((VIEWPORT_W, VIEWPORT_H))
        frame = env.render()
        return np.ascontiguousarray(frame, dtype=np.uint8)

    def close(self) -> None:
        # multiwalker's close() calls pygame.quit() when it has a screen,
        # which would tear down pygame for every other environment in the
        # process; dropping the off-screen surface is enough.
        self.walker_env.screen = None


def multiwalker_legs_2a1w(**kwargs: Any) -> MultiWalkerLegsEnv:
    """``MultiWalkerLegs-2A1W-v0``: one walker, two leg agents."""
    return MultiWalkerLegsEnv(n_walkers=1, **kwargs)


def multiwalker_legs_4a2w(**kwargs: Any) -> MultiWalkerLegsEnv:
    """``MultiWalkerLegs-4A2W-v0``: two walkers, four leg agents."""
    return MultiWalkerLegsEnv(n_walkers=2, **kwargs)
