"""The gain search (agents.benchmark.gain_search) and its committed output (agents/controllers/tuned_gains.json):
the objective in closed form, validation episodes only, and the committed record regenerated."""

from __future__ import annotations

import json

import numpy as np
import pytest

from agents.benchmark import gain_search
from agents.controllers.tuned import TUNED_GAINS


def _metrics(ise: float, effort: float, smooth: float, out: int = 0, n: int = 4) -> dict[str, np.ndarray]:
    return {
        "ise": np.full(n, ise),
        "effort": np.full(n, effort),
        "smoothness": np.full(n, smooth),
        "terminated": np.arange(n) < out,
    }


def test_paired_ratios_are_geometric_means_and_the_objective_charges_what_exceeds_one() -> None:
    base = {"clean": {"ise": np.array([1.0, 4.0]), "effort": np.array([2.0, 2.0]), "smoothness": np.array([1.0, 1.0]),
                      "terminated": np.array([False, False])}}  # fmt: skip
    cand = {"clean": {"ise": np.array([0.5, 1.0]), "effort": np.array([2.0, 2.0]), "smoothness": np.array([1.0, 1.0]),
                      "terminated": np.array([False, False])}}  # fmt: skip
    r = gain_search.paired_ratios(cand, base)["clean"]
    assert r["ise"] == pytest.approx(np.sqrt(0.5 * 0.25)) and r["effort"] == pytest.approx(1.0) and r["terminated"] == 0
    ratios = {"a": {"ise": 0.4, "effort": 1.2, "smoothness": 0.9, "terminated": 0},
              "b": {"ise": 0.6, "effort": 1.0, "smoothness": 1.1, "terminated": 1}}  # fmt: skip
    assert gain_search.objective(ratios) == pytest.approx(0.6 + gain_search.PENALTY * (0.2 + 0.1 + 1))
    assert gain_search.objective({"a": {"ise": 0.4, "effort": 1.0, "smoothness": 1.0, "terminated": 0}}) == pytest.approx(0.4)


def test_the_search_flies_validation_episodes_only_under_every_in_distribution_condition() -> None:
    from sj_gym.suites import MAX_TRAIN_SEED, TEST_SEED_BASE, VALIDATION_CONDITIONS, VALIDATION_SEED_BASE

    suites = gain_search._conditions(gain_search.N_EPISODES)
    assert tuple(suites) == VALIDATION_CONDITIONS
    for suite in suites.values():
        seeds = [e.seed for e in suite.episodes]
        assert all(VALIDATION_SEED_BASE <= s < TEST_SEED_BASE and s >= MAX_TRAIN_SEED for s in seeds)


def test_the_committed_gains_are_the_searchs_best_trial_and_fly_as_recorded() -> None:
    """The file is the search's output: its gains are its best trial's, and flying them (and the paper's) again on
    the noise-free validation conditions gives the recorded ratios."""
    record = json.loads(TUNED_GAINS.read_text())
    best = min(record["trials"], key=lambda t: t["objective"])
    assert record["gains"] == best["gains"] and record["objective"] == best["objective"]
    assert record["trials"][0]["gains"] == {"gamma1": 20.0, "gamma2": 4.0, "gamma3": 1.0, "q": [10.0, 10.0, 10.0]}  # the paper's
    assert record["objective"] <= record["trials"][0]["objective"]
    n = record["search"]["episodes_per_condition"]
    conditions = tuple(c for c in record["search"]["conditions"] if c != "noisy-sensors")
    again = gain_search.paired_ratios(gain_search.fly(record["gains"], n, conditions), gain_search.fly(None, n, conditions))
    for v in conditions:
        for k in ("ise", "effort", "smoothness"):
            assert again[v][k] == pytest.approx(record["validation_ratios"][v][k], rel=1e-6), (v, k)


@pytest.mark.parametrize("conditions", ["clean", "unknown-jets,unknown-jets", ""])
def test_conditions_outside_the_validation_conditions_are_refused(conditions: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        gain_search.main(["--trials", "1", "--conditions", conditions])
    assert "--conditions: expected distinct names of ['unknown-jets', 'jet-damage'" in capsys.readouterr().err
