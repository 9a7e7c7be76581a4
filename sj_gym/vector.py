"""The native batched environment: N envs in one numpy computation, the same dynamics code as the single env.

``gymnasium.make_vec(id, num_envs=N)`` builds it (it is every sj_gym id's
``vector_entry_point``). Sub-env i is seeded ``seed + i``, exactly like N single envs
(or ``SyncVectorEnv``) reset with those seeds, and gives the same trajectories.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from sj_gym import dynamics
from sj_gym._validation import SJGymValueError
from sj_gym.env import SJGymStateError, check_action, observation_bounds, parse_reset_options
from sj_gym.model import N_ARRAYS, Truth
from sj_gym.scenarios import Scenario, with_overrides


class SyntheticJetVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`sj_gym.env.SyntheticJetEnv` stepped as one batch.

    Spaces, reward, termination and ``info`` keys are the single env's, batched (info
    values are arrays over envs, present for every env). Truncation after
    ``max_episode_steps`` steps of an episode. Autoreset: ``AutoresetMode.NEXT_STEP``
    (Gymnasium's default: the step after an episode ends returns the reset observation
    with reward 0) or ``SAME_STEP`` (the reset happens in the ending step; the final
    observations are in ``info["final_obs"]`` with mask ``info["_final_obs"]``).
    Per-env parameters: in the randomized scenario each sub-env draws its own truth.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        scenario: str | Scenario = "paper",
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        if not isinstance(num_envs, int) or num_envs < 1:
            raise SJGymValueError(f"num_envs: expected an int >= 1, got {num_envs!r}")
        if render_mode is not None:
            raise SJGymValueError(f"render_mode: the vector env does not render, got {render_mode!r}")
        mode = AutoresetMode(autoreset_mode)
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise SJGymValueError(f"autoreset_mode: expected NEXT_STEP or SAME_STEP, got {mode}")
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        sc = with_overrides(scenario, **overrides)
        self._scenario = sc
        self.scenario = sc.public()  # the truth stays private: reveal_truth(i)
        self.prior = sc.prior
        self.num_envs = num_envs
        self.max_episode_steps = sc.max_episode_steps if max_episode_steps is None else int(max_episode_steps)
        self.render_mode = None
        self._disc = dynamics.discretize(
            sc.truth.plant,
            sc.prior.reference_model,
            sc.prior.Bk2,
            sc.reference,
            sc.prior.omega,
            sc.dt,
            lag_tau=sc.truth.actuator_lag,
        )
        self._faults = dynamics.fault_schedule(sc.truth, sc.duration)
        self._noise = sc.sensor_noise if np.any(sc.sensor_noise > 0) else None
        self._obs_map = dynamics.observation_map(self._disc)
        self._obs_low, self._obs_high = observation_bounds(sc)
        self._action_map = sc.prior.action_map
        self.single_action_space = spaces.Box(-1.0, 1.0, (N_ARRAYS,), np.float32)
        self.single_observation_space = spaces.Box(
            self._obs_low.astype(np.float32), self._obs_high.astype(np.float32), dtype=np.float32
        )
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self._dist_map = dynamics.disturbance_map(self._disc)
        # Exogenous parts of every step on the grid, shared by all envs; rows gathered by step index.
        self._T, self._Ud = dynamics.exogenous_tables(0, self.max_episode_steps + 1, self._disc, sc.reference.amplitude)
        n = num_envs
        self._rngs = [seeding.np_random()[0] for _ in range(n)]
        self._theta1, self._theta2 = np.empty((n, N_ARRAYS)), np.empty((n, N_ARRAYS))
        self._eta, self._k3 = np.empty((n, N_ARRAYS)), np.empty((n, N_ARRAYS))
        self._u_prev = np.zeros((n, N_ARRAYS))
        self._w: np.ndarray | None = None
        self._k = np.zeros(n, dtype=np.int64)
        self._steps = np.zeros(n, dtype=np.int64)
        self._prev_done = np.zeros(n, dtype=bool)
        self._k_bound = 0

    # ------------------------------------------------------------------ public maps

    def action_to_voltage(self, a: Any) -> np.ndarray:
        return self.prior.action_to_voltage(a)

    def voltage_to_action(self, v: Any) -> np.ndarray:
        return self.prior.voltage_to_action(v)

    def reveal_truth(self, index: int) -> Truth:
        """Sub-env ``index``'s current true parameters (oracles and tests only)."""
        import dataclasses

        return dataclasses.replace(
            self._scenario.truth,
            theta1=self._theta1[index].copy(),
            theta2=self._theta2[index].copy(),
            eta=self._eta[index].copy(),
            k3=self._k3[index].copy(),
        )

    # ------------------------------------------------------------------ resets

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed)
            if len(seeds) != self.num_envs:
                raise SJGymValueError(f"seed: expected an int or {self.num_envs} seeds, got {len(seeds)}")
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        self._w = np.empty((self.num_envs, self._disc.n_state))
        self._last_obs = np.empty((self.num_envs, dynamics.OBS_DIM))
        obs = self.reset_rows(np.ones(self.num_envs, dtype=bool), options)
        self._prev_done[:] = False
        return obs.astype(np.float32), {"t": self._k * self.scenario.dt}

    def reset_rows(self, mask: np.ndarray, options: dict[str, Any] | None = None) -> np.ndarray:
        """Start new episodes in the sub-envs where ``mask`` is set (each from its own generator).

        ``options`` are the single env's reset options, applied to every row; ``t0`` may
        also be a sequence of ``num_envs`` start times, one per sub-env. Returns the float64
        observations of those rows.
        """
        if self._w is None:
            raise SJGymStateError("reset_rows() called before reset(): call env.reset() first")
        sc = self._scenario
        rows = np.flatnonzero(mask)
        opts = dict(options or {})
        t0_rows = opts.pop("t0") if np.ndim(opts.get("t0", 0.0)) == 1 else None  # one start time per sub-env
        if sc.randomization is None:  # every row starts the same episode: assign at once
            x0, xm0, k0 = parse_reset_options(opts, sc.x0, sc.xm0, sc.dt)
            self._set_rows(rows, sc.truth, np.concatenate([x0, xm0]), k0)
        else:
            for i in rows:
                truth, x0, xm0 = sc.randomization.sample(self._rngs[i], sc.truth)
                x0, xm0, k0 = parse_reset_options(opts, x0, xm0, sc.dt)
                self._set_rows(np.array([i]), truth, np.concatenate([x0, xm0]), k0)
        if t0_rows is not None:
            for i in rows:
                self._k[i] = parse_reset_options({"t0": t0_rows[i]}, sc.x0, sc.xm0, sc.dt)[2]
        self._steps[rows] = 0
        self._u_prev[rows] = 0.0
        self._k_bound = int(self._k.max())  # an upper bound on every row's step index, kept without reductions
        self._disturbed = bool(np.any(self._k3 != 0))
        obs = dynamics.initial_observation(self._w[mask], self._k[mask] * sc.dt, self._disc, sc.reference.amplitude)
        if self._noise is not None:
            obs = dynamics.add_sensor_noise(obs, self._draw_noise(rows))
        obs = dynamics.clip_observation(obs, self._obs_low, self._obs_high)
        self._last_obs[mask] = obs  # what a row not stepped by advance(active=...) keeps showing
        return obs

    def _set_rows(self, rows: np.ndarray, truth: Truth, w0: np.ndarray, k0: int) -> None:
        self._theta1[rows], self._theta2[rows], self._eta[rows] = truth.theta1, truth.theta2, truth.eta
        self._k3[rows] = truth.k3
        self._w[rows] = np.concatenate([w0, np.zeros(self._disc.n_hidden)])  # lagged surfaces start at 0 deg
        self._k[rows] = k0

    def _draw_noise(self, rows: np.ndarray) -> np.ndarray:
        """Rate-gyro noise for ``rows``, each from its own generator (as the single env draws it)."""
        return self._noise * np.array([self._rngs[i].standard_normal(3) for i in rows]).reshape(len(rows), 3)

    def _ensure_table(self, k_needed: int) -> None:
        """Extend the shared tables when an episode runs past them (no time limit, or a late t0)."""
        if k_needed >= len(self._T):
            n = max(2 * len(self._T), k_needed + 1)
            T, Ud = dynamics.exogenous_tables(len(self._T), n, self._disc, self._scenario.reference.amplitude)
            self._T, self._Ud = np.concatenate([self._T, T]), np.concatenate([self._Ud, Ud])

    # ------------------------------------------------------------------ stepping

    def advance(
        self, actions: Any, active: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One step of the sub-envs in ``active`` (all by default); the others keep their state.

        Returns float64 observations, rewards, terminated, truncated and the info arrays,
        without any autoreset. Rows not active get reward 0 and False flags.
        """
        if self._w is None:
            raise SJGymStateError("step() called before reset(): call env.reset() first")
        a, clipped = check_action(actions, (self.num_envs, N_ARRAYS))
        dt, k = self.scenario.dt, self._k
        self._ensure_table(self._k_bound)
        v = self._action_map.to_voltage(a)
        u = dynamics.jet_output(v, k * dt, self._theta1, self._theta2, self._eta, self._faults, self._u_prev)
        T = np.take(self._T, k, axis=0)
        exo = dynamics.exogenous_rows(T, np.take(self._Ud, k, axis=0), self._k3, self._dist_map) if self._disturbed else T
        out = dynamics.advance_observe(self._w, u, exo, self._obs_map)
        w = dynamics.next_state(out)
        obs = out[:, : dynamics.OBS_DIM]
        e = obs[:, dynamics.OBS_DIM - dynamics.N_STATES :]  # the true x - x_m, from the same matmul
        reward = -dt * (e[:, 0] ** 2 + e[:, 1] ** 2 + e[:, 2] ** 2)
        x_max = self.scenario.x_max
        inside_all = np.abs(obs[:, : dynamics.N_AUG]).max() <= x_max  # the common case: no env left the envelope
        terminated = np.zeros(self.num_envs, dtype=bool) if inside_all else dynamics.diverged(w, x_max)
        if self._noise is not None:
            rows = np.arange(self.num_envs) if active is None else np.flatnonzero(active)
            noise = np.zeros((self.num_envs, dynamics.N_STATES))
            noise[rows] = self._draw_noise(rows)
            obs = dynamics.add_sensor_noise(obs, noise)
        if active is None:
            self._w, self._k, self._steps, self._u_prev = w, k + 1, self._steps + 1, u
        else:
            self._w = np.where(active[:, None], w, self._w)
            self._u_prev = np.where(active[:, None], u, self._u_prev)
            self._k = k + active
            self._steps = self._steps + active
            obs = np.where(active[:, None], obs, self._last_obs)
            reward = np.where(active, reward, 0.0)
            terminated &= active
        self._k_bound += 1
        truncated = (self._steps >= self.max_episode_steps) & ~terminated
        if active is not None:
            truncated &= active
        if not inside_all or self._noise is not None:
            obs = dynamics.clip_observation(obs, self._obs_low, self._obs_high)
        self._last_obs = obs
        info = {"e": e.copy(), "u": u, "v": v, "t": self._k * dt, "action_clipped": clipped}
        if self._disc.n_hidden:
            info["deflection"] = w[:, dynamics.N_AUG :].copy()
        return obs, reward, terminated, truncated, info

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        prev_done = self._prev_done
        next_step = self.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
        if next_step and prev_done.any():  # rows that ended last step are reset, not stepped
            obs, reward, terminated, truncated, info = self.advance(actions, active=~prev_done)
            obs[prev_done] = self.reset_rows(prev_done)
        else:
            obs, reward, terminated, truncated, info = self.advance(actions)
        done = terminated | truncated
        if next_step:
            self._prev_done = done
        elif done.any():
            info["final_obs"] = obs.astype(np.float32)
            info["_final_obs"] = done
            obs[done] = self.reset_rows(done)
        return obs.astype(np.float32), reward, terminated, truncated, info

    def close_extras(self, **kwargs: Any) -> None:
        pass


def make_vec(env_id: str, num_envs: int = 1, **kwargs: Any) -> gym.vector.VectorEnv:
    """``gymnasium.make_vec`` with the native batched env and the time limit derived from dt and duration."""
    spec = gym.spec(env_id)
    scenario = with_overrides(spec.kwargs.get("scenario", "paper"), **{k: v for k, v in kwargs.items() if k != "autoreset_mode"})
    return gym.make_vec(
        env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", max_episode_steps=scenario.max_episode_steps, **kwargs
    )
