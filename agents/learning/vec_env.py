"""SB3's ``VecEnv`` over sj_gym's native batched env, running the training pipeline (:mod:`agents.learning.pipeline`):
the action map, the training reward, ``action_repeat`` (rows that end inside a repeat stop there) and the random start
time, SB3's autoreset (``terminal_observation``, ``TimeLimit.truncated``) and Monitor's ``info["episode"]``.

``train.py --vec-env native`` (the default) trains on it; ``--vec-env dummy | subproc`` runs one env per row through
:mod:`sj_gym.wrappers`' single-env wrappers (:func:`agents.learning.envs.make_training_env`), and
``tests/test_vector.py`` checks the two row for row.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvStepReturn

from agents.learning.budget import PairedBudget
from agents.learning.hyperparams import TrainingSpec
from agents.learning.pipeline import (
    TrainingReward,
    action_map,
    policy_obs_scale,
    policy_observation_space,
    scale_policy_observation,
)
from sj_gym.vector import SyntheticJetVectorEnv


class NativeVecEnv(VecEnv):
    """SB3 view of a :class:`SyntheticJetVectorEnv` (its ``max_episode_steps``: the training episodes) with ``spec``'s
    pipeline, built from the env's prior."""

    def __init__(self, venv: SyntheticJetVectorEnv, spec: TrainingSpec) -> None:
        self.venv, n = venv, venv.num_envs
        self.action_map = action_map(spec, venv.scenario.prior, n)
        self.reward = TrainingReward(spec, venv.scenario.dt, n)
        self.budget = PairedBudget(venv, spec) if spec.budget > 0 else None  # the paired shadow rows
        self.obs_scale = policy_obs_scale(spec)
        self.action_repeat, self.start_time_max = spec.action_repeat, spec.train_start_time_max
        obs_space = policy_observation_space(spec, venv.single_observation_space, self.action_map)
        super().__init__(n, obs_space, venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._ret = np.zeros(n)
        self._len = np.zeros(n, dtype=np.int64)
        self._t_start = time.time()
        self._rngs = [np.random.default_rng() for _ in range(n)]

    def _start_times(self, mask: np.ndarray) -> dict[str, Any] | None:
        """Reset options drawing each masked row's start time on the step grid in [0, ``train_start_time_max``]."""
        if self.start_time_max <= 0:
            return None
        dt, t0 = self.venv.scenario.dt, np.zeros(self.num_envs)
        for i in np.flatnonzero(mask):
            t0[i] = dt * int(self._rngs[i].integers(0, round(self.start_time_max / dt) + 1))
        return {"t0": t0}

    def _policy_obs(self) -> np.ndarray:
        return scale_policy_observation(self.action_map.policy_input(), self.obs_scale)

    def _restart(self, mask: np.ndarray, obs: np.ndarray) -> None:
        self.action_map.start(obs.astype(np.float32), mask)  # the single env hands out float32: the same numbers
        self.reward.restart(mask)
        self._ret[mask] = 0.0
        self._len[mask] = 0

    def reset(self) -> np.ndarray:
        seeds = list(self._seeds) if self._seeds else None
        if seeds is not None and all(s is not None for s in seeds):
            self._rngs = [np.random.default_rng(s) for s in seeds]
        else:
            seeds = None
        every = np.ones(self.num_envs, dtype=bool)
        options = self._start_times(every)
        obs, _ = self.venv.reset(seed=seeds, options=options)
        if self.budget is not None:
            self.budget.reset(seeds, options)
        self._seeds = []
        self._restart(every, obs)
        return self._policy_obs()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        amap, n = self.action_map, self.num_envs
        amap.decide(np.clip(self._actions, -1.0, 1.0))
        total = np.zeros(n)
        term_all = np.zeros(n, dtype=bool)
        trunc_all = np.zeros(n, dtype=bool)
        active: np.ndarray | None = None
        for _ in range(self.action_repeat):
            obs, rew, term, trunc, info = self.venv.advance(amap.env_action(active), active)
            amap.observe(obs.astype(np.float32, copy=False), active)  # (a fresh array each step: not written after)
            step_reward = self.reward(rew, info, term, active)
            total += step_reward if self.budget is None else self.budget.shape(step_reward, info["u"], active)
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
            final = self._policy_obs()
            for i in np.flatnonzero(dones):
                infos[i]["terminal_observation"] = final[i]
                infos[i]["TimeLimit.truncated"] = bool(trunc_all[i] and not term_all[i])
                infos[i]["episode"] = {
                    "r": round(float(self._ret[i]), 6),
                    "l": int(self._len[i]),
                    "t": round(time.time() - self._t_start, 6),
                }
            obs = obs.copy()
            options = self._start_times(dones)
            obs[dones] = self.venv.reset_rows(dones, options)
            if self.budget is not None:
                self.budget.reset_rows(dones, options)
            self._restart(dones, obs)
        return self._policy_obs(), total.astype(np.float32), dones, infos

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
