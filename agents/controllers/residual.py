"""Residual learning on the paper's controller: the adaptive inverse runs, adaptive laws included, and a policy adds a
bounded correction, in one of two places.

**On the desired deflection** (:class:`ResidualOnDesiredControl`, the variant the theory covers): the correction
``delta = bound_deg * clip(r, -1, 1)`` (deg per array) is added to u_d before the inverse (Eq. 6), and the laws
(Eqs. 14-16, 26) see the corrected command; the correction is limited to the inverse's reach
(:meth:`~agents.controllers.adaptive_inverse.AdaptiveInverseController.limit_correction`) and the estimates are projected onto a
compact set. The error equation becomes ``e' = A_m e + B u~ + B delta``: the laws cancel the ``u~`` term as in the
paper, so ``V' <= -e^T Q e + 2 e^T P B delta``; while the paper's own command stays in the inverse's reach the
mean-square tracking error obeys ``int_0^T ||e||^2 dt <= 2 V(0) / lambda + 4 beta^2 T / lambda^2`` and V, hence every
signal, stays bounded (:func:`guarantee_constants`; derivation in ``docs/contenders.md``; ``tests/test_guarantee.py``).
With ``r = 0`` it is the paper's controller bit for bit.

**On the action** (:class:`ResidualOnAdaptiveInverse`, the first variant, kept as an ablation): described below; the
laws then use the base command's regressor while the plant receives another, so the residual is an uncancelled term
and the paper's argument no longer covers the controller.

The applied action is ``clip(a_inv + bound * clip(r, -1, 1), -1, 1)`` in the env's normalized action units, where
``a_inv`` is the adaptive inverse's action for the current (measured) observation and ``r`` the policy's output; the
policy observes ``(obs (16), a_inv (6))``. With ``r = 0`` this is exactly the paper's controller, so training starts
from its performance; ``bound`` (the hyperparameter ``residual_action_bound``) caps how far the policy may move each
array's command (0.2: a fifth of the half-range of the logarithmic voltage map). The base controller reads only the
prior and the observations, like every non-oracle controller.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from agents.controllers.adaptive_inverse import AdaptiveInverseController
from agents.controllers.augmented import AugmentedErrorInverse
from sj_gym.model import N_ARRAYS


def residual_action(a_base: np.ndarray, r: np.ndarray, bound: float) -> np.ndarray:
    """The applied action: the base command plus the bounded correction, inside [-1, 1]. Batch-safe."""
    return np.clip(a_base + bound * np.clip(r, -1.0, 1.0), -1.0, 1.0).astype(np.float32)


def residual_observation(obs: np.ndarray, a_base: np.ndarray) -> np.ndarray:
    """What the residual policy observes: the env's observation and the base command. Batch-safe."""
    return np.concatenate([obs, a_base], axis=-1).astype(np.float32)


def residual_observation_space(env_space: gym.spaces.Box) -> gym.spaces.Box:
    """What a residual policy observes: the env's observation (16) and the base command (6, in [-1, 1])."""
    return gym.spaces.Box(
        np.concatenate([env_space.low, -np.ones(N_ARRAYS, np.float32)]),
        np.concatenate([env_space.high, np.ones(N_ARRAYS, np.float32)]),
        dtype=np.float32,
    )


def residual_spaces(env: gym.Env) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    """A residual wrapper's spaces: :func:`residual_observation_space`, and the action r in [-1, 1]^6."""
    return residual_observation_space(env.observation_space), gym.spaces.Box(-1.0, 1.0, (N_ARRAYS,), np.float32)


def check_command_bound(bound: float) -> float:
    """A residual on the command's bound (normalized units), checked where a caller builds one."""
    if not (np.isfinite(bound) and 0 < bound <= 2):
        raise ValueError(f"residual_action_bound: expected a number in (0, 2], got {bound!r}")
    return float(bound)


class ResidualOnAdaptiveInverse(gym.Wrapper):
    """Training wrapper: the env as the residual policy sees it (see the module docstring). Rewards are the env's."""

    def __init__(self, env: gym.Env, bound: float) -> None:
        super().__init__(env)
        self.bound = check_command_bound(bound)
        self.base = AdaptiveInverseController(env.unwrapped.prior)
        self.observation_space, self.action_space = residual_spaces(env)
        self._a_base: np.ndarray | None = None

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self.base.reset()
        self._a_base = self.base.act(obs)
        return residual_observation(obs, self._a_base), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(residual_action(self._a_base, np.asarray(action), self.bound))
        self._a_base = self.base.act(obs)  # the base controller's laws advance every step, as when it flies alone
        return residual_observation(obs, self._a_base), reward, terminated, truncated, info


class ResidualOnDesiredControl(gym.Wrapper):
    """Training wrapper of the theory-covered variant (module docstring): the policy's output ``r`` in [-1, 1]^6
    corrects the adaptive inverse's desired deflection by ``bound_deg * r`` deg before the inverse. It observes
    (obs (16), the uncorrected base command (6), normalized actions); rewards are the env's. Under
    ActionRepeat(``hold_steps``) it takes a decision every ``hold_steps`` base steps since the reset, and flies it as
    :class:`ResidualHold` does (``ramp``: ``residual_ramp``; ``mean``: ``residual_obs_mean``)."""

    def __init__(self, env: gym.Env, bound_deg: float, hold_steps: int = 1, ramp: bool = False, mean: bool = False) -> None:
        super().__init__(env)
        self.base = AdaptiveInverseController(env.unwrapped.prior)
        self.hold = ResidualHold(bound_deg, hold_steps, (N_ARRAYS,), ramp, mean)
        self.bound = self.hold.bound
        self.observation_space, self.action_space = residual_spaces(env)
        self._obs: np.ndarray | None = None

    def _seen(self, obs: np.ndarray) -> np.ndarray:
        self._obs = obs
        return residual_observation(obs, self.base.preview(obs))

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self.base.reset()
        seen = self._seen(obs)
        self.hold.start(seen)
        return self.hold.policy_input(seen), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.hold.due:
            self.hold.decide(np.asarray(action))
        obs, reward, terminated, truncated, info = self.env.step(self.base.act(self._obs, ud_correction=self.hold.correction()))
        seen = self._seen(obs)
        self.hold.see(seen)
        return self.hold.policy_input(seen), reward, terminated, truncated, info


def guarantee_constants(prior: Any, rho: float, disturbance: bool | None = None) -> dict[str, float]:
    """The constants of the guarantee (``docs/contenders.md``) for a correction of bound ``rho`` (deg):
    ``lam`` = lambda_min(Q), ``beta`` = ||P B||_2 rho sqrt(6), ``lam_min_P``/``lam_max_P`` of Eq. 15's P, ``D`` the most
    the parameter errors can add to V inside the projection set, and ``v_bar`` = D + 4 beta^2 lambda_max(P) / lam^2:
    V(t) <= max(V(0), v_bar) and ||e(t)||^2 <= max(V(0), v_bar) / lambda_min(P)."""
    P, B, Am = prior.design.P, prior.plant.B, prior.reference_model
    Q = -(P @ Am + Am.T @ P)
    lam = float(np.linalg.eigvalsh(0.5 * (Q + Q.T)).min())
    eig_p = np.linalg.eigvalsh(P)
    beta = float(np.linalg.norm(P @ B, 2) * rho * np.sqrt(N_ARRAYS))
    D = float(np.sum((prior.theta1_upper - prior.theta1_lower) ** 2) / prior.gamma1)
    D += float(np.sum((prior.theta2_upper - prior.theta2_lower) ** 2) / prior.gamma2)
    if prior.disturbance_model if disturbance is None else disturbance:
        D += float(np.sum((2 * prior.k3_bound) ** 2) / prior.gamma3)
    v_bar = D + 4 * beta**2 * float(eig_p.max()) / lam**2
    return {"lam": lam, "beta": beta, "lam_min_P": float(eig_p.min()), "lam_max_P": float(eig_p.max()), "D": D, "v_bar": v_bar}


def desired_control_correction(r: np.ndarray, bound_deg: float) -> np.ndarray:
    """The correction of u_d (deg): ``bound_deg * clip(r, -1, 1)``. Batch-safe."""
    return bound_deg * np.clip(np.asarray(r, dtype=np.float64), -1.0, 1.0)


def ramped_correction(previous: np.ndarray, target: np.ndarray, k: int, hold_steps: int) -> np.ndarray:
    """The correction in force at base step ``k`` (1..``hold_steps``) of a hold that ramps from ``previous`` to ``target``:
    ``previous + (k / hold_steps) (target - previous)``, a convex combination of two corrections, so inside their box
    (``residual_ramp``). Batch-safe."""
    w = k / hold_steps
    return (1.0 - w) * np.asarray(previous, dtype=np.float64) + w * np.asarray(target, dtype=np.float64)


class HoldMean:
    """Per-row mean of the policy's observations since the last decision (``residual_obs_mean``): what a residual
    policy reads at its next decision is the mean of its hold's observations (obs and the base command's preview, one
    per base step; a reset's alone), not the last one, so one gyro sample no longer sets each decision. Only the
    policy reads it: the adaptive inverse reads every raw measurement."""

    def __init__(self) -> None:
        self._sum, self._count = np.zeros(0), np.zeros(0)  # sized by the first reset (all rows)

    def clear(self) -> None:
        """A new decision: the next hold's mean starts."""
        self._sum[...] = 0.0
        self._count[...] = 0.0

    def add(self, obs: np.ndarray, rows: np.ndarray | None = None) -> None:
        """The observation after one base step, on ``rows`` (None: all)."""
        rows = ... if rows is None else rows
        self._sum[rows] += np.asarray(obs, dtype=np.float64)[rows]
        self._count[rows] += 1.0

    def reset_rows(self, obs: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Rows whose episode (re)starts: their reset observation alone (``None``: all rows)."""
        obs = np.asarray(obs, dtype=np.float64)
        if self._sum.shape != obs.shape:
            self._sum, self._count = np.zeros(obs.shape), np.zeros(obs.shape[:-1])
        rows = ... if mask is None else mask
        self._sum[rows] = obs[rows]
        self._count[rows] = 1.0

    def mean(self, dtype: Any = np.float32) -> np.ndarray:
        return (self._sum / self._count[..., None]).astype(dtype)


class CorrectionRamp:
    """Per-row state of ``residual_ramp`` for a correction held ``hold_steps`` base steps: the correction in force (0 at an
    episode's start: the paper's controller) and each decision's ramp from it (``hold_steps`` <= 1: no ramp, a jump)."""

    def __init__(self, hold_steps: int, shape: tuple[int, ...]) -> None:
        self.hold_steps = int(hold_steps)
        self.applied = np.zeros(shape)  # the correction in force (deg)
        self._from, self._to, self._k = self.applied, self.applied, 0

    def decide(self, target: np.ndarray) -> None:
        """A new decision: ramp from the correction in force to ``target``."""
        self._from, self._to, self._k = self.applied.copy(), np.asarray(target, dtype=np.float64), 0

    def next(self) -> np.ndarray:
        """The correction of the next base step of the hold."""
        self._k = min(self._k + 1, self.hold_steps)
        self.applied = self._to if self.hold_steps <= 1 else ramped_correction(self._from, self._to, self._k, self.hold_steps)
        return self.applied

    def reset_rows(self, mask: np.ndarray | None = None) -> None:
        """Rows whose episode (re)starts: no correction in force (``None``: all rows)."""
        applied = np.array(self.applied)
        if mask is None:
            applied[...] = 0.0
        else:
            applied[mask] = 0.0
        self.applied = applied


class ResidualHold:
    """What a residual on the desired deflection does between its decisions, the one copy that the training wrapper,
    the native batch and :class:`agents.learning.policy.PolicyController` fly: the correction of u_d at each base step
    of a hold of ``hold_steps`` base steps (the decision's ``bound_deg * clip(r)`` deg, held; ``ramp``: ramped from the one in
    force, :class:`CorrectionRamp`), and what the policy reads at its next decision (the last observation; ``mean``:
    the hold's mean, :class:`HoldMean`). Rows of a batch decide together; ``due`` counts base steps since the last
    start of all rows (the wrapper's and the controller's episode), where a decision falls due every ``hold_steps``."""

    def __init__(self, bound_deg: float, hold_steps: int, shape: tuple[int, ...], ramp: bool = False, mean: bool = False) -> None:
        if not (np.isfinite(bound_deg) and 0 < bound_deg <= 10):
            raise ValueError(f"residual_bound (deg, on the desired deflection): expected a number in (0, 10], got {bound_deg!r}")
        if (ramp or mean) and hold_steps < 2:
            raise ValueError(f"residual_ramp, residual_obs_mean: apply to a hold (action_repeat) > 1, got {hold_steps!r}")
        self.bound, self.hold_steps = float(bound_deg), int(hold_steps)
        self.ramp = CorrectionRamp(self.hold_steps if ramp else 0, shape)  # 0 steps: each decision a jump
        self.mean = HoldMean() if mean else None
        self._k = 0

    @property
    def averages(self) -> bool:
        """Whether the policy reads the hold's mean (then every base step's observation is needed)."""
        return self.mean is not None

    @property
    def due(self) -> bool:
        """A decision falls due at this base step (every ``hold_steps`` since the last start of all rows)."""
        return self._k % self.hold_steps == 0

    def start(self, seen: np.ndarray | None, mask: np.ndarray | None = None) -> None:
        """Rows whose episode (re)starts (``None``: all, and the count restarts): no correction in force, the hold's
        mean their policy observation ``seen`` alone."""
        self.ramp.reset_rows(mask)
        if self.mean is not None:
            self.mean.reset_rows(seen, mask)
        if mask is None:
            self._k = 0

    def see(self, seen: np.ndarray | None, rows: np.ndarray | None = None) -> None:
        """The policy observation after one base step, on ``rows`` (None: all); kept only for the hold's mean."""
        if self.mean is not None:
            self.mean.add(seen, rows)

    def policy_input(self, seen: np.ndarray | None) -> np.ndarray:
        """What the policy decides on: ``seen`` (the last observation), or the hold's mean."""
        return seen if self.mean is None else self.mean.mean()

    def decide(self, r: np.ndarray) -> np.ndarray:
        """The policy's output ``r`` in [-1, 1]^6: the hold's correction (deg; with the ramp, its target)."""
        delta = desired_control_correction(r, self.bound)
        self.ramp.decide(delta)
        if self.mean is not None:
            self.mean.clear()
        return delta

    def correction(self) -> np.ndarray:
        """The correction of u_d (deg) at the next base step of the hold."""
        self._k += 1
        return self.ramp.next()


def residual_base(name: str) -> type:
    """The controller class a residual on u_d corrects (``residual_base``): the paper's or the augmented-error one."""
    return {"adaptive-inverse": AdaptiveInverseController, "augmented-inverse": AugmentedErrorInverse}[name]


def _row_state(ctrl: Any) -> tuple[str, ...]:
    """What a batch keeps per row, each restarted from its ``<name>_init``: the estimates, and a controller's own
    additions (``row_state``: the augmented error's x_Delta)."""
    return getattr(ctrl, "row_state", ("theta1", "theta2", "k3"))


class BatchedBase:
    """The adaptive inverse for a batch of ``n`` envs: per-row estimates that reset and advance row by row (rows whose
    episode has ended, or that are resetting, keep or restart theirs; the arithmetic is the controller's own).
    ``n = None``: the controller on whatever batch it is handed, restarted as a whole (inference)."""

    def __init__(self, prior: Any, n: int | None, base: type = AdaptiveInverseController) -> None:
        self.ctrl = base(prior)
        self.n = n
        self.reset_rows(None)

    def reset_rows(self, mask: np.ndarray | None, seed: int | None = None) -> None:
        """Restart the rows of ``mask`` (``None``: all; with ``n = None``, the controller's own reset)."""
        c = self.ctrl
        if self.n is None:
            c.reset(seed)
            return
        mask = np.ones(self.n, dtype=bool) if mask is None else mask
        for name in _row_state(c):
            init = getattr(c, f"{name}_init")
            arr = np.array(np.broadcast_to(getattr(c, name), (self.n, *init.shape)))
            arr[mask] = init
            setattr(c, name, arr)

    def act(self, obs: np.ndarray, active: np.ndarray | None, ud_correction: np.ndarray | None = None) -> np.ndarray:
        """The controller's batched act; the laws of rows outside ``active`` (None: all) are left as they were."""
        c = self.ctrl
        before = [getattr(c, name) for name in _row_state(c)]
        action = c.act(obs, ud_correction=ud_correction)
        if active is not None and not active.all():
            keep = ~active
            for name, old in zip(_row_state(c), before, strict=True):
                shape = (self.n, *getattr(c, f"{name}_init").shape)
                arr = np.array(np.broadcast_to(getattr(c, name), shape))
                arr[keep] = np.broadcast_to(old, shape)[keep]
                setattr(c, name, arr)
        return action

    def preview(self, obs: np.ndarray) -> np.ndarray:
        return self.ctrl.preview(obs)
