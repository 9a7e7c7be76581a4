"""Hyperparameters of the learned contenders: the zoo-format YAML spec (rl-baselines3-zoo's layout: a mapping from
env id to settings), read into one typed schema.

Every key is declared once, with its kind and what it does: sj_gym's own (episodes, rewards, observation and action
maps, the residual) as :class:`TrainingSpec`'s fields, each learner's arguments (PPO's, SAC's, TQC's) in its
:mod:`~agents.learning.algorithms` entry. Coercion and validation (``<source>: <key> expected <kind>, got <value>``),
the docs' key table (:func:`key_table`, ``docs/hyperparameters.md``) and ``--hp-overrides``' help all read those
declarations; :data:`RULES` are the checks that span several keys. A key the run's learner does not take is an error
(:meth:`TrainingSpec.check_algo`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import MISSING, dataclass, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any

from agents.learning.algorithms import ALGORITHMS, OFF_POLICY_KEYS, ON_POLICY_KEYS, algorithm
from agents.learning.schema import (
    AnyMapping,
    Bool,
    Choice,
    Divisors,
    HyperparameterError,
    Int,
    Key,
    Kind,
    Nested,
    Number,
    NumberOr,
    spec_field,
    table,
)

CONFIGS = Path(__file__).resolve().parents[2] / "configs"  # the committed hyperparameter files (configs/<algo>.yml)
CONFIGS_PACKAGE = "agents.zoo_configs"  # the same folder as installed by the wheel (pyproject's package-dir maps it)
# the key committed files name a residual's target with (every policies/*/config.json): read, never written
LEGACY_RESIDUAL_TARGET = ("residual_target", ("action", "desired_control"))
_POSITIVE, _NONNEGATIVE = Number(0, lo_open=True), Number(0)

__all__ = ["HyperparameterError", "TrainingSpec", "key_table", "load_hyperparams", "override_hyperparams"]


@dataclass(frozen=True)
class TrainingSpec:
    """Resolved hyperparameters for one env id: sj_gym's own keys (fields, each with its kind and doc) and the
    learner's arguments (``learner``, checked against the algorithm entries)."""

    n_timesteps: int = spec_field(3_000_000, Int(1), "agent steps to train (SB3's count)")
    n_envs: int = spec_field(8, Int(1), "training envs in the batch")
    action_repeat: int = spec_field(5, Int(1), "base steps each decision is held (the policy acts every this many)")
    train_episode_seconds: float = spec_field(
        20.0, _POSITIVE, "length of a training episode (s; evaluation flies the full scenario)"
    )
    termination_penalty: float = spec_field(10.0, _NONNEGATIVE, "subtracted from the reward when an episode leaves the envelope")
    reward_scale: float = spec_field(1.0, _POSITIVE, "the training reward's factor")
    error_scale: float = spec_field(
        0.0, _NONNEGATIVE, "> 0: the training reward is the Cauchy loss of e at this scale (deg/s), a log-compressed ISE"
    )
    normalize: dict[str, Any] | None = spec_field(
        lambda: {"norm_obs": True, "norm_reward": True}, AnyMapping(off=True), "VecNormalize's arguments, or false",
        factory=True,
    )  # fmt: skip
    eval_freq: int = spec_field(100_000, Int(1), "agent steps between validation evaluations")
    action_center: Any = spec_field(
        None, NumberOr(("trim",)), "the centre of the affine action map (null: 0; 'trim': the prior's zero-deflection input)"
    )
    train_start_time_max: float = spec_field(0.0, _NONNEGATIVE, "training episodes start at a random time in [0, this] s")
    train_env_kwargs: dict[str, Any] = spec_field(
        dict, AnyMapping(), "env overrides for training only (e.g. a tighter x_max)", factory=True
    )
    obs_scale: Any = spec_field(None, Divisors(), "16 fixed divisors of the observation, in training and evaluation")
    action_scale: float = spec_field(1.0, Number(0, 2, lo_open=True), "the half-width of the affine action map")
    residual_bound: float = spec_field(
        0.0,
        Number(0, 10),
        "> 0: a residual on u_d before the inverse (the theory's): each array's largest correction, deg",
    )
    residual_action_bound: float = spec_field(
        0.0,
        Number(0, 2),
        "> 0: a residual on the inverse's normalized command (the ablation): each array's largest correction, of [-1, 1]",
    )
    residual_base: str = spec_field(
        "adaptive-inverse",
        Choice(("adaptive-inverse", "augmented-inverse")),
        "the controller a residual on u_d corrects: the paper's, or its augmented-error twin (V_a never rises, for "
        "every correction)",
    )
    residual_ramp: bool = spec_field(
        False, Bool(), "a correction of u_d ramps over its hold from the one in force, instead of jumping"
    )
    residual_obs_mean: bool = spec_field(
        False, Bool(), "a residual on u_d reads the mean of its hold's observations, not the last one"
    )
    train_lagged_envs: int = spec_field(
        0, Int(0), "this many of the training envs fly with actuator lag JET_LAG_TAU (a mixed batch)"
    )
    train_noise_free_envs: int = spec_field(
        0, Int(0), "this many of the unlagged training envs fly without the gyro noise of train_env_kwargs (a mixed batch)"
    )
    effort_penalty: float = spec_field(
        0.0, _NONNEGATIVE, "training reward - this * dt * ||u||^2 per base step (the effort metric's integrand)"
    )
    smoothness_penalty: float = spec_field(
        0.0, _NONNEGATIVE, "training reward - this * ||u_k - u_(k-1)||_1 per base step (the jet-rate metric's integrand)"
    )
    budget: float = spec_field(
        0.0,
        _NONNEGATIVE,
        "> 0: effort and jet rate each at most this times the adaptive inverse's on the same training "
        "episodes, by a Lagrange multiplier per constraint (agents.learning.budget; native batch only)",
    )
    lagrange_lr: float = spec_field(
        0.2, _POSITIVE, "the multipliers' dual-ascent step (per validation or per rollout), per unit of ratio over the budget"
    )
    lagrange_measure: str = spec_field(
        "validation", Choice(("validation", "rollout")),
        "what the dual step reads: the deployed policy's ratios on the validation conditions (each validation), or the "
        "rollout's paired ratios (each rollout, OmniSafe's)",
    )  # fmt: skip
    learner: dict[str, Any] = spec_field(dict, AnyMapping(), "the learning algorithm's own arguments", factory=True)
    terms: dict[str, Any] = spec_field(
        dict, AnyMapping(), "registered reward terms' values (agents.learning.terms), in the file's order", factory=True
    )

    @classmethod
    def from_mapping(cls, raw: dict[str, Any], source: str) -> TrainingSpec:
        raw = {k: v for k, v in raw.items() if k != "search_space"}  # train.py --tune's (agents/learning/tuning.py)
        raw = legacy_residual_target(raw, source)
        own, theirs, options = own_keys(), learner_keys(), term_keys()
        unknown = sorted(set(raw) - set(own) - set(theirs) - set(options))
        if unknown:
            known = sorted(set(own) | set(theirs) | set(options))
            raise HyperparameterError(f"{source}: unknown key(s) {unknown}; expected some of {known}")
        kw = {name: own[name].kind(val, name, source) for name, val in raw.items() if name in own}
        learner = {name: theirs[name](val, name, source) for name, val in raw.items() if name in theirs}
        terms = {name: options[name].kind(val, name, source) for name, val in raw.items() if name in options}
        spec = cls(**kw, learner=learner, terms=terms)
        spec.validate(source)
        return spec

    def validate(self, source: str) -> None:
        """Each own key against its kind (a spec built by ``dataclasses.replace`` too), then :data:`RULES`."""
        for name, key in own_keys().items():
            key.kind(getattr(self, name), name, source)
        options = term_keys()
        for name, val in self.terms.items():
            if name not in options:
                raise HyperparameterError(f"{source}: {name} is not a registered reward term (agents.learning.terms)")
            options[name].kind(val, name, source)
        for rule in RULES:
            rule(self, source)

    @property
    def residual(self) -> bool:
        """Whether the policy corrects the adaptive inverse (on u_d or on its command) rather than flying the jets."""
        return self.residual_bound > 0 or self.residual_action_bound > 0

    @property
    def off_policy(self) -> bool:
        """Whether the file holds an off-policy learner's arguments (SAC's or TQC's, never PPO's)."""
        on, off = set(ON_POLICY_KEYS), set(OFF_POLICY_KEYS)
        return bool(set(self.learner) & (off - on)) and not set(self.learner) & (on - off)

    def check_algo(self, algo: str, source: str) -> None:
        """The spec as ``algo`` trains it: every learner key one it takes, of its kind (``ent_coef: auto`` is SAC's,
        not PPO's), its policy class, a residual bound exactly for a residual algorithm, and :meth:`validate`."""
        entry = algorithm(algo)
        schema = entry.schema
        if self.learner.get("policy", "MlpPolicy") != entry.policy:
            raise HyperparameterError(
                f"--algo {algo}: expected policy {entry.policy}, got {self.learner.get('policy', 'MlpPolicy')}"
            )
        if self.residual != entry.residual:
            raise HyperparameterError(
                f"--algo {algo}: expected residual_bound or residual_action_bound {'> 0' if entry.residual else '= 0'} in "
                f"{source}, got {self.residual_bound} and {self.residual_action_bound}"
            )
        extra = sorted(set(self.learner) - set(schema))
        if extra:
            raise HyperparameterError(
                f"{source}: key(s) {extra} do not apply to --algo {algo} ({entry.learner} takes {sorted(schema)})"
            )
        for name, val in self.learner.items():
            schema[name].kind(val, name, f"{source} (--algo {algo})")
        self.validate(source)

    def learner_kwargs(self, algo: str = "ppo") -> dict[str, Any]:
        """Keyword arguments for ``algo``'s learner (``PPO``, ``SAC``, ``TQC``, SBX's ``SAC``; schedules and activation
        names resolved, the latter in the learner's framework)."""
        kw = {k: v for k, v in self.learner.items() if k != "policy"}
        for key in ("learning_rate", "clip_range"):
            if isinstance(kw.get(key), str):
                kw[key] = linear_schedule(kw[key])
        pk = dict(kw.get("policy_kwargs", {}))
        if "activation_fn" in pk:
            pk["activation_fn"] = algorithm(algo).activation(pk["activation_fn"])
        if pk:
            kw["policy_kwargs"] = pk
        return kw

    def to_json(self) -> dict[str, Any]:
        own = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in NOT_KEYS}
        return {**own, **self.learner, **self.terms}


@functools.cache
def own_keys() -> Mapping[str, Key]:
    """sj_gym's own keys, from :class:`TrainingSpec`'s fields (``learner`` and ``terms`` hold the rest); built once,
    read-only."""
    return MappingProxyType(
        {
            f.name: Key(f.name, f.metadata["kind"], f.metadata["doc"], f.default_factory() if f.default is MISSING else f.default)
            for f in fields(TrainingSpec)
            if f.name not in NOT_KEYS
        }
    )


NOT_KEYS = ("learner", "terms")  # TrainingSpec's fields that hold other keys' values: the learner's, the terms'


def term_keys() -> dict[str, Key]:
    """The registered reward terms' keys (:mod:`agents.learning.terms`), name -> key; a term may not take the name of
    one of sj_gym's own keys or a learner's."""
    from agents.learning.terms import TERMS

    taken = sorted(set(TERMS) & (set(own_keys()) | set(learner_keys()))) if TERMS else []
    if taken:
        raise HyperparameterError(f"reward terms {taken}: already hyperparameters (agents.learning.terms.register_term)")
    return {name: term.key for name, term in TERMS.items()}


class _AnyOf(Kind):
    """A learner key as a file may hold it before the algorithm is known: a value some registered algorithm takes
    (:meth:`TrainingSpec.check_algo` then checks it against the run's own)."""

    def __init__(self, kinds: list[Kind]) -> None:
        self.kinds = kinds
        self.text = " or ".join(dict.fromkeys(k.text for k in kinds))

    def __call__(self, val: Any, name: str, source: str) -> Any:
        for kind in self.kinds:
            try:
                return kind(val, name, source)
            except HyperparameterError:
                pass
        raise HyperparameterError(f"{source}: {name} expected {self.text}, got {val!r}")


def learner_keys() -> dict[str, Kind]:
    """Every learner key some registered algorithm takes, name -> the kinds they take it with (``policy_kwargs``: the
    union of theirs)."""
    kinds: dict[str, list[Kind]] = {}
    own = own_keys()
    for entry in ALGORITHMS.values():
        for name, key in entry.schema.items():
            if name in own:
                raise HyperparameterError(f"--algo {entry.name}: its key {name!r} is one of sj_gym's own hyperparameters")
            if key.kind not in kinds.setdefault(name, []):
                kinds[name].append(key.kind)
    out: dict[str, Kind] = {}
    for name, ks in kinds.items():
        if all(isinstance(k, Nested) for k in ks):  # policy_kwargs: every learner's sub-keys
            out[name] = Nested(tuple({sub.name: sub for k in ks for sub in k.keys}.values()))  # type: ignore[attr-defined]
        else:
            out[name] = ks[0] if len(ks) == 1 else _AnyOf(ks)
    return out


def _batch_fits(spec: TrainingSpec, source: str) -> None:
    """SB3's minibatches: 2 <= batch_size <= n_steps * n_envs (on-policy), 1 <= batch_size <= buffer_size (off)."""
    kw = spec.learner
    batch = kw.get("batch_size", 64)
    if spec.off_policy:
        if batch > kw.get("buffer_size", 1_000_000):
            raise HyperparameterError(f"{source}: expected 1 <= batch_size <= buffer_size, got {batch}")
        return
    rollout = kw.get("n_steps", 2048) * spec.n_envs
    if rollout < 2 or batch < 2 or batch > rollout:
        raise HyperparameterError(
            f"{source}: expected 2 <= batch_size <= n_steps * n_envs (SB3's minibatches), got batch_size = {batch}, "
            f"n_steps * n_envs = {rollout}"
        )


def _lagged_envs_fit(spec: TrainingSpec, source: str) -> None:
    if spec.train_lagged_envs > spec.n_envs:
        raise HyperparameterError(
            f"{source}: train_lagged_envs expected an int in [0, n_envs = {spec.n_envs}], got {spec.train_lagged_envs}"
        )
    free = spec.n_envs - spec.train_lagged_envs
    if spec.train_noise_free_envs > free:
        raise HyperparameterError(
            f"{source}: train_noise_free_envs expected an int in [0, n_envs - train_lagged_envs = {free}], got "
            f"{spec.train_noise_free_envs}"
        )
    if spec.train_noise_free_envs and not spec.train_env_kwargs.get("sensor_noise"):
        raise HyperparameterError(
            f"{source}: train_noise_free_envs applies to training with gyro noise; expected train_env_kwargs.sensor_noise "
            f"> 0, got {spec.train_env_kwargs.get('sensor_noise')!r}"
        )


def legacy_residual_target(raw: dict[str, Any], source: str) -> dict[str, Any]:
    """``raw`` with the legacy ``residual_target`` read into today's keys. With ``action``, ``residual_bound`` was a
    bound on the normalized command, today's ``residual_action_bound``; with ``desired_control``, the bound on u_d it
    is today. Committed configs and policy folders name it; nothing writes it any more."""
    name, targets = LEGACY_RESIDUAL_TARGET
    if name not in raw:
        return raw
    raw = dict(raw)
    target = raw.pop(name)
    if target not in targets:
        raise HyperparameterError(f"{source}: {name} expected one of {list(targets)}, got {target!r}")
    if target == "action":
        moved = raw.pop("residual_bound", 0.0)
        if moved and raw.get("residual_action_bound"):
            raise HyperparameterError(
                f"{source}: {name} 'action' (a legacy key) makes residual_bound the command's bound, "
                f"residual_action_bound; expected one of them, got both ({moved!r}, {raw['residual_action_bound']!r})"
            )
        if moved:
            raw["residual_action_bound"] = moved
    elif raw.get("residual_action_bound"):
        raise HyperparameterError(
            f"{source}: {name} 'desired_control' (a legacy key) is a residual on u_d; expected residual_bound, got "
            f"residual_action_bound {raw['residual_action_bound']!r}"
        )
    return raw


def _one_residual(spec: TrainingSpec, source: str) -> None:
    if spec.residual_bound > 0 and spec.residual_action_bound > 0:
        raise HyperparameterError(
            f"{source}: a residual corrects u_d (residual_bound) or the command (residual_action_bound); expected one "
            f"of them > 0, got {spec.residual_bound!r} and {spec.residual_action_bound!r}"
        )


def _hold_options_apply(spec: TrainingSpec, source: str) -> None:
    """``residual_ramp`` and ``residual_obs_mean`` act on a residual on u_d held over several base steps."""
    for name in ("residual_ramp", "residual_obs_mean"):
        if getattr(spec, name) and not (spec.residual_bound > 0 and spec.action_repeat > 1):
            raise HyperparameterError(
                f"{source}: {name} applies to a residual on the desired deflection held over several base steps; "
                f"expected residual_bound > 0 and action_repeat > 1, got {spec.residual_bound!r}, {spec.action_repeat!r}"
            )


def _residual_base_applies(spec: TrainingSpec, source: str) -> None:
    """Another ``residual_base`` is a base for a residual on the desired deflection only."""
    if spec.residual_base != "adaptive-inverse" and not spec.residual_bound > 0:
        raise HyperparameterError(
            f"{source}: residual_base applies to a residual on the desired deflection; expected residual_bound > 0, got "
            f"{spec.residual_bound!r}"
        )


def _residual_action_is_a_correction(spec: TrainingSpec, source: str) -> None:
    if spec.residual and (spec.action_center is not None or spec.action_scale != 1.0):
        raise HyperparameterError(
            f"{source}: a residual policy's action is a correction (its bound); expected action_center null and "
            f"action_scale 1, got {spec.action_center!r}, {spec.action_scale!r}"
        )


def _lagrange_keys_apply(spec: TrainingSpec, source: str) -> None:
    for name in ("lagrange_lr", "lagrange_measure"):
        if getattr(spec, name) != own_keys()[name].default and spec.budget <= 0:
            raise HyperparameterError(
                f"{source}: {name} applies to training at a budget; expected budget > 0, got {spec.budget!r}"
            )


RULES: tuple[Callable[[TrainingSpec, str], None], ...] = (
    _batch_fits,
    _lagged_envs_fit,
    _one_residual,
    _hold_options_apply,
    _residual_base_applies,
    _residual_action_is_a_correction,
    _lagrange_keys_apply,
)  # the checks across keys; each key's own range is its kind's


def key_table() -> str:
    """Every hyperparameter as a markdown table: sj_gym's own, then the learners' (which ``--algo`` take each; a
    mapping's own keys as ``outer.inner``)."""
    rows = [("every `--algo`", key, f"`{key.default!r}`") for key in own_keys().values()]
    takers: dict[tuple[str, str], tuple[Key, list[str]]] = {}

    def add(key: Key, name: str, algo: str) -> None:
        takers.setdefault((name, key.kind.text), (Key(name, key.kind, key.doc), []))[1].append(algo)
        for sub in getattr(key.kind, "keys", ()):
            add(sub, f"{name}.{sub.name}", algo)

    for entry in ALGORITHMS.values():
        for name, key in entry.schema.items():
            add(key, name, entry.name)
    rows += [(", ".join(f"`{a}`" for a in algos), key, "SB3's") for key, algos in takers.values()]
    rows += [("every SB3 `--algo` (a reward term)", key, f"`{key.default!r}`") for key in term_keys().values()]
    return table(rows)


def linear_schedule(text: str) -> Any:
    """rl-baselines3-zoo's ``lin_<value>``: decays linearly from value to 0 over training."""
    from stable_baselines3.common.utils import LinearSchedule

    return LinearSchedule(float(text[4:]), 0.0, 1.0)


def load_hyperparams(path: str | Path, env_id: str) -> TrainingSpec:
    """Read the spec for ``env_id`` from a zoo-style YAML file."""
    import yaml

    p = Path(path)
    if not p.is_file():
        raise HyperparameterError(f"--hyperparams: file not found: {p}")
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        raise HyperparameterError(f"--hyperparams: {p} is not valid YAML ({exc})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise HyperparameterError(f"--hyperparams: cannot read {p} ({type(exc).__name__}: {exc})") from None
    if not isinstance(data, dict) or env_id not in data:
        keys = sorted(data) if isinstance(data, dict) else []
        raise HyperparameterError(f"--hyperparams: {p} has no entry for {env_id!r} (has {keys})")
    raw = data[env_id]
    if not isinstance(raw, dict):
        raise HyperparameterError(f"--hyperparams: {p}[{env_id!r}] expected a mapping, got {type(raw).__name__}")
    return TrainingSpec.from_mapping(dict(raw), f"{p}[{env_id}]")


def override_hyperparams(spec: TrainingSpec, overrides: dict[str, Any], source: str) -> TrainingSpec:
    """``spec`` with some hyperparameters replaced (``--hp-overrides``, a search trial's sample), checked as a whole
    entry is: an unknown key or a bad value is an error naming ``source``."""
    return TrainingSpec.from_mapping({**spec.to_json(), **overrides}, source) if overrides else spec


def configs_dir() -> Path:
    """The repository's ``configs/`` in a checkout, else the wheel's copy of it (``agents/zoo_configs``)."""
    if CONFIGS.is_dir():
        return CONFIGS
    import importlib.util

    spec = importlib.util.find_spec(CONFIGS_PACKAGE)
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError(f"hyperparameters: neither {CONFIGS} nor the package {CONFIGS_PACKAGE} exists")
    return Path(next(iter(spec.submodule_search_locations)))


def default_hyperparams(algo: str) -> str:
    """The committed hyperparameter file of ``algo``: configs/<algo>.yml (or the file its registry entry names)."""
    return str(configs_dir() / f"{algorithm(algo).hyperparams_name}.yml")
