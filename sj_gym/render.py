"""rgb_array rendering: recent rates against their references, and the six input signals (matplotlib Agg)."""

from __future__ import annotations

from typing import Any

import numpy as np

from sj_gym.model import Prior

_AXES = ("roll", "pitch", "yaw")


def render_rates(fig: Any, history: list[tuple[float, np.ndarray, np.ndarray]], prior: Prior) -> tuple[Any, np.ndarray]:
    """Draw the last seconds of (t, w, v) into ``fig`` (created on first use); return (fig, HxWx3 uint8)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if fig is None:
        fig = Figure(figsize=(6.4, 4.8), dpi=80)
        FigureCanvasAgg(fig)
    fig.clear()
    axes = fig.subplots(4, 1, sharex=True)
    if history:
        t = np.array([h[0] for h in history])
        w = np.array([h[1] for h in history])
        v = np.array([h[2] for h in history])
        for i, ax in enumerate(axes[:3]):
            ax.plot(t, w[:, i], label="x")
            ax.plot(t, w[:, 3 + i], "--", label="x_m")
            ax.set_ylabel(f"{_AXES[i]} deg/s", fontsize=7)
        axes[0].legend(fontsize=6, loc="upper right")
        axes[3].plot(t, v)
        axes[3].set_ylim(prior.v_min * 0.9, prior.v_max * 1.1)
        axes[3].set_yscale("log")
        axes[3].set_ylabel("v", fontsize=7)
    axes[3].set_xlabel("t (s)", fontsize=7)
    for ax in axes:
        ax.tick_params(labelsize=6)
    fig.tight_layout()
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    return fig, img


def close_figure(fig: Any) -> None:
    fig.clear()
