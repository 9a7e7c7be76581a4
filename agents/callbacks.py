"""The learning-curve callback of a training run: one CSV row per evaluation (and a line on stderr, a Ray report)."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback


class LearningCurve(BaseCallback):
    """EvalCallback's ``callback_after_eval``: append (timesteps, ISE, wall s) of each evaluation to a CSV.

    The eval env's return is -ISE (unnormalized rewards, full scenario), so this is the
    paper-scenario learning curve.
    """

    def __init__(self, path: Path, log: bool = False, on_eval: Any = None) -> None:
        super().__init__()
        self.path = Path(path)
        self.log = log  # one line per evaluation on stderr (logs, CI, Ray workers: no progress bar there)
        self.on_eval = on_eval  # on_eval(timesteps, ise): e.g. a Ray Tune report

    def _init_callback(self) -> None:
        self._t0 = time.perf_counter()
        self._start_steps = self.num_timesteps

    def _on_step(self) -> bool:
        ise = -float(self.parent.last_mean_reward)
        wall = time.perf_counter() - self._t0
        new = not self.path.exists()
        with open(self.path, "a") as fh:
            if new:
                fh.write("timesteps,ise,wall_s\n")
            fh.write(f"{self.num_timesteps},{ise:.6g},{wall:.1f}\n")
        if self.log:
            rate = (self.num_timesteps - self._start_steps) / max(wall, 1e-9)
            print(f"steps {self.num_timesteps}  eval ISE {ise:.4g}  {rate:.0f} agent steps/s", file=sys.stderr, flush=True)
        if self.on_eval is not None:
            self.on_eval(self.num_timesteps, ise)
        return True
