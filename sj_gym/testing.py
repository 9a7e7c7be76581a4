"""An independent check of the env's exact discretization: the same ZOH episode integrated by scipy ``solve_ivp``.

Written from the documented model (Eqs. 4, 13, 23, the action map, the fault semantics of
:class:`sj_gym.model.Fault` and the first-order actuator lag), not from ``sj_gym.dynamics``,
so that agreement means something. Used by the tests and by ``benchmarks/bench_accuracy.py``.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from sj_gym.env import SyntheticJetEnv

# Reference components that switch on mid-episode (at 0.5 s and 1.2 s), a step among them.
SWITCHING_REFERENCE = {
    "kind": "sines",
    "amplitudes": [0.5, 1.0, 0.3],
    "omegas": [1.0, 2.0, 0.0],
    "phases": [0.0, 0.3, np.pi / 2],
    "t_on": [0.0, 0.5, 1.2],
}

# One event of every kind, within the first 2 s (the span the accuracy checks integrate).
EVERY_FAULT = [
    {"kind": "loss", "array": 0, "time": 0.3, "value": 0.4},
    {"kind": "dead", "array": 3, "time": 0.6},
    {"kind": "stuck", "array": 1, "time": 0.45},
    {"kind": "stuck", "array": 4, "time": 1.0, "value": 2.5},
    {"kind": "drift", "array": 2, "time": 0.2, "theta1_rate": 0.3, "theta2_rate": -0.1, "until": 1.5},
    {"kind": "drift", "array": 5, "time": 0.0, "theta1_rate": -0.05, "until": 5.0},
]


def true_deflection(env: SyntheticJetEnv, action: np.ndarray, t: float, u_prev: np.ndarray) -> np.ndarray:
    """Eq. 4 with eta(t), the drifts and stuck arrays, through the documented logarithmic action map."""
    tr, prior, duration = env.reveal_truth(), env.prior, env.scenario.duration
    v = np.sqrt(prior.v_min * prior.v_max) * (prior.v_max / prior.v_min) ** (np.clip(action, -1, 1) / 2)
    eta = np.array(tr.eta_after if (tr.eta_after is not None and t >= tr.eta_switch_time) else tr.eta, dtype=float)
    f1, f2 = np.ones(6), np.ones(6)
    for f in sorted(tr.faults, key=lambda f: f.time):
        if f.kind in ("loss", "dead") and t >= f.time:
            eta[f.array] = 0.0 if f.kind == "dead" else f.value
        if f.kind == "drift":
            end = duration if f.until is None else f.until
            elapsed = min(max(t - f.time, 0.0), end - f.time)
            f1[f.array] += f.theta1_rate * elapsed
            f2[f.array] += f.theta2_rate * elapsed
    u = eta * (tr.theta2 * f2 - tr.theta1 * f1 / v)
    for m, value in stuck_arrays(env, t).items():
        u[m] = u_prev[m] if value is None else value
    return u


def stuck_arrays(env: SyntheticJetEnv, t: float) -> dict[int, float | None]:
    """The arrays stuck at time t -> their documented value (None: frozen where they are); the earliest event wins."""
    out: dict[int, float | None] = {}
    for f in sorted((f for f in env.reveal_truth().faults if f.kind == "stuck"), key=lambda f: f.time, reverse=True):
        if t >= f.time:
            out[f.array] = f.value
    return out


def compare_with_solve_ivp(env: SyntheticJetEnv, actions: np.ndarray, rtol: float = 1e-12) -> tuple[float, float]:
    """Step ``env`` (just reset) through ``actions`` and integrate the same episode step by step with solve_ivp.

    With actuator lag the integrated state carries the six surface deflections
    ``delta' = (u - delta) / tau`` (from 0 deg) and the plant is driven by delta; a stuck array's surface has
    ``delta' = 0`` from its fault on (set to the fault's value first, if it has one), and its u reads that surface.
    Returns ``(worst relative state error ||w_env - w_ivp|| / ||w_ivp||, worst relative error of info["u"])``.
    """
    tr, prior, ref = env.reveal_truth(), env.prior, env.scenario.reference
    A, B, Am, Bk2, dt = tr.plant.A, tr.plant.B, prior.reference_model, prior.Bk2, env.scenario.dt
    tau = tr.actuator_lag
    lagged = bool(np.all(tau > 0))
    w = np.array(env._w[:6]) if not lagged else np.concatenate([env._w[:6], np.zeros(6)])
    k0 = env._k
    u_prev = np.zeros(6)
    worst_w = worst_u = 0.0
    for j, a in enumerate(actions):
        t0 = (k0 + j) * dt
        u = true_deflection(env, a, t0, u_prev)
        on = t0 >= ref.t_on  # reference components switch at step boundaries (documented)
        moving = np.ones(6)
        if lagged:  # a stuck array's surface is frozen: at its value (set when it sticks) or where it is
            for m, value in stuck_arrays(env, t0).items():
                if value is not None:
                    w[6 + m] = value
                u[m], moving[m] = w[6 + m], 0.0

        def rhs(t: float, y: np.ndarray, u: np.ndarray = u, on: np.ndarray = on, moving: np.ndarray = moving) -> np.ndarray:
            r = float(np.sum(on * ref.amplitude * np.sin(ref.omega * t + ref.phase)))
            surface = y[6:] if lagged else u
            dx = A @ y[:3] + B @ surface + B @ (tr.k3 * np.sin(prior.omega * t))
            dxm = Am @ y[3:6] + Bk2 * r
            return np.concatenate([dx, dxm, moving * (u - y[6:]) / tau]) if lagged else np.concatenate([dx, dxm])

        w = solve_ivp(rhs, (t0, t0 + dt), w, method="DOP853", rtol=rtol, atol=1e-15).y[:, -1]
        _, _, _, _, info = env.step(a)
        worst_w = max(worst_w, float(np.linalg.norm(env._w - w) / np.linalg.norm(w)))
        nz = np.abs(u) > 0
        worst_u = max(worst_u, float(np.max(np.abs(info["u"][nz] - u[nz]) / np.abs(u[nz]), initial=0.0)))
        if np.any(info["u"][~nz] != 0):
            worst_u = float("inf")
        u_prev = u
    return worst_w, worst_u
