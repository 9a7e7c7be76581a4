"""Deterministic forward passes of SB3 policies: one order of operations for every row, batch size and CPU.

Why not torch: its matrix products block by batch size (one row and a batch of rows get different last bits), and its
reductions and activations are vectorized by CPU (AVX-512 against AVX2, MKL's dispatch): a committed policy flown for
10^4 steps of a closed loop turned those last bits into a 0.25 % change of its paper ISE from one CPU family to the
next. Here each layer is compiled once (numba, no fastmath: no reassociation, no fused multiply-add) as plain loops
in float64: ``out_j = act((sum_i h_i W_ji) + b_j)``, the sum from the first input to the last. The weights are the
trained float32 ones, exactly; the arithmetic is float64, so the actions agree with torch's to float32 round-off.
``tests/test_forward.py`` holds it to a pure-Python second implementation bit for bit and to torch within round-off.

What it covers, or refuses with an error naming the part (never a silent fallback to ``predict``, whose actions
would depend on the batch): SB3's MLP actors (PPO, A2C, SAC, TQC: Linear layers with Tanh, ReLU or no activation
behind a FlattenExtractor), sb3-contrib's one-layer LSTM actor and SBX's (JAX) SAC actor, whose Flax ``Dense``
kernels are read as the same layers: a committed SBX policy flies without JAX's arithmetic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from agents.errors import InputError

IDENTITY, TANH, RELU = 0, 1, 2


@numba.njit(cache=True)
def _activate(v: float, act: int) -> float:
    if act == TANH:
        return math.tanh(v)
    if act == RELU:
        return v if v > 0.0 else 0.0
    return v


@numba.njit(cache=True)
def dense(h: np.ndarray, w: np.ndarray, b: np.ndarray, act: int) -> np.ndarray:
    """``act(h @ w.T + b)`` for rows ``h`` (N, in), ``w`` (out, in): each output summed over the inputs in order."""
    n, n_in = h.shape
    n_out = w.shape[0]
    out = np.empty((n, n_out))
    for r in range(n):
        for j in range(n_out):
            acc = h[r, 0] * w[j, 0]
            for i in range(1, n_in):
                acc += h[r, i] * w[j, i]
            out[r, j] = _activate(acc + b[j], act)
    return out


@numba.njit(cache=True)
def _sigmoid(v: float) -> float:
    return 1.0 / (1.0 + math.exp(-v))


@numba.njit(cache=True)
def lstm_cell(
    x: np.ndarray, h: np.ndarray, c: np.ndarray, w_ih: np.ndarray, b_ih: np.ndarray, w_hh: np.ndarray, b_hh: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """One step of a one-layer LSTM (PyTorch's gate order i, f, g, o): the next (h, c) for rows ``x``."""
    n, hidden = h.shape
    gates = dense(x, w_ih, b_ih, IDENTITY)
    rec = dense(h, w_hh, b_hh, IDENTITY)
    h_new, c_new = np.empty((n, hidden)), np.empty((n, hidden))
    for r in range(n):
        for j in range(hidden):
            i = _sigmoid(gates[r, j] + rec[r, j])
            f = _sigmoid(gates[r, hidden + j] + rec[r, hidden + j])
            g = math.tanh(gates[r, 2 * hidden + j] + rec[r, 2 * hidden + j])
            o = _sigmoid(gates[r, 3 * hidden + j] + rec[r, 3 * hidden + j])
            c_new[r, j] = f * c[r, j] + i * g
            h_new[r, j] = o * math.tanh(c_new[r, j])
    return h_new, c_new


@numba.njit(cache=True)
def squash(h: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """SAC's mode: ``tanh``, then SB3's ``unscale_action`` to [low, high] (libm's tanh: numpy's is dispatched by CPU)."""
    out = np.empty_like(h)
    for r in range(h.shape[0]):
        for j in range(h.shape[1]):
            out[r, j] = low[j] + 0.5 * (math.tanh(h[r, j]) + 1.0) * (high[j] - low[j])
    return out


@dataclass(frozen=True)
class Layer:
    """A Linear layer's trained weights (as float64, exactly the float32 values) and the activation after it."""

    weight: np.ndarray
    bias: np.ndarray
    activation: int


@dataclass(frozen=True)
class Network:
    """A policy's deterministic actor: an optional LSTM cell, Linear layers, and how the last output becomes an action
    (``squash``: tanh, SAC's and TQC's mode; then ``low``/``high``: clipped, or rescaled from [-1, 1] when squashed)."""

    layers: tuple[Layer, ...]
    low: np.ndarray
    high: np.ndarray
    squash: bool = False
    lstm: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None  # w_ih, b_ih, w_hh, b_hh

    @property
    def hidden_size(self) -> int:
        return 0 if self.lstm is None else self.lstm[2].shape[1]

    def act(self, z: np.ndarray, state: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, Any]:
        """Actions for the rows of ``z`` (N, obs) and the next recurrent state (None for a feed-forward actor;
        ``state`` None: the episodes start, zero state as sb3-contrib's episode_start)."""
        h = np.ascontiguousarray(z, dtype=np.float64)
        new_state = None
        if self.lstm is not None:
            if state is None:
                state = (np.zeros((len(h), self.hidden_size)), np.zeros((len(h), self.hidden_size)))
            new_state = lstm_cell(h, state[0], state[1], *self.lstm)
            h = new_state[0]
        for layer in self.layers:
            h = dense(h, layer.weight, layer.bias, layer.activation)
        if self.squash:
            h = squash(h, self.low, self.high)
        return np.clip(h, self.low, self.high), new_state


def _activation_code(module: Any, where: str) -> int:
    import torch

    if isinstance(module, torch.nn.Tanh):
        return TANH
    if isinstance(module, torch.nn.ReLU):
        return RELU
    if isinstance(module, torch.nn.Identity):
        return IDENTITY
    raise InputError(
        f"{where}: expected Tanh, ReLU or Identity activations for a deterministic forward pass, got {type(module).__name__}"
    )


def _layers(modules: list[Any], where: str) -> list[Layer]:
    """Linear layers, each followed by at most one activation module."""
    import torch

    out: list[Layer] = []
    for module in modules:
        if isinstance(module, torch.nn.Linear):
            w = module.weight.detach().cpu().numpy().astype(np.float64)
            b = (module.bias.detach().cpu().numpy() if module.bias is not None else np.zeros(w.shape[0])).astype(np.float64)
            out.append(Layer(np.ascontiguousarray(w), b, IDENTITY))
        elif out and out[-1].activation == IDENTITY:
            code = _activation_code(module, where)
            out[-1] = Layer(out[-1].weight, out[-1].bias, code)
        else:
            raise InputError(
                f"{where}: expected Linear layers each followed by at most one activation, got {type(module).__name__}"
            )
    return out


def _jax_name(fn: Any) -> str:
    return f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__name__', type(fn).__name__)}"


def _flax_actor_layers(policy: Any, where: str) -> list[Layer]:
    """SBX's ``SquashedGaussianActor``: ``Dense_0 .. Dense_{n-1}`` with the policy's activation, then ``Dense_n``, the
    mean (its mode is ``tanh(mean)``, as SB3's SAC); ``Dense_{n+1}``, the log std, is not part of the mode."""
    import flax.linen as nn
    from sbx.common.policies import SquashedGaussianActor

    if type(policy.actor) is not SquashedGaussianActor or getattr(policy, "use_sde", False):
        raise InputError(f"{where}: expected SBX's SquashedGaussianActor without gSDE, got {type(policy.actor).__name__}")
    codes = {_jax_name(nn.relu): RELU, _jax_name(nn.tanh): TANH}  # by name: a loaded model holds unpickled copies
    act = _jax_name(policy.activation_fn)
    if act not in codes:
        raise InputError(f"{where}: expected relu or tanh activations for a deterministic forward pass, got {act}")
    params = policy.actor_state.params["params"]
    n_hidden = len(policy.net_arch_pi)
    if sorted(params) != sorted(f"Dense_{i}" for i in range(n_hidden + 2)):
        raise InputError(f"{where}: expected Dense_0 .. Dense_{n_hidden + 1} in the actor, got {sorted(params)}")
    out = []
    for i in range(n_hidden + 1):  # Flax's kernel is (in, out): the transpose of torch's Linear weight
        dense_i = params[f"Dense_{i}"]
        w = np.ascontiguousarray(np.asarray(dense_i["kernel"], dtype=np.float64).T)
        out.append(Layer(w, np.asarray(dense_i["bias"], dtype=np.float64), codes[act] if i < n_hidden else IDENTITY))
    return out


def network_of(model: Any) -> Network:
    """The deterministic actor of an SB3 / sb3-contrib / SBX model (see the module notes for what is covered)."""
    from stable_baselines3.common.torch_layers import FlattenExtractor

    policy = model.policy
    name = type(model).__name__
    low = np.asarray(model.action_space.low, dtype=np.float64)
    high = np.asarray(model.action_space.high, dtype=np.float64)
    if hasattr(policy, "actor_state"):  # SBX (JAX): the actor's parameters are a Flax tree
        return Network(tuple(_flax_actor_layers(policy, name)), low, high, squash=True)
    actor = getattr(policy, "actor", None)
    if actor is not None and hasattr(actor, "latent_pi") and hasattr(actor, "mu"):  # SAC's and TQC's squashed Gaussian
        if not isinstance(actor.features_extractor, FlattenExtractor) or getattr(actor, "use_sde", False):
            raise InputError(f"{name}: expected a FlattenExtractor actor without gSDE for a deterministic forward pass")
        return Network(tuple(_layers([*actor.latent_pi, actor.mu], name)), low, high, squash=True)
    extractor = getattr(policy, "pi_features_extractor", getattr(policy, "features_extractor", None))
    if not isinstance(extractor, FlattenExtractor) or getattr(policy, "action_net", None) is None:
        raise InputError(f"{name}: expected an actor-critic policy with a FlattenExtractor and an action_net")
    layers = tuple(_layers([*policy.mlp_extractor.policy_net, policy.action_net], name))
    lstm = getattr(policy, "lstm_actor", None)
    if lstm is None:
        return Network(layers, low, high)
    if lstm.num_layers != 1 or lstm.bidirectional:
        raise InputError(f"{name}: expected a one-layer, one-directional LSTM")
    params = tuple(
        np.ascontiguousarray(getattr(lstm, f).detach().cpu().numpy().astype(np.float64))
        for f in ("weight_ih_l0", "bias_ih_l0", "weight_hh_l0", "bias_hh_l0")
    )
    return Network(layers, low, high, lstm=params)
