"""The deterministic forward pass (agents.learning.forward): a pure-Python second implementation bit for bit, torch within
round-off, the same bits for a row alone and in any batch, and an error (never a fallback) for what it cannot cover."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from agents.learning.forward import network_of  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = [
    "ppo/SyntheticJet-v0_1",
    "residual-sac/SyntheticJetRandomized-v0_1",  # SB3 SAC's squashed Gaussian actor
    "recurrent-ppo/SyntheticJetRandomized-v0_1",
    "sbx-sac/SyntheticJetRandomized-v0_1",  # SBX's (JAX) squashed Gaussian actor: Flax kernels, (in, out)
    "jax-ppo/SyntheticJet-v0_1",  # trained in JAX (agents.learning.jax_ppo), saved as SB3 PPO
]


def _load(folder: str):  # noqa: ANN202
    import json

    from agents.learning.algorithms import algorithm

    path = ROOT / "policies" / folder
    algo = json.loads((path / "config.json").read_text()).get("algo", "ppo")
    zips = [p for p in path.glob("*.zip")]
    return algorithm(algo).learner_class().load(zips[0], device="cpu")


def _python_forward(net, z: np.ndarray, state=None):  # noqa: ANN001, ANN202
    """The same network in Python floats (IEEE double, never fused), a row at a time."""
    out, new_h, new_c = [], [], []
    for r, row in enumerate(z.tolist()):
        h = row
        if net.lstm is not None:
            w_ih, b_ih, w_hh, b_hh = (a.tolist() for a in net.lstm)
            hid = len(b_ih) // 4
            hp = [0.0] * hid if state is None else state[0][r].tolist()
            cp = [0.0] * hid if state is None else state[1][r].tolist()

            def lin(w, b, v):  # noqa: ANN001, ANN202
                res = []
                for j in range(len(w)):
                    acc = v[0] * w[j][0]
                    for i in range(1, len(v)):
                        acc += v[i] * w[j][i]
                    res.append(acc + b[j])
                return res

            g1, g2 = lin(w_ih, b_ih, h), lin(w_hh, b_hh, hp)
            sig = lambda v: 1.0 / (1.0 + math.exp(-v))  # noqa: E731
            c = [
                sig(g1[hid + j] + g2[hid + j]) * cp[j] + sig(g1[j] + g2[j]) * math.tanh(g1[2 * hid + j] + g2[2 * hid + j])
                for j in range(hid)
            ]
            h = [sig(g1[3 * hid + j] + g2[3 * hid + j]) * math.tanh(c[j]) for j in range(hid)]
            new_h.append(h)
            new_c.append(c)
        for layer in net.layers:
            w, b = layer.weight.tolist(), layer.bias.tolist()
            nxt = []
            for j in range(len(w)):
                acc = h[0] * w[j][0]
                for i in range(1, len(h)):
                    acc += h[i] * w[j][i]
                acc = acc + b[j]
                acc = math.tanh(acc) if layer.activation == 1 else max(acc, 0.0) if layer.activation == 2 else acc
                nxt.append(acc)
            h = nxt
        if net.squash:
            lo, hi = net.low.tolist(), net.high.tolist()
            h = [lo[j] + 0.5 * (math.tanh(v) + 1.0) * (hi[j] - lo[j]) for j, v in enumerate(h)]
        out.append([min(max(v, net.low[j]), net.high[j]) for j, v in enumerate(h)])
    return np.array(out), (np.array(new_h), np.array(new_c))


@pytest.mark.parametrize("folder", FOLDERS)
def test_forward_equals_a_python_second_implementation_and_torch_within_round_off(folder: str) -> None:
    model = _load(folder)
    net = network_of(model)
    rng = np.random.default_rng(0)
    z = rng.normal(0, 1.5, (9, model.observation_space.shape[0])).astype(np.float32)
    a, state = net.act(z)
    ref, ref_state = _python_forward(net, z)
    np.testing.assert_array_equal(a, ref)  # bit for bit: no fused multiply-add, no reassociation, libm's tanh and exp
    a2, _ = net.act(z, state)
    np.testing.assert_array_equal(a2, _python_forward(net, z, state)[0])  # the recurrent state carried
    for r in (0, 4):  # a row alone gives the bits it gets in the batch
        np.testing.assert_array_equal(net.act(z[r : r + 1])[0][0], a[r])
    if net.lstm is None:  # the learner's own predict (torch, or JAX for SBX) in float32: the same policy to its round-off
        np.testing.assert_allclose(a, model.predict(z, deterministic=True)[0], rtol=0, atol=2e-5)


def test_a_policy_it_cannot_cover_is_an_error_naming_the_part() -> None:
    import torch

    model = _load("ppo/SyntheticJet-v0_1")
    model.policy.mlp_extractor.policy_net[1] = torch.nn.SiLU()
    with pytest.raises(ValueError, match="expected Tanh, ReLU or Identity activations .* got SiLU"):
        network_of(model)
    import jax

    model = _load("sbx-sac/SyntheticJetRandomized-v0_1")
    model.policy.activation_fn = jax.nn.silu
    with pytest.raises(ValueError, match=r"expected relu or tanh activations .* got jax\S*silu"):
        network_of(model)
