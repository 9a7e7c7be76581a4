"""The leaderboard (markdown + JSON): paired ratios, IQMs and CIs per controller and suite (its figures:
:mod:`agents.benchmark.figures`).

Every number comes from the per-episode records of :mod:`agents.benchmark.runner` through
:mod:`agents.benchmark.statistics` (rliable's semantics, vectorized); nothing is typed in.
"""

from __future__ import annotations

import gzip
import json
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from agents.benchmark.runner import BoardRow, SuiteResult
from agents.benchmark.statistics import PAIRED_AGAINST, finite, iqm_ci, paired_ratio, probability_of_improvement, score_matrix

RATIO_METRICS = {
    "ise_charged": "ISE (terminated episodes charged for the rest)",
    "ise_transient": "transient ISE (first 10 s)",
    "rms_norm_last_10s_charged": "steady-state RMS ||e|| (last 10 s)",
    "control_effort": "control effort",
    "smoothness_u": "smoothness (mean |du/dt|)",
}


BOOTSTRAP_SEED = 0  # every CI of a board: iqm_ci's seed (recorded in the board)
EPISODES_FILE = "episodes.jsonl.gz"  # beside leaderboard.json: the per-episode records its cells come from
# what a board reads of each metrics.json record (the episodes file keeps these alone, keyed by label, run, suite, episode)
EPISODE_FIELDS = (
    *RATIO_METRICS, "terminated", "fault_time_s", "recovery_time_s", "ise_after_fault_charged", "reach_exit_s",
)  # fmt: skip


def episode_lines(records: list[dict[str, Any]]) -> bytes:
    """The per-episode records a board is computed from, as gzipped JSON lines (one per label, run, suite and episode;
    only :data:`EPISODE_FIELDS`), byte for byte the same for the same records (no time stamp in the gzip header)."""
    lines = []
    for r in records:
        row = {"label": r["controller"], "run": r["run"], "suite": r["suite"], "episode": r["episode"]}
        row.update({k: r[k] for k in EPISODE_FIELDS if k in r})
        lines.append(json.dumps(row, separators=(",", ":")))
    return gzip.compress(("\n".join(lines) + "\n").encode(), compresslevel=9, mtime=0)


def read_episodes(path: str | Path) -> list[dict[str, Any]]:
    """:func:`episode_lines`' file back as records (``controller`` = the row's label), in the file's order."""
    with gzip.open(path, "rt") as fh:
        rows = [json.loads(line) for line in fh if line.strip()]
    return [{"controller": r.pop("label"), **r} for r in rows]


def recompute(board: dict[str, Any], records: list[dict[str, Any]]) -> dict[str, Any]:
    """The cells of ``board`` recomputed from per-episode records alone (its rows, suites and bootstrap seed): what
    ``tests/test_generated.py`` compares with the committed board."""
    if board.get("bootstrap_seed", BOOTSTRAP_SEED) != BOOTSTRAP_SEED:
        raise ValueError(f"bootstrap_seed: expected {BOOTSTRAP_SEED}, got {board['bootstrap_seed']!r}")
    by_suite: dict[str, list[dict[str, Any]]] = {s: [] for s in board["suites"]}
    for r in records:
        by_suite[r["suite"]].append(r)
    results = [
        SimpleNamespace(suite=SimpleNamespace(id=s), records=recs, wall_s=board["suite_wall_s"][s])
        for s, recs in by_suite.items()
    ]
    specs = [BoardRow(c["label"], tuple(c["runs"]), c["learned"]) for c in board["controllers"]]
    return finite_board(leaderboard(results, specs))  # type: ignore[arg-type]  # results: suite ids and records only


def _fmt(x: float | None, digits: int = 3) -> str:
    return "–" if x is None else f"{x:.{digits}g}"


def _ci(cell: dict[str, float]) -> str:
    if cell.get("ci_low") is None:  # one run x one episode: a single number has no interval
        return f"{_fmt(cell['iqm'])} (1 episode: no CI)"
    return f"{_fmt(cell['iqm'])} [{_fmt(cell['ci_low'])}, {_fmt(cell['ci_high'])}]"


def pareto_front(points: dict[str, tuple[float, float]]) -> list[str]:
    """Labels not dominated in (ISE, effort), both lower-is-better."""
    front = []
    for a, (ia, ea) in points.items():
        dominated = any((ib <= ia and eb <= ea) and (ib < ia or eb < ea) for b, (ib, eb) in points.items() if b != a)
        if not dominated:
            front.append(a)
    return front


def leaderboard(results: list[SuiteResult], specs: list[BoardRow]) -> dict[str, Any]:
    """Per (controller, suite): IQM [CI] of each paired ratio to the adaptive inverse, absolute IQMs, P(improvement)."""
    labels = [s.label for s in specs]
    if PAIRED_AGAINST not in labels:
        raise ValueError(f"--controllers: the leaderboard is paired against {PAIRED_AGAINST!r}; include it")
    cells: dict[str, dict[str, Any]] = {lab: {} for lab in labels}
    fronts: dict[str, list[str]] = {}
    for res in results:
        recs, sid = res.records, res.suite.id
        base_ise = score_matrix(recs, PAIRED_AGAINST, "ise_charged")
        points = {}
        for spec in specs:
            lab = spec.label
            ise = score_matrix(recs, lab, "ise_charged")
            cell: dict[str, Any] = {
                "n_runs": int(ise.shape[0]),
                "n_episodes": int(ise.shape[1]),
                "ise": iqm_ci(ise),
                "effort": float(np.median(score_matrix(recs, lab, "control_effort"))),
                "terminated": int(sum(r["terminated"] for r in recs if r["controller"] == lab)),
                "p_better_ise": probability_of_improvement(ise, base_ise),
            }
            for metric in RATIO_METRICS:
                cell[f"{metric}_ratio"] = iqm_ci(paired_ratio(recs, lab, metric))
            reach = [r["reach_exit_s"] for r in recs if r["controller"] == lab and "reach_exit_s" in r]
            if reach:  # premise (P): u_d in the inverse's reach (controllers with a reach: the inverse family, residuals)
                exits = [t for t in reach if t is not None]
                cell["reach_exits"] = len(exits)
                cell["reach_episodes"] = len(reach)
                cell["median_reach_exit_s"] = float(np.median(exits)) if exits else None
            faulty = [r for r in recs if r["controller"] == lab and "fault_time_s" in r]
            if faulty:
                times = [r["recovery_time_s"] for r in faulty if r["recovery_time_s"] is not None]
                cell["recovered_fraction"] = len(times) / len(faulty)
                cell["median_recovery_s"] = float(np.median(times)) if times else None
                cell["ise_after_fault_ratio"] = iqm_ci(paired_ratio(recs, lab, "ise_after_fault_charged"))
            cells[lab][sid] = cell
            points[lab] = (cell["ise"]["iqm"], float(np.median(score_matrix(recs, lab, "control_effort"))))
        fronts[sid] = pareto_front(points)
    return {
        "baseline": PAIRED_AGAINST,
        "suites": [r.suite.id for r in results],
        "suite_wall_s": {r.suite.id: r.wall_s for r in results},
        "controllers": [{"label": s.label, "runs": list(s.runs), "n_runs": s.n_runs, "learned": s.learned} for s in specs],
        "cells": cells,
        "pareto_front": fronts,
        "bootstrap_seed": BOOTSTRAP_SEED,
        "statistics": "IQM over runs x episodes; 95 % CIs: stratified bootstrap with rliable's task_bootstrap=True (2000 resamples, percentile); "
        "ratios paired per episode against the adaptive inverse",
    }


def markdown(board: dict[str, Any]) -> str:
    """The leaderboard as markdown tables (what the README's benchmark section shows): the in-distribution suites,
    then, apart, the out-of-distribution ladders (``ood-*``)."""
    ind = [s for s in board["suites"] if not s.startswith("ood-")]
    ood = [s for s in board["suites"] if s.startswith("ood-")]
    parts = [_markdown({**board, "suites": ind})] if ind else []
    if ood:
        parts.append(_ood_markdown(board, ood))
    return "\n".join(parts)


def _ood_markdown(board: dict[str, Any], suites: list[str]) -> str:
    """The out-of-distribution block: per ladder, the ISE ratio IQM [CI] at each level, and the episodes that left the
    envelope."""
    rows = board["controllers"]
    ladders: dict[str, list[str]] = {}
    for s in suites:
        ladders.setdefault(s.rsplit("-v", 1)[0].rsplit("-", 1)[0], []).append(s)
    lines = [
        "**Out of distribution** (severity ladders beyond every contender's training distribution; never trained on): "
        "ISE ratio to the adaptive inverse (IQM over the episodes) at levels 1 / 2 / 3 / episodes out of the envelope (all "
        "levels together; the CIs are in leaderboard.json and the severity figure)",
        "",
        "| controller | " + " | ".join(ladders) + " |",
        "|---" * (len(ladders) + 1) + "|",
    ]
    for c in rows:
        cl = board["cells"][c["label"]]
        cols = []
        for levels in ladders.values():
            ratios = " / ".join(_fmt(cl[s]["ise_charged_ratio"]["iqm"]) for s in levels)
            cols.append(f"{ratios} / {sum(cl[s]['terminated'] for s in levels)}")
        lines.append(f"| {c['label']} | " + " | ".join(cols) + " |")
    return "\n".join(lines) + "\n"


def _markdown(board: dict[str, Any]) -> str:
    suites = board["suites"]
    short = [s.rsplit("-v", 1)[0] for s in suites]
    rows = board["controllers"]

    def label(c: dict[str, Any]) -> str:
        n = c["n_runs"]
        return f"{c['label']} ({n} seed{'s' if n > 1 else ''})" if c["learned"] else c["label"]

    def table(title: str, fn: Any) -> list[str]:
        out = [f"**{title}**", "", "| controller | " + " | ".join(short) + " |", "|---" * (len(suites) + 1) + "|"]
        for c in rows:
            out.append(f"| {label(c)} | " + " | ".join(fn(board["cells"][c["label"]][s]) for s in suites) + " |")
        return [*out, ""]

    eps = board["cells"][rows[0]["label"]]
    lines = [
        "Episodes per suite: " + ", ".join(f"{s} {eps[sid]['n_episodes']}" for s, sid in zip(short, suites, strict=True)) + ".",
        "Cells: IQM [95 % CI] over runs x episodes of the per-episode ratio to the adaptive inverse on the same episode "
        "(< 1: better than the paper's controller). CIs by a stratified bootstrap over episodes and seeds (rliable's semantics); "
        "a learned row with 1 seed has CIs over episodes only. An episode that left the envelope is charged "
        "||e||^2 = 3 x_max^2 for every second it did not fly (ISE), and sqrt(3) x_max as its steady-state RMS.",
        "",
    ]
    lines += table("ISE ratio", lambda c: _ci(c["ise_charged_ratio"]))
    lines += table(
        "Steady-state RMS ratio (last 10 s) / transient ISE ratio (first 10 s), IQM",
        lambda c: f"{_fmt(c['rms_norm_last_10s_charged_ratio']['iqm'])} / {_fmt(c['ise_transient_ratio']['iqm'])}",
    )
    lines += table(
        "Control effort ratio / smoothness ratio (mean |du/dt|), IQM",
        lambda c: f"{_fmt(c['control_effort_ratio']['iqm'])} / {_fmt(c['smoothness_u_ratio']['iqm'])}",
    )
    lines += table(
        "Absolute ISE, IQM [95 % CI] / P(lower ISE than the adaptive inverse) / episodes that left the envelope",
        lambda c: f"{_ci(c['ise'])} / {_fmt(c['p_better_ise'], 2)} / {c['terminated']}",
    )
    fault = [s for s in suites if any("recovered_fraction" in board["cells"][r["label"]][s] for r in rows)]
    fault = [s for s in fault if s in suites]
    if fault:
        out = ["**After the fault: ISE-after-fault ratio IQM / recovered within 0.05 deg/s / median recovery time (s)**", ""]
        out += ["| controller | " + " | ".join(s.rsplit("-v", 1)[0] for s in fault) + " |", "|---" * (len(fault) + 1) + "|"]
        for c in rows:
            cl = board["cells"][c["label"]]
            out.append(
                f"| {label(c)} | "
                + " | ".join(
                    f"{_fmt(cl[s]['ise_after_fault_ratio']['iqm'])} / {100 * cl[s]['recovered_fraction']:.0f} % / "
                    f"{_fmt(cl[s]['median_recovery_s'])}"
                    for s in fault
                )
                + " |"
            )
        lines += [*out, ""]
    reach_rows = [c for c in rows if all("reach_exits" in board["cells"][c["label"]][s] for s in suites)]
    if reach_rows:
        out = [
            "**Premise (P) of the residual's guarantee: episodes whose own u_d left the inverse's reach / median first exit (s)**",
            "",
        ]
        out += ["| controller | " + " | ".join(short) + " |", "|---" * (len(suites) + 1) + "|"]
        for c in reach_rows:
            cl = board["cells"][c["label"]]
            out.append(f"| {label(c)} | " + " | ".join(
                f"{cl[s]['reach_exits']} of {cl[s]['reach_episodes']} / {_fmt(cl[s]['median_reach_exit_s'])}" for s in suites
            ) + " |")  # fmt: skip
        lines += [*out, ""]
    lines.append(
        "Pareto front in (IQM ISE, median effort) per suite: "
        + "; ".join(f"{s}: {', '.join(board['pareto_front'][sid])}" for s, sid in zip(short, suites, strict=True))
        + "."
    )
    return "\n".join(lines) + "\n"


def finite_board(board: Any) -> Any:
    """The board with every float finite (None where a statistic does not exist)."""
    if isinstance(board, dict):
        return {k: finite_board(v) for k, v in board.items()}
    if isinstance(board, list):
        return [finite_board(v) for v in board]
    if isinstance(board, float):
        return finite(board)
    return board
