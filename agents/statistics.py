"""Aggregate statistics for the benchmark, with rliable (Agarwal et al., 2021): IQM, stratified-bootstrap CIs,
probability of improvement and performance profiles.

Scores are arranged as rliable expects, ``(num_runs, num_tasks)``: runs are training seeds
(one for a deterministic controller), tasks are a suite's episodes. Comparisons are paired:
a controller's score on an episode is divided by the adaptive inverse's on the same
episode. CIs use rliable's stratified bootstrap with ``task_bootstrap=True``, which
resamples the episodes as well as the runs, so a CI covers the draw of the episodes (the
jets a controller meets) and, where there are several, the training seeds.
"""

from __future__ import annotations

from typing import Any

import numpy as np

BASELINE = "adaptive-inverse"
REPS = 2000  # bootstrap resamples per interval
CI = 0.95
TINY = 1e-300


def _seeded(seed: int) -> None:
    # rliable's StratifiedBootstrap draws its indices from numpy's global generator.
    np.random.seed(seed)  # noqa: NPY002 - rliable reads the global generator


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
    out = np.full((len(runs), len(episodes)), np.nan)
    seen = np.zeros(out.shape, dtype=int)
    for r in rows:
        i, j = runs.index(r["run"]), episodes.index(r["episode"])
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


class IncompleteScoresError(ValueError):
    """The records do not hold one score per (run, episode)."""


def paired_ratio(records: list[dict[str, Any]], label: str, metric: str, baseline: str = BASELINE) -> np.ndarray:
    """``metric`` of ``label`` over the baseline's on the same episode, ``(num_runs, num_episodes)``."""
    x = score_matrix(records, label, metric)
    base = score_matrix(records, baseline, metric)  # one run: deterministic
    return x / np.maximum(base.mean(axis=0, keepdims=True), TINY)


def iqm_ci(scores: np.ndarray, seed: int = 0) -> dict[str, float | None]:
    """IQM of all runs x episodes and its stratified-bootstrap 95 % CI (runs and episodes resampled).

    A single score (one run, one episode) has no CI: ``ci_low`` and ``ci_high`` are None.
    """
    from rliable import library as rly
    from rliable import metrics

    if scores.size < 2:
        return {"iqm": float(scores.mean()), "ci_low": None, "ci_high": None}

    _seeded(seed)
    point, interval = rly.get_interval_estimates(
        {"x": scores}, lambda s: np.array([metrics.aggregate_iqm(s)]), task_bootstrap=True, reps=REPS, confidence_interval_size=CI
    )
    return {"iqm": float(point["x"][0]), "ci_low": float(interval["x"][0, 0]), "ci_high": float(interval["x"][1, 0])}


def probability_of_improvement(lower_is_better_x: np.ndarray, lower_is_better_y: np.ndarray) -> float:
    """P(X better than Y) on a random episode (rliable's Mann-Whitney form across runs, averaged over episodes)."""
    from rliable import metrics

    return float(metrics.probability_of_improvement(-lower_is_better_x, -lower_is_better_y))


def performance_profile(ratios: dict[str, np.ndarray], taus: np.ndarray, seed: int = 0) -> tuple[dict, dict]:
    """Fraction of (run, episode) pairs whose ratio is <= tau, with 95 % CIs, for each controller (rliable).

    rliable counts scores > tau, so it is handed ``-ratio`` and ``-tau``.
    """
    from rliable import library as rly

    _seeded(seed)
    return rly.create_performance_profile({k: -v for k, v in ratios.items()}, -np.asarray(taus), reps=REPS, task_bootstrap=True)


def finite(value: float) -> float | None:
    """JSON-safe: finite floats pass, anything else becomes None (never NaN in a file)."""
    return float(value) if np.isfinite(value) else None
