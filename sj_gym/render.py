"""rgb_array rendering: the last 10 s of the rates against their references, and the six input signals.

Cheap enough to record an episode in real time at dt = 0.01 s: the static parts (labels,
legend, frames) are drawn once with matplotlib into a background; each frame is that
background with the traces rasterized by numpy (vertical spans between consecutive pixel
columns) and each panel's scale written in a 3x5 bitmap font. ``benchmarks/bench_render.py``
measures the time per frame.
"""

from __future__ import annotations

import numpy as np

from sj_gym.model import Prior

WIDTH, HEIGHT = 480, 400
LEFT, RIGHT, TOP = 70, 8, 22
PANEL_H, GAP = 78, 14
WINDOW_S = 10.0
X_COLOR, XM_COLOR = np.array([31, 119, 180], np.uint8), np.array([255, 127, 14], np.uint8)
V_COLORS = np.array([[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189], [140, 86, 75]], np.uint8)
_FONT = {  # 3x5 glyphs, rows top to bottom
    "0": "111101101101111", "1": "010110010010111", "2": "111001111100111", "3": "111001111001111",
    "4": "101101111001001", "5": "111100111001111", "6": "111100111101111", "7": "111001001001001",
    "8": "111101111101111", "9": "111101111001111", ".": "000000000000010", "-": "000000111000000",
    "+": "000010111010000", "e": "000111101110011", " ": "000000000000000",
}  # fmt: skip


def _panel_top(i: int) -> int:
    return TOP + i * (PANEL_H + GAP)


def _background(prior: Prior) -> np.ndarray:
    """Labels, legend and panel frames, drawn once with matplotlib (Agg)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(WIDTH / 100, HEIGHT / 100), dpi=100)
    canvas = FigureCanvasAgg(fig)
    labels = ("roll (deg/s)", "pitch (deg/s)", "yaw (deg/s)", f"v in [{prior.v_min:g}, {prior.v_max:g}] (log)")
    for i, text in enumerate(labels):
        y = 1 - (_panel_top(i) + PANEL_H / 2) / HEIGHT
        fig.text(4 / WIDTH, y, text.replace(" (", "\n("), fontsize=6.5, va="center")
    fig.text(LEFT / WIDTH, 1 - 14 / HEIGHT, "x", color=X_COLOR / 255, fontsize=7, weight="bold")
    fig.text((LEFT + 14) / WIDTH, 1 - 14 / HEIGHT, "x_m", color=XM_COLOR / 255, fontsize=7, weight="bold")
    fig.text(1 - 120 / WIDTH, 1 - 14 / HEIGHT, f"last {WINDOW_S:g} s, scale +-", fontsize=6.5)
    canvas.draw()
    img = np.asarray(canvas.buffer_rgba())[..., :3].copy()
    for i in range(4):
        top = _panel_top(i)
        img[top - 1, LEFT - 1 : WIDTH - RIGHT + 1] = 160
        img[top + PANEL_H, LEFT - 1 : WIDTH - RIGHT + 1] = 160
        img[top - 1 : top + PANEL_H + 1, LEFT - 1] = 160
        img[top - 1 : top + PANEL_H + 1, WIDTH - RIGHT] = 160
        if i < 3:
            img[top + PANEL_H // 2, LEFT : WIDTH - RIGHT : 3] = 200  # zero line
    return img


def _text(img: np.ndarray, text: str, x: int, y: int, scale: int = 2) -> None:
    for k, ch in enumerate(text):
        glyph = np.array([c == "1" for c in _FONT.get(ch, _FONT[" "])]).reshape(5, 3)
        block = np.kron(glyph, np.ones((scale, scale), bool))
        x0 = x + k * 4 * scale
        img[y : y + 5 * scale, x0 : x0 + 3 * scale][block] = 0


def _trace(img: np.ndarray, top: int, rows: np.ndarray, color: np.ndarray) -> None:
    """Draw a polyline given one pixel row per column (0 = panel top) into the panel at ``top``."""
    lo = np.minimum(rows, np.concatenate([rows[:1], rows[:-1]]))
    hi = np.maximum(rows, np.concatenate([rows[:1], rows[:-1]]))
    grid = np.arange(PANEL_H)[:, None]
    mask = (grid >= lo) & (grid <= hi)
    img[top : top + PANEL_H, LEFT : LEFT + len(rows)][mask] = color


def _nice(x: float) -> float:
    """The smallest of 1, 2, 5 x 10^k at or above x."""
    k = np.floor(np.log10(x))
    for m in (1.0, 2.0, 5.0, 10.0):
        if m * 10**k >= x:
            return float(m * 10**k)
    return float(10 ** (k + 1))


class RateRenderer:
    """Renders ``(t, x, x_m, v)`` histories into ``HEIGHT x WIDTH x 3`` uint8 frames."""

    def __init__(self, prior: Prior) -> None:
        self.prior = prior
        self.background = _background(prior)
        self.columns = WIDTH - LEFT - RIGHT

    def frame(self, w: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``w``: (n, 6) of (x, x_m) in time order over the window; ``v``: (n, 6). The newest sample is at the right edge."""
        img = self.background.copy()
        n = len(w)
        if n == 0:
            return img
        per_col = max(1, round(WINDOW_S / self.prior.dt)) / self.columns  # samples per pixel column
        idx = np.arange(self.columns)
        src = n - 1 - np.round((self.columns - 1 - idx) * per_col).astype(int)
        cols = idx[src >= 0]
        src = src[src >= 0]
        half = PANEL_H // 2 - 2
        for i in range(3):
            top = _panel_top(i)
            scale = _nice(max(float(np.abs(w[:, [i, 3 + i]]).max()), 0.01))
            for j, color in ((3 + i, XM_COLOR), (i, X_COLOR)):
                rows = PANEL_H // 2 - np.round(np.clip(w[src, j] / scale, -1, 1) * half).astype(int)
                _trace(img[:, cols[0] :], top, rows, color)
            _text(img, f"{scale:.3g}", WIDTH - RIGHT - 50, top + 3)
        top = _panel_top(3)
        lo, hi = np.log(self.prior.v_min), np.log(self.prior.v_max)
        for j in range(6):
            frac = np.clip((np.log(v[src, j]) - lo) / (hi - lo), 0, 1)
            rows = PANEL_H - 2 - np.round(frac * (PANEL_H - 4)).astype(int)
            _trace(img[:, cols[0] :], top, rows, V_COLORS[j])
        return img
