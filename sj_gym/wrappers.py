"""Training-side wrappers. Each changes only how an agent sees the env, never the physics or the reward of record.

``evaluate.py`` reproduces exactly the same decision schedule when it runs a learned
policy (see ``agents.learning.policy.PolicyController``), so metrics stay per base step.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from sj_gym._validation import SJGymValueError


class ActionRepeat(gym.Wrapper):
    """Hold each action for ``repeat`` base steps (agent step = repeat * dt); rewards are summed.

    Why: at dt = 0.01 s a discount of 0.99 looks ~1 s ahead, shorter than the open-loop
    unstable mode (time constant 2.2 s); with repeat 5 the same discount spans ~5 s.
    The episode ends at the first base step that terminates or truncates; ``info`` is
    the last base step's, with ``info["repeat_steps"]`` base steps taken.
    """

    def __init__(self, env: gym.Env, repeat: int) -> None:
        if not isinstance(repeat, int) or repeat < 1:
            raise SJGymValueError(f"repeat: expected an int >= 1, got {repeat!r}")
        super().__init__(env)
        self.repeat = repeat

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        total = 0.0
        for i in range(self.repeat):  # noqa: B007 - i is read after the loop
            obs, reward, terminated, truncated, info = self.env.step(action)
            total += reward
            if terminated or truncated:
                break
        info["repeat_steps"] = i + 1
        return obs, total, terminated, truncated, info


class TerminationPenalty(gym.Wrapper):
    """Subtract ``penalty`` from the reward of a terminating step (leaving the safe envelope).

    Why: with a reward of -dt ||e||^2 per step, diverging early can *raise* the return
    (fewer negative rewards). A penalty larger than any episode's ISE removes that incentive.
    """

    def __init__(self, env: gym.Env, penalty: float) -> None:
        if not np.isfinite(penalty) or penalty < 0:
            raise SJGymValueError(f"penalty: expected a finite number >= 0, got {penalty!r}")
        super().__init__(env)
        self.penalty = float(penalty)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, float(reward) - (self.penalty if terminated else 0.0), terminated, truncated, info


def robust_error_cost(e: np.ndarray, dt: float, scale: float) -> np.ndarray:
    """``dt * scale**2 * log1p(||e||^2 / scale**2)`` per row: the ISE's integrand ``dt ||e||^2`` where ``||e|| << scale``
    (the two differ by under ``||e||^4 / (2 scale**2)`` times dt), logarithmic where ``||e|| >> scale``; shared by
    :class:`RobustErrorReward` and the native training batch."""
    e = np.asarray(e, dtype=np.float64)
    return dt * scale**2 * np.log1p((e**2).sum(axis=-1) / scale**2)


class RobustErrorReward(gym.Wrapper):
    """Train on ``-robust_error_cost(info["e"])`` instead of the env's ``-dt ||e||^2`` (a Cauchy loss on the error).

    Why: the squared error spans about five decades between a diverging episode (|e| ~ x_max) and a good tracker
    (|e| ~ 0.02 deg/s), so the return's scale, and the critic's targets, are set by the divergent phase, and the
    late improvements the benchmark measures are noise to the critic. The log compresses the divergent end only:
    below ``scale`` the reward is the ISE's own, so a policy near the target regime is trained on the ISE.
    Apply it first, on the env (the penalty and scale wrappers then act on it); the reward of record stays the env's.
    """

    def __init__(self, env: gym.Env, scale: float) -> None:
        if not np.isfinite(scale) or scale <= 0:
            raise SJGymValueError(f"scale: expected a finite number > 0 (deg/s), got {scale!r}")
        super().__init__(env)
        self.scale = float(scale)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, _, terminated, truncated, info = self.env.step(action)
        reward = -float(robust_error_cost(info["e"], self.env.unwrapped.scenario.dt, self.scale))
        return obs, reward, terminated, truncated, info


def control_cost(u: np.ndarray, u_prev: np.ndarray | None, dt: float, effort: float, smoothness: float) -> np.ndarray:
    """``effort * dt * ||u||^2 + smoothness * ||u - u_prev||_1`` per row (0 rate term where ``u_prev`` is None): the
    integrands of the benchmark's control-effort and smoothness metrics (``agents.benchmark.episodes``), shared by
    :class:`ControlCost` and the native training batch."""
    u = np.asarray(u, dtype=np.float64)
    cost = effort * dt * (u**2).sum(axis=-1)
    if u_prev is not None and smoothness:
        cost = cost + smoothness * np.abs(u - u_prev).sum(axis=-1)
    return cost


class ControlCost(gym.Wrapper):
    """Subtract an effort and an action-rate cost on the jets' deflections ``info["u"]`` from the training reward.

    Why: the benchmark scores control effort (the integral of ||u||^2) and smoothness (mean |du/dt|) beside the
    ISE, and a policy trained on the ISE alone spends both freely (it passes gyro noise on to the jets). These are
    the same integrands, weighted, in the training objective only: the reward of record stays the env's.
    """

    def __init__(self, env: gym.Env, effort: float, smoothness: float) -> None:
        for name, val in (("effort", effort), ("smoothness", smoothness)):
            if not np.isfinite(val) or val < 0:
                raise SJGymValueError(f"{name}: expected a finite number >= 0, got {val!r}")
        super().__init__(env)
        self.effort, self.smoothness = float(effort), float(smoothness)
        self._u_prev: np.ndarray | None = None

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        self._u_prev = None
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        u = np.asarray(info["u"], dtype=np.float64)
        cost = control_cost(u, self._u_prev, self.env.unwrapped.scenario.dt, self.effort, self.smoothness)
        self._u_prev = u.copy()
        return obs, float(reward) - float(cost), terminated, truncated, info


class RewardScale(gym.RewardWrapper):
    """Multiply rewards by a constant (keeps the return an exact multiple of the ISE)."""

    def __init__(self, env: gym.Env, scale: float) -> None:
        if not np.isfinite(scale) or scale <= 0:
            raise SJGymValueError(f"scale: expected a finite number > 0, got {scale!r}")
        super().__init__(env)
        self.scale = float(scale)

    def reward(self, reward: float) -> float:
        return self.scale * float(reward)


def affine_action(a: np.ndarray, center: np.ndarray, scale: float) -> np.ndarray:
    """``clip(center + scale * a, -1, 1)``: the map :class:`AffineAction` applies (shared with evaluation)."""
    return np.clip(center + scale * np.asarray(a, dtype=np.float64), -1.0, 1.0).astype(np.float32)


def trim_action(env: gym.Env) -> np.ndarray:
    """The normalized action at which the *prior's* initial jet estimates give zero deflection: v = theta1(0) / theta2(0).

    Uses only the public prior (what a designer knows), never the truth.
    """
    return prior_trim_action(env.unwrapped.prior)


def prior_trim_action(prior: Any) -> np.ndarray:
    """:func:`trim_action` of a prior: ``voltage_to_action(theta1(0) / theta2(0))``."""
    return prior.voltage_to_action(prior.theta1_init / prior.theta2_init)


class AffineAction(gym.ActionWrapper):
    """The agent's a' in [-1, 1]^6 maps to ``center + scale * a'`` of the env's action.

    Why: the env's full range spans about 30 deg of deflection per array; the paper's
    controller uses a few. A narrower range centred near the trim input makes the
    initial policy's noise a small disturbance instead of a large one.
    """

    def __init__(self, env: gym.Env, center: np.ndarray | float, scale: float) -> None:
        if not np.isfinite(scale) or not 0 < scale <= 2:
            raise SJGymValueError(f"scale: expected a number in (0, 2], got {scale!r}")
        super().__init__(env)
        self.center = np.broadcast_to(np.asarray(center, dtype=np.float64), env.action_space.shape).copy()
        self.scale = float(scale)

    def action(self, action: Any) -> np.ndarray:
        return affine_action(action, self.center, self.scale)


class RandomStartTime(gym.Wrapper):
    """Start each episode at a time drawn uniformly from the step grid in [0, t_max] (reset option ``t0``).

    Why: short training episodes that always start at t = 0 never see the later parts of
    the reference (Eq. 36 adds sin(2t) at 50 s). The draw uses its own generator, seeded
    from the reset seed, so episodes stay reproducible.
    """

    def __init__(self, env: gym.Env, t_max: float) -> None:
        if not np.isfinite(t_max) or t_max < 0:
            raise SJGymValueError(f"t_max: expected a finite number >= 0, got {t_max!r}")
        super().__init__(env)
        self.t_max = float(t_max)
        self._rng = np.random.default_rng()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        dt = self.env.unwrapped.scenario.dt
        t0 = dt * int(self._rng.integers(0, round(self.t_max / dt) + 1))
        return self.env.reset(seed=seed, options={**(options or {}), "t0": t0})


def scale_observation(obs: np.ndarray, scale: np.ndarray, clip: float) -> np.ndarray:
    """``clip(obs / scale, -clip, clip)`` as float32: the map :class:`ScaleObservation` applies (shared with evaluation)."""
    return np.clip(np.asarray(obs, dtype=np.float64) / scale, -clip, clip).astype(np.float32)


class ScaleObservation(gym.ObservationWrapper):
    """Divide each observation entry by a fixed, documented scale and clip to [-clip, clip].

    Why: running normalization (VecNormalize) of this task is dominated by the early,
    diverging episodes (|x| up to x_max), which shrinks the fine tracking errors of a
    stabilizing policy to tiny inputs. Fixed scales of the size of a tracked signal keep
    a 0.01 deg/s error visible throughout training.
    """

    def __init__(self, env: gym.Env, scale: Any, clip: float = 10.0) -> None:
        scale = np.asarray(scale, dtype=np.float64)
        if scale.shape != env.observation_space.shape or not np.all(scale > 0):
            raise SJGymValueError(f"obs_scale: expected {env.observation_space.shape[0]} positive numbers, got {scale.tolist()}")
        super().__init__(env)
        self.scale, self.clip = scale, float(clip)
        self.observation_space = gym.spaces.Box(-self.clip, self.clip, env.observation_space.shape, np.float32)

    def observation(self, observation: Any) -> np.ndarray:
        return scale_observation(observation, self.scale, self.clip)
