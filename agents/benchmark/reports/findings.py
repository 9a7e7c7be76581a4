"""What a leaderboard says, as data: each learned row's wins and losses, the targets it holds, who wins where, how
gracefully each controller degrades along the severity ladders, and each contender's training. The reports render
these (:mod:`agents.benchmark.reports.sections`); the tests call them directly."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sj_gym.suites import COUNTERPART

CLIFF_OUT_FRACTION = 0.1  # a level with this share of its episodes out of the envelope is a cliff ...
CLIFF_RATIO_JUMP = 10.0  # ... and so is an ISE ratio this many times the level before


def short(suite_id: str) -> str:
    """``unknown-jets-v1`` -> ``unknown-jets``."""
    return suite_id.rsplit("-v", 1)[0]


def in_distribution(board: dict) -> list[str]:
    return [s for s in board["suites"] if not s.startswith("ood-")]


def out_of_distribution(board: dict) -> list[str]:
    return [s for s in board["suites"] if s.startswith("ood-")]


@dataclass(frozen=True)
class Standing:
    """A learned row against the baseline, in distribution: suites where the whole 95 % CI of its paired ISE ratio
    is below 1 (wins) or above (loses), single-episode suites where the ratio is below 1, suites where it spends
    more effort, and its episodes out of the envelope per suite ((suite, out, flown))."""

    label: str
    n_runs: int
    wins: list[str]
    loses: list[str]
    single_wins: list[str]
    more_effort: list[str]
    out: list[tuple[str, int, int]]


def standings(board: dict) -> list[Standing]:
    cells, base = board["cells"], board["baseline"]
    ind = in_distribution(board)
    multi = [s for s in ind if cells[base][s]["n_episodes"] > 1]
    single = [s for s in ind if s not in multi]
    out = []
    for c in (c for c in board["controllers"] if c["learned"]):
        cl = cells[c["label"]]
        out.append(Standing(
            c["label"], c["n_runs"],
            wins=[short(s) for s in multi if cl[s]["ise_charged_ratio"]["ci_high"] < 1],
            loses=[short(s) for s in multi if cl[s]["ise_charged_ratio"]["ci_low"] > 1],
            single_wins=[short(s) for s in single if cl[s]["ise_charged_ratio"]["iqm"] < 1],
            more_effort=[short(s) for s in ind if cl[s]["control_effort_ratio"]["iqm"] > 1],
            out=[(short(s), cl[s]["terminated"], cl[s]["n_episodes"] * cl[s]["n_runs"]) for s in ind if cl[s]["terminated"]],
        ))  # fmt: skip
    return out


@dataclass(frozen=True)
class Check:
    """One target: the measured value, its threshold and whether it holds (value <= threshold)."""

    target: str
    value: float
    threshold: float

    @property
    def met(self) -> bool:
        return self.value <= self.threshold


# (target, metric, field, threshold): each the worst over the in-distribution suites of the paired IQM ratio
TARGETS = (
    ("ISE ratio IQM (≤ 0.5)", "ise_charged_ratio", "iqm", 0.5),
    ("its CI high (< 1)", "ise_charged_ratio", "ci_high", 1.0 - 1e-12),
    ("RMS last 10 s (≤ 1)", "rms_norm_last_10s_charged_ratio", "iqm", 1.0),
    ("effort (≤ 1)", "control_effort_ratio", "iqm", 1.0),
    ("smoothness (≤ 1)", "smoothness_u_ratio", "iqm", 1.0),
)


def _worst(cells: dict, key: str, suites: list[str], field: str = "iqm") -> float:
    vals = [cells[s][key][field] for s in suites]
    vals = [v for v in vals if v is not None]
    return max(vals) if vals else float("nan")


def target_checks(board: dict, label: str) -> list[Check]:
    """The targets for a challenger (learned or not), each the worst over the in-distribution suites (a single-episode suite
    has no CI: the CI's over the multi-episode ones), episodes out of the envelope the most on one suite; out of
    distribution, the worst ISE ratio (<= 1) and the episodes out summed over the suites (0)."""
    cells = board["cells"][label]
    ind, ood = in_distribution(board), out_of_distribution(board)
    checks = [Check(name, _worst(cells, key, ind, field), t) for name, key, field, t in TARGETS]
    checks.append(Check("episodes out (0)", max(cells[s]["terminated"] for s in ind), 0))
    if ood:
        checks.append(Check("OOD: ISE ratio (≤ 1)", _worst(cells, "ise_charged_ratio", ood), 1.0))
        checks.append(Check("OOD: episodes out (0)", sum(cells[s]["terminated"] for s in ood), 0))
    return checks


@dataclass(frozen=True)
class Winner:
    """On one suite: the realizable controller with the lowest paired ISE ratio (with its effort, smoothness and
    episodes out), and the lowest among those within effort and smoothness <= 1 that never left the envelope."""

    suite: str
    best: str
    ratio: float
    effort: float
    smoothness: float
    out: int
    frugal: str | None
    frugal_ratio: float | None


def winners(board: dict) -> list[Winner]:
    """Per in-distribution suite, and per out-of-distribution ladder at its most severe level (no oracle)."""
    cells = board["cells"]
    labels = [c["label"] for c in board["controllers"] if "oracle" not in c["label"]]
    suites = in_distribution(board) + [s for s in out_of_distribution(board) if short(s).endswith("-3")]
    out = []
    for s in suites:
        ratio = {lab: cells[lab][s]["ise_charged_ratio"]["iqm"] for lab in labels}
        best = min(ratio, key=ratio.get)
        frugal = [
            lab for lab in labels
            if cells[lab][s]["control_effort_ratio"]["iqm"] <= 1 and cells[lab][s]["smoothness_u_ratio"]["iqm"] <= 1
            and cells[lab][s]["terminated"] == 0
        ]  # fmt: skip
        fb = min(frugal, key=ratio.get) if frugal else None
        c = cells[best][s]
        out.append(Winner(s, best, ratio[best], c["control_effort_ratio"]["iqm"], c["smoothness_u_ratio"]["iqm"],
                          c["terminated"], fb, ratio[fb] if fb else None))  # fmt: skip
    return out


@dataclass(frozen=True)
class Cliff:
    level: int
    ratio: float
    previous: float
    out_fraction: float


def degradation(board: dict, label: str) -> dict[str, list[Cliff]]:
    """Per ladder: its cliffs (empty: graceful). A cliff is a level with >= 10 % of its episodes out of the envelope
    or an ISE ratio IQM >= 10x the level before (level 1: the in-distribution counterpart suite, COUNTERPART)."""
    cells = board["cells"][label]
    sid = {short(s): s for s in board["suites"]}
    out: dict[str, list[Cliff]] = {}
    for ladder, suite in COUNTERPART.items():
        levels = [sid.get(f"ood-{ladder}-{i}") for i in (1, 2, 3)]
        if None in levels or suite not in sid:
            continue
        prev = cells[sid[suite]]["ise_charged_ratio"]["iqm"]
        cliffs = []
        for i, s in enumerate(levels, start=1):
            c = cells[s]
            ratio, out_frac = c["ise_charged_ratio"]["iqm"], c["terminated"] / (c["n_episodes"] * c["n_runs"])
            if out_frac >= CLIFF_OUT_FRACTION or ratio >= CLIFF_RATIO_JUMP * prev:
                cliffs.append(Cliff(i, ratio, prev, out_frac))
            prev = ratio
        out[ladder] = cliffs
    return out


@dataclass(frozen=True)
class Training:
    """A contender's training from its committed folders: seeds, agent steps, wall minutes and agent steps/s (medians
    over seeds), and the validation ISE of each seed's selected model."""

    label: str
    seeds: int
    agent_steps: int
    wall_min: float
    agent_steps_per_s: float
    selected_ise: list[float]


def training(board: dict, root: Path) -> list[Training]:
    """Each learned row whose every folder (relative to ``root``) has its ``train_summary.json``."""
    import json

    import numpy as np

    rows = []
    for c in (c for c in board["controllers"] if c["learned"]):
        folders = [root / r.partition(":")[2] for r in c["runs"]]
        if not all((f / "train_summary.json").is_file() for f in folders):
            continue
        summaries: list[dict[str, Any]] = [json.loads((f / "train_summary.json").read_text()) for f in folders]
        curves = [np.atleast_1d(np.genfromtxt(f / "learning_curve.csv", delimiter=",", names=True)) for f in folders]
        rows.append(Training(
            c["label"], len(folders), summaries[0]["num_timesteps"],
            float(np.median([s["train_wall_s"] / 60 for s in summaries])),
            float(np.median([s["agent_steps_per_s"] for s in summaries])),
            [float(np.min(cv["ise"])) for cv in curves],
        ))  # fmt: skip
    return rows
