"""Tests of the six paper scenarios (sb3_mqf.envs)."""

from __future__ import annotations

import itertools
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mpe2._mpe_utils.core import World
from pettingzoo.test import parallel_api_test, parallel_seed_test

from sb3_mqf.envs import ENV_IDS, make_env
from sb3_mqf.envs.landmark_capture import LandmarkCaptureEnv, has_perfect_matching, max_matching_size
from sb3_mqf.envs.mpe import mpe_action_to_force, to_mpe_action
from sb3_mqf.envs.multiwalker_legs import LEG_OBS_INDICES, MultiWalkerLegsEnv
from sb3_mqf.envs.predator_prey import PredatorPreyEnv

EXPECTED = {
    # id: (n agents, observation size, team_return_weight)
    "LandmarkCapture-2A2L-v0": (2, 6, 1.0),
    "LandmarkCapture-5A5L-v0": (5, 12, 1.0),
    "PredatorPrey-SPP-v0": (3, 16, 1.0),
    "PredatorPrey-ICPP-v0": (3, 16, 1.0),
    "MultiWalkerLegs-2A1W-v0": (2, 10, 0.5),
    "MultiWalkerLegs-4A2W-v0": (4, 10, 0.5),
}


def zero_actions(env) -> dict[str, np.ndarray]:
    return {agent: np.zeros(2, dtype=np.float32) for agent in env.agents}


def freeze_physics(env) -> None:
    """Make the world's physics step a no-op so hand-placed states are scored as placed."""
    env.world.step = lambda: None


# -- API, spaces, seeding, rendering ------------------------------------------


def test_registry_lists_six_ids() -> None:
    assert ENV_IDS == tuple(EXPECTED)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_parallel_api(env_id: str) -> None:
    parallel_api_test(make_env(env_id), num_cycles=60)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_parallel_seed(env_id: str) -> None:
    parallel_seed_test(lambda: make_env(env_id), num_cycles=20)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_spaces_and_weights(env_id: str) -> None:
    n_agents, obs_dim, weight = EXPECTED[env_id]
    env = make_env(env_id)
    obs, infos = env.reset(seed=0)
    assert len(env.possible_agents) == n_agents
    assert env.agents == env.possible_agents
    assert env.team_return_weight == weight
    for agent in env.agents:
        space = env.action_space(agent)
        assert space.shape == (2,) and space.dtype == np.float32
        assert np.all(space.low == -1.0) and np.all(space.high == 1.0)
        assert env.observation_space(agent).shape == (obs_dim,)
        assert obs[agent].shape == (obs_dim,) and obs[agent].dtype == np.float32
    if not env_id.startswith("MultiWalker"):
        assert env.state().shape == env.state_space.shape == (n_agents * obs_dim,)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_seeds_reproduce_and_differ(env_id: str) -> None:
    def rollout(seed: int) -> np.ndarray:
        env = make_env(env_id)
        obs, _ = env.reset(seed=seed)
        trace = [np.concatenate([obs[a] for a in env.agents])]
        rng = np.random.default_rng(123)
        for _ in range(10):
            actions = {a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents}
            obs, *_ = env.step(actions)
            trace.append(np.concatenate([obs[a] for a in env.possible_agents]))
        return np.stack(trace)

    np.testing.assert_array_equal(rollout(7), rollout(7))
    assert not np.allclose(rollout(7), rollout(8))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_render_rgb_array(env_id: str) -> None:
    env = make_env(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    env.step({a: env.action_space(a).sample() for a in env.agents})
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    assert frame.min() < frame.max()
    env.close()
    import pygame

    assert not pygame.display.get_init(), "rendering must not open a display"


def test_render_without_mode_returns_none() -> None:
    env = make_env("LandmarkCapture-2A2L-v0")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


def test_unknown_id_lists_known_ids() -> None:
    with pytest.raises(ValueError) as err:
        make_env("LandmarkCapture-3A3L-v0")
    message = str(err.value)
    assert "LandmarkCapture-3A3L-v0" in message
    for env_id in ENV_IDS:
        assert env_id in message


def test_registry_imports_without_torch() -> None:
    path = Path(__file__).resolve().parents[1] / "sb3_mqf" / "envs" / "registry.py"
    code = (
        "import importlib.util, sys\n"
        f"spec = importlib.util.spec_from_file_location('registry_only', {str(path)!r})\n"
        "module = importlib.util.module_from_spec(spec)\n"
        "spec.loader.exec_module(module)\n"
        "assert len(module.ENV_IDS) == 6\n"
        "assert 'torch' not in sys.modules, 'registry imported torch'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [
        ("LandmarkCapture-2A2L-v0", {"success_radius": -0.1}),
        ("LandmarkCapture-2A2L-v0", {"render_mode": "human"}),
        ("PredatorPrey-SPP-v0", {"view_radius": -1.0}),
        ("PredatorPrey-ICPP-v0", {"max_cycles": 0}),
        ("MultiWalkerLegs-2A1W-v0", {"terrain_length": 5}),
        # --env-kwargs key:abc arrives as a string: named, not a numpy or int() error
        ("LandmarkCapture-2A2L-v0", {"success_radius": "abc"}),
        ("PredatorPrey-SPP-v0", {"view_radius": "abc"}),
        ("PredatorPrey-SPP-v0", {"max_cycles": "abc"}),
        ("MultiWalkerLegs-2A1W-v0", {"terrain_length": "abc"}),
        ("MultiWalkerLegs-2A1W-v0", {"position_noise": "abc"}),
    ],
)
def test_bad_arguments_raise(env_id: str, kwargs: dict) -> None:
    bad_value = next(iter(kwargs.values()))
    with pytest.raises(ValueError, match=re.escape(repr(bad_value))):
        make_env(env_id, **kwargs)


def test_missing_action_raises() -> None:
    env = make_env("PredatorPrey-SPP-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="predator_2"):
        env.step({"predator_0": np.zeros(2), "predator_1": np.zeros(2)})


# -- MPE physics and actions ---------------------------------------------------


def test_action_mapping_matches_mpe2_continuous_layout() -> None:
    five = to_mpe_action(np.array([[0.5, -0.25], [-2.0, 1.0]]))
    np.testing.assert_allclose(five, [[0, 0, 0.5, 0.25, 0], [0, 1.0, 0, 0, 1.0]])
    force = mpe_action_to_force(five, np.array([5.0, 3.0]))
    np.testing.assert_allclose(force, [[2.5, -1.25], [-3.0, 3.0]])


def test_vectorised_contacts_match_mpe2_loop() -> None:
    env = make_env("PredatorPrey-SPP-v0")
    env.reset(seed=3)
    world = env.world
    rng = np.random.default_rng(0)
    for entity in world.entities:  # crowd everything so that many pairs touch
        entity.state.p_pos = rng.uniform(-0.2, 0.2, 2)
    pos = np.array([e.state.p_pos for e in world.entities])
    ours = world.contact_forces(world.entities, pos)
    reference = World.apply_environment_force(world, [None] * len(world.entities))
    expected = np.array([np.zeros(2) if f is None else f for f in reference])
    np.testing.assert_allclose(ours, expected, rtol=1e-10, atol=1e-12)


def test_classic_integration_order() -> None:
    env = make_env("LandmarkCapture-2A2L-v0")
    env.reset(seed=0)
    world = env.world
    agent = world.agents[0]
    agent.state.p_pos = np.array([0.0, 0.0])
    world.agents[1].state.p_pos = np.array([5.0, 5.0])
    agent.state.p_vel = np.array([0.2, 0.0])
    env.step({"agent_0": np.array([1.0, 0.0]), "agent_1": np.zeros(2)})
    # Original MPE: v = 0.2 * 0.75 + 5 * 0.1 = 0.65, then x = 0 + 0.65 * 0.1.
    np.testing.assert_allclose(agent.state.p_vel, [0.65, 0.0])
    np.testing.assert_allclose(agent.state.p_pos, [0.065, 0.0])


# -- landmark capturing --------------------------------------------------------


def place_landmark_state(env: LandmarkCaptureEnv, agents: list, landmarks: list) -> None:
    for agent, xy in zip(env.world.agents, agents, strict=True):
        agent.state.p_pos = np.array(xy, dtype=float)
        agent.state.p_vel = np.zeros(2)
    for landmark, xy in zip(env.world.landmarks, landmarks, strict=True):
        landmark.state.p_pos = np.array(xy, dtype=float)


def test_landmark_reward_on_landmark_and_far_away() -> None:
    env = make_env("LandmarkCapture-2A2L-v0")
    env.reset(seed=0)
    # agent 0 sits on landmark 0; agent 1 is 0.12 from landmark 1 (within 0.15);
    place_landmark_state(env, [(0.5, 0.5), (-0.5, -0.38)], [(0.5, 0.5), (-0.5, -0.5)])
    rewards, _ = env.scenario.rewards(env.world)
    assert rewards[0] == pytest.approx(1.0)
    assert rewards[1] == pytest.approx(math.exp(-(0.12**2) / 0.1))
    # far from both (> 0.15): the distance is the SUM over landmarks.
    place_landmark_state(env, [(0.0, 0.0), (0.0, 0.3)], [(0.3, 0.0), (0.0, -0.4)])
    rewards, _ = env.scenario.rewards(env.world)
    assert rewards[0] == pytest.approx(math.exp(-((0.3 + 0.4) ** 2) / 0.1))
    assert rewards[1] == pytest.approx(math.exp(-((math.hypot(0.3, 0.3) + 0.7) ** 2) / 0.1))


def test_landmark_observation_layout() -> None:
    env = make_env("LandmarkCapture-2A2L-v0")
    env.reset(seed=0)
    place_landmark_state(env, [(0.1, 0.2), (0.0, 0.0)], [(0.5, 0.5), (-0.5, -0.5)])
    env.world.agents[0].state.p_vel = np.array([0.3, -0.1])
    obs = env.scenario.observations(env.world)
    np.testing.assert_allclose(obs[0], [0.3, -0.1, 0.4, 0.3, -0.6, -0.7])


def test_landmark_episode_is_truncated_at_50_steps() -> None:
    env = make_env("LandmarkCapture-5A5L-v0")
    env.reset(seed=0)
    for step in range(1, 51):
        _, _, terminations, truncations, infos = env.step(zero_actions(env))
        assert not any(terminations.values())
        if step < 50:
            assert not any(truncations.values())
            assert all("episode_metrics" not in info for info in infos.values())
    assert all(truncations.values()) and len(truncations) == 5
    assert env.agents == []
    assert all(set(info["episode_metrics"]) == {"success"} for info in infos.values())


@pytest.mark.parametrize(
    ("agent_xy", "success"),
    [
        ([(0.5, 0.5), (-0.5, -0.5)], 1.0),  # one agent per landmark
        ([(0.5, 0.5), (0.52, 0.5)], 0.0),  # both agents on landmark 0
        ([(0.5, 0.58), (-0.5, -0.5)], 1.0),  # 0.08 away: inside the 0.10 radius
        ([(0.5, 0.62), (-0.5, -0.5)], 0.0),  # 0.12 away: outside
    ],
)
def test_landmark_success_needs_distinct_agents(agent_xy: list, success: float) -> None:
    env = make_env("LandmarkCapture-2A2L-v0", max_cycles=3)
    env.reset(seed=0)
    env.step(zero_actions(env))
    env.step(zero_actions(env))
    freeze_physics(env)
    place_landmark_state(env, agent_xy, [(0.5, 0.5), (-0.5, -0.5)])
    _, _, _, truncations, infos = env.step(zero_actions(env))
    assert all(truncations.values())
    for info in infos.values():
        assert info["episode_metrics"] == {"success": success}


def test_success_radius_is_a_parameter() -> None:
    env = make_env("LandmarkCapture-2A2L-v0", success_radius=0.2)
    env.reset(seed=0)
    place_landmark_state(env, [(0.5, 0.65), (-0.5, -0.5)], [(0.5, 0.5), (-0.5, -0.5)])
    assert env.scenario.success(env.world)


def test_matching() -> None:
    assert max_matching_size(np.array([[1, 1], [1, 0]])) == 2
    assert not has_perfect_matching(np.array([[1, 0], [1, 0]]))
    # landmark 0 reachable by agents 0, 1; landmark 1 only by agent 0. Greedy in landmark order
    # gives agent 0 to landmark 0 and leaves landmark 1 uncovered; the maximum matching re-routes.
    greedy_fails = np.array([[1, 1, 0], [1, 0, 0], [0, 0, 1]])
    assert has_perfect_matching(greedy_fails) and max_matching_size(greedy_fails) == 3
    assert max_matching_size(np.zeros((5, 5), dtype=bool)) == 0


def test_matching_size_matches_brute_force() -> None:
    rng = np.random.default_rng(0)
    for _ in range(200):
        n_left, n_right = rng.integers(1, 5, size=2)
        adjacent = rng.random((n_left, n_right)) < 0.4
        small, large = sorted(adjacent.shape)
        wide = adjacent if n_left <= n_right else adjacent.T
        # every matching extends to an injective assignment of the smaller side
        best = max(
            sum(wide[i, j] for i, j in enumerate(cols))
            for cols in itertools.permutations(range(large), small)
        )
        assert max_matching_size(adjacent) == best
        assert has_perfect_matching(adjacent) == (best == n_left)


def test_5a5l_landmarks_fixed_on_circle() -> None:
    env = make_env("LandmarkCapture-5A5L-v0")
    env.reset(seed=1)
    positions = np.array([lm.state.p_pos for lm in env.world.landmarks])
    angles = 2 * np.pi * np.arange(5) / 5
    np.testing.assert_allclose(
        positions, 0.5 * np.stack([np.cos(angles), np.sin(angles)], axis=1), atol=1e-12
    )
    assert all(a.size == 0.15 for a in env.world.agents)


# -- predator-prey -------------------------------------------------------------


def place_pp_state(env: PredatorPreyEnv, predators: list, prey: tuple) -> None:
    for predator, xy in zip(env.world.policy_agents, predators, strict=True):
        predator.state.p_pos = np.array(xy, dtype=float)
        predator.state.p_vel = np.zeros(2)
    env.scenario.prey(env.world).state.p_pos = np.array(prey, dtype=float)
    env.scenario.prey(env.world).state.p_vel = np.zeros(2)
    for i, landmark in enumerate(env.world.landmarks):  # obstacles out of the way
        landmark.state.p_pos = np.array([-0.7 + 1.4 * i, -0.7])


def test_prey_is_not_an_agent() -> None:
    env = make_env("PredatorPrey-SPP-v0")
    assert env.possible_agents == ["predator_0", "predator_1", "predator_2"]
    assert any(a.name == "prey" for a in env.world.agents)


def test_spp_pays_only_two_or_more_colliding_predators() -> None:
    env = make_env("PredatorPrey-SPP-v0")
    env.reset(seed=0)
    # one colliding predator (distance 0.1 < 0.125): no bonus
    place_pp_state(env, [(0.1, 0.0), (0.0, 0.4), (0.6, 0.0)], (0.0, 0.0))
    rewards, infos = env.scenario.rewards(env.world)
    np.testing.assert_allclose(rewards, [-0.01, -0.04, -0.06])
    assert not infos[0]["capture"]
    # two colliding predators: +10 to those two only
    place_pp_state(env, [(0.1, 0.0), (0.0, -0.1), (0.3, 0.0)], (0.0, 0.0))
    rewards, infos = env.scenario.rewards(env.world)
    np.testing.assert_allclose(rewards, [10 - 0.01, 10 - 0.01, -0.03])
    assert infos[0]["capture"] and not infos[0]["capture_3"]


def test_icpp_pays_viewing_predator() -> None:
    env = make_env("PredatorPrey-ICPP-v0")
    env.reset(seed=0)
    # predator 0 collides, predator 1 sees the prey (0.4 <= 0.5), predator 2 is out of view
    place_pp_state(env, [(0.1, 0.0), (0.0, 0.4), (0.6, 0.0)], (0.0, 0.0))
    rewards, infos = env.scenario.rewards(env.world)
    np.testing.assert_allclose(rewards, [10 - 0.01, 10 - 0.04, -0.06])
    assert infos[0]["capture"] and not infos[0]["capture_3"]
    # nobody collides: viewing alone pays nothing
    place_pp_state(env, [(0.2, 0.0), (0.0, 0.4), (0.6, 0.0)], (0.0, 0.0))
    rewards, infos = env.scenario.rewards(env.world)
    np.testing.assert_allclose(rewards, [-0.02, -0.04, -0.06])
    assert not infos[0]["capture"]
    # all three involved: a 3-predator capture
    place_pp_state(env, [(0.1, 0.0), (0.0, 0.4), (-0.45, 0.0)], (0.0, 0.0))
    _, infos = env.scenario.rewards(env.world)
    assert infos[0]["capture_3"]


def spy_respawns(env: PredatorPreyEnv) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Record each prey respawn as ``(position before, position after, velocity before, velocity after)``."""
    calls: list = []
    respawn = env.scenario.respawn_prey

    def recording(world: World) -> None:
        prey = env.scenario.prey(world)
        before = (prey.state.p_pos.copy(), prey.state.p_vel.copy())
        respawn(world)
        calls.append((before[0], prey.state.p_pos.copy(), before[1], prey.state.p_vel.copy()))

    env.scenario.respawn_prey = recording
    return calls


@pytest.mark.parametrize("env_id", ["PredatorPrey-SPP-v0", "PredatorPrey-ICPP-v0"])
def test_capture_respawns_prey_at_next_step(env_id: str) -> None:
    """A hand-placed capture, with the reference's respawn timing.

    The capture step pays the bonus and leaves the prey where it was caught:
    that step's observation shows the prey at the capture position with its
    velocity. The respawn happens at the start of the next step, inside the
    prey's move: the prey jumps into ``[-0.8, 0.8]^2`` keeping its velocity,
    the physics step runs from there, and that step's reward is computed at
    the new place (the capture is not paid twice).
    """
    env = make_env(env_id, max_cycles=3)
    env.reset(seed=0)
    calls = spy_respawns(env)
    place_pp_state(env, [(0.1, 0.0), (-0.1, 0.0), (0.0, 0.1)], (0.0, 0.0))
    prey = env.scenario.prey(env.world)
    prey.state.p_vel = np.array([0.3, -0.2])

    freeze_physics(env)  # score the capture exactly as placed
    obs, rewards, _, _, infos = env.step(zero_actions(env))
    assert all(r > 9 for r in rewards.values())
    assert infos["predator_0"]["capture"] and infos["predator_0"]["capture_3"]
    assert calls == [] and env.scenario.respawn_pending
    np.testing.assert_array_equal(prey.state.p_pos, [0.0, 0.0])
    # the observation still shows the prey where it was caught, moving as before
    np.testing.assert_allclose(obs["predator_0"][12:14], [-0.1, 0.0], atol=1e-7)
    np.testing.assert_allclose(obs["predator_0"][14:16], [0.3, -0.2], atol=1e-7)

    del env.world.step  # the real physics again
    obs, rewards, _, _, infos = env.step(zero_actions(env))
    assert len(calls) == 1 and not env.scenario.respawn_pending
    before, spawned, vel_before, vel_after = calls[0]
    np.testing.assert_array_equal(before, [0.0, 0.0])
    assert np.all(np.abs(spawned) <= 0.8)
    assert np.linalg.norm(spawned) > 0.2  # jumped away from the capture place
    np.testing.assert_array_equal(vel_before, [0.3, -0.2])
    np.testing.assert_array_equal(vel_after, [0.3, -0.2])  # velocity kept
    # the physics step moved the prey from its new place (max speed 1.3, dt 0.1)
    assert np.linalg.norm(prey.state.p_pos - spawned) <= 1.3 * env.world.dt + 1e-12
    predator_0 = env.world.policy_agents[0].state.p_pos
    np.testing.assert_allclose(obs["predator_0"][12:14], prey.state.p_pos - predator_0, atol=1e-6)
    # this step's reward is scored at the new place: no second bonus
    expected, _ = env.scenario.rewards(env.world)
    np.testing.assert_allclose(list(rewards.values()), expected)
    assert not infos["predator_0"]["capture"]
    assert all(r < 0 for r in rewards.values())

    _, _, _, truncations, infos = env.step(zero_actions(env))
    assert all(truncations.values())
    for info in infos.values():
        assert info["episode_metrics"] == {"captures": 1.0, "captures_3": 1.0}


def test_pending_respawn_does_not_leak_into_next_episode() -> None:
    """A capture at an episode's last step leaves a respawn pending; ``reset`` drops it."""
    env = make_env("PredatorPrey-ICPP-v0", max_cycles=1)
    env.reset(seed=0)
    calls = spy_respawns(env)
    place_pp_state(env, [(0.1, 0.0), (-0.1, 0.0), (0.0, 0.1)], (0.0, 0.0))
    freeze_physics(env)
    _, _, _, truncations, infos = env.step(zero_actions(env))
    assert all(truncations.values()) and infos["predator_0"]["capture"]
    assert env.scenario.respawn_pending
    del env.world.step

    obs, _ = env.reset(seed=1)
    assert not env.scenario.respawn_pending
    fresh = make_env("PredatorPrey-ICPP-v0", max_cycles=1)
    fresh_obs, _ = fresh.reset(seed=1)
    np.testing.assert_array_equal(obs["predator_0"], fresh_obs["predator_0"])
    obs, rewards, *_ = env.step(zero_actions(env))
    fresh_obs, fresh_rewards, *_ = fresh.step(zero_actions(fresh))
    assert calls == []
    for agent in env.possible_agents:
        np.testing.assert_array_equal(obs[agent], fresh_obs[agent])
    assert rewards == fresh_rewards


def test_predator_observation_layout() -> None:
    env = make_env("PredatorPrey-SPP-v0")
    env.reset(seed=0)
    place_pp_state(env, [(0.1, 0.2), (0.3, 0.0), (0.0, -0.5)], (0.5, 0.5))
    env.world.policy_agents[0].state.p_vel = np.array([0.05, -0.02])
    env.scenario.prey(env.world).state.p_vel = np.array([0.1, 0.2])
    obs = env.scenario.observations(env.world)[0]
    expected = [0.05, -0.02, 0.1, 0.2, -0.8, -0.9, 0.6, -0.9, 0.2, -0.2, -0.1, -0.7, 0.4, 0.3, 0.1, 0.2]
    np.testing.assert_allclose(obs, expected, atol=1e-12)


def test_prey_flees_and_stays_inside() -> None:
    env = make_env("PredatorPrey-SPP-v0")
    env.reset(seed=0)
    place_pp_state(env, [(-0.3, 0.0), (-0.3, 0.1), (-0.3, -0.1)], (0.0, 0.0))
    prey = env.scenario.prey(env.world)
    action = env.scenario.prey_policy(prey, env.world)
    assert action.u[0] > 0.5
    place_pp_state(env, [(0.5, 0.0), (0.5, 0.1), (0.5, -0.1)], (0.85, 0.0))
    action = env.scenario.prey_policy(prey, env.world)
    assert abs(0.85 + action.u[0]) <= 0.9 and abs(action.u[1]) <= 0.9


def test_arena_walls_hold_predators() -> None:
    env = make_env("PredatorPrey-SPP-v0")
    env.reset(seed=0)
    for _ in range(40):
        env.step({a: np.array([1.0, 1.0], dtype=np.float32) for a in env.agents})
    for entity in env.world.agents:
        assert np.all(np.abs(entity.state.p_pos) <= 0.95 - entity.size + 1e-12)


# -- multiwalker legs ------------------------------------------------------------


def test_leg_observation_indices() -> None:
    walker_obs = np.arange(31, dtype=np.float32)[None, :]
    legs = MultiWalkerLegsEnv.split_observations(walker_obs)
    np.testing.assert_array_equal(legs[0, 0], [0, 1, 2, 3, 30, 4, 5, 6, 7, 8])
    np.testing.assert_array_equal(legs[0, 1], [0, 1, 2, 3, 30, 9, 10, 11, 12, 13])

    env = make_env("MultiWalkerLegs-4A2W-v0")
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})
    for w in range(2):
        full = np.asarray(env.walker_env.last_obs[w], dtype=np.float32)
        for leg in range(2):
            np.testing.assert_array_equal(obs[f"walker_{w}_leg_{leg}"], full[LEG_OBS_INDICES[leg]])


def test_legs_drive_their_joints() -> None:
    env = make_env("MultiWalkerLegs-4A2W-v0")
    env.reset(seed=0)
    seen: dict[int, np.ndarray] = {}
    for w, walker in enumerate(env.walker_env.walkers):
        original = walker.apply_action

        def record(action: np.ndarray, w: int = w, original=original) -> None:
            seen[w] = np.array(action)
            original(action)

        walker.apply_action = record
    env.step(
        {
            "walker_0_leg_0": np.array([0.3, -0.6]),
            "walker_0_leg_1": np.array([-0.9, 1.0]),
            "walker_1_leg_0": np.array([0.1, 0.2]),
            "walker_1_leg_1": np.array([5.0, -5.0]),  # clipped to the box
        }
    )
    np.testing.assert_allclose(seen[0], [0.3, -0.6, -0.9, 1.0], rtol=1e-6)
    np.testing.assert_allclose(seen[1], [0.1, 0.2, 1.0, -1.0], rtol=1e-6)


def test_legs_share_walker_reward_and_truncate() -> None:
    env = make_env("MultiWalkerLegs-4A2W-v0", max_cycles=5)
    env.reset(seed=0)
    for step in range(1, 6):
        _, rewards, terminations, truncations, infos = env.step(zero_actions(env))
        for w in range(2):
            assert rewards[f"walker_{w}_leg_0"] == rewards[f"walker_{w}_leg_1"]
            assert rewards[f"walker_{w}_leg_0"] == pytest.approx(env.walker_env.last_rewards[w])
        assert not any(terminations.values())
        assert all(truncations.values()) == (step == 5)
    assert env.agents == []
    for info in infos.values():
        assert info["episode_metrics"] == {"balanced": 1.0, "fell": 0.0}


def _constant_action_returns(env, episodes: int) -> list[float]:
    """Returns of successive episodes of one walker copy under one fixed action (it falls)."""
    returns = []
    env.reset(seed=0)
    for _ in range(episodes):
        total = 0.0
        while env.agents:
            total += sum(env.step({a: np.array([0.3, -0.2]) for a in env.agents})[1].values())
        returns.append(total)
        env.reset()
    return returns


def test_walker_episodes_repeat_their_start_unless_vary_start() -> None:
    # multiwalker replays the start push of the last seeded reset: a fixed action falls the same way
    same = _constant_action_returns(make_env("MultiWalkerLegs-2A1W-v0"), 3)
    assert same[0] == same[1] == same[2]
    varied = _constant_action_returns(make_env("MultiWalkerLegs-2A1W-v0", vary_start=True), 3)
    assert len(set(varied)) == 3 and varied[0] == same[0]  # the seeded first episode is unchanged
    assert varied == _constant_action_returns(make_env("MultiWalkerLegs-2A1W-v0", vary_start=True), 3)


@pytest.mark.parametrize("env_id", ["MultiWalkerLegs-2A1W-v0", "MultiWalkerLegs-4A2W-v0"])
def test_walker_fall_ends_episode(env_id: str) -> None:
    from pettingzoo.sisl.multiwalker.multiwalker_base import TERRAIN_HEIGHT

    env = make_env(env_id)
    env.reset(seed=0)
    env.step(zero_actions(env))
    hull = env.walker_env.walkers[-1].hull
    hull.position = (hull.position.x, TERRAIN_HEIGHT)  # hull pushed into the ground, upside down
    hull.angle = math.pi
    _, rewards, terminations, truncations, infos = env.step(zero_actions(env))
    assert all(terminations.values()) and not any(truncations.values())
    assert env.agents == []
    last = env.possible_agents[-1]
    assert infos[last]["fell"]
    assert rewards[last] < -100
    for info in infos.values():
        assert info["episode_metrics"] == {"balanced": 0.0, "fell": 1.0}


def test_package_drop_is_unbalanced_but_not_a_fall() -> None:
    env = make_env("MultiWalkerLegs-2A1W-v0")
    env.reset(seed=0)
    env.walker_env.walkers[0].hull.angle = math.pi / 2  # tips the package off
    for _ in range(200):
        _, _, terminations, truncations, infos = env.step(zero_actions(env))
        if not env.agents:
            break
    assert all(terminations.values())
    info = infos["walker_0_leg_0"]
    assert info["package_dropped"]
    assert info["episode_metrics"] == {"balanced": 0.0, "fell": 0.0}
