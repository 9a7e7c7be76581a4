"""The adaptive inverse with an augmented error (Karason and Annaswamy 1994): laws whose Lyapunov property holds
whatever the command the inverse is asked for, saturated or corrected.

The paper's laws (Eqs. 14-16) cancel the parameter errors' term of the error equation only while the inverse
delivers the commanded deflection: ``u_hat(v) = theta2 - theta1 / v`` equals ``u_d``. A residual's correction
``delta`` or a saturated voltage breaks that, and nothing then keeps the estimates from drifting. Here the part of
the error that the *known* mismatch explains is removed before the laws see it:

    x_Delta' = A_m x_Delta + B (u_hat(v) - u_d),   x_Delta(0) = 0,      e_a = e - x_Delta,

with ``v`` the voltage applied (saturated) and ``u_d`` the paper's command (Eq. 24). Since
``u = u_hat(v) - theta2~ + theta1~ / v`` for any v (theta~ = estimate - truth), ``e_a' = A_m e_a + B (theta1~ w -
theta2~ - k3~ d)`` with the regressor ``w = 1 / v`` of the applied voltage, and the laws

    theta1' = -gamma1 (e_a^T P b_i) w_i,   theta2' = gamma2 e_a^T P b_i,   k3' = gamma3 (e_a^T P b_i) d_i

(projected onto the prior's box, as the paper's) give, for V_a = e_a^T P e_a + sum theta~^2 / gamma (Eq. 18 with
e_a in place of e), **V_a' <= -e_a^T Q e_a** for every correction and every saturation. What follows, and only
this, under the paper's assumptions (the linear plant A, B; the truth inside the projection box; no actuator lag,
gyro noise or fault) and in continuous time:

* V_a never rises: the estimates stay inside {sum theta~^2 / gamma <= V_a(0)}, whatever the policy does (no drift);
* int_0^inf e_a^T Q e_a dt <= V_a(0), and with bounded signals e_a -> 0;
* e = e_a + x_Delta: the tracking error is e_a plus the known linear response of the stable A_m to the correction
  and to saturation's shortfall. x_Delta is bounded while that input is, which the plant (an unstable eigenvalue at
  +0.448 /s) and bounded jets make a regional matter only: no global bound on x exists, and each episode reports its
  own certificate (:meth:`AugmentedErrorInverse.certificate`).

The cost: the adaptation no longer absorbs the correction; the policy owns its effect (x_Delta). With no correction
and nothing saturated, u_hat(v) = u_d exactly, x_Delta stays 0 and the controller is the paper's, bit for bit
(``tests/test_augmented.py``, with the mutations that break each claim). Discretized as the paper's controller is
(forward Euler at the env's dt, the inverse held over the step): V_a may rise per step by O(dt^2).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.controllers.adaptive_inverse import AdaptiveInverseController
from agents.controllers.base import XM, D, R, X
from sj_gym import portable


class AugmentedErrorInverse(AdaptiveInverseController):
    """The paper's adaptive inverse driven by the augmented error (module docstring). ``act(obs, ud_correction)``
    adds the correction to u_d unlimited (no premise on the reach): saturation is accounted for, not avoided."""

    name = "augmented-inverse"
    row_state = ("theta1", "theta2", "k3", "x_delta")  # what a batch keeps per row (BatchedBase), from <name>_init

    def __init__(self, prior: Any, **kwargs: Any) -> None:
        self.x_delta_init = np.zeros(3)
        self._AmT = np.array(prior.reference_model).T.copy()
        self._BT = np.array(prior.plant.B).T.copy()
        super().__init__(prior, **kwargs)

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.x_delta = self.x_delta_init.copy()
        self.shortfall_peak: Any = 0.0  # the largest |u_hat(v) - u_d - delta| so far (saturation's shortfall; per row)

    def act(self, obs: np.ndarray, ud_correction: np.ndarray | None = None) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        x, d = obs[..., X], obs[..., D]
        e = x - obs[..., XM]
        ud = self.desired_control(x, obs[..., R], d, self.k3 if self.disturbance else None)
        self._observe_premise(ud)
        delta = np.zeros_like(ud) if ud_correction is None else np.broadcast_to(ud_correction, ud.shape)
        command = ud + delta if ud_correction is not None else ud
        v = self.inverse(command, self.theta1, self.theta2)
        margin = self.theta2 - command
        exact = (margin > 0) & (v == self.theta1 / np.where(margin > 0, margin, 1.0))  # the inverse was not clipped
        shortfall = np.where(exact, 0.0, self.theta2 - self.theta1 / v - command)  # u_hat(v) - command
        self.shortfall_peak = np.maximum(self.shortfall_peak, np.abs(shortfall).max(axis=-1))
        self.ud = command
        if self.adapt:
            ePb = portable.matmul(self.law_error(e), self._PBT)  # e_a^T P b_i
            dt, p = self._dt, self.prior
            g1 = self.theta1_rate(ePb, exact, margin, v)
            g2 = self.gamma2 * ePb
            self.theta1 = np.minimum(np.maximum(self.theta1 + dt * g1, p.theta1_lower), p.theta1_upper)
            self.theta2 = np.minimum(np.maximum(self.theta2 + dt * g2, p.theta2_lower), p.theta2_upper)
            if self.disturbance:
                self.k3 = np.minimum(np.maximum(self.k3 + dt * self.gamma3 * ePb * d, -p.k3_bound), p.k3_bound)
        drive = self.drive(delta, shortfall)  # u_hat(v) - u_d
        if np.any(drive != 0) or np.any(self.x_delta != 0):
            self.x_delta = self.x_delta + self._dt * (portable.matmul(self.x_delta, self._AmT) + portable.matmul(drive, self._BT))
        return self.to_action(v)

    def law_error(self, e: np.ndarray) -> np.ndarray:
        """The error the laws see: e_a = e - x_Delta."""
        return e - self.x_delta

    def theta1_rate(self, ePb: np.ndarray, exact: np.ndarray, margin: np.ndarray, v: np.ndarray) -> np.ndarray:
        """theta1' = -gamma1 (e_a^T P b_i) / v_i with v the applied voltage (where the inverse was exact, 1 / v is
        (theta2 - command) / theta1, written as the paper's Eq. 14 writes it: the same bits)."""
        return np.where(exact, -self.gamma1 * ePb * margin / self.theta1, -self.gamma1 * ePb / v)

    def drive(self, delta: np.ndarray, shortfall: np.ndarray) -> np.ndarray:
        """x_Delta's input u_hat(v) - u_d: the correction and saturation's shortfall."""
        return delta + shortfall

    def certificate(self) -> dict[str, Any]:
        """This episode's account of e = e_a + x_Delta so far (per row of a batch): ||x_Delta|| now and the largest
        saturation shortfall (0: nothing saturated, and x_Delta is the correction's response alone)."""
        return {"x_delta_norm": np.linalg.norm(self.x_delta, axis=-1), "shortfall_peak": self.shortfall_peak}
