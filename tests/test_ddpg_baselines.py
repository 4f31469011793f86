"""IDDPG and CDDPG: the paper's defaults, per-agent networks and their gradient isolation, the
agent-row buffer, team returns, two learning rates, noise options, bad input."""

import numpy as np
import pytest
import torch as th
from bandits import TeamQuadraticGame
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise, VectorizedActionNoise
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.td3.policies import Actor
from test_buffers import ACT_SPACE, OBS_SPACE, fill
from torch import nn
from torch.nn import functional as F

from sb3_mqf import CDDPG, IDDPG, MADDPG
from sb3_mqf.common.buffers import AgentRowsReplayBuffer, JointReplayBuffer
from sb3_mqf.common.utils import make_action_noise
from sb3_mqf.ddpg import DDPGPolicy, PerAgentDDPGPolicy
from sb3_mqf.envs import make_vec_env

ENV_ID = "LandmarkCapture-2A2L-v0"
SMALL = dict(learning_starts=100, batch_size=16, train_freq=1, policy_kwargs=dict(net_arch=[16]), seed=0)


def test_team_return_is_the_sum_of_the_agents_rewards():
    """The agents layout's episode record, which IDDPG and MADDPG log, is the team return, once per copy."""
    env = make_vec_env(TeamQuadraticGame, n_envs=2, seed=0)
    model = IDDPG("MlpPolicy", env, **SMALL)
    model.learn(40)  # 10 steps of one-step episodes in 2 copies of 2 agents
    rewards = model.replay_buffer.rewards[: model.replay_buffer.pos]  # [steps, copy * 2 + agent]
    team = rewards.reshape(len(rewards), 2, 2).sum(-1).reshape(-1)  # episodes in (step, copy) order
    logged = np.array([ep["r"] for ep in model.ep_info_buffer])
    assert len(logged) == 20
    np.testing.assert_allclose(logged, team, atol=1e-5)


def test_ddpg_baselines_default_to_the_papers_hyperparameters():
    iddpg = IDDPG("MlpPolicy", make_vec_env(ENV_ID, n_envs=1, seed=0))
    shared = IDDPG("MlpPolicy", make_vec_env(ENV_ID, n_envs=1, seed=0), share_parameters=True)
    cddpg = CDDPG("MlpPolicy", ENV_ID, seed=0)  # an id builds the central layout
    for model, steps_per_update in ((iddpg, 50), (shared, 50), (cddpg, 10)):
        assert isinstance(model.policy, DDPGPolicy)
        assert model.train_freq.frequency == steps_per_update
        assert (model.batch_size, model.buffer_size, model.learning_starts) == (512, 500_000, 10_000)
        assert (model.tau, model.gamma) == (0.005, 0.99)
        assert model.actor.optimizer.param_groups[0]["lr"] == 2.5e-5
        assert model.critic.optimizer.param_groups[0]["lr"] == 2.5e-4
        assert isinstance(model.action_noise, OrnsteinUhlenbeckActionNoise)
    for model in (shared, cddpg):  # SB3's networks
        actor_layers = [m for m in model.actor.mu if not isinstance(m, nn.Linear)]
        critic_layers = [m for m in model.critic.qf0 if not isinstance(m, nn.Linear)]
        assert [type(m) for m in actor_layers] == [nn.Tanh, nn.Tanh, nn.Tanh]  # 2 hidden + output squash
        assert [type(m) for m in critic_layers] == [nn.ReLU, nn.ReLU]
        assert [m.out_features for m in model.actor.mu if isinstance(m, nn.Linear)][:-1] == [256, 256]
    # the paper's IDDPG: one actor (tanh) and one critic (ReLU) of 2 x 256 per agent
    assert isinstance(iddpg.policy, PerAgentDDPGPolicy) and not iddpg.share_parameters
    actor, (critic,) = iddpg.actor.mu, iddpg.critic.q_networks
    assert isinstance(actor.activation, nn.Tanh) and isinstance(critic.activation, nn.ReLU)
    for net in (actor, critic):
        assert net.n_members == 2 and [w.shape[-1] for w in net.weights][:-1] == [256, 256]
    assert cddpg.get_env().layout == "central" and len(cddpg.critic.optimizer.param_groups) == 1
    maddpg = MADDPG("MlpPolicy", ENV_ID, seed=0)
    assert maddpg.policy.net_arch == [256, 256, 256] and maddpg.policy.activation_fn is nn.ReLU
    assert (maddpg.tau, maddpg.train_freq.frequency, maddpg.learning_rate) == (0.01, 50, 1e-3)
    assert maddpg.policy.critic_optimizer.param_groups[0]["lr"] == 1e-3


def test_shared_iddpg_is_sb3s_plain_ddpg():
    model = IDDPG(
        "MlpPolicy", make_vec_env(TeamQuadraticGame, n_envs=2, seed=0), share_parameters=True, **SMALL
    )
    assert model.share_parameters and type(model.policy) is DDPGPolicy and type(model.actor) is Actor
    assert type(model.replay_buffer) is ReplayBuffer and model.replay_buffer.n_envs == 4
    model.learn(40)
    assert model.replay_buffer.sample(16).rewards.shape == (16, 1)  # batch_size counts agent transitions


# -- one actor and one critic per agent ----------------------------------------------


def per_agent_model(**kwargs):
    env = make_vec_env(TeamQuadraticGame, n_envs=2, seed=0)
    return IDDPG("MlpPolicy", env, **(SMALL | dict(learning_starts=8, batch_size=8) | kwargs))


def hand_rows(batch=3, n_agents=2, dim=2):
    """``batch`` joint transitions of two agents as SB3 rows, row ``b * n_agents + i`` agent ``i``'s."""
    g = th.Generator().manual_seed(0)
    rows = batch * n_agents
    return ReplayBufferSamples(
        observations=th.rand(rows, dim, generator=g),
        actions=th.rand(rows, dim, generator=g) * 2 - 1,
        next_observations=th.rand(rows, dim, generator=g),
        dones=th.tensor([[1.0], [0.0], [0.0], [0.0], [0.0], [1.0]])[:rows],
        rewards=th.rand(rows, 1, generator=g),
    )


def member_grads(net):
    """Gradients of a ``BatchedMlp``'s parameters, one list per member."""
    params = list(net.parameters())
    return [[p.grad[i].clone() for p in params] for i in range(net.n_members)]


def test_loss_on_one_agents_rows_reaches_only_its_networks():
    policy = per_agent_model().policy
    data = hand_rows()
    agent_1 = th.arange(6) % 2 == 1
    policy.critic.zero_grad()
    q = policy.critic(data.observations, data.actions)[0]
    F.mse_loss(q[agent_1], data.rewards[agent_1]).backward()
    policy.actor.zero_grad()
    actor_loss = -policy.critic.q1_forward(data.observations, policy.actor(data.observations))
    actor_loss[agent_1].mean().backward()
    for net in (policy.critic.q_networks[0], policy.actor.mu):
        other, own = member_grads(net)
        assert all(th.all(g == 0) for g in other) and all(g.abs().sum() > 0 for g in own)


def test_each_agents_networks_learn_only_from_its_own_transitions():
    """One step of SB3's TD3.train() on a batch whose agent 0 rows are perturbed: agent 1's networks
    end up bit for bit as without the perturbation, agent 0's do not. (SGD, so that a step is the
    gradient; Adam's first step is only its sign.)"""
    data = hand_rows()
    agent_0 = (th.arange(6) % 2 == 0)[:, None]
    perturbed = data._replace(
        rewards=th.where(agent_0, data.rewards + 1.0, data.rewards),
        observations=th.where(agent_0, -data.observations, data.observations),
    )
    after = []
    for batch in (data, perturbed):
        model = per_agent_model(policy_kwargs=dict(net_arch=[16], optimizer_class=th.optim.SGD))
        model.replay_buffer.sample = lambda *args, batch=batch, **kwargs: batch
        model.set_logger(Logger(folder=None, output_formats=[]))
        model.train(gradient_steps=1, batch_size=3)
        after.append({name: p.detach().clone() for name, p in model.policy.named_parameters()})
    assert after[0].keys() == after[1].keys() and len(after[0]) == 16  # 4 networks x 2 layers
    for name, param in after[0].items():
        assert th.equal(param[1], after[1][name][1]), f"agent 0's transitions reached agent 1's {name}"
        if "_target" not in name:  # one tau-step of a target is below float precision
            assert not th.equal(param[0], after[1][name][0]), name


def test_agent_rows_buffer_gives_each_agent_its_own_reward_and_terminal_flag():
    n_agents, n_copies = 2, 3
    n_envs = n_agents * n_copies

    # step 0: copy 0 terminated; copy 1 truncated by the time limit; copy 2: agent 0 terminated,
    # agent 1 truncated. step 1: nothing ends.
    def dones_fn(t):
        return np.full(n_envs, t == 0)

    def timeouts_fn(t):
        return np.array([0, 0, 1, 1, 0, 1] if t == 0 else [0] * n_envs, dtype=bool)

    buffer = AgentRowsReplayBuffer(
        2 * n_envs, OBS_SPACE, ACT_SPACE, device="cpu", n_envs=n_envs, n_agents=n_agents
    )
    assert isinstance(buffer, JointReplayBuffer)
    fill(buffer, 2, dones_fn, timeouts_fn)  # observation (t, copy, agent), reward t*100 + copy*10 + agent
    samples = buffer.sample(200)
    assert isinstance(samples, ReplayBufferSamples)
    assert samples.observations.shape == (400, 3) and samples.actions.shape == (400, 2)
    assert samples.rewards.shape == (400, 1) and samples.dones.shape == (400, 1)
    obs = samples.observations.numpy()
    t, copy, agent = obs[:, 0], obs[:, 1].astype(int), obs[:, 2].astype(int)
    np.testing.assert_array_equal(agent, np.arange(400) % n_agents)  # row b * n_agents + i is agent i
    for column in (t, copy):  # the agents of one joint transition: same time step and copy
        np.testing.assert_array_equal(column[0::2], column[1::2])
    np.testing.assert_array_equal(samples.next_observations.numpy()[:, 0], t + 1)
    np.testing.assert_array_equal(samples.actions.numpy()[:, 1], agent)
    np.testing.assert_array_equal(samples.rewards.numpy()[:, 0], t * 100 + copy * 10 + agent)
    own_done = np.array([[1, 1], [0, 0], [1, 0]], dtype=np.float32)[copy, agent]
    np.testing.assert_array_equal(samples.dones.numpy()[:, 0], np.where(t == 0, own_done, 0.0))
    assert set(t.astype(int)) == {0, 1} and set(copy) == {0, 1, 2}


def test_per_agent_iddpg_reaches_each_agents_optimum():
    """Every agent sees the same (zero) observation, so only separate networks can act differently:
    shared ones would miss one of the two optima, 1.1 apart, by at least 0.55."""
    game = TeamQuadraticGame()
    env = make_vec_env(TeamQuadraticGame, n_envs=4, seed=0)
    model = IDDPG(
        "MlpPolicy",
        env,
        learning_rate=3e-3,
        critic_learning_rate=3e-3,
        learning_starts=400,
        batch_size=128,
        train_freq=1,
        noise_type="normal",
        noise_std=0.3,
        policy_kwargs=dict(net_arch=[64, 64]),
        seed=0,
    )
    model.learn(5000)  # 625 environment steps of 4 copies x 2 agents
    actions, _ = model.predict(np.zeros((2, 2), np.float32), deterministic=True)
    # each agent's reward carries the other's exploration noise: seeds 0-4 end within 0.05-0.11
    assert np.abs(actions - game.optima).max() < 0.15


def test_per_agent_iddpg_refuses_a_buffer_without_agent_rows_and_partial_copies():
    env = make_vec_env(TeamQuadraticGame, n_envs=1, seed=0)
    with pytest.raises(ValueError, match=r"one actor and critic per agent needs replay_buffer_class"):
        IDDPG("MlpPolicy", env, replay_buffer_class=ReplayBuffer)
    with pytest.raises(ValueError, match=r"expected a multiple of 2 rows"):
        IDDPG("MlpPolicy", env, **SMALL).predict(np.zeros((3, 2), np.float32))


def test_critic_learning_rate_survives_training_and_schedules():
    env = make_vec_env(ENV_ID, n_envs=1, seed=0)
    model = IDDPG("MlpPolicy", env, learning_rate=lambda p: 1e-3 * p, critic_learning_rate=1e-2, **SMALL)
    model.learn(300)
    assert model.critic.optimizer.param_groups[0]["lr"] == 1e-2
    assert model.actor.optimizer.param_groups[0]["lr"] < 1e-3
    # SB3 vectorises the single-index noise over the agents layout's indices
    assert isinstance(model.action_noise, VectorizedActionNoise) and model.action_noise.n_envs == 2
    same = IDDPG("MlpPolicy", env, critic_learning_rate=None, **SMALL)
    assert same.critic.optimizer.param_groups[0]["lr"] == same.actor.optimizer.param_groups[0]["lr"]


def test_noise_options():
    env = make_vec_env(ENV_ID, n_envs=1, seed=0)
    assert IDDPG("MlpPolicy", env, noise_type=None, **SMALL).action_noise is None
    noise = make_action_noise("normal", 0.2, env.action_space)
    assert np.allclose(noise._sigma, 0.2)
    given = OrnsteinUhlenbeckActionNoise(np.zeros(2), np.ones(2))
    assert (
        CDDPG("MlpPolicy", make_vec_env(ENV_ID, layout="central", seed=0), action_noise=given).action_noise
        is given
    )


def test_bad_input_is_refused_with_clear_errors():
    agents = make_vec_env(ENV_ID, n_envs=1, seed=0)
    central = make_vec_env(ENV_ID, n_envs=1, layout="central", seed=0)
    with pytest.raises(ValueError, match=r"IDDPG needs the 'agents' layout"):
        IDDPG("MlpPolicy", central)
    with pytest.raises(ValueError, match=r"CDDPG needs the 'central' layout"):
        CDDPG("MlpPolicy", agents)
    with pytest.raises(ValueError, match=r"IDDPG needs a multi-agent VecEnv with the agents layout"):
        IDDPG("MlpPolicy", "Pendulum-v1")
    with pytest.raises(ValueError, match=r"CDDPG needs a continuous Box action space, got Discrete\(2\)"):
        CDDPG("MlpPolicy", "CartPole-v1")
    with pytest.raises(ValueError, match=r"unknown noise_type 'gaussian'.*'ornstein-uhlenbeck', 'normal'"):
        IDDPG("MlpPolicy", agents, noise_type="gaussian")
    with pytest.raises(ValueError, match=r"noise_std must be >= 0"):
        CDDPG("MlpPolicy", central, noise_std=-1.0)


def test_cddpg_runs_single_agent_envs_as_plain_ddpg():
    model = CDDPG("MlpPolicy", "Pendulum-v1", **SMALL)
    model.learn(120)
    assert model._n_updates > 0
