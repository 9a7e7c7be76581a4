"""Training callbacks: model selection on the validation episodes, with the learning curve (one CSV row per
evaluation, a line on stderr, a Ray report)."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback

from agents.learning.signals import signals_deferred


class LearningCurve:
    """The learning curve: one CSV row (timesteps, ISE, wall s) per evaluation, a line on stderr, a report."""

    def __init__(self, path: Path, log: bool = False, on_eval: Any = None) -> None:
        self.path = Path(path)
        self.log = log  # one line per evaluation on stderr (logs, CI, Ray workers: no progress bar there)
        self.on_eval = on_eval  # on_eval(timesteps, ise): e.g. a Ray Tune report
        self.start(0)

    def start(self, timesteps: int) -> None:
        """The clock and the step count the logged rate is measured from (training starts or resumes here)."""
        self._t0 = time.perf_counter()
        self._start_steps = timesteps

    def record(self, timesteps: int, ise: float) -> None:
        """Append one evaluation's row (and log it, and report it)."""
        wall = time.perf_counter() - self._t0
        new = not self.path.exists()
        with open(self.path, "a") as fh:
            if new:
                fh.write("timesteps,ise,wall_s\n")
            fh.write(f"{timesteps},{ise:.6g},{wall:.1f}\n")
        if self.log:
            rate = (timesteps - self._start_steps) / max(wall, 1e-9)
            print(f"steps {timesteps}  validation ISE {ise:.4g}  {rate:.0f} agent steps/s", file=sys.stderr, flush=True)
        if self.on_eval is not None:
            self.on_eval(timesteps, ise)


class ValidationCallback(BaseCallback):
    """Every ``eval_freq`` calls, fly the current policy (deterministic, full episodes, the env's own reward) on the
    validation episodes (:func:`sj_gym.suites.validation_suite`: randomized jets at seeds 3 * 10**8 + i, never a test
    episode) in one batch, exactly as the benchmark flies a policy; keep the best by mean charged ISE as
    ``best_model.zip``, and append (timesteps, validation ISE, wall s) to the learning curve."""

    def __init__(
        self, spec: Any, prior: Any, env_kwargs: dict[str, Any], run_dir: Path, eval_freq: int, log: bool = False,
        on_eval: Any = None, n_episodes: int | None = None,
    ) -> None:  # fmt: skip
        super().__init__()
        from sj_gym.suites import N_VALIDATION, validation_suite

        self.spec, self.prior, self.run_dir, self.eval_freq = spec, prior, Path(run_dir), max(1, int(eval_freq))
        self.suite = validation_suite(n_episodes or N_VALIDATION, overrides=env_kwargs)
        self.curve = LearningCurve(self.run_dir / "learning_curve.csv", log=log, on_eval=on_eval)
        self.best = float("inf")

    def _init_callback(self) -> None:
        from agents.benchmark.runner import suite_batch

        self.venv, self.seeds, self.options = suite_batch(self.suite)
        self.curve.start(self.num_timesteps)
        rows = (
            (self.run_dir / "learning_curve.csv").read_text().splitlines()[1:]
            if (self.run_dir / "learning_curve.csv").exists()
            else []
        )
        self.best = min((float(r.split(",")[1]) for r in rows), default=float("inf"))  # a resumed run keeps its best

    def validation_ise(self) -> float:
        from stable_baselines3.common.vec_env import VecNormalize

        from agents.benchmark.runner import batch_metrics, run_batch
        from agents.learning.policy import PolicyController

        env = self.model.get_env()
        ctrl = PolicyController.from_model(self.model, self.spec, self.venv, "validation",
                                           env if isinstance(env, VecNormalize) else None, self.prior)  # fmt: skip
        records = run_batch(self.venv, self.seeds, self.options, ctrl)
        ises = [m["ise_charged"] for m in batch_metrics(self.suite, records, ctrl.name)]  # each row's own diagnostics
        return float(sum(ises) / len(ises))

    def _on_step(self) -> bool:
        if self.n_calls % self.eval_freq != 0:
            return True
        ise = self.validation_ise()
        if ise < self.best:
            self.best = ise
            with signals_deferred():  # an interrupt waits for the best model's files
                self._save_best()
        self.curve.record(self.num_timesteps, ise)
        return True

    def _save_best(self) -> None:
        """best_model.zip (and its VecNormalize statistics), each via a temporary file and a rename."""
        tmp = self.run_dir / ".best_model.tmp.zip"
        self.model.save(str(tmp))
        env = self.model.get_env()
        if hasattr(env, "obs_rms"):  # VecNormalize: the statistics this policy was validated with, saved beside it
            stats = self.run_dir / ".best_vecnormalize.tmp.pkl"
            env.save(str(stats))
            os.replace(stats, self.run_dir / "best_vecnormalize.pkl")
        os.replace(tmp, self.run_dir / "best_model.zip")


class Checkpoints(CheckpointCallback):
    """SB3's checkpoints, each written whole: an interrupt waits until the model and its statistics are saved."""

    def _on_step(self) -> bool:
        with signals_deferred():
            return super()._on_step()
