"""Every figure: the paper's Figs. 9-15 from episode records, and the leaderboard's (performance profiles, the
ISE-effort Pareto plot, a fault response, learning curves, severity ladders); matplotlib, Agg, atomic writes."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from agents.benchmark.episodes import AXES, EpisodeRecord
from agents.benchmark.runner import BoardRow, SuiteResult
from agents.benchmark.statistics import paired_ratio
from sj_gym.suites import FAULT_SUITES

# (file stem, paper figure, what it shows)
FIGURES = {
    "tracking_errors": ("Fig. 9 / Fig. 14", "state tracking errors e = x - x_m"),
    "desired_control": ("Fig. 10", "desired control signals u_d"),
    "input_signals": ("Fig. 11", "input signals v"),
    "control_errors": ("Fig. 12 / Fig. 15", "control errors u - u_d"),
    "weighted_control_errors": ("Fig. 13", "weighted control error B (u - u_d)"),
    "parameter_estimates": ("Sec. VII (text)", "parameter estimates against truth"),
}


def _figure(nrows: int, title: str):  # noqa: ANN202 - matplotlib types
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 1.9 * nrows + 0.6), dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, 1, sharex=True, squeeze=False)[:, 0]
    fig.suptitle(title, fontsize=10)
    return fig, axes


def _save(fig, path: Path) -> None:  # noqa: ANN001
    fig.tight_layout()
    fd, tmp = tempfile.mkstemp(suffix=".png", dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, format="png")
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def paper_figures(records: dict[str, EpisodeRecord], B: np.ndarray, out_dir: Path, env_label: str) -> list[Path]:
    """Write the paper-style figures for one episode per controller; return the paths written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    suffix = env_label.replace("/", "_")

    def save(fig, stem: str) -> None:  # noqa: ANN001
        path = out_dir / f"{stem}_{suffix}.png"
        _save(fig, path)
        written.append(path)

    fig, axes = _figure(3, f"{FIGURES['tracking_errors'][0]}: {FIGURES['tracking_errors'][1]} ({env_label})")
    for name, rec in records.items():
        for i, ax in enumerate(axes):
            ax.plot(rec.t, rec.e[:, i], lw=0.8, label=name)
    for i, ax in enumerate(axes):
        ax.set_ylabel(f"e {AXES[i]} (deg/s)", fontsize=8)
    axes[0].legend(fontsize=7, ncol=2)
    axes[-1].set_xlabel("t (s)")
    save(fig, "tracking_errors")

    with_ud = {n: r for n, r in records.items() if r.ud is not None}
    main = records.get("adaptive-inverse") or next(iter(with_ud.values()), None)
    if main is not None and main.ud is not None:
        for stem, series, ylabel in (
            ("desired_control", main.ud, "u_d (deg)"),
            ("input_signals", main.v, "v"),
            ("control_errors", main.u - main.ud, "u - u_d (deg)"),
        ):
            fig, axes = _figure(1, f"{FIGURES[stem][0]}: {FIGURES[stem][1]}, adaptive inverse ({env_label})")
            for i in range(series.shape[1]):
                axes[0].plot(main.t, series[:, i], lw=0.8, label=f"array {i + 1}")
            axes[0].set_ylabel(ylabel)
            axes[0].legend(fontsize=7, ncol=3)
            axes[0].set_xlabel("t (s)")
            save(fig, stem)

        fig, axes = _figure(3, f"{FIGURES['weighted_control_errors'][0]}: {FIGURES['weighted_control_errors'][1]} ({env_label})")
        for name, rec in with_ud.items():
            w = (rec.u - rec.ud) @ B.T
            for i, ax in enumerate(axes):
                ax.plot(rec.t, w[:, i], lw=0.8, label=name)
        for i, ax in enumerate(axes):
            ax.set_ylabel(f"{AXES[i]} (deg/s^2)", fontsize=8)
        axes[0].legend(fontsize=7, ncol=2)
        axes[-1].set_xlabel("t (s)")
        save(fig, "weighted_control_errors")

    adaptive = records.get("adaptive-inverse")
    if adaptive is not None and adaptive.estimates:
        names = list(adaptive.estimates)
        fig, axes = _figure(len(names), f"parameter estimates (solid) against truth (dashed), adaptive inverse ({env_label})")
        for ax, k in zip(axes, names, strict=True):
            est = adaptive.estimates[k]
            true = np.asarray(getattr(adaptive.truth, k))
            for i in range(est.shape[1]):
                (line,) = ax.plot(adaptive.t, est[:, i], lw=0.8, label=f"{i + 1}")
                ax.axhline(true[i], ls="--", lw=0.6, color=line.get_color())
            ax.set_ylabel(k)
        axes[0].legend(fontsize=7, ncol=6)
        axes[-1].set_xlabel("t (s)")
        save(fig, "parameter_estimates")
    return written


def bar_plot(table: dict[str, dict[str, float]], path: Path, xlabel: str, title: str) -> Path:
    """Grouped lines: ISE (log) against a swept quantity, one line per controller. ``table[controller][x] = ise``."""
    fig, axes = _figure(1, title)
    ax = axes[0]
    for name, row in table.items():
        xs = sorted(row, key=float)
        ax.plot([float(x) for x in xs], [row[x] for x in xs], marker="o", label=name)
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("ISE")
    ax.legend(fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    _save(fig, path)
    return path


# ---- the leaderboard's figures


def leaderboard_figures(board: dict[str, Any], results: list[SuiteResult], specs: list[BoardRow], out: Path) -> list[Path]:
    """performance_profile.png, pareto.png, (with a fault suite) fault_response.png and (with out-of-distribution
    ladders) severity.png under ``out``; the first two over the in-distribution suites only."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
        written.append(_profile_figure(pooled, labels, colors, out / "performance_profile.png"))
    written.append(_pareto_figure(board, results, labels, colors, out / "pareto.png"))
    damage = [r for r in results if r.suite.name in FAULT_SUITES]
    if damage:
        written.append(_fault_figure(damage[0], labels, colors, out / "fault_response.png"))
    return written


def _profile_figure(pooled: list[SuiteResult], labels: list[str], colors: dict, path: Path) -> Path:
    """Performance profiles of the paired ISE ratio, the multi-episode suites pooled, with their CIs."""
    import matplotlib.pyplot as plt

    from agents.benchmark.statistics import performance_profile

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
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _pareto_figure(board: dict[str, Any], results: list[SuiteResult], labels: list[str], colors: dict, path: Path) -> Path:
    """IQM ISE against median control effort per suite, the Pareto front outlined."""
    import matplotlib.pyplot as plt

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
    return _save_grid(fig, axes, n, "ISE against control effort (outlined: Pareto front)", path)


def _fault_figure(res: SuiteResult, labels: list[str], colors: dict, path: Path) -> Path:
    """||e(t)|| of each controller on a fault suite's first episode, the fault time marked."""
    import matplotlib.pyplot as plt

    t_fault = res.suite.episodes[0].fault_time
    fig, ax = plt.subplots(figsize=(8, 4))
    for lab in labels:
        rec = res.examples.get(lab)  # none for shipped scores (no trajectory is shipped)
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
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run_directory(run: str) -> Path | None:
    """The directory of a learned run's controller name (``policy:DIR``, ``ppo:DIR``), or None."""
    kind, _, path = run.partition(":")
    p = Path(path)
    return p if kind in ("policy", "ppo") and p.is_dir() else None


def learning_curves_figure(specs: list[BoardRow], colors: dict, path: Path) -> Path | None:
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
    return _save_grid(fig, axes, len(ladders), "Out of distribution: ISE ratio against severity (IQM, 95 % CI)", path)


def _save_grid(fig, axes, used: int, title: str, path: Path) -> Path:  # noqa: ANN001 - matplotlib types
    """A grid of panels finished alike: the unused panels hidden, the legend on the first, the title, saved, closed."""
    import matplotlib.pyplot as plt

    for ax in list(axes.flat)[used:]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=6)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def frontier_figure(points: list[Any], ladder: tuple[float, ...], path: Path) -> Path:
    """ISE against actuator budget (:mod:`agents.benchmark.frontier`): each point a controller, the step line of each
    family's best ISE within each budget, the ladder's budgets dotted; log axes."""
    fig, (ax,) = _figure(1, "ISE against actuator budget (worst in-distribution suite, paired IQM ratios)")
    fig.set_size_inches(8, 5)
    styles = {"learned": ("tab:red", "o"), "classical": ("tab:blue", "s"), "oracle": ("0.5", "^")}
    seeds = [p for p in points if p.family == "seed"]
    ax.scatter([p.budget for p in seeds], [p.ise for p in seeds], c="tab:red", s=6, alpha=0.25, zorder=2,
               label="one seed of a learned row")  # fmt: skip
    top = max(p.budget for p in points) * 1.3
    for fam, (color, marker) in styles.items():
        mine = [p for p in points if p.family == fam]
        ax.scatter([p.budget for p in mine], [p.ise for p in mine], c=color, marker=marker, s=28, label=fam, zorder=3)
        for p in mine:
            ax.annotate(p.label, (p.budget, p.ise), fontsize=6, xytext=(3, 2), textcoords="offset points")
        if fam != "oracle":
            xs = sorted({p.budget for p in mine} | {top})
            best = [min((p.ise for p in mine if p.budget <= x), default=np.nan) for x in xs]
            ax.step(xs, best, where="post", color=color, lw=1, alpha=0.7)
    for b in ladder:
        ax.axvline(b, color="0.8", ls=":", lw=0.8, zorder=0)
    ax.set(xscale="log", yscale="log", xlabel="budget: max(effort, jet rate) ratio to the adaptive inverse",
           ylabel="ISE ratio to the adaptive inverse")  # fmt: skip
    ax.legend(fontsize=7, loc="upper right")
    _save(fig, path)
    return path
