"""The training VecEnvs of the learned contenders: sj_gym's native batched env running the pipeline
(:mod:`agents.learning.pipeline`, :mod:`agents.learning.vec_env`; the default), or, ``--vec-env dummy | subproc``, one
env per row as the policy sees it through :mod:`sj_gym.wrappers`' single-env wrappers (shorter episodes, robust error
reward, termination penalty, control cost, reward scale, random start, residual wrapper, affine action, scaled
observation, action repeat), equal to the pipeline row for row (``tests/test_vector.py``).

Evaluation always runs the unwrapped-reward env for the full scenario; the policy controller
(:mod:`agents.learning.policy`) reproduces ``ActionRepeat``'s schedule itself.
"""

from __future__ import annotations

from typing import Any

from agents.errors import InputError
from agents.learning.hyperparams import TrainingSpec
from agents.learning.pipeline import action_center, policy_obs_scale
from agents.learning.terms import TermCost, costs

VEC_ENVS = ("native", "dummy", "subproc")


def make_training_env(
    env_id: str, env_kwargs: dict[str, Any], spec: TrainingSpec, full_episode: bool = False, row: dict[str, Any] | None = None
) -> Any:
    """One env as the learner sees it: shorter episodes (unless ``full_episode``), robust error reward, penalty, control
    cost, scale, action repeat; ``row``: its row's own overrides, over ``train_env_kwargs`` (a mixed batch's)."""
    import gymnasium as gym

    import sj_gym
    from sj_gym.wrappers import (
        ActionRepeat,
        AffineAction,
        ControlCost,
        RandomStartTime,
        RewardScale,
        RobustErrorReward,
        ScaleObservation,
        TerminationPenalty,
    )

    if full_episode:
        env = sj_gym.make(env_id, **env_kwargs)
    else:
        kw = {**env_kwargs, **spec.train_env_kwargs, **(row or {})}
        scenario = sj_gym.with_overrides(gym.spec(env_id).kwargs["scenario"], **kw)
        env = gym.make(env_id, max_episode_steps=max(1, round(spec.train_episode_seconds / scenario.dt)), **kw)
        if spec.error_scale:
            env = RobustErrorReward(env, spec.error_scale)
        if spec.termination_penalty:
            env = TerminationPenalty(env, spec.termination_penalty)
        if spec.effort_penalty or spec.smoothness_penalty:
            env = ControlCost(env, spec.effort_penalty, spec.smoothness_penalty)
        for cost in costs(spec.terms, scenario.dt, 1):  # the registered reward terms, one row each
            env = TermCost(env, cost)
        if spec.reward_scale != 1.0:
            env = RewardScale(env, spec.reward_scale)
        if spec.train_start_time_max > 0:
            env = RandomStartTime(env, spec.train_start_time_max)
    if spec.residual:
        from agents.controllers.residual import ResidualOnAdaptiveInverse, ResidualOnDesiredControl

        env = (
            ResidualOnDesiredControl(env, spec.residual_bound, spec.action_repeat, spec.residual_ramp, spec.residual_obs_mean)
            if spec.residual_bound > 0
            else ResidualOnAdaptiveInverse(env, spec.residual_action_bound)
        )
    if spec.action_center is not None or spec.action_scale != 1.0:
        env = AffineAction(env, action_center(spec, env.unwrapped.prior), spec.action_scale)
    if spec.obs_scale is not None:
        env = ScaleObservation(env, policy_obs_scale(spec))
    return ActionRepeat(env, spec.action_repeat) if spec.action_repeat > 1 else env


def build_vec_env(
    env_id: str,
    env_kwargs: dict[str, Any],
    spec: TrainingSpec,
    n_envs: int,
    seed: int,
    full_episode: bool,
    vec_env: str = "native",
) -> Any:
    """The training (or, ``full_episode``, the evaluation) VecEnv of ``spec``: native where it can, else Dummy/Subproc."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from agents.learning.vec_env import StackedVecEnv
    from sj_gym.model import JET_LAG_TAU

    def row_of(i: int) -> dict[str, Any]:
        """Row i's own overrides: a training batch's rows are the plain, the noise-free, then the lagged ones."""
        if full_episode:
            return {}
        if i >= n_envs - spec.train_lagged_envs:
            return {"actuator_lag": JET_LAG_TAU}
        if i >= n_envs - spec.train_lagged_envs - spec.train_noise_free_envs:
            return {"sensor_noise": 0.0}
        return {}

    def thunk(i: int) -> Any:
        return lambda: Monitor(make_training_env(env_id, env_kwargs, spec, full_episode=full_episode, row=row_of(i)))

    if vec_env not in VEC_ENVS:
        raise InputError(f"--vec-env: expected one of {list(VEC_ENVS)}, got {vec_env!r}")
    if spec.budget > 0 and vec_env != "native" and not full_episode:
        raise InputError(f"--vec-env: training at a budget (budget {spec.budget:g}) pairs shadow rows in the native "
                       f"batch; expected 'native', got {vec_env!r}")  # fmt: skip
    # native: one batched env per step map (a mixed lagged batch is two, stacked), the residual's base controller in
    # batch (agents.learning.pipeline); row for row the DummyVecEnv stack of sj_gym.wrappers (tests/test_vector.py)
    if vec_env == "native" and not full_episode:
        k, c = spec.train_lagged_envs, spec.train_noise_free_envs
        groups = [(n_envs - k - c, {}), (c, {"sensor_noise": 0.0}), (k, {"actuator_lag": JET_LAG_TAU})]
        parts = [make_native_vec_env(env_id, env_kwargs, spec, size, row) for size, row in groups if size]
        venv = parts[0] if len(parts) == 1 else StackedVecEnv(parts)
        venv.seed(seed)
        return venv
    cls = SubprocVecEnv if (vec_env == "subproc" and not full_episode) else DummyVecEnv
    venv = cls([thunk(i) for i in range(n_envs)])
    venv.seed(seed)
    return venv


def make_native_vec_env(
    env_id: str, env_kwargs: dict[str, Any], spec: TrainingSpec, n_envs: int, row: dict[str, Any] | None = None
) -> Any:
    """The batched env behind SB3's VecEnv API, running ``spec``'s pipeline (:mod:`agents.learning.vec_env`)."""
    import sj_gym
    from agents.learning.vec_env import NativeVecEnv
    from sj_gym.vector import SyntheticJetVectorEnv

    scenario = sj_gym.with_overrides(sj_gym.ENV_IDS[env_id], **{**env_kwargs, **spec.train_env_kwargs, **(row or {})})
    steps = max(1, round(spec.train_episode_seconds / scenario.dt))
    return NativeVecEnv(SyntheticJetVectorEnv(n_envs, scenario=scenario, max_episode_steps=steps), spec)
