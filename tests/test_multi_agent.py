import numpy as np
import pytest
import supersuit as ss
import torch as th
from bandits import TeamQuadraticGame
from mpe2 import simple_spread_v3
from stable_baselines3.common.vec_env import VecNormalize

from sb3_mqf import CQF, IQF, MQF
from sb3_mqf.envs import make_vec_env


def spread():
    return simple_spread_v3.parallel_env(N=2, continuous_actions=True, max_cycles=25)


@pytest.mark.parametrize("mixer", ["vdn", "qmix"])
def test_mqf_reaches_joint_optimum_from_team_reward(mixer):
    game = TeamQuadraticGame()
    env = make_vec_env(TeamQuadraticGame, n_envs=4, seed=0)
    model = MQF(
        "MlpQFunctional",
        env,
        mixer=mixer,
        learning_rate=1e-3,
        learning_starts=400,
        batch_size=64,
        exploration_fraction=0.3,
        exploration_final_eps=0.1,
        policy_kwargs=dict(net_arch=[64, 64]),
        share_parameters=False,
        seed=0,
    )
    model.learn(6000)  # 750 environment steps per copy: 6000 agent transitions
    actions, _ = model.predict(np.zeros((2, 2), np.float32), deterministic=True)
    assert np.abs(actions - game.optima).max() < 0.1


def test_mqf_target_uses_team_reward_and_mixer():
    env = make_vec_env(TeamQuadraticGame, n_envs=2, seed=0)
    model = MQF("MlpQFunctional", env, learning_starts=10, batch_size=8, policy_kwargs=dict(net_arch=[8]))
    model.learn(40)
    batch = model._agent_batch(model.replay_buffer.sample(8))
    q_total, targets = model._predictions_and_targets(batch)
    assert q_total.shape == (8, 1, 1) and targets.shape == (8, 1, 1)
    # one-step episodes: every transition is terminal, so y is the team reward
    assert th.allclose(targets[:, 0, 0], batch.rewards.sum(1))
    assert th.allclose(
        q_total[:, 0, 0], model.policy.q_values(batch.observations, batch.actions)[:, 0].sum(-1)
    )


def test_iqf_learns_from_own_rewards():
    class OwnRewards(TeamQuadraticGame):
        def step(self, actions):
            out = super().step(actions)
            for i, a in enumerate(self.possible_agents):
                out[1][a] = -float(np.sum((np.asarray(actions[a]) - self.optima[i]) ** 2))
            return out

    env = make_vec_env(OwnRewards, n_envs=4, seed=1)
    model = IQF(
        "MlpQFunctional",
        env,
        learning_rate=1e-3,
        learning_starts=400,
        batch_size=64,
        exploration_fraction=0.3,
        exploration_final_eps=0.1,
        share_parameters=True,  # one network for both agents, told apart by their ids
        agent_id=True,
        policy_kwargs=dict(net_arch=[64, 64]),
        seed=0,
    )
    model.learn(6000)
    actions, _ = model.predict(np.zeros((2, 2), np.float32), deterministic=True)
    assert np.abs(actions - OwnRewards().optima).max() < 0.1


def test_cqf_warns_on_large_joint_basis():
    env = make_vec_env(lambda: simple_spread_v3.parallel_env(N=8, continuous_actions=True), layout="central")
    with pytest.warns(UserWarning, match=r"joint basis has \d+ terms"):
        CQF("MlpQFunctional", env, policy_kwargs=dict(net_arch=[8], n_action_samples=10))


def test_layout_and_mixer_errors():
    with pytest.raises(ValueError, match="needs the 'agents' layout"):
        MQF("MlpQFunctional", make_vec_env(spread, layout="central"))
    with pytest.raises(ValueError, match="needs the 'central' layout"):
        CQF("MlpQFunctional", make_vec_env(spread, layout="agents"))
    with pytest.raises(ValueError, match="unknown mixer 'qtran'; valid mixers"):
        MQF("MlpQFunctional", make_vec_env(spread), mixer="qtran")
    with pytest.raises(ValueError, match="multi-agent VecEnv with the agents layout"):
        IQF("MlpQFunctional", "Pendulum-v1")


def test_qmix_mixer_is_trained_and_soft_updated():
    env = make_vec_env(TeamQuadraticGame, n_envs=2, seed=0)
    model = MQF(
        "MlpQFunctional",
        env,
        mixer="qmix",
        learning_starts=10,
        batch_size=8,
        policy_kwargs=dict(net_arch=[8]),
    )
    optimized = {id(p) for group in model.policy.optimizer.param_groups for p in group["params"]}
    assert all(id(p) in optimized for p in model.policy.mixer.parameters())
    before = [p.detach().clone() for p in model.policy.mixer.parameters()]
    target_before = [p.detach().clone() for p in model.policy.mixer_target.parameters()]
    model.learn(60)
    assert any(not th.equal(a, b) for a, b in zip(before, model.policy.mixer.parameters(), strict=True))
    changed = zip(target_before, model.policy.mixer_target.parameters(), strict=True)
    assert any(not th.equal(a, b) for a, b in changed)


@pytest.mark.parametrize("cls", [IQF, MQF])
def test_gradient_norm_clipping(cls):
    env = make_vec_env(TeamQuadraticGame, n_envs=2, seed=0)
    model = cls(
        "MlpQFunctional",
        env,
        learning_starts=10,
        batch_size=8,
        max_grad_norm=1e-3,
        policy_kwargs=dict(net_arch=[8]),
    )
    model.learn(40)
    model.train(gradient_steps=1, batch_size=8)  # the gradients of this step stay in .grad
    grads = [p.grad for p in model.policy.trained_parameters() if p.grad is not None]
    assert grads and th.linalg.vector_norm(th.stack([th.linalg.vector_norm(g) for g in grads])) <= 1e-3 + 1e-7


def test_iqf_uses_each_agents_own_terminal_flag():
    env = make_vec_env(spread, n_envs=1, seed=0)
    model = IQF("MlpQFunctional", env, learning_starts=10, batch_size=4, policy_kwargs=dict(net_arch=[8]))
    model.learn(20)
    batch = model._agent_batch(model.replay_buffer.sample(4))
    batch = batch._replace(agent_dones=th.tensor([[1.0, 0.0]] * 4), rewards=th.zeros(4, 2))
    _, targets = model._predictions_and_targets(batch)
    assert (targets[:, 0, 0] == 0).all() and (targets[:, 0, 1] != 0).all()


def test_train_freq_in_episodes_is_refused_on_agents_layout():
    with pytest.raises(ValueError, match=r"train_freq=\(1, 'episode'\).*counts one episode per agent"):
        MQF("MlpQFunctional", make_vec_env(spread), train_freq=(1, "episode"))


def test_state_normalisation_defaults_on_for_qmix_only():
    env = make_vec_env(TeamQuadraticGame, n_envs=2, seed=0)
    kwargs = dict(learning_starts=10, batch_size=8, policy_kwargs=dict(net_arch=[8]))
    assert MQF("MlpQFunctional", env, mixer="qmix", **kwargs).policy.state_norm is not None
    assert MQF("MlpQFunctional", env, mixer="vdn", **kwargs).policy.state_norm is None
    assert MQF("MlpQFunctional", env, mixer="qmix", normalize_state=False, **kwargs).policy.state_norm is None


def test_state_statistics_update_in_training_only_and_are_saved(tmp_path):
    model = MQF(
        "MlpQFunctional",
        "LandmarkCapture-2A2L-v0",
        mixer="qmix",
        learning_starts=20,
        batch_size=16,
        buffer_size=500,
        policy_kwargs=dict(net_arch=[8], n_action_samples=8),
        seed=0,
    )
    norm = model.policy.state_norm
    model.learn(100)  # 50 environment steps, 40 gradient steps of 16 states
    assert norm.count.item() == pytest.approx(16 * 40, abs=1e-3)
    assert (norm.var != 1.0).all() and (norm.mean != 0.0).any()
    stats = {k: v.clone() for k, v in norm.state_dict().items()}
    obs = model.env.reset()
    model.predict(obs, deterministic=True)
    model.policy.set_training_mode(False)
    model._predictions_and_targets(model._agent_batch(model.replay_buffer.sample(16)))
    assert all(th.equal(stats[k], v) for k, v in norm.state_dict().items())
    model.train(gradient_steps=1, batch_size=16)
    assert norm.count.item() == pytest.approx(16 * 41, abs=1e-3)
    stats = {k: v.clone() for k, v in norm.state_dict().items()}
    model.save(tmp_path / "model.zip")
    loaded = MQF.load(tmp_path / "model.zip")
    assert loaded.policy.state_norm is not None
    assert all(th.equal(stats[k], v) for k, v in loaded.policy.state_norm.state_dict().items())
    states = th.randn(4, model.policy.state_dim)
    agent_qs = th.randn(4, 1, model.n_agents)
    with th.no_grad():
        assert th.allclose(model.policy.mix(agent_qs, states), loaded.policy.mix(agent_qs, states))


def _targets_equal(model) -> bool:
    pairs = [(model.policy.q_net, model.policy.q_net_target)]
    if isinstance(model, MQF):
        pairs.append((model.policy.mixer, model.policy.mixer_target))
    return all(
        th.equal(a, b)
        for online, target in pairs
        for a, b in zip(online.parameters(), target.parameters(), strict=True)
    )


@pytest.mark.parametrize("cls,kwargs", [(IQF, {}), (MQF, dict(mixer="qmix"))])
def test_hard_target_update_every_interval(cls, kwargs):
    env = make_vec_env(TeamQuadraticGame, n_envs=2, seed=0)
    model = cls(
        "MlpQFunctional",
        env,
        learning_starts=10,
        batch_size=8,
        target_update_interval=5,
        policy_kwargs=dict(net_arch=[8]),
        seed=0,
        **kwargs,
    )
    copies = []
    original = model._update_targets

    def record(tau):
        copies.append((model.num_timesteps // model.n_envs, tau))
        original(tau)

    model._update_targets = record
    model.learn(4 * 12)  # 12 VecEnv steps (2 copies x 2 agents each)
    assert copies == [(5, 1.0), (10, 1.0)]  # no soft updates after the gradient steps
    assert not _targets_equal(model)  # gradient steps since the copy at step 10
    model.num_timesteps = 15 * model.n_envs
    model._on_step()
    assert _targets_equal(model)
    model.train(gradient_steps=1, batch_size=8)
    model.num_timesteps += model.n_envs
    model._on_step()
    assert not _targets_equal(model)


def test_target_update_interval_is_checked():
    env = make_vec_env(TeamQuadraticGame, n_envs=2, seed=0)
    for bad in (0, -3, 2.5, True):
        with pytest.raises(ValueError, match="target_update_interval"):
            MQF("MlpQFunctional", env, target_update_interval=bad, policy_kwargs=dict(net_arch=[8]))


@pytest.mark.parametrize("algo, layout", [(MQF, "agents"), (IQF, "agents"), (CQF, "central")])
def test_a_parallel_env_instance_is_wrapped_as_sb3_wraps_a_gym_env(algo, layout):
    env = spread()
    model = algo("MlpQFunctional", env, learning_starts=10, batch_size=8, policy_kwargs=dict(net_arch=[8]))
    assert model.env.layout == layout and model.env.n_copies == 1
    model.learn(100)
    assert model.num_timesteps == 100 and env.agents  # the model stepped this very instance


def test_an_aec_env_is_refused_with_the_parallel_api_named():
    with pytest.raises(ValueError, match="needs a PettingZoo ParallelEnv, got the AEC env"):
        MQF("MlpQFunctional", simple_spread_v3.env(continuous_actions=True))


@pytest.mark.parametrize("algo, layout", [(MQF, "agents"), (IQF, "agents"), (CQF, "central")])
def test_supersuits_vec_env_is_refused_with_the_builder_named(algo, layout):
    # SuperSuit's VecEnv ends episodes at time limits as at terminals and has no team episodes;
    # CQF would otherwise take it for a single-agent env of n_agents * copies indices.
    venv = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(spread()), 2, base_class="stable_baselines3")
    with pytest.raises(
        ValueError, match=rf"SuperSuit's concat_vec_envs_v1 .*make_vec_env\(lambda: .*{layout}"
    ):
        algo("MlpQFunctional", venv)
    with pytest.raises(ValueError, match="SuperSuit's concat_vec_envs_v1"):
        algo("MlpQFunctional", VecNormalize(venv))
