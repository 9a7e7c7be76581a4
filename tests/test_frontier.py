"""The frontier (ISE against actuator budget): its rule on toy points, the validation front on toy trials, the
board's points against its per-episode records, and the classical family's committed records against the board's
episodes and a fresh flight."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from agents.benchmark.frontier import Point, board_points, frontier, paired_cells, validation_front

ROOT = Path(__file__).resolve().parents[1]
BOARD = ROOT / "docs" / "data" / "committed_leaderboard.json"
FRONTIER = ROOT / "docs" / "data" / "bench_frontier.json"


def test_the_frontier_is_the_lowest_ise_within_each_budget() -> None:
    pts = [
        Point("a", "learned", ise=0.5, effort=1.3, jet_rate=0.9),  # budget 1.3: the larger of the two
        Point("b", "learned", ise=0.8, effort=0.7, jet_rate=1.0),  # budget 1.0, within 1.0 itself
        Point("c", "learned", ise=0.2, effort=1.0, jet_rate=4.0),  # budget 4
        Point("d", "learned", ise=0.9, effort=0.6, jet_rate=0.6),
    ]
    assert [p.budget for p in pts] == [1.3, 1.0, 4.0, 0.6]
    best = frontier(pts, (0.5, 0.6, 1.0, 1.25, 1.3, 2.0, 4.0))
    assert {b: p and p.label for b, p in best.items()} == {
        0.5: None, 0.6: "d", 1.0: "b", 1.25: "b", 1.3: "a", 2.0: "a", 4.0: "c"
    }  # fmt: skip


def _trial(n: int, ise: float, effort: float, smoothness: float, out: int = 0) -> dict:
    ratios = {"clean": {"ise": ise, "effort": effort, "smoothness": smoothness, "terminated": out},
              "noisy": {"ise": ise / 2, "effort": 0.5, "smoothness": 0.5, "terminated": 0}}  # fmt: skip
    return {"trial": n, "gains": {"gamma1": float(n)}, "ratios": ratios}


def test_the_validation_front_keeps_the_undominated_trials_inside_the_envelope() -> None:
    trials = [
        _trial(0, 1.0, 1.0, 1.0),
        _trial(1, 0.9, 1.2, 0.8),  # budget 1.2 (effort), lower ISE: on the front
        _trial(2, 0.95, 1.1, 1.3),  # budget 1.3 (smoothness), ISE above trial 1's: dominated
        _trial(3, 0.1, 1.05, 1.0, out=1),  # the best ISE, but an episode out of the envelope: never on the front
        _trial(4, 0.9, 1.2, 0.7),  # trial 1's budget and ISE: the tie goes to the earlier trial
        _trial(5, 0.5, 3.0, 1.0),
    ]
    assert [t["trial"] for t in validation_front(trials)] == [0, 1, 5]


def test_paired_cells_are_the_iqm_of_the_ratio_on_the_same_episodes() -> None:
    """Ratios per episode, not of means: a candidate twice the baseline on every episode is 2 whatever the spread."""
    base = {"ise_charged": [1.0, 10.0, 100.0, 1000.0], "control_effort": [1.0] * 4, "smoothness_u": [2.0] * 4}
    cand = {"ise_charged": [2.0, 20.0, 200.0, 2000.0], "control_effort": [1.0, 1.0, 3.0, 3.0], "smoothness_u": [1.0] * 4}
    flown = {"adaptive-inverse": {"s-v1": base}, "x": {"s-v1": cand}}
    cells = paired_cells(flown, "adaptive-inverse")
    assert cells["x"]["s-v1"]["ise_charged_ratio"]["iqm"] == pytest.approx(2.0, rel=1e-15)
    assert cells["x"]["s-v1"]["control_effort_ratio"]["iqm"] == pytest.approx(2.0, rel=1e-15)  # mean of the middle 1, 3
    assert cells["x"]["s-v1"]["smoothness_u_ratio"]["iqm"] == 0.5
    assert cells["adaptive-inverse"]["s-v1"]["ise_charged_ratio"]["iqm"] == 1.0


def test_each_boards_point_is_its_rows_worst_in_distribution_iqm_from_the_per_episode_records(
    committed_episodes: Callable[[Path], list[dict]],
) -> None:
    """Recomputed from the committed per-episode records (scipy's trim_mean of record / the adaptive inverse's record,
    episode by episode), not read from the board's cells."""
    from scipy import stats

    board = json.loads(BOARD.read_text())
    points = {p.label: p for p in board_points(board)}
    suites = [s for s in board["suites"] if not s.startswith("ood-")]
    assert len(suites) == 7 and points["adaptive-inverse"] == Point("adaptive-inverse", "classical", 1.0, 1.0, 1.0)
    records = [r for r in committed_episodes(ROOT / board["episodes"]) if r["suite"] in suites]
    base = {(r["suite"], r["episode"]): r for r in records if r["controller"] == "adaptive-inverse"}
    for label in ("residual-ppo", "ppo-paper", "fixed-inverse", "perfect-inverse (oracle)"):
        mine = [r for r in records if r["controller"] == label]
        worst = {
            m: max(stats.trim_mean([r[m] / base[(r["suite"], r["episode"])][m] for r in mine if r["suite"] == s], 0.25)
                   for s in suites)
            for m in ("ise_charged", "control_effort", "smoothness_u")
        }  # fmt: skip
        p = points[label]
        np.testing.assert_allclose([p.ise, p.effort, p.jet_rate], list(worst.values()), rtol=1e-12, err_msg=label)
    assert points["residual-ppo"].family == "learned" and points["perfect-inverse (oracle)"].family == "oracle"


def test_the_classical_family_is_the_searchs_validation_front_flown_on_the_boards_episodes(
    committed_episodes: Callable[[Path], list[dict]],
) -> None:
    """The gain sets are the committed search's validation front; the paper's gains flew the board's own records
    (bits, where libm is the board's); one gain set flies its paper-suite record again."""
    import hashlib

    from agents.benchmark.frontier import fly
    from sj_gym.numeric_env import libm_fingerprint

    data = json.loads(FRONTIER.read_text())
    search_text = (ROOT / data["search"]["file"]).read_bytes()
    assert hashlib.sha256(search_text).hexdigest() == data["search"]["sha256"]
    front = validation_front(json.loads(search_text)["trials"])
    assert [g["gains"] for g in data["gain_sets"].values()] == [None, *(t["gains"] for t in front if t["trial"] != 0)]
    board = json.loads(BOARD.read_text())
    if libm_fingerprint() != board["provenance"]["numeric_environment"]["libm_fingerprint"]:
        pytest.skip("this libm is not the board's: its records are not this machine's bits")
    mine = data["records"]["adaptive-inverse"]
    for r in committed_episodes(ROOT / board["episodes"]):
        if r["controller"] == "adaptive-inverse" and r["suite"] in mine:
            assert mine[r["suite"]]["ise_charged"][r["episode"]] == r["ise_charged"], r
            assert mine[r["suite"]]["smoothness_u"][r["episode"]] == r["smoothness_u"], r
    label = next(k for k in data["gain_sets"] if k != "adaptive-inverse")
    again = fly({label: data["gain_sets"][label]["gains"]}, ("paper",))[label]["paper-v1"]
    assert again == {k: v for k, v in data["records"][label]["paper-v1"].items()}


def test_a_seed_point_is_that_runs_worst_suite_iqm_of_its_paired_ratios() -> None:
    from agents.benchmark.frontier import seed_points

    board = {"suites": ["a-v1", "b-v1", "ood-x-v1"], "controllers": [{"label": "L", "learned": True, "n_runs": 2}]}
    ones = {"ise_charged": 1.0, "control_effort": 1.0, "smoothness_u": 1.0}
    recs = [{"controller": "adaptive-inverse", "run": 0, "suite": s, "episode": e, **ones}
            for s in board["suites"] for e in range(4)]  # fmt: skip
    for run, scale in ((0, 2.0), (1, 0.5)):
        for s, k in (("a-v1", 1.0), ("b-v1", 3.0), ("ood-x-v1", 100.0)):  # the ood suite never counts
            recs += [{"controller": "L", "run": run, "suite": s, "episode": e, "ise_charged": scale * k * (1 + e),
                      "control_effort": k, "smoothness_u": 1.0 / k} for e in range(4)]  # fmt: skip
    pts = {p.label: p for p in seed_points(board, recs)}
    # IQM of (1, 2, 3, 4) x c: the mean of the middle two, 2.5 c; the worst suite is b (k = 3) for ISE and effort
    assert pts["L#0"] == Point("L#0", "seed", 2.0 * 3 * 2.5, 3.0, 1.0)
    assert pts["L#1"] == Point("L#1", "seed", 0.5 * 3 * 2.5, 3.0, 1.0)
