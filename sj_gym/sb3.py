"""An SB3 ``VecEnv`` over the native batched env, with the training wrappers done in batch.

``train.py --vec-env native`` uses it instead of ``DummyVecEnv([Monitor(wrappers(env))] * n)``.
It reproduces, in batch, what that stack does per env: the time limit of
``train_episode_seconds``, :class:`~sj_gym.wrappers.RobustErrorReward`, :class:`~sj_gym.wrappers.TerminationPenalty`, :class:`~sj_gym.wrappers.ControlCost`,
:class:`~sj_gym.wrappers.RewardScale`, :class:`~sj_gym.wrappers.RandomStartTime`,
:class:`~sj_gym.wrappers.AffineAction` (the same ``affine_action`` function),
:class:`~sj_gym.wrappers.ActionRepeat` (sub-envs that end inside a repeat stop there),
SB3's autoreset (``terminal_observation``, ``TimeLimit.truncated``) and Monitor's
``info["episode"]`` statistics.

This is sj_gym's one module that needs stable-baselines3 (the ``train`` extra); nothing else in sj_gym imports it,
so the core package installs and runs without SB3.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvStepReturn
except ImportError:  # pragma: no cover - exercised by tests/test_packaging.py's bare venv
    raise ImportError('sj_gym.sb3 needs stable-baselines3: pip install "sj-gym[train]"') from None

from sj_gym.vector import SyntheticJetVectorEnv
from sj_gym.wrappers import affine_action, control_cost, robust_error_cost, scale_observation


class NativeVecEnv(VecEnv):
    """SB3 view of a :class:`SyntheticJetVectorEnv` (which must use ``max_episode_steps`` for training episodes)."""

    def __init__(
        self,
        venv: SyntheticJetVectorEnv,
        *,
        action_repeat: int = 1,
        termination_penalty: float = 0.0,
        error_scale: float = 0.0,
        reward_scale: float = 1.0,
        action_center: np.ndarray | float = 0.0,
        action_scale: float = 1.0,
        start_time_max: float = 0.0,
        obs_scale: Any = None,
        residual: Any = None,
        effort_penalty: float = 0.0,
        smoothness_penalty: float = 0.0,
    ) -> None:
        import gymnasium as gym

        self.venv = venv
        self.residual = residual  # a residual policy's base controller (agents.controllers.residual.NativeResidual), or None
        obs_space = (
            venv.single_observation_space if residual is None else residual.observation_space(venv.single_observation_space)
        )
        self.obs_scale = None if obs_scale is None else np.asarray(obs_scale, dtype=np.float64)
        if self.obs_scale is not None:
            obs_space = gym.spaces.Box(-10.0, 10.0, obs_space.shape, np.float32)
        super().__init__(venv.num_envs, obs_space, venv.single_action_space)
        self.action_repeat = int(action_repeat)
        self.termination_penalty = float(termination_penalty)
        self.error_scale = float(error_scale)
        self.reward_scale = float(reward_scale)
        self.action_center = np.broadcast_to(np.asarray(action_center, dtype=np.float64), (N := venv.num_envs, 6)).copy()
        self.action_scale = float(action_scale)
        self.start_time_max = float(start_time_max)
        self.effort_penalty, self.smoothness_penalty = float(effort_penalty), float(smoothness_penalty)
        self._u_prev = np.zeros((N, 6))  # ControlCost's previous deflections, per row...
        self._u_valid = np.zeros(N, dtype=bool)  # ...once the row's episode has taken a step
        self._actions: np.ndarray | None = None
        self._raw: np.ndarray | None = None  # the env's last observations (what a residual's base controller reads)
        self._ret = np.zeros(N)
        self._len = np.zeros(N, dtype=np.int64)
        self._t_start = time.time()
        self._rngs = [np.random.default_rng() for _ in range(N)]

    def _start_times(self, mask: np.ndarray) -> dict[str, Any] | None:
        """Reset options drawing each masked sub-env's start time, as RandomStartTime does per env."""
        if self.start_time_max <= 0:
            return None
        dt, t0 = self.venv.scenario.dt, np.zeros(self.num_envs)
        for i in np.flatnonzero(mask):
            t0[i] = dt * int(self._rngs[i].integers(0, round(self.start_time_max / dt) + 1))
        return {"t0": t0}

    def _observe(self, obs: np.ndarray) -> np.ndarray:
        obs = obs.astype(np.float32)  # the single env hands out float32: scale from the same numbers
        if self.residual is not None:
            obs = self.residual.observe(obs)
        return obs if self.obs_scale is None else scale_observation(obs, self.obs_scale, 10.0)

    def reset(self) -> np.ndarray:
        seeds = list(self._seeds) if self._seeds else None
        if seeds is not None and all(s is not None for s in seeds):
            self._rngs = [np.random.default_rng(s) for s in seeds]
        else:
            seeds = None
        obs, _ = self.venv.reset(seed=seeds, options=self._start_times(np.ones(self.num_envs, dtype=bool)))
        self._seeds = []
        self._ret[:] = 0.0
        self._len[:] = 0
        self._u_valid[:] = False
        self._raw = obs.astype(np.float32)
        if self.residual is not None:
            self.residual.reset_rows(np.ones(self.num_envs, dtype=bool), self._raw)
        return self._observe(obs)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        r = np.clip(self._actions, -1.0, 1.0)
        a = affine_action(r, self.action_center, self.action_scale) if self.residual is None else None
        n = self.num_envs
        total = np.zeros(n)
        term_all = np.zeros(n, dtype=bool)
        trunc_all = np.zeros(n, dtype=bool)
        active: np.ndarray | None = None
        held = None if self.residual is None else self.residual.hold(r)
        for _ in range(self.action_repeat):
            if self.residual is not None:  # the base acts every base step; the policy's r is held
                a = self.residual.action(self._raw, held, active)
            obs, rew, term, trunc, info = self.venv.advance(a, active)
            self._raw = obs.astype(np.float32, copy=False)  # (a fresh array each step: not written after)
            if self.residual is not None:
                self.residual.after_step(self._raw, active)
            if self.error_scale:  # as the wrapper stack: the robust error reward first (idle rows: e = 0, cost 0)
                rew = -robust_error_cost(info["e"], self.venv.scenario.dt, self.error_scale)
            rew = rew - self.termination_penalty * term
            if self.effort_penalty or self.smoothness_penalty:  # as the wrapper stack: penalty, then cost, then scale
                rew = rew - self._control_cost(info["u"], active)
            total += rew * self.reward_scale
            term_all |= term
            trunc_all |= trunc
            active = ~(term_all | trunc_all)
            if not active.any():
                break
        dones = term_all | trunc_all
        self._ret += total
        self._len += 1
        infos: list[dict[str, Any]] = [{} for _ in range(n)]
        if dones.any():
            final = self._observe(obs)
            obs = obs.copy()
            for i in np.flatnonzero(dones):
                infos[i]["terminal_observation"] = final[i]
                infos[i]["TimeLimit.truncated"] = bool(trunc_all[i] and not term_all[i])
                infos[i]["episode"] = {
                    "r": round(float(self._ret[i]), 6),
                    "l": int(self._len[i]),
                    "t": round(time.time() - self._t_start, 6),
                }
            obs[dones] = self.venv.reset_rows(dones, self._start_times(dones))
            self._raw = obs.astype(np.float32)
            if self.residual is not None:
                self.residual.reset_rows(dones, self._raw)
            self._ret[dones] = 0.0
            self._len[dones] = 0
            self._u_valid[dones] = False
        return self._observe(obs), total.astype(np.float32), dones, infos

    def _control_cost(self, u: np.ndarray, active: np.ndarray | None) -> np.ndarray:
        """:class:`~sj_gym.wrappers.ControlCost` in batch: the same ``control_cost`` per row, 0 on rows not stepped."""
        u = np.asarray(u, dtype=np.float64)
        prev = np.where(self._u_valid[:, None], self._u_prev, u)  # a row's first step: no change, a rate term of 0
        cost = control_cost(u, prev, self.venv.scenario.dt, self.effort_penalty, self.smoothness_penalty)
        stepped = np.ones(self.num_envs, dtype=bool) if active is None else active
        self._u_prev[stepped] = u[stepped]
        self._u_valid |= stepped
        return np.where(stepped, cost, 0.0)

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self.venv, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any) -> list[Any]:
        return [getattr(self.venv, method_name)(*method_args, **method_kwargs)] * len(self._indices(indices))

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices: Any) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else list(indices)


class StackedVecEnv(VecEnv):
    """Several VecEnvs as one, rows in order: a mixed training batch (the unlagged envs, then the lagged ones, each
    group one native batched env with its own step map), seeded as one VecEnv (env i: seed + i)."""

    def __init__(self, parts: Sequence[VecEnv]) -> None:
        self.parts = list(parts)
        super().__init__(sum(p.num_envs for p in self.parts), self.parts[0].observation_space, self.parts[0].action_space)

    def seed(self, seed: int | None = None) -> list[Any]:
        base = int(np.random.randint(0, 2**31 - 1)) if seed is None else seed  # noqa: NPY002 - SB3's own rule
        offset = 0
        for p in self.parts:
            p.seed(base + offset)
            offset += p.num_envs
        return [base + i for i in range(self.num_envs)]

    def reset(self) -> np.ndarray:
        return np.concatenate([p.reset() for p in self.parts])

    def step_async(self, actions: np.ndarray) -> None:
        offset = 0
        for p in self.parts:
            p.step_async(actions[offset : offset + p.num_envs])
            offset += p.num_envs

    def step_wait(self) -> VecEnvStepReturn:
        outs = [p.step_wait() for p in self.parts]
        obs, rewards, dones = (np.concatenate([o[j] for o in outs]) for j in range(3))
        return obs, rewards, dones, [info for o in outs for info in o[3]]

    def close(self) -> None:
        for p in self.parts:
            p.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self.parts[0], attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        for p in self.parts:
            p.set_attr(attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any) -> list[Any]:
        return [r for p in self.parts for r in p.env_method(method_name, *method_args, **method_kwargs)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False] * len(self._get_indices(indices))
