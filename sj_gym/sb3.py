"""An SB3 ``VecEnv`` over the native batched env, with the training wrappers done in batch.

``train.py --vec-env native`` uses it instead of ``DummyVecEnv([Monitor(wrappers(env))] * n)``.
It reproduces, in batch, what that stack does per env: the time limit of
``train_episode_seconds``, :class:`~sj_gym.wrappers.TerminationPenalty`,
:class:`~sj_gym.wrappers.RewardScale`, :class:`~sj_gym.wrappers.RandomStartTime`,
:class:`~sj_gym.wrappers.AffineAction` (the same ``affine_action`` function),
:class:`~sj_gym.wrappers.ActionRepeat` (sub-envs that end inside a repeat stop there),
SB3's autoreset (``terminal_observation``, ``TimeLimit.truncated``) and Monitor's
``info["episode"]`` statistics.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvStepReturn

from sj_gym.vector import SyntheticJetVectorEnv
from sj_gym.wrappers import affine_action, scale_observation


class NativeVecEnv(VecEnv):
    """SB3 view of a :class:`SyntheticJetVectorEnv` (which must use ``max_episode_steps`` for training episodes)."""

    def __init__(
        self,
        venv: SyntheticJetVectorEnv,
        *,
        action_repeat: int = 1,
        termination_penalty: float = 0.0,
        reward_scale: float = 1.0,
        action_center: np.ndarray | float = 0.0,
        action_scale: float = 1.0,
        start_time_max: float = 0.0,
        obs_scale: Any = None,
    ) -> None:
        import gymnasium as gym

        self.venv = venv
        obs_space = venv.single_observation_space
        self.obs_scale = None if obs_scale is None else np.asarray(obs_scale, dtype=np.float64)
        if self.obs_scale is not None:
            obs_space = gym.spaces.Box(-10.0, 10.0, obs_space.shape, np.float32)
        super().__init__(venv.num_envs, obs_space, venv.single_action_space)
        self.action_repeat = int(action_repeat)
        self.termination_penalty = float(termination_penalty)
        self.reward_scale = float(reward_scale)
        self.action_center = np.broadcast_to(np.asarray(action_center, dtype=np.float64), (N := venv.num_envs, 6)).copy()
        self.action_scale = float(action_scale)
        self.start_time_max = float(start_time_max)
        self._actions: np.ndarray | None = None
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
        return self._observe(obs)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        a = affine_action(np.clip(self._actions, -1.0, 1.0), self.action_center, self.action_scale)
        n = self.num_envs
        total = np.zeros(n)
        term_all = np.zeros(n, dtype=bool)
        trunc_all = np.zeros(n, dtype=bool)
        active: np.ndarray | None = None
        for _ in range(self.action_repeat):
            obs, r, term, trunc, _ = self.venv.advance(a, active)
            total += (r - self.termination_penalty * term) * self.reward_scale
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
            self._ret[dones] = 0.0
            self._len[dones] = 0
        return self._observe(obs), total.astype(np.float32), dones, infos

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
