"""The learned contenders' pipeline, defined once: batch-first transforms between N sj_gym envs and a policy, built
from a :class:`~agents.learning.hyperparams.TrainingSpec` and the prior.

- **Action** (:class:`ActionMap`): what the policy's output ``r`` in [-1, 1]^6 becomes at each base step:
  :class:`AffineMap` (``action_center``, ``action_scale``), :class:`ResidualOnCommand` (the adaptive inverse's command
  plus ``residual_action_bound * r``) or :class:`ResidualOnUd` (u_d corrected by ``residual_bound * r`` deg before the
  inverse, held, ramped or decided on the hold's mean: :class:`~agents.controllers.residual.ResidualHold`). Each
  also says what the policy observes (the env's observation, and a residual's base command).
- **Observation** (:func:`scale_policy_observation`): the fixed ``obs_scale`` divisors (the 6 base commands: 1).
- **Reward** (:class:`TrainingReward`, training only): the error term (the env's, or the robust one), the
  termination penalty, the effort and jet-rate costs, the registered reward terms (:mod:`agents.learning.terms`: a
  new option is one registration), the scale.
- **Timing**: ``action_repeat`` base steps per decision, the random start time of training episodes.

:class:`agents.learning.vec_env.NativeVecEnv` runs it for training (the reward on, rows that end inside a repeat stop
there), :class:`agents.learning.policy.PolicyController` flies the same maps in inference (one decision every
``action_repeat`` calls). The reward of record stays the env's: evaluation never reads :class:`TrainingReward`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from agents.controllers.residual import (
    BatchedBase,
    ResidualHold,
    check_command_bound,
    residual_action,
    residual_base,
    residual_observation,
    residual_observation_space,
)
from agents.learning.hyperparams import TrainingSpec
from agents.learning.terms import costs
from sj_gym.model import N_ARRAYS
from sj_gym.wrappers import affine_action, control_cost, prior_trim_action, robust_error_cost, scale_observation

OBS_CLIP = 10.0  # the fixed scaling's clip (as VecNormalize's)


class ActionMap:
    """One policy output per row, held over its decision's base steps, and the env actions it gives. ``n`` rows
    (``None``: inference on whatever batch the caller passes, restarted as a whole).

    The driver calls :meth:`start` on (re)starting rows with their reset observation, :meth:`observe` after every
    base step, :meth:`policy_input` and :meth:`decide` at each decision, and :meth:`env_action` before every base step;
    ``active`` masks the rows that take the step (``None``: all)."""

    def observation_space(self, env_space: gym.spaces.Box) -> gym.spaces.Box:
        return env_space

    def start(self, obs: np.ndarray, mask: np.ndarray | None = None, seed: int | None = None) -> None:
        self._obs = obs

    def observe(self, obs: np.ndarray, active: np.ndarray | None = None) -> None:
        self._obs = obs

    def policy_input(self) -> np.ndarray:
        return self._obs

    def decide(self, r: np.ndarray) -> None:  # pragma: no cover - every map overrides it
        raise NotImplementedError

    def env_action(self, active: np.ndarray | None = None) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError


class AffineMap(ActionMap):
    """``clip(center + scale * r, -1, 1)`` (:func:`sj_gym.wrappers.affine_action`), held."""

    def __init__(self, center: np.ndarray, scale: float) -> None:
        self.center, self.scale = np.asarray(center, dtype=np.float64), float(scale)

    def decide(self, r: np.ndarray) -> None:
        self._held = affine_action(r, self.center, self.scale)

    def env_action(self, active: np.ndarray | None = None) -> np.ndarray:
        return self._held


class ResidualOnCommand(ActionMap):
    """The adaptive inverse's command plus ``bound * r`` (normalized units); the inverse acts on every observation,
    laws included, and the policy observes (obs, its command)."""

    def __init__(self, prior: Any, n: int | None, bound: float) -> None:
        self.base, self.bound = BatchedBase(prior, n), check_command_bound(bound)
        self._a_base = np.zeros((n or 1, N_ARRAYS), np.float32)

    def observation_space(self, env_space: gym.spaces.Box) -> gym.spaces.Box:
        return residual_observation_space(env_space)

    def start(self, obs: np.ndarray, mask: np.ndarray | None = None, seed: int | None = None) -> None:
        self._obs = obs
        self.base.reset_rows(mask, seed)
        if mask is None:
            self._a_base = self.base.act(obs, None)
        else:  # the inverse acts on the reset observation (its laws advance)
            self._a_base[mask] = self.base.act(obs, mask)[mask]

    def observe(self, obs: np.ndarray, active: np.ndarray | None = None) -> None:
        self._obs = obs
        fresh = self.base.act(obs, active)
        if active is None:
            self._a_base = fresh
        else:
            self._a_base[active] = fresh[active]

    def policy_input(self) -> np.ndarray:
        return residual_observation(self._obs, self._a_base)

    def decide(self, r: np.ndarray) -> None:
        self._r = r

    def env_action(self, active: np.ndarray | None = None) -> np.ndarray:
        return residual_action(self._a_base, self._r, self.bound)


class ResidualOnUd(ActionMap):
    """u_d corrected by ``bound_deg * r`` deg before the inverse (the variant the theory covers): the inverse acts at
    every base step on the hold's correction (:class:`~agents.controllers.residual.ResidualHold`: held, ``ramp``ed, and
    the policy reading the last observation or, ``mean``, the hold's mean); the policy observes (obs, the uncorrected
    command)."""

    def __init__(
        self, prior: Any, n: int | None, bound_deg: float, hold_steps: int, ramp: bool, mean: bool, base: str = "adaptive-inverse"
    ) -> None:
        self.base = BatchedBase(prior, n, residual_base(base))
        self.hold = ResidualHold(bound_deg, hold_steps, (N_ARRAYS,) if n is None else (n, N_ARRAYS), ramp, mean)

    def observation_space(self, env_space: gym.spaces.Box) -> gym.spaces.Box:
        return residual_observation_space(env_space)

    def _seen(self, obs: np.ndarray) -> np.ndarray:
        return residual_observation(obs, self.base.preview(obs))

    def start(self, obs: np.ndarray, mask: np.ndarray | None = None, seed: int | None = None) -> None:
        self._obs = obs
        self.base.reset_rows(mask, seed)
        self.hold.start(self._seen(obs) if self.hold.averages else None, mask)

    def observe(self, obs: np.ndarray, active: np.ndarray | None = None) -> None:
        self._obs = obs
        if self.hold.averages:  # the hold's mean needs every base step's policy observation
            self.hold.see(self._seen(obs), active)

    def policy_input(self) -> np.ndarray:
        return self.hold.policy_input(None if self.hold.averages else self._seen(self._obs))

    def decide(self, r: np.ndarray) -> None:
        self.hold.decide(r)

    def env_action(self, active: np.ndarray | None = None) -> np.ndarray:
        return self.base.act(self._obs, active, ud_correction=self.hold.correction())


def action_map(spec: TrainingSpec, prior: Any, n: int | None) -> ActionMap:
    """The action map of ``spec`` for ``n`` rows (``None``: inference), from the prior alone."""
    if spec.residual_bound > 0:
        return ResidualOnUd(
            prior, n, spec.residual_bound, spec.action_repeat, spec.residual_ramp, spec.residual_obs_mean, spec.residual_base
        )
    if spec.residual_action_bound > 0:
        return ResidualOnCommand(prior, n, spec.residual_action_bound)
    return AffineMap(action_center(spec, prior), spec.action_scale)


def action_center(spec: TrainingSpec, prior: Any) -> np.ndarray:
    """The affine map's centre: 0, a number, or ``"trim"``, the prior's zero-deflection input (never the truth)."""
    if spec.action_center == "trim":
        return prior_trim_action(prior)
    return np.full(N_ARRAYS, 0.0 if spec.action_center is None else float(spec.action_center))


def policy_obs_scale(spec: TrainingSpec) -> np.ndarray | None:
    """The divisors of the policy's observation: the env's 16, and 1 for a residual policy's 6 base commands."""
    if spec.obs_scale is None:
        return None
    return np.concatenate([spec.obs_scale, np.ones(N_ARRAYS)]) if spec.residual else np.asarray(spec.obs_scale)


def scale_policy_observation(obs: np.ndarray, scale: np.ndarray | None) -> np.ndarray:
    """The policy's observation after the fixed scaling (``None``: as float32)."""
    return np.asarray(obs, dtype=np.float32) if scale is None else scale_observation(obs, scale, OBS_CLIP)


def policy_observation_space(spec: TrainingSpec, env_space: gym.spaces.Box, amap: ActionMap) -> gym.spaces.Box:
    space = amap.observation_space(env_space)
    return space if spec.obs_scale is None else gym.spaces.Box(-OBS_CLIP, OBS_CLIP, space.shape, np.float32)


class TrainingReward:
    """The training reward of one base step for ``n`` rows, in :mod:`sj_gym.wrappers`' order: the error term (the
    env's reward, or ``-robust_error_cost`` with ``error_scale`` > 0), minus the termination penalty, minus the
    control cost (effort and jet rate, its previous deflection per row), minus each registered reward term's cost
    (:mod:`agents.learning.terms`), times the scale. Rows not stepped get 0."""

    def __init__(self, spec: TrainingSpec, dt: float, n: int) -> None:
        self.dt, self.error_scale, self.penalty = dt, spec.error_scale, spec.termination_penalty
        self.effort, self.smoothness, self.scale = spec.effort_penalty, spec.smoothness_penalty, spec.reward_scale
        self.terms = costs(spec.terms, dt, n)  # the registered reward terms (agents.learning.terms)
        self._u_prev = np.zeros((n, N_ARRAYS))
        self._u_valid = np.zeros(n, dtype=bool)  # a row's episode has taken a step (its rate term is defined)

    def restart(self, mask: np.ndarray) -> None:
        self._u_valid[mask] = False
        for term in self.terms:
            term.restart(mask)

    def __call__(self, reward: np.ndarray, info: dict[str, Any], terminated: np.ndarray, active: np.ndarray | None) -> np.ndarray:
        if self.error_scale:  # idle rows: e = 0, cost 0
            reward = -robust_error_cost(info["e"], self.dt, self.error_scale)
        reward = reward - self.penalty * terminated
        if self.effort or self.smoothness:
            reward = reward - self._control_cost(info["u"], active)
        for term in self.terms:
            reward = reward - term(info, active)
        return reward * self.scale

    def _control_cost(self, u: np.ndarray, active: np.ndarray | None) -> np.ndarray:
        u = np.asarray(u, dtype=np.float64)
        prev = np.where(self._u_valid[:, None], self._u_prev, u)  # a row's first step: no change, a rate term of 0
        cost = control_cost(u, prev, self.dt, self.effort, self.smoothness)
        stepped = np.ones(len(u), dtype=bool) if active is None else active
        self._u_prev[stepped] = u[stepped]
        self._u_valid |= stepped
        return np.where(stepped, cost, 0.0)
