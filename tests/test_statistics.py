"""Our vectorized statistics against rliable (where installed: the test extra), and their own closed forms."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from agents.benchmark import statistics as st


def _scores(seed: int, runs: int, tasks: int) -> np.ndarray:
    return np.random.default_rng(seed).lognormal(sigma=0.8, size=(runs, tasks))


def test_closed_forms() -> None:
    x = np.arange(1.0, 9.0)  # 8 values: the IQM is the mean of the middle four
    assert st.iqm(x) == pytest.approx(4.5)
    a, b = np.array([[1.0, 5.0]]), np.array([[2.0, 5.0]])
    assert st.probability_of_improvement(a, b) == pytest.approx((1.0 + 0.5) / 2)  # a lower on task 0, tie on task 1
    prof, _ = st.performance_profile({"r": np.array([[0.5, 1.0, 2.0, 4.0]])}, np.array([0.5, 1.5, 5.0]))
    np.testing.assert_allclose(prof["r"], [0.0, 0.5, 1.0])  # strictly below tau
    boot = st.bootstrap_resamples(np.arange(12.0).reshape(3, 4), reps=500, seed=1)
    cols = (boot % 4).astype(int)  # a resampled cell keeps its task: every row of a column holds one task
    assert boot.shape == (500, 3, 4) and np.all(cols == cols[:, :1, :])


def test_the_bootstraps_row_iqm_is_scipys_trim_mean_bit_for_bit() -> None:
    """iqm_of_rows (in place, the board's 2000 rows at a time) against scipy.stats.trim_mean(x, 0.25, axis=1), an
    independent implementation: every row count mod 4 (the cut rounds down), ties and a single column."""
    rng = np.random.default_rng(7)
    for cols in (1, 2, 3, 4, 5, 7, 8, 50, 101):
        for x in (rng.lognormal(size=(40, cols)), rng.integers(0, 4, (40, cols)).astype(np.float64)):
            expected = stats.trim_mean(x, 0.25, axis=1)
            np.testing.assert_array_equal(st.iqm_of_rows(x.copy()), expected)
    with pytest.raises(ValueError, match="iqm_of_rows: expected a C-contiguous 2-D float64 array, got 1-D float64"):
        st.iqm_of_rows(np.ones(4))


def test_the_cached_resample_index_is_a_fresh_draw_of_that_shape_and_seed(monkeypatch: pytest.MonkeyPatch) -> None:
    """The board's cells share one draw per shape: a second matrix of that shape gets the fresh draw's resamples, and
    a draw is keyed by its shape, seed, count and kind (a draw over the cache's size is drawn each time)."""
    rng = np.random.default_rng(3)
    x, y = rng.lognormal(size=(4, 9)), rng.lognormal(size=(4, 9))
    for args in ((4, 9, 300, 0, True), (4, 9, 300, 1, True), (4, 9, 300, 0, False), (4, 9, 200, 0, True), (9, 4, 300, 0, True)):
        n, m, reps, seed, task = args
        for scores in (x, y) if (n, m) == (4, 9) else (x.reshape(9, 4), y.reshape(9, 4)):
            want = np.ravel(scores).take(st._draw_index(*args))
            np.testing.assert_array_equal(st.bootstrap_resamples(scores, reps=reps, seed=seed, task_bootstrap=task), want)
    assert not st._cached_index(4, 9, 300, 0, True).flags.writeable  # nobody changes a shared draw
    monkeypatch.setattr(st, "CACHED_INDEX_MAX", 10)
    st._cached_index.cache_clear()
    np.testing.assert_array_equal(
        st.bootstrap_resamples(x, reps=300, seed=1), np.ravel(x).take(st._draw_index(4, 9, 300, 1, True))
    )
    assert st._cached_index.cache_info().currsize == 0


def _screen_cases() -> list[np.ndarray]:
    """Matrices of the board's shapes and smaller: distinct values, ties, decimals whose sums round differently in
    another order, values an ulp apart, mixed magnitudes; and the ones that take the plain path (under 5 scores,
    non-finite)."""
    rng = np.random.default_rng(11)
    out = []
    for shape in [(1, 16), (1, 17), (2, 9), (3, 7), (5, 50), (10, 50), (4, 30), (10, 1), (1, 5), (1, 4)]:
        out += [
            rng.lognormal(size=shape),
            rng.integers(0, 3, shape).astype(float),
            rng.choice([0.1, 0.7, 1.3, 2.9], size=shape),
            1.0 + rng.integers(0, 4, shape) * np.spacing(1.0),
            rng.choice([0.1, 0.2, 0.3], size=shape) * 10.0 ** rng.integers(-3, 3, shape),
        ]
    out += [np.where(rng.random((5, 50)) < 0.1, np.inf, rng.lognormal(size=(5, 50))), np.full((5, 50), np.nan)]
    return out


def _screen_mismatches() -> int:
    """How many cases' interval, or values at the ranks it reads, differ from partitioning every resample."""
    bad = 0
    for s in _screen_cases():
        full = st.iqm_of_rows(st.bootstrap_resamples(s).reshape(st.REPS, -1))
        got = st.bootstrap_iqms(s)
        ranks = list(st._READ_RANKS)
        same = np.array_equal(np.sort(full)[ranks], np.sort(got)[ranks], equal_nan=True)
        bad += not (same and np.array_equal(st.percentile_interval(full), st.percentile_interval(got), equal_nan=True))
    return bad


def test_the_screened_bootstrap_iqms_are_the_partitioned_ones_where_the_interval_reads_them() -> None:
    """bootstrap_iqms against iqm_of_rows over all 2000 resamples (itself scipy's trim_mean bit for bit): the same
    values at the ranks the percentile interval reads, so the same interval; elsewhere within the summation bound.
    The checks can fail: without the screen's margin, or reading only the floor rank, some case differs."""
    assert _screen_mismatches() == 0
    for s in _screen_cases()[:-2]:
        full = st.iqm_of_rows(st.bootstrap_resamples(s).reshape(st.REPS, -1))
        bound = 2 * (s.size + 2) * np.finfo(float).eps * np.abs(s).max()
        assert np.max(np.abs(st.bootstrap_iqms(s) - full)) <= bound
    assert st._READ_RANKS == (49, 50, 1949, 1950)  # np.percentile's linear method at 2.5 and 97.5 % of 2000


@pytest.mark.parametrize(("name", "mutant"), [("_SCREEN", 0.0), ("_READ_RANKS", (49, 1949))])
def test_mutant_screens_are_caught(monkeypatch: pytest.MonkeyPatch, name: str, mutant: object) -> None:
    monkeypatch.setattr(st, name, mutant)
    assert _screen_mismatches() > 0


@pytest.mark.parametrize(("runs", "tasks"), [(1, 50), (5, 50), (3, 1), (5, 7)])
def test_iqm_ci_matches_rliable(runs: int, tasks: int) -> None:
    rly = pytest.importorskip("rliable.library")
    metrics = pytest.importorskip("rliable.metrics")
    scores = _scores(runs * 100 + tasks, runs, tasks)
    ours = st.iqm_ci(scores)
    np.random.seed(0)  # noqa: NPY002 - rliable draws from the global generator
    point, interval = rly.get_interval_estimates(
        {"x": scores}, lambda s: np.array([metrics.aggregate_iqm(s)]), task_bootstrap=True, reps=st.REPS
    )
    assert ours["iqm"] == point["x"][0]  # identical point estimate
    if scores.size < 2:
        return
    # CIs: the same estimator, other random draws; within Monte Carlo error of the 2.5 / 97.5 % quantiles
    width = interval["x"][1, 0] - interval["x"][0, 0]
    assert abs(ours["ci_low"] - interval["x"][0, 0]) <= 0.15 * width
    assert abs(ours["ci_high"] - interval["x"][1, 0]) <= 0.15 * width


def test_probability_of_improvement_matches_rliable() -> None:
    metrics = pytest.importorskip("rliable.metrics")
    rng = np.random.default_rng(3)
    for runs_x, runs_y in ((1, 1), (5, 1), (3, 4)):
        x, y = rng.lognormal(size=(runs_x, 40)), rng.lognormal(size=(runs_y, 40))
        x[:, :5] = np.round(x[:, :5], 0)  # ties
        y[:, :5] = np.round(y[:, :5], 0) if runs_y == runs_x else y[:, :5]
        assert st.probability_of_improvement(x, y) == pytest.approx(float(metrics.probability_of_improvement(-x, -y)), abs=1e-12)


def test_performance_profile_matches_rliable() -> None:
    rly = pytest.importorskip("rliable.library")
    ratios = {"a": _scores(1, 3, 60), "b": _scores(2, 1, 60) * 2}
    taus = np.logspace(-1, 1, 25)
    ours, our_ci = st.performance_profile(ratios, taus)
    np.random.seed(0)  # noqa: NPY002
    theirs, their_ci = rly.create_performance_profile(
        {k: -v for k, v in ratios.items()}, -taus, reps=st.REPS, task_bootstrap=True
    )
    for k in ratios:
        np.testing.assert_array_equal(ours[k], theirs[k])  # identical point estimates
        assert np.max(np.abs(our_ci[k] - their_ci[k])) <= 0.06  # fractions: within Monte Carlo error


def test_bootstrap_is_seeded_and_reproducible() -> None:
    s = _scores(0, 5, 50)
    assert st.iqm_ci(s) == st.iqm_ci(s)
    assert st.iqm_ci(s, seed=1) != st.iqm_ci(s)
    assert stats.trim_mean(s, 0.25, axis=None) == st.iqm_ci(s)["iqm"]
