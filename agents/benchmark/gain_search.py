"""Tuning the adaptive inverse's gains and Lyapunov weights (:mod:`agents.controllers.tuned`) on validation episodes.

The search flies candidates on validation episodes only (:func:`sj_gym.suites.validation_conditions`: seeds
3 * 10**8 + i, disjoint from every suite and every training seed), under in-distribution suites' conditions: by
default (:data:`CONDITIONS`, the committed search's) clean, the noisy-sensors suite's gyro noise and the
lagged-actuators suite's lag; ``--conditions`` adds the jet-damage and array-failure suites' kinds of fault (drawn
from a validation stream). Each candidate is scored against the paper's
gains on the same episodes (paired): the objective is the largest of the per-condition geometric-mean ISE ratios,
plus a penalty wherever a condition's effort or smoothness ratio exceeds 1 or an episode leaves the envelope; so the
winner beats the paper's gains on ISE everywhere it was tuned without paying in effort or smoothness there.
Optuna's TPE sampler, seeded; every trial is recorded.

``python -m agents.benchmark.gain_search --trials 120 --write`` writes ``agents/controllers/tuned_gains.json``;
``--conditions`` with all five and ``--out benchmarks/results/gain_search_all_conditions.json`` is the search the docs
report beside it (the fault conditions included; ``docs/contenders.md``).
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from agents.files import atomic_write_json

N_EPISODES = 16
CONDITIONS = ("unknown-jets", "noisy-sensors", "lagged-actuators")  # the committed search's (tuned_gains.json)
RANGES = {"gamma1": (0.05, 400.0), "gamma2": (0.1, 80.0), "gamma3": (0.005, 20.0), "q": (1.0, 1000.0)}  # log-uniform
PENALTY = 10.0  # per unit of effort/smoothness ratio above 1, and per episode out of the envelope


def fly(
    gains: dict[str, Any] | None,
    n: int = N_EPISODES,
    conditions: tuple[str, ...] | None = None,
    suites: dict[str, Any] | None = None,
) -> dict[str, dict[str, np.ndarray]]:
    """Per condition (default: :data:`CONDITIONS`; any of :data:`sj_gym.suites.VALIDATION_CONDITIONS`), per validation
    episode: ISE, effort, smoothness and termination of the adaptive inverse at ``gains`` (None: the paper's), one
    batch each. ``suites``: other episodes by name in place of the validation conditions (tests: shorter ones)."""
    from agents.benchmark.runner import batch_metrics, run_batch, suite_batch
    from agents.controllers.adaptive_inverse import AdaptiveInverseController
    from agents.controllers.tuned import TunedAdaptiveInverseController

    out = {}
    for name in conditions if conditions is not None else (tuple(suites) if suites else CONDITIONS):
        suite = (suites or _conditions(n))[name]
        venv, seeds, options = suite_batch(suite)
        prior = venv.prior
        ctrl = AdaptiveInverseController(prior) if gains is None else TunedAdaptiveInverseController(prior, gains)
        records = run_batch(venv, seeds, options, ctrl)
        m = batch_metrics(suite, records, ctrl.name)
        out[name] = {
            "ise": np.array([x["ise_charged"] for x in m]),
            "effort": np.array([x["control_effort"] for x in m]),
            "smoothness": np.array([x["smoothness_u"] for x in m]),
            "terminated": np.array([x["terminated"] for x in m]),
        }
        venv.close()
    return out


@functools.cache
def _conditions(n: int) -> dict[str, Any]:
    from sj_gym.suites import validation_conditions

    return validation_conditions(n)


def paired_ratios(cand: dict[str, dict[str, np.ndarray]], base: dict[str, dict[str, np.ndarray]]) -> dict[str, dict[str, float]]:
    """Per condition and metric, the geometric mean over episodes of candidate / paper (the same episodes)."""
    return {
        v: {k: float(np.exp(np.mean(np.log(np.maximum(cand[v][k], 1e-12) / np.maximum(base[v][k], 1e-12)))))
            for k in ("ise", "effort", "smoothness")} | {"terminated": int(cand[v]["terminated"].sum())}
        for v in cand
    }  # fmt: skip


def objective(ratios: dict[str, dict[str, float]]) -> float:
    """The worst condition's ISE ratio, plus the penalties (see the module notes)."""
    worst = max(r["ise"] for r in ratios.values())
    excess = sum(max(0.0, r["effort"] - 1.0) + max(0.0, r["smoothness"] - 1.0) + r["terminated"] for r in ratios.values())
    return worst + PENALTY * excess


def search(trials: int, seed: int = 0, n: int = N_EPISODES, conditions: tuple[str, ...] = CONDITIONS) -> dict[str, Any]:
    """The Optuna study; returns the best gains with the record of every trial."""
    import optuna

    base = fly(None, n, conditions)
    rows = []

    def trial_fn(trial: Any) -> float:
        g = {k: trial.suggest_float(k, *RANGES[k], log=True) for k in ("gamma1", "gamma2", "gamma3")}
        g["q"] = [trial.suggest_float(f"q{i + 1}", *RANGES["q"], log=True) for i in range(3)]
        ratios = paired_ratios(fly(g, n, conditions), base)
        value = objective(ratios)
        rows.append({"trial": trial.number, "gains": g, "ratios": ratios, "objective": value})
        print(f"trial {trial.number}: objective {value:.4g}", file=sys.stderr, flush=True)
        return value

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(direction="minimize", sampler=optuna.samplers.TPESampler(seed=seed))
    study.enqueue_trial({"gamma1": 20.0, "gamma2": 4.0, "gamma3": 1.0, "q1": 10.0, "q2": 10.0, "q3": 10.0})  # the paper's
    start = time.perf_counter()
    study.optimize(trial_fn, n_trials=trials)
    best = min(rows, key=lambda r: r["objective"])
    return {
        "gains": best["gains"],
        "validation_ratios": best["ratios"],
        "objective": best["objective"],
        "search": {
            "sampler": f"optuna {optuna.__version__} TPESampler(seed={seed})",
            "trials": trials,
            "episodes_per_condition": n,
            "conditions": list(conditions),
            "objective": "max over conditions of the geometric-mean ISE ratio to the paper's gains, + "
            f"{PENALTY:g} x (effort and smoothness ratios above 1, episodes out of the envelope)",
            "ranges": RANGES,
            "wall_s": time.perf_counter() - start,
        },
        "trials": rows,
    }


def add_episode_args(p: argparse.ArgumentParser, out_help: str) -> None:
    """The options a tuner of the gains shares: the validation episodes per condition, the conditions, ``--out``."""
    from sj_gym.suites import VALIDATION_CONDITIONS

    p.add_argument("--episodes", type=int, default=N_EPISODES, help="validation episodes per condition")
    p.add_argument("--conditions", default=",".join(CONDITIONS),
                   help="comma-separated, of " + ", ".join(VALIDATION_CONDITIONS))  # fmt: skip
    p.add_argument("--out", default="", help=out_help)


def parse_conditions(p: argparse.ArgumentParser, text: str) -> tuple[str, ...]:
    """``--conditions``: distinct validation condition names, else the parser's error naming the flag."""
    from sj_gym.suites import VALIDATION_CONDITIONS

    conditions = tuple(c.strip() for c in text.split(",") if c.strip())
    unknown = [c for c in conditions if c not in VALIDATION_CONDITIONS]
    if unknown or not conditions or len(set(conditions)) != len(conditions):
        p.error(f"--conditions: expected distinct names of {list(VALIDATION_CONDITIONS)}, got {text!r}")
    return conditions


def write_record(out: str, result: dict[str, Any]) -> None:
    """``--out``: the whole record as JSON (nothing written without it)."""
    if out:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        atomic_write_json(Path(out), result)
        print(f"wrote {out}")


def main(argv: list[str] | None = None) -> None:
    from agents.controllers.tuned import TUNED_GAINS

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--trials", type=int, default=120)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--write", action="store_true", help=f"write {TUNED_GAINS.name} (else print only)")
    add_episode_args(p, "also write the whole record to this JSON file (e.g. "
                     "benchmarks/results/gain_search_all_conditions.json, which the docs' gain-search section reads)")  # fmt: skip
    args = p.parse_args(argv)
    if args.trials < 1 or args.episodes < 1:
        p.error(f"--trials and --episodes: expected >= 1, got {args.trials}, {args.episodes}")
    conditions = parse_conditions(p, args.conditions)
    result = search(args.trials, args.seed, args.episodes, conditions)
    print({k: result[k] for k in ("gains", "validation_ratios", "objective")})
    if args.write:
        atomic_write_json(TUNED_GAINS, result)
        print(f"wrote {TUNED_GAINS}")
    write_record(args.out, result)


if __name__ == "__main__":
    main()
