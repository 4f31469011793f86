"""JointReplayBuffer: every sampled row is one copy at one time step with all of its agents."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from hypothesis import given, settings
from hypothesis import strategies as st
from mpe2 import simple_spread_v3
from stable_baselines3.common.vec_env import VecNormalize

from sb3_mqf.common.buffers import JointReplayBuffer, JointReplayBufferSamples
from sb3_mqf.envs import make_vec_env

OBS_SPACE = spaces.Box(-np.inf, np.inf, (3,), np.float32)
ACT_SPACE = spaces.Box(-1e6, 1e6, (2,), np.float32)


def encoded_step(t: int, n_copies: int, n_agents: int):
    """Observations, next observations, actions and rewards that encode (t, copy, agent)."""
    copy, agent = np.divmod(np.arange(n_copies * n_agents), n_agents)
    obs = np.stack([np.full_like(copy, t), copy, agent], axis=1).astype(np.float32)
    next_obs = obs.copy()
    next_obs[:, 0] = t + 1
    actions = np.stack([obs[:, 0] * 1000 + copy, agent], axis=1).astype(np.float32)
    rewards = (t * 100 + copy * 10 + agent).astype(np.float32)
    return obs, next_obs, actions, rewards


def fill(buffer: JointReplayBuffer, n_steps: int, dones_fn=None, timeouts_fn=None) -> None:
    n_envs = buffer.n_envs
    for t in range(n_steps):
        obs, next_obs, actions, rewards = encoded_step(t, buffer.n_copies, buffer.n_agents)
        dones = dones_fn(t) if dones_fn is not None else np.zeros(n_envs, dtype=bool)
        timeouts = timeouts_fn(t) if timeouts_fn is not None else np.zeros(n_envs, dtype=bool)
        infos = [{"TimeLimit.truncated": bool(x)} for x in timeouts]
        buffer.add(obs, next_obs, actions, rewards, dones, infos)


def check_joint_rows(samples: JointReplayBufferSamples, n_agents: int) -> tuple[np.ndarray, np.ndarray]:
    """Assert each row is one (time, copy) with agents 0..n-1 in order; return the rows' t and copy."""
    obs = samples.observations.numpy()
    t, copy = obs[:, 0, 0], obs[:, 0, 1]
    np.testing.assert_array_equal(obs[:, :, 0], np.repeat(t[:, None], n_agents, 1))
    np.testing.assert_array_equal(obs[:, :, 1], np.repeat(copy[:, None], n_agents, 1))
    np.testing.assert_array_equal(obs[:, :, 2], np.broadcast_to(np.arange(n_agents), obs.shape[:2]))
    np.testing.assert_array_equal(samples.next_observations.numpy()[:, :, 0], obs[:, :, 0] + 1)
    np.testing.assert_array_equal(samples.next_observations.numpy()[:, :, 1:], obs[:, :, 1:])
    np.testing.assert_array_equal(samples.actions.numpy()[:, :, 0], obs[:, :, 0] * 1000 + obs[:, :, 1])
    np.testing.assert_array_equal(samples.actions.numpy()[:, :, 1], obs[:, :, 2])
    np.testing.assert_array_equal(
        samples.rewards.numpy(), obs[:, :, 0] * 100 + obs[:, :, 1] * 10 + obs[:, :, 2]
    )
    return t, copy


@settings(max_examples=25, deadline=None)
@given(
    n_agents=st.integers(1, 4),
    n_copies=st.integers(1, 3),
    capacity=st.integers(2, 12),
    n_steps=st.integers(1, 30),
    optimize=st.booleans(),
)
def test_rows_are_joint_transitions(n_agents, n_copies, capacity, n_steps, optimize):
    n_envs = n_agents * n_copies
    buffer = JointReplayBuffer(
        capacity * n_envs,
        OBS_SPACE,
        ACT_SPACE,
        device="cpu",
        n_envs=n_envs,
        n_agents=n_agents,
        optimize_memory_usage=optimize,
        handle_timeout_termination=not optimize,
    )
    assert buffer.buffer_size == capacity and buffer.n_copies == n_copies
    fill(buffer, n_steps)
    samples = buffer.sample(64)
    assert isinstance(samples, JointReplayBufferSamples)
    assert samples.observations.shape == (64, n_agents, 3)
    assert samples.next_observations.shape == (64, n_agents, 3)
    assert samples.actions.shape == (64, n_agents, 2)
    assert samples.rewards.shape == (64, n_agents)
    assert samples.dones.shape == (64, 1) and samples.agent_dones.shape == (64, n_agents)
    assert all(x.dtype == th.float32 for x in samples)
    t, copy = check_joint_rows(samples, n_agents)
    # wraparound: only the last `capacity` time steps are left (one fewer under optimize_memory_usage,
    # whose newest row's next observation is not stored yet)
    kept = min(n_steps, capacity - 1) if optimize else min(n_steps, capacity)
    assert t.min() >= n_steps - kept and t.max() <= n_steps - 1
    assert np.all((copy >= 0) & (copy < n_copies))


def test_sampling_covers_every_time_step_and_copy():
    buffer = JointReplayBuffer(5 * 6, OBS_SPACE, ACT_SPACE, device="cpu", n_envs=6, n_agents=2)
    fill(buffer, 8)  # wraps: time steps 3..7 are left
    np.random.seed(0)
    t, copy = check_joint_rows(buffer.sample(2000), 2)
    assert set(t.astype(int)) == {3, 4, 5, 6, 7} and set(copy.astype(int)) == {0, 1, 2}


def test_dones_remove_timeouts_and_mark_the_copy():
    n_agents, n_copies = 2, 3
    n_envs = n_agents * n_copies

    # step 0: copy 0 terminated; copy 1 truncated by the time limit; copy 2 one agent terminated,
    # the other truncated. step 1: nothing ends.
    def dones_fn(t):
        return np.array([1, 1, 1, 1, 1, 1] if t == 0 else [0] * n_envs, dtype=bool)

    def timeouts_fn(t):
        return np.array([0, 0, 1, 1, 0, 1] if t == 0 else [0] * n_envs, dtype=bool)

    buffer = JointReplayBuffer(
        2 * n_envs, OBS_SPACE, ACT_SPACE, device="cpu", n_envs=n_envs, n_agents=n_agents
    )
    fill(buffer, 2, dones_fn, timeouts_fn)
    samples = buffer.sample(500)
    t, copy = check_joint_rows(samples, n_agents)
    expected_copy_done = np.where(t == 0, np.array([1.0, 0.0, 1.0])[copy.astype(int)], 0.0)
    np.testing.assert_array_equal(samples.dones.numpy()[:, 0], expected_copy_done)
    agent_table = np.array([[1, 1], [0, 0], [1, 0]], dtype=np.float32)
    expected_agent = np.where(t[:, None] == 0, agent_table[copy.astype(int)], 0.0)
    np.testing.assert_array_equal(samples.agent_dones.numpy(), expected_agent)

    # without timeout handling every done is terminal, as in SB3
    buffer = JointReplayBuffer(
        2 * n_envs,
        OBS_SPACE,
        ACT_SPACE,
        device="cpu",
        n_envs=n_envs,
        n_agents=n_agents,
        handle_timeout_termination=False,
    )
    fill(buffer, 2, dones_fn, timeouts_fn)
    samples = buffer.sample(200)
    t, _ = check_joint_rows(samples, n_agents)
    np.testing.assert_array_equal(samples.dones.numpy()[:, 0], (t == 0).astype(np.float32))


def test_vec_normalize_is_applied_per_agent():
    venv = VecNormalize(make_vec_env("Pendulum-v1", n_envs=1, seed=0), norm_obs=True, norm_reward=True)
    venv.obs_rms.mean = np.array([1.0, 2.0, 3.0])
    venv.obs_rms.var = np.array([4.0, 4.0, 16.0])
    venv.ret_rms.var = np.array(100.0)
    buffer = JointReplayBuffer(4 * 4, OBS_SPACE, ACT_SPACE, device="cpu", n_envs=4, n_agents=2)
    fill(buffer, 4)
    np.random.seed(1)
    raw = buffer.sample(50)
    np.random.seed(1)
    normed = buffer.sample(50, env=venv)
    np.testing.assert_allclose(
        normed.observations.numpy(), venv.normalize_obs(raw.observations.numpy()), rtol=1e-5
    )
    np.testing.assert_allclose(
        normed.next_observations.numpy(), venv.normalize_obs(raw.next_observations.numpy())
    )
    np.testing.assert_allclose(normed.rewards.numpy(), venv.normalize_reward(raw.rewards.numpy()), rtol=1e-5)
    np.testing.assert_array_equal(normed.actions.numpy(), raw.actions.numpy())


def test_bad_construction():
    with pytest.raises(ValueError, match="n_envs=5 is not a multiple of n_agents=2"):
        JointReplayBuffer(100, OBS_SPACE, ACT_SPACE, n_envs=5, n_agents=2)
    with pytest.raises(ValueError, match="n_agents must be >= 1"):
        JointReplayBuffer(100, OBS_SPACE, ACT_SPACE, n_envs=2, n_agents=0)


def test_buffer_on_the_agents_layout():
    """Transitions collected from the real agents layout keep each copy's agents together."""
    venv = make_vec_env(
        lambda: simple_spread_v3.parallel_env(continuous_actions=True, N=3, max_cycles=4), n_envs=2, seed=0
    )
    buffer = JointReplayBuffer(
        8 * venv.num_envs,
        venv.observation_space,
        venv.action_space,
        device="cpu",
        n_envs=venv.num_envs,
        n_agents=venv.n_agents,
    )
    obs = venv.reset()
    stored = []
    rng = np.random.default_rng(0)
    for _ in range(8):
        actions = rng.uniform(0, 1, (venv.num_envs, 5)).astype(np.float32)
        next_obs, rewards, dones, infos = venv.step(actions)
        real_next = next_obs.copy()
        for i in np.flatnonzero(dones):
            real_next[i] = infos[i]["terminal_observation"]
        buffer.add(obs, real_next, actions, rewards, dones, infos)
        stored.append(obs.reshape(venv.n_copies, venv.n_agents, -1))
        obs = next_obs
    stored = np.stack(stored)  # [T, copies, agents, obs_dim]
    samples = buffer.sample(100)
    # each sampled [n_agents, obs_dim] block equals one stored (t, copy) block
    matches = (samples.observations.numpy()[:, None, None] == stored[None]).all(axis=(-1, -2))
    assert matches.any(axis=(1, 2)).all()
    # time limit at step 4: truncated, not terminal
    assert samples.dones.sum() == 0
    assert buffer.timeouts[3].all() and buffer.dones[3].all() and not buffer.timeouts[:3].any()
