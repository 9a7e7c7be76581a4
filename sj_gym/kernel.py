"""The compiled step: one numba kernel that every env steps through (single, batched, every realism option).

One call advances a batch of rows (the single env is a batch of one) by one exact step
of :mod:`sj_gym.dynamics`' step map: the action map, the jets (Eq. 4) with the fault
schedule, the exogenous signals, plant and reference model (and the lagged surfaces),
sensor noise, reward, termination and the clipped float32 observation. The rows are
independent and each row's arithmetic is the same whatever the batch, so a sub-env of
the batched env and a single env fed the same actions give bit-identical results.

The arrays are laid out quantity-major (structure of arrays: a quantity's values for every
row are contiguous), so each operation is a loop over rows that the compiler vectorizes
with the rows in the SIMD lanes (each block's rows are taken as views indexed from 0, so no negative-index
wraparound check keeps a loop scalar, in the parallel kernel too); the fields are named for the paper's quantities
(``THETA1``, ``THETA2``, ``ETA``, ``K3``, ``w``, :func:`fault_fields`). Few, packed arguments keep the
call cheap (a numba call costs about 65 ns per argument). The per-row arithmetic is the same
sequence of IEEE operations in a vector lane as in a scalar remainder (no fast-math
reassociation or contraction; exp, log, sin and cos are libm's, a call per value), so a row's bits do not
depend on the batch. (Vectorized exp/log/sincos written as fixed IEEE sequences, within 1 ulp of libm, were measured:
about 6 ns per row of the serial kernel's 60; they move a committed policy's paper ISE by about 4e-5 relative, so the
committed results' bits were kept.)

Sensor noise is drawn in the kernel from a counter-based generator, SplitMix64 (Steele,
Lea & Flood, OOPSLA 2014): the n-th 64-bit output of the stream with key K is
``mix(K + (n + 1) * gamma)``, so the noise of row i at step k depends on (K_i, k) only,
not on how many rows are stepped or in which order. K is drawn from the episode's
``np_random`` at reset. Gaussian pairs by Box-Muller.
"""

from __future__ import annotations

import math
import types

import numba
import numpy as np

from sj_gym import dynamics
from sj_gym.model import N_ARRAYS, N_STATES

OBS_DIM, N_AUG = dynamics.OBS_DIM, dynamics.N_AUG
# the step-end vector (the step map's output, one column per row): the observation (x, x_m, r, d, e), then the
# lagged surfaces delta (with lag); r and d are the exogenous columns, whose step-map rows are zero
E_COL = OBS_DIM - N_STATES  # first column of e
EXO = slice(N_AUG, E_COL)  # r and d
DELTA_COL = OBS_DIM  # first lagged surface
TABLE_STEPS = 1 << 16  # at most this many precomputed exogenous rows (about 15 MB); beyond, computed per step
PARALLEL_MIN_ROWS = 512  # from this batch size on the rows are spread over the cores (numba prange)
CHUNK = 256  # rows per block (one scratch allocation each)

# consts layout (float64): dt, x_max, sqrt(v_min v_max), log(v_max / v_min) / 2, sigma (3), obs low (16), obs high (16)
C_DT, C_XMAX, C_VMID, C_HLR, C_SIGMA, C_LOW, C_HIGH = 0, 1, 2, 3, 4, 7, 7 + OBS_DIM
# the compiled functions take their arrays grouped in plain tuples, unpacked by name at each function's top (a
# NamedTuple argument costs a call about 1 us to type, a plain tuple about 90 ns; measured on this machine):
#   rows (w, ik, jets, faults): each row's state (the Simulator's layouts)
#   model (maps, table, consts, layout): the step map, the exogenous table and the constants of a Simulator
#   out (obs32, res, flags): a step's outputs
# layout (int64, fixed between re-pads): n_state, out_dim, noisy, the faults array's gain switches G and drifts E,
L_NSTATE, L_OUT, L_NOISY, L_GAINS, L_DRIFTS = range(5)
L_FAULTS = 5  # then the faults array's field offsets for its G and E (fault_offsets: one more than its fields)
# passes (int64, set per step): which rows need the disturbance and the stuck-array passes (any row's truth), and
# whether the exogenous table is per row (1: table row i is row i's, 0: row k)
P_DISTURBED, P_STUCK, P_PER_ROW = range(3)
# the step's outputs, quantity-major res (rows of res; the envs' info keys): reward, e, u, v, the lagged surfaces
RES_REWARD = 0
RES_E = slice(1, 1 + N_STATES)
RES_U = slice(RES_E.stop, RES_E.stop + N_ARRAYS)
RES_V = slice(RES_U.stop, RES_U.stop + N_ARRAYS)
RES_DEFLECTION = slice(RES_V.stop, None)
FLAG_TERMINATED, FLAG_CLIPPED = 0, 1  # rows of flags


def step_info(res: np.ndarray, flags: np.ndarray, t: float | np.ndarray) -> dict:
    """The step's info, the one builder of both envs: views of the kernel's outputs ``res`` and ``flags`` (a batch's
    (width, N) and (2, N), handed out as (N, ...) rows; or one row's (width,) and (2,)) and the time ``t``."""
    clipped = flags[FLAG_CLIPPED]
    info = {"e": res[RES_E].T, "u": res[RES_U].T, "v": res[RES_V].T, "t": t}
    info["action_clipped"] = clipped if clipped.ndim else bool(clipped)
    if res.shape[0] > RES_DEFLECTION.start:  # the lagged surfaces (actuator_lag): their deflections
        info["deflection"] = res[RES_DEFLECTION].T
    return info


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
def _gyro_noise_rows(keys, ks, sigma, s0, out, scratch) -> None:  # noqa: ANN001
    """Three N(0, sigma[s0 + j]^2) samples per row for the observation at step index ks[b] of stream keys[b] (Box-Muller
    on outputs 4k..4k+3), into out[0..2, b] (``scratch``: (4, B) float64). The generator's integer arithmetic is a
    loop over rows that vectorizes; log, sin and cos are libm's, a call per value."""
    n = keys.shape[0]
    u0, u1, u2, u3 = scratch[0, :n], scratch[1, :n], scratch[2, :n], scratch[3, :n]
    for b in range(n):
        key, k = np.uint64(keys[b]), 4 * ks[b]
        u0[b] = _uniform(key, k)
        u1[b] = _uniform(key, k + 1)
        u2[b] = _uniform(key, k + 2)
        u3[b] = _uniform(key, k + 3)
    for b in range(n):
        r0 = math.sqrt(-2.0 * math.log(u0[b]))
        a0 = 2.0 * math.pi * u1[b]
        r1 = math.sqrt(-2.0 * math.log(u2[b]))
        a1 = 2.0 * math.pi * u3[b]
        out[0, b] = sigma[s0] * r0 * math.cos(a0)
        out[1, b] = sigma[s0 + 1] * r0 * math.sin(a0)
        out[2, b] = sigma[s0 + 2] * r1 * math.cos(a1)


@numba.njit(cache=True, error_model="numpy")
def gyro_noise(key: int, k: int, sigma: np.ndarray) -> np.ndarray:
    """The rate-gyro noise (deg/s, (3,)) of the observation at step index ``k`` of the stream ``key``."""
    out = np.empty((N_STATES, 1))
    _gyro_noise_rows(np.array([key], np.int64), np.array([k], np.int64), sigma, 0, out, np.empty((4, 1)))
    return out[:, 0]


# ---- the structure-of-arrays layout: quantity-major arrays (quantity, row), so each operation is a loop over rows
# that the compiler vectorizes across them (SIMD lanes are rows). The named fields:
#   jets (4 * 6, N): THETA1, THETA2, ETA, K3 (Table 2-3's theta1*, theta2*, eta, k3* of each array)
#   w (n_state + 6, N): the step map's state w = (x, x_m[, delta]) (Sec. VII; delta: the lagged surfaces), then
#       U_PREV, the previous step's deflections u (a stuck array's memory)
#   faults (F, N): the fault schedule of :mod:`sj_gym.dynamics` padded to the batch's most events (G gain switches,
#       E drifts), its fields found by :func:`fault_fields`
THETA1, THETA2, ETA, K3 = (slice(j * N_ARRAYS, (j + 1) * N_ARRAYS) for j in range(4))


# the faults array, one table: each field's name, what it is indexed by (G gain switches, "G+1": before the first
# switch and after each, E drifts, "1": once) and its values per index (6: one per array); its rows in this order
FAULT_LAYOUT = (
    ("gain_time", "G", 1),  # when switch g happens (+inf where a row has fewer)
    ("gain_set", "G+1", N_ARRAYS),  # eta overridden (1.0) after the switch ...
    ("gain_value", "G+1", N_ARRAYS),  # ... and by what
    ("drift_t0", "E", 1),  # drift e runs from t0 ...
    ("drift_t1", "E", 1),  # ... to t1
    ("drift_rate1", "E", N_ARRAYS),  # theta1* rate (0 where a row has fewer)
    ("drift_rate2", "E", N_ARRAYS),  # theta2* rate
    ("stuck_time", "1", N_ARRAYS),  # +inf: never
    ("stuck_value", "1", N_ARRAYS),  # NaN: where it is
)
FAULT_NAMES = tuple(name for name, _, _ in FAULT_LAYOUT)
_STUCK_TIME = FAULT_NAMES.index("stuck_time")
_INDEXED_BY = {"G": 0, "G+1": 1, "E": 2, "1": 3}
_FIELD_INDEX = np.array([_INDEXED_BY[by] for _, by, _ in FAULT_LAYOUT], np.int64)
_FIELD_WIDTH = np.array([width for _, _, width in FAULT_LAYOUT], np.int64)


def fault_offsets(G: int, E: int) -> np.ndarray:
    """Each field's first row in the faults array for G gain switches and E drifts, and the total (the last): the
    table read once (the Simulator keeps them in ``layout[L_FAULTS:]``, so the kernel allocates nothing for them)."""
    counts = {"G": G, "G+1": G + 1, "E": E, "1": 1}
    return np.cumsum([0, *(counts[by] * width for _, by, width in FAULT_LAYOUT)]).astype(np.int64)


def fault_rows(G: int, E: int) -> int:
    """Rows of the faults array for at most G gain switches and E drifts (:data:`FAULT_LAYOUT`)."""
    return int(fault_offsets(G, E)[-1])


def field_count(name: str, G: int, E: int) -> int:
    """How many gain switches, drifts, or (once) entries field ``name`` holds."""
    by = dict((n, b) for n, b, _ in FAULT_LAYOUT)[name]
    return {"G": G, "G+1": G + 1, "E": E, "1": 1}[by]


@numba.njit(cache=True, inline="always", error_model="numpy")
def fault_fields(faults, o, G, E):  # noqa: ANN001, ANN201
    """Views of the faults array, by the names of :data:`FAULT_LAYOUT` and in its order (``o``: its
    :func:`fault_offsets` for G and E): gain_time (G, N), gain_set and gain_value (G + 1, 6, N), drift_t0 and
    drift_t1 (E, N), drift_rate1 and drift_rate2 (E, 6, N), stuck_time and stuck_value (6, N)."""
    n = faults.shape[1]
    gain_time = faults[o[0] : o[1]]
    gain_set = faults[o[1] : o[2]].reshape((G + 1, N_ARRAYS, n))
    gain_value = faults[o[2] : o[3]].reshape((G + 1, N_ARRAYS, n))
    drift_t0, drift_t1 = faults[o[3] : o[4]], faults[o[4] : o[5]]
    drift_rate1 = faults[o[5] : o[6]].reshape((E, N_ARRAYS, n))
    drift_rate2 = faults[o[6] : o[7]].reshape((E, N_ARRAYS, n))
    stuck_time, stuck_value = faults[o[7] : o[8]], faults[o[8] : o[9]]
    return gain_time, gain_set, gain_value, drift_t0, drift_t1, drift_rate1, drift_rate2, stuck_time, stuck_value


@numba.njit(cache=True, inline="always", error_model="numpy")
def _jets(lo, hi, rows, model, passes, a, active, jet_out):  # noqa: ANN001, ANN202
    """Rows lo..hi-1: the action map v = sqrt(v_min v_max) exp(a log(v_max / v_min) / 2), and the jets' deflections
    u_i = eta_i (theta2_i - theta1_i / v_i) (Eqs. 2-4) under the fault schedule, into ``jet_out``'s v and u."""
    w, _, jets, faults = rows
    _, _, consts, layout = model
    t, clipped, f, v, u = jet_out  # ((B,), (B,), (3, B): the drift factors and eta under the schedule, (6, B), (6, B))
    n_state, G, E, stuck = layout[L_NSTATE], layout[L_GAINS], layout[L_DRIFTS], passes[P_STUCK]
    v_mid, hlr = consts[C_VMID], consts[C_HLR]
    theta1, theta2, eta = jets[THETA1], jets[THETA2], jets[ETA]
    gain_time, gain_set, gain_value, drift_t0, drift_t1, drift_rate1, drift_rate2, stuck_time, stuck_value = fault_fields(
        faults, layout[L_FAULTS:], G, E
    )
    B = hi - lo
    ab = a[lo:hi]
    for b in range(B):
        clipped[b] = 0.0
    for m in range(N_ARRAYS):
        vm = v[m]
        for b in range(B):
            am = float(ab[b, m])
            clipped[b] = max(clipped[b], 1.0 if (am < -1.0 or am > 1.0) else 0.0)
            vm[b] = min(max(am, -1.0), 1.0) * hlr
        for b in range(B):  # libm's exp, a call per row: the bits of every committed result (see the module notes)
            vm[b] = v_mid * math.exp(vm[b])
    for m in range(N_ARRAYS):
        th1, th2, eta_m, vm, um = theta1[m, lo:hi], theta2[m, lo:hi], eta[m, lo:hi], v[m], u[m]
        if E == 0 and G == 0:  # no drift, no gain switch: the common case
            for b in range(B):
                um[b] = eta_m[b] * (th2[b] - th1[b] / vm[b])
            continue
        f1, f2, eta_f = f[0], f[1], f[2]
        for b in range(B):
            f1[b], f2[b], eta_f[b] = 1.0, 1.0, eta_m[b]
        for e in range(E):  # drifts (a row with fewer has rates 0: factors of exactly 1)
            t0, t1, r1, r2 = drift_t0[e, lo:hi], drift_t1[e, lo:hi], drift_rate1[e, m, lo:hi], drift_rate2[e, m, lo:hi]
            for b in range(B):
                el = min(max(t[b] - t0[b], 0.0), t1[b] - t0[b])
                f1[b] += el * r1[b]
                f2[b] += el * r2[b]
        for g in range(G):  # the last switch passed sets eta (once set, an array stays set: gain_set is monotone)
            gt, gs, gv = gain_time[g, lo:hi], gain_set[g + 1, m, lo:hi], gain_value[g + 1, m, lo:hi]
            for b in range(B):
                eta_f[b] = gv[b] if (t[b] >= gt[b] and gs[b] != 0.0) else eta_f[b]
        for b in range(B):
            um[b] = eta_f[b] * (th2[b] * f2[b] - th1[b] * f1[b] / vm[b])
    for m in range(N_ARRAYS if stuck else 0):  # stuck arrays: the deflection freezes at its value, or (NaN) where it is
        st, sv, um, act = stuck_time[m, lo:hi], stuck_value[m, lo:hi], u[m], active[lo:hi]
        if n_state > N_AUG:  # with lag the surface itself freezes: set it, and u = delta holds delta' = 0
            surface = w[N_AUG + m, lo:hi]
            for b in range(B):
                if t[b] >= st[b]:
                    if not math.isnan(sv[b]) and act[b]:
                        surface[b] = sv[b]
                    um[b] = surface[b] if act[b] else sv[b]
        else:  # without lag the surface is u: at its value, or the previous step's
            u_prev = w[n_state + m, lo:hi]
            for b in range(B):
                um[b] = (u_prev[b] if math.isnan(sv[b]) else sv[b]) if t[b] >= st[b] else um[b]


@numba.njit(cache=True, inline="always", error_model="numpy")
def _exogenous_rows(lo, hi, jets, model, passes, tr, s, end) -> None:  # noqa: ANN001
    """The step-end vector's start: each row's exogenous table row ``tr[b]`` (reference, then disturbances), and
    b_i k3_i* sin(omega_i t) (and cos) through the disturbance rows of maps, scaled by each row's k3* (``s``: (B,)
    scratch)."""
    maps, table, _, layout = model
    n_state, out_dim = layout[L_NSTATE], layout[L_OUT]
    B = hi - lo
    same_k = True  # rows in step (a suite's episodes): one table row for the block
    for b in range(1, B):
        if tr[b] != tr[0]:
            same_k = False
    if same_k:
        for c in range(out_dim):
            row_c = table[tr[0], c]
            for b in range(B):
                end[c, b] = row_c
    else:  # rows out of step: a row's table entries are contiguous, so each row's are read in one pass
        for b in range(B):
            row = table[tr[b]]
            for c in range(out_dim):
                end[c, b] = row[c]
    if not passes[P_DISTURBED]:
        return
    k3 = jets[K3]
    table_d0, maps_d0 = out_dim, n_state + N_ARRAYS  # the table's disturbance columns; maps' disturbance rows
    dist = np.empty((2 * N_ARRAYS, B))
    for b in range(B):
        row = table[tr[b]]
        for q in range(2 * N_ARRAYS):
            dist[q, b] = row[table_d0 + q]
    for q in range(2 * N_ARRAYS):
        k3q, dq = k3[q % N_ARRAYS, lo:hi], dist[q]
        for b in range(B):
            s[b] = dq[b] * k3q[b]
        for c in range(out_dim):
            mqc, oc = maps[maps_d0 + q, c], end[c]
            for b in range(B):
                if s[b] != 0.0:
                    oc[b] += s[b] * mqc


@numba.njit(cache=True, inline="always", error_model="numpy")
def _step_map(lo, hi, w, u, model, end) -> None:  # noqa: ANN001
    """The exact step: end += (w, u) @ maps[:n_state + 6], skipping r and d (the exogenous columns, zero in maps)."""
    maps, _, _, layout = model
    n_state, out_dim = layout[L_NSTATE], layout[L_OUT]
    B = hi - lo
    for r in range(n_state + N_ARRAYS):  # the step map's input (w, u); its rows of maps, then u's
        src = w[r, lo:hi] if r < n_state else u[r - n_state]
        for c in range(out_dim):
            if c >= EXO.start and c < EXO.stop:
                continue
            mrc, oc = maps[r, c], end[c]
            for b in range(B):
                oc[b] += src[b] * mrc


@numba.njit(cache=True, inline="always", error_model="numpy")
def _freeze_stuck(lo, faults, layout, t, u, act, end) -> None:  # noqa: ANN001
    """A stuck lagged surface ends the step exactly where :func:`_jets` froze it (u = delta: delta' = 0, which the
    rounded step map keeps only to an ulp)."""
    G, E = layout[L_GAINS], layout[L_DRIFTS]
    stuck_time = fault_fields(faults, layout[L_FAULTS:], G, E)[_STUCK_TIME]
    for m in range(N_ARRAYS):
        st, um, om = stuck_time[m, lo : lo + act.shape[0]], u[m], end[DELTA_COL + m]
        for b in range(act.shape[0]):
            if t[b] >= st[b] and act[b]:
                om[b] = um[b]


@numba.njit(cache=True, inline="always", error_model="numpy")
def _finish(lo, rows, consts, layout, end, jet_out, active, out) -> None:  # noqa: ANN001
    """The step's end for the block's rows: the state (active rows only), reward (true e), termination (true x), the
    info rows of ``res``, the measured and clipped observation, k advanced; rows not active get zeros (their outputs
    are not read) and keep their state."""
    w, ik, _, _ = rows
    _, clipped, _, v, u = jet_out
    obs32, res, flags = out
    n_state, out_dim = layout[L_NSTATE], layout[L_OUT]
    B = clipped.shape[0]
    hi = lo + B
    ikb, act, ob = ik[lo:hi], active[lo:hi], obs32[lo:hi]  # (views of the block's rows: indices b >= 0, vectorizable)
    # w = (x, x_m) and delta from the step-end vector, then u (a stuck array's memory)
    _copy_active_rows(w, 0, end, 0, N_AUG, lo, act)
    _copy_active_rows(w, N_AUG, end, DELTA_COL, n_state - N_AUG, lo, act)
    _copy_active_rows(w, n_state, u, 0, N_ARRAYS, lo, act)
    dt, x_max = consts[C_DT], consts[C_XMAX]
    reward, terminated, action_clipped = res[RES_REWARD, lo:hi], flags[FLAG_TERMINATED, lo:hi], flags[FLAG_CLIPPED, lo:hi]
    for b in range(B):
        e_roll, e_pitch, e_yaw = end[E_COL, b], end[E_COL + 1, b], end[E_COL + 2, b]  # e = x - x_m (deg/s)
        roll, pitch, yaw = end[0, b], end[1, b], end[2, b]  # the body rates x (deg/s)
        reward[b] = -dt * (e_roll * e_roll + e_pitch * e_pitch + e_yaw * e_yaw)
        terminated[b] = not (abs(roll) <= x_max and abs(pitch) <= x_max and abs(yaw) <= x_max)
        action_clipped[b] = clipped[b] != 0.0
    _copy_rows(res, RES_E.start, end, E_COL, N_STATES, lo, B)  # the true e (before the noise)
    _copy_rows(res, RES_U.start, u, 0, N_ARRAYS, lo, B)
    _copy_rows(res, RES_V.start, v, 0, N_ARRAYS, lo, B)
    _copy_rows(res, RES_DEFLECTION.start, end, DELTA_COL, res.shape[0] - RES_DEFLECTION.start, lo, B)
    if layout[L_NOISY]:  # the measurement (_measure): the gyro noise of the observation at k + 1 of each row's stream ...
        ksc = np.empty((2, B), np.int64)
        for b in range(B):
            ksc[0, b] = ikb[b, 1]
            ksc[1, b] = ikb[b, 0] + 1
        _add_gyro_noise(end, ksc[0], ksc[1], consts, end[out_dim:])
    _clip_cast(end, consts, ob)  # ... then clipped and cast
    for b in range(B):
        if act[b]:
            ikb[b, 0] += 1
        else:  # zeros (these outputs are not read)
            res[:, lo + b] = 0.0
            flags[:, lo + b] = False
            ob[b, :] = 0.0


# not inline="always" (as the helpers are): the serial and parallel steps call this one function, so numba's parfor
# pass does not run over a copy of it (that pass was most of the parallel kernel's cold compile); same for _restart_block
@numba.njit(cache=True, error_model="numpy")
def _block(lo, hi, rows, model, passes, a, active, out):  # noqa: ANN001, ANN202
    """Rows lo..hi-1 of one step, each stage a loop over the rows (scratch for one block, hot in cache): the jets,
    the exogenous signals, the exact step map, the stuck surfaces, the step's end (:func:`_finish`)."""
    w, ik, _, faults = rows
    _, _, consts, layout = model
    n_state, out_dim, dt = layout[L_NSTATE], layout[L_OUT], consts[C_DT]
    B = hi - lo
    # one allocation per block: t, clipped, s, the fault factors f, v, u, then the step-end vector (and the gyro noise)
    scratch = np.empty((6 + 2 * N_ARRAYS + out_dim + N_STATES, B))
    t, clipped, s, f = scratch[0], scratch[1], scratch[2], scratch[3:6]
    v, u = scratch[6 : 6 + N_ARRAYS], scratch[6 + N_ARRAYS : 6 + 2 * N_ARRAYS]
    end = scratch[6 + 2 * N_ARRAYS :]
    tr = np.empty(B, np.int64)
    ikb = ik[lo:hi]
    for b in range(B):
        k = ikb[b, 0]
        t[b] = k * dt
        tr[b] = lo + b if passes[P_PER_ROW] else k  # the exogenous table's row
    jet_out = (t, clipped, f, v, u)
    _jets(lo, hi, rows, model, passes, a, active, jet_out)
    _exogenous_rows(lo, hi, rows[2], model, passes, tr, s, end)
    _step_map(lo, hi, w, u, model, end)
    if passes[P_STUCK] and n_state > N_AUG:
        _freeze_stuck(lo, faults, layout, t, u, active[lo:hi], end)
    _finish(lo, rows, consts, layout, end, jet_out, active, out)


@numba.njit(cache=True, inline="always", error_model="numpy")
def _copy_rows(dst, d0, src, s0, n, lo, B):  # noqa: ANN001, ANN202
    """dst[d0 + j, lo + b] = src[s0 + j, b] for j < n and the block's B rows."""
    for j in range(n):
        dj, sj = dst[d0 + j, lo : lo + B], src[s0 + j]
        for b in range(B):
            dj[b] = sj[b]


@numba.njit(cache=True, inline="always", error_model="numpy")
def _copy_active_rows(dst, d0, src, s0, n, lo, act):  # noqa: ANN001, ANN202
    """:func:`_copy_rows` for the block's active rows only (the others keep their state)."""
    for j in range(n):
        dj, sj = dst[d0 + j, lo : lo + act.shape[0]], src[s0 + j]
        for b in range(act.shape[0]):
            if act[b]:
                dj[b] = sj[b]


@numba.njit(cache=True, inline="always", error_model="numpy")
def _add_gyro_noise(x, keys, ks, consts, noise) -> None:  # noqa: ANN001
    """The rate gyros' noise of step ``ks[b]`` of stream ``keys[b]``, added to x and to e of the quantity-major true
    observations ``x`` ((16 or more, B), overwritten; ``noise``: (3, B) scratch)."""
    n = keys.shape[0]
    _gyro_noise_rows(keys, ks, consts, C_SIGMA, noise, np.empty((4, n)))
    for r in range(N_STATES):
        xr, er, nr = x[r], x[E_COL + r], noise[r]
        for b in range(n):
            xr[b] += nr[b]
            er[b] += nr[b]


@numba.njit(cache=True, inline="always", error_model="numpy")
def _clip_cast(x, consts, obs32) -> None:  # noqa: ANN001
    """Quantity-major observations ``x`` clipped to the observation box and cast, into row-major ``obs32`` (B, 16)."""
    for b in range(obs32.shape[0]):  # written a row at a time
        for c in range(OBS_DIM):
            obs32[b, c] = np.float32(min(max(x[c, b], consts[C_LOW + c]), consts[C_HIGH + c]))


@numba.njit(cache=True, inline="always", error_model="numpy")
def _measure(x, keys, ks, consts, noisy, noise, obs32) -> None:  # noqa: ANN001
    """The measurement, the same for a step, a restart and a reset: true observations ``x`` (quantity-major
    (16 or more, B) float64, overwritten) plus the gyro noise of step ``ks[b]`` of stream ``keys[b]`` on x and e
    (when ``noisy``), clipped to the observation box and cast, into ``obs32`` (B, 16) float32."""
    if noisy:
        _add_gyro_noise(x, keys, ks, consts, noise)
    _clip_cast(x, consts, obs32)


@numba.njit(cache=True, error_model="numpy")
def measure(obs, keys, ks, consts, noisy) -> np.ndarray:  # noqa: ANN001
    """:func:`_measure` of row-major true observations ``obs`` (B, 16) float64 (the reset observations)."""
    n = obs.shape[0]
    x = np.empty((OBS_DIM, n))
    for b in range(n):
        for c in range(OBS_DIM):
            x[c, b] = obs[b, c]
    out = np.empty((n, OBS_DIM), np.float32)
    _measure(x, keys, ks, consts, noisy, np.empty((N_STATES, n)), out)
    return out


@numba.njit(cache=True, error_model="numpy")
def _bad_action(a: np.ndarray) -> int:
    """The first row with a non-finite action, or -1."""
    for i in range(a.shape[0]):
        for m in range(a.shape[1]):
            if not math.isfinite(a[i, m]):
                return i
    return -1


def _step(rows, model, passes, a, active, obs32, res, flags):  # noqa: ANN001, ANN202
    """Step every active row (see :class:`Simulator` for the layouts), a block of rows per iteration (numba.prange:
    spread over the cores in the parallel compilation, a plain loop in the serial one). Returns -1, or the first row
    whose action is not finite (then nothing was changed). (The outputs come as three arguments, not a tuple: a
    tuple argument costs the call about 90 ns to type, and this is the single env's step.)"""
    bad = _bad_action(a)
    if bad >= 0:
        return bad
    a64 = np.asarray(a, dtype=np.float64)  # (float32 widened, exactly; float64 as it is): one _block for both dtypes
    n, out = rows[1].shape[0], (obs32, res, flags)
    for c in numba.prange((n + CHUNK - 1) // CHUNK):
        lo, hi = c * CHUNK, min(n, (c + 1) * CHUNK)
        _block(lo, hi, rows, model, passes, a64, active, out)
    return -1


def _step_restart(rows, model, passes, a, active, out, restart):  # noqa: ANN001, ANN202
    """:func:`_step`, and every row not active restarts the same episode (:func:`_restart_block`; ``restart``: the
    episode's jet column, fault column, w0, true reset observation and k0) in the same pass: the vector env's
    autoreset of a fixed scenario."""
    bad = _bad_action(a)
    if bad >= 0:
        return bad
    a64 = np.asarray(a, dtype=np.float64)  # (as in _step)
    n = rows[1].shape[0]
    for c in numba.prange((n + CHUNK - 1) // CHUNK):
        lo, hi = c * CHUNK, min(n, (c + 1) * CHUNK)
        _block(lo, hi, rows, model, passes, a64, active, out)
        _restart_block(lo, hi, rows, model, active, out[0], restart)
    return -1


def _compiled(body, parallel: bool):  # noqa: ANN001, ANN202
    """``body`` compiled serial or parallel (the same source: the same per-row arithmetic, so the same bits). Each is a
    copy of the function under its own name, so numba's on-disk cache, keyed by the function's name and not by its
    options (numba issue 6845), keeps the two apart."""
    name = f"{body.__name__.lstrip('_')}_rows{'_parallel' if parallel else ''}"
    code = body.__code__.replace(co_name=name, co_qualname=name)
    twin = types.FunctionType(code, body.__globals__, name, body.__defaults__, body.__closure__)
    twin.__doc__ = body.__doc__
    return numba.njit(cache=True, parallel=parallel, error_model="numpy")(twin)


step_rows, step_rows_parallel = _compiled(_step, False), _compiled(_step, True)
step_restart_rows, step_restart_rows_parallel = _compiled(_step_restart, False), _compiled(_step_restart, True)


@numba.njit(cache=True, error_model="numpy")
def start_rows(idx, rows, jet_col, fault_col, w0, k0):  # noqa: ANN001, ANN201
    """Start the same episode in rows ``idx``: one truth's jets and fault schedule (columns), w = (w0, zeros), k = k0
    (the noise keys ik[:, 1] are the caller's)."""
    w, ik, jets, faults = rows
    for i in idx:
        jets[:, i] = jet_col
        faults[:, i] = fault_col
        w[:, i] = 0.0
        w[: w0.shape[0], i] = w0
        ik[i, 0] = k0


@numba.njit(cache=True, error_model="numpy")
def _restart_block(lo, hi, rows, model, active, obs32, restart):  # noqa: ANN001, ANN202
    """Rows lo..hi-1 not active start the same episode: one truth's jets and fault schedule (columns), w = (w0, zeros),
    k = k0 (the noise key ik[i, 1] set by the caller), and their reset observation: the true one ``obs0`` (16,),
    measured (the gyro noise of step k0) and clipped (:func:`_measure`)."""
    jet_col, fault_col, w0, obs0, k0 = restart
    _, _, consts, layout = model
    B = hi - lo
    idx = np.empty(B, np.int64)
    m = 0
    for b in range(B):
        if not active[lo + b]:
            idx[m] = lo + b
            m += 1
    if m == 0:
        return
    start_rows(idx[:m], rows, jet_col, fault_col, w0, k0)
    ik = rows[1]
    x, keys, ks = np.empty((OBS_DIM, m)), np.empty(m, np.int64), np.full(m, k0, np.int64)
    for j in range(m):
        keys[j] = ik[idx[j], 1]
        for c in range(OBS_DIM):
            x[c, j] = obs0[c]
    ob = np.empty((m, OBS_DIM), np.float32)
    _measure(x, keys, ks, consts, layout[L_NOISY], np.empty((N_STATES, m)), ob)
    for j in range(m):
        obs32[idx[j]] = ob[j]


def pack_faults(sched: dynamics.FaultSchedule, G: int, E: int) -> np.ndarray:
    """A fault schedule as one column of the faults array (:data:`FAULT_LAYOUT`), padded to G gain switches and E
    drifts with events that never happen (gain switches at +inf; drifts of rate 0)."""
    if sched.gain_times.ndim != 1:
        raise ValueError("pack_faults: expected one schedule (not stacked)")
    g, e = len(sched.gain_times), len(sched.drift_t0)
    if g > G or e > E:
        raise ValueError(f"pack_faults: expected at most {G} gain switches and {E} drifts, got {g} and {e}")
    given = {  # each field as the schedule holds it (its leading axis: the events it has)
        "gain_time": sched.gain_times, "gain_set": sched.gain_set, "gain_value": sched.gain_value,
        "drift_t0": sched.drift_t0, "drift_t1": sched.drift_t1,
        "drift_rate1": sched.drift_rates[:, 0], "drift_rate2": sched.drift_rates[:, 1],
        "stuck_time": sched.stuck_time, "stuck_value": sched.stuck_value,
    }  # fmt: skip
    parts = []
    for name, _, width in FAULT_LAYOUT:
        field = np.full((field_count(name, G, E), width), np.inf if name == "gain_time" else 0.0)
        value = np.asarray(given[name], dtype=np.float64).reshape(-1, width)
        field[: len(value)] = value
        parts.append(field.ravel())
    return np.concatenate(parts)


def schedule_size(sched: dynamics.FaultSchedule) -> tuple[int, int]:
    return len(sched.gain_times), len(sched.drift_t0)


def pack_constants(dt: float, x_max: float, v_mid: float, half_log_ratio: float, sigma: np.ndarray, low, high) -> np.ndarray:  # noqa: ANN001
    return np.concatenate([[dt, x_max, v_mid, half_log_ratio], sigma, low, high]).astype(np.float64)


class Simulator:
    """The state of N rows (episodes) over one step map, stepped by the compiled kernel.

    Structure of arrays (quantity, row): ``w`` (n_state + 6, N): w = (x, x_m[, delta]), then the previous step's
    deflections u (a stuck array's memory); ``jets`` (24, N): theta1*, theta2*, eta, k3* (rows ``THETA1``, ...);
    ``faults`` (F, N): each row's fault schedule padded to the batch's most events (:func:`fault_fields`).
    ``state`` and ``rowp`` are the same storage seen row-major ((N, n_state + 6) and (N, 24) views). ``ik`` (N, 2)
    int64: the step index k (t = k dt) and the noise key. Outputs of a step: ``obs`` (N, 16) float32 (row-major, as
    the envs hand it out); quantity-major ``res`` (16 + hidden, N): reward, e (3), u (6), v (6), the lagged
    deflections, and ``flags`` (2, N): terminated, action clipped (the envs hand out row-major views of them).
    The kernel reads them as the tuples ``rows`` (w, ik, jets, faults) and ``model`` (maps, table, consts,
    ``layout``: sizes fixed between re-pads), beside ``passes``: the flags that change per step.
    """

    def __init__(self, sc, num_rows: int, table_steps: int | None = None) -> None:  # noqa: ANN001
        self.scenario = sc
        disc = self.disc = dynamics.discretize_scenario(sc)
        n = self.num_rows = num_rows
        self._ref_amp = sc.reference.amplitude
        self.maps = np.ascontiguousarray(np.concatenate([dynamics.observation_map(disc), dynamics.disturbance_map(disc)]))
        steps = min(sc.max_episode_steps + round(sc.duration / sc.dt) + 2, TABLE_STEPS) if table_steps is None else table_steps
        self.table = self._exogenous(np.arange(steps))
        self._table_len = len(self.table)
        self.low, self.high = dynamics.observation_bounds(sc)
        noisy = bool(np.any(sc.sensor_noise > 0))
        self.sigma = np.asarray(sc.sensor_noise, dtype=np.float64)
        am = sc.prior.action_map
        self.consts = pack_constants(sc.dt, sc.x_max, am._mid, am._half_log_ratio, self.sigma, self.low, self.high)
        self._scenario_schedule = dynamics.fault_schedule(sc.truth, sc.duration)
        G, E = schedule_size(self._scenario_schedule)
        self.layout = np.concatenate([[disc.n_state, disc.out_dim, int(noisy), G, E], fault_offsets(G, E)]).astype(np.int64)
        self.passes = np.zeros(3, np.int64)
        self.noisy = noisy
        self._scenario_faults = pack_faults(self._scenario_schedule, G, E)
        self.faults = np.ascontiguousarray(np.repeat(self._scenario_faults[:, None], n, axis=1))
        self.w = np.zeros((disc.n_state + N_ARRAYS, n))
        self.jets = np.zeros((4 * N_ARRAYS, n))
        self.state, self.rowp = self.w.T, self.jets.T  # row-major views of the same storage
        self.ik = np.zeros((n, 2), dtype=np.int64)
        self._rows = (self.w, self.ik, self.jets, self.faults)
        self._model = (self.maps, self.table, self.consts, self.layout)
        self._all = np.ones(n, dtype=bool)
        self._obs_shape, self._res_shape, self._flags_shape = (
            (n, OBS_DIM),
            (1 + N_STATES + 2 * N_ARRAYS + disc.n_hidden, n),
            (2, n),
        )
        self.obs, self.res, self.flags = self._outputs()  # (each step writes fresh ones)
        self._kernel = step_rows_parallel if n >= PARALLEL_MIN_ROWS else step_rows
        self._restart_kernel = step_restart_rows_parallel if n >= PARALLEL_MIN_ROWS else step_restart_rows
        self._k_bound = 0  # an upper bound on every row's k, kept without reductions
        t = sc.truth  # the scenario's own episode, as start_scenario_rows lays it (jets; faults: _scenario_faults)
        self._scenario_jets = np.concatenate([t.theta1, t.theta2, t.eta, t.k3]).astype(np.float64)
        self._scenario_passes = bool(np.any(t.k3 != 0)), bool(np.any(self._scenario_schedule.stuck_time < np.inf))

    def _outputs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return np.empty(self._obs_shape, np.float32), np.empty(self._res_shape), np.empty(self._flags_shape, bool)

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
        schedules = [self._schedule(t) for t in truths]
        G = max(int(self.layout[L_GAINS]), *(schedule_size(s)[0] for s in schedules))
        E = max(int(self.layout[L_DRIFTS]), *(schedule_size(s)[1] for s in schedules))
        if (G, E) != (self.layout[L_GAINS], self.layout[L_DRIFTS]):  # more events than any row so far: re-pad every row
            self._repad(G, E)
        packed = [self._scenario_faults if s is self._scenario_schedule else pack_faults(s, G, E) for s in schedules]
        if per_row:
            for i, p in zip(rows, packed, strict=True):
                self.faults[:, i] = p
        else:
            self.faults[:, rows] = packed[0][:, None]
        self.state[rows] = 0.0
        self.state[rows, :N_AUG] = w0
        self.ik[rows, 0] = k0
        self.ik[rows, 1] = 0 if keys is None else keys
        disturbed = any(bool(np.any(t.k3 != 0)) for t in truths)
        stuck = any(bool(np.any(sch.stuck_time < np.inf)) for sch in schedules)
        self._rows_started(len(rows) == self.num_rows, disturbed, stuck, int(np.max(k0)))

    def _rows_started(self, every: bool, disturbed: bool, stuck: bool, k_max: int) -> None:
        """After rows started: the passes that only some rows need stay on while any row may need them (cleared when
        every row restarts), and the bound on every row's k."""
        self.passes[P_DISTURBED] = int(disturbed or (not every and self.passes[P_DISTURBED]))
        self.passes[P_STUCK] = int(stuck or (not every and self.passes[P_STUCK]))
        self._k_bound = k_max if every else max(self._k_bound, k_max)

    def start_scenario_rows(self, rows: np.ndarray, w0: np.ndarray, k0: int, keys: np.ndarray | None = None) -> None:
        """:meth:`set_rows` with the scenario's own truth for every row (one compiled call: the autoreset's common
        case)."""
        start_rows(rows, self._rows, self._scenario_jets, self._scenario_faults, w0, k0)
        self.ik[rows, 1] = 0 if keys is None else keys
        self._rows_started(len(rows) == self.num_rows, *self._scenario_passes, k0)

    def _repad(self, G: int, E: int) -> None:
        """The faults array re-laid for G gain switches and E drifts, each row's schedule kept (pads never happen)."""
        old_G, old_E = int(self.layout[L_GAINS]), int(self.layout[L_DRIFTS])
        old = fault_fields(self.faults, fault_offsets(old_G, old_E), old_G, old_E)
        faults = np.zeros((fault_rows(G, E), self.num_rows))
        new = fault_fields(faults, fault_offsets(G, E), G, E)
        new[FAULT_NAMES.index("gain_time")][:] = np.inf
        for j, (name, by, _) in enumerate(FAULT_LAYOUT):  # (a field held once is its view's whole leading axis)
            new[j][: field_count(name, old_G, old_E) if by != "1" else None] = old[j]
        self.faults = faults
        self._rows = (self.w, self.ik, self.jets, self.faults)
        self.layout[L_GAINS], self.layout[L_DRIFTS] = G, E
        self.layout[L_FAULTS:] = fault_offsets(G, E)
        self._scenario_faults = pack_faults(self._scenario_schedule, G, E)

    def _schedule(self, truth) -> dynamics.FaultSchedule:  # noqa: ANN001
        """``truth``'s fault schedule; the scenario's (computed once) when it has the same events."""
        sc = self.scenario.truth
        same = truth.faults == sc.faults and truth.eta_switch_time == sc.eta_switch_time
        if same and (truth.eta_after is None) == (sc.eta_after is None):
            same = truth.eta_after is None or np.array_equal(truth.eta_after, sc.eta_after)
        return self._scenario_schedule if same else dynamics.fault_schedule(truth, self.scenario.duration)

    def observe(self, rows: np.ndarray) -> np.ndarray:
        """The float32 observations of ``rows`` at their current step (the reset observation), measured and clipped."""
        k = self.ik[rows, 0]
        obs = dynamics.initial_observation(self.state[rows, : self.disc.n_state], k * self.scenario.dt, self.disc, self._ref_amp)
        return self.measured(obs, rows)

    def measured(self, obs: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """True observations ``obs`` (float64, one per row of ``rows``) as measured at the rows' current step (their
        noise streams) and clipped, in float32: the kernel's measurement (:func:`measure`)."""
        keys, ks = self.ik[rows, 1], self.ik[rows, 0]
        return measure(np.ascontiguousarray(obs, dtype=np.float64), keys, ks, self.consts, self.layout[L_NOISY])

    def _step_model(self) -> tuple:
        """The model tuple for this step: the Simulator's, or (beyond the exogenous table) one with this step's rows
        computed per row (``passes[P_PER_ROW]`` set until :meth:`_stepped`)."""
        if self._k_bound >= self._table_len:  # (the bound tightened to the rows' largest k: restarts lower it)
            self._k_bound = int(self.ik[:, 0].max())
            if self._k_bound >= self._table_len:
                self.passes[P_PER_ROW] = 1
                return (self.maps, self._exogenous(self.ik[:, 0]), self.consts, self.layout)
        return self._model

    def _stepped(self, bad: int, model: tuple) -> int:
        if model is not self._model:
            self.passes[P_PER_ROW] = 0
        if bad < 0:
            self._k_bound += 1
        return bad

    def step(self, a: np.ndarray, active: np.ndarray | None = None) -> int:
        """Step the rows in ``active`` (all by default) under actions ``a`` ((N, 6), float32 or float64, C order).

        Returns -1, or the first row whose action is not finite (then nothing changed)."""
        model = self._model if self._k_bound < self._table_len else self._step_model()  # (inline: the single env's step)
        self.obs = obs = np.empty(self._obs_shape, np.float32)  # fresh outputs: handed out as they are, without copies
        self.res = res = np.empty(self._res_shape)
        self.flags = flags = np.empty(self._flags_shape, bool)
        bad = self._kernel(self._rows, model, self.passes, a, self._all if active is None else active, obs, res, flags)
        if model is not self._model or bad >= 0:
            return self._stepped(bad, model)
        self._k_bound += 1
        return bad

    def step_restarting(self, a: np.ndarray, active: np.ndarray, w0: np.ndarray, obs0: np.ndarray, k0: int) -> int:
        """:meth:`step`, and every row not in ``active`` restarts the scenario's own episode in the same call
        (:meth:`start_scenario_rows` with w0 and k0; its noise key already in ``ik[:, 1]``), its reset observation
        the true ``obs0`` (16,) measured and clipped."""
        model = self._step_model()
        out = self.obs, self.res, self.flags = self._outputs()
        restart = (self._scenario_jets, self._scenario_faults, w0, obs0, k0)
        bad = self._stepped(self._restart_kernel(self._rows, model, self.passes, a, active, out, restart), model)
        if bad < 0:
            self._rows_started(False, *self._scenario_passes, k0)
        return bad
