"""Mixers: VDN is an exact sum, QMIX is monotonic in every agent's Q-value."""

from __future__ import annotations

import pytest
import torch as th
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_mqf.common.mixers import QMixMixer, VDNMixer, make_mixer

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


@settings(max_examples=40, deadline=None)
@given(dims)
def test_qmix_is_monotonic(d):
    th.manual_seed(d["seed"])  # random initialisation
    mixer = make_mixer("qmix", d["n_agents"], d["state_dim"], embed_dim=8, hypernet_embed=16)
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
    mixer = make_mixer("qmix", 2, 4)
    with pytest.raises(ValueError, match="n_agents=2"):
        mixer(th.zeros(5, 3), th.zeros(5, 4))
    with pytest.raises(ValueError, match=r"states must have shape \[5, 4\]"):
        mixer(th.zeros(5, 2), th.zeros(5, 3))
    with pytest.raises(ValueError, match="states must have shape"):
        mixer(th.zeros(5, 2), None)
    with pytest.raises(ValueError, match="n_agents=2"):
        VDNMixer(2)(th.zeros(5))
