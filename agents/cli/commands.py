"""The two commands, as functions: ``train.py`` and ``evaluate.py`` in a checkout, ``sj-gym-train`` and
``sj-gym-evaluate`` from an installed wheel (``[project.scripts]``). Each parses its typed config
(:mod:`agents.config`) and makes one call into the library."""

from __future__ import annotations

import dataclasses
import json
import shlex
import sys
from typing import Any

from agents.config import (
    EvalConfig,
    RobustnessConfig,
    SuiteConfig,
    SweepConfig,
    TrainConfig,
    flags_of,
    parse_command,
    reject_inapplicable,
)
from agents.errors import InputError

TRAIN_COMMANDS = (SweepConfig, TrainConfig)  # train.py: a sweep's flags hold a run's
EVALUATE_COMMANDS = (EvalConfig, SuiteConfig, RobustnessConfig)
TRAIN_HELP = "Train a registered learned contender (--algo) on a registered sj_gym env, then compare it with the paper's \
controller; or, with --seeds / --tune, a sweep of such runs on Ray Tune."
EVALUATE_HELP = "Evaluate controllers on the same seeded episodes of an sj_gym env; or, with --suite, score them on the \
frozen benchmark suites, paired per episode against the adaptive inverse; or, with --sweep, robustness sweeps."


def run_cli(main: Any, argv: list[str] | None = None) -> int:
    """Call ``main(argv)``; bad input (a flag, a file, a spec: :class:`~agents.errors.InputError` and its kinds, sj_gym's
    validation errors, gymnasium's, a missing file or package) becomes one ``error: ...`` line and exit status 2.
    Anything else is a bug and keeps its traceback."""
    from gymnasium.error import Error as GymError

    from sj_gym._validation import SJGymTypeError, SJGymValueError

    user_errors = (InputError, SJGymValueError, SJGymTypeError, GymError, FileNotFoundError, ImportError, json.JSONDecodeError)
    try:
        main(argv)
    except user_errors as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


def train_helps() -> dict[str, str]:
    """``--algo``'s help from the algorithm registry (every registered algorithm, its learner, its extra), and
    ``--hp-overrides``' from the hyperparameter schema (every key)."""
    from agents.learning.algorithms import ALGORITHMS
    from agents.learning.hyperparams import learner_keys, own_keys, term_keys

    field = {f.name: f.metadata["help"] for f in dataclasses.fields(SweepConfig)}
    algos = "; ".join(f"{a.name} ({a.card}{'' if a.extra == 'train' else f', the {a.extra} extra'})" for a in ALGORITHMS.values())
    # the schema's keys (docs/contenders.md: the table with their kinds)
    keys = ", ".join([*own_keys(), *learner_keys(), *term_keys()])
    return {"algo": f"one of: {algos}", "hp_overrides": f"{field['hp_overrides']}. Keys: {keys}"}


def evaluate_helps() -> dict[str, str]:
    """``--controllers`` and ``--suite``'s help from their registries (controllers, suites)."""
    from agents.controllers.registry import CONTROLLERS
    from sj_gym.suites import group

    field = {f.name: f.metadata["help"] for f in dataclasses.fields(flags_of(EVALUATE_COMMANDS, "EvaluateFlags"))}
    named = "; ".join(f"{e.name}{'RUN_DIR_OR_MODEL' if e.kind == 'policy' else ''} ({e.summary})" for e in CONTROLLERS.values())
    suites = f"'all' = {', '.join(group('in'))}; 'ood' = {', '.join(group('ood'))}; 'everything'"
    return {
        "controllers": f"{field['controllers']}. Registered: {named}",
        "suite": f"{field['suite']}. Suites: {suites}",
    }


def train_main(argv: list[str] | None = None) -> None:
    """One training run (:func:`agents.learning.training.train`), or a sweep with ``--seeds`` / ``--tune``."""
    cfg = parse_command(TRAIN_COMMANDS, _train_command, argv, TRAIN_HELP, train_helps())
    if isinstance(cfg, SweepConfig):
        from agents.learning.tuning import sweep_main

        sweep_main(cfg)
    else:
        from agents.learning.training import train

        train(cfg)


def _train_command(flags: Any) -> type:
    return SweepConfig if flags.seeds or flags.tune else TrainConfig


def evaluate_main(argv: list[str] | None = None, prog: str = "python evaluate.py") -> None:
    """The plain evaluation, the suites (``--suite``) or the robustness sweeps (``--sweep``)."""
    cfg = parse_command(EVALUATE_COMMANDS, _evaluate_command, argv, EVALUATE_HELP, evaluate_helps())
    if isinstance(cfg, SuiteConfig):
        from agents.benchmark.scoring import run_benchmark

        command = f"{prog} " + shlex.join(sys.argv[1:] if argv is None else argv)
        run_benchmark(cfg.suite, cfg.controllers, cfg.out, batch=cfg.batch, figures=cfg.figures, command=command, jobs=cfg.jobs)
    elif isinstance(cfg, RobustnessConfig):
        from agents.benchmark.robustness import run_sweeps

        if cfg.sweep == "mismatch":
            reject_inapplicable(cfg, ("sweep_scales",), "to --sweep mismatch (it scales the jets, not the disturbance)")
        run_sweeps(cfg)
    else:
        from agents.benchmark.evaluation import evaluate

        evaluate(cfg)


def _evaluate_command(flags: Any) -> type:
    if flags.suite != "none" and flags.sweep != "none":
        raise InputError("--suite and --sweep: expected one of them, got both")
    return SuiteConfig if flags.suite != "none" else RobustnessConfig if flags.sweep != "none" else EvalConfig


def train_entry() -> int:
    return run_cli(train_main)


def evaluate_entry() -> int:
    return run_cli(lambda argv: evaluate_main(argv, prog="sj-gym-evaluate"))
