"""The typed configs of the scripts' commands (CleanRL's ``Args``): one dataclass per command, whose fields carry their
``--help``.

``train.py``: :class:`TrainConfig` (one run) or :class:`SweepConfig` (``--seeds`` / ``--tune``: a run's settings plus
the sweep's). ``evaluate.py``: :class:`EvalConfig` (the plain evaluation), :class:`SuiteConfig` (``--suite``) or
:class:`RobustnessConfig` (``--sweep``). A script parses the union of its commands' flags
(:func:`parse_command`), picks the command, and refuses any flag its config does not hold, so what applies to a
command is its fields, nothing else. They live in the library because the library runs them (a sweep builds a
:class:`TrainConfig` per trial).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

from agents.errors import InputError

T = TypeVar("T")


def arg(default: Any, help: str) -> Any:  # noqa: A002 - mirrors argparse
    """A dataclass field with its ``--help`` text."""
    return dataclasses.field(default=default, metadata={"help": help})


def _parse_bool(text: str) -> bool:
    low = text.lower()
    if low in ("1", "true", "yes", "on"):
        return True
    if low in ("0", "false", "no", "off"):
        return False
    raise argparse.ArgumentTypeError(f"expected a boolean (true/false), got {text!r}")


class _Parser(argparse.ArgumentParser):
    """argparse, but a bad argument is reported like every other CLI error: one ``error: ...`` line, exit 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise InputError(message)


def parse_config(
    cls: type[T], argv: list[str] | None = None, description: str | None = None, helps: dict[str, str] | None = None
) -> T:
    """Parse ``argv`` into an instance of dataclass ``cls``; every field becomes ``--field-name``. ``helps`` replaces a
    field's help text (the command line builds the lists of algorithms, controllers and suites from their registries,
    which sit above this module)."""
    unknown = sorted(set(helps or {}) - {f.name for f in dataclasses.fields(cls)})
    if unknown:
        raise ValueError(f"parse_config: helps expected fields of {cls.__name__}, got {unknown}")
    parser = _Parser(description=description or cls.__doc__, formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    types = {f.name: f.type for f in dataclasses.fields(cls)}
    for f in dataclasses.fields(cls):
        typ = types[f.name]
        typ = (
            typ
            if isinstance(typ, type)
            else {"int": int, "float": float, "str": str, "bool": bool}.get(str(typ).split(" ")[0], str)
        )
        kw: dict[str, Any] = {"default": f.default, "help": (helps or {}).get(f.name) or f.metadata.get("help", "")}
        kw["type"] = _parse_bool if typ is bool else typ
        if typ is bool:
            kw["nargs"] = "?"
            kw["const"] = True
        parser.add_argument("--" + f.name.replace("_", "-"), dest=f.name, **kw)
    ns = parser.parse_args(argv)
    return cls(**vars(ns))


def parse_json_object(text: str, flag: str = "--env-kwargs") -> dict[str, Any]:
    """A JSON object of keyword overrides (``--env-kwargs``, ``--hp-overrides``)."""
    try:
        kw = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{flag}: expected a JSON object, got {text!r} ({exc.msg})") from None
    if not isinstance(kw, dict):
        raise InputError(f"{flag}: expected a JSON object, got {type(kw).__name__}")
    return kw


def reject_inapplicable(cfg: Any, names: list[str] | tuple[str, ...], why: str) -> None:
    """An option that does not apply is an error, not ignored: fail if any of ``names`` differs from its default."""
    for f in dataclasses.fields(cfg):
        if f.name in names and getattr(cfg, f.name) != f.default:
            flag = "--" + f.name.replace("_", "-")
            raise InputError(f"{flag}: does not apply {why}; got {getattr(cfg, f.name)!r} (leave it at {f.default!r})")


def same_as(cls: type, name: str) -> Any:
    """Field ``name`` of dataclass ``cls`` again, its default and help, for another command that takes it."""
    f = cls.__dataclass_fields__[name]
    return dataclasses.field(default=f.default, metadata=f.metadata)


def flags_of(classes: tuple[type, ...], name: str) -> type:
    """One dataclass with every field of ``classes`` (first seen first): a script's flags, all its commands'. A field
    that two commands share must have one default and one help."""
    seen: dict[str, dataclasses.Field] = {}
    for cls in classes:
        for f in dataclasses.fields(cls):
            other = seen.setdefault(f.name, f)
            if (other.default, other.metadata) != (f.default, f.metadata):
                raise ValueError(f"flags_of: {f.name} expected one default and help in {[c.__name__ for c in classes]}")
    fields = [(n, f.type, dataclasses.field(default=f.default, metadata=f.metadata)) for n, f in seen.items()]
    return dataclasses.make_dataclass(name, fields)


def narrow(flags: Any, cls: type[T]) -> T:
    """The command ``cls`` of the parsed ``flags``: a flag it does not hold, set away from its default, is an error
    (``cls.APPLIES`` says to what the command's flags apply)."""
    names = [f.name for f in dataclasses.fields(cls)]
    reject_inapplicable(flags, [f.name for f in dataclasses.fields(flags) if f.name not in names], cls.APPLIES)
    return command_part(flags, cls)


def parse_command(
    classes: tuple[type, ...], pick: Callable[[Any], type], argv: list[str] | None, description: str,
    helps: dict[str, str] | None = None,
) -> Any:  # fmt: skip
    """Parse ``argv`` into the command ``pick`` names from the parsed flags (one of ``classes``), every flag of every
    command accepted by the parser, then checked against the command (:func:`narrow`)."""
    flags = parse_config(flags_of(classes, classes[0].__name__ + "Flags"), argv, description, helps)
    return narrow(flags, pick(flags))


def command_part(cfg: Any, cls: type[T]) -> T:
    """The fields of ``cls`` that ``cfg`` holds, as a ``cls`` (a sweep's run settings, for each of its runs)."""
    return cls(**{f.name: getattr(cfg, f.name) for f in dataclasses.fields(cls)})


@dataclass
class TrainConfig:
    """One training run: a registered learned contender (--algo) on a registered sj_gym env, then compared with the
    paper's controller (a sweep of such runs is a :class:`SweepConfig`)."""

    env_id: str = arg("sj_gym/SyntheticJet-v0", "registered sj_gym env id")
    seed: int = arg(
        0,
        "seed of everything: training envs seed+i, torch, numpy; the comparison after training seed+20000 on the randomized env (else 0); model selection flies the validation episodes",
    )
    total_timesteps: int = arg(0, "agent steps to train (0: the hyperparameter file's n_timesteps)")
    n_envs: int = arg(0, "parallel training envs (0: the hyperparameter file's n_envs)")
    env_kwargs: str = arg("{}", "JSON object of env keyword overrides (training and evaluation)")
    algo: str = arg("ppo", "a registered algorithm (agents.learning.algorithms.ALGORITHMS; train.py --help lists them)")
    hyperparams: str = arg("", "YAML file in rl-baselines3-zoo's layout (env id -> settings; default: configs/<algo>.yml, "
                           "an sbx- algo the file of its SB3 twin)")  # fmt: skip
    hp_overrides: str = arg("{}", "JSON object of hyperparameters replacing the file entry's (rl-zoo3's --hyperparams "
                            "key:value), e.g. '{\"n_envs\": 64, \"learning_rate\": \"lin_1.0e-3\"}'; the resolved "
                            "set is saved in the run's config.json")  # fmt: skip
    run_dir: str = arg("", "run directory (default: runs/<env>__<algo>__seed<seed>; not with --seeds or --tune: see --sweep-dir)")
    resume: bool = arg(False, "continue the run in --run-dir from its newest checkpoint")
    vec_env: str = arg("native", "training VecEnv: native (sj_gym's batched env), dummy (DummyVecEnv) or subproc (SubprocVecEnv)")
    eval_episodes: int = arg(1, "episodes per comparison controller after training (model selection always flies the "
                             "validation episodes: sj_gym.suites.validation_suite)")  # fmt: skip
    compare: bool = arg(True, "after training, evaluate the trained policy against adaptive-inverse and fixed-inverse")
    torch_threads: int = arg(1, "torch CPU threads (1 leaves a core to the env or a second run; 0: one per core; "
                             "an SBX learner's XLA takes every core it may: pin the run, as benchmarks/run_all.sh does)")  # fmt: skip
    progress_bar: str = arg("auto", "SB3's progress bar: auto (when stderr is a terminal), true or false")

    APPLIES: ClassVar[str] = "to a single run (a sweep is --seeds or --tune)"


@dataclass
class SweepConfig(TrainConfig):
    """A sweep of training runs on Ray Tune: one trial per (env id, seed) of --seeds, or a hyperparameter search of
    --tune trials; each run with the settings of a :class:`TrainConfig`, in its folder under --sweep-dir."""

    seeds: str = arg("", "a sweep on Ray Tune: seeds as ranges and lists ('0-4', '0,2,7-9'), one trial per (env id, seed); "
                     "--env-id may then list several ids, comma-separated")  # fmt: skip
    sweep_dir: str = arg("", "sweep directory (default: runs/sweep__<env names>__seeds<seeds>); with --resume, continue it")
    max_concurrent: int = arg(0, "sweep: trials at a time (0: the machine's cores, each trial on 1 CPU and 1 torch thread)")
    address: str = arg("", "sweep: an existing Ray cluster ('auto' or host:port; default: start Ray embedded)")
    tune: int = arg(0, "hyperparameter search with N trials (Optuna searcher, ASHA early stopping on the evaluation ISE) "
                    "over the 'search_space' of the hyperparameter file's entry; writes best_hyperparams.yml")  # fmt: skip
    evaluate_suites: str = arg(
        "all", "sweep: benchmark suites to evaluate every trial's best policy on afterwards ('none' to skip)"
    )

    APPLIES: ClassVar[str] = "to a sweep (its runs live under --sweep-dir, one per env id and seed)"


@dataclass
class EvalConfig:
    """Evaluate controllers on the same seeded episodes of an sj_gym env."""

    env_id: str = arg("sj_gym/SyntheticJet-v0", "registered sj_gym env id")
    controllers: str = arg(
        "adaptive-inverse,fixed-inverse,baseline-inverse,perfect-inverse",
        "comma-separated, each NAME or LABEL=NAME: a registered controller (agents.controllers.CONTROLLERS; "
        "evaluate.py --help lists them), policy:RUN_DIR_OR_MODEL (a glob: one run per match), or your own: PATH.py:NAME or "
        "package.module:NAME (a policy function, a factory NAME(prior), a torch module or a TorchRL policy; see "
        "agents/controllers/external.py); double-quote an item whose path holds a comma",
    )
    episodes: int = arg(1, "episodes per controller; episode i is reset with seed + i")
    seed: int = arg(0, "seed of the first episode")
    env_kwargs: str = arg("{}", "JSON object of keyword overrides passed to the env (e.g. '{\"dt\": 0.001}')")
    out: str = arg("results/eval", "output directory")
    figures: bool = arg(True, "write the paper-style figures (first episode of each controller)")

    APPLIES: ClassVar[str] = "without --suite or --sweep (the plain evaluation)"


@dataclass
class SuiteConfig:
    """Score controllers on the frozen benchmark suites, paired per episode against the adaptive inverse."""

    suite: str = arg(
        "none",
        "benchmark instead of the plain evaluation: 'all' (in distribution), 'ood', 'everything' or comma-separated "
        "frozen suites (sj_gym.suites.SUITE_SPECS; evaluate.py --help lists them); writes a leaderboard paired against "
        "adaptive-inverse (run when among --controllers, else its shipped per-episode scores). The suites fix the env, "
        "episodes and seeds: --env-id, --episodes, --seed and --env-kwargs do not apply then",
    )
    controllers: str = same_as(EvalConfig, "controllers")
    out: str = same_as(EvalConfig, "out")
    figures: bool = same_as(EvalConfig, "figures")
    batch: bool = arg(
        True,
        "with --suite: run each suite's episodes as one batch of the native vector env per controller (the default), "
        "or (false) each episode as a batch of one, one at a time: the same bits",
    )
    jobs: int = arg(1, "with --suite: worker processes, one suite at a time each (the records do not depend on it)")

    APPLIES: ClassVar[str] = "to --suite (the suites fix their envs, episodes and seeds)"


@dataclass
class RobustnessConfig:
    """Robustness sweeps: ISE against the disturbance's scale, or against the jets' parameter mismatch."""

    sweep: str = arg(
        "none",
        "robustness sweep instead of the plain evaluation: disturbance (ISE vs k3 scale on SyntheticJetDisturbed-v0), "
        "mismatch (ISE vs jet-parameter mismatch on SyntheticJetRandomized-v0), all, or none",
    )
    sweep_scales: str = arg("0,0.5,1,2,4", "disturbance sweep: multiples of Table 3's k3*")
    controllers: str = same_as(EvalConfig, "controllers")
    episodes: int = same_as(EvalConfig, "episodes")
    seed: int = same_as(EvalConfig, "seed")
    env_kwargs: str = same_as(EvalConfig, "env_kwargs")
    out: str = same_as(EvalConfig, "out")

    APPLIES: ClassVar[str] = "to --sweep (each sweep names its env and writes its own plots)"
