"""MATD3: twin-critic min targets at smoothed target actions, delayed actor and target updates,
critic 1 for the actors, the known-optimum game, save/load on 2A2L, labels and bad input."""

import numpy as np
import pytest
import torch as th
from algorithms import LANDMARKS, Case
from bandits import TeamQuadraticGame
from torch.nn import functional as F

from sb3_mqf import MADDPG, MATD3
from sb3_mqf.common.buffers import JointReplayBufferSamples
from sb3_mqf.envs import make_vec_env
from sb3_mqf.zoo.algos import ALGOS, method_label
from sb3_mqf.zoo.paper import METHODS
from sb3_mqf.zoo.report import render_table


def small_model(cls=MATD3, n_envs=2, **kwargs):
    env = make_vec_env(TeamQuadraticGame, n_envs=n_envs, seed=0)
    kwargs = (
        dict(learning_starts=8, batch_size=8, train_freq=1, policy_kwargs=dict(net_arch=[16]), seed=0)
        | kwargs
    )
    return cls("MlpPolicy", env, **kwargs)


def hand_batch():
    """Three joint transitions of two agents with distinct rewards and terminal flags."""
    g = th.Generator().manual_seed(0)
    return JointReplayBufferSamples(
        observations=th.rand(3, 2, 2, generator=g),
        actions=th.rand(3, 2, 2, generator=g) * 2 - 1,
        next_observations=th.rand(3, 2, 2, generator=g),
        rewards=th.tensor([[1.0, -2.0], [0.5, 0.25], [-1.0, 3.0]]),
        dones=th.tensor([[1.0], [0.0], [0.0]]),
        agent_dones=th.tensor([[1.0, 0.0], [0.0, 0.0], [0.0, 0.0]]),
    )


def member(net, m, x):
    """Member ``m`` of a ``BatchedMlp`` (ReLU hidden layers) applied to rows ``x`` ``[B, in]``, by hand."""
    last = len(net.weights) - 1
    for layer, (weight, bias) in enumerate(zip(net.weights, net.biases, strict=True)):
        x = x @ weight[m] + bias[m]
        if layer < last:
            x = th.relu(x)
    return x


@pytest.mark.parametrize("reward", ["individual", "team"])
def test_target_is_min_of_twin_critics_at_smoothed_target_actions(reward):
    model = small_model(reward=reward, gamma=0.9, target_policy_noise=1.0, target_noise_clip=0.3)
    policy, data = model.policy, hand_batch()
    n = 2
    with th.no_grad():
        # Critic 1 of agent 0 and critic 2 of agent 1 read high: the min must take the other one.
        policy.critic_target.biases[-1][0] += 10.0
        policy.critic_target.biases[-1][n + 1] += 10.0
    th.manual_seed(123)
    targets = model.critic_targets(data)

    th.manual_seed(123)
    eps = (th.randn(3, n, 2) * 1.0).clamp(-0.3, 0.3)
    assert (eps.abs() == 0.3).any() and (eps.abs() < 0.3).any()  # clipping happens, not everywhere
    with th.no_grad():
        mu = th.stack(
            [th.tanh(member(policy.actor_target, i, data.next_observations[:, i])) for i in range(n)], 1
        )
        smoothed = (mu + eps).clamp(-1, 1)
        x = th.cat([data.next_observations.reshape(3, -1), smoothed.reshape(3, -1)], dim=1)
        q = th.stack(
            [th.cat([member(policy.critic_target, k * n + i, x) for i in range(n)], 1) for k in range(2)]
        )  # [critic, B, agent]
    assert th.all(q[0, :, 0] > q[1, :, 0]) and th.all(q[1, :, 1] > q[0, :, 1])
    if reward == "individual":
        rewards, dones = data.rewards, data.agent_dones
    else:
        rewards, dones = data.rewards.sum(1, keepdim=True).expand(3, n), data.dones.expand(3, n)
    expected = rewards + 0.9 * (1 - dones) * th.minimum(q[0], q[1])
    assert th.allclose(targets, expected, atol=1e-6)
    assert th.allclose(targets[:, 0], rewards[:, 0] + 0.9 * (1 - dones[:, 0]) * q[1, :, 0], atol=1e-6)

    # The noise is drawn anew at each target: two calls differ, zero noise gives the plain target.
    assert not th.allclose(model.critic_targets(data), targets)
    model.target_policy_noise = 0.0
    plain = th.stack(
        [th.tanh(member(policy.actor_target, i, data.next_observations[:, i])) for i in range(n)], 1
    )
    assert th.allclose(model.target_actions(data.next_observations), plain)


def test_critic_loss_sums_twin_critics_and_actor_loss_uses_critic_one():
    model = small_model()
    policy, data = model.policy, hand_batch()
    assert policy.n_critics == 2 and policy.critic.n_members == 4
    q = policy.all_q_values(data.observations, data.actions)
    assert q.shape == (3, 2, 2) and th.equal(policy.q_values(data.observations, data.actions), q[:, 0])

    policy.critic.zero_grad()
    policy.actor_losses(data.observations, data.actions).sum().backward()
    for param in policy.critic.parameters():  # members: critic-major, [k * N + i]
        assert param.grad[:2].abs().sum() > 0 and th.all(param.grad[2:] == 0)

    # One critic step regresses every member: all four critics move.
    model.learn(40)
    before = [p.detach().clone() for p in policy.critic.parameters()]
    model.train(gradient_steps=1, batch_size=8)
    for old, new in zip(before, policy.critic.parameters(), strict=True):
        assert all(not th.equal(old[m], new[m]) for m in range(4))

    targets = model.critic_targets(data).detach()
    q = policy.all_q_values(data.observations, data.actions)
    summed = sum(F.mse_loss(q[:, k], targets, reduction="none").mean(0).sum() for k in range(2))
    assert th.isclose(
        F.mse_loss(q, targets.unsqueeze(1).expand_as(q), reduction="none").mean(0).sum(), summed
    )


def _adam_steps(optimizer):
    return int(next(iter(optimizer.state.values()))["step"]) if optimizer.state else 0


@pytest.mark.parametrize("policy_delay", [2, 3])
def test_actor_and_targets_update_only_every_policy_delay_steps(policy_delay):
    model = small_model(policy_delay=policy_delay, max_grad_norm=None)
    model.learn(40)
    policy = model.policy
    for _ in range(2 * policy_delay + 1):
        n_before = model._n_updates
        snapshot = {
            name: [p.detach().clone() for p in net.parameters()]
            for name, net in (
                ("actor", policy.actor),
                ("actor_target", policy.actor_target),
                ("critic", policy.critic),
                ("critic_target", policy.critic_target),
            )
        }
        model.train(gradient_steps=1, batch_size=8)
        assert model._n_updates == n_before + 1
        actor_step = model._n_updates % policy_delay == 0
        for name, old in snapshot.items():
            net = getattr(policy, name)
            changed = any(not th.equal(a, b) for a, b in zip(old, net.parameters(), strict=True))
            assert changed == (actor_step or name == "critic"), (name, model._n_updates)

    # Several gradient steps in one call: count them over calls, as TD3 does.
    actor, critic, n = (
        _adam_steps(policy.actor_optimizer),
        _adam_steps(policy.critic_optimizer),
        model._n_updates,
    )
    model.train(gradient_steps=5, batch_size=8)
    assert _adam_steps(policy.critic_optimizer) == critic + 5
    assert _adam_steps(policy.actor_optimizer) == actor + sum(
        k % policy_delay == 0 for k in range(n + 1, n + 6)
    )
    assert "train/actor_loss" in model.logger.name_to_value


def test_reduces_to_maddpg_without_twin_critics_smoothing_and_delay():
    states = []
    for cls, kwargs in (
        (MADDPG, {}),
        (
            MATD3,
            dict(policy_delay=1, target_policy_noise=0.0, policy_kwargs=dict(net_arch=[16], n_critics=1)),
        ),
    ):
        model = small_model(cls, **kwargs)  # seeds the global generators, then trains at once
        model.learn(80)
        states.append(model.policy.state_dict())
    assert states[0].keys() == states[1].keys()
    for key, tensor in states[0].items():
        assert th.equal(tensor, states[1][key]), key


@pytest.mark.parametrize("reward", ["team", "individual"])
def test_matd3_reaches_joint_optimum(reward):
    """The one-step team game of the MADDPG test, MADDPG's settings there, twice the steps:
    with ``policy_delay=2`` half of the gradient steps move the actors."""
    settings = dict(
        learning_starts=400, batch_size=64, max_grad_norm=None, policy_kwargs=dict(net_arch=[64, 64])
    )
    model = small_model(n_envs=4, reward=reward, **settings)
    model.learn(10_000)  # 1250 environment steps of 4 copies x 2 agents
    actions, _ = model.predict(np.zeros((2, 2), np.float32), deterministic=True)
    assert np.abs(actions - TeamQuadraticGame().optima).max() < 0.1


def test_trains_saves_loads_and_predicts_identically_on_2a2l(tmp_path):
    case = Case(
        "matd3",
        MATD3,
        LANDMARKS,
        "agents",
        dict(policy_delay=3, target_policy_noise=0.1, target_noise_clip=0.2),
    )
    env = case.make_env()
    model = case.make_model(env)
    model.learn(200)
    obs = env.reset()
    before, _ = model.predict(obs, deterministic=True)
    model.save(tmp_path / "matd3")
    loaded = MATD3.load(tmp_path / "matd3", env=env)
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], before)
    assert (loaded.policy_delay, loaded.target_policy_noise, loaded.target_noise_clip) == (3, 0.1, 0.2)
    assert loaded.policy.n_critics == 2 and loaded._n_updates == model._n_updates
    for key, tensor in model.policy.state_dict().items():
        assert th.equal(tensor, loaded.policy.state_dict()[key]), key
    loaded.learn(40, reset_num_timesteps=False)
    assert loaded._n_updates > model._n_updates


def test_labels_are_beyond_the_paper_and_get_their_own_rows():
    assert ALGOS["matd3"].load_class() is MATD3 and ALGOS["matd3_team"].load_class() is MATD3
    assert method_label("matd3", {"reward": "individual"}) == "MATD3-Ind"
    assert method_label("matd3_team", {"reward": "team"}) == "MATD3-Team"
    assert method_label("matd3", {"reward": "team"}) == "MATD3-Team"  # from what ran
    assert {"MATD3-Ind", "MATD3-Team"}.isdisjoint(METHODS)
    values = {("MATD3-Team", LANDMARKS, "reward"): [70.0, 72.0], ("MQF", LANDMARKS, "reward"): [80.0]}
    rows = [
        line.split(" | ")[0].strip("| ")
        for line in render_table("1", values, paper=True).splitlines()[4:]
        if line.startswith("|")
    ]
    assert rows == [*METHODS, "MATD3-Team"]  # after the paper's methods, with no paper number
    assert "MATD3-Team" in render_table("1", values) and "vs –" in render_table("1", values, paper=True)
    assert render_table("1", values).endswith("Beyond the paper's methods (no paper number): MATD3-Team.")


def test_bad_input_is_refused_with_clear_errors():
    with pytest.raises(ValueError, match=r"policy_delay=0 is out of range"):
        small_model(policy_delay=0)
    with pytest.raises(ValueError, match=r"target_policy_noise=-0.1 is out of range"):
        small_model(target_policy_noise=-0.1)
    with pytest.raises(ValueError, match=r"target_noise_clip=-1 is out of range"):
        small_model(target_noise_clip=-1)
    with pytest.raises(ValueError, match=r"n_critics must be an integer >= 1, got 0"):
        small_model(policy_kwargs=dict(n_critics=0))
    with pytest.raises(ValueError, match=r"unknown reward 'shared'"):
        small_model(reward="shared")
