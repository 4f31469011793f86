import numpy as np
import pytest
import torch as th
from bandits import QuadraticBandit
from gymnasium import spaces
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_mqf import QF
from sb3_mqf.common.basis import BASIS_NAMES, multi_indices
from sb3_mqf.qf.policies import QFunctionalPolicy


def make_policy(obs_dim=3, act_dim=2, **kwargs):
    obs_space = spaces.Box(-1, 1, (obs_dim,), np.float32)
    act_space = spaces.Box(-2, 3, (act_dim,), np.float32)
    return QFunctionalPolicy(obs_space, act_space, lambda _: 1e-3, net_arch=[16], **kwargs)


@settings(max_examples=25, deadline=None)
@given(
    basis=st.sampled_from(BASIS_NAMES),
    rank=st.integers(1, 3),
    n_agents=st.integers(1, 3),
    share=st.booleans(),
    n_critics=st.integers(1, 2),
    seed=st.integers(0, 2**16),
)
def test_q_values_equal_explicit_sum_over_basis_terms(basis, rank, n_agents, share, n_critics, seed):
    th.manual_seed(seed)
    policy = make_policy(
        basis=basis, rank=rank, n_agents=n_agents, share_parameters=share, n_critics=n_critics
    )
    obs = th.rand(4, n_agents, 3)
    actions = th.rand(4, n_agents, 2) * 2 - 1
    q = policy.q_values(obs, actions)
    coeffs = policy.coefficients(obs)
    k = multi_indices(2, rank)
    expected = th.zeros(4, n_critics, n_agents)
    for term, (k1, k2) in enumerate(k.tolist()):
        a1, a2 = actions[..., 0], actions[..., 1]
        if basis == "polynomial":
            phi = [a1**k1 * a2**k2]
        elif basis == "legendre":
            legendre = lambda n, t: [th.ones_like(t), t, 0.5 * (3 * t**2 - 1), 0.5 * (5 * t**3 - 3 * t)][n]  # noqa: E731
            phi = [legendre(k1, a1) * legendre(k2, a2)]
        else:
            phase = np.pi / 2 * (k1 * a1 + k2 * a2)
            phi = [th.cos(phase), th.sin(phase)]
        for part, value in enumerate(phi):
            expected += coeffs[..., term + part * len(k)] * value.unsqueeze(1)
    assert th.allclose(q, expected, atol=1e-4)


def test_greedy_is_the_best_of_the_shared_set():
    policy = make_policy(n_agents=2, share_parameters=False, n_critics=2)
    obs = th.rand(5, 2, 3)
    th.manual_seed(1)
    actions, values = policy.greedy(obs)
    th.manual_seed(1)
    candidates, _ = policy.sampler.sample()
    q = th.stack([policy.q_values(obs, c.expand(5, 2, 2)).min(dim=1).values for c in candidates], -1)
    assert th.allclose(values, q.max(-1).values, atol=1e-5)
    assert th.allclose(actions, candidates[q.argmax(-1)])


def test_sampled_sets_are_torch_uniforms_on_the_box():
    """A fresh set is ``2 * rand - 1`` of torch's seeded generator, so a seed gives the runs it gave before."""
    policy = make_policy(n_action_samples=500)
    th.manual_seed(4)
    actions, features = policy.sampler.sample()
    th.manual_seed(4)
    th.testing.assert_close(actions, 2.0 * th.rand(500, 2) - 1.0, rtol=0, atol=0)
    assert actions.min() >= -1 and actions.max() <= 1
    th.testing.assert_close(features, policy.basis(actions).T)
    fixed = th.Generator().manual_seed(0)
    th.testing.assert_close(
        policy.sampler.eval_actions, 2.0 * th.rand(500, 2, generator=fixed) - 1.0, rtol=0, atol=0
    )


@pytest.mark.parametrize("n_critics", [1, 2])
@pytest.mark.parametrize("values_per_block", [1, 7, 300])
def test_blocked_max_equals_the_max_in_one_piece(n_critics, values_per_block):
    """Scoring candidates in blocks gives the one-piece max and argmax (ties to the first)."""
    blocked = make_policy(
        n_agents=2, share_parameters=False, n_critics=n_critics, values_per_block=values_per_block
    )
    whole = make_policy(n_agents=2, share_parameters=False, n_critics=n_critics, values_per_block=None)
    whole.load_state_dict(blocked.state_dict())
    obs = th.rand(6, 2, 3)
    coefficients = blocked.coefficients(obs)
    candidates, features = blocked.sampler.sample()  # features feature-major, [n_terms, K]
    th.testing.assert_close(features, blocked.basis(candidates).T)  # the row-major basis, transposed
    features = th.cat([features, features[:, :5]], dim=1)  # repeated candidates: ties go to the first copy
    scores = (coefficients @ features).min(dim=1).values  # [B, N, K], the unblocked computation
    values, best = blocked._best_candidates(coefficients, features)
    assert th.allclose(values, scores.max(-1).values) and th.equal(best, scores.argmax(-1))
    assert th.allclose(blocked._best_candidates(coefficients, features, with_index=False)[0], values)
    for deterministic in (True,):
        a, v = blocked.greedy(obs, deterministic=deterministic)
        b, w = whole.greedy(obs, deterministic=deterministic)
        assert th.equal(a, b) and th.allclose(v, w)
    for double_q in (False, True):
        th.manual_seed(3)
        x = blocked.next_values(obs, double_q)
        th.manual_seed(3)
        assert th.allclose(x, whole.next_values(obs, double_q))


def test_separate_agent_networks_differ_and_agent_id_is_used():
    obs = th.rand(3, 1, 3).expand(3, 2, 3)  # both agents see the same observation
    separate = make_policy(n_agents=2, share_parameters=False).coefficients(obs)
    assert not th.allclose(separate[:, :, 0], separate[:, :, 1])
    shared = make_policy(n_agents=2, share_parameters=True).coefficients(obs)
    assert th.allclose(shared[:, :, 0], shared[:, :, 1])
    with_id = make_policy(n_agents=2, share_parameters=True, agent_id=True).coefficients(obs)
    assert not th.allclose(with_id[:, :, 0], with_id[:, :, 1])


@pytest.mark.parametrize(("optimum", "low", "high"), [((0.5, -0.3), -1.0, 1.0), ((2.5, 1.2), 0.0, 4.0)])
def test_qf_learns_bandit_optimum(optimum, low, high):
    model = QF(
        "MlpQFunctional",
        QuadraticBandit(optimum, low, high),
        learning_rate=1e-3,
        learning_starts=200,
        batch_size=64,
        exploration_fraction=0.3,
        exploration_final_eps=0.1,
        policy_kwargs=dict(net_arch=[64, 64]),
        seed=0,
    )
    model.learn(2000)
    action, _ = model.predict(np.zeros(1, np.float32), deterministic=True)
    assert np.abs(action - np.asarray(optimum)).max() < 0.1


def test_epsilon_greedy_explores_per_row():
    model = QF(
        "MlpQFunctional", QuadraticBandit(), exploration_initial_eps=1.0, policy_kwargs=dict(net_arch=[8])
    )
    model.exploration_rate = 0.5
    obs = np.zeros((400, 1), np.float32)
    greedy, _ = model.predict(obs, deterministic=True)
    explored, _ = model.predict(obs, deterministic=False)
    changed = (np.abs(explored - greedy) > 1e-6).any(axis=1).mean()
    assert 0.35 < changed < 0.65


class _DiscreteEnv(QuadraticBandit):
    def __init__(self):
        super().__init__()
        self.action_space = spaces.Discrete(3)


class _UnboundedEnv(QuadraticBandit):
    def __init__(self):
        super().__init__()
        self.action_space = spaces.Box(-np.inf, np.inf, (2,), np.float32)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: QF("MlpQFunctional", _DiscreteEnv()), "continuous Box action space, got Discrete\\(3\\)"),
        (lambda: QF("MlpQFunctional", _UnboundedEnv()), "bounded Box action space.*finite"),
        (
            lambda: QF("MlpQFunctional", QuadraticBandit(), policy_kwargs=dict(basis="wavelet")),
            "Unknown basis 'wavelet'",
        ),
        (
            lambda: QF("MlpQFunctional", QuadraticBandit(), policy_kwargs=dict(rank=0)),
            "rank must be an integer >= 1, got 0",
        ),
        (
            lambda: QF("MlpQFunctional", QuadraticBandit(), policy_kwargs=dict(n_action_samples=0)),
            "n_action_samples must be an integer >= 1, got 0",
        ),
        (lambda: QF("MlpQFunctional", QuadraticBandit(), loss="l1"), "Unknown loss 'l1'.*mse, huber"),
    ],
)
def test_bad_input_errors(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_double_q_values_are_the_target_at_the_online_argmax():
    policy = make_policy(n_agents=2, share_parameters=False, n_critics=2)
    obs = th.rand(5, 2, 3)
    for seed in (3, 4):  # the target is a copy of the online network: double Q is the plain max
        th.manual_seed(seed)
        plain = policy.next_values(obs)
        th.manual_seed(seed)
        assert th.allclose(policy.next_values(obs, double_q=True), plain, atol=1e-6)
    with th.no_grad():
        for param in policy.q_net.parameters():
            param.add_(0.3 * th.randn_like(param))
    th.manual_seed(7)
    double = policy.next_values(obs, double_q=True)
    th.manual_seed(7)
    candidates, _ = policy.sampler.sample()
    online = th.stack([policy.q_values(obs, c.expand(5, 2, 2)).min(dim=1).values for c in candidates], -1)
    target = th.stack(
        [policy.q_values(obs, c.expand(5, 2, 2), target=True).min(dim=1).values for c in candidates], -1
    )
    expected = target.gather(-1, online.argmax(-1, keepdim=True)).squeeze(-1)
    assert th.allclose(double, expected, atol=1e-5)
    assert th.all(double <= target.max(-1).values + 1e-6) and not th.allclose(double, target.max(-1).values)


@pytest.mark.parametrize("cls", ["QF", "MADDPG", "IDDPG"])
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(gamma=5), r"gamma=5 is out of range: expected a number in \[0, 1\]"),
        (dict(tau=2.0), r"tau=2.0 is out of range: expected a number in \(0, 1\]"),
        (dict(buffer_size=0), r"buffer_size=0 is out of range: expected an integer >= 1"),
        (dict(batch_size=-1), r"batch_size=-1 is out of range"),
        (dict(learning_starts=-5), r"learning_starts=-5 is out of range"),
        (dict(gradient_steps=0), r"gradient_steps=0 is out of range"),
        (dict(buffer_size=100, batch_size=512), r"batch_size=512 is larger than the replay buffer holds"),
    ],
)
def test_off_policy_settings_out_of_range_are_refused(cls, kwargs, match):
    from bandits import TeamQuadraticGame

    from sb3_mqf import IDDPG, MADDPG
    from sb3_mqf.envs import make_vec_env

    if cls == "QF":
        build = lambda: QF("MlpQFunctional", QuadraticBandit(), **kwargs)  # noqa: E731
    else:
        algo = {"MADDPG": MADDPG, "IDDPG": IDDPG}[cls]
        build = lambda: algo("MlpPolicy", make_vec_env(TeamQuadraticGame), **kwargs)  # noqa: E731
    with pytest.raises(ValueError, match=match):
        build()


def test_exploration_schedule_and_budget_are_checked():
    with pytest.raises(ValueError, match=r"exploration_final_eps=0.5 is above exploration_initial_eps=0.1"):
        QF("MlpQFunctional", QuadraticBandit(), exploration_initial_eps=0.1, exploration_final_eps=0.5)
    with pytest.raises(ValueError, match=r"exploration_fraction=-0.1 is out of range"):
        QF("MlpQFunctional", QuadraticBandit(), exploration_fraction=-0.1)
    model = QF("MlpQFunctional", QuadraticBandit(), learning_starts=100, batch_size=8)
    with pytest.warns(UserWarning, match=r"learning_starts=100 is not below the budget of 100 timesteps"):
        model.learn(100)
    assert model._n_updates == 0
    model.learn(1, reset_num_timesteps=False)  # one step past the warm-up: one gradient step
    assert model._n_updates == 1
