"""A classical controller of one's own, as a factory ``Controller(prior)``: it gets the prior and the observations,
never the truth (the protocol of ``agents.controllers.base.Controller``: ``reset()``, ``act(obs)``).

    python evaluate.py --suite all --controllers "lqr-fixed=examples/lqr_factory.py:LQRFixedInverse" --out results/mine

The LQR state feedback of the paper's design (Sec. VII) through the inverse of the prior's initial jet estimates,
without adaptation: a third-party baseline in 20 lines.
"""

from __future__ import annotations

import numpy as np


class LQRFixedInverse:
    """u_d = -K1 x + k2 r (the prior's design), inverted through theta(0), mapped to the env's normalized action."""

    def __init__(self, prior) -> None:  # noqa: ANN001 - sj_gym.model.Prior
        self.prior = prior

    def reset(self) -> None:
        pass  # stateless

    def act(self, obs: np.ndarray) -> np.ndarray:
        p = self.prior
        x, r = obs[0:3], obs[6]
        ud = -p.design.K1 @ x + p.design.k2 * r
        v = p.theta1_init / np.maximum(p.theta2_init - ud, 1e-6)  # Eq. 6 with theta(0)
        return p.action_map.to_action(np.clip(v, p.v_min, p.v_max))  # the env's logarithmic map, inverted


class OwnLQR(LQRFixedInverse):
    """A designer's own LQR from the prior's nominal plant (``prior.plant.A``, ``prior.plant.B``): tighter state
    weights than the paper's Q1 = I, R = 0.5 I, the same fixed inverse through theta(0)."""

    def __init__(self, prior, q1: float = 4.0, r: float = 0.5) -> None:  # noqa: ANN001 - sj_gym.model.Prior
        import scipy.linalg

        super().__init__(prior)
        A, B = prior.plant.A, prior.plant.B
        P1 = scipy.linalg.solve_continuous_are(A, B, q1 * np.eye(3), r * np.eye(6))
        self.K1 = B.T @ P1 / r

    def act(self, obs: np.ndarray) -> np.ndarray:
        p = self.prior
        ud = -self.K1 @ obs[0:3] + p.design.k2 * obs[6]
        v = p.theta1_init / np.maximum(p.theta2_init - ud, 1e-6)
        return p.action_map.to_action(np.clip(v, p.v_min, p.v_max))
