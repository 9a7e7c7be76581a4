"""A learned policy of a ``train.py`` run as a :class:`~agents.controllers.base.Controller`, with batch-independent forward passes.

``policy:RUN_DIR`` (``ppo:RUN_DIR``: a legacy alias, kept because committed results name their rows with it) loads any contender: plain, residual or recurrent PPO, SAC or TQC
(plain or residual), as the run's config.json names it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from agents.controllers.base import Controller
from agents.errors import InputError
from agents.learning.algorithms import ALGORITHMS, algorithm
from agents.learning.forward import network_of
from agents.learning.hyperparams import TrainingSpec
from agents.learning.pipeline import action_map, policy_obs_scale, scale_policy_observation


class PolicyController(Controller):
    """A trained policy of a train.py run behind the Controller interface (deterministic actions).

    It flies the run's pipeline (:mod:`agents.learning.pipeline`) in inference: the same action map (affine, or a
    residual on the adaptive inverse, which then acts every step), one decision every ``action_repeat`` calls as
    training's ``action_repeat`` held it, the fixed observation scaling, then the run's saved VecNormalize
    statistics. A recurrent policy (RecurrentPPO) carries its LSTM state per episode. Works on one observation (16,)
    or a batch (N, 16), restarted as a whole by :meth:`reset`.
    """

    name = "policy"

    def __init__(
        self, model: Any, obs_rms: Any, clip_obs: float, epsilon: float, spec: TrainingSpec, label: str, prior: Any
    ) -> None:
        self.model = model
        self.network = network_of(model)  # the deterministic forward pass (agents.learning.forward), checked at load
        self.spec, self.name, self.action_repeat = spec, label, spec.action_repeat
        self.residual_bound = spec.residual_bound  # deg on u_d (0: none, or a residual on the command)
        self._obs_scale = policy_obs_scale(spec)
        self._obs_rms, self._clip_obs, self._eps = obs_rms, clip_obs, epsilon
        self.prior = prior  # a residual's base (its training prior, one object per training env: training_prior)
        self._map = action_map(spec, prior, None)
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        self._k = 0
        self._lstm: tuple[Any, Any] | None = None
        self._seed = seed

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        obs = scale_policy_observation(obs, self._obs_scale) if self._obs_scale is not None else obs
        if self._obs_rms is None:
            return np.asarray(obs).astype(np.float32)
        z = (obs - self._obs_rms.mean) / np.sqrt(self._obs_rms.var + self._eps)
        return np.clip(z, -self._clip_obs, self._clip_obs).astype(np.float32)

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs, amap = np.asarray(obs), self._map
        if self._k == 0:
            amap.start(obs, None, self._seed)
        else:
            amap.observe(obs)
        if self._k % self.action_repeat == 0:
            amap.decide(self._decide(amap.policy_input()))
        self._k += 1
        return np.array(amap.env_action())

    def _decide(self, policy_obs: np.ndarray) -> np.ndarray:
        """The policy's deterministic output in [-1, 1] for one observation or a batch (row-wise forward passes; a
        recurrent policy carries its LSTM state)."""
        z = self.normalize(policy_obs)
        rows = z.reshape(-1, z.shape[-1])
        action, self._lstm = self.network.act(rows, self._lstm)
        return np.clip(action[0] if z.ndim == 1 else action, -1.0, 1.0)

    def stacks_with(self, other: Any) -> bool:
        """The same pipeline: the same resolved hyperparameters, prior and network kind (a contender's seeds)."""
        return (
            type(other) is PolicyController
            and other.spec == self.spec
            and other.prior is self.prior
            and type(other.network) is type(self.network)
        )

    def stacked(self, runs: list[Any]) -> StackedRuns:
        return StackedRuns(runs)

    @property
    def base(self) -> Any:
        """A residual policy's adaptive inverse (its training prior's), or None."""
        batched = getattr(self._map, "base", None)
        return None if batched is None else batched.ctrl

    def diagnostics(self) -> dict[str, Any]:
        return self.base.diagnostics() if self.base is not None else {}

    @classmethod
    def load(cls, path: str, env: Any, prefix: str = "policy") -> PolicyController:
        """From a run directory (best model, else final model) or a model file inside one; ``prefix`` names the spec
        (``policy`` or its alias ``ppo``) in error messages."""
        import pickle

        p = Path(path)
        if p.is_dir():
            run_dir = p
            named = p / f"{p.name.rsplit('_', 1)[0]}.zip"  # rl-trained-agents' <EnvName>_<n>/<EnvName>.zip
            candidates = [p / "best_model.zip", p / "model.zip", named]
            model_path = next((c for c in candidates if c.is_file()), None)
            if model_path is None:
                raise FileNotFoundError(f"{prefix}:{path}: no best_model.zip, model.zip or {named.name} in the run directory")
        elif p.is_file():
            model_path, run_dir = p, p.parent if (p.parent / "config.json").is_file() else p.parent.parent
        else:
            hint = (
                " (the reference policies live in the repository's policies/ folder, which a wheel does not install: "
                "clone the repository and give the path to it)"
                if str(path).startswith("policies") else ""
            )  # fmt: skip
            raise FileNotFoundError(f"{prefix}:{path}: no such run directory or model file{hint}")
        try:
            import torch  # noqa: F401  (a clear error before SB3 fails on it)
        except ImportError:
            raise ImportError(
                f'{prefix}:{path}: a learned policy needs torch and stable-baselines3: pip install "sj-gym[train]"'
            ) from None
        cfg_path = run_dir / "config.json"
        if not cfg_path.is_file():
            raise FileNotFoundError(f"{prefix}:{path}: {cfg_path} missing (not a train.py run directory)")
        try:
            cfg = json.loads(cfg_path.read_text())
            spec = cfg["hyperparams_resolved"]
            if not isinstance(spec, dict):
                raise InputError(f"hyperparams_resolved is a {type(spec).__name__}")
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise InputError(
                f"{prefix}:{path}: {cfg_path} is not a train.py config ({type(exc).__name__}: {exc}); "
                "expected the JSON object train.py writes, with 'hyperparams_resolved'"
            ) from None
        tspec = TrainingSpec.from_mapping(dict(spec), f"{prefix}:{path} ({cfg_path.name})")  # every key checked, named
        algo = cfg.get("algo", "ppo")
        if algo not in ALGORITHMS:
            raise InputError(f"{prefix}:{path}: {cfg_path} names algo {algo!r}; expected one of {list(ALGORITHMS)}")
        try:
            model = algorithm(algo).learner_class().load(model_path, device="cpu")
        except Exception as exc:  # SB3 raises several types on a corrupt zip
            raise InputError(f"{prefix}:{path}: cannot load model {model_path} ({type(exc).__name__}: {exc})") from None
        obs_space = getattr(env, "single_observation_space", env.observation_space)  # a batched env: per sub-env
        act_space = getattr(env, "single_action_space", env.action_space)
        expected_obs = (obs_space.shape[0] + (6 if tspec.residual else 0),)
        if model.observation_space.shape != expected_obs or model.action_space.shape != act_space.shape:
            raise InputError(
                f"{prefix}:{path}: model spaces {model.observation_space.shape}/{model.action_space.shape} do not match the env's "
                f"{obs_space.shape}/{act_space.shape}"
            )
        obs_rms, clip_obs, eps = None, 10.0, 1e-8
        if tspec.normalize and tspec.normalize.get("norm_obs", True):  # the policy needs the observation statistics
            best_stats = run_dir / "best_vecnormalize.pkl"  # the statistics the best model was selected with
            stats = best_stats if model_path.name == "best_model.zip" and best_stats.is_file() else run_dir / "vecnormalize.pkl"
            if not stats.is_file():
                raise FileNotFoundError(
                    f"{prefix}:{path}: the model was trained on normalized observations but {stats} is missing"
                )
            try:
                with open(stats, "rb") as fh:
                    vn = pickle.load(fh)
            except Exception as exc:
                raise InputError(f"{prefix}:{path}: cannot read {stats} ({type(exc).__name__}: {exc})") from None
            if vn.norm_obs:
                obs_rms, clip_obs, eps = vn.obs_rms, vn.clip_obs, vn.epsilon
        label = f"{algo}:{run_dir.name}"
        prior = env.unwrapped.prior  # the affine map's trim: the evaluation env's prior; a residual's base: its training's
        if tspec.residual:
            prior = training_prior(cfg, tspec, prior, f"{prefix}:{path}")
        return cls(model, obs_rms, clip_obs, eps, tspec, label, prior)

    @classmethod
    def from_model(
        cls, model: Any, spec: TrainingSpec, env: Any, label: str, vecnormalize: Any = None, prior: Any = None
    ) -> PolicyController:
        """A model in memory (training's validation): the transforms of ``spec``, the observation statistics of the
        training ``vecnormalize`` (if it normalizes observations), a residual's base controller from ``prior``."""
        obs_rms, clip_obs, eps = None, 10.0, 1e-8
        if vecnormalize is not None and vecnormalize.norm_obs:
            obs_rms, clip_obs, eps = vecnormalize.obs_rms, vecnormalize.clip_obs, vecnormalize.epsilon
        return cls(model, obs_rms, clip_obs, eps, spec, label, prior if spec.residual else env.unwrapped.prior)


class StackedRuns(PolicyController):
    """Runs of one pipeline (:meth:`PolicyController.stacks_with`) flown as one batch, run j on rows ``[j n, (j + 1) n)``:
    one action map over every row (a residual's adaptive inverse steps them all at once), each run's normalisation
    and forward pass on its own rows. Every arithmetic step is row-wise, so each row gets the bits of its run flown
    alone (``tests/test_benchmark.py``); a contender's 10 seeds cost about one seed's array overhead."""

    def __init__(self, runs: list[PolicyController]) -> None:  # not PolicyController's: one map over all the runs
        first = runs[0]
        if not all(first.stacks_with(r) for r in runs[1:]):
            raise ValueError("StackedRuns: expected runs of one pipeline (PolicyController.stacks_with)")
        self.runs, self.model, self.network = list(runs), first.model, first.network
        self.spec, self.name, self.action_repeat = first.spec, first.name, first.action_repeat
        self.residual_bound, self.prior = first.residual_bound, first.prior
        self._map = action_map(first.spec, first.prior, None)
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        for run in self.runs:
            run.reset(seed)

    def _decide(self, policy_obs: np.ndarray) -> np.ndarray:
        blocks = np.split(np.asarray(policy_obs), len(self.runs))  # equal blocks (ValueError otherwise)
        return np.concatenate([run._decide(block) for run, block in zip(self.runs, blocks, strict=True)])


_TRAINING_PRIORS: dict[str, Any] = {}  # one Prior per training env: the runs of a contender share it (and stack)


def training_prior(cfg: dict[str, Any], spec: TrainingSpec, env_prior: Any, source: str) -> Any:
    """The prior a residual policy's base controller trained with (its run's env id and env kwargs): the policy learned
    to correct *that* adaptive inverse, so it flies with it on every suite, e.g. with the disturbance model of the
    randomized env's prior on ``paper``. The action map must be the evaluation env's (the same voltages per action).
    A frozen Prior, shared read-only by the runs trained on the same env."""
    import sj_gym

    env_id = cfg.get("env_id")
    if env_id not in sj_gym.ENV_IDS:
        raise InputError(f"{source}: config.json env_id expected one of {sorted(sj_gym.ENV_IDS)}, got {env_id!r}")
    try:
        kwargs = json.loads(cfg.get("env_kwargs", "{}"))
    except (TypeError, ValueError):
        raise InputError(f"{source}: config.json env_kwargs expected a JSON object, got {cfg.get('env_kwargs')!r}") from None
    overrides = {**kwargs, **spec.train_env_kwargs}
    key = json.dumps([env_id, overrides], sort_keys=True, default=repr)
    if key not in _TRAINING_PRIORS:
        _TRAINING_PRIORS[key] = sj_gym.with_overrides(sj_gym.ENV_IDS[env_id], **overrides).prior
    prior = _TRAINING_PRIORS[key]
    for name in ("v_min", "v_max", "dt"):
        if getattr(prior, name) != getattr(env_prior, name):
            raise InputError(
                f"{source}: the policy trained with {name} = {getattr(prior, name)}, the env has {getattr(env_prior, name)}; "
                "expected the same action map and sampling period"
            )
    return prior


def row_wise_actions(model: Any, z: np.ndarray) -> np.ndarray:
    """The deterministic actions of an SB3 policy for the rows of ``z``: the same bits for a row alone, in any batch,
    on any CPU (:mod:`agents.learning.forward`)."""
    return network_of(model).act(z)[0]
