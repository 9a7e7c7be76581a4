"""The native batched environment: N envs stepped by one call of the compiled kernel, the same one the single env calls.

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

from sj_gym import dynamics, kernel
from sj_gym._validation import SJGymTypeError, SJGymValueError
from sj_gym.dynamics import observation_bounds
from sj_gym.env import SJGymStateError, as_action, check_options, non_finite_action, parse_reset_options
from sj_gym.kernel import FLAG_TERMINATED, RES_REWARD, step_info
from sj_gym.model import N_ARRAYS, N_STATES, Truth, validate_truth_against_prior
from sj_gym.scenarios import Scenario, with_overrides


class SyntheticJetVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`sj_gym.env.SyntheticJetEnv` stepped as one batch.

    Spaces, reward, termination and ``info`` keys are the single env's, batched (info
    values are arrays over envs, present for every env). Truncation after
    ``max_episode_steps`` steps of an episode. Autoreset, as Gymnasium's ``SyncVectorEnv``
    does it (``autoreset_mode`` attribute and metadata): ``NEXT_STEP`` (the default: the
    step after an episode ends returns the reset observation with reward 0), ``SAME_STEP``
    (the reset happens in the ending step: the top-level info holds the reset's info for
    those sub-envs, the final step's observation and info are in ``info["final_obs"]``
    and ``info["final_info"]``) or ``DISABLED`` (reset ended sub-envs yourself with
    ``reset(options={"reset_mask": mask})``). Info values are arrays over sub-envs, each key
    with its ``_key`` mask of the sub-envs that carry it, exactly Gymnasium's layout.
    Per-env parameters: in the randomized scenario each sub-env draws its own truth.

    ## Version History
    * v0: initial release (``vector_entry_point`` of every id); one compiled kernel with the single env (bit-identical
      sub-envs); sj-gym 0.2.0: an episode that terminates on the time limit's last step reports ``truncated`` too, as
      ``TimeLimit`` and ``SyncVectorEnv`` do (it was cleared), and a stuck array with actuator lag freezes its surface;
      sj-gym 0.3.1: a fixed scenario's autoreset runs in the step's compiled call (same results, bit for bit);
      sj-gym 0.3.2: the step map in one order of operations on every CPU (results change at round-off), and a step
      where every sub-env resets carries the resets' info keys only, as ``SyncVectorEnv``.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        scenario: str | Scenario = "paper",
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        row_truths: Any = None,
        **overrides: Any,
    ) -> None:
        if not isinstance(num_envs, int) or num_envs < 1:
            raise SJGymValueError(f"num_envs: expected an int >= 1, got {num_envs!r}")
        if render_mode is not None:
            raise SJGymValueError(f"render_mode: the vector env does not render, got {render_mode!r}")
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise SJGymValueError(
                f"autoreset_mode: expected one of {[m.value for m in AutoresetMode]}, got {autoreset_mode!r}"
            ) from None
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        sc = with_overrides(scenario, **overrides)
        self._scenario = sc
        self.scenario = sc.public()  # the truth stays private: reveal_truth(i)
        self.prior = sc.prior
        self.num_envs = num_envs
        self.max_episode_steps = sc.max_episode_steps if max_episode_steps is None else int(max_episode_steps)
        self.render_mode = None
        self._row_truths = self._check_row_truths(row_truths, sc, num_envs)
        steps = self.max_episode_steps + round(sc.duration / sc.dt) + 2  # (each sub-env's fault schedule: set at its reset)
        self._sim = kernel.Simulator(sc, num_envs, table_steps=min(steps, kernel.TABLE_STEPS))
        low, high = observation_bounds(sc)
        self._action_map = sc.prior.action_map
        self.single_action_space = spaces.Box(-1.0, 1.0, (N_ARRAYS,), np.float32)
        self.single_observation_space = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        n = num_envs
        self._rngs = [seeding.np_random()[0] for _ in range(n)]
        self._started = False
        self._steps = np.zeros(n, dtype=np.int64)
        self._prev_done = np.zeros(n, dtype=bool)
        self._last_obs = np.zeros((n, dynamics.OBS_DIM), dtype=np.float32)
        self._same_episode = sc.randomization is None and self._row_truths is None
        self._first_obs: np.ndarray | None = None  # the same episode's true reset observation (1, 16), once computed

    @staticmethod
    def _check_row_truths(row_truths: Any, sc: Scenario, num_envs: int) -> tuple[Truth, ...] | None:
        """Fixed per-sub-env truths (a benchmark suite's episodes in one batch): they share the plant and the lag."""
        if row_truths is None:
            return None
        truths = tuple(row_truths)
        if len(truths) != num_envs or not all(isinstance(t, Truth) for t in truths):
            raise SJGymValueError(f"row_truths: expected {num_envs} sj_gym.Truth, got {len(truths)} items")
        if sc.randomization is not None:
            raise SJGymValueError("row_truths: expected a scenario without randomization (the truths are fixed per sub-env)")
        for i, t in enumerate(truths):
            same = np.array_equal(t.plant.A, sc.truth.plant.A) and np.array_equal(t.plant.B, sc.truth.plant.B)
            if not same or not np.array_equal(t.actuator_lag, sc.truth.actuator_lag):
                raise SJGymValueError(f"row_truths[{i}]: expected the scenario's true plant and actuator lag (one step map)")
            validate_truth_against_prior(t, sc.prior)
        return truths

    @property
    def autoreset_mode(self) -> AutoresetMode:
        """How ended sub-envs are reset (Gymnasium's ``SyncVectorEnv`` attribute, read by TorchRL among others)."""
        return self.metadata["autoreset_mode"]

    # ------------------------------------------------------------------ public maps

    def action_to_voltage(self, a: Any) -> np.ndarray:
        return self.prior.action_to_voltage(a)

    def voltage_to_action(self, v: Any) -> np.ndarray:
        return self.prior.voltage_to_action(v)

    def reveal_truth(self, index: int) -> Truth:
        """Sub-env ``index``'s current true parameters (oracles and tests only)."""
        import dataclasses

        p = self._sim.rowp[index]
        return dataclasses.replace(
            self._scenario.truth if self._row_truths is None else self._row_truths[index],
            theta1=p[:N_ARRAYS].copy(),
            theta2=p[N_ARRAYS : 2 * N_ARRAYS].copy(),
            eta=p[2 * N_ARRAYS : 3 * N_ARRAYS].copy(),
            k3=p[3 * N_ARRAYS :].copy(),
        )

    def twin(self) -> SyntheticJetVectorEnv:
        """A second batch of the same scenario, row truths and episode length: reset with the same seeds and
        options, its rows start the same episodes (jets, faults, disturbances, gyro noise), whatever each is flown
        by (a paired comparison's shadow rows, :mod:`agents.learning.budget`)."""
        return SyntheticJetVectorEnv(
            self.num_envs, scenario=self._scenario, max_episode_steps=self.max_episode_steps, row_truths=self._row_truths
        )

    # ------------------------------------------------------------------ resets

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        opts = dict(options or {})
        mask = self._reset_mask(opts.pop("reset_mask")) if "reset_mask" in opts else None
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, (int, np.integer)) else list(seed)
            if len(seeds) != self.num_envs:
                raise SJGymValueError(f"seed: expected an int or {self.num_envs} seeds, got {len(seeds)}")
            for i, s in enumerate(seeds):
                if mask is None or mask[i]:
                    self._rngs[i] = seeding.np_random(None if s is None else int(s))[0]
        if mask is None:
            self._started = True
            mask = np.ones(self.num_envs, dtype=bool)
        self.reset_rows(mask, opts or None)
        self._prev_done[mask] = False
        return self._last_obs.copy(), masked_info({"t": self._sim.ik[:, 0] * self.scenario.dt}, mask)

    def _reset_mask(self, mask: Any) -> np.ndarray:
        """Gymnasium's checks of ``options["reset_mask"]``, in its words."""
        if not self._started:
            raise SJGymStateError("reset(options={'reset_mask': ...}) called before reset(): call env.reset() first")
        if not isinstance(mask, np.ndarray):
            raise SJGymTypeError(f"`options['reset_mask']` must be a numpy array, got {type(mask)}")
        if mask.shape != (self.num_envs,):
            raise SJGymValueError(f"`options['reset_mask']` must have shape `({self.num_envs},)`, got {mask.shape}")
        if mask.dtype != np.bool_:
            raise SJGymTypeError(f"`options['reset_mask']` must have `dtype=np.bool_`, got {mask.dtype}")
        if not mask.any():
            raise SJGymValueError(
                f"`options['reset_mask']` must contain a boolean array with at least one True value, got reset_mask={mask}"
            )
        return mask.copy()

    def reset_rows(self, mask: np.ndarray, options: dict[str, Any] | None = None) -> np.ndarray:
        """Start new episodes in the sub-envs where ``mask`` is set (each from its own generator).

        ``options`` are the single env's reset options, applied to every row, or per sub-env:
        ``x0``/``xm0`` of shape ``(num_envs, 3)`` and ``t0`` of shape ``(num_envs,)``. Returns
        the float32 observations of those rows.
        """
        if not self._started:
            raise SJGymStateError("reset_rows() called before reset(): call env.reset() first")
        rows = np.flatnonzero(mask)
        obs = self._start_rows(rows, options)
        self._last_obs = self._last_obs.copy()  # (an array handed out before stays as it was)
        self._last_obs[rows] = obs  # what a row not stepped by advance(active=...) keeps showing
        return obs

    def _start_rows(self, rows: np.ndarray, options: dict[str, Any] | None) -> np.ndarray:
        """New episodes in ``rows``; their reset observations. Every sub-env of a fixed scenario starts the same
        episode (up to its noise stream): its state is set by one compiled call, its true observation computed once
        (the autoreset's common case)."""
        sc, sim = self._scenario, self._sim
        if not options and self._same_episode:
            if self._first_obs is None:
                x0, xm0, k0 = parse_reset_options({}, sc.x0, sc.xm0, sc)
                self._first_w, self._first_k = np.concatenate([x0, xm0]), k0
                sim.set_rows(rows[:1], sc.truth, self._first_w, k0)
                self._first_obs = dynamics.initial_observation(
                    sim.state[rows[:1], : sim.disc.n_state], np.array([k0 * sc.dt]), sim.disc, sc.reference.amplitude
                )
            keys = None  # as the single env: the noise key from the sub-env's generator
            if sim.noisy:
                keys = np.array([self._rngs[i].integers(2**63) for i in rows], dtype=np.int64)
            sim.start_scenario_rows(rows, self._first_w, self._first_k, keys)
            self._steps[rows] = 0
            return sim.measured(np.repeat(self._first_obs, len(rows), axis=0), rows)
        opts = check_options(options)
        opts.pop("reset_mask", None)
        per_env = {k: v for k, v in opts.items() if np.ndim(v) == {"x0": 2, "xm0": 2, "t0": 1}[k]}
        for key, val in per_env.items():
            if len(val) != self.num_envs:
                raise SJGymValueError(f"options['{key}']: expected one value per sub-env ({self.num_envs}), got {len(val)}")
        if self._same_episode and not per_env and not sim.noisy:  # the same episode for every row
            x0, xm0, k0 = parse_reset_options(opts, sc.x0, sc.xm0, sc)
            sim.set_rows(rows, sc.truth, np.concatenate([x0, xm0]), k0)
        else:
            truths, w0, k0, keys = (
                [],
                np.empty((len(rows), 2 * N_STATES)),
                np.empty(len(rows), np.int64),
                np.zeros(len(rows), np.int64),
            )
            for j, i in enumerate(rows):  # as the single env: the truth, then the noise key, from the sub-env's generator
                rng = self._rngs[i]
                if sc.randomization is not None:
                    truth, x0, xm0 = sc.randomization.sample(rng, sc.truth)
                else:
                    truth, x0, xm0 = (sc.truth if self._row_truths is None else self._row_truths[i]), sc.x0, sc.xm0
                row_opts = {k: (v[i] if k in per_env else v) for k, v in opts.items()}
                x0, xm0, k0[j] = parse_reset_options(row_opts, x0, xm0, sc, name=f"options (sub-env {i})")
                w0[j] = np.concatenate([x0, xm0])
                truths.append(truth)
                if sim.noisy:
                    keys[j] = int(rng.integers(2**63))
            sim.set_rows(rows, truths, w0, k0, keys)
        self._steps[rows] = 0
        return sim.observe(rows)

    # ------------------------------------------------------------------ stepping

    def advance(
        self, actions: Any, active: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One step of the sub-envs in ``active`` (all by default); the others keep their state.

        Returns float32 observations, rewards, terminated, truncated and the info arrays,
        without any autoreset. Rows not active get reward 0, False flags and their last observation.
        """
        if not self._started:
            raise SJGymStateError("step() called before reset(): call env.reset() first")
        return self._advance(actions, active, keep_idle=True)

    def _advance(
        self, actions: Any, active: np.ndarray | None, keep_idle: bool, restart: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """:meth:`advance`; ``keep_idle=False`` leaves the idle rows' observations at zeros (the caller resets them);
        ``restart``: the idle rows restart the scenario's own episode in the same compiled call (a fixed scenario's
        autoreset; its reset observation computed once)."""
        sim = self._sim
        a = as_action(actions, (self.num_envs, N_ARRAYS))
        if restart:
            rows = np.flatnonzero(~active)
            if sim.noisy:  # as the single env: the noise key from the sub-env's generator (after the action's check)
                if not np.isfinite(a).all():
                    raise non_finite_action(actions)
                sim.ik[rows, 1] = [self._rngs[i].integers(2**63) for i in rows]
            bad = sim.step_restarting(a, active, self._first_w, self._first_obs[0], self._first_k)
        else:
            bad = sim.step(a, active)
        if bad >= 0:
            raise non_finite_action(actions)
        res, flags = sim.res, sim.flags  # the step's own outputs (fresh, quantity-major): handed out as views, without copies
        obs, reward, terminated = (
            sim.obs,
            res[RES_REWARD],
            flags[FLAG_TERMINATED],
        )  # (N,) rows: contiguous, as SyncVectorEnv's
        info = step_info(res, flags, sim.ik[:, 0] * sim.scenario.dt)
        if active is None:
            self._steps += 1
        else:  # (the kernel gave the idle rows reward 0, False flags and zero info)
            self._steps += active
            if restart:
                self._steps[rows] = 0
            elif keep_idle:
                idle = ~active
                obs[idle] = self._last_obs[idle]
        truncated = self._steps >= self.max_episode_steps  # as TimeLimit: both flags when the last step terminates
        if active is not None:
            truncated &= active
        self._last_obs = obs
        return obs, reward, terminated, truncated, info

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._started:
            raise SJGymStateError("step() called before reset(): call env.reset() first")
        mode, prev_done = self.autoreset_mode, self._prev_done
        any_prev = bool(prev_done.any())
        if mode == AutoresetMode.DISABLED and any_prev:
            raise SJGymStateError(
                f"step() on sub-env(s) {np.flatnonzero(prev_done).tolist()} whose episode ended: with autoreset_mode DISABLED "
                "reset them first, reset(options={'reset_mask': mask})"
            )
        starting = prev_done if (any_prev and mode == AutoresetMode.NEXT_STEP) else None  # reset, not stepped
        restarted_in_kernel = starting is not None and self._same_episode and self._first_obs is not None
        if starting is not None:
            carried = ~starting
            obs, reward, terminated, truncated, step_info = self._advance(
                actions, carried, keep_idle=False, restart=restarted_in_kernel
            )
            if not restarted_in_kernel:
                rows = np.flatnonzero(starting)
                obs[rows] = self._start_rows(rows, None)  # (obs is the fresh array just stepped: _last_obs too)
        else:
            obs, reward, terminated, truncated, step_info = self._advance(actions, None, keep_idle=False)
        done = terminated | truncated
        ending = done if (mode == AutoresetMode.SAME_STEP and done.any()) else None
        info: dict[str, Any] = {}
        if ending is None:  # the kernel gave the rows reset this step zeros in every step key: only the masks differ
            mask = np.ones(self.num_envs, dtype=bool) if starting is None else carried
            if mask.any():  # every sub-env reset: SyncVectorEnv's info holds the resets' keys only
                for key, value in step_info.items():
                    info[key], info[f"_{key}"] = value, mask
        else:
            carried = ~ending
            info = masked_info(step_info, carried)
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(ending):
                final_obs[i] = obs[i].copy()
            info["final_obs"], info["_final_obs"] = final_obs, ending.copy()
            info["final_info"], info["_final_info"] = masked_info(step_info, ending), ending.copy()
            rows = np.flatnonzero(ending)
            obs[rows] = self._start_rows(rows, None)  # (obs is the fresh array just stepped: _last_obs too)
        if starting is not None or ending is not None:  # t of every row: the reset's for the rows reset (t = k0 dt)
            if not restarted_in_kernel or "t" not in info:  # (else the step's t, read after the restart, is that)
                info["t"] = self._sim.ik[:, 0] * self.scenario.dt
            info["_t"] = np.ones(self.num_envs, dtype=bool)
        self._prev_done = done if mode != AutoresetMode.SAME_STEP else np.zeros(self.num_envs, dtype=bool)
        return obs, reward, terminated, truncated, info

    def close_extras(self, **kwargs: Any) -> None:
        pass


def masked_info(info: dict[str, np.ndarray], mask: np.ndarray) -> dict[str, Any]:
    """Gymnasium's vector info layout: each key's values where ``mask`` is set (zeros elsewhere) and its ``_key`` mask."""
    out: dict[str, Any] = {}
    if not mask.any():  # no sub-env carries a key: SyncVectorEnv has none
        return out
    if mask.all():  # the common step: every sub-env carries every key
        for key, value in info.items():
            out[key], out[f"_{key}"] = value, mask.copy()
        return out
    for key, value in info.items():
        m = mask.reshape(mask.shape + (1,) * (value.ndim - 1))
        out[key], out[f"_{key}"] = np.where(m, value, np.zeros((), value.dtype)), mask.copy()
    return out


def make_vec(env_id: str, num_envs: int = 1, **kwargs: Any) -> gym.vector.VectorEnv:
    """``gymnasium.make_vec`` with the native batched env and the time limit derived from dt and duration."""
    spec = gym.spec(env_id)
    scenario = with_overrides(spec.kwargs.get("scenario", "paper"), **{k: v for k, v in kwargs.items() if k != "autoreset_mode"})
    return gym.make_vec(
        env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", max_episode_steps=scenario.max_episode_steps, **kwargs
    )
