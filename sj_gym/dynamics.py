"""Exact discretization and the pure, batch-safe step functions used by every env.

The single env calls these with arrays of shape ``(k,)``; the vector env with
``(num_envs, k)``. There is one copy of the physics, here.

Augmented state ``w = (x, x_m)`` (6): plant Eq. 23 and reference model Eq. 13,

    w' = F w + G u + sum_j g_j a_j [t >= t_on_j] sin(omega_j t + phi_j),

with ``F = blockdiag(A*, A_m)``, ``G = (B*; 0)``, unit forcing directions ``g_j`` being
``(0; B k2)`` for the reference components and ``(b_i*; 0)`` for the disturbance of
array i. Over one step ``[t_k, t_k + dt]`` the input u is held and every sinusoid is
``sin(omega t_k + phi) cos(omega s) + cos(omega t_k + phi) sin(omega s)``, so

    w_{k+1} = Phi w_k + Gamma u_k + sum_j a_j gate_j (Mc_j sin(.) + Ms_j cos(.)),

where Phi, Gamma, Mc, Ms come from ONE matrix exponential of an augmented system
carrying (cos omega s, sin omega s) oscillators (Van Loan's construction). This is
exact for the ZOH input; gates switch at step boundaries.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from sj_gym.model import N_ARRAYS, N_STATES, Plant, Reference

N_AUG = 2 * N_STATES  # (x, x_m)
OBS_DIM = N_AUG + 1 + N_ARRAYS + N_STATES  # (x, x_m, r, d, e)


@dataclass(frozen=True, eq=False)
class Discretization:
    """Precomputed exact step map. ``HT`` maps ``concat(w, u, forcing)`` to ``w_next``."""

    HT: np.ndarray  # (N_AUG + N_ARRAYS + 2 S, N_AUG)
    omega: np.ndarray  # (S,) reference components first, then the 6 disturbance frequencies
    phase: np.ndarray  # (S,)
    t_on: np.ndarray  # (S,)
    n_ref: int
    dt: float

    @property
    def n_signals(self) -> int:
        return len(self.omega)


def discretize(
    plant: Plant, A_m: np.ndarray, Bk2: np.ndarray, reference: Reference, omega_d: np.ndarray, dt: float
) -> Discretization:
    """Build the exact step map for the true ``plant``, reference model ``A_m`` and input ``Bk2``."""
    n, m = N_AUG, N_ARRAYS
    n_ref = len(reference.amplitude)
    omega = np.concatenate([reference.omega, omega_d])
    phase = np.concatenate([reference.phase, np.zeros(N_ARRAYS)])
    t_on = np.concatenate([reference.t_on, np.zeros(N_ARRAYS)])
    S = len(omega)
    g = np.zeros((S, n))
    g[:n_ref, N_STATES:] = Bk2
    g[n_ref:, :N_STATES] = plant.B.T  # b_i for array i

    size = n + m + 2 * S
    M = np.zeros((size, size))
    M[:N_STATES, :N_STATES] = plant.A
    M[N_STATES:n, N_STATES:n] = A_m
    M[:N_STATES, n : n + m] = plant.B
    for j in range(S):
        o = n + m + 2 * j
        M[o, o + 1] = -omega[j]  # y1 = cos(omega s): y1' = -omega y2
        M[o + 1, o] = omega[j]  # y2 = sin(omega s): y2' = omega y1
        M[:n, o] = g[j]  # w is driven by y1
    E = scipy.linalg.expm(M * dt)
    Phi = E[:n, :n]
    Gamma = E[:n, n : n + m]
    osc = E[:n, n + m :].reshape(n, S, 2)
    Mc = osc[:, :, 0]  # response to sin(omega t_k + phi) cos(omega s)
    Ms = -osc[:, :, 1]  # y(0) = (0, 1) gives y1 = -sin(omega s)
    H = np.concatenate([Phi, Gamma, Mc, Ms], axis=1)
    HT = np.ascontiguousarray(H.T)
    for a in (HT, omega, phase, t_on):
        a.setflags(write=False)
    return Discretization(HT=HT, omega=omega, phase=phase, t_on=t_on, n_ref=n_ref, dt=float(dt))


def unit_forcing(t: np.ndarray | float, disc: Discretization) -> np.ndarray:
    """Gated unit-amplitude sinusoids ``([t >= t_on] sin(omega t + phi), [t >= t_on] cos(.))``, shape (..., 2S). Batch-safe."""
    tt = np.asarray(t)[..., None]
    ph = tt * disc.omega + disc.phase
    gate = tt >= disc.t_on
    return np.concatenate((gate * np.sin(ph), gate * np.cos(ph)), axis=-1)


def observed_signals(t: np.ndarray | float, disc: Discretization, ref_amp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The observed ``r(t)`` and ``d(t)`` (``d_i = sin(omega_i t)``, Eq. 23), as :func:`exogenous_tables` forms them."""
    gs = unit_forcing(t, disc)[..., : disc.n_signals]
    return (gs[..., : disc.n_ref] * ref_amp).sum(-1), gs[..., disc.n_ref :]


def observation_map(disc: Discretization) -> np.ndarray:
    """Matrix taking ``concat(w, u)`` to the observation's state part ``(x, x_m, 0, ..., 0, e)`` at the step end.

    Rows of the step map for x and x_m, zero columns where r and d go, and x - x_m
    for e, so a single matmul gives state and tracking error together.
    """
    n = N_AUG + N_ARRAYS
    step_T = disc.HT[:n]
    out = np.zeros((n, OBS_DIM))
    out[:, :N_AUG] = step_T
    out[:, OBS_DIM - N_STATES :] = step_T[:, :N_STATES] - step_T[:, N_STATES:N_AUG]
    out.setflags(write=False)
    return out


def disturbance_map(disc: Discretization) -> np.ndarray:
    """Matrix taking ``(k3 * sin(omega t_k), k3 * cos(omega t_k))`` (12) to its part of the step-end observation."""
    n, m, R, S = N_AUG, N_ARRAYS, disc.n_ref, disc.n_signals
    rows = np.concatenate([disc.HT[n + m + R : n + m + S], disc.HT[n + m + S + R :]])  # Mc, Ms rows of the disturbances
    out = np.zeros((2 * N_ARRAYS, OBS_DIM))
    out[:, :N_AUG] = rows
    out[:, OBS_DIM - N_STATES :] = rows[:, :N_STATES] - rows[:, N_STATES:N_AUG]
    out.setflags(write=False)
    return out


def exogenous_tables(k_start: int, k_stop: int, disc: Discretization, ref_amp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The amplitude-independent exogenous parts for steps ``k_start..k_stop-1`` (t_k = k dt).

    Returns ``(T, Ud)``: ``T[k]`` (OBS_DIM) is the reference's drive over the step, the
    observed r(t_{k+1}) and d(t_{k+1}), and the reference's part of e; ``Ud[k]`` (12) are
    the disturbances' unit sinusoids at the step start, to be scaled by k3 (per episode).
    """
    n, m, R, S = N_AUG, N_ARRAYS, disc.n_ref, disc.n_signals
    unit = unit_forcing(np.arange(k_start, k_stop + 1) * disc.dt, disc)
    gs, gc = unit[:, :S], unit[:, S:]
    ref = np.concatenate((gs[:-1, :R] * ref_amp, gc[:-1, :R] * ref_amp), axis=-1)
    drive = ref @ np.concatenate([disc.HT[n + m : n + m + R], disc.HT[n + m + S : n + m + S + R]])
    r_next = (gs[1:, :R] * ref_amp).sum(-1)
    T = np.concatenate((drive, r_next[:, None], gs[1:, R:], drive[:, :N_STATES] - drive[:, N_STATES:N_AUG]), axis=-1)
    Ud = np.concatenate((gs[:-1, R:], gc[:-1, R:]), axis=-1)
    return T, Ud


def exogenous_rows(T: np.ndarray, Ud: np.ndarray, k3: np.ndarray, dist_map: np.ndarray) -> np.ndarray:
    """The input-independent part of the step-end observation for disturbance amplitudes k3. Batch-safe."""
    return T + (Ud * np.concatenate((k3, k3), axis=-1)) @ dist_map


def advance_observe(w: np.ndarray, u: np.ndarray, exo_row: np.ndarray, obs_map: np.ndarray) -> np.ndarray:
    """One exact step under the held deflection u: the step-end observation in float64. Batch-safe.

    Its first 6 entries are the new state ``w = (x, x_m)``, its last 3 the tracking error.
    """
    return np.concatenate((w, u), axis=-1) @ obs_map + exo_row


def initial_observation(w0: np.ndarray, t0: np.ndarray | float, disc: Discretization, ref_amp: np.ndarray) -> np.ndarray:
    """The observation at a reset, in float64 (same layout as :func:`advance_observe`)."""
    r, d = observed_signals(t0, disc, ref_amp)
    return np.concatenate((w0, np.asarray(r)[..., None], d, tracking_error(w0)), axis=-1)


def gain(t: np.ndarray | float, eta: np.ndarray, eta_after: np.ndarray, t_switch: float | np.ndarray) -> np.ndarray:
    """Gain uncertainty eta(t) (Fig. 7), switching at the first step boundary t >= t_switch."""
    return np.where(np.asarray(t)[..., None] >= np.asarray(t_switch)[..., None], eta_after, eta)


def clip_observation(obs: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Clip into the Box (binding only once the state has left the safe envelope)."""
    return np.minimum(np.maximum(obs, low), high)


def tracking_error(w: np.ndarray) -> np.ndarray:
    """``e = x - x_m`` (deg/s)."""
    return w[..., :N_STATES] - w[..., N_STATES:N_AUG]


def diverged(w: np.ndarray, x_max: float) -> np.ndarray:
    """Termination: some |x_i| > x_max, or a non-finite state."""
    x = w[..., :N_STATES]
    return ~(np.abs(x) <= x_max).all(-1)
