"""Hyperparameters of the learned contenders: the zoo-format YAML spec, its loading and type coercion, and the algorithms.

The hyperparameter file follows rl-baselines3-zoo's layout: a mapping from env id to
settings. Keys (all optional except as noted), with their types:

* SB3 PPO arguments: ``policy`` (str), ``n_steps``, ``batch_size``, ``n_epochs`` (int),
  ``gamma``, ``gae_lambda``, ``learning_rate``, ``clip_range``, ``ent_coef``, ``vf_coef``,
  ``max_grad_norm`` (float), ``policy_kwargs`` (mapping: ``net_arch`` list of ints,
  ``log_std_init`` float, ``ortho_init`` bool, ``activation_fn`` "tanh"|"relu").
  With ``policy: MlpLstmPolicy`` (``train.py --algo recurrent-ppo``) ``policy_kwargs`` may also hold
  ``lstm_hidden_size`` (int), ``enable_critic_lstm`` and ``shared_lstm`` (bool).
* SB3 SAC / sb3-contrib TQC arguments (``--algo sac | tqc | residual-sac | residual-tqc``): ``policy``,
  ``learning_rate``, ``buffer_size``, ``learning_starts``, ``batch_size``, ``train_freq``, ``gradient_steps`` (int),
  ``tau``, ``gamma`` (float), ``ent_coef`` and ``target_entropy`` (a number, ``auto`` or ``auto_<initial>``),
  TQC's ``top_quantiles_to_drop_per_net`` (int); ``policy_kwargs`` may hold ``n_critics`` (and TQC's
  ``n_quantiles``). A key the run's learner does not take is an error (:meth:`TrainingSpec.check_algo`).
* ``effort_penalty``, ``smoothness_penalty`` (float >= 0): the training reward also subtracts
  ``effort_penalty * dt * ||u||^2`` and ``smoothness_penalty * ||u_k - u_(k-1)||_1`` per base step, the integrands
  of the benchmark's effort and smoothness metrics (:class:`sj_gym.wrappers.ControlCost`); evaluation keeps the
  env's reward.
* ``residual_target`` (``action``, the default, or ``desired_control``): where a residual policy's correction acts:
  on the normalized command (``residual_bound`` in [0, 2]), or on the desired deflection u_d before the inverse
  (``residual_bound`` in deg, (0, 10]; the variant the paper's analysis covers, :mod:`agents.controllers.residual`).
* ``residual_ramp`` (bool; only with ``residual_target: desired_control`` and ``action_repeat`` > 1): each decision's
  correction of u_d ramps linearly over its hold from the one in force to the new one, instead of jumping at the
  hold's first step (a convex combination of two corrections in the box, so the bound, hence the guarantee, holds).
* ``residual_obs_mean`` (bool; the same conditions): the policy reads the mean of its hold's observations instead of
  the last one (the adaptive inverse still reads every raw one, so the guarantee is untouched).
* ``residual_bound`` (float; > 0 for ``--algo residual-ppo``): the policy's output corrects the
  adaptive inverse's action by at most this (:mod:`agents.controllers.residual`).
* ``train_lagged_envs`` (int): this many of the ``n_envs`` training envs fly with actuator lag
  ``JET_LAG_TAU`` (a mixed training batch; the lag is part of the step map, so these are separate envs).
* ``n_timesteps`` (agent steps, SB3's count), ``n_envs`` (int), ``normalize`` (mapping of
  VecNormalize arguments, or false), ``eval_freq`` (agent steps between evaluations).
* sj_gym training wrappers: ``action_repeat`` (int; :class:`sj_gym.wrappers.ActionRepeat`),
  ``train_episode_seconds`` (float; shorter training episodes), ``termination_penalty``
  (float; :class:`sj_gym.wrappers.TerminationPenalty`), ``reward_scale`` (float),
  ``error_scale`` (deg/s; > 0: train on :class:`sj_gym.wrappers.RobustErrorReward`'s log-compressed ISE, 0: the
  env's reward),
  ``train_start_time_max`` (float; :class:`sj_gym.wrappers.RandomStartTime`),
  ``train_env_kwargs`` (mapping of env overrides for training only, e.g. a tighter ``x_max``),
  ``obs_scale`` (null or 16 positive divisors; :class:`sj_gym.wrappers.ScaleObservation`),
  ``action_center`` (null, "trim" or float) and ``action_scale`` (float in (0, 2]) for
  :class:`sj_gym.wrappers.AffineAction` ("trim": the prior's zero-deflection input).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from agents.config import CLIError
from agents.learning.algorithms import COMMON_KEYS, OFF_POLICY_KEYS, ON_POLICY_KEYS, POLICY_KWARGS, algorithm

CONFIGS = Path(__file__).resolve().parents[2] / "configs"  # the committed hyperparameter files (configs/<algo>.yml)
CONFIGS_PACKAGE = "agents.zoo_configs"  # the same folder as installed by the wheel (pyproject's package-dir maps it)
RESIDUAL_TARGETS = {"action": 2.0, "desired_control": 10.0}  # where a residual acts -> the largest bound (units)

# the learning algorithm's own arguments, and their types: the union is accepted in a file; check_algo() then
# rejects a key that the run's algorithm does not take (an option that does not apply is an error;
# agents.learning.algorithms holds which algorithm takes which)
_ALGO_KEYS: dict[str, type | tuple[type, ...]] = {
    "policy": str,
    "n_steps": int,
    "batch_size": int,
    "n_epochs": int,
    "gamma": (int, float),
    "gae_lambda": (int, float),
    "learning_rate": (int, float, str),
    "clip_range": (int, float, str),
    "ent_coef": (int, float, str),
    "vf_coef": (int, float),
    "max_grad_norm": (int, float),
    "policy_kwargs": dict,
    "buffer_size": int,
    "learning_starts": int,
    "tau": (int, float),
    "train_freq": int,
    "gradient_steps": int,
    "target_entropy": (int, float, str),
    "top_quantiles_to_drop_per_net": int,
}


class HyperparameterError(CLIError):
    """A hyperparameter file or value that cannot be used."""


@dataclass(frozen=True)
class TrainingSpec:
    """Resolved hyperparameters for one env id (see the module docstring for each key)."""

    n_timesteps: int = 3_000_000
    n_envs: int = 8
    action_repeat: int = 5
    train_episode_seconds: float = 20.0
    termination_penalty: float = 10.0
    reward_scale: float = 1.0
    error_scale: float = 0.0  # > 0: the training reward is the Cauchy loss of e at this scale (deg/s; RobustErrorReward)
    normalize: dict[str, Any] | None = field(default_factory=lambda: {"norm_obs": True, "norm_reward": True})
    eval_freq: int = 100_000
    action_center: Any = None  # None (0), "trim" (the prior's zero-deflection input) or a number
    train_start_time_max: float = 0.0  # training episodes start at a random time in [0, this] s
    train_env_kwargs: dict[str, Any] = field(default_factory=dict)  # env overrides for training only (e.g. x_max)
    obs_scale: Any = None  # None, or 16 fixed divisors (ScaleObservation), applied in training and evaluation
    action_scale: float = 1.0
    residual_bound: float = 0.0  # > 0: the policy corrects the adaptive inverse by at most this (agents.controllers.residual)
    residual_target: str = "action"  # "action" (normalized command) or "desired_control" (u_d in deg: the theory's)
    residual_ramp: bool = False  # a desired_control correction ramps over each hold instead of jumping
    residual_obs_mean: bool = False  # a desired_control residual reads the mean of its hold's observations
    train_lagged_envs: int = 0  # this many of the n_envs training envs have actuator lag JET_LAG_TAU (a mixed batch)
    effort_penalty: float = 0.0  # training reward - this * dt * ||u||^2 (sj_gym.wrappers.ControlCost)
    smoothness_penalty: float = 0.0  # training reward - this * ||u_k - u_(k-1)||_1 per base step (ControlCost)
    learner: dict[str, Any] = field(default_factory=dict)  # the learning algorithm's own arguments (PPO's, SAC's, TQC's)

    @classmethod
    def from_mapping(cls, raw: dict[str, Any], source: str) -> TrainingSpec:
        raw = {
            k: v for k, v in raw.items() if k != "search_space"
        }  # train.py --tune's (agents/learning/tuning.py), not a setting
        own = {f.name: f for f in fields(cls) if f.name != "learner"}  # the keys of sj_gym's own; the rest, the learner's
        unknown = sorted(set(raw) - set(own) - set(_ALGO_KEYS))
        if unknown:
            raise HyperparameterError(
                f"{source}: unknown key(s) {unknown}; expected some of {sorted(set(own) | set(_ALGO_KEYS))}"
            )
        kw: dict[str, Any] = {}
        for name, val in raw.items():
            if name in _ALGO_KEYS:
                expected = _ALGO_KEYS[name]
                if isinstance(val, bool) or not isinstance(val, expected):
                    raise HyperparameterError(
                        f"{source}: {name} expected {_type_name(expected)}, got {val!r} ({type(val).__name__})"
                    )
                continue
            kw[name] = _coerce(name, val, own[name].type, source)
        spec = cls(**kw, learner={k: raw[k] for k in _ALGO_KEYS if k in raw})
        spec.validate(source)
        return spec

    def validate(self, source: str) -> None:
        for name in ("n_timesteps", "n_envs", "action_repeat", "eval_freq"):
            if getattr(self, name) < 1:
                raise HyperparameterError(f"{source}: {name} expected >= 1, got {getattr(self, name)}")
        if self.train_episode_seconds <= 0 or self.reward_scale <= 0 or self.termination_penalty < 0:
            raise HyperparameterError(
                f"{source}: expected train_episode_seconds > 0, reward_scale > 0, termination_penalty >= 0, got "
                f"{self.train_episode_seconds}, {self.reward_scale}, {self.termination_penalty}"
            )
        for key in ("learning_rate", "clip_range"):
            val = self.learner.get(key)
            if isinstance(val, str) and not _is_linear(val):
                raise HyperparameterError(f"{source}: {key} expected a number or 'lin_<number>', got {val!r}")
        for key in ("ent_coef", "target_entropy"):  # SAC's 'auto' / 'auto_<initial>'
            val = self.learner.get(key)
            if isinstance(val, str) and not _is_auto(val):
                raise HyperparameterError(f"{source}: {key} expected a number, 'auto' or 'auto_<number>', got {val!r}")
        self._validate_learner(source)
        for name in ("effort_penalty", "smoothness_penalty", "error_scale"):
            val = getattr(self, name)
            if not (np.isfinite(val) and val >= 0):
                raise HyperparameterError(f"{source}: {name} expected a finite number >= 0, got {val!r}")
        pk = self.learner.get("policy_kwargs", {})
        known = {"net_arch", "log_std_init", "ortho_init", "activation_fn", "squash_output", "optimizer_kwargs", *POLICY_KWARGS}
        bad = sorted(set(pk) - known)
        if bad:
            raise HyperparameterError(f"{source}: policy_kwargs has unknown key(s) {bad}")
        if "net_arch" in pk:
            _check_net_arch(pk["net_arch"], source)
        if "optimizer_kwargs" in pk:
            _check_optimizer_kwargs(pk["optimizer_kwargs"], source)
        if "activation_fn" in pk and pk["activation_fn"] not in ("tanh", "relu"):
            raise HyperparameterError(
                f"{source}: policy_kwargs.activation_fn expected 'tanh' or 'relu', got {pk['activation_fn']!r}"
            )

    def _validate_learner(self, source: str) -> None:
        """The ranges SB3's PPO asserts or silently misuses, checked here with the key's name."""
        kw = self.learner
        ranges = {
            "gamma": (0.0, 1.0, True),
            "gae_lambda": (0.0, 1.0, True),
            "vf_coef": (0.0, None, True),
            "ent_coef": (0.0, None, True),
            "max_grad_norm": (0.0, None, False),
            "learning_rate": (0.0, None, False),
            "clip_range": (0.0, None, False),
        }
        for key, (lo, hi, closed) in ranges.items():
            val = kw.get(key)
            if val is None or isinstance(val, str):
                continue
            ok = np.isfinite(val) and (val >= lo if closed else val > lo) and (hi is None or val <= hi)
            if not ok:
                bound = f"in [{lo:g}, {hi:g}]" if hi is not None else (f">= {lo:g}" if closed else f"> {lo:g}")
                raise HyperparameterError(f"{source}: {key} expected a finite number {bound}, got {val!r}")
        for key in ("n_steps", "batch_size", "n_epochs"):
            if key in kw and kw[key] < 1:
                raise HyperparameterError(f"{source}: {key} expected an int >= 1, got {kw[key]}")
        for key in ("buffer_size", "train_freq", "gradient_steps", "top_quantiles_to_drop_per_net"):
            if key in kw and kw[key] < (0 if key == "top_quantiles_to_drop_per_net" else 1):
                raise HyperparameterError(
                    f"{source}: {key} expected an int >= {0 if key.startswith('top') else 1}, got {kw[key]}"
                )
        if "learning_starts" in kw and kw["learning_starts"] < 0:
            raise HyperparameterError(f"{source}: learning_starts expected an int >= 0, got {kw['learning_starts']}")
        if "tau" in kw and not (np.isfinite(kw["tau"]) and 0 < kw["tau"] <= 1):
            raise HyperparameterError(f"{source}: tau expected a number in (0, 1], got {kw['tau']!r}")
        rollout = kw.get("n_steps", 2048) * self.n_envs
        batch = kw.get("batch_size", 64)
        if self.off_policy:
            if batch < 1 or batch > kw.get("buffer_size", 1_000_000):
                raise HyperparameterError(f"{source}: expected 1 <= batch_size <= buffer_size, got {batch}")
        elif rollout < 2 or batch < 2 or batch > rollout:
            raise HyperparameterError(
                f"{source}: expected 2 <= batch_size <= n_steps * n_envs (SB3's minibatches), got batch_size = {batch}, "
                f"n_steps * n_envs = {rollout}"
            )
        for key in ("action_scale",):
            val = getattr(self, key)
            if not (np.isfinite(val) and 0 < val <= 2):
                raise HyperparameterError(f"{source}: {key} expected a number in (0, 2], got {val!r}")
        if not 0 <= self.train_lagged_envs <= self.n_envs:
            raise HyperparameterError(
                f"{source}: train_lagged_envs expected an int in [0, n_envs = {self.n_envs}], got {self.train_lagged_envs}"
            )
        if self.residual_target not in RESIDUAL_TARGETS:
            raise HyperparameterError(
                f"{source}: residual_target expected one of {list(RESIDUAL_TARGETS)}, got {self.residual_target!r}"
            )
        top = RESIDUAL_TARGETS[self.residual_target]
        if not (np.isfinite(self.residual_bound) and 0 <= self.residual_bound <= top):
            raise HyperparameterError(
                f"{source}: residual_bound expected a number in [0, {top:g}] for residual_target {self.residual_target!r}, "
                f"got {self.residual_bound!r}"
            )
        for name in ("residual_ramp", "residual_obs_mean"):
            if getattr(self, name) and not (
                self.residual_bound > 0 and self.residual_target == "desired_control" and self.action_repeat > 1
            ):
                raise HyperparameterError(
                    f"{source}: {name} applies to a residual on the desired deflection held over several base steps; "
                    f"expected residual_bound > 0, residual_target 'desired_control' and action_repeat > 1, got "
                    f"{self.residual_bound!r}, {self.residual_target!r}, {self.action_repeat!r}"
                )
        if self.residual_bound > 0 and (self.action_center is not None or self.action_scale != 1.0):
            raise HyperparameterError(
                f"{source}: a residual policy's action is a correction (residual_bound); expected action_center null and "
                f"action_scale 1, got {self.action_center!r}, {self.action_scale!r}"
            )

    @property
    def off_policy(self) -> bool:
        """Whether the file holds an off-policy learner's arguments (SAC's or TQC's, never PPO's)."""
        return bool(set(self.learner) & (OFF_POLICY_KEYS - COMMON_KEYS)) and not set(self.learner) & (
            ON_POLICY_KEYS - COMMON_KEYS
        )

    def check_algo(self, algo: str, source: str) -> None:
        """Reject the arguments ``algo``'s learner does not take (``n_steps`` for SAC, ``tau`` for PPO, ...)."""
        entry = algorithm(algo)
        extra = sorted(set(self.learner) - entry.keys)
        if extra:
            raise HyperparameterError(
                f"{source}: key(s) {extra} do not apply to --algo {algo} ({entry.learner} takes {sorted(entry.keys)})"
            )
        pk = set(self.learner.get("policy_kwargs", {}))
        foreign = sorted(pk & (POLICY_KWARGS - entry.policy_kwargs))
        if entry.numeric_ent_coef and isinstance(self.learner.get("ent_coef"), str):
            raise HyperparameterError(f"{source}: ent_coef expected a number for --algo {algo}, got {self.learner['ent_coef']!r}")
        if foreign:
            raise HyperparameterError(f"{source}: policy_kwargs {foreign} do not apply to --algo {algo}")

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
        return {**{f.name: getattr(self, f.name) for f in fields(self) if f.name != "learner"}, **self.learner}


def _is_layers(val: Any) -> bool:
    return isinstance(val, list) and all(isinstance(n, int) and not isinstance(n, bool) and n >= 1 for n in val)


def _check_net_arch(val: Any, source: str) -> None:
    """SB3's two forms: one list of layer widths for actor and critic, or ``{pi: [...], vf: [...]}`` (``pi: []``: a
    linear actor, the action an affine function of the observation)."""
    if _is_layers(val) or (isinstance(val, dict) and set(val) == {"pi", "vf"} and all(map(_is_layers, val.values()))):
        return
    raise HyperparameterError(
        f"{source}: policy_kwargs.net_arch expected a list of layer widths >= 1 or {{pi: [...], vf: [...]}} of them, got {val!r}"
    )


def _check_optimizer_kwargs(val: Any, source: str) -> None:
    """The Adam keywords a file may set: ``fused`` (bool: torch's fused CPU kernel) and ``eps`` (float > 0)."""
    if not isinstance(val, dict) or set(val) - {"fused", "eps"}:
        raise HyperparameterError(f"{source}: policy_kwargs.optimizer_kwargs expected a mapping of fused, eps; got {val!r}")
    if "fused" in val and not isinstance(val["fused"], bool):
        raise HyperparameterError(f"{source}: policy_kwargs.optimizer_kwargs.fused expected a bool, got {val['fused']!r}")
    eps = val.get("eps", 1.0)
    if isinstance(eps, bool) or not isinstance(eps, (int, float)) or not (np.isfinite(eps) and eps > 0):
        raise HyperparameterError(f"{source}: policy_kwargs.optimizer_kwargs.eps expected a number > 0, got {eps!r}")


def linear_schedule(text: str) -> Any:
    """rl-baselines3-zoo's ``lin_<value>``: decays linearly from value to 0 over training."""
    from stable_baselines3.common.utils import LinearSchedule

    return LinearSchedule(float(text[4:]), 0.0, 1.0)


def _is_auto(text: str) -> bool:
    try:
        return text == "auto" or (text.startswith("auto_") and float(text[5:]) > 0)
    except ValueError:
        return False


def _is_linear(text: str) -> bool:
    try:
        return text.startswith("lin_") and float(text[4:]) > 0
    except ValueError:
        return False


def _type_name(t: type | tuple[type, ...]) -> str:
    return " or ".join(x.__name__ for x in (t if isinstance(t, tuple) else (t,)))


def _coerce(name: str, val: Any, typ: Any, source: str) -> Any:
    typ_s = str(typ)
    if name == "residual_target":
        if not isinstance(val, str):
            raise HyperparameterError(f"{source}: residual_target expected a string, got {val!r}")
        return val
    if name in ("residual_ramp", "residual_obs_mean"):
        if not isinstance(val, bool):
            raise HyperparameterError(f"{source}: {name} expected true or false, got {val!r}")
        return val
    if name == "train_env_kwargs":
        if not isinstance(val, dict):
            raise HyperparameterError(f"{source}: train_env_kwargs expected a mapping, got {val!r}")
        return val
    if name == "obs_scale":
        if val is None:
            return None
        if not isinstance(val, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and x > 0 for x in val):
            raise HyperparameterError(f"{source}: obs_scale expected null or a list of positive numbers, got {val!r}")
        return [float(x) for x in val]
    if name == "action_center":
        if val is None or val == "trim" or (isinstance(val, (int, float)) and not isinstance(val, bool)):
            return val
        raise HyperparameterError(f"{source}: action_center expected null, 'trim' or a number, got {val!r}")
    if name == "normalize":
        if val is False or val is None:
            return None
        if not isinstance(val, dict):
            raise HyperparameterError(f"{source}: normalize expected a mapping or false, got {val!r}")
        return val
    if isinstance(val, bool):
        raise HyperparameterError(f"{source}: {name} expected a number, got {val!r}")
    if "int" in typ_s:
        if isinstance(val, float) and val.is_integer():
            val = int(val)
        if not isinstance(val, int):
            raise HyperparameterError(f"{source}: {name} expected int, got {val!r} ({type(val).__name__})")
        return val
    if not isinstance(val, (int, float)):
        raise HyperparameterError(f"{source}: {name} expected float, got {val!r} ({type(val).__name__})")
    return float(val)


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
