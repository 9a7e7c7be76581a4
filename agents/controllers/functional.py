"""The paper's adaptive inverse (:class:`agents.controllers.adaptive_inverse.AdaptiveInverseController`) as pure JAX
functions, for the functional twin (:mod:`sj_gym.functional`): ``state = init(params)``, ``action, state =
act(params, state, obs)``, jittable, vmappable and differentiable where the laws are (the projection's clip has
gradient 0 outside the box, as any clip). The same arithmetic, in the same order: u_d = -K1 x + k2 r (- k3 d) (Eqs.
11, 24), the inverse v = theta1 / (theta2 - u_d) (Eq. 6; v_max where assumption (7) fails), saturated to [v_min,
v_max], the action map's inverse, and one forward-Euler step of Eqs. 14 and 26 projected onto the prior's box (Eq.
16). Built from a :class:`sj_gym.model.Prior` alone; in float64 (``jax_enable_x64``) it equals the numpy controller
to 1e-12 relative over the paper's episode (``tests/test_functional.py``). The gains are params, not constants, so
``jax.grad`` reaches them through a closed loop.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from agents.controllers.base import XM, D, R, X
from sj_gym import portable


@struct.dataclass
class InverseParams:
    """The design (from the prior) and the adaptation gains."""

    K1T: jax.Array  # (3, 6): u_d = -x K1^T + k2 r
    k2: jax.Array
    PBT: jax.Array  # (3, 6): column i is P b_i
    gamma1: jax.Array
    gamma2: jax.Array
    gamma3: jax.Array
    theta1_init: jax.Array
    theta2_init: jax.Array
    k3_init: jax.Array
    theta1_lower: jax.Array
    theta1_upper: jax.Array
    theta2_lower: jax.Array
    theta2_upper: jax.Array
    k3_bound: jax.Array
    v_min: float
    v_max: float
    v_mid: float
    half_log_ratio: float
    dt: float
    disturbance: bool = struct.field(pytree_node=False, default=True)


@struct.dataclass
class InverseState:
    theta1: jax.Array
    theta2: jax.Array
    k3: jax.Array


def inverse_params(
    prior: Any, gamma1: float | None = None, gamma2: float | None = None, gamma3: float | None = None
) -> InverseParams:
    """The params of the paper's controller for ``prior`` (its gains unless given), as the numpy controller builds them."""
    design, am = prior.design, prior.action_map
    f = jnp.asarray
    return InverseParams(
        K1T=f(np.array(design.K1).T), k2=f(design.k2), PBT=f(portable.matmul(prior.plant.B.T, design.P).T),
        gamma1=f(prior.gamma1 if gamma1 is None else gamma1), gamma2=f(prior.gamma2 if gamma2 is None else gamma2),
        gamma3=f(prior.gamma3 if gamma3 is None else gamma3),
        theta1_init=f(prior.theta1_init), theta2_init=f(prior.theta2_init), k3_init=f(prior.k3_init),
        theta1_lower=f(prior.theta1_lower), theta1_upper=f(prior.theta1_upper), theta2_lower=f(prior.theta2_lower),
        theta2_upper=f(prior.theta2_upper), k3_bound=f(prior.k3_bound), v_min=float(prior.v_min),
        v_max=float(prior.v_max), v_mid=float(am._mid), half_log_ratio=float(am._half_log_ratio), dt=float(prior.dt),
        disturbance=bool(prior.disturbance_model),
    )  # fmt: skip


def init(params: InverseParams) -> InverseState:
    return InverseState(params.theta1_init, params.theta2_init, params.k3_init)


def _matmul(a: jax.Array, b: jax.Array) -> jax.Array:
    """``a @ b`` summed over k from first to last (:func:`sj_gym.portable.matmul`'s order)."""
    acc = a[..., 0, None] * b[0]
    for j in range(1, b.shape[0]):
        acc = acc + a[..., j, None] * b[j]
    return acc


def voltage(params: InverseParams, state: InverseState, obs: jax.Array) -> tuple[jax.Array, jax.Array]:
    """The inverse's voltage (Eq. 6, saturated) and the desired deflection u_d for observation ``obs`` (16,)."""
    obs = jnp.asarray(obs, dtype=params.K1T.dtype)
    x, d = obs[..., X], obs[..., D]
    ud = -_matmul(x, params.K1T) + params.k2 * obs[..., R, None]
    if params.disturbance:
        ud = ud - state.k3 * d
    margin = state.theta2 - ud
    ok = margin > 0
    v = jnp.where(ok, state.theta1 / jnp.where(ok, margin, 1.0), params.v_max)
    return jnp.minimum(jnp.maximum(v, params.v_min), params.v_max), ud


def act(params: InverseParams, state: InverseState, obs: jax.Array, cast: bool = True) -> tuple[jax.Array, InverseState]:
    """One action (float32, the env's normalized command, as the numpy controller hands it; ``cast=False``: in the
    params' precision, smooth for a gradient) and the advanced estimates."""
    obs = jnp.asarray(obs, dtype=params.K1T.dtype)
    v, ud = voltage(params, state, obs)
    e = obs[..., X] - obs[..., XM]
    ePb = _matmul(e, params.PBT)  # e^T P b_i
    dt = params.dt
    g1 = -params.gamma1 * ePb * (state.theta2 - ud) / state.theta1  # Eq. 14
    g2 = params.gamma2 * ePb
    theta1 = jnp.minimum(jnp.maximum(state.theta1 + dt * g1, params.theta1_lower), params.theta1_upper)
    theta2 = jnp.minimum(jnp.maximum(state.theta2 + dt * g2, params.theta2_lower), params.theta2_upper)
    k3 = state.k3
    if params.disturbance:  # Eq. 26, projected onto |k3| <= k3_bound
        k3 = jnp.minimum(jnp.maximum(k3 + dt * params.gamma3 * ePb * obs[..., D], -params.k3_bound), params.k3_bound)
    a = jnp.log(v / params.v_mid) / params.half_log_ratio  # the action map's inverse
    a = jnp.minimum(jnp.maximum(a, -1.0), 1.0)
    return a.astype(jnp.float32) if cast else a, InverseState(theta1, theta2, k3)
