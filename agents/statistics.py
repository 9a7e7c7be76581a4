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
    """``(num_runs, num_episodes)`` of ``metric`` for controller ``label`` (records of one suite)."""
    rows = [r for r in records if r["controller"] == label]
    runs = sorted({r["run"] for r in rows})
    episodes = sorted({r["episode"] for r in rows})
    out = np.empty((len(runs), len(episodes)))
    for r in rows:
        out[runs.index(r["run"]), episodes.index(r["episode"])] = r[metric]
    return out


def paired_ratio(records: list[dict[str, Any]], label: str, metric: str, baseline: str = BASELINE) -> np.ndarray:
    """``metric`` of ``label`` over the baseline's on the same episode, ``(num_runs, num_episodes)``."""
    x = score_matrix(records, label, metric)
    base = score_matrix(records, baseline, metric)  # one run: deterministic
    return x / np.maximum(base.mean(axis=0, keepdims=True), TINY)


def iqm_ci(scores: np.ndarray, seed: int = 0) -> dict[str, float]:
    """IQM of all runs x episodes and its stratified-bootstrap 95 % CI (runs and episodes resampled)."""
    from rliable import library as rly
    from rliable import metrics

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
