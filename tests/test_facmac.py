"""FACMAC: the centralised policy gradient through the mixer, the critic optimizer holding the
mixer, the mixed target on a hand-built batch, the known-optimum game, save/load on 2A2L,
labels and bad input."""

import numpy as np
import pytest
import torch as th
from algorithms import LANDMARKS, Case
from bandits import TeamQuadraticGame
from gymnasium import spaces

from sb3_mqf import FACMAC
from sb3_mqf.common.buffers import JointReplayBufferSamples
from sb3_mqf.envs import make_vec_env
from sb3_mqf.facmac.policies import FACMACPolicy
from sb3_mqf.maddpg.policies import ActorCriticAgentsPolicy, MADDPGPolicy
from sb3_mqf.zoo.algos import ALGOS, method_label
from sb3_mqf.zoo.paper import METHODS


def small_model(n_envs=2, **kwargs):
    env = make_vec_env(TeamQuadraticGame, n_envs=n_envs, seed=0)
    kwargs = (
        dict(learning_starts=8, batch_size=8, train_freq=1, policy_kwargs=dict(net_arch=[16]), seed=0)
        | kwargs
    )
    return FACMAC("MlpPolicy", env, **kwargs)


def hand_batch():
    """Three joint transitions of two agents with distinct rewards, terminal in the first row."""
    g = th.Generator().manual_seed(0)
    return JointReplayBufferSamples(
        observations=th.rand(3, 2, 2, generator=g) * 4 - 2,
        actions=th.rand(3, 2, 2, generator=g) * 2 - 1,
        next_observations=th.rand(3, 2, 2, generator=g) * 4 - 2,
        rewards=th.tensor([[1.0, -2.0], [0.5, 0.25], [-1.0, 3.0]]),
        dones=th.tensor([[1.0], [0.0], [0.0]]),
        agent_dones=th.tensor([[1.0, 0.0], [0.0, 0.0], [0.0, 0.0]]),
    )


def perturb(*modules, scale=0.3, seed=1):
    """Move online networks away from their (equal at construction) target copies."""
    g = th.Generator().manual_seed(seed)
    with th.no_grad():
        for module in modules:
            for param in module.parameters():
                param.add_(scale * th.randn(param.shape, generator=g))


def actor_grads(policy, loss):
    policy.actor.zero_grad()
    loss.backward()
    return [param.grad.clone() for param in policy.actor.parameters()]  # [n_agents, ...] each


def test_actor_gradient_reaches_each_actor_only_through_its_own_action():
    policy = small_model().policy
    perturb(policy.mixer)
    obs = hand_batch().observations
    full = actor_grads(policy, policy.actor_loss(obs))
    assert all(g[i].abs().sum() > 0 for g in full for i in range(2))  # one loss trains every actor

    for i in range(2):  # the other agents' actions as constants: actor i's gradient is unchanged
        mu = policy.actions(obs)
        own = th.arange(2).reshape(1, 2, 1) == i
        joint = th.where(own, mu, mu.detach())
        grads = actor_grads(policy, -policy.total_q(obs, joint).mean())
        for whole, alone in zip(full, grads, strict=True):
            assert th.allclose(alone[i], whole[i], atol=1e-7)
            assert th.all(alone[1 - i] == 0), f"agent {1 - i}'s actor got gradient through a_{i}"

    # The chain rule through the joint action: dL/dtheta_i = sum_b dL/da_i . dmu_i/dtheta_i.
    actions = policy.actions(obs).detach().requires_grad_(True)
    (dloss_da,) = th.autograd.grad(-policy.total_q(obs, actions).mean(), actions)
    chained = actor_grads(policy, (policy.actions(obs) * dloss_da).sum())
    for whole, chain in zip(full, chained, strict=True):
        assert th.allclose(whole, chain, atol=1e-7)


def test_actor_loss_takes_every_action_from_the_current_actors():
    """MADDPG's loss (replayed actions for the other agents) gives actor 0 another gradient under QMIX."""
    policy = small_model().policy
    perturb(policy.mixer)
    data = hand_batch()
    full = actor_grads(policy, policy.actor_loss(data.observations))
    mu = policy.actions(data.observations)
    own = th.arange(2).reshape(1, 2, 1) == 0
    replayed = th.where(own, mu, data.actions)
    maddpg_style = actor_grads(policy, -policy.total_q(data.observations, replayed).mean())
    assert not th.allclose(full[0][0], maddpg_style[0][0])


@pytest.mark.parametrize(("mixer", "coupled"), [("qmix", True), ("vdn", False)])
def test_other_actors_change_own_gradient_only_through_the_mixer(mixer, coupled):
    """Perturbing actor 1 changes actor 0's gradient under QMIX (dQ_tot/dQ_0 depends on Q_1),
    never under VDN (dQ_tot/dQ_0 = 1)."""
    policy = small_model(mixer=mixer).policy
    perturb(policy.mixer)
    obs = hand_batch().observations
    before = actor_grads(policy, policy.actor_loss(obs))
    with th.no_grad():
        for param in policy.actor.parameters():
            param[1].add_(0.5)
    after = actor_grads(policy, policy.actor_loss(obs))
    changed = any(not th.allclose(b[0], a[0]) for b, a in zip(before, after, strict=True))
    assert changed == coupled


def test_mixer_is_trained_with_the_critics_and_monotonic():
    model = small_model(critic_learning_rate=1e-2, learning_rate=1e-3)
    policy = model.policy
    ids = lambda params: {id(p) for p in params}  # noqa: E731
    critic_group = ids(p for g in policy.critic_optimizer.param_groups for p in g["params"])
    actor_group = ids(p for g in policy.actor_optimizer.param_groups for p in g["params"])
    assert critic_group == ids(policy.critic.parameters()) | ids(policy.mixer.parameters())
    assert actor_group == ids(policy.actor.parameters())
    assert policy.critic_optimizer.param_groups[0]["lr"] == 1e-2

    mixer_before = [p.detach().clone() for p in policy.mixer.parameters()]
    model.learn(80)
    assert policy.critic_optimizer.param_groups[0]["lr"] == 1e-2
    assert policy.actor_optimizer.param_groups[0]["lr"] == 1e-3
    assert any(not th.equal(a, b) for a, b in zip(mixer_before, policy.mixer.parameters(), strict=True))
    assert all(p.requires_grad for p in [*policy.critic.parameters(), *policy.mixer.parameters()])
    assert policy.state_norm is not None and policy.state_norm.count > 1  # updated by training

    g = th.Generator().manual_seed(0)
    agent_qs = (th.randn(256, 2, generator=g) * 5).requires_grad_(True)
    states = th.randn(256, policy.state_dim, generator=g) * 3
    (grad,) = th.autograd.grad(policy.mix(agent_qs, states).sum(), agent_qs)
    assert th.all(grad >= 0)  # dQ_tot/dQ_i >= 0 for every state


@pytest.mark.parametrize("share", [False, True])
def test_targets_and_critic_values_on_a_hand_built_batch(share):
    model = small_model(
        gamma=0.9, share_parameters=share, policy_kwargs=dict(net_arch=[16], state_norm_scale=0.5)
    )
    policy = model.policy
    data = hand_batch()
    policy.update_state_norm(th.randn(64, policy.state_dim) * 2 + 1)  # non-trivial statistics
    perturb(policy.actor, policy.critic, policy.mixer)  # online != target

    def member(net, i, x):
        """Member ``i`` of a BatchedMlp (member 0 if shared) by hand: ReLU hidden layers."""
        i = 0 if share else i
        layers = list(zip(net.weights, net.biases, strict=True))
        for k, (weight, bias) in enumerate(layers):
            x = x @ weight[i] + bias[i]
            x = th.relu(x) if k < len(layers) - 1 else x
        return x

    def standardise(s):
        norm = policy.state_norm
        return 0.5 * th.clamp((s - norm.mean.float()) / th.sqrt(norm.var + 1e-8).float(), -5, 5)

    def q_total(obs, actions, critic, mixer):
        ids = th.eye(2).expand(obs.shape[0], 2, 2)
        qs = []
        for i in range(2):
            x = th.cat([obs[:, i], actions[:, i], *([ids[:, i]] if share else [])], dim=1)
            qs.append(member(critic, i, x))
        return mixer(th.cat(qs, dim=1), standardise(obs.reshape(obs.shape[0], -1)))

    with th.no_grad():
        next_obs = data.next_observations
        next_actions = th.stack(
            [th.tanh(member(policy.actor_target, i, next_obs[:, i])) for i in range(2)], dim=1
        )
        next_total = q_total(next_obs, next_actions, policy.critic_target, policy.mixer_target)
        team = data.rewards.sum(dim=1, keepdim=True)
        expected = team + 0.9 * (1 - data.dones) * next_total
        assert th.allclose(model.critic_targets(data), expected, atol=1e-6)
        assert th.allclose(model.critic_targets(data)[0], team[0])  # terminal: no bootstrap
        replayed = q_total(data.observations, data.actions, policy.critic, policy.mixer)
        assert th.allclose(policy.total_q(data.observations, data.actions), replayed, atol=1e-6)
        own = th.stack([th.tanh(member(policy.actor, i, data.observations[:, i])) for i in range(2)], 1)
        greedy = q_total(data.observations, own, policy.critic, policy.mixer)
        assert th.allclose(policy.actor_loss(data.observations), -greedy.mean(), atol=1e-6)


def test_targets_follow_online_nets_by_tau_and_losses_are_logged():
    model = small_model(tau=0.5, max_grad_norm=None)
    model.learn(40)
    policy = model.policy
    before = {
        name: [p.detach().clone() for p in getattr(policy, name).parameters()]
        for name in ("actor_target", "critic_target", "mixer_target")
    }
    model.train(gradient_steps=1, batch_size=8)
    for name, olds in before.items():
        online = getattr(policy, name.removesuffix("_target")).parameters()
        for target, old, new in zip(getattr(policy, name).parameters(), olds, online, strict=True):
            assert th.allclose(target, 0.5 * new + 0.5 * old), name
    assert {"train/actor_loss", "train/critic_loss", "train/critic_learning_rate"} <= set(
        model.logger.name_to_value
    )


def test_facmac_reaches_joint_optimum():
    """The one-step team game of the MADDPG test: the team reward alone, through the mixer."""
    settings = dict(
        learning_starts=400, batch_size=64, max_grad_norm=None, policy_kwargs=dict(net_arch=[64, 64])
    )
    model = small_model(n_envs=4, learning_rate=1e-3, tau=0.01, **settings)
    model.learn(8000)  # 1000 environment steps of 4 copies x 2 agents
    actions, _ = model.predict(np.zeros((2, 2), np.float32), deterministic=True)
    assert np.abs(actions - TeamQuadraticGame().optima).max() < 0.1


def test_trains_saves_loads_and_predicts_identically_on_2a2l(tmp_path):
    case = Case("facmac", FACMAC, LANDMARKS, "agents", dict(mixer_kwargs=dict(embed_dim=8), action_reg=1e-3))
    env = case.make_env()
    model = case.make_model(env)
    model.learn(200)
    obs = env.reset()
    before, _ = model.predict(obs, deterministic=True)
    model.save(tmp_path / "facmac")
    loaded = FACMAC.load(tmp_path / "facmac", env=env)
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], before)
    assert loaded.policy.mixer_kwargs == {"embed_dim": 8} and loaded.policy.mixer.embed_dim == 8
    assert (loaded.action_reg, loaded.normalize_state, loaded._n_updates) == (1e-3, True, model._n_updates)
    for key, tensor in model.policy.state_dict().items():  # includes the state statistics
        assert th.equal(tensor, loaded.policy.state_dict()[key]), key
    assert "state_norm.mean" in model.policy.state_dict()
    loaded.learn(40, reset_num_timesteps=False)
    assert loaded._n_updates > model._n_updates


def test_label_is_beyond_the_paper():
    assert ALGOS["facmac"].load_class() is FACMAC and ALGOS["facmac"].beyond_paper
    assert method_label("facmac", {"mixer": "qmix"}) == "FACMAC" and "FACMAC" not in METHODS


def test_bad_input_is_refused_with_clear_errors():
    with pytest.raises(ValueError, match=r"unknown mixer 'qmax'"):
        small_model(mixer="qmax")
    with pytest.raises(ValueError, match=r"action_reg=-1 is out of range"):
        small_model(action_reg=-1)
    with pytest.raises(ValueError, match=r"unknown options \['depth'\]"):
        small_model(mixer_kwargs=dict(depth=2))
    with pytest.raises(ValueError, match=r"agents layout"):
        FACMAC("MlpPolicy", "Pendulum-v1")


def test_facmac_shares_the_actors_and_critics_but_not_maddpgs_per_agent_losses():
    # The shared base leaves what a critic sees to each policy, so it cannot be built alone.
    assert not issubclass(FACMACPolicy, MADDPGPolicy)
    assert not hasattr(small_model().policy, "actor_losses")
    with pytest.raises(TypeError, match=r"abstract"):
        ActorCriticAgentsPolicy(spaces.Box(-1, 1, (2,)), spaces.Box(-1, 1, (2,)), lambda _: 1e-3, n_agents=2)
