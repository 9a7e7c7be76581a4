"""PPO (Stable-Baselines3, sb3-contrib) on sj_gym: hyperparameter spec, training envs, and the policy as a Controller.

The hyperparameter file follows rl-baselines3-zoo's layout: a mapping from env id to
settings. Keys (all optional except as noted), with their types:

* SB3 PPO arguments: ``policy`` (str), ``n_steps``, ``batch_size``, ``n_epochs`` (int),
  ``gamma``, ``gae_lambda``, ``learning_rate``, ``clip_range``, ``ent_coef``, ``vf_coef``,
  ``max_grad_norm`` (float), ``policy_kwargs`` (mapping: ``net_arch`` list of ints,
  ``log_std_init`` float, ``ortho_init`` bool, ``activation_fn`` "tanh"|"relu").
  With ``policy: MlpLstmPolicy`` (``train.py --algo recurrent-ppo``) ``policy_kwargs`` may also hold
  ``lstm_hidden_size`` (int), ``enable_critic_lstm`` and ``shared_lstm`` (bool).
* ``residual_bound`` (float in [0, 2]; > 0 for ``--algo residual-ppo``): the policy's output corrects the
  adaptive inverse's action by at most this (:mod:`agents.residual`).
* ``train_lagged_envs`` (int): this many of the ``n_envs`` training envs fly with actuator lag
  ``JET_LAG_TAU`` (a mixed training batch; the lag is part of the step map, so these are separate envs).
* ``n_timesteps`` (agent steps, SB3's count), ``n_envs`` (int), ``normalize`` (mapping of
  VecNormalize arguments, or false), ``eval_freq`` (agent steps between evaluations).
* sj_gym training wrappers: ``action_repeat`` (int; :class:`sj_gym.wrappers.ActionRepeat`),
  ``train_episode_seconds`` (float; shorter training episodes), ``termination_penalty``
  (float; :class:`sj_gym.wrappers.TerminationPenalty`), ``reward_scale`` (float),
  ``train_start_time_max`` (float; :class:`sj_gym.wrappers.RandomStartTime`),
  ``train_env_kwargs`` (mapping of env overrides for training only, e.g. a tighter ``x_max``),
  ``obs_scale`` (null or 16 positive divisors; :class:`sj_gym.wrappers.ScaleObservation`),
  ``action_center`` (null, "trim" or float) and ``action_scale`` (float in (0, 2]) for
  :class:`sj_gym.wrappers.AffineAction` ("trim": the prior's zero-deflection input).

Evaluation always runs the unwrapped-reward env for the full scenario; the controller
reproduces ``ActionRepeat``'s schedule itself (hold each decision for ``action_repeat`` steps).
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from agents.adaptive_inverse import AdaptiveInverseController
from agents.base import Controller
from agents.residual import residual_action, residual_observation

LSTM_KWARGS = ("lstm_hidden_size", "enable_critic_lstm", "shared_lstm")  # RecurrentPPO's MlpLstmPolicy (one LSTM layer)

_PPO_KEYS: dict[str, type | tuple[type, ...]] = {
    "policy": str,
    "n_steps": int,
    "batch_size": int,
    "n_epochs": int,
    "gamma": (int, float),
    "gae_lambda": (int, float),
    "learning_rate": (int, float, str),
    "clip_range": (int, float, str),
    "ent_coef": (int, float),
    "vf_coef": (int, float),
    "max_grad_norm": (int, float),
    "policy_kwargs": dict,
}


class HyperparameterError(ValueError):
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
    normalize: dict[str, Any] | None = field(default_factory=lambda: {"norm_obs": True, "norm_reward": True})
    eval_freq: int = 100_000
    action_center: Any = None  # None (0), "trim" (the prior's zero-deflection input) or a number
    train_start_time_max: float = 0.0  # training episodes start at a random time in [0, this] s
    train_env_kwargs: dict[str, Any] = field(default_factory=dict)  # env overrides for training only (e.g. x_max)
    obs_scale: Any = None  # None, or 16 fixed divisors (ScaleObservation), applied in training and evaluation
    action_scale: float = 1.0
    residual_bound: float = 0.0  # > 0: the policy corrects the adaptive inverse by at most this (agents.residual)
    train_lagged_envs: int = 0  # this many of the n_envs training envs have actuator lag JET_LAG_TAU (a mixed batch)
    ppo: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_mapping(cls, raw: dict[str, Any], source: str) -> TrainingSpec:
        raw = {k: v for k, v in raw.items() if k != "search_space"}  # train.py --tune's (agents/sweep.py), not a setting
        own = {f.name: f for f in fields(cls) if f.name != "ppo"}
        unknown = sorted(set(raw) - set(own) - set(_PPO_KEYS))
        if unknown:
            raise HyperparameterError(f"{source}: unknown key(s) {unknown}; expected some of {sorted(set(own) | set(_PPO_KEYS))}")
        kw: dict[str, Any] = {}
        for name, val in raw.items():
            if name in _PPO_KEYS:
                expected = _PPO_KEYS[name]
                if isinstance(val, bool) or not isinstance(val, expected):
                    raise HyperparameterError(
                        f"{source}: {name} expected {_type_name(expected)}, got {val!r} ({type(val).__name__})"
                    )
                continue
            kw[name] = _coerce(name, val, own[name].type, source)
        spec = cls(**kw, ppo={k: raw[k] for k in _PPO_KEYS if k in raw})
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
            val = self.ppo.get(key)
            if isinstance(val, str) and not _is_linear(val):
                raise HyperparameterError(f"{source}: {key} expected a number or 'lin_<number>', got {val!r}")
        self._validate_ppo(source)
        pk = self.ppo.get("policy_kwargs", {})
        bad = sorted(set(pk) - {"net_arch", "log_std_init", "ortho_init", "activation_fn", "squash_output", *LSTM_KWARGS})
        if bad:
            raise HyperparameterError(f"{source}: policy_kwargs has unknown key(s) {bad}")
        if "activation_fn" in pk and pk["activation_fn"] not in ("tanh", "relu"):
            raise HyperparameterError(
                f"{source}: policy_kwargs.activation_fn expected 'tanh' or 'relu', got {pk['activation_fn']!r}"
            )

    def _validate_ppo(self, source: str) -> None:
        """The ranges SB3's PPO asserts or silently misuses, checked here with the key's name."""
        ppo = self.ppo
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
            val = ppo.get(key)
            if val is None or isinstance(val, str):
                continue
            ok = np.isfinite(val) and (val >= lo if closed else val > lo) and (hi is None or val <= hi)
            if not ok:
                bound = f"in [{lo:g}, {hi:g}]" if hi is not None else (f">= {lo:g}" if closed else f"> {lo:g}")
                raise HyperparameterError(f"{source}: {key} expected a finite number {bound}, got {val!r}")
        for key in ("n_steps", "batch_size", "n_epochs"):
            if key in ppo and ppo[key] < 1:
                raise HyperparameterError(f"{source}: {key} expected an int >= 1, got {ppo[key]}")
        rollout = ppo.get("n_steps", 2048) * self.n_envs
        batch = ppo.get("batch_size", 64)
        if rollout < 2 or batch < 2 or batch > rollout:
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
        if not (np.isfinite(self.residual_bound) and 0 <= self.residual_bound <= 2):
            raise HyperparameterError(f"{source}: residual_bound expected a number in [0, 2], got {self.residual_bound!r}")
        if self.residual_bound > 0 and (self.action_center is not None or self.action_scale != 1.0):
            raise HyperparameterError(
                f"{source}: a residual policy's action is a correction (residual_bound); expected action_center null and "
                f"action_scale 1, got {self.action_center!r}, {self.action_scale!r}"
            )

    def ppo_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for ``stable_baselines3.PPO`` (activation names resolved)."""
        import torch

        kw = {k: v for k, v in self.ppo.items() if k != "policy"}
        for key in ("learning_rate", "clip_range"):
            if isinstance(kw.get(key), str):
                kw[key] = linear_schedule(kw[key])
        pk = dict(kw.get("policy_kwargs", {}))
        if "activation_fn" in pk:
            pk["activation_fn"] = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}[pk["activation_fn"]]
        if pk:
            kw["policy_kwargs"] = pk
        return kw

    def to_json(self) -> dict[str, Any]:
        return {**{f.name: getattr(self, f.name) for f in fields(self) if f.name != "ppo"}, **self.ppo}


def linear_schedule(text: str) -> Any:
    """rl-baselines3-zoo's ``lin_<value>``: decays linearly from value to 0 over training."""
    from stable_baselines3.common.utils import LinearSchedule

    return LinearSchedule(float(text[4:]), 0.0, 1.0)


def _is_linear(text: str) -> bool:
    try:
        return text.startswith("lin_") and float(text[4:]) > 0
    except ValueError:
        return False


def _type_name(t: type | tuple[type, ...]) -> str:
    return " or ".join(x.__name__ for x in (t if isinstance(t, tuple) else (t,)))


def _coerce(name: str, val: Any, typ: Any, source: str) -> Any:
    typ_s = str(typ)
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


def make_training_env(env_id: str, env_kwargs: dict[str, Any], spec: TrainingSpec, full_episode: bool = False) -> Any:
    """One env as PPO sees it: shorter episodes (unless ``full_episode``), penalty, scale, action repeat."""
    import gymnasium as gym

    import sj_gym
    from sj_gym.wrappers import ActionRepeat, AffineAction, RandomStartTime, RewardScale, ScaleObservation, TerminationPenalty

    if full_episode:
        env = sj_gym.make(env_id, **env_kwargs)
    else:
        kw = {**env_kwargs, **spec.train_env_kwargs}
        scenario = sj_gym.with_overrides(gym.spec(env_id).kwargs["scenario"], **kw)
        env = gym.make(env_id, max_episode_steps=max(1, round(spec.train_episode_seconds / scenario.dt)), **kw)
        if spec.termination_penalty:
            env = TerminationPenalty(env, spec.termination_penalty)
        if spec.reward_scale != 1.0:
            env = RewardScale(env, spec.reward_scale)
        if spec.train_start_time_max > 0:
            env = RandomStartTime(env, spec.train_start_time_max)
    if spec.residual_bound > 0:
        from agents.residual import ResidualOnAdaptiveInverse

        env = ResidualOnAdaptiveInverse(env, spec.residual_bound)
    if spec.action_center is not None or spec.action_scale != 1.0:
        env = AffineAction(env, action_center(env, spec), spec.action_scale)
    if spec.obs_scale is not None:
        env = ScaleObservation(env, policy_obs_scale(spec))
    return ActionRepeat(env, spec.action_repeat) if spec.action_repeat > 1 else env


def policy_obs_scale(spec: TrainingSpec) -> np.ndarray | None:
    """The divisors of the policy's observation: the env's 16, and 1 for a residual policy's 6 base commands."""
    if spec.obs_scale is None:
        return None
    return np.concatenate([spec.obs_scale, np.ones(6)]) if spec.residual_bound > 0 else np.asarray(spec.obs_scale)


def action_center(env: Any, spec: TrainingSpec) -> np.ndarray:
    """The AffineAction centre for ``spec`` on ``env`` (from the env's public prior only)."""
    from sj_gym.wrappers import trim_action

    if spec.action_center == "trim":
        return trim_action(env)
    return np.full(
        getattr(env, "single_action_space", env.action_space).shape,
        0.0 if spec.action_center is None else float(spec.action_center),
    )


class PPOController(Controller):
    """A trained policy of a train.py run behind the Controller interface (deterministic actions).

    Observations are normalized with the run's saved VecNormalize statistics; each
    decision is held for ``action_repeat`` base steps, exactly as ``ActionRepeat`` did
    in training. A residual policy (``residual_bound`` > 0) corrects the adaptive inverse,
    which runs every step (:mod:`agents.residual`); a recurrent one (RecurrentPPO) carries
    its LSTM state per episode. Works on one observation (16,) or a batch (N, 16).
    """

    name = "ppo"

    def __init__(
        self,
        model: Any,
        obs_rms: Any,
        clip_obs: float,
        epsilon: float,
        action_repeat: int,
        label: str,
        center: np.ndarray | None = None,
        scale: float = 1.0,
        obs_scale: Any = None,
        residual_bound: float = 0.0,
        prior: Any = None,
    ) -> None:
        self.model = model
        self._center = np.zeros(model.action_space.shape) if center is None else np.asarray(center)
        self._obs_scale = None if obs_scale is None else np.asarray(obs_scale, dtype=np.float64)
        self._scale = scale
        self._obs_rms = obs_rms
        self._clip_obs = clip_obs
        self._eps = epsilon
        self.action_repeat = action_repeat
        self.name = label
        self.residual_bound = residual_bound
        self._base = None
        if residual_bound > 0:
            self._base = AdaptiveInverseController(prior)
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        self._k = 0
        self._action: np.ndarray | None = None
        self._lstm: tuple[Any, Any] | None = None
        if self._base is not None:
            self._base.reset(seed)

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        if self._obs_scale is not None:
            from sj_gym.wrappers import scale_observation

            obs = scale_observation(obs, self._obs_scale, 10.0)
        if self._obs_rms is None:
            return obs.astype(np.float32)
        z = (obs - self._obs_rms.mean) / np.sqrt(self._obs_rms.var + self._eps)
        return np.clip(z, -self._clip_obs, self._clip_obs).astype(np.float32)

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs)
        a_base = self._base.act(obs) if self._base is not None else None  # the base controller acts every step
        if self._k % self.action_repeat == 0 or self._action is None:
            from sj_gym.wrappers import affine_action

            if a_base is not None:
                obs = residual_observation(obs, a_base)
            z = self.normalize(obs)
            rows = z.reshape(-1, z.shape[-1])
            if is_recurrent(self.model):
                action, self._lstm = row_wise_recurrent_actions(self.model, rows, self._lstm)
            else:
                action = row_wise_actions(self.model, rows)
            action = np.clip(action[0] if z.ndim == 1 else action, -1.0, 1.0)
            self._action = action if a_base is not None else affine_action(action, self._center, self._scale)
        self._k += 1
        if a_base is not None:
            return residual_action(a_base, self._action, self.residual_bound)
        return self._action.copy()

    def diagnostics(self) -> dict[str, Any]:
        return self._base.diagnostics() if self._base is not None else {}

    @classmethod
    def load(cls, path: str, env: Any) -> PPOController:
        """From a run directory (best model, else final model) or a model file inside one."""
        import pickle

        import torch

        torch.set_num_threads(1)  # small nets: as fast, and the same summation order on every run

        p = Path(path)
        if p.is_dir():
            run_dir = p
            named = p / f"{p.name.rsplit('_', 1)[0]}.zip"  # rl-trained-agents' <EnvName>_<n>/<EnvName>.zip
            candidates = [p / "best_model.zip", p / "model.zip", named]
            model_path = next((c for c in candidates if c.is_file()), None)
            if model_path is None:
                raise FileNotFoundError(f"ppo:{path}: no best_model.zip, model.zip or {named.name} in the run directory")
        elif p.is_file():
            model_path, run_dir = p, p.parent if (p.parent / "config.json").is_file() else p.parent.parent
        else:
            raise FileNotFoundError(f"ppo:{path}: no such run directory or model file")
        cfg_path = run_dir / "config.json"
        if not cfg_path.is_file():
            raise FileNotFoundError(f"ppo:{path}: {cfg_path} missing (not a train.py run directory)")
        try:
            cfg = json.loads(cfg_path.read_text())
            spec = cfg["hyperparams_resolved"]
            if not isinstance(spec, dict):
                raise TypeError(f"hyperparams_resolved is a {type(spec).__name__}")
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ValueError(
                f"ppo:{path}: {cfg_path} is not a train.py config ({type(exc).__name__}: {exc}); "
                "expected the JSON object train.py writes, with 'hyperparams_resolved'"
            ) from None
        tspec = TrainingSpec.from_mapping(dict(spec), f"ppo:{path} ({cfg_path.name})")  # every key checked, named
        algo = cfg.get("algo", "ppo")
        if algo not in ALGOS:
            raise ValueError(f"ppo:{path}: {cfg_path} names algo {algo!r}; expected one of {list(ALGOS)}")
        try:
            model = algo_class(algo).load(model_path, device="cpu")
        except Exception as exc:  # SB3 raises several types on a corrupt zip
            raise ValueError(f"ppo:{path}: cannot load model {model_path} ({type(exc).__name__}: {exc})") from None
        obs_space = getattr(env, "single_observation_space", env.observation_space)  # a batched env: per sub-env
        act_space = getattr(env, "single_action_space", env.action_space)
        expected_obs = (obs_space.shape[0] + (6 if tspec.residual_bound > 0 else 0),)
        if model.observation_space.shape != expected_obs or model.action_space.shape != act_space.shape:
            raise ValueError(
                f"ppo:{path}: model spaces {model.observation_space.shape}/{model.action_space.shape} do not match the env's "
                f"{obs_space.shape}/{act_space.shape}"
            )
        obs_rms, clip_obs, eps = None, 10.0, 1e-8
        if tspec.normalize and tspec.normalize.get("norm_obs", True):  # the policy needs the observation statistics
            stats = run_dir / "vecnormalize.pkl"
            if not stats.is_file():
                raise FileNotFoundError(f"ppo:{path}: the model was trained on normalized observations but {stats} is missing")
            try:
                with open(stats, "rb") as fh:
                    vn = pickle.load(fh)
            except Exception as exc:
                raise ValueError(f"ppo:{path}: cannot read {stats} ({type(exc).__name__}: {exc})") from None
            if vn.norm_obs:
                obs_rms, clip_obs, eps = vn.obs_rms, vn.clip_obs, vn.epsilon
        label = f"{algo}:{run_dir.name}"
        return cls(
            model,
            obs_rms,
            clip_obs,
            eps,
            tspec.action_repeat,
            label,
            action_center(env, tspec),
            tspec.action_scale,
            policy_obs_scale(tspec),
            tspec.residual_bound,
            env.unwrapped.prior,
        )


ALGOS = ("ppo", "residual-ppo", "recurrent-ppo")  # train.py --algo: PPO, PPO on the adaptive inverse, sb3-contrib RecurrentPPO


def algo_class(algo: str) -> Any:
    """The SB3 class that trains and loads ``algo``."""
    if algo == "recurrent-ppo":
        try:
            from sb3_contrib import RecurrentPPO
        except ImportError:
            raise ImportError('recurrent-ppo needs sb3-contrib: pip install -e ".[train]"') from None
        return RecurrentPPO
    from stable_baselines3 import PPO

    return PPO


def is_recurrent(model: Any) -> bool:
    return hasattr(model.policy, "lstm_actor")


def _matvec(h: Any, weight: Any) -> Any:
    """``h @ weight.T`` as an elementwise product summed over the input axis: the same order for every row, any batch."""
    return (h[:, :, None] * weight.T[None]).sum(1)


def _linear(h: Any, layer: Any) -> Any:
    """``layer(h)`` for an nn.Linear, batch-independent (:func:`_matvec`)."""
    return _matvec(h, layer.weight) + layer.bias


def row_wise_recurrent_actions(model: Any, z: np.ndarray, state: tuple[Any, Any] | None) -> tuple[np.ndarray, tuple[Any, Any]]:
    """A RecurrentPPO policy's deterministic actions for the rows of ``z`` and the next LSTM state, batch-independent
    (see :func:`row_wise_actions`). ``state`` None: the episodes start (zero state, as sb3-contrib's episode_start)."""
    import torch

    policy = model.policy
    lstm = policy.lstm_actor
    if lstm.num_layers != 1 or lstm.bidirectional:
        raise ValueError("row_wise_recurrent_actions: expected a one-layer, one-directional LSTM")
    with torch.no_grad():
        x = torch.as_tensor(z, dtype=torch.float32)
        if state is None:
            h = torch.zeros(len(x), lstm.hidden_size)
            c = torch.zeros(len(x), lstm.hidden_size)
        else:
            h, c = state
        gates = _matvec(x, lstm.weight_ih_l0) + lstm.bias_ih_l0 + _matvec(h, lstm.weight_hh_l0) + lstm.bias_hh_l0
        i, f, g, o = gates.chunk(4, dim=1)  # PyTorch's gate order
        c = torch.sigmoid(f) * c + torch.sigmoid(i) * torch.tanh(g)
        h = torch.sigmoid(o) * torch.tanh(c)
        out = h
        for layer in [*policy.mlp_extractor.policy_net, policy.action_net]:
            out = _linear(out, layer) if isinstance(layer, torch.nn.Linear) else layer(out)
    return np.clip(out.numpy(), model.action_space.low, model.action_space.high), (h, c)


def row_wise_actions(model: Any, z: np.ndarray) -> np.ndarray:
    """The deterministic actions of an SB3 MLP policy for the rows of ``z``, with arithmetic independent of the batch.

    torch's matrix products round by batch size (one row takes a matrix-vector kernel, two rows another blocking
    than three), so one episode and a batch of episodes would get actions differing in the last bits, and the
    episodes would drift apart. Here each Linear layer is an elementwise product summed over its input axis, in
    the same order for every row: the same policy (to float32 round-off of predict's), the same bits in any batch.
    Other policy structures fall back to ``model.predict``.
    """
    import torch
    from stable_baselines3.common.torch_layers import FlattenExtractor

    policy = model.policy
    layers = [*getattr(getattr(policy, "mlp_extractor", None), "policy_net", ()), getattr(policy, "action_net", None)]
    if not isinstance(getattr(policy, "pi_features_extractor", None), FlattenExtractor) or layers[-1] is None:
        return model.predict(z, deterministic=True)[0]
    with torch.no_grad():
        h = torch.as_tensor(z, dtype=torch.float32)
        for layer in layers:
            h = _linear(h, layer) if isinstance(layer, torch.nn.Linear) else layer(h)
    low, high = model.action_space.low, model.action_space.high
    return np.clip(h.numpy(), low, high)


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
