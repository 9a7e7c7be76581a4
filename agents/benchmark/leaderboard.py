"""The benchmark report: leaderboard (markdown + JSON), performance profiles, ISE-effort Pareto plots, a fault response.

Every number comes from the per-episode records of :mod:`agents.benchmark.runner` through
:mod:`agents.benchmark.statistics` (rliable's semantics, vectorized); nothing is typed in.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from agents.benchmark.runner import ControllerSpec, SuiteResult
from agents.benchmark.statistics import BASELINE, finite, iqm_ci, paired_ratio, probability_of_improvement, score_matrix
from sj_gym.suites import FAULT_SUITES

RATIO_METRICS = {
    "ise_charged": "ISE (terminated episodes charged for the rest)",
    "ise_transient": "transient ISE (first 10 s)",
    "rms_norm_last_10s_charged": "steady-state RMS ||e|| (last 10 s)",
    "control_effort": "control effort",
    "smoothness_u": "smoothness (mean |du/dt|)",
}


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


def leaderboard(results: list[SuiteResult], specs: list[ControllerSpec]) -> dict[str, Any]:
    """Per (controller, suite): IQM [CI] of each paired ratio to the adaptive inverse, absolute IQMs, P(improvement)."""
    labels = [s.label for s in specs]
    if BASELINE not in labels:
        raise ValueError(f"--controllers: the leaderboard is paired against {BASELINE!r}; include it")
    cells: dict[str, dict[str, Any]] = {lab: {} for lab in labels}
    fronts: dict[str, list[str]] = {}
    for res in results:
        recs, sid = res.records, res.suite.id
        base_ise = score_matrix(recs, BASELINE, "ise_charged")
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
        "baseline": BASELINE,
        "suites": [r.suite.id for r in results],
        "suite_wall_s": {r.suite.id: r.wall_s for r in results},
        "controllers": [{"label": s.label, "runs": list(s.runs), "n_runs": s.n_runs, "learned": s.learned} for s in specs],
        "cells": cells,
        "pareto_front": fronts,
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
    lines.append(
        "Pareto front in (IQM ISE, median effort) per suite: "
        + "; ".join(f"{s}: {', '.join(board['pareto_front'][sid])}" for s, sid in zip(short, suites, strict=True))
        + "."
    )
    return "\n".join(lines) + "\n"


def figures(board: dict[str, Any], results: list[SuiteResult], specs: list[ControllerSpec], out: Path) -> list[Path]:
    """performance_profile.png, pareto.png, (with a fault suite) fault_response.png and (with out-of-distribution
    ladders) severity.png under ``out``; the first two over the in-distribution suites only."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from agents.benchmark.statistics import performance_profile

    out.mkdir(parents=True, exist_ok=True)
    written = []
    labels = [s.label for s in specs]
    colors = {lab: plt.cm.tab20(i % 20) for i, lab in enumerate(labels)}
    curves = learning_curves_figure(specs, colors, out / "learning_curves.png")
    if curves is not None:
        written.append(curves)
    ood = [r for r in results if r.suite.ladder is not None]
    if ood:
        written.append(severity_figure(board, ood, labels, colors, out / "severity.png"))
    results = [r for r in results if r.suite.ladder is None]
    if not results:
        return written
    pooled = [r for r in results if len(r.suite.episodes) > 1]
    if pooled:
        ratios = {lab: np.concatenate([paired_ratio(r.records, lab, "ise_charged") for r in pooled], axis=1) for lab in labels}
        taus = np.logspace(-2, 3, 121)
        prof, cis = performance_profile(ratios, taus)
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for lab in labels:
            ax.plot(taus, prof[lab], color=colors[lab], label=lab)
            ax.fill_between(taus, cis[lab][0], cis[lab][1], color=colors[lab], alpha=0.2)
        ax.axvline(1.0, color="k", lw=0.8, ls=":")
        ax.set_xscale("log")
        ax.set_xlabel("tau: ISE ratio to the adaptive inverse on the same episode")
        ax.set_ylabel("fraction of episodes with ratio < tau")
        ax.set_title("Performance profiles over " + ", ".join(r.suite.name for r in pooled), fontsize=8)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "performance_profile.png", dpi=110)
        plt.close(fig)
        written.append(out / "performance_profile.png")
    n = len(results)
    cols = min(4, n)
    fig, axes = plt.subplots(int(np.ceil(n / cols)), cols, figsize=(3.6 * cols, 3.2 * int(np.ceil(n / cols))), squeeze=False)
    for ax, res in zip(axes.flat, results, strict=False):
        sid = res.suite.id
        for lab in labels:
            ise = board["cells"][lab][sid]["ise"]["iqm"]
            eff = board["cells"][lab][sid]["effort"]
            on_front = lab in board["pareto_front"][sid]
            ax.scatter(eff, ise, color=colors[lab], s=50 if on_front else 20, edgecolors="k" if on_front else "none", label=lab)
        ax.set_yscale("log")
        ax.set_title(res.suite.name, fontsize=9)
        ax.set_xlabel("median control effort (deg^2 s)", fontsize=7)
        ax.set_ylabel("IQM ISE", fontsize=7)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=6)
    fig.suptitle("ISE against control effort (outlined: Pareto front)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "pareto.png", dpi=110)
    plt.close(fig)
    written.append(out / "pareto.png")
    damage = [r for r in results if r.suite.name in FAULT_SUITES]
    if damage:
        res = damage[0]
        t_fault = res.suite.episodes[0].fault_time
        fig, ax = plt.subplots(figsize=(8, 4))
        for lab in labels:
            rec = res.examples.get(lab)  # none for shipped reference scores (no trajectory is shipped)
            if rec is None:
                continue
            ax.plot(rec.t, np.linalg.norm(rec.e, axis=1), color=colors[lab], lw=0.8, label=lab)
        ax.axvline(t_fault, color="k", ls="--", lw=0.8, label="fault")
        ax.set_yscale("log")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("||e|| (deg/s)")
        faults = res.suite.episodes[0].overrides["faults"]
        what = ", ".join(
            f"array {f['array']} {f['kind']}" + (f" to eta = {f['value']}" if f.get("value") is not None else "") for f in faults
        )
        ax.set_title(f"{res.suite.id} episode 0: {what} at t = {t_fault} s", fontsize=9)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "fault_response.png", dpi=110)
        plt.close(fig)
        written.append(out / "fault_response.png")
    return written


def run_directory(run: str) -> Path | None:
    """The directory of a learned run's controller name (``policy:DIR``, ``ppo:DIR``), or None."""
    kind, _, path = run.partition(":")
    p = Path(path)
    return p if kind in ("policy", "ppo") and p.is_dir() else None


def learning_curves_figure(specs: list[ControllerSpec], colors: dict, path: Path) -> Path | None:
    """Each learned contender's learning curve: the validation ISE (the model-selection episodes, never a suite's)
    against agent steps and against training wall time, median over its seeds with the range of the seeds; None
    without a learned row that recorded one (``learning_curve.csv`` of its runs)."""
    import matplotlib.pyplot as plt

    data: dict[str, list[np.ndarray]] = {}
    for spec in specs:
        for run in spec.runs:
            d = run_directory(run)
            f = None if d is None else d / "learning_curve.csv"
            if f is not None and f.is_file():
                arr = np.genfromtxt(f, delimiter=",", names=True)
                if arr.size:
                    data.setdefault(spec.label, []).append(np.atleast_1d(arr))
    if not data:
        return None
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for lab, runs in data.items():
        n = min(len(r) for r in runs)  # seeds of one contender evaluate at the same steps
        steps = runs[0]["timesteps"][:n]
        ise = np.stack([r["ise"][:n] for r in runs])
        wall = np.median(np.stack([r["wall_s"][:n] for r in runs]), axis=0) / 60
        med = np.median(ise, axis=0)
        for ax, x in zip(axes, (steps, wall), strict=True):
            ax.plot(x, med, color=colors[lab], lw=1.2, label=f"{lab} ({len(runs)} seeds)")
            ax.fill_between(x, ise.min(0), ise.max(0), color=colors[lab], alpha=0.15, lw=0)
    for ax, xl in zip(axes, ("agent steps", "training wall time (min, median over seeds)"), strict=True):
        ax.set_yscale("log")
        ax.set_xlabel(xl, fontsize=8)
        ax.set_ylabel("validation ISE (mean over the validation episodes)", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0].legend(fontsize=6)
    fig.suptitle("Learning curves: median over seeds, band = range of the seeds", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def severity_figure(board: dict[str, Any], ood: list[SuiteResult], labels: list[str], colors: dict, path: Path) -> Path:
    """Each controller's ISE ratio (IQM, 95 % CI) against severity, one panel per ladder: graceful or a cliff."""
    import matplotlib.pyplot as plt

    from sj_gym.suites import LADDERS

    ladders = list(dict.fromkeys(r.suite.ladder for r in ood))
    cols = min(3, len(ladders))
    rows = int(np.ceil(len(ladders) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.3 * rows), squeeze=False)
    for ax, ladder in zip(axes.flat, ladders, strict=False):
        what, unit, trained, _ = LADDERS[ladder]
        level = sorted((r for r in ood if r.suite.ladder == ladder), key=lambda r: r.suite.severity)
        x = [r.suite.severity for r in level]
        for lab in labels:
            cells = [board["cells"][lab][r.suite.id]["ise_charged_ratio"] for r in level]
            y = np.array([c["iqm"] for c in cells])
            lo = np.array([c["ci_low"] if c["ci_low"] is not None else c["iqm"] for c in cells])
            hi = np.array([c["ci_high"] if c["ci_high"] is not None else c["iqm"] for c in cells])
            ax.errorbar(x, y, yerr=[y - lo, hi - y], color=colors[lab], marker="o", ms=3, lw=1, capsize=2, label=lab)
        ax.axhline(1.0, color="k", lw=0.8, ls=":")
        ax.axvline(trained, color="grey", lw=0.8, ls="--")
        ax.set_yscale("log")
        ax.set_title(f"{ladder}: {what}", fontsize=8)
        ax.set_xlabel(f"{unit} (dashed: the training distribution's most severe)", fontsize=7)
        ax.set_ylabel("ISE ratio to the adaptive inverse", fontsize=7)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(ladders) :]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=6)
    fig.suptitle("Out of distribution: ISE ratio against severity (IQM, 95 % CI)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def finite_board(board: Any) -> Any:
    """The board with every float finite (None where a statistic does not exist)."""
    if isinstance(board, dict):
        return {k: finite_board(v) for k, v in board.items()}
    if isinstance(board, list):
        return [finite_board(v) for v in board]
    if isinstance(board, float):
        return finite(board)
    return board
