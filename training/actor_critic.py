"""The fast trainer's actor-critic, and PPO's loss gradient written out by hand.

Two tanh MLPs of the same widths, the actor (the action mean, with a state-independent log std) and
the critic (the value), are kept side by side in **one flat float32 buffer** and run as **one
batched matmul per layer** (``torch.baddbmm`` over a leading axis of 2: actor, critic). The PPO
loss's gradient is computed in closed form (no autograd graph) into one flat gradient buffer, which
is clipped by its norm in two ops and stepped by ``torch.optim.Adam`` as a single tensor. At the
fast trainer's sizes (a few thousand samples, 64-64) torch's per-op overhead, not arithmetic, was
most of the update: autograd's graph, two ``nn.Sequential`` of ``nn.Linear`` and Adam over 13
tensors. The arithmetic is the same; :func:`ppo_loss_autograd` is the reference the tests compare
the hand-written gradient with.

Weights are stored as ``x @ W`` (``[2, in, out]``); :meth:`ActorCritic.actor_arrays` gives the
actor in ``nn.Linear``'s layout (``W{k}`` ``[out, in]``, ``b{k}``), the policy file's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
import torch

LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


def _linear(d_in: int, d_out: int, gain: float) -> torch.nn.Linear:
    lin = torch.nn.Linear(d_in, d_out)
    torch.nn.init.orthogonal_(lin.weight, gain)
    torch.nn.init.zeros_(lin.bias)
    return lin


class ActorCritic:
    """Actor and critic MLPs (``hidden`` widths, tanh) in one flat buffer ``flat``; its gradient
    buffer ``grad`` is ``flat.grad``. Initialised as CleanRL does (orthogonal, gain √2 in the hidden
    layers, ``actor_gain`` on the action mean, 1 on the value; zero biases), drawing from torch's
    global generator in the order actor layers, then critic layers."""

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        hidden: Sequence[int],
        log_std_init: float,
        actor_gain: float = 0.0,
        *,
        _flat: torch.Tensor | None = None,
    ) -> None:
        hidden = [int(h) for h in hidden]
        if not hidden or min(hidden) < 1:
            raise ValueError(f"hidden = {hidden}: allowed one or more layer widths >= 1")
        self.obs_dim, self.act_dim, self.hidden = int(obs_dim), int(act_dim), hidden
        dims = [self.obs_dim, *hidden]
        self._spec: list[tuple[str, tuple[int, ...]]] = []
        for k in range(len(hidden)):
            self._spec += [(f"W{k}", (2, dims[k], dims[k + 1])), (f"b{k}", (2, 1, dims[k + 1]))]
        h = hidden[-1]
        self._spec += [("Wa", (h, act_dim)), ("ba", (act_dim,)), ("Wc", (h, 1)), ("bc", (1,)), ("log_std", (act_dim,))]
        size = sum(math.prod(s) for _, s in self._spec)
        if _flat is not None:
            self.flat = _flat
            self.p = self._views(self.flat)
            return
        self.flat = torch.zeros(size)
        self.flat.grad = torch.zeros(size)
        self.p = self._views(self.flat)
        self.g = self._views(self.flat.grad)
        nets = []
        for out, gain in ((act_dim, actor_gain), (1, 1.0)):
            layers = [_linear(dims[k], dims[k + 1], math.sqrt(2.0)) for k in range(len(hidden))]
            nets.append([*layers, _linear(h, out, gain)])
        with torch.no_grad():
            for i, net in enumerate(nets):
                for k in range(len(hidden)):
                    self.p[f"W{k}"][i].copy_(net[k].weight.T)
                    self.p[f"b{k}"][i, 0].copy_(net[k].bias)
            self.p["Wa"].copy_(nets[0][-1].weight.T)
            self.p["ba"].copy_(nets[0][-1].bias)
            self.p["Wc"].copy_(nets[1][-1].weight.T)
            self.p["bc"].copy_(nets[1][-1].bias)
            self.p["log_std"].fill_(float(log_std_init))

    def _views(self, flat: torch.Tensor) -> dict[str, torch.Tensor]:
        out, o = {}, 0
        for name, shape in self._spec:
            m = math.prod(shape)
            out[name] = flat[o : o + m].view(shape)
            o += m
        return out

    @property
    def log_std(self) -> torch.Tensor:
        return self.p["log_std"]

    def frozen(self) -> ActorCritic:
        """A copy of the weights as they are now (no gradient buffer): the behaviour policy."""
        return ActorCritic(self.obs_dim, self.act_dim, self.hidden, 0.0, _flat=self.flat.detach().clone())

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, list[torch.Tensor]]:
        """The action mean ``[B, A]``, the value ``[B]`` and the layers' outputs (for
        :meth:`backward`) of observations ``x`` ``[B, obs_dim]``."""
        h = x.expand(2, *x.shape)
        hs = [h]
        for k in range(len(self.hidden)):
            h = torch.baddbmm(self.p[f"b{k}"], h, self.p[f"W{k}"]).tanh_()
            hs.append(h)
        mean = torch.addmm(self.p["ba"], h[0], self.p["Wa"])
        value = torch.addmm(self.p["bc"], h[1], self.p["Wc"]).squeeze(-1)
        return mean, value, hs

    def value(self, x: torch.Tensor) -> torch.Tensor:
        """The critic alone: the value ``[B]`` of observations ``x`` ``[B, obs_dim]``."""
        h = x
        for k in range(len(self.hidden)):
            h = torch.addmm(self.p[f"b{k}"][1], h, self.p[f"W{k}"][1]).tanh_()
        return torch.addmm(self.p["bc"], h, self.p["Wc"]).squeeze(-1)

    def backward(self, hs: list[torch.Tensor], g_mean: torch.Tensor, g_value: torch.Tensor) -> None:
        """Writes the gradient of a loss with d loss/d mean = ``g_mean`` and d loss/d value =
        ``g_value`` into the weights' gradient buffer (all but ``log_std``'s, which the caller writes)."""
        p, g = self.p, self.g
        h = hs[-1]
        gv = g_value.unsqueeze(-1)
        torch.mm(h[0].T, g_mean, out=g["Wa"])
        torch.sum(g_mean, 0, out=g["ba"])
        torch.mm(h[1].T, gv, out=g["Wc"])
        torch.sum(gv, 0, out=g["bc"])
        gh = torch.empty_like(h)
        torch.mm(g_mean, p["Wa"].T, out=gh[0])
        torch.mm(gv, p["Wc"].T, out=gh[1])
        for k in reversed(range(len(self.hidden))):
            gz = torch.ops.aten.tanh_backward(gh, hs[k + 1])
            torch.bmm(hs[k].transpose(1, 2), gz, out=g[f"W{k}"])
            torch.sum(gz, 1, keepdim=True, out=g[f"b{k}"])
            if k:
                gh = torch.bmm(gz, p[f"W{k}"].transpose(1, 2))

    def clip_grad_norm_(self, max_norm: float) -> torch.Tensor:
        """``torch.nn.utils.clip_grad_norm_`` on the one gradient buffer: scales it by
        min(1, max_norm / (‖g‖ + 1e-6)); returns ‖g‖ before (a tensor: no sync)."""
        assert self.flat.grad is not None
        norm = torch.linalg.vector_norm(self.flat.grad)
        self.flat.grad.mul_((max_norm / (norm + 1e-6)).clamp_(max=1.0))
        return norm

    def actor_arrays(self) -> dict[str, np.ndarray]:
        """The actor in ``nn.Linear``'s layout, float32: ``W0, b0, …`` (``W{k}`` ``[out, in]``) and
        ``log_std``, what the policy file holds."""
        out: dict[str, np.ndarray] = {}
        for k in range(len(self.hidden)):
            out[f"W{k}"] = self.p[f"W{k}"][0].T.numpy().astype(np.float32)
            out[f"b{k}"] = self.p[f"b{k}"][0, 0].numpy().astype(np.float32)
        k = len(self.hidden)
        out[f"W{k}"] = self.p["Wa"].T.numpy().astype(np.float32)
        out[f"b{k}"] = self.p["ba"].numpy().astype(np.float32)
        out["log_std"] = self.p["log_std"].numpy().astype(np.float32)
        return out


class Minibatch(NamedTuple):
    """One PPO minibatch: normalised observations, sampled actions, their log-probabilities under
    the behaviour policy, advantages (not yet normalised) and return targets."""

    obs: torch.Tensor
    act: torch.Tensor
    logp: torch.Tensor
    adv: torch.Tensor
    ret: torch.Tensor


def ppo_loss_grad(
    net: ActorCritic, mb: Minibatch, clip: float, vf_coef: float, ent_coef: float = 0.0
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Writes into ``net.flat.grad`` the gradient of the clipped PPO loss

        L = mean(max(−Â r, −Â clip(r, 1 ± clip))) + vf_coef · ½ mean((V − R)²) − ent_coef · Σ (log σ + ½ log 2πe)

    with r = exp(log π(a|s) − logp_old) and Â the minibatch's advantages normalised to zero mean
    and unit std; returns (the policy loss, the value loss, how many ratios lie outside 1 ± clip),
    as tensors. The gradient of max(·,·) goes to the larger term (both halves when equal, as in
    torch, which inside 1 ± clip sum to the unclipped term's)."""
    n = mb.obs.shape[0]
    mean, value, hs = net.forward(mb.obs)
    log_std = net.p["log_std"]
    inv_std = torch.exp(-log_std)
    u = (mb.act - mean).mul_(inv_std)  # (a − μ)/σ
    u2 = u * u
    ratio = ((-0.5 * u2).sum(-1) - (log_std.sum() + LOG_SQRT_2PI * net.act_dim) - mb.logp).exp_()
    adv = (mb.adv - mb.adv.mean()) / (mb.adv.std() + 1e-8)
    s1 = -adv * ratio
    s2 = -adv * ratio.clamp(1.0 - clip, 1.0 + clip)
    pg = torch.maximum(s1, s2).mean()
    # d L/d log π = −Â r / n where the unclipped term is the larger one, else 0.
    g_logp = torch.where(s1 >= s2, adv, 0.0).mul_(ratio).mul_(-1.0 / n)
    diff = value - mb.ret
    vloss = 0.5 * (diff * diff).mean()
    g = net.g
    # d log π/d μ = u/σ; d log π/d log σ = u² − 1.
    net.backward(hs, (u * inv_std).mul_(g_logp.unsqueeze(-1)), diff.mul_(vf_coef / n))
    torch.mv((u2 - 1.0).T, g_logp, out=g["log_std"])
    if ent_coef:
        g["log_std"].sub_(ent_coef)
    n_clipped = ((ratio - 1.0).abs() > clip).sum()
    return pg, vloss, n_clipped


def ppo_loss_autograd(net: ActorCritic, mb: Minibatch, clip: float, vf_coef: float, ent_coef: float = 0.0) -> Any:
    """The same loss through autograd (as the trainer computed it before), for tests: returns
    (loss, gradient w.r.t. ``net.flat``)."""
    flat = net.flat.detach().clone().requires_grad_(True)
    views = net._views(flat)
    h = mb.obs
    layers = len(net.hidden)
    outs = []
    for i in range(2):
        h = mb.obs
        for k in range(layers):
            h = torch.tanh(h @ views[f"W{k}"][i] + views[f"b{k}"][i, 0])
        outs.append(h)
    mean = outs[0] @ views["Wa"] + views["ba"]
    value = (outs[1] @ views["Wc"] + views["bc"]).squeeze(-1)
    log_std = views["log_std"]
    logp = (-0.5 * ((mb.act - mean) / log_std.exp()) ** 2 - log_std - LOG_SQRT_2PI).sum(-1)
    ratio = (logp - mb.logp).exp()
    adv = (mb.adv - mb.adv.mean()) / (mb.adv.std() + 1e-8)
    pg = torch.max(-adv * ratio, -adv * ratio.clamp(1 - clip, 1 + clip)).mean()
    vloss = 0.5 * ((value - mb.ret) ** 2).mean()
    loss = pg + vf_coef * vloss
    if ent_coef:
        loss = loss - ent_coef * (log_std + 0.5 * math.log(2 * math.pi * math.e)).sum()
    loss.backward()
    return loss.detach(), flat.grad
