"""Exact discretization and the pure, batch-safe step functions used by every env.

The single env calls these with arrays of shape ``(k,)``; the vector env with
``(num_envs, k)``. There is one copy of the physics, here.

Augmented state ``w = (x, x_m[, delta])``: plant Eq. 23 and reference model Eq. 13,
and, with actuator lag, the six surface deflections ``delta' = (u - delta) / tau``:

    w' = F w + G u + sum_j g_j a_j [t >= t_on_j] sin(omega_j t + phi_j),

with ``F = blockdiag(A*, A_m)``, ``G = (B*; 0)`` (with lag, x is driven by B* delta and
delta by u / tau), unit forcing directions ``g_j`` being ``(0; B k2)`` for the reference
components and ``(b_i*; 0)`` for the disturbance of array i. Over one step
``[t_k, t_k + dt]`` the input u is held and every sinusoid is
``sin(omega t_k + phi) cos(omega s) + cos(omega t_k + phi) sin(omega s)``, so

    w_{k+1} = Phi w_k + Gamma u_k + sum_j a_j gate_j (Mc_j sin(.) + Ms_j cos(.)),

where Phi, Gamma, Mc, Ms come from ONE matrix exponential of an augmented system
carrying (cos omega s, sin omega s) oscillators (Van Loan's construction). This is
exact for the ZOH input; gates switch at step boundaries.

A step's *step-end vector* is ``(observation (16), hidden states)``: the observation
layout of the env (x, x_m, r, d, e) followed by the states that are not observed (the
lagged deflections, if any); :func:`observation_map` and :func:`disturbance_map` take the
step's inputs to it, :func:`exogenous_at` gives its input-independent part. The step
itself (jets with the fault schedule, this map, noise, reward, termination) is compiled
once in :mod:`sj_gym.kernel`, and every env steps through it.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sj_gym import portable
from sj_gym._validation import SJGymValueError
from sj_gym.model import N_ARRAYS, N_STATES, Plant, Reference, Truth

N_AUG = 2 * N_STATES  # (x, x_m)
STEP_MAP_MAX = 1e12  # a larger step map entry means dt is far beyond the dynamics' time scales
OBS_DIM = N_AUG + 1 + N_ARRAYS + N_STATES  # (x, x_m, r, d, e)


@dataclass(frozen=True, eq=False)
class Discretization:
    """Precomputed exact step map. ``HT`` maps ``concat(w, u, forcing)`` to ``w_next``."""

    HT: np.ndarray  # (n_state + N_ARRAYS + 2 S, n_state)
    omega: np.ndarray  # (S,) reference components first, then the 6 disturbance frequencies
    phase: np.ndarray  # (S,)
    t_on: np.ndarray  # (S,)
    n_ref: int
    dt: float
    n_state: int = N_AUG  # N_AUG, plus N_ARRAYS lagged deflections with actuator lag

    @property
    def n_signals(self) -> int:
        return len(self.omega)

    @property
    def n_hidden(self) -> int:
        """States after x and x_m (not observed): the lagged deflections."""
        return self.n_state - N_AUG

    @property
    def out_dim(self) -> int:
        """Width of the step-end vector: the observation, then the hidden states."""
        return OBS_DIM + self.n_hidden


def discretize(
    plant: Plant,
    A_m: np.ndarray,
    Bk2: np.ndarray,
    reference: Reference,
    omega_d: np.ndarray,
    dt: float,
    lag_tau: np.ndarray | None = None,
) -> Discretization:
    """Build the exact step map for the true ``plant``, reference model ``A_m`` and input ``Bk2``.

    ``lag_tau`` (s, all > 0) adds the first-order actuator lag ``delta' = (u - delta) / tau``.
    """
    lagged = lag_tau is not None and bool(np.any(np.asarray(lag_tau) > 0))
    n, m = N_AUG + (N_ARRAYS if lagged else 0), N_ARRAYS
    n_ref = len(reference.amplitude)
    omega = np.concatenate([reference.omega, omega_d])
    phase = np.concatenate([reference.phase, np.zeros(N_ARRAYS)])
    t_on = np.concatenate([reference.t_on, np.zeros(N_ARRAYS)])
    S = len(omega)
    g = np.zeros((S, n))
    g[:n_ref, N_STATES:N_AUG] = Bk2
    g[n_ref:, :N_STATES] = plant.B.T  # b_i for array i

    size = n + m + 2 * S
    M = np.zeros((size, size))
    M[:N_STATES, :N_STATES] = plant.A
    M[N_STATES:N_AUG, N_STATES:N_AUG] = A_m
    if lagged:
        inv_tau = 1.0 / np.asarray(lag_tau, dtype=np.float64)
        M[:N_STATES, N_AUG:n] = plant.B  # x' = A x + B delta
        M[N_AUG:n, N_AUG:n] = -np.diag(inv_tau)  # delta' = (u - delta) / tau
        M[N_AUG:n, n : n + m] = np.diag(inv_tau)
    else:
        M[:N_STATES, n : n + m] = plant.B
    for j in range(S):
        o = n + m + 2 * j
        M[o, o + 1] = -omega[j]  # y1 = cos(omega s): y1' = -omega y2
        M[o + 1, o] = omega[j]  # y2 = sin(omega s): y2' = omega y1
        M[:n, o] = g[j]  # w is driven by y1
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        E = portable.expm(M * dt)  # not scipy's: the same bits on every CPU
    if not np.all(np.isfinite(E)) or np.abs(E).max() > STEP_MAP_MAX:
        growth = float(np.linalg.eigvals(M[:n, :n]).real.max()) if np.all(np.isfinite(M)) else float("inf")
        raise SJGymValueError(
            f"dt: the exact step map over dt = {dt} s overflows (entries beyond {STEP_MAP_MAX:g}); expected growth rates x dt, "
            f"omega dt and dt / actuator_lag of moderate size, got max Re(eig(A)) dt = {growth * dt:.3g}, "
            f"max omega dt = {float(np.abs(omega).max(initial=0.0)) * dt:.3g}"
        )
    Phi = E[:n, :n]
    Gamma = E[:n, n : n + m]
    osc = E[:n, n + m :].reshape(n, S, 2)
    Mc = osc[:, :, 0]  # response to sin(omega t_k + phi) cos(omega s)
    Ms = -osc[:, :, 1]  # y(0) = (0, 1) gives y1 = -sin(omega s)
    H = np.concatenate([Phi, Gamma, Mc, Ms], axis=1)
    HT = np.ascontiguousarray(H.T)
    for a in (HT, omega, phase, t_on):
        a.setflags(write=False)
    return Discretization(HT=HT, omega=omega, phase=phase, t_on=t_on, n_ref=n_ref, dt=float(dt), n_state=n)


def discretize_scenario(sc: Any) -> Discretization:
    """The exact step map of a :class:`~sj_gym.scenarios.Scenario`: its true plant and lag, the prior's reference model."""
    return discretize(
        sc.truth.plant, sc.prior.reference_model, sc.prior.Bk2, sc.reference, sc.prior.omega, sc.dt, lag_tau=sc.truth.actuator_lag
    )


def unit_forcing(t: np.ndarray | float, disc: Discretization) -> np.ndarray:
    """Gated unit-amplitude sinusoids ``([t >= t_on] sin(omega t + phi), [t >= t_on] cos(.))``, shape (..., 2S). Batch-safe."""
    tt = np.asarray(t)[..., None]
    ph = tt * disc.omega + disc.phase
    gate = tt >= disc.t_on
    return np.concatenate((gate * np.sin(ph), gate * np.cos(ph)), axis=-1)


def observed_signals(t: np.ndarray | float, disc: Discretization, ref_amp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The observed ``r(t)`` and ``d(t)`` (``d_i = sin(omega_i t)``, Eq. 23), as :func:`exogenous_at` forms them."""
    gs = unit_forcing(t, disc)[..., : disc.n_signals]
    return (gs[..., : disc.n_ref] * ref_amp).sum(-1), gs[..., disc.n_ref :]


def _step_end_columns(rows: np.ndarray, disc: Discretization) -> np.ndarray:
    """Rows of the step map (columns: next state) -> the same rows in the step-end layout."""
    out = np.zeros((rows.shape[0], disc.out_dim))
    out[:, :N_AUG] = rows[:, :N_AUG]
    out[:, OBS_DIM - N_STATES : OBS_DIM] = rows[:, :N_STATES] - rows[:, N_STATES:N_AUG]
    out[:, OBS_DIM:] = rows[:, N_AUG:]
    return out


def observation_map(disc: Discretization) -> np.ndarray:
    """Matrix taking ``concat(w, u)`` to the step-end vector's state part ``(x, x_m, 0, ..., 0, e, hidden)``.

    Rows of the step map for the states, zero columns where r and d go, and x - x_m
    for e, so a single matmul gives state and tracking error together.
    """
    out = _step_end_columns(disc.HT[: disc.n_state + N_ARRAYS], disc)
    out.setflags(write=False)
    return out


def _signal_rows(disc: Discretization) -> tuple[np.ndarray, np.ndarray]:
    """The Mc and Ms rows of the step map (one per signal: reference components, then disturbances)."""
    o, S = disc.n_state + N_ARRAYS, disc.n_signals
    return disc.HT[o : o + S], disc.HT[o + S : o + 2 * S]


def disturbance_map(disc: Discretization) -> np.ndarray:
    """Matrix taking ``(k3 * sin(omega t_k), k3 * cos(omega t_k))`` (12) to its part of the step-end vector."""
    Mc, Ms = _signal_rows(disc)
    R = disc.n_ref
    out = _step_end_columns(np.concatenate([Mc[R:], Ms[R:]]), disc)
    out.setflags(write=False)
    return out


def exogenous_at(k: np.ndarray, disc: Discretization, ref_amp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The exogenous table's rows (the reference's and the disturbances' columns) for step indices ``k`` (any shape). Batch-safe."""
    k = np.asarray(k)
    return _exogenous(unit_forcing(k * disc.dt, disc), unit_forcing((k + 1) * disc.dt, disc), disc, ref_amp)


def _exogenous(start: np.ndarray, end: np.ndarray, disc: Discretization, ref_amp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The exogenous rows from the gated unit sinusoids at each step's start and end."""
    R, S = disc.n_ref, disc.n_signals
    Mc, Ms = _signal_rows(disc)
    ref = np.concatenate((start[..., :R] * ref_amp, start[..., S : S + R] * ref_amp), axis=-1)
    T = portable.matmul(ref, _step_end_columns(np.concatenate([Mc[:R], Ms[:R]]), disc))
    T[..., OBS_DIM - N_STATES : OBS_DIM] = T[..., :N_STATES] - T[..., N_STATES:N_AUG]  # e's part, as x - x_m of the drive
    T[..., N_AUG] = (end[..., :R] * ref_amp).sum(-1)  # r(t_{k+1})
    T[..., N_AUG + 1 : N_AUG + 1 + N_ARRAYS] = end[..., R:S]  # d(t_{k+1})
    Ud = np.concatenate((start[..., R:S], start[..., S + R :]), axis=-1)
    return T, Ud


def initial_observation(w0: np.ndarray, t0: np.ndarray | float, disc: Discretization, ref_amp: np.ndarray) -> np.ndarray:
    """The (noise-free) observation at a reset, in float64 (the layout of the kernel's step-end vector, without the lagged surfaces)."""
    r, d = observed_signals(t0, disc, ref_amp)
    return np.concatenate((w0[..., :N_AUG], np.asarray(r)[..., None], d, tracking_error(w0)), axis=-1)


@dataclass(frozen=True, eq=False)
class FaultSchedule:
    """The fault events of a :class:`~sj_gym.model.Truth` as arrays, for batch-safe look-ups at step times.

    Gains: after the j-th distinct event time ``gain_times[j-1]`` the arrays where
    ``gain_set[j]`` take the gain ``gain_value[j]``. Drift: event e adds
    ``rate_e * clip(t - t0_e, 0, t1_e - t0_e)`` to the relative theta1*/theta2* of its array.
    Stuck: array i freezes from ``stuck_time[i]`` at ``stuck_value[i]`` (NaN: its last deflection).
    """

    gain_times: np.ndarray  # (G,)
    gain_set: np.ndarray  # (G + 1, 6) bool
    gain_value: np.ndarray  # (G + 1, 6)
    drift_t0: np.ndarray  # (E,)
    drift_t1: np.ndarray  # (E,)
    drift_rates: np.ndarray  # (E, 2, 6): rows theta1, theta2; one-hot over the arrays
    stuck_time: np.ndarray  # (6,)
    stuck_value: np.ndarray  # (6,)
    # which kinds occur (set once: effective_gain and the oracle read them every step)
    has_gain: bool = field(init=False)
    has_drift: bool = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "has_gain", bool(np.isfinite(self.gain_times).any()))
        object.__setattr__(self, "has_drift", bool(np.any(self.drift_rates != 0)))


def fault_schedule(truth: Truth, duration: float) -> FaultSchedule:
    """Compile ``truth.faults`` and its ``eta_after``/``eta_switch_time`` switch (drifts end at ``duration`` unless told)."""
    gain: list[tuple[float, int, float]] = []
    if truth.eta_after is not None and np.isfinite(truth.eta_switch_time):  # first: faults at the same time override it
        gain += [(truth.eta_switch_time, i, float(truth.eta_after[i])) for i in range(N_ARRAYS)]
    gain += [(f.time, f.array, 0.0 if f.kind == "dead" else f.value) for f in truth.faults if f.kind in ("loss", "dead")]
    times = sorted({t for t, _, _ in gain})
    gain_set = np.zeros((len(times) + 1, N_ARRAYS), dtype=bool)
    gain_value = np.zeros((len(times) + 1, N_ARRAYS))
    for j, t in enumerate(times, start=1):
        gain_set[j], gain_value[j] = gain_set[j - 1], gain_value[j - 1]
        for te, i, val in gain:  # in schedule order: a later-listed event at the same time wins
            if te == t:
                gain_set[j, i], gain_value[j, i] = True, val
    drifts = [f for f in truth.faults if f.kind == "drift"]
    rates = np.zeros((len(drifts), 2, N_ARRAYS))
    for e, f in enumerate(drifts):
        rates[e, 0, f.array], rates[e, 1, f.array] = f.theta1_rate, f.theta2_rate
    stuck_time, stuck_value = np.full(N_ARRAYS, np.inf), np.full(N_ARRAYS, np.nan)
    for f in sorted((f for f in truth.faults if f.kind == "stuck"), key=lambda f: f.time, reverse=True):
        stuck_time[f.array] = f.time  # the earliest event of an array wins
        stuck_value[f.array] = np.nan if f.value is None else f.value
    return FaultSchedule(
        gain_times=np.array(times, dtype=np.float64),
        gain_set=gain_set,
        gain_value=gain_value,
        drift_t0=np.array([f.time for f in drifts], dtype=np.float64),
        drift_t1=np.array([max(f.time, duration) if f.until is None else f.until for f in drifts], dtype=np.float64),
        drift_rates=rates,
        stuck_time=stuck_time,
        stuck_value=stuck_value,
    )


def stack_schedules(schedules: list[FaultSchedule]) -> FaultSchedule:
    """One schedule per row of a batch (leading axis), padded with events that never happen."""
    G = max(len(s.gain_times) for s in schedules)
    E = max(len(s.drift_t0) for s in schedules)

    def pad(a: np.ndarray, n: int, fill: Any, axis: int = 0) -> np.ndarray:
        extra = n - a.shape[axis]
        if extra == 0:
            return a
        shape = list(a.shape)
        shape[axis] = extra
        block = (
            np.full(shape, fill, dtype=a.dtype) if fill is not None else np.repeat(np.take(a, [-1], axis=axis), extra, axis=axis)
        )
        return np.concatenate([a, block], axis=axis)

    return FaultSchedule(
        gain_times=np.stack([pad(s.gain_times, G, np.inf) for s in schedules]),
        gain_set=np.stack([pad(s.gain_set, G + 1, None) for s in schedules]),
        gain_value=np.stack([pad(s.gain_value, G + 1, None) for s in schedules]),
        drift_t0=np.stack([pad(s.drift_t0, E, 0.0) for s in schedules]),
        drift_t1=np.stack([pad(s.drift_t1, E, 0.0) for s in schedules]),
        drift_rates=np.stack([pad(s.drift_rates, E, 0.0) for s in schedules]),
        stuck_time=np.stack([s.stuck_time for s in schedules]),
        stuck_value=np.stack([s.stuck_value for s in schedules]),
    )


def effective_gain(t: np.ndarray | float, eta: np.ndarray, sched: FaultSchedule) -> np.ndarray:
    """eta(t): the base gain with the loss/dead events that have taken effect by t. Batch-safe (also per-row schedules)."""
    if not sched.has_gain:
        return eta
    j = (np.asarray(t)[..., None] >= sched.gain_times).sum(-1)  # event times are sorted
    if sched.gain_times.ndim == 1:
        return np.where(sched.gain_set[j], sched.gain_value[j], eta)
    idx = j[..., None, None]
    chosen_set = np.take_along_axis(sched.gain_set, idx, axis=-2)[..., 0, :]
    return np.where(chosen_set, np.take_along_axis(sched.gain_value, idx, axis=-2)[..., 0, :], eta)


def drift_factors(t: np.ndarray | float, sched: FaultSchedule) -> np.ndarray:
    """Relative theta1*(t)/theta1*(0) and theta2*(t)/theta2*(0), shape (..., 2, 6). Batch-safe."""
    tt = np.asarray(t, dtype=np.float64)[..., None]
    elapsed = np.clip(tt - sched.drift_t0, 0.0, sched.drift_t1 - sched.drift_t0)  # (..., E)
    rates = sched.drift_rates  # (..., E, 2, 6)
    factors = np.ones(np.broadcast_shapes(elapsed.shape[:-1] + (1, 1), rates.shape[:-3] + rates.shape[-2:]))
    for e in range(rates.shape[-3]):  # in the kernel's order: 1 + el_0 r_0 + el_1 r_1 + ... (one order on every CPU)
        factors = factors + elapsed[..., e, None, None] * rates[..., e, :, :]
    return factors


def tracking_error(w: np.ndarray) -> np.ndarray:
    """``e = x - x_m`` (deg/s)."""
    return w[..., :N_STATES] - w[..., N_STATES:N_AUG]


def observation_bounds(scenario: Any) -> tuple[np.ndarray, np.ndarray]:
    """The observation Box of a scenario (the envs' space and the kernel's clip): finite bounds: x and x_m within 2 x_max, r within sum |a_k|, d in [-1, 1], e within 4 x_max."""
    xb = 2.0 * scenario.x_max
    high = np.concatenate(
        [np.full(2 * N_STATES, xb), [max(scenario.reference.bound, 1e-6)], np.ones(N_ARRAYS), np.full(N_STATES, 2 * xb)]
    )
    return -high, high
