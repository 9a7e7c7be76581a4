"""The compiled step: one numba kernel that every env steps through (single, batched, every realism option).

One call advances a batch of rows (the single env is a batch of one) by one exact step
of :mod:`sj_gym.dynamics`' step map: the action map, the jets (Eq. 4) with the fault
schedule, the exogenous signals, plant and reference model (and the lagged surfaces),
sensor noise, reward, termination and the clipped float32 observation. The rows are
independent and each row's arithmetic is the same whatever the batch, so a sub-env of
the batched env and a single env fed the same actions give bit-identical results.

Packed inputs keep the call cheap (a numba call costs about 65 ns per argument): the
layouts are written out beside :func:`pack_faults`, :func:`pack_constants` and
:class:`Simulator`.

Sensor noise is drawn in the kernel from a counter-based generator, SplitMix64 (Steele,
Lea & Flood, OOPSLA 2014): the n-th 64-bit output of the stream with key K is
``mix(K + (n + 1) * gamma)``, so the noise of row i at step k depends on (K_i, k) only,
not on how many rows are stepped or in which order. K is drawn from the episode's
``np_random`` at reset. Gaussian pairs by Box-Muller.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from sj_gym import dynamics
from sj_gym.model import N_ARRAYS, N_STATES

OBS_DIM, N_AUG = dynamics.OBS_DIM, dynamics.N_AUG
E_COL = OBS_DIM - N_STATES  # first column of e in the step-end vector
TABLE_STEPS = 1 << 16  # at most this many precomputed exogenous rows (about 15 MB); beyond, computed per step
PARALLEL_MIN_ROWS = 4096  # from this batch size on the rows are spread over the cores (numba prange)
CHUNK = 256  # rows per block (one scratch allocation each)

# consts layout (float64): dt, x_max, sqrt(v_min v_max), log(v_max / v_min) / 2, sigma (3), obs low (16), obs high (16)
C_DT, C_XMAX, C_VMID, C_HLR, C_SIGMA, C_LOW, C_HIGH = 0, 1, 2, 3, 4, 7, 7 + OBS_DIM
# dims layout (int64): n_state, out_dim, disturbed, noisy, table per row (1: table row i is row i's, 0: row k)
D_NSTATE, D_OUT, D_DISTURBED, D_NOISY, D_PER_ROW = range(5)

_GAMMA = np.uint64(0x9E3779B97F4A7C15)
_M1, _M2 = np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11)


@numba.njit(cache=True, inline="always", error_model="numpy")
def _uniform(key: np.uint64, n: int) -> float:
    """The n-th output of SplitMix64 with key ``key``, as a uniform in (0, 1)."""
    z = key + np.uint64(n + 1) * _GAMMA
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    z = z ^ (z >> _S31)
    return (float(z >> _S11) + 0.5) * (1.0 / 9007199254740992.0)


@numba.njit(cache=True, inline="always", error_model="numpy")
def _gyro_noise(key: np.uint64, k: int, sigma: np.ndarray, s0: int, out: np.ndarray, i: int, o0: int) -> None:
    """Three N(0, sigma[s0 + j]^2) samples for the observation at step index k (Box-Muller on outputs 4k..4k+3),
    written to out[i, o0 + j]."""
    r0 = math.sqrt(-2.0 * math.log(_uniform(key, 4 * k)))
    a0 = 2.0 * math.pi * _uniform(key, 4 * k + 1)
    r1 = math.sqrt(-2.0 * math.log(_uniform(key, 4 * k + 2)))
    a1 = 2.0 * math.pi * _uniform(key, 4 * k + 3)
    out[i, o0] = sigma[s0] * r0 * math.cos(a0)
    out[i, o0 + 1] = sigma[s0 + 1] * r0 * math.sin(a0)
    out[i, o0 + 2] = sigma[s0 + 2] * r1 * math.cos(a1)


@numba.njit(cache=True, error_model="numpy")
def gyro_noise(key: int, k: int, sigma: np.ndarray) -> np.ndarray:
    """The rate-gyro noise (deg/s, (3,)) of the observation at step index ``k`` of the stream ``key``."""
    out = np.empty((1, N_STATES))
    _gyro_noise(np.uint64(key), k, sigma, 0, out, 0, 0)
    return out[0]


@numba.njit(cache=True, inline="always", error_model="numpy")
def _row(
    i,
    state,
    ik,
    rowp,
    faults,
    maps,
    table,
    consts,
    a,
    obs32,
    res,
    flags,
    work,
    j,
    n_state,
    out_dim,
    dt,
    x_max,
    v_mid,
    hlr,
    disturbed,
    noisy,
    per_row,
):  # noqa: ANN001, ANN202, E501
    """One row's step: writes state, ik (k += 1), obs32, res and flags of row i (scratch: work[j]). The scalars are read
    once per call."""
    k = ik[i, 0]
    t = k * dt
    # ---- the action map and the jets (Eq. 4) with the fault schedule
    G, E = int(faults[i, 0]), int(faults[i, 1])
    o_gt = 2
    o_gs = o_gt + G
    o_gv = o_gs + (G + 1) * N_ARRAYS
    o_t0 = o_gv + (G + 1) * N_ARRAYS
    o_t1 = o_t0 + E
    o_rate = o_t1 + E
    o_st = o_rate + E * 2 * N_ARRAYS
    o_sv = o_st + N_ARRAYS
    j_gain = 0
    for g in range(G):
        if t >= faults[i, o_gt + g]:
            j_gain += 1
    clipped = False
    U, V = 1 + N_STATES, 1 + N_STATES + N_ARRAYS  # columns of u and v in res
    for m in range(N_ARRAYS):
        am = a[i, m]
        if am < -1.0:
            am, clipped = -1.0, True
        elif am > 1.0:
            am, clipped = 1.0, True
        v = v_mid * math.exp(am * hlr)
        th1, th2, eta = rowp[i, m], rowp[i, N_ARRAYS + m], rowp[i, 2 * N_ARRAYS + m]
        if E > 0:
            f1, f2 = 1.0, 1.0
            for e in range(E):
                el = min(max(t - faults[i, o_t0 + e], 0.0), faults[i, o_t1 + e] - faults[i, o_t0 + e])
                f1 += el * faults[i, o_rate + e * 2 * N_ARRAYS + m]
                f2 += el * faults[i, o_rate + e * 2 * N_ARRAYS + N_ARRAYS + m]
            th1, th2 = th1 * f1, th2 * f2
        if faults[i, o_gs + j_gain * N_ARRAYS + m] != 0.0:
            eta = faults[i, o_gv + j_gain * N_ARRAYS + m]
        u = eta * (th2 - th1 / v)
        if t >= faults[i, o_st + m]:  # stuck: the deflection freezes at its value, or (NaN) where it is
            sv = faults[i, o_sv + m]
            if n_state > N_AUG:  # with lag the surface itself freezes: set to the value, and u = delta holds delta' = 0
                if not math.isnan(sv):
                    state[i, N_AUG + m] = sv
                u = state[i, N_AUG + m]
            else:  # without lag the surface is u: at its value, or the previous step's
                u = state[i, n_state + m] if math.isnan(sv) else sv
        res[i, U + m] = u
        res[i, V + m] = v
    # ---- the exact step: out = exogenous row (reference, then disturbances) + (w, u) @ maps[:n_state + 6]
    tr = k
    if per_row:
        tr = np.int64(i)
    for c in range(out_dim):
        work[j, c] = table[tr, c]
    if disturbed:
        for q in range(2 * N_ARRAYS):
            s = table[tr, out_dim + q] * rowp[i, 3 * N_ARRAYS + q % N_ARRAYS]
            if s != 0.0:
                for c in range(out_dim):
                    work[j, c] += s * maps[n_state + N_ARRAYS + q, c]
    for r in range(n_state + N_ARRAYS):  # the r and d columns of maps are zero: they come from the table only
        s = state[i, r] if r < n_state else res[i, U + r - n_state]
        for c in range(N_AUG):
            work[j, c] += s * maps[r, c]
        for c in range(E_COL, out_dim):
            work[j, c] += s * maps[r, c]
    # ---- state, reward (true e), termination (true x), measured and clipped observation
    for r in range(N_AUG):
        state[i, r] = work[j, r]
    for r in range(N_AUG, n_state):
        state[i, r] = work[j, OBS_DIM + r - N_AUG]
    for m in range(N_ARRAYS):
        state[i, n_state + m] = res[i, U + m]
    e0, e1, e2 = work[j, E_COL], work[j, E_COL + 1], work[j, E_COL + 2]
    res[i, 0] = -dt * (e0 * e0 + e1 * e1 + e2 * e2)
    res[i, 1], res[i, 2], res[i, 3] = e0, e1, e2
    for r in range(N_AUG, n_state):
        res[i, 1 + N_STATES + 2 * N_ARRAYS + r - N_AUG] = work[j, OBS_DIM + r - N_AUG]
    flags[i, 0] = not (abs(work[j, 0]) <= x_max and abs(work[j, 1]) <= x_max and abs(work[j, 2]) <= x_max)
    flags[i, 1] = clipped
    if noisy:
        _gyro_noise(np.uint64(ik[i, 1]), k + 1, consts, C_SIGMA, work, j, out_dim)
        for r in range(N_STATES):
            work[j, r] += work[j, out_dim + r]
            work[j, E_COL + r] += work[j, out_dim + r]
    for c in range(OBS_DIM):
        obs32[i, c] = np.float32(min(max(work[j, c], consts[C_LOW + c]), consts[C_HIGH + c]))
    ik[i, 0] = k + 1


@numba.njit(cache=True, error_model="numpy")
def _bad_action(a: np.ndarray) -> int:
    """The first row with a non-finite action, or -1."""
    for i in range(a.shape[0]):
        for m in range(a.shape[1]):
            if not math.isfinite(a[i, m]):
                return i
    return -1


@numba.njit(cache=True, inline="always", error_model="numpy")
def _rows(lo, hi, state, ik, rowp, faults, maps, table, consts, dims, a, active, obs32, res, flags):  # noqa: ANN001, ANN202
    """Rows lo..hi-1, with one scratch block (hot in cache); rows not active get zeros (their outputs are not read)."""
    n_state, out_dim, disturbed, noisy, per_row = dims[D_NSTATE], dims[D_OUT], dims[D_DISTURBED], dims[D_NOISY], dims[D_PER_ROW]
    dt, x_max, v_mid, hlr = consts[C_DT], consts[C_XMAX], consts[C_VMID], consts[C_HLR]
    work = np.empty((hi - lo, out_dim + N_STATES))
    for i in range(lo, hi):
        if active[i]:
            _row(
                i, state, ik, rowp, faults, maps, table, consts, a, obs32, res, flags, work, i - lo,
                n_state, out_dim, dt, x_max, v_mid, hlr, disturbed, noisy, per_row,
            )  # fmt: skip
        else:
            res[i, :] = 0.0
            flags[i, :] = False
            obs32[i, :] = 0.0


@numba.njit(cache=True, error_model="numpy")
def step_rows(state, ik, rowp, faults, maps, table, consts, dims, a, active, obs32, res, flags):  # noqa: ANN001, ANN201
    """Step every active row (see :class:`Simulator` for the layouts). Returns -1, or the first row whose action is not finite
    (then nothing was changed)."""
    bad = _bad_action(a)
    if bad >= 0:
        return bad
    n = state.shape[0]
    for c in range((n + CHUNK - 1) // CHUNK):
        _rows(
            c * CHUNK, min(n, (c + 1) * CHUNK), state, ik, rowp, faults, maps, table, consts, dims, a, active, obs32, res, flags
        )
    return -1


@numba.njit(cache=True, parallel=True, error_model="numpy")
def step_rows_parallel(state, ik, rowp, faults, maps, table, consts, dims, a, active, obs32, res, flags):  # noqa: ANN001, ANN201
    """:func:`step_rows` with blocks of rows spread over the cores (same per-row arithmetic, so the same bits)."""
    bad = _bad_action(a)
    if bad >= 0:
        return bad
    n = state.shape[0]
    for c in numba.prange((n + CHUNK - 1) // CHUNK):
        _rows(
            c * CHUNK, min(n, (c + 1) * CHUNK), state, ik, rowp, faults, maps, table, consts, dims, a, active, obs32, res, flags
        )
    return -1


def pack_faults(sched: dynamics.FaultSchedule) -> np.ndarray:
    """A fault schedule as one float64 row: G, E, gain times (G), gain set (G+1, 6) as 0/1, gain values (G+1, 6),
    drift starts (E), ends (E), rates (E, 2, 6), stuck times (6), stuck values (6)."""
    if sched.gain_times.ndim != 1:
        raise ValueError("pack_faults: expected one schedule (not stacked)")
    G, E = len(sched.gain_times), len(sched.drift_t0)
    parts = [
        [G, E],
        sched.gain_times,
        sched.gain_set.astype(np.float64).ravel(),
        sched.gain_value.ravel(),
        sched.drift_t0,
        sched.drift_t1,
        sched.drift_rates.ravel(),
        sched.stuck_time,
        sched.stuck_value,
    ]
    return np.concatenate([np.asarray(p, dtype=np.float64).ravel() for p in parts])


def pack_constants(dt: float, x_max: float, v_mid: float, half_log_ratio: float, sigma: np.ndarray, low, high) -> np.ndarray:  # noqa: ANN001
    return np.concatenate([[dt, x_max, v_mid, half_log_ratio], sigma, low, high]).astype(np.float64)


class Simulator:
    """The state of N rows (episodes) over one step map, stepped by the compiled kernel.

    Arrays (row i is one episode): ``state`` (N, n_state + 6): w = (x, x_m[, delta]), then
    the previous step's deflections u (a stuck array's memory); ``ik`` (N, 2) int64: the
    step index k (t = k dt) and the noise key; ``rowp`` (N, 24): theta1*, theta2*, eta, k3*;
    ``faults`` (N, F): :func:`pack_faults` rows. Outputs of a step: ``obs`` (N, 16) float32,
    ``res`` (N, 16 + hidden): reward, e (3), u (6), v (6), the lagged deflections;
    ``flags`` (N, 2): terminated, action clipped.
    """

    def __init__(self, sc, num_rows: int, table_steps: int | None = None) -> None:  # noqa: ANN001
        self.scenario = sc
        disc = self.disc = dynamics.discretize_scenario(sc)
        n = self.num_rows = num_rows
        self._ref_amp = sc.reference.amplitude
        self.maps = np.ascontiguousarray(np.concatenate([dynamics.observation_map(disc), dynamics.disturbance_map(disc)]))
        steps = min(sc.max_episode_steps + round(sc.duration / sc.dt) + 2, TABLE_STEPS) if table_steps is None else table_steps
        self.table = self._exogenous(np.arange(steps))
        self.low, self.high = dynamics.observation_bounds(sc)
        noisy = bool(np.any(sc.sensor_noise > 0))
        self.sigma = np.asarray(sc.sensor_noise, dtype=np.float64)
        am = sc.prior.action_map
        self.consts = pack_constants(sc.dt, sc.x_max, am._mid, am._half_log_ratio, self.sigma, self.low, self.high)
        self.dims = np.array([disc.n_state, disc.out_dim, 0, int(noisy), 0], dtype=np.int64)
        self.noisy = noisy
        self._scenario_faults = pack_faults(dynamics.fault_schedule(sc.truth, sc.duration))
        self.faults = self._scenario_faults[None, :].repeat(n, axis=0)
        self.state = np.zeros((n, disc.n_state + N_ARRAYS))
        self.ik = np.zeros((n, 2), dtype=np.int64)
        self.rowp = np.zeros((n, 4 * N_ARRAYS))
        self._all = np.ones(n, dtype=bool)
        self._res_width = 1 + N_STATES + 2 * N_ARRAYS + disc.n_hidden
        self.obs, self.res, self.flags = self._outputs()  # (each step writes fresh ones)
        self._kernel = step_rows_parallel if n >= PARALLEL_MIN_ROWS else step_rows
        self._k_bound = 0  # an upper bound on every row's k, kept without reductions

    def _outputs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = self.num_rows
        return np.empty((n, OBS_DIM), np.float32), np.empty((n, self._res_width)), np.empty((n, 2), bool)

    def _exogenous(self, k: np.ndarray) -> np.ndarray:
        """Rows ``T | Ud`` of the exogenous table for step indices ``k``."""
        T, Ud = dynamics.exogenous_at(k, self.disc, self._ref_amp)
        return np.ascontiguousarray(np.concatenate([T, Ud], axis=-1))

    def set_rows(self, rows: np.ndarray, truths, w0: np.ndarray, k0: int | np.ndarray, keys: np.ndarray | None = None) -> None:  # noqa: ANN001
        """Start episodes in ``rows``: each truth's jets, k3* and fault schedule (``truths``: one Truth for every row,
        or one per row), w = (x0, x_m0, zero lag states) (``w0``: (6,) or one per row), t = k0 dt."""
        per_row = not hasattr(truths, "theta1")
        truths = list(truths) if per_row else [truths]
        self.rowp[rows] = np.stack([np.concatenate([t.theta1, t.theta2, t.eta, t.k3]) for t in truths])
        packed = [self._packed_faults(t) for t in truths]
        width = max(len(p) for p in packed)
        if width > self.faults.shape[1]:  # a longer schedule than any so far: widen (each row reads its own length)
            self.faults = np.concatenate([self.faults, np.zeros((self.num_rows, width - self.faults.shape[1]))], axis=1)
        if per_row:
            for i, p in zip(rows, packed, strict=True):
                self.faults[i, : len(p)] = p
        else:
            self.faults[rows, : len(packed[0])] = packed[0]
        self.state[rows] = 0.0
        self.state[rows, :N_AUG] = w0
        self.ik[rows, 0] = k0
        self.ik[rows, 1] = 0 if keys is None else keys
        self.dims[D_DISTURBED] = int(np.any(self.rowp[:, 3 * N_ARRAYS :] != 0))  # (once per call, not per row)
        self._k_bound = int(self.ik[:, 0].max())

    def _packed_faults(self, truth) -> np.ndarray:  # noqa: ANN001
        """:func:`pack_faults` of ``truth``'s schedule; the scenario's (computed once) when it has the same events."""
        sc = self.scenario.truth
        same = truth.faults == sc.faults and truth.eta_switch_time == sc.eta_switch_time
        if same and (truth.eta_after is None) == (sc.eta_after is None):
            same = truth.eta_after is None or np.array_equal(truth.eta_after, sc.eta_after)
        return self._scenario_faults if same else pack_faults(dynamics.fault_schedule(truth, self.scenario.duration))

    def observe(self, rows: np.ndarray) -> np.ndarray:
        """The float32 observations of ``rows`` at their current step (the reset observation), measured and clipped."""
        k = self.ik[rows, 0]
        obs = dynamics.initial_observation(self.state[rows, : self.disc.n_state], k * self.scenario.dt, self.disc, self._ref_amp)
        if self.noisy:
            for j, i in enumerate(rows):
                noise = gyro_noise(int(self.ik[i, 1]), int(self.ik[i, 0]), self.sigma)
                obs[j, :N_STATES] += noise
                obs[j, E_COL:OBS_DIM] += noise
        return np.minimum(np.maximum(obs, self.low), self.high).astype(np.float32)

    def step(self, a: np.ndarray, active: np.ndarray | None = None) -> int:
        """Step the rows in ``active`` (all by default) under actions ``a`` ((N, 6), float32 or float64, C order).

        Returns -1, or the first row whose action is not finite (then nothing changed)."""
        table = self.table
        if self._k_bound >= len(table):  # beyond the table: this step's rows computed per row
            self.dims[D_PER_ROW] = 1
            table = self._exogenous(self.ik[:, 0])
        self.obs, self.res, self.flags = self._outputs()  # fresh outputs: handed out as they are, without copies
        bad = self._kernel(
            self.state, self.ik, self.rowp, self.faults, self.maps, table, self.consts, self.dims,
            a, self._all if active is None else active, self.obs, self.res, self.flags,
        )  # fmt: skip
        self.dims[D_PER_ROW] = 0
        if bad < 0:
            self._k_bound += 1
        return bad
