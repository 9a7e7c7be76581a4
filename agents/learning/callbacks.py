"""Training callbacks: model selection on the validation episodes, with the learning curve (one CSV row per
evaluation, a line on stderr, a Ray report)."""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback

from agents.learning.signals import signals_deferred


class LearningCurve:
    """The learning curve: one CSV row (timesteps, ISE, wall s, and ``columns``) per evaluation, a line on stderr, a
    report."""

    def __init__(self, path: Path, log: bool = False, on_eval: Any = None, columns: tuple[str, ...] = ()) -> None:
        self.path = Path(path)
        self.log = log  # one line per evaluation on stderr (logs, CI, Ray workers: no progress bar there)
        self.on_eval = on_eval  # on_eval(timesteps, ise): e.g. a Ray Tune report
        self.columns = columns
        self.start(0)

    def start(self, timesteps: int) -> None:
        """The clock and the step count the logged rate is measured from (training starts or resumes here)."""
        self._t0 = time.perf_counter()
        self._start_steps = timesteps

    def rows(self) -> list[dict[str, float]]:
        """The rows written so far (a resumed run's), as numbers."""
        if not self.path.exists():
            return []
        head, *lines = self.path.read_text().splitlines()
        names = head.split(",")
        return [dict(zip(names, map(float, line.split(",")), strict=True)) for line in lines]

    def record(self, timesteps: int, ise: float, extra: tuple[float, ...] = (), wall: float | None = None) -> None:
        """Append one evaluation's row (and log it, and report it); ``extra``: the values of ``columns``; ``wall``: the
        seconds to count (default: since :meth:`start`, the validations included)."""
        wall = time.perf_counter() - self._t0 if wall is None else wall
        new = not self.path.exists()
        with open(self.path, "a") as fh:
            if new:
                fh.write(",".join(("timesteps", "ise", "wall_s", *self.columns)) + "\n")
            fh.write(",".join((str(timesteps), f"{ise:.6g}", f"{wall:.1f}", *(f"{x:.6g}" for x in extra))) + "\n")
        if self.log:
            rate = (timesteps - self._start_steps) / max(wall, 1e-9)
            more = "".join(f"  {c} {x:.3g}" for c, x in zip(self.columns, extra, strict=True))
            print(f"steps {timesteps}  validation ISE {ise:.4g}{more}  {rate:.0f} agent steps/s", file=sys.stderr, flush=True)
        if self.on_eval is not None:
            self.on_eval(timesteps, ise)


BUDGET_COLUMNS = ("effort_ratio", "jet_ratio", "out")  # a budgeted run's learning-curve columns (agents.learning.budget):
# the worst validation condition's paired IQM ratios, and the validation episodes out of the envelope (all conditions)


def _spend(metrics: list[dict[str, Any]]) -> np.ndarray:
    """``(episodes, 2)``: each episode's control effort and jet rate (the benchmark's ``smoothness_u``)."""
    return np.array([[m["control_effort"], m["smoothness_u"]] for m in metrics])


def selection_rank(ise: float, spend: tuple[float, ...], budget: float) -> tuple[int, float]:
    """Model selection's order, lower is better: without a budget, the ISE. At one (``spend``: the effort and jet-rate
    ratios, and the episodes out of the envelope): (0, ISE) within the budget with every validation episode inside
    the envelope; (1, the larger ratio) over the budget but inside; (2, ISE) when an episode left it (its effort and
    jet rate then cover a shorter flight: within the budget by leaving, not by flying)."""
    if not spend:
        return (0, ise)
    if len(spend) > 2 and spend[2] > 0:
        return (2, ise)
    return (0, ise) if max(spend[:2]) <= budget else (1, max(spend[:2]))


def selected(curve: Path, budget: float = 0.0) -> dict[str, float] | None:
    """The learning-curve row model selection kept (``best_model.zip``'s), or None before the first evaluation."""
    rows = LearningCurve(curve).rows()
    cols = BUDGET_COLUMNS if budget > 0 else ()
    return min(rows, key=lambda r: selection_rank(r["ise"], tuple(r[c] for c in cols if c in r), budget), default=None)


class ValidationFlights:
    """Named validation suites flown in as few batches as their episodes allow (one per shared setting: gyro noise,
    lag), each distinct episode once; :meth:`fly` gives each suite's metrics in its own episode order."""

    def __init__(self, suites: dict[str, Any]) -> None:
        import json

        from agents.benchmark.runner import BATCHED_KEYS, suite_batch
        from sj_gym.suites import Suite

        groups: dict[str, list[Any]] = {}
        seen: dict[str, tuple[int, int]] = {}
        self.where: dict[str, list[tuple[int, int]]] = {}
        for name, suite in suites.items():
            self.where[name] = []
            for ep in suite.episodes:
                key = json.dumps([ep.env_id, ep.seed, ep.overrides], sort_keys=True)
                if key not in seen:
                    shared = {k: v for k, v in ep.overrides.items() if k not in BATCHED_KEYS}
                    gkey = json.dumps([ep.env_id, shared], sort_keys=True)
                    group = groups.setdefault(gkey, [])
                    seen[key] = (list(groups).index(gkey), len(group))
                    group.append(ep)
                self.where[name].append(seen[key])
        self.suites = [
            Suite(f"validation-batch-{i}", 1, "validation episodes", tuple(eps)) for i, eps in enumerate(groups.values())
        ]
        self.batches = [suite_batch(suite) for suite in self.suites]

    def fly(self, make: Any) -> dict[str, list[dict[str, Any]]]:
        """The controller ``make(venv)`` on every batch; each named suite's episode metrics."""
        from agents.benchmark.runner import batch_metrics, run_batch

        flown = []
        for suite, (venv, seeds, options) in zip(self.suites, self.batches, strict=True):
            ctrl = make(venv)
            flown.append(batch_metrics(suite, run_batch(venv, seeds, options, ctrl), ctrl.name))  # each row's own diagnostics
        return {name: [flown[g][r] for g, r in rows] for name, rows in self.where.items()}


def validation_flights(suite: Any, env_kwargs: dict[str, Any], budget: float) -> tuple[ValidationFlights, dict[str, Any]]:
    """The flights of a run's validation: its validation episodes and, at a budget, every validation condition
    (:func:`sj_gym.suites.validation_conditions`, with the run's env overrides), with the adaptive inverse's effort
    and jet rate on each condition's episodes (flown once)."""
    named = {"validation": suite}
    if budget <= 0:
        return ValidationFlights(named), {}
    from agents.controllers import make_controller
    from sj_gym.suites import Episode, validation_conditions

    for name, cond in validation_conditions(len(suite.episodes)).items():
        eps = tuple(Episode(e.env_id, e.seed, {**e.overrides, **env_kwargs}) for e in cond.episodes)
        named[name] = dataclasses.replace(cond, episodes=eps)
    flights = ValidationFlights(named)
    flown = flights.fly(lambda venv: make_controller("adaptive-inverse", venv))
    return flights, {name: _spend(ms) for name, ms in flown.items() if name != "validation"}


def fly_validation(
    model: Any, spec: Any, prior: Any, vecnormalize: Any, flights: ValidationFlights, inverse: dict[str, Any]
) -> tuple[float, tuple[float, ...]]:
    """``model`` (deterministic) on the flights: the mean charged ISE of the validation episodes and, at a budget
    (``inverse`` not empty), the worst condition's paired IQM effort and jet-rate ratios and the episodes out of the
    envelope under every condition."""
    from agents.benchmark.statistics import iqm
    from agents.learning.policy import PolicyController

    flown = flights.fly(lambda venv: PolicyController.from_model(model, spec, venv, "validation", vecnormalize, prior))
    ms = flown["validation"]
    ise = float(sum(m["ise_charged"] for m in ms) / len(ms))
    if not inverse:
        return ise, ()
    worst, out = np.zeros(2), 0
    for name, spent in inverse.items():
        ratios = _spend(flown[name]) / np.maximum(spent, 1e-300)
        worst = np.maximum(worst, [iqm(ratios[:, j]) for j in range(2)])
        out += sum(bool(m["terminated"]) for m in flown[name])
    return ise, (*(float(w) for w in worst), float(out))


class ValidationCallback(BaseCallback):
    """Every ``eval_freq`` calls, fly the current policy (deterministic, full episodes, the env's own reward) on the
    validation episodes (:func:`sj_gym.suites.validation_suite`: randomized jets at seeds 3 * 10**8 + i, never a test
    episode) in one batch, exactly as the benchmark flies a policy; keep the best as ``best_model.zip``, and append
    (timesteps, validation ISE, wall s) to the learning curve.

    The best: the lowest mean charged ISE; at a ``budget`` (:mod:`agents.learning.budget`), the lowest among the
    evaluations whose paired IQM effort and jet-rate ratios to the adaptive inverse are at most the budget under every
    validation condition (:func:`sj_gym.suites.validation_conditions`: clean, each fault suite's faults, gyro noise,
    lag; the same episodes for both; the curve's ``effort_ratio`` and ``jet_ratio``: the worst condition's) with no
    validation episode out of the envelope (``out``); while none is, the one whose larger ratio is lowest among those
    inside it (:func:`selection_rank`)."""

    def __init__(
        self, spec: Any, prior: Any, env_kwargs: dict[str, Any], run_dir: Path, eval_freq: int, log: bool = False,
        on_eval: Any = None, n_episodes: int | None = None, on_ratios: Any = None,
    ) -> None:  # fmt: skip
        super().__init__()
        self.on_ratios = on_ratios  # on_ratios(ratios) after each validation at a budget: the multipliers' dual step
        from sj_gym.suites import N_VALIDATION, validation_suite

        self.spec, self.prior, self.run_dir, self.eval_freq = spec, prior, Path(run_dir), max(1, int(eval_freq))
        self.suite = validation_suite(n_episodes or N_VALIDATION, overrides=env_kwargs)
        self.budget, self.env_kwargs = float(getattr(spec, "budget", 0.0)), dict(env_kwargs)
        columns = BUDGET_COLUMNS if self.budget > 0 else ()
        self.curve = LearningCurve(self.run_dir / "learning_curve.csv", log=log, on_eval=on_eval, columns=columns)
        self.best: tuple[int, float] = (2, float("inf"))

    def rank(self, ise: float, spend: tuple[float, ...] = ()) -> tuple[int, float]:
        return selection_rank(ise, spend, self.budget)

    def _init_callback(self) -> None:
        self.flights, self.inverse = validation_flights(self.suite, self.env_kwargs, self.budget)
        self.curve.start(self.num_timesteps)
        cols = self.curve.columns
        self.best = min(
            (self.rank(r["ise"], tuple(r[c] for c in cols if c in r)) for r in self.curve.rows()), default=(2, float("inf"))
        )

    def validation(self) -> tuple[float, tuple[float, ...]]:
        """The mean charged ISE over the validation episodes and, at a budget, the worst validation condition's paired
        IQM effort and jet-rate ratios and the episodes out of the envelope under every condition."""
        from stable_baselines3.common.vec_env import VecNormalize

        env = self.model.get_env()
        return fly_validation(self.model, self.spec, self.prior, env if isinstance(env, VecNormalize) else None,
                              self.flights, self.inverse)  # fmt: skip

    def validation_ise(self) -> float:
        return self.validation()[0]

    def _on_step(self) -> bool:
        if self.n_calls % self.eval_freq != 0:
            return True
        ise, spend = self.validation()
        rank = self.rank(ise, spend)
        if rank < self.best:
            self.best = rank
            with signals_deferred():  # an interrupt waits for the best model's files
                self._save_best()
        self.curve.record(self.num_timesteps, ise, spend)
        if spend and self.on_ratios is not None:
            self.on_ratios(spend[:2])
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


def reselect(run_dir: Path) -> dict[str, Any]:
    """Model selection again, under :func:`selection_rank`, for a budgeted run whose learning curve has no ``out``
    column (trained before it): its evaluations in the rule's order with none out, each checkpoint (the model and the
    statistics saved at that evaluation's step) flown on the validation conditions until one stays inside the
    envelope; that one becomes ``best_model.zip`` (and its statistics), and ``reselection.json`` records every
    checkpoint flown. The curve is kept as it was written."""
    import json
    import pickle
    import shutil

    import sj_gym
    from agents.files import atomic_write_json
    from agents.learning.algorithms import algorithm
    from agents.learning.checkpoints import checkpoint_files
    from agents.learning.hyperparams import TrainingSpec
    from sj_gym.suites import N_VALIDATION, validation_suite

    run_dir = Path(run_dir)
    cfg = json.loads((run_dir / "config.json").read_text())
    spec = TrainingSpec.from_mapping(dict(cfg["hyperparams_resolved"]), str(run_dir / "config.json"))
    if spec.budget <= 0:
        raise ValueError(f"reselect: {run_dir} trained without a budget (budget {spec.budget}); expected budget > 0")
    env_kwargs = json.loads(cfg.get("env_kwargs", "{}"))
    prior = sj_gym.with_overrides(sj_gym.ENV_IDS[cfg["env_id"]], **{**env_kwargs, **spec.train_env_kwargs}).prior
    flights, inverse = validation_flights(validation_suite(N_VALIDATION, overrides=env_kwargs), env_kwargs, spec.budget)
    rows = sorted(LearningCurve(run_dir / "learning_curve.csv").rows(),
                  key=lambda r: selection_rank(r["ise"], (r["effort_ratio"], r["jet_ratio"]), spec.budget))  # fmt: skip
    learner, flown, chosen = algorithm(cfg.get("algo", "ppo")).learner_class(), [], None
    for r in rows:
        steps = int(r["timesteps"])
        ckpt, stats = checkpoint_files(run_dir / "checkpoints", steps)
        with open(stats, "rb") as fh:
            vn = pickle.load(fh)
        ise, spend = fly_validation(learner.load(ckpt, device="cpu"), spec, prior, vn, flights, inverse)
        flown.append({"timesteps": steps, "ise": ise, "effort_ratio": spend[0], "jet_ratio": spend[1], "out": spend[2]})
        if spend[2] == 0:
            chosen = (ckpt, stats, flown[-1])
            break
    if chosen is None:  # every one out: the lowest ISE
        best = min(flown, key=lambda f: f["ise"])
        chosen = (*checkpoint_files(run_dir / "checkpoints", best["timesteps"]), best)
    for src, name in ((chosen[0], "best_model.zip"), (chosen[1], "best_vecnormalize.pkl")):
        shutil.copyfile(src, run_dir / f".{name}.tmp")
        os.replace(run_dir / f".{name}.tmp", run_dir / name)
    record = {"rule": "agents.learning.callbacks.selection_rank", "chosen": chosen[2], "flown": flown}
    atomic_write_json(run_dir / "reselection.json", record)
    return record


def main(argv: list[str] | None = None) -> None:
    """``python -m agents.learning.callbacks reselect RUN_DIR...``: :func:`reselect` each run, one line each."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) < 2 or args[0] != "reselect":
        raise SystemExit("usage: python -m agents.learning.callbacks reselect RUN_DIR [RUN_DIR ...]")
    for run in args[1:]:
        c = reselect(Path(run))["chosen"]
        print(f"{run}: {c['timesteps']} steps, validation ISE {c['ise']:.4g}, effort {c['effort_ratio']:.4g}, "
              f"jet rate {c['jet_ratio']:.4g}, out {c['out']:g}")  # fmt: skip


if __name__ == "__main__":
    main()
