"""The fast trainer's hand-written PPO update (training.actor_critic) against autograd."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from training.actor_critic import ActorCritic, Minibatch, ppo_loss_autograd, ppo_loss_grad  # noqa: E402


def _minibatch(net: ActorCritic, n: int, seed: int) -> Minibatch:
    g = torch.Generator().manual_seed(seed)
    obs = torch.randn(n, net.obs_dim, generator=g)
    with torch.no_grad():
        mean, _, _ = net.forward(obs)
    std = net.log_std.exp()
    noise = torch.randn(n, net.act_dim, generator=g)
    act = mean + std * noise
    logp = (-0.5 * noise**2 - net.log_std - 0.5 * np.log(2 * np.pi)).sum(-1)
    # Behaviour log-probabilities off by up to ±0.5: some ratios inside 1 ± clip, some outside.
    logp = logp + 0.5 * (2 * torch.rand(n, generator=g) - 1)
    return Minibatch(obs, act, logp, torch.randn(n, generator=g), torch.randn(n, generator=g))


@pytest.mark.parametrize(("hidden", "ent_coef"), [([64, 64], 0.0), ([16, 8, 12], 0.01)])
def test_the_hand_written_gradient_is_autograds(hidden: list[int], ent_coef: float) -> None:
    torch.manual_seed(0)
    net = ActorCritic(11, 3, hidden, -1.0, actor_gain=0.5)  # a non-zero actor: every path carries gradient
    mb = _minibatch(net, 300, 1)
    pg, vloss, clipped = ppo_loss_grad(net, mb, 0.2, 0.7, ent_coef)
    loss, want = ppo_loss_autograd(net, mb, 0.2, 0.7, ent_coef)
    assert 0 < int(clipped) < 300  # both branches of the clipped objective are exercised
    entropy = (net.log_std + 0.5 * np.log(2 * np.pi * np.e)).sum()
    assert float(pg + 0.7 * vloss - ent_coef * entropy) == pytest.approx(float(loss), rel=1e-5)
    assert net.flat.grad is not None
    scale = float(want.abs().max())
    assert scale > 0
    assert torch.allclose(net.flat.grad, want, atol=1e-5 * scale, rtol=1e-4)
    for name in net.p:  # every block of the flat buffer gets gradient
        assert float(net.g[name].abs().max()) > 0, name


def test_clip_grad_norm_is_torchs() -> None:
    torch.manual_seed(1)
    net = ActorCritic(5, 2, [8, 8], -1.0, actor_gain=1.0)
    ppo_loss_grad(net, _minibatch(net, 64, 2), 0.2, 0.5)
    assert net.flat.grad is not None
    ref = net.flat.grad.clone()
    ref_param = torch.zeros_like(ref, requires_grad=True)
    ref_param.grad = ref
    norm = net.clip_grad_norm_(1e-3)
    want = torch.nn.utils.clip_grad_norm_([ref_param], 1e-3)
    assert float(norm) == pytest.approx(float(want))
    assert torch.allclose(net.flat.grad, ref_param.grad)
    assert float(torch.linalg.vector_norm(net.flat.grad)) == pytest.approx(1e-3, rel=1e-4)


def test_the_actor_starts_at_zero_and_its_arrays_are_the_forward() -> None:
    torch.manual_seed(2)
    net = ActorCritic(7, 4, [16, 16], -1.6)
    obs = torch.randn(9, 7)
    mean, value, _ = net.forward(obs)
    assert torch.equal(mean, torch.zeros(9, 4))  # the residual starts at the open-loop gait
    assert float(value.abs().max()) > 0
    assert torch.allclose(net.value(obs), value, atol=1e-6)  # the critic alone (time-out bootstraps)
    net.p["Wa"].normal_()
    arrays = net.actor_arrays()
    x = obs.double()
    for k in range(3):
        x = x @ torch.from_numpy(arrays[f"W{k}"]).double().T + torch.from_numpy(arrays[f"b{k}"]).double()
        x = torch.tanh(x) if k < 2 else x
    assert torch.allclose(net.forward(obs)[0].double(), x, atol=1e-5)
    assert np.array_equal(arrays["log_std"], np.full(4, -1.6, np.float32))


def test_the_frozen_copy_does_not_follow_the_update() -> None:
    torch.manual_seed(3)
    net = ActorCritic(5, 2, [8, 8], -1.0, actor_gain=1.0)
    frozen = frozen_before = net.frozen()
    before = frozen_before.flat.clone()
    opt = torch.optim.Adam([net.flat], lr=1e-2)
    ppo_loss_grad(net, _minibatch(net, 32, 4), 0.2, 0.5)
    opt.step()
    assert not torch.equal(net.flat, before)
    assert torch.equal(frozen.flat, before)
    with pytest.raises(ValueError, match="hidden"):
        ActorCritic(5, 2, [], -1.0)


def test_the_switch_interval_holds_while_training_only(monkeypatch, tmp_path) -> None:
    import sys

    from training import fast

    seen: list[float] = []

    def fake(cfg: object, out: object) -> None:
        seen.append(sys.getswitchinterval())
        raise RuntimeError("stop")

    monkeypatch.setattr(fast, "_train", fake)
    before = sys.getswitchinterval()
    cfg = fast.load_config("terrain")
    assert cfg["switch_interval"] == pytest.approx(0.0002)  # configs/fast.yaml
    cfg["switch_interval"] = 0.003
    with pytest.raises(RuntimeError, match="stop"):
        fast.train(cfg, tmp_path)
    assert seen == [pytest.approx(0.003)] and sys.getswitchinterval() == before


def test_one_part_steps_on_the_rollouts_thread_and_is_deterministic(tiny_fast_run) -> None:
    def run(name: str, parts: int) -> dict[str, np.ndarray]:
        meta, arrays = tiny_fast_run(name, pipeline_parts=parts)
        assert meta["timesteps"] == 4 * 256 and meta["env_wait_time_s"] >= 0
        return arrays

    a, b, two = run("a", 1), run("b", 1), run("two", 2)
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert set(a) == set(two) and all(np.isfinite(two[k]).all() for k in two)
