"""The authors' code's settings as options: each one pinned on a hand-built case.

Defaults are the paper's text; every option here changes nothing unless it is set.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
import torch as th
from bandits import TeamQuadraticGame
from stable_baselines3.common.logger import configure
from test_buffers import ACT_SPACE, OBS_SPACE, check_joint_rows, fill
from test_vec_env import CounterEnv

from sb3_mqf import CQF, IQF, MQF
from sb3_mqf.common.buffers import JointReplayBuffer
from sb3_mqf.envs import make_env, make_vec_env
from sb3_mqf.zoo.hyperparams import load_entry
from sb3_mqf.zoo.safe_eval import safe_eval

SMALL = dict(learning_starts=10, batch_size=8, policy_kwargs=dict(net_arch=[8]))


def counter(**kwargs):
    return make_vec_env(functools.partial(CounterEnv, n_agents=2, max_cycles=5, **kwargs), n_envs=1, seed=0)


# -- independent minibatches and the mixed terminal rule -----------------------------


def test_per_agent_rows_are_each_agents_own_transitions_from_different_time_steps():
    buffer = JointReplayBuffer(40, OBS_SPACE, ACT_SPACE, "cpu", n_envs=2 * 2, n_agents=2)
    fill(buffer, 10, dones_fn=lambda t: np.full(4, t % 3 == 0))
    np.random.seed(0)
    rows = buffer.sample_per_agent(256)
    obs = rows.observations.numpy()
    t, copy, agent = obs[..., 0], obs[..., 1], obs[..., 2]
    np.testing.assert_array_equal(agent, np.broadcast_to([0, 1], agent.shape))
    # each agent's fields are one stored transition of that agent
    np.testing.assert_array_equal(rows.next_observations.numpy()[..., 0], t + 1)
    np.testing.assert_array_equal(rows.actions.numpy()[..., 0], t * 1000 + copy)
    np.testing.assert_array_equal(rows.rewards.numpy(), t * 100 + copy * 10 + agent)
    np.testing.assert_array_equal(rows.agent_dones.numpy(), (t % 3 == 0).astype(np.float32))
    # ... drawn on their own: rows mix time steps and copies, every time step is reached
    assert (t[:, 0] != t[:, 1]).mean() > 0.8 and (copy[:, 0] != copy[:, 1]).any()
    assert set(np.unique(t)) == set(range(10))
    np.testing.assert_array_equal(rows.dones.numpy()[:, 0], rows.agent_dones.numpy().max(1))


def test_joint_sampling_is_unchanged_by_the_per_agent_path():
    buffer = JointReplayBuffer(120, OBS_SPACE, ACT_SPACE, "cpu", n_envs=3 * 2, n_agents=2)
    fill(buffer, 10)
    np.random.seed(3)
    t, copy = check_joint_rows(buffer.sample(16), 2)
    np.random.seed(3)  # SB3's draw of time steps, then one copy per row: as before the per-agent path
    np.testing.assert_array_equal(t, np.random.randint(0, buffer.pos, size=16))
    np.testing.assert_array_equal(copy, np.random.randint(0, 3, size=16))


def authors_target_loop(batch, next_values, gamma, clip):
    """The authors' mixed target written out (training_mqf.py L381-392), row by row, agent by agent."""
    rows, agents = batch.rewards.shape
    y = th.zeros(rows)
    for b in range(rows):
        r_total = sum(float(np.clip(batch.rewards[b, i], -clip, clip)) for i in range(agents))
        q_star_total = sum(float(next_values[b, i]) for i in range(agents))
        done_total = all(bool(batch.agent_dones[b, i]) for i in range(agents))
        y[b] = r_total + gamma * q_star_total * (1 - int(done_total))
    return y


def test_mqf_authors_target_on_independent_rows_equals_an_explicit_loop():
    model = MQF(
        "MlpQFunctional",
        counter(),
        independent_minibatches=True,
        mixed_terminal="all",
        reward_clip=0.6,
        gamma=0.9,
        **SMALL,
    )
    model.learn(60)
    batch = model._agent_batch(model._sample_replay(8))
    batch = batch._replace(
        rewards=th.tensor([[0.5, 1.0], [-2.0, 0.1]] * 4),  # before the clip: clip applies in _agent_batch
        agent_dones=th.tensor([[1.0, 1.0], [1.0, 0.0], [0.0, 1.0], [0.0, 0.0]] * 2),
    )
    clipped = batch._replace(rewards=batch.rewards.clamp(-0.6, 0.6))
    th.manual_seed(5)
    _, targets = model._predictions_and_targets(clipped)
    th.manual_seed(5)
    next_values = model.policy.next_values(batch.next_observations, False)
    expected = authors_target_loop(batch, next_values, 0.9, 0.6)
    assert th.allclose(targets[:, 0, 0], expected, atol=1e-5)
    # only the row where every agent is terminal skips the bootstrap
    assert th.allclose(targets[0::4, 0, 0], th.tensor(0.5 + 0.6).expand(2))
    assert not th.allclose(targets[1::4, 0, 0], th.tensor(-0.6 + 0.1).expand(2))


def test_mixed_terminal_any_is_the_default_and_all_needs_every_agent():
    model = MQF("MlpQFunctional", counter(), gamma=0.9, **SMALL)
    assert model.mixed_terminal == "any" and not model.independent_minibatches
    model.learn(30)
    batch = model._agent_batch(model.replay_buffer.sample(4))
    batch = batch._replace(rewards=th.zeros(4, 2), agent_dones=th.tensor([[1.0, 0.0]] * 4))
    _, targets = model._predictions_and_targets(batch)
    assert (targets == 0).all()
    model.mixed_terminal = "all"
    _, targets = model._predictions_and_targets(batch)
    assert (targets != 0).all()
    with pytest.raises(ValueError, match="mixed_terminal 'some'"):
        MQF("MlpQFunctional", counter(), mixed_terminal="some")


def test_mqf_trains_with_independent_minibatches():
    model = MQF("MlpQFunctional", counter(), independent_minibatches=True, **SMALL)
    model.learn(60)
    assert model._n_updates > 0 and all(th.isfinite(p).all() for p in model.policy.parameters())


def test_independent_minibatches_refuse_a_mixer_with_a_state():
    """Rows of different time steps have no global state for QMIX to condition on."""
    with pytest.raises(ValueError, match="independent_minibatches=True with mixer='qmix'.*mixer='vdn'"):
        MQF("MlpQFunctional", counter(), mixer="qmix", independent_minibatches=True)


def test_the_summed_update_over_independent_rows_learns_each_agents_own_q_not_vdns():
    """The fixed point on a one-step game with a known answer. Agent 0's action alone sets the team
    reward -(a_0 - 0.5)^2, shared in halves, and the data's a_1 copies a_0 with noise. With a constant
    observation and the degree-2 basis each Q_i is a quadratic in a_i, so each update's fixed point
    is a least-squares fit: VDN on joint rows fits the team reward on (a_0, a_1) together, Q_1 flat;
    the summed update over independently drawn rows fits each Q_i on its own (a_i, r_i), as IQF
    does, and Q_1 takes agent 0's curve through the correlation. (MSE: Huber's fixed point is
    another estimator.) Values are compared up to a constant, which the sum cannot tell apart."""
    n = 2000
    rng = np.random.default_rng(0)
    a0 = rng.uniform(-1, 1, n)
    a1 = np.clip(a0 + rng.normal(0, 0.3, n), -1, 1)
    team = -((a0 - 0.5) ** 2)
    grid = np.linspace(-1, 1, 21)

    def centred_fit(actions, rewards):  # least squares on (1, a, a^2), on the grid, less its mean
        basis = np.stack([np.ones_like(actions), actions, actions**2], axis=1)
        coef = np.linalg.lstsq(basis, rewards, rcond=None)[0]
        values = coef[0] + coef[1] * grid + coef[2] * grid**2
        return values - values.mean()

    own = np.stack([centred_fit(a0, team / 2), centred_fit(a1, team / 2)], axis=1)
    vdn = np.stack([centred_fit(a0, team), np.zeros_like(grid)], axis=1)
    env = make_vec_env(functools.partial(TeamQuadraticGame, optima=((0.5,), (0.0,))), n_envs=1, seed=0)
    learned = {}
    for name, cls, kwargs in [
        ("vdn", MQF, {}),
        ("summed, independent rows", MQF, dict(independent_minibatches=True)),
        ("iqf", IQF, {}),
    ]:
        model = cls(
            "MlpQFunctional",
            env,
            buffer_size=n,
            learning_rate=1e-2,
            seed=0,
            policy_kwargs=dict(net_arch=[16], n_action_samples=32),
            **kwargs,
        )
        model.set_logger(configure(None, []))
        zeros = np.zeros((2, 2), np.float32)
        for t in range(n):
            actions = np.array([[a0[t]], [a1[t]]], np.float32)
            model.replay_buffer.add(
                zeros, zeros, actions, np.full(2, team[t] / 2), np.ones(2, bool), [{}, {}]
            )
        model.train(gradient_steps=600, batch_size=256)
        with th.no_grad():
            q = model.policy.q_values(
                th.zeros(len(grid), 2, 2), th.tensor(np.repeat(grid[:, None, None], 2, 1), dtype=th.float32)
            )[:, 0].numpy()
        learned[name] = q - q.mean(axis=0)
    for name, expected, other in [
        ("vdn", vdn, own),
        ("summed, independent rows", own, vdn),
        ("iqf", own, vdn),
    ]:
        assert np.abs(learned[name] - expected).max() < 0.1, name
        assert np.abs(learned[name] - other).max() > 0.4, name


# -- reward clip ------------------------------------------------------------------


@pytest.mark.parametrize("cls", [IQF, MQF])
def test_reward_clip_bounds_each_agents_reward_before_the_target(cls):
    model = cls("MlpQFunctional", counter(), reward_clip=1.5, **SMALL)
    model.learn(30)
    data = model.replay_buffer.sample(4)
    data = data._replace(rewards=th.tensor([[3.0, -7.0], [1.0, 0.5], [-1.6, 2.0], [0.0, 0.0]]))
    np.testing.assert_allclose(
        model._agent_batch(data).rewards.numpy(), [[1.5, -1.5], [1.0, 0.5], [-1.5, 1.5], [0.0, 0.0]]
    )
    model.reward_clip = None
    assert model._agent_batch(data).rewards[0, 1] == -7.0


@pytest.mark.parametrize("value", [0, -1, float("inf"), float("nan")])
def test_reward_clip_and_episode_power_refuse_bad_values(value):
    with pytest.raises(ValueError, match="reward_clip"):
        IQF("MlpQFunctional", counter(), reward_clip=value)
    with pytest.raises(ValueError, match="exploration_episode_power"):
        IQF("MlpQFunctional", counter(), exploration_episode_power=value)
    with pytest.raises(ValueError, match="stored_action_scale"):
        IQF("MlpQFunctional", counter(), stored_action_scale=value)


# -- epsilon by episode -------------------------------------------------------------


def test_epsilon_is_one_over_the_episode_power_counted_after_the_warm_up():
    model = IQF(
        "MlpQFunctional",
        counter(),
        exploration_episode_power=5,
        learning_starts=20,
        batch_size=4,
        policy_kwargs=dict(net_arch=[8]),
    )
    model.learn(2 * 40)  # CounterEnv: 5-step episodes; 10 warm-up env steps = 2 episodes, not counted
    assert model._warmup_episodes == 2 * 2  # SB3 counts one episode per agent
    # the last call came at env step 40, before its episode end was counted: 7 done, 5 since the warm-up
    assert model.exploration_rate == pytest.approx(6**-0.2)
    fresh = IQF("MlpQFunctional", counter(), exploration_episode_power=5, learning_starts=20)
    fresh.set_logger(configure(None, []))
    for timesteps, episodes, epsilon in [(20, 4, 1.0), (22, 4, 1.0), (30, 6, 2**-0.2), (80, 16, 7**-0.2)]:
        fresh.num_timesteps, fresh._episode_num = timesteps, episodes
        fresh._on_step()
        assert fresh.exploration_rate == pytest.approx(epsilon), (timesteps, episodes)


def test_linear_epsilon_is_the_default():
    model = IQF("MlpQFunctional", counter(), exploration_fraction=0.5, **SMALL)
    assert model.exploration_episode_power is None
    model.learn(2 * 20)
    assert model.exploration_rate == pytest.approx(0.05)


# -- greedy warm-up and stored action scale ---------------------------------------------


def test_greedy_warm_up_acts_with_the_untrained_network():
    env = make_vec_env(TeamQuadraticGame, n_envs=1, seed=0)
    model = MQF(
        "MlpQFunctional",
        env,
        warmup_policy="greedy",
        learning_starts=1000,
        batch_size=8,
        policy_kwargs=dict(net_arch=[8], n_action_samples=4000),
    )
    model.learn(40)
    obs = np.zeros((2, 2), np.float32)
    greedy, _ = model.policy.predict(obs, deterministic=True)
    stored = model.replay_buffer.actions[: model.replay_buffer.pos].reshape(-1, 2, env.action_space.shape[0])
    # the bandit's observation never changes: each warm-up action is the untrained greedy one
    # (fresh candidates each step, so close to, not equal to, the fixed-set greedy action)
    assert np.abs(stored - greedy[None]).max() < 0.2
    uniform = MQF("MlpQFunctional", env, learning_starts=1000, batch_size=8, policy_kwargs=dict(net_arch=[8]))
    uniform.learn(40)
    spread = uniform.replay_buffer.actions[: uniform.replay_buffer.pos].std()
    assert spread > 0.4 and stored.std(axis=0).max() < 0.1
    with pytest.raises(ValueError, match="warmup_policy 'noisy'"):
        MQF("MlpQFunctional", env, warmup_policy="noisy")


def test_stored_action_scale_multiplies_what_replay_holds_not_what_the_env_gets():
    seen = []

    class Recording(CounterEnv):
        def step(self, actions):
            seen.append(np.stack([actions[a] for a in self.possible_agents]))
            return super().step(actions)

    env = make_vec_env(functools.partial(Recording, n_agents=2, max_cycles=5), n_envs=1, seed=0)
    model = IQF(
        "MlpQFunctional",
        env,
        stored_action_scale=5.0,
        learning_starts=10,
        batch_size=4,
        policy_kwargs=dict(net_arch=[8]),
    )
    model.learn(2 * 12)
    acted = np.stack(seen)[: model.replay_buffer.pos]
    np.testing.assert_allclose(model.replay_buffer.actions[: model.replay_buffer.pos], 5.0 * acted, rtol=1e-6)
    assert np.abs(acted).max() <= 1.0 and np.abs(model.replay_buffer.actions).max() > 1.0


# -- time limits as terminals ---------------------------------------------------------------


def test_handle_timeout_termination_false_makes_the_time_limit_a_terminal():
    default = IQF("MlpQFunctional", counter(), **SMALL)
    authors = IQF(
        "MlpQFunctional", counter(), replay_buffer_kwargs=dict(handle_timeout_termination=False), **SMALL
    )
    for model in (default, authors):
        model.learn(2 * 20)
    # episodes end only by the 5-step limit: a truncation, bootstrapped unless it counts as terminal
    ends = np.arange(4, 20, 5)
    assert (default.replay_buffer._get_samples(ends).agent_dones == 0).all()
    assert (authors.replay_buffer._get_samples(ends).agent_dones == 1).all()
    assert (authors.replay_buffer._get_samples(ends - 1).agent_dones == 0).all()


# -- the presets --------------------------------------------------------------------------


BUDGETS = {  # the authors' --max_step (services/)
    "LandmarkCapture-2A2L-v0": 500_000,
    "LandmarkCapture-5A5L-v0": 500_000,
    "PredatorPrey-SPP-v0": 6_000_000,
    "PredatorPrey-ICPP-v0": 2_000_000,
    "MultiWalkerLegs-2A1W-v0": 1_000_000,
    "MultiWalkerLegs-4A2W-v0": 1_500_000,
}


@pytest.mark.parametrize("env_id", BUDGETS)
@pytest.mark.parametrize("algo", ["mqf_authors", "iqf_authors"])
def test_presets_hold_the_authors_settings(algo, env_id):
    entry, _ = load_entry(algo, env_id)
    paper, _ = load_entry(algo.split("_")[0], env_id)
    walker = env_id.startswith("MultiWalker")
    assert entry["n_timesteps"] == BUDGETS[env_id]
    assert entry["tau"] == 0.01 and entry["reward_clip"] == 100 and entry["share_parameters"] is False
    kwargs = safe_eval(entry["policy_kwargs"])
    paper_kwargs = safe_eval(paper["policy_kwargs"])
    assert len(kwargs["net_arch"]) == len(paper_kwargs["net_arch"]) + 1  # num_layers builds one more
    assert kwargs["scale_by_norm"] is True and kwargs["n_action_samples"] == 10_000
    assert entry["loss"] == ("huber" if algo == "mqf_authors" else "mse")
    assert entry.get("independent_minibatches", False) is (algo == "mqf_authors")
    if env_id.startswith("Landmark"):
        assert entry["exploration_episode_power"] == 5 and "noise_type" not in entry
    else:
        assert entry["noise_std"] == 0.05 and entry["exploration_initial_eps"] == 0.0
    assert entry.get("warmup_policy", "uniform") == ("uniform" if walker else "greedy")
    assert entry.get("stored_action_scale", 1.0) == (1.0 if walker else 5.0 if "Landmark" in env_id else 3.0)
    assert (entry.get("replay_buffer_kwargs") == {"handle_timeout_termination": False}) is walker


def test_cqf_takes_the_same_options():
    model = CQF(
        "MlpQFunctional",
        make_vec_env(functools.partial(CounterEnv, n_agents=2), layout="central"),
        reward_clip=2.0,
        exploration_episode_power=5,
        **SMALL,
    )
    model.learn(20)
    assert model.reward_clip == 2.0 and 0 < model.exploration_rate <= 1


def test_config_names_the_episode_epsilon_instead_of_a_decay_length():
    from sb3_mqf.zoo.hyperparams import schedule_lengths

    entry, _ = load_entry("mqf_authors", "LandmarkCapture-5A5L-v0")
    schedules = schedule_lengths({**entry, "n_timesteps": 50_000, "full_n_timesteps": 500_000})
    assert schedules["exploration"] == "1 / episode^(1/5)" and "exploration_env_steps" not in schedules
    paper, _ = load_entry("mqf", "LandmarkCapture-5A5L-v0")
    assert schedule_lengths(paper)["exploration_env_steps"] == 50_000


def test_on_the_landmarks_the_terminal_rule_and_the_reward_clip_change_nothing():
    """Why the ablation has no `a_terminal_any` or `a_no_reward_clip` cells on 5A5L.

    The landmarks end at the time limit only (no terminal to combine) and pay at most 1 an agent
    a step (under the clip of 100), so training with either setting flipped is the same run.
    """

    def trained(**settings):
        model = MQF(
            "MlpQFunctional",
            make_vec_env("LandmarkCapture-5A5L-v0", seed=0),
            independent_minibatches=True,
            loss="huber",
            seed=0,
            **SMALL,
            **settings,
        )
        model.learn(120)  # 2.4 episodes of 50 steps: time limits reached and stored
        assert model.replay_buffer.rewards.max() <= 1.0
        return th.nn.utils.parameters_to_vector(model.policy.parameters()).detach()

    authors = trained(mixed_terminal="all", reward_clip=100)
    assert th.equal(authors, trained(mixed_terminal="any", reward_clip=100))
    assert th.equal(authors, trained(mixed_terminal="all", reward_clip=None))
    assert not th.equal(authors, trained(mixed_terminal="all", reward_clip=0.5))  # a clip that acts


def test_on_the_walkers_episodes_end_at_terminals_that_pay_below_the_clip():
    """Where the same two settings act: random walkers fall, and the fall pays under -100."""
    env = make_env("MultiWalkerLegs-2A1W-v0")
    lowest, terminal_episodes = 0.0, 0
    for seed in range(3):
        env.reset(seed=seed)
        for i, agent in enumerate(env.agents):
            env.action_space(agent).seed(seed * 10 + i)
        ended = False
        while env.agents:
            _, rewards, terminations, _, _ = env.step({a: env.action_space(a).sample() for a in env.agents})
            lowest = min(lowest, *rewards.values())
            ended |= any(terminations.values())
        terminal_episodes += ended
    assert terminal_episodes == 3 and lowest < -100
