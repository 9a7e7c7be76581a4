"""ISE against actuator budget: the best tracking each family reaches without spending more actuator than a budget.

A *point* is one controller of the committed leaderboard (a learned row pools every committed seed, as the board
does: no seed is picked on test episodes) or one gain set of the classical family. Its *budget* is the largest, over
the in-distribution suites, of its control-effort and jet-rate paired IQM ratios to the adaptive inverse (1: the
paper's controller's actuator use everywhere); its *ISE* is the largest of its ISE IQM ratios over the same suites.
The frontier at budget b is the lowest ISE among the points whose budget is at most b (none: nothing flies within b).

The classical family: the board's classical rows and the adaptive inverse at the gain sets on the validation front of
the all-conditions gain search (:mod:`agents.benchmark.gain_search`: chosen on validation episodes only, none out of
the envelope there), flown once on the test suites' episodes beside the adaptive inverse itself (paired; its records
equal the board's). ``benchmarks/bench_frontier.py`` flies them; the README's frontier section draws the figure.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

LADDER = (0.6, 0.8, 1.0, 1.25, 1.5, 2.0)  # budgets, in units of the paper controller's effort and jet rate
METRICS = ("ise_charged", "control_effort", "smoothness_u")  # ISE, effort, jet rate (the board's names)


class Point(NamedTuple):
    """One controller's worst in-distribution paired IQM ratios."""

    label: str
    family: str  # "learned", "classical", "oracle" (handed the truth) or "seed" (one seed of a learned row): the last
    # two drawn, never ranked
    ise: float
    effort: float
    jet_rate: float

    @property
    def budget(self) -> float:
        return max(self.effort, self.jet_rate)


def in_distribution(suites: list[str]) -> list[str]:
    return [s for s in suites if not s.startswith("ood-")]


def point(label: str, family: str, cells: dict[str, dict[str, Any]], suites: list[str]) -> Point:
    """``cells``: suite id -> ``{"<metric>_ratio": {"iqm": ...}}`` (a board's cells of one row)."""
    worst = {m: max(float(cells[s][f"{m}_ratio"]["iqm"]) for s in suites) for m in METRICS}
    return Point(label, family, worst["ise_charged"], worst["control_effort"], worst["smoothness_u"])


def family(controller: dict[str, Any]) -> str:
    if controller["learned"]:
        return "learned"
    return "oracle" if "oracle" in controller["label"] else "classical"


def board_points(board: dict[str, Any]) -> list[Point]:
    """Every row of a leaderboard (its JSON) as a point."""
    suites = in_distribution(board["suites"])
    return [point(c["label"], family(c), board["cells"][c["label"]], suites) for c in board["controllers"]]


def seed_points(board: dict[str, Any], records: list[dict[str, Any]]) -> list[Point]:
    """Each committed seed of each learned row as a point (family ``"seed"``: its spread, never ranked), from the
    board's per-episode records (:func:`agents.benchmark.leaderboard.read_episodes`): per suite, the leaderboard's
    paired ratios (:func:`~agents.benchmark.statistics.paired_ratio`), one IQM per run."""
    from agents.benchmark.statistics import iqm, paired_ratio

    suites = in_distribution(board["suites"])
    per_suite = {s: [r for r in records if r["suite"] == s] for s in suites}
    out = []
    for c in board["controllers"]:
        if not c["learned"]:
            continue
        worst = {m: np.max([iqm(paired_ratio(per_suite[s], c["label"], m), axis=1) for s in suites], axis=0) for m in METRICS}
        out += [Point(f"{c['label']}#{run}", "seed", *(float(worst[m][run]) for m in METRICS)) for run in range(c["n_runs"])]
    return out


def frontier(points: list[Point], ladder: tuple[float, ...] = LADDER) -> dict[float, Point | None]:
    """Per budget of ``ladder``: the point of lowest ISE among those within it, None if none is."""
    return {b: min((p for p in points if p.budget <= b), key=lambda p: p.ise, default=None) for b in ladder}


def validation_budget(ratios: dict[str, dict[str, float]]) -> tuple[float, float]:
    """A gain-search trial's (budget, ISE) on its validation conditions: the worst condition's."""
    budget = max(max(r["effort"], r["smoothness"]) for r in ratios.values())
    return budget, max(r["ise"] for r in ratios.values())


def validation_front(trials: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The gain-search trials no other beats on validation ISE at a budget no larger (none out of the envelope),
    by budget; ties go to the earlier trial (the paper's gains are trial 0)."""
    kept = [t for t in trials if not any(r["terminated"] for r in t["ratios"].values())]
    kept.sort(key=lambda t: (*validation_budget(t["ratios"]), t["trial"]))
    front, best = [], np.inf
    for t in kept:
        ise = validation_budget(t["ratios"])[1]
        if ise < best:
            front.append(t)
            best = ise
    return front


def fly(gain_sets: dict[str, dict[str, Any] | None], suite_names: tuple[str, ...]) -> dict[str, Any]:
    """Each gain set (None: the paper's gains) on every episode of each suite, one batch per suite and gain set:
    label -> suite id -> metric -> per-episode values (the board's record fields)."""
    from agents.benchmark.runner import batch_metrics, run_batch, suite_batch
    from agents.controllers.adaptive_inverse import AdaptiveInverseController
    from agents.controllers.tuned import TunedAdaptiveInverseController
    from sj_gym.suites import load_suite

    out: dict[str, Any] = {label: {} for label in gain_sets}
    for name in suite_names:
        suite = load_suite(name)
        venv, seeds, options = suite_batch(suite)
        for label, gains in gain_sets.items():
            prior = venv.prior
            ctrl = AdaptiveInverseController(prior) if gains is None else TunedAdaptiveInverseController(prior, gains)
            metrics = batch_metrics(suite, run_batch(venv, seeds, options, ctrl), ctrl.name)
            out[label][suite.id] = {k: [m[k] for m in metrics] for k in (*METRICS, "terminated")}
        venv.close()
    return out


def paired_cells(flown: dict[str, Any], baseline: str) -> dict[str, dict[str, dict[str, dict[str, float]]]]:
    """:func:`fly`'s records as board-like cells: per label and suite, each metric's IQM of its ratio to
    ``baseline``'s value on the same episode (the leaderboard's statistic, :mod:`agents.benchmark.statistics`)."""
    from agents.benchmark.statistics import iqm, paired_ratio

    def records(label: str, values: dict[str, list]) -> list[dict[str, Any]]:
        n = len(values[METRICS[0]])
        return [{"controller": label, "run": 0, "episode": i, **{m: values[m][i] for m in METRICS}} for i in range(n)]

    cells: dict[str, Any] = {}
    for label, suites in flown.items():
        for suite, values in suites.items():
            both = records(label, values) + (records(baseline, flown[baseline][suite]) if label != baseline else [])
            cells.setdefault(label, {})[suite] = {
                f"{m}_ratio": {"iqm": float(iqm(paired_ratio(both, label, m, baseline)))} for m in METRICS
            }
    return cells
