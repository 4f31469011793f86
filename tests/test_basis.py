import math

import numpy as np
import pytest
import torch as th
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_mqf.common.action_sampling import ActionSampler
from sb3_mqf.common.basis import BASIS_NAMES, ActionBasis, multi_indices


@pytest.mark.parametrize("basis", BASIS_NAMES)
@pytest.mark.parametrize(("d", "rank"), [(1, 1), (2, 2), (2, 3), (6, 3), (4, 2)])
def test_term_counts(basis, d, rank):
    b = ActionBasis(d, rank, basis)
    expected = math.comb(rank + d, d) * (2 if basis == "fourier" else 1)
    assert b.n_terms == expected
    assert b(th.zeros(5, d)).shape == (5, expected)


def test_paper_sizes():
    assert ActionBasis(2, 2).n_terms == 6
    assert ActionBasis(6, 3).n_terms == 84


def test_multi_indices_order_and_bound():
    k = multi_indices(2, 2)
    assert k.tolist() == [[0, 0], [1, 0], [0, 1], [2, 0], [1, 1], [0, 2]]
    assert (multi_indices(3, 4).sum(dim=1) <= 4).all()


def test_polynomial_values_by_hand():
    a = th.tensor([[0.5, -2.0]])
    # terms: 1, x, y, x^2, xy, y^2
    expected = th.tensor([[1.0, 0.5, -2.0, 0.25, -1.0, 4.0]])
    assert th.allclose(ActionBasis(2, 2, "polynomial")(a), expected)


def test_polynomial_terms_are_products_of_the_action_components():
    """Each monomial is ``prod_j a_j**k_j`` (rank 4, 3 dims); at rank 2 exactly the products ``a_i * a_j``."""
    a = th.rand(50, 3, dtype=th.float64) * 2 - 1
    k = multi_indices(3, 4)
    th.testing.assert_close(ActionBasis(3, 4)(a), (a.unsqueeze(1) ** k).prod(dim=-1))
    a = th.rand(50, 2) * 2 - 1
    x, y = a[:, 0], a[:, 1]
    exact = th.stack([th.ones_like(x), x, y, x * x, x * y, y * y], dim=1)
    assert th.equal(ActionBasis(2, 2)(a), exact)


@pytest.mark.parametrize("basis", ["polynomial", "legendre"])
def test_basis_is_differentiable_in_the_actions(basis):
    """Gradients flow back to the actions (the products are in place, without ``out=``)."""
    a = (th.rand(5, 2, dtype=th.float64) * 2 - 1).requires_grad_()
    (grad,) = th.autograd.grad(ActionBasis(2, 2, basis)(a).sum(), a)
    x, y = a[:, 0].detach(), a[:, 1].detach()
    if basis == "polynomial":  # d/dx (1 + x + y + x^2 + xy + y^2) = 1 + 2x + y
        expected = th.stack([1 + 2 * x + y, 1 + x + 2 * y], dim=1)
    else:  # P_2(t) = (3t^2 - 1) / 2 has derivative 3t
        expected = th.stack([1 + 3 * x + y, 1 + x + 3 * y], dim=1)
    th.testing.assert_close(grad, expected)


def test_legendre_values_by_hand():
    x, y = 0.5, -0.4
    p2 = lambda t: 0.5 * (3 * t * t - 1)  # noqa: E731
    p3 = lambda t: 0.5 * (5 * t**3 - 3 * t)  # noqa: E731
    values = ActionBasis(2, 3, "legendre")(th.tensor([[x, y]]))[0]
    k = multi_indices(2, 3).tolist()
    assert values[k.index([2, 0])].item() == pytest.approx(p2(x))
    assert values[k.index([1, 1])].item() == pytest.approx(x * y)
    assert values[k.index([0, 3])].item() == pytest.approx(p3(y))
    assert values[k.index([2, 1])].item() == pytest.approx(p2(x) * y)


def test_fourier_values_by_hand():
    a = th.tensor([[0.3, -0.7]])
    values = ActionBasis(2, 1, "fourier")(a)[0]
    # indices (0,0), (1,0), (0,1): cos then sin of pi/2 * k.a
    phases = [0.0, math.pi / 2 * 0.3, math.pi / 2 * -0.7]
    expected = [math.cos(p) for p in phases] + [math.sin(p) for p in phases]
    assert values.tolist() == pytest.approx(expected, abs=1e-6)


def test_legendre_orthogonal_by_quadrature():
    nodes, weights = np.polynomial.legendre.leggauss(8)
    grid = th.tensor(np.stack(np.meshgrid(nodes, nodes, indexing="ij"), -1).reshape(-1, 2), dtype=th.float64)
    w = th.tensor(np.outer(weights, weights).reshape(-1), dtype=th.float64)
    phi = ActionBasis(2, 3, "legendre")(grid)
    gram = (phi * w[:, None]).T @ phi
    off_diagonal = gram - th.diag(th.diag(gram))
    assert off_diagonal.abs().max() < 1e-10
    # ||P_n||^2 = 2 / (2n + 1) per dimension
    k = multi_indices(2, 3)
    expected = th.prod(2.0 / (2 * k + 1), dim=1).double()
    assert th.allclose(th.diag(gram), expected)


def test_fourier_periodic():
    b = ActionBasis(3, 3, "fourier")
    a = th.rand(10, 3, dtype=th.float64) * 2 - 1
    for j in range(3):
        shift = th.zeros(3, dtype=th.float64)
        shift[j] = 4.0  # period 2 * L with L = 2 (width of [-1, 1])
        assert th.allclose(b(a + shift), b(a), atol=1e-9)


def test_scale_by_norm():
    a = th.rand(4, 2) * 2 - 1
    plain, scaled = ActionBasis(2, 2)(a), ActionBasis(2, 2, scale_by_norm=True)(a)
    norms = (multi_indices(2, 2) ** 2).sum(1).clamp(min=1).float()
    assert th.allclose(scaled, plain / norms)


@settings(max_examples=30, deadline=None)
@given(d=st.integers(1, 4), rank=st.integers(1, 4), basis=st.sampled_from(BASIS_NAMES))
def test_batch_shapes_are_vectorised(d, rank, basis):
    b = ActionBasis(d, rank, basis)
    a = th.rand(3, 7, d) * 2 - 1
    out = b(a)
    assert out.shape == (3, 7, b.n_terms)
    assert th.allclose(out[1, 4], b(a[1, 4]), atol=1e-6)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (
            dict(action_dim=2, rank=2, basis="chebyshev"),
            "Unknown basis 'chebyshev'.*polynomial, legendre, fourier",
        ),
        (dict(action_dim=2, rank=0), "rank must be an integer >= 1, got 0"),
    ],
)
def test_bad_basis_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ActionBasis(**kwargs)


def test_sampler_shared_set_and_bank():
    basis = ActionBasis(2, 2)
    sampler = ActionSampler(basis, 50)
    actions, features = sampler.sample()
    assert actions.shape == (50, 2) and features.shape == (6, 50)  # feature-major, as scoring multiplies
    assert actions.abs().max() <= 1.0
    assert th.allclose(features, basis(actions).T)
    assert not th.equal(sampler.sample()[0], actions)  # fresh each call
    bank = ActionSampler(basis, 50, bank_size=200)
    actions, features = bank.sample()
    assert th.allclose(features, basis(actions).T)
    rows = (actions[:, None, :] == bank.bank_actions[None]).all(-1).any(-1)
    assert rows.all()  # every drawn action comes from the bank
    e1, _ = sampler.evaluation_set()
    e2, _ = ActionSampler(basis, 50).evaluation_set()
    assert th.equal(e1, e2)  # the evaluation set is fixed
    assert th.equal(sampler.evaluation_set()[1], basis(e1).T)


@pytest.mark.parametrize("bad", [0, -3, 2.5])
def test_bad_sample_count(bad):
    with pytest.raises(ValueError, match=f"n_action_samples must be an integer >= 1, got {bad}"):
        ActionSampler(ActionBasis(2, 2), bad)
