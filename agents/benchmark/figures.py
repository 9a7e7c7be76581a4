"""Figures reproducing the paper's Figs. 9-15 from episode records (matplotlib, Agg, atomic writes)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from agents.benchmark.episodes import AXES, EpisodeRecord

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
