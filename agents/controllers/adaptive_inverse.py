"""The paper's adaptive inverse controller (Secs. III-VI) and the inverse-based baselines.

Discretization at the env's step dt (the laws are continuous-time): at each sample t_k
the controller reads x, x_m, r, d, forms ``u_d`` (Eq. 11 / Eq. 24) and the voltage of
the inverse (Eq. 6) from the current estimates, and holds it over the step; then it
advances the estimates by one forward-Euler step of Eqs. 14 and 26 followed by the
projection onto ``theta^a <= theta <= theta^b`` (the discrete form of Eq. 16, with the prior's upper bounds theta^b
beside the paper's lower ones: a compact set, so the estimates stay bounded whatever drives them):

    theta_{k+1} = clip(theta_k + dt g(t_k), theta^a, theta^b),   k3_{k+1} = clip(k3_k + dt gamma3 e^T P b d, -k3^b, k3^b).

Every product is :func:`sj_gym.portable.matmul` (one order of operations, not BLAS's per-CPU kernels): the same
bits on every machine. This is first order in dt: ``tests/test_agents.py`` checks the sampled closed loop
against the continuous-time one (scipy ``solve_ivp``).

Sign of the adaptive law. The paper's implementation line ``theta = -int (g + f) + theta(0)``
contradicts Eq. 14 (``theta' = g + f``). With Eq. 17, ``e^T P e`` contributes
``2 sum_i e^T P b_i ((theta2 - u_d) / theta1 theta1~ - theta2~)`` to V' (Eq. 19). The
choice ``g1 = -gamma1 e^T P b_i (theta2 - u_d) / theta1``, ``g2 = gamma2 e^T P b_i`` makes
``2 theta~ gamma^-1 theta'`` cancel exactly that term *only* if ``theta' = +g`` (Eq. 20);
with the minus sign the two add up and V' is indefinite. So ``theta = +int (g + f) + theta(0)``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from agents.controllers.base import XM, Controller, D, R, X
from sj_gym import portable
from sj_gym.model import BASELINE_JET, N_ARRAYS, Prior, Truth

EDGE_RTOL = 1e-12  # a voltage this close (relative) to v_min or v_max is on the bound, not past it (float rounding)


class InverseController(Controller):
    """Shared machinery: ``u_d`` (Eq. 24), the inverse (Eq. 6) with assumption-(7) handling, the action map.

    Assumption (7) ``u_d < theta2``: where it fails the inverse has no finite positive
    solution; the voltage is set to ``v_max`` (the largest deflection available, the
    closest the array can come) and the violation is counted. Any voltage outside
    [v_min, v_max] is saturated there, and counted as a saturation when it is past the bound by more than rounding
    (:data:`EDGE_RTOL`: a command exactly on the reach's edge, where a residual's limit puts it, gives the bound to
    an ulp or two). Never NaN, inf or v <= 0.
    """

    def __init__(self, prior: Prior) -> None:
        self.prior = prior
        design = prior.design
        self._K1T = np.array(design.K1).T.copy()  # u_d = -x K1^T + ...
        self._k2 = np.array(design.k2)
        self._PBT = portable.matmul(prior.plant.B.T, design.P).T.copy()  # column i: P b_i, so e^T P b_i = (e PBT)_i
        self._dt = prior.dt
        self.assumption7_violations = 0
        self.saturations = 0

    def reset(self, seed: int | None = None) -> None:
        self.assumption7_violations = 0
        self.saturations = 0

    def desired_control(self, x: np.ndarray, r: Any, d: np.ndarray, k3: np.ndarray | None) -> np.ndarray:
        """Eq. 11, or Eq. 24 when ``k3`` is given: ``u_d = -K1 x + k2 r - k3 d``. Batch-safe (x: (..., 3), r: (...))."""
        ud = -portable.matmul(x, self._K1T) + self._k2 * np.asarray(r)[..., None]
        return ud if k3 is None else ud - k3 * d

    def inverse(self, ud: np.ndarray, theta1: np.ndarray, theta2: np.ndarray, count: bool = True) -> np.ndarray:
        """Eq. 6: ``v = theta1 / (theta2 - u_d)``, finite and inside [v_min, v_max] (``count``: the diagnostics)."""
        margin = theta2 - ud
        ok = margin > 0
        if not ok.all():
            if count:
                self.assumption7_violations = self.assumption7_violations + (~ok).sum(-1)  # per episode of a batch
            v = np.where(ok, theta1 / np.where(ok, margin, 1.0), self.prior.v_max)
        else:
            v = theta1 / margin
        lo, hi = self.prior.v_min, self.prior.v_max
        sat = (v < lo) | (v > hi)
        if sat.any():
            if count:  # a command on the reach's edge gives v_min or v_max to rounding: clamped, not counted
                beyond = (v < lo * (1.0 - EDGE_RTOL)) | (v > hi * (1.0 + EDGE_RTOL))
                self.saturations = self.saturations + beyond.sum(-1)
            v = np.minimum(np.maximum(v, lo), hi)
        return v

    def to_action(self, v: np.ndarray) -> np.ndarray:
        """Voltages -> the env's normalized action (the prior's action map, the env's own)."""
        return np.minimum(np.maximum(self.prior.voltage_to_action(v), -1.0), 1.0).astype(np.float32)

    def diagnostics(self) -> dict[str, Any]:
        return {"assumption7_violations": self.assumption7_violations, "saturations": self.saturations}


class AdaptiveInverseController(InverseController):
    """Secs. III-VI: LQR state feedback, adaptive inverse Eq. 6, laws Eqs. 14-16 (and Eq. 26).

    Built from a :class:`sj_gym.Prior` only. Defaults are the prior's (Sec. VII:
    gamma1 = 20, gamma2 = 4, gamma3 = 1, theta^a = 0.1, Table 2-3 initial estimates);
    every one can be overridden. ``disturbance`` switches the k3 term of Eq. 24/26 on or
    off (default: whether the prior models disturbances). ``adapt=False`` freezes the
    estimates (the fixed-inverse baseline).
    """

    name = "adaptive-inverse"

    def __init__(
        self,
        prior: Prior,
        *,
        gamma1: float | None = None,
        gamma2: float | None = None,
        gamma3: float | None = None,
        theta1_init: Any = None,
        theta2_init: Any = None,
        k3_init: Any = None,
        disturbance: bool | None = None,
        adapt: bool = True,
    ) -> None:
        super().__init__(prior)
        self.gamma1 = prior.gamma1 if gamma1 is None else float(gamma1)
        self.gamma2 = prior.gamma2 if gamma2 is None else float(gamma2)
        self.gamma3 = prior.gamma3 if gamma3 is None else float(gamma3)
        self.theta1_init = np.array(prior.theta1_init if theta1_init is None else theta1_init, dtype=float)
        self.theta2_init = np.array(prior.theta2_init if theta2_init is None else theta2_init, dtype=float)
        self.k3_init = np.array(prior.k3_init if k3_init is None else k3_init, dtype=float)
        for name in ("theta1", "theta2"):
            init, lower = getattr(self, f"{name}_init"), getattr(prior, f"{name}_lower")
            if init.shape != (N_ARRAYS,) or np.any(init < lower):
                raise ValueError(f"{name}_init: expected shape (6,) and >= {name}_lower {lower.tolist()}, got {init.tolist()}")
        self.disturbance = prior.disturbance_model if disturbance is None else bool(disturbance)
        self.adapt = adapt
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.theta1 = self.theta1_init.copy()
        self.theta2 = self.theta2_init.copy()
        self.k3 = self.k3_init.copy()
        self.ud = np.zeros(N_ARRAYS)
        self._step = 0
        self.reach_exit_step: Any = -1  # premise (P): the first step whose own u_d left the reach (-1: never; per row)

    def act(self, obs: np.ndarray, ud_correction: np.ndarray | None = None) -> np.ndarray:
        """One action from an observation (16,), or a batch of actions (N, 6) from (N, 16): the estimates
        become per-episode arrays on the first batch after a reset.

        ``ud_correction`` (deg, the shape of u_d) is added to the desired deflection before the inverse, and the laws
        see the corrected command: the residual enters the error equation as a bounded input ``B delta`` only
        (:mod:`agents.controllers.residual`, ``docs/contenders.md``: the guarantee). None: the paper's controller, bit for bit."""
        obs = np.asarray(obs, dtype=np.float64)
        x, d = obs[..., X], obs[..., D]
        e = x - obs[..., XM]
        ud = self.desired_control(x, obs[..., R], d, self.k3 if self.disturbance else None)
        self._observe_premise(ud)
        if ud_correction is not None:
            ud = ud + self.limit_correction(ud, ud_correction)
        v = self.inverse(ud, self.theta1, self.theta2)
        self.ud = ud
        if self.adapt:
            ePb = portable.matmul(e, self._PBT)  # e^T P b_i, i = 1..6
            dt = self._dt
            g1 = -self.gamma1 * ePb * (self.theta2 - ud) / self.theta1  # Eq. 14
            g2 = self.gamma2 * ePb
            p = self.prior  # Eq. 16's projection, onto [theta^a, theta^b]: the upper bounds bind on no paper scenario
            self.theta1 = np.minimum(np.maximum(self.theta1 + dt * g1, p.theta1_lower), p.theta1_upper)
            self.theta2 = np.minimum(np.maximum(self.theta2 + dt * g2, p.theta2_lower), p.theta2_upper)
            if self.disturbance:  # Eq. 26, projected onto |k3| <= k3_bound
                self.k3 = np.minimum(np.maximum(self.k3 + dt * self.gamma3 * ePb * d, -p.k3_bound), p.k3_bound)
        return self.to_action(v)

    def reach(self) -> tuple[np.ndarray, np.ndarray]:
        """The inverse's reach [lo, hi] per array under the current estimates: v = theta1 / (theta2 - u) lies in
        [v_min, v_max] exactly for u in [theta2 - theta1 / v_min, theta2 - theta1 / v_max]."""
        return self.theta2 - self.theta1 / self.prior.v_min, self.theta2 - self.theta1 / self.prior.v_max

    def _observe_premise(self, ud: np.ndarray) -> None:
        """Record the first step at which the controller's own command u_d (before any correction) left the reach:
        premise (P) of the residual's guarantee, reported per episode (``reach_exit_s`` in metrics.json)."""
        lo, hi = self.reach()
        out = ~np.all((ud >= lo) & (ud <= hi), axis=-1)
        self.reach_exit_step = np.where((np.asarray(self.reach_exit_step) < 0) & out, self._step, self.reach_exit_step)
        self._step += 1

    def diagnostics(self) -> dict[str, Any]:
        exit_step = self.reach_exit_step
        return {**super().diagnostics(), "reach_exit_step": int(exit_step) if np.ndim(exit_step) == 0 else exit_step}

    def limit_correction(self, ud: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """A residual's correction of u_d, limited so that it never takes the command out of the inverse's reach.

        The inverse gives v = theta1 / (theta2 - u) inside [v_min, v_max] exactly for u in [lo, hi] =
        [theta2 - theta1 / v_min, theta2 - theta1 / v_max] (hi < theta2: assumption (7)). The correction is clipped to
        [min(0, lo - u_d), max(0, hi - u_d)]: where u_d is in reach, u_d + delta stays in reach; where it is not, the
        correction can only move it back. So the residual never causes a saturation or a violation of (7), and
        |delta| only shrinks (the bound rho stands). Zero gives zero: r = 0 is the paper's controller bit for bit."""
        lo, hi = self.reach()
        return np.minimum(np.maximum(delta, np.minimum(0.0, lo - ud)), np.maximum(0.0, hi - ud))

    def preview(self, obs: np.ndarray) -> np.ndarray:
        """The action :meth:`act` would return for ``obs`` without a correction, with no adaptation and no counting
        (what a residual policy on the desired deflection observes before it acts)."""
        obs = np.asarray(obs, dtype=np.float64)
        ud = self.desired_control(obs[..., X], obs[..., R], obs[..., D], self.k3 if self.disturbance else None)
        return self.to_action(self.inverse(ud, self.theta1, self.theta2, count=False))

    def desired_deflection(self) -> np.ndarray:
        return self.ud

    def estimates(self) -> dict[str, np.ndarray]:
        out = {"theta1": self.theta1.copy(), "theta2": self.theta2.copy()}
        if self.disturbance:
            out["k3"] = self.k3.copy()
        return out


class FixedInverseController(AdaptiveInverseController):
    """The paper's controller with adaptation off: the inverse of the initial estimates theta(0), k3(0)."""

    name = "fixed-inverse"

    def __init__(self, prior: Prior, **kwargs: Any) -> None:
        super().__init__(prior, adapt=False, **kwargs)


class BaselineInverseController(AdaptiveInverseController):
    """Fixed inverse of the baseline jet of Sec. II.D (``u = 15 - 33.33 / v``) for every array."""

    name = "baseline-inverse"

    def __init__(self, prior: Prior, **kwargs: Any) -> None:
        kwargs.setdefault("theta1_init", np.full(N_ARRAYS, BASELINE_JET.theta1))
        kwargs.setdefault("theta2_init", np.full(N_ARRAYS, BASELINE_JET.theta2))
        super().__init__(prior, adapt=False, **kwargs)


class PerfectInverseController(InverseController):
    """ORACLE: the exact inverse of the true jets, gains, drifts and disturbances, handed the truth explicitly.

    An upper bound on what inverse compensation can do, not a realizable controller.
    ``truth`` is a :class:`sj_gym.Truth` or a callable returning the current episode's
    (e.g. ``env.unwrapped.reveal_truth``; for a batch, a list with one per episode), read at each ``reset``; ``duration`` is the
    episode length (where a drift without an end stops). It knows the fault schedule's
    gains and drifts, but no inverse can move a stuck array or undo a lag.
    """

    name = "perfect-inverse"

    def __init__(self, prior: Prior, truth: Truth | Callable[[], Truth], duration: float = 100.0) -> None:
        super().__init__(prior)
        self._truth_source = truth
        self._duration = duration
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        from sj_gym.dynamics import fault_schedule, stack_schedules

        super().reset(seed)
        src = self._truth_source
        truth = src() if callable(src) else src
        if isinstance(truth, (list, tuple)):  # one truth per episode of a batch
            self.truth = _StackedTruth(truth)
            self._faults = stack_schedules([fault_schedule(t, self._duration) for t in truth])
        else:
            self.truth = truth
            self._faults = fault_schedule(truth, self._duration)
        self._k = 0

    def act(self, obs: np.ndarray) -> np.ndarray:
        from sj_gym.dynamics import drift_factors, effective_gain

        obs = np.asarray(obs, dtype=np.float64)
        tr, t = self.truth, self._k * self._dt
        self._k += 1
        eta = effective_gain(t, tr.eta, self._faults)
        theta1, theta2 = tr.theta1, tr.theta2
        if self._faults.has_drift:
            f = drift_factors(t, self._faults)
            theta1, theta2 = theta1 * f[0], theta2 * f[1]
        ud = self.desired_control(obs[..., X], obs[..., R], obs[..., D], tr.k3)
        # u = eta (theta2* - theta1* / v) = u_d  <=>  v = eta theta1* / (eta theta2* - u_d); a dead array (eta = 0) gets v_max
        return self.to_action(self.inverse(ud, eta * theta1, eta * theta2))


class _StackedTruth:
    """The fields of a batch of truths the oracle reads, stacked along a leading axis."""

    def __init__(self, truths: list[Truth] | tuple[Truth, ...]) -> None:
        for name in ("theta1", "theta2", "eta", "k3"):
            setattr(self, name, np.stack([getattr(t, name) for t in truths]))
