"""An independent check of the env's exact discretization: the same ZOH episode integrated by scipy ``solve_ivp``.

Written from the documented model (Eqs. 4, 13, 23, the action map), not from
``sj_gym.dynamics``, so that agreement means something. Used by the tests and by
``benchmarks/bench_accuracy.py``.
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


def true_deflection(env: SyntheticJetEnv, action: np.ndarray, t: float) -> np.ndarray:
    """Eq. 4 with eta(t), through the documented logarithmic action map."""
    tr, prior = env.reveal_truth(), env.prior
    v = np.sqrt(prior.v_min * prior.v_max) * (prior.v_max / prior.v_min) ** (np.clip(action, -1, 1) / 2)
    eta = tr.eta_after if (tr.eta_after is not None and t >= tr.eta_switch_time) else tr.eta
    return eta * (tr.theta2 - tr.theta1 / v)


def compare_with_solve_ivp(env: SyntheticJetEnv, actions: np.ndarray, rtol: float = 1e-12) -> tuple[float, float]:
    """Step ``env`` (just reset) through ``actions`` and integrate the same episode step by step with solve_ivp.

    Returns ``(worst relative state error ||w_env - w_ivp|| / ||w_ivp||, worst relative error of info["u"])``.
    """
    tr, prior, ref = env.reveal_truth(), env.prior, env.scenario.reference
    A, B, Am, Bk2, dt = tr.plant.A, tr.plant.B, prior.reference_model, prior.Bk2, env.scenario.dt
    w = np.concatenate([env._w[:3], env._w[3:]])
    k0 = env._k
    worst_w = worst_u = 0.0
    for j, a in enumerate(actions):
        t0 = (k0 + j) * dt
        u = true_deflection(env, a, t0)
        on = t0 >= ref.t_on  # reference components switch at step boundaries (documented)

        def rhs(t: float, y: np.ndarray, u: np.ndarray = u, on: np.ndarray = on) -> np.ndarray:
            r = float(np.sum(on * ref.amplitude * np.sin(ref.omega * t + ref.phase)))
            return np.concatenate([A @ y[:3] + B @ u + B @ (tr.k3 * np.sin(prior.omega * t)), Am @ y[3:] + Bk2 * r])

        w = solve_ivp(rhs, (t0, t0 + dt), w, method="DOP853", rtol=rtol, atol=1e-15).y[:, -1]
        _, _, _, _, info = env.step(a)
        worst_w = max(worst_w, float(np.linalg.norm(env._w - w) / np.linalg.norm(w)))
        worst_u = max(worst_u, float(np.max(np.abs(info["u"] - u) / np.abs(u))))
    return worst_w, worst_u
