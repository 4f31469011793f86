"""Several independent MLPs evaluated as one: per-agent networks and twin critics without a Python loop.

SB3's ``create_mlp`` builds one MLP. The algorithms here need one network per agent
(and per twin critic) that see different inputs; :class:`BatchedMlp` stacks their
weights ``[n_members, in, out]`` so every layer is one batched matrix product.
Q-functionals use it for their coefficient networks, MADDPG for its actors and critics.
"""

from __future__ import annotations

import math

import torch as th
from torch import nn


def hidden_sizes(net_arch: object) -> list[int]:
    """``net_arch`` as a list of hidden layer sizes, or a ``ValueError`` that names the value."""
    sizes = list(net_arch) if isinstance(net_arch, (list, tuple)) else None
    if sizes is None or not all(
        isinstance(size, int) and not isinstance(size, bool) and size >= 1 for size in sizes
    ):
        raise ValueError(
            f"net_arch={net_arch!r}: give a list of hidden layer sizes (integers >= 1), e.g. [256, 256]"
        )
    return sizes


class BatchedMlp(nn.Module):
    """``n_members`` independent MLPs evaluated in one batched call.

    ``net_arch`` and ``activation_fn`` mean what they mean in SB3, and each member is
    initialised like ``nn.Linear``; no activation follows the output layer.

    :param in_dim: input size
    :param out_dim: output size
    :param net_arch: hidden layer sizes
    :param activation_fn: activation class applied after each hidden layer
    :param n_members: number of independent networks
    """

    def __init__(
        self,
        in_dim: int,
        out_dim: int,
        net_arch: list[int] | tuple[int, ...],
        activation_fn: type[nn.Module] = nn.Tanh,
        n_members: int = 1,
    ):
        super().__init__()
        dims = [in_dim, *hidden_sizes(net_arch), out_dim]
        self.n_members = n_members
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for fan_in, fan_out in zip(dims[:-1], dims[1:], strict=True):
            bound = 1.0 / math.sqrt(fan_in)
            self.weights.append(nn.Parameter(th.empty(n_members, fan_in, fan_out).uniform_(-bound, bound)))
            self.biases.append(nn.Parameter(th.empty(n_members, fan_out).uniform_(-bound, bound)))
        self.activation = activation_fn()

    def forward(self, x: th.Tensor) -> th.Tensor:
        """``x``: ``[..., n_members, in_dim]`` (or ``[..., 1, in_dim]``, broadcast); returns ``[..., n_members, out_dim]``.

        Rows are laid out member-major once (``[n_members, rows, features]``) so every
        layer is one contiguous ``addmm`` / ``baddbmm``.
        """
        lead = x.shape[:-2]
        last = len(self.weights) - 1
        if self.n_members == 1:
            h = x.reshape(-1, x.shape[-1])
            for i, (weight, bias) in enumerate(zip(self.weights, self.biases, strict=True)):
                h = th.addmm(bias[0], h, weight[0])
                if i < last:
                    h = self.activation(h)
            return h.reshape(*lead, 1, h.shape[-1])
        x = x.expand(*lead, self.n_members, x.shape[-1])
        h = x.reshape(-1, self.n_members, x.shape[-1]).transpose(0, 1)  # [M, rows, in]
        for i, (weight, bias) in enumerate(zip(self.weights, self.biases, strict=True)):
            h = th.baddbmm(bias.unsqueeze(1), h, weight)
            if i < last:
                h = self.activation(h)
        return h.transpose(0, 1).reshape(*lead, self.n_members, h.shape[-1])


def clip_grad_norm_per_member(parameters: list[nn.Parameter], max_norm: float) -> None:
    """Clip the gradient norm of every member of :class:`BatchedMlp` networks separately.

    The reference MADDPG clips each agent's gradient on its own; members are stacked
    along dimension 0, so the norm is taken over the other dimensions and each member
    is rescaled alone.

    :param parameters: parameters of one or more ``BatchedMlp`` of equal ``n_members``
    :param max_norm: largest gradient norm of one member
    """
    grads = [p.grad for p in parameters if p.grad is not None]
    if not grads:
        return
    squares = th.stack([g.pow(2).reshape(g.shape[0], -1).sum(dim=1) for g in grads]).sum(dim=0)  # [members]
    scale = (max_norm / (squares.sqrt() + 1e-6)).clamp(max=1.0)
    for g in grads:
        g.mul_(scale.reshape(-1, *([1] * (g.dim() - 1))))
