"""Mixers: VDN is an exact sum, QMIX is monotonic in every agent's Q-value."""

from __future__ import annotations

import pytest
import torch as th
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_mqf.common.mixers import QMixMixer, RunningStateNorm, VDNMixer, make_mixer

dims = st.fixed_dictionaries(
    {
        "n_agents": st.integers(1, 6),
        "state_dim": st.integers(1, 12),
        "batch": st.integers(1, 16),
        "seed": st.integers(0, 2**31 - 1),
    }
)


def random_inputs(n_agents: int, state_dim: int, batch: int, seed: int, scale: float = 5.0):
    gen = th.Generator().manual_seed(seed)
    qs = scale * th.randn(batch, n_agents, generator=gen)
    states = scale * th.randn(batch, state_dim, generator=gen)
    return qs, states


@settings(max_examples=40, deadline=None)
@given(dims)
def test_vdn_is_an_exact_sum(d):
    qs, states = random_inputs(d["n_agents"], d["state_dim"], d["batch"], d["seed"])
    mixer = make_mixer("vdn", d["n_agents"], d["state_dim"])
    assert isinstance(mixer, VDNMixer)
    out = mixer(qs, states)
    assert out.shape == (d["batch"], 1)
    assert th.equal(out, qs.sum(dim=1, keepdim=True))
    # the state does not matter
    assert th.equal(mixer(qs, None), out)


@pytest.mark.parametrize("weights", ["abs", "softmax"])
@settings(max_examples=40, deadline=None)
@given(d=dims)
def test_qmix_is_monotonic(d, weights):
    th.manual_seed(d["seed"])  # random initialisation
    mixer = make_mixer("qmix", d["n_agents"], d["state_dim"], embed_dim=8, hypernet_embed=16, weights=weights)
    assert isinstance(mixer, QMixMixer)
    qs, states = random_inputs(d["n_agents"], d["state_dim"], d["batch"], d["seed"] + 1)
    qs.requires_grad_(True)
    q_tot = mixer(qs, states)
    assert q_tot.shape == (d["batch"], 1)
    (grad,) = th.autograd.grad(q_tot.sum(), qs)  # rows are independent: grad[b, i] = dQ_tot[b] / dQ_i[b]
    assert (grad >= 0).all()
    # and Q_tot does not decrease when one agent's Q-value rises
    bumped = qs.detach().clone()
    bumped[:, 0] += 1.0
    assert (mixer(bumped, states) >= mixer(qs.detach(), states) - 1e-5).all()


@settings(max_examples=40, deadline=None)
@given(dims)
def test_softmax_weights_bound_the_total_gain_by_n_agents(d):
    """The gain that drives QMIX's overestimation (results/qmix/diagnosis.md) stays at most
    VDN's, on states of any scale, while abs weights exceed it there."""
    th.manual_seed(d["seed"])
    qs, states = random_inputs(d["n_agents"], d["state_dim"], d["batch"], d["seed"] + 1)
    gains = {}
    for weights in ("abs", "softmax"):
        th.manual_seed(d["seed"])
        mixer = QMixMixer(d["n_agents"], d["state_dim"], weights=weights)
        q = qs.clone().requires_grad_(True)
        (grad,) = th.autograd.grad(mixer(q, 10.0 * states).sum(), q)
        gains[weights] = grad.sum(-1)
    assert (gains["softmax"] >= 0).all() and (gains["softmax"] <= d["n_agents"] + 1e-4).all()
    assert gains["abs"].max() > d["n_agents"]


def test_softmax_weights_with_equal_weights_are_vdn_plus_state_terms():
    th.manual_seed(0)
    mixer = QMixMixer(n_agents=3, state_dim=4, weights="softmax")
    with th.no_grad():  # equal weights, and mixing units in ELU's linear part
        for layer in (mixer.hyper_w1[-1], mixer.hyper_w2[-1], mixer.hyper_b1):
            layer.weight.zero_()
            layer.bias.zero_()
        mixer.hyper_b1.bias.fill_(100.0)
    qs, states = random_inputs(3, 4, 6, 1)
    expected = VDNMixer(3)(qs) + 3 * 100.0 + mixer.hyper_v(states)
    th.testing.assert_close(mixer(qs, states), expected)


def test_qmix_depends_on_the_state_and_gradients_flow():
    th.manual_seed(0)
    mixer = QMixMixer(n_agents=3, state_dim=6)
    assert (mixer.embed_dim, mixer.hyper_w1[0].out_features) == (32, 64)
    qs, states = random_inputs(3, 6, 10, 0)
    out = mixer(qs, states)
    assert not th.allclose(out, mixer(qs, states + 1.0))
    qs.requires_grad_(True)
    states.requires_grad_(True)
    mixer(qs, states).pow(2).mean().backward()
    assert qs.grad is not None and states.grad is not None
    for name, param in mixer.named_parameters():
        assert param.grad is not None and th.isfinite(param.grad).all(), name
        assert param.grad.abs().sum() > 0, name


def test_leading_batch_dimensions():
    th.manual_seed(0)
    mixer = QMixMixer(n_agents=2, state_dim=4, embed_dim=5, hypernet_embed=7)
    qs, states = th.randn(3, 4, 2), th.randn(3, 4, 4)
    out = mixer(qs, states)
    assert out.shape == (3, 4, 1)
    flat = mixer(qs.reshape(12, 2), states.reshape(12, 4)).reshape(3, 4, 1)
    th.testing.assert_close(out, flat)
    assert VDNMixer(2)(qs).shape == (3, 4, 1)


def test_bad_inputs():
    with pytest.raises(ValueError, match=r"unknown mixer 'qtran'; valid mixers: \['qmix', 'vdn'\]"):
        make_mixer("qtran", 2, 4)
    with pytest.raises(ValueError, match="vdn mixer takes no options"):
        make_mixer("vdn", 2, 4, embed_dim=8)
    with pytest.raises(ValueError, match=r"unknown options \['hidden'\]"):
        make_mixer("qmix", 2, 4, hidden=8)
    with pytest.raises(ValueError, match="weights must be 'abs' or 'softmax', got 'relu'"):
        make_mixer("qmix", 2, 4, weights="relu")
    mixer = make_mixer("qmix", 2, 4)
    with pytest.raises(ValueError, match="n_agents=2"):
        mixer(th.zeros(5, 3), th.zeros(5, 4))
    with pytest.raises(ValueError, match=r"states must have shape \[5, 4\]"):
        mixer(th.zeros(5, 2), th.zeros(5, 3))
    with pytest.raises(ValueError, match="states must have shape"):
        mixer(th.zeros(5, 2), None)
    with pytest.raises(ValueError, match="n_agents=2"):
        VDNMixer(2)(th.zeros(5))


def test_running_state_norm_matches_the_stream_and_standardises():
    gen = th.Generator().manual_seed(0)
    mu, sigma = th.tensor([0.0, -3.0, 10.0]), th.tensor([1.0, 0.5, 4.0])
    batches = [mu + sigma * th.randn(n, 3, generator=gen) for n in (1, 7, 512, 100, 2000)]
    norm = RunningStateNorm(3, clip=10.0)
    for batch in batches:
        norm.update(batch)
    stream = th.cat(batches).double()
    assert norm.count.item() == pytest.approx(len(stream), abs=1e-3)
    assert th.allclose(norm.mean, stream.mean(0), atol=1e-6)
    assert th.allclose(norm.var, stream.var(0, unbiased=False), rtol=1e-4)
    standardised = norm(stream.float())
    assert standardised.dtype == th.float32
    assert th.allclose(standardised.mean(0), th.zeros(3), atol=1e-3)
    assert th.allclose(standardised.std(0, unbiased=False), th.ones(3), atol=1e-3)


def test_running_state_norm_clips_scales_and_starts_as_identity():
    norm = RunningStateNorm(2, clip=5.0)
    states = th.tensor([[0.5, -2.0], [100.0, -100.0]])
    assert th.allclose(norm(states), th.tensor([[0.5, -2.0], [5.0, -5.0]]), atol=1e-6)
    assert set(norm.state_dict()) == {"mean", "var", "count"}
    scaled = RunningStateNorm(2, clip=5.0, scale=0.1)
    assert th.allclose(scaled(states), 0.1 * norm(states))
    with pytest.raises(ValueError, match="scale"):
        RunningStateNorm(2, scale=0.0)
    with pytest.raises(ValueError, match="state_dim"):
        RunningStateNorm(0)
    with pytest.raises(ValueError, match="clip"):
        RunningStateNorm(2, clip=0.0)


@settings(max_examples=20, deadline=None)
@given(dims)
def test_qmix_on_standardised_states_stays_monotonic(d):
    qs, states = random_inputs(d["n_agents"], d["state_dim"], d["batch"], d["seed"], scale=10.0)
    th.manual_seed(d["seed"])
    norm = RunningStateNorm(d["state_dim"])
    norm.update(states)
    mixer = QMixMixer(d["n_agents"], d["state_dim"])
    qs.requires_grad_(True)
    mixer(qs, norm(states)).sum().backward()
    assert (qs.grad >= 0).all()


def test_softmax_weights_are_their_own_method_in_plots_and_reports():
    from sb3_mqf.zoo.algos import method_label

    assert method_label("mqf", {"mixer": "vdn"}) == "MQF"
    assert method_label("mqf_qmix", {"mixer": "qmix"}) == "MQF-QMIX"
    assert method_label("mqf_qmix", {"mixer": "qmix", "mixer_kwargs": {"weights": "abs"}}) == "MQF-QMIX"
    assert (
        method_label("mqf", {"mixer": "qmix", "mixer_kwargs": {"weights": "softmax"}}) == "MQF-QMIX-softmax"
    )
