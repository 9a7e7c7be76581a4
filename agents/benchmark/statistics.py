"""Aggregate statistics for the benchmark, vectorized in numpy (rliable's semantics, Agarwal et al., 2021): IQM,
stratified-bootstrap CIs, probability of improvement and performance profiles; and, for the plain evaluation's
summary.json, a percentile-bootstrap CI of the mean (:func:`bootstrap_summary`, scipy).

Scores are arranged as rliable expects, ``(num_runs, num_tasks)``: runs are training seeds
(one for a deterministic controller), tasks are a suite's episodes. Comparisons are paired:
a controller's score on an episode is divided by the adaptive inverse's on the same
episode. CIs use the stratified bootstrap with rliable's ``task_bootstrap=True``: each resample
draws the episodes (columns) with replacement and, within each drawn column, the runs with
replacement, so a CI covers the draw of the episodes (the jets a controller meets) and, where
there are several, the training seeds; percentile intervals over :data:`REPS` resamples.

rliable itself (archived in October 2025; its ``arch`` dependency pins ``pandas<3``) is not a
dependency: ``tests/test_statistics.py`` cross-checks these functions against it where it is
installed (identical point estimates, CIs within Monte Carlo error). All resamples of one interval
are drawn at once from a seeded ``numpy.random.Generator``, so results are reproducible.
"""

from __future__ import annotations

import functools
from typing import Any

import numba
import numpy as np

from agents.errors import InputError

PAIRED_AGAINST = "adaptive-inverse"  # every ratio is paired against the paper's controller on the same episode
REPS = 2000  # bootstrap resamples per interval
CI = 0.95
TINY = 1e-300


def score_matrix(records: list[dict[str, Any]], label: str, metric: str) -> np.ndarray:
    """``(num_runs, num_episodes)`` of ``metric`` for controller ``label`` (records of one suite).

    Every (run, episode) pair must have exactly one record: a missing or duplicated one raises
    :class:`IncompleteScoresError` (an unfilled cell would otherwise be garbage in every statistic).
    """
    rows = [r for r in records if r["controller"] == label]
    if not rows:
        raise IncompleteScoresError(f"score_matrix: no records of controller {label!r}")
    runs = sorted({r["run"] for r in rows})
    episodes = sorted({r["episode"] for r in rows})
    run_at, episode_at = {run: i for i, run in enumerate(runs)}, {ep: j for j, ep in enumerate(episodes)}
    out = np.full((len(runs), len(episodes)), np.nan)
    seen = np.zeros(out.shape, dtype=int)
    for r in rows:
        i, j = run_at[r["run"]], episode_at[r["episode"]]
        out[i, j] = r[metric]
        seen[i, j] += 1
    if (seen != 1).any():
        i, j = np.argwhere(seen != 1)[0]
        what = "no record" if seen[i, j] == 0 else f"{seen[i, j]} records"
        raise IncompleteScoresError(
            f"score_matrix: {label!r} has {what} for run {runs[i]}, episode {episodes[j]} "
            f"(expected one per run x episode: {len(runs)} x {len(episodes)})"
        )
    return out


class IncompleteScoresError(InputError):
    """The records do not hold one score per (run, episode)."""


def paired_ratio(records: list[dict[str, Any]], label: str, metric: str, baseline: str = PAIRED_AGAINST) -> np.ndarray:
    """``metric`` of ``label`` over the baseline's on the same episode, ``(num_runs, num_episodes)``."""
    x = score_matrix(records, label, metric)
    base = score_matrix(records, baseline, metric)  # one run: deterministic
    return x / np.maximum(base.mean(axis=0, keepdims=True), TINY)


def iqm(scores: np.ndarray, axis: int | None = None) -> np.ndarray | float:
    """The interquartile mean: the mean of the middle 50 % (``scipy.stats.trim_mean(x, 0.25)``, rliable's IQM)."""
    from scipy import stats

    return stats.trim_mean(scores, 0.25, axis=axis)


def iqm_of_rows(samples: np.ndarray) -> np.ndarray:
    """:func:`iqm` of each row of ``samples`` (2-D float64, C order), which it partitions in place: the steps of
    ``scipy.stats.trim_mean(samples, 0.25, axis=1)`` (one partition at the two cut ranks, the mean of the middle
    slice), so the same bits, without the copy and the argument handling that a bootstrap's 2000 rows pay for."""
    if samples.ndim != 2 or samples.dtype != np.float64 or not samples.flags.c_contiguous:
        raise ValueError(f"iqm_of_rows: expected a C-contiguous 2-D float64 array, got {samples.ndim}-D {samples.dtype}")
    n = samples.shape[1]
    low = int(0.25 * n)
    samples.partition((low, n - low - 1), axis=1)
    return np.mean(samples[:, low : n - low], axis=1)


def bootstrap_resamples(scores: np.ndarray, reps: int = REPS, seed: int = 0, task_bootstrap: bool = True) -> np.ndarray:
    """``(reps, num_runs, num_tasks)`` stratified resamples of ``scores`` (see the module docstring)."""
    n, m = scores.shape
    return np.ravel(scores).take(_resample_index(n, m, reps, seed, task_bootstrap))


CACHED_INDEX_MAX = 2_000_000  # indices (16 MB) per cached draw; four draws at most are kept


@functools.lru_cache(maxsize=4)
def _cached_index(n: int, m: int, reps: int, seed: int, task_bootstrap: bool) -> np.ndarray:
    index = _draw_index(n, m, reps, seed, task_bootstrap)
    index.flags.writeable = False
    return index


def _resample_index(n: int, m: int, reps: int, seed: int, task_bootstrap: bool) -> np.ndarray:
    """The flat (run, task) indices of the resamples of an ``(n, m)`` matrix. They depend on the shape and the seed
    alone, not on the scores, and every cell of a board has seed 0: one draw per shape (cached) serves the board's
    cells of that shape (these draws took 7.7 of the committed board's 51.7 s before the cache)."""
    if reps * n * m > CACHED_INDEX_MAX:
        return _draw_index(n, m, reps, seed, task_bootstrap)
    return _cached_index(n, m, reps, seed, task_bootstrap)


def _draw_index(n: int, m: int, reps: int, seed: int, task_bootstrap: bool) -> np.ndarray:
    rng = np.random.default_rng(seed)
    tasks = rng.integers(0, m, (reps, 1, m)) if task_bootstrap else np.arange(m)[None, None, :]
    flat = rng.integers(0, n, (reps, n, m))
    flat *= m
    flat += tasks  # the flat index of (run, task) in C order: one gather, half the time of scores[runs, tasks]
    return flat


def bootstrap_iqms(scores: np.ndarray, seed: int = 0) -> np.ndarray:
    """The :data:`REPS` bootstrap IQMs of ``scores`` (``(num_runs, num_tasks)``), as :func:`percentile_interval`
    reads them: bit for bit :func:`iqm_of_rows` of every resample at the four ranks the 95 % interval reads, and at
    every resample whose value could sit there; within a few ulps of it elsewhere.

    Partitioning 2000 resamples was most of a board's time, so every resample's IQM is first counted from the sorted
    scores (:func:`_counted_iqms`, a resample holds scores of the matrix only). The counted and the partitioned IQM
    add the same middle values in another order: by the summation error bound (each off the exact mean by at most
    ``(terms + 1) u`` times the largest magnitude) they differ by less than ``eps``.
    The resamples within ``2 eps`` of a counted order statistic the interval reads are partitioned as before; every
    other resample is off the exact ranks by more than the error can move it, so each read rank holds the
    partitioned value. Non-finite scores, or too few to gain, take the partition for every resample."""
    scores = np.asarray(scores, dtype=np.float64)
    n, m = scores.shape
    size = n * m
    index = _resample_index(n, m, REPS, seed, True).reshape(REPS, size)
    flat = np.ravel(scores)
    if size < _SCREEN_MIN or not np.isfinite(flat).all():
        return iqm_of_rows(flat.take(index))
    order = np.argsort(flat, kind="stable")
    rank = np.empty(size, dtype=np.int64)
    rank[order] = np.arange(size)
    low = int(0.25 * size)
    counted = _counted_iqms(index, rank, flat[order], low, size - low)
    eps = _SCREEN * (size + 4) * np.finfo(np.float64).eps * float(np.abs(flat).max())
    ranked = np.partition(counted, _READ_RANKS)
    near = np.zeros(REPS, dtype=bool)
    for r in _READ_RANKS:
        near |= np.abs(counted - ranked[r]) <= 2.0 * eps
    rows = np.flatnonzero(near)
    counted[rows] = iqm_of_rows(flat.take(index[rows]))
    return counted


def _read_ranks(reps: int, size: float) -> tuple[int, ...]:
    """The order statistics ``np.percentile``'s linear method reads for the interval: ``floor(q (reps - 1))`` and
    the next one, for each end."""
    alpha = 100 * (1 - size) / 2
    ends = [int(np.floor(q / 100 * (reps - 1))) for q in (alpha, 100 - alpha)]
    return tuple(sorted({min(r + step, reps - 1) for r in ends for step in (0, 1)}))


_READ_RANKS = _read_ranks(REPS, CI)
# eps = _SCREEN (size + 4) x machine epsilon (2 u) x the largest score's magnitude: twice the bound on the two sums'
# difference, (size + middle + 3) u x that magnitude <= 2 (size + 2) u x that magnitude
_SCREEN = 2.0
# scores: with fewer, resamples repeat so often that the screen partitions most of them anyway (measured per
# interval: 4 scores 0.91 ms screened against 0.08 ms partitioned; 5 scores 0.065 against 0.09 ms)
_SCREEN_MIN = 5


@numba.njit(cache=True, error_model="numpy")
def _counted_iqms(index, rank, ordered, low, high):  # noqa: ANN001, ANN202
    """Each resample's IQM from how often it holds each score: ``index`` (reps, size) flat indices into the scores,
    ``rank`` each score's place in ``ordered`` (the scores sorted); the mean of the ranks [low, high)."""
    reps, size = index.shape
    iqms = np.empty(reps)
    held = np.zeros(size, dtype=np.int64)
    for r in range(reps):
        held[:] = 0
        for t in range(size):
            held[rank[index[r, t]]] += 1
        below, total = 0, 0.0
        for j in range(size):
            copies = held[j]
            if copies == 0:
                continue
            inside = min(below + copies, high) - max(below, low)
            if inside > 0:
                total += inside * ordered[j]
            below += copies
            if below >= high:
                break
        iqms[r] = total / (high - low)
    return iqms


def percentile_interval(samples: np.ndarray, size: float = CI) -> tuple[np.ndarray, np.ndarray]:
    """The percentile interval of bootstrap statistics along axis 0."""
    alpha = 100 * (1 - size) / 2
    low, high = np.percentile(samples, [alpha, 100 - alpha], axis=0)
    return low, high


def iqm_ci(scores: np.ndarray, seed: int = 0) -> dict[str, float | None]:
    """IQM of all runs x episodes and its stratified-bootstrap 95 % CI (runs and episodes resampled).

    A single score (one run, one episode) has no CI: ``ci_low`` and ``ci_high`` are None.
    """
    scores = np.asarray(scores, dtype=np.float64)
    point = float(iqm(scores, axis=None))
    if scores.size < 2:
        return {"iqm": point, "ci_low": None, "ci_high": None}
    low, high = percentile_interval(bootstrap_iqms(scores, seed=seed))
    return {"iqm": point, "ci_low": float(low), "ci_high": float(high)}


def probability_of_improvement(lower_is_better_x: np.ndarray, lower_is_better_y: np.ndarray) -> float:
    """P(X better than Y) on a random episode: per episode, the Mann-Whitney probability over all pairs of runs
    (ties count half; rliable's form), averaged over episodes. Lower is better for both score matrices."""
    x, y = np.asarray(lower_is_better_x, float), np.asarray(lower_is_better_y, float)
    if x.shape[1] != y.shape[1]:
        raise ValueError(f"probability_of_improvement: expected the same episodes, got {x.shape[1]} and {y.shape[1]}")
    better = (x[:, None, :] < y[None, :, :]) + 0.5 * (x[:, None, :] == y[None, :, :])
    return float(better.mean(axis=(0, 1)).mean())


def performance_profile(ratios: dict[str, np.ndarray], taus: np.ndarray, seed: int = 0) -> tuple[dict, dict]:
    """Fraction of (run, episode) pairs whose ratio is below tau, with 95 % CIs, for each controller (rliable's
    score distribution of ``-ratio`` above ``-tau``; stratified bootstrap with the episodes resampled)."""
    taus = np.asarray(taus, dtype=np.float64)
    profiles, cis = {}, {}
    for key, r in ratios.items():
        r = np.asarray(r, dtype=np.float64)
        profiles[key] = _fraction_below(r.reshape(1, -1), taus)[0]
        boot = np.sort(bootstrap_resamples(r, seed=seed).reshape(REPS, -1), axis=1)
        low, high = percentile_interval(_fraction_below(boot, taus, presorted=True))
        cis[key] = np.stack([low, high])
    return profiles, cis


def _fraction_below(samples: np.ndarray, taus: np.ndarray, presorted: bool = False) -> np.ndarray:
    """``(rows, len(taus))``: the fraction of each row's values strictly below each tau."""
    s = samples if presorted else np.sort(samples, axis=1)
    counts = np.stack([np.searchsorted(row, taus, side="left") for row in s])
    return counts / s.shape[1]


def finite(value: float) -> float | None:
    """JSON-safe: finite floats pass, anything else becomes None (never NaN in a file)."""
    return float(value) if np.isfinite(value) else None


def bootstrap_summary(values: np.ndarray, seed: int = 0) -> dict[str, float | None]:
    """Mean, median, IQM and a 95 % percentile-bootstrap CI of the mean (scipy.stats.bootstrap, 2000 resamples).

    One value has no CI: ``ci95_low`` and ``ci95_high`` are None then (never a zero-width interval).
    """
    from scipy import stats

    v = np.asarray(values, dtype=float)
    out = {"n": int(len(v)), "mean": float(v.mean()), "median": float(np.median(v)), "iqm": float(stats.trim_mean(v, 0.25))}
    if len(v) >= 2 and np.ptp(v) > 0:
        res = stats.bootstrap(
            (v,), np.mean, confidence_level=0.95, n_resamples=2000, method="percentile", rng=np.random.default_rng(seed)
        )
        out["ci95_low"], out["ci95_high"] = float(res.confidence_interval.low), float(res.confidence_interval.high)
    elif len(v) >= 2:  # every value the same: every resample's mean is that value
        out["ci95_low"] = out["ci95_high"] = float(v.mean())
    else:
        out["ci95_low"] = out["ci95_high"] = None
    return out
