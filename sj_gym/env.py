"""The single Gymnasium environment: a BANTAM tailless aircraft flown by six synthetic jet arrays."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sj_gym import dynamics
from sj_gym._validation import MAX_TIME, SJGymTypeError, SJGymValueError, check_array, check_scalar
from sj_gym.dynamics import observation_bounds
from sj_gym.kernel import FLAG_TERMINATED, RES_REWARD, RES_V, Simulator, step_info
from sj_gym.model import N_ARRAYS, N_STATES, Prior, Truth
from sj_gym.scenarios import Scenario, with_overrides

_ROW = np.zeros(1, dtype=np.int64)  # the single env is row 0 of a one-row simulator


class SJGymStateError(RuntimeError):
    """The env was used out of order (e.g. ``step`` before ``reset``)."""


def as_action(action: Any, shape: tuple[int, ...]) -> np.ndarray:
    """A (batch of) normalized action(s) as the kernel takes it: the right shape, real numbers, C order, 2-D.

    Finiteness and the clipping into [-1, 1] are the kernel's (``info["action_clipped"]``).
    """
    a = action if type(action) is np.ndarray else np.asarray(action)
    if a.shape != shape:
        raise SJGymValueError(f"action: expected shape {shape}, got {a.shape}")
    if a.dtype.kind not in "fiub":
        raise SJGymTypeError(f"action: expected real numbers, got dtype {a.dtype}")
    if a.dtype not in (np.float32, np.float64) or not a.flags.c_contiguous:
        a = np.ascontiguousarray(a, dtype=np.float64)
    return a.reshape(1, N_ARRAYS) if a.ndim == 1 else a


def non_finite_action(action: Any) -> SJGymValueError:
    """The error for an action with NaN or inf entries (the kernel found them; nothing was stepped)."""
    a = np.asarray(action, dtype=np.float64)
    if a.ndim > 1:
        bad = np.flatnonzero(~np.isfinite(a).all(-1)).tolist()
        return SJGymValueError(f"action: expected finite values, got non-finite entries in rows {bad}")
    return SJGymValueError(f"action: expected finite values, got {a.tolist()}")


RESET_OPTIONS = ("x0", "xm0", "t0")


def check_options(options: Any) -> dict[str, Any]:
    """``reset(options=...)`` must be None or a mapping with known keys."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise SJGymTypeError(f"options: expected None or a mapping, got {type(options).__name__}")
    unknown = sorted(set(options) - set(RESET_OPTIONS) - {"reset_mask"})
    if unknown:
        raise SJGymTypeError(f"reset options: unknown key(s) {unknown}; expected some of {list(RESET_OPTIONS)}")
    return dict(options)


def parse_reset_options(
    options: Any, x0: np.ndarray, xm0: np.ndarray, scenario: Any, name: str = "options"
) -> tuple[np.ndarray, np.ndarray, int]:
    """``reset(options=...)``: ``x0``, ``xm0`` (deg/s, shape (3,), inside the envelope) and ``t0``
    (s, in [0, 1e9], rounded to the step grid).

    Returns ``(x0, xm0, k0)`` with the episode starting at ``t = k0 dt``.
    """
    options = check_options(options)
    x_max = scenario.x_max
    for key in ("x0", "xm0"):
        if key in options:
            val = check_array(options[key], f"{name}['{key}']", (N_STATES,))
            if np.any(np.abs(val) > x_max):
                raise SJGymValueError(f"{name}['{key}']: expected |{key}| <= x_max = {x_max}, got {val.tolist()}")
            x0, xm0 = (val, xm0) if key == "x0" else (x0, val)
    k0 = 0
    if "t0" in options:
        t0 = check_scalar(options["t0"], f"{name}['t0']", nonnegative=True, max_abs=MAX_TIME)
        k0 = round(t0 / scenario.dt)
    return x0, xm0, k0


class SyntheticJetEnv(gym.Env[np.ndarray, np.ndarray]):
    """Rate tracking for a tailless aircraft (BANTAM) whose control surfaces are six synthetic jet arrays.

    ## Description
    From the paper "Adaptive compensation control of synthetic jet actuator
    arrays for airfoil virtual shaping" (Secs. II-VII). The aircraft is the 3-state
    linearized rate model ``x' = A x + B u + sum_i b_i k3_i* sin(omega_i t)`` (Eq. 23). Each
    array turns its input signal ``v_i`` into a virtual surface deflection
    ``u_i = eta_i (theta2_i* - theta1_i* / v_i)`` (Eqs. 2-4, Fig. 7) with parameters the
    controller does not know. The task is to make ``x`` follow the reference model
    ``x_m' = (A - B K1) x_m + B k2 r(t)`` (Eq. 13), driven by ``r(t)`` (Eq. 36 by default).

    ## Action Space
    ``Box(-1, 1, (6,), float32)``: one normalized command per array, mapped onto the array
    input signal by ``v_i = v_min (v_max / v_min) ** ((a_i + 1) / 2)`` (logarithmic; a = 0 is
    ``sqrt(v_min v_max)``) and held over the step (zero-order hold). Defaults
    ``v_min = 1``, ``v_max = 10`` (units of A_pp**2): with Table 2's jets, ``v = 1`` gives
    about -18 deg and ``v = 10`` within 3 deg of the saturated deflection theta2*; the paper's
    controller stays inside on both paper scenarios. ``action_to_voltage`` and
    ``voltage_to_action`` expose the map. Actions outside [-1, 1] are clipped
    (``info["action_clipped"]``); NaN/inf or a wrong shape raise ``ValueError``.

    ## Observation Space
    ``Box(low, high, (16,), float32)``:

    | index | observation | unit | bound |
    |-------|-------------|------|-------|
    | 0-2   | x: roll, pitch, yaw rate | deg/s | +-2 x_max |
    | 3-5   | x_m: reference-model rates (Eq. 13) | deg/s | +-2 x_max |
    | 6     | r(t), reference signal (Eq. 36) | - | +-sum of amplitudes |
    | 7-12  | d_i(t) = sin(omega_i t), known disturbance components (Eq. 23) | - | +-1 |
    | 13-15 | e = x - x_m, tracking error (a learning aid; redundant with 0-5) | deg/s | +-4 x_max |

    Entries 0-12 are everything the paper's controller uses. theta*, eta and k3* never appear.
    Values are clipped into the Box (only ever binding on a terminal step).

    ## Rewards
    ``reward = -dt * ||x(t_{k+1}) - x_m(t_{k+1})||**2``, so the episode return is exactly
    ``-ISE`` with ``ISE = sum_k ||e(t_k)||**2 dt`` over the step ends. One reward for every controller.

    ## Starting State
    Paper scenarios: ``x(0) = (0.05, 0.008, -0.5)``, ``x_m(0) = (0.06, 0.004, -0.3)`` deg/s.
    Randomized: drawn per episode (see ``sj_gym.model.Randomization``). ``reset(options=
    {"x0": ..., "xm0": ..., "t0": ...})`` sets either state, and the start time t0 (s, on
    the step grid; r(t) and d(t) run from there).

    ## Episode End
    Terminated when some ``|x_i| > x_max`` (default 10 deg/s, the safe envelope: divergence).
    Truncated only by the registered ``TimeLimit`` (``max_episode_steps = duration / dt``,
    10 000 steps = 100 s); the env never truncates itself.

    ## Information
    ``info``: ``e`` the true tracking error (deg/s; the reward's, noise-free), ``u`` the jets'
    deflections (deg), ``v`` applied signals, ``t`` (s) at the end of the step,
    ``action_clipped`` (bool); with actuator lag also ``deflection``, the lagged surfaces (deg).

    ## Realism options (off by default)

    | keyword | model | unit |
    |---------|-------|------|
    | ``sensor_noise`` | x (and so e) in the observation carry Gaussian white noise of this sigma per axis, drawn from ``np_random``; reward, termination and ``info["e"]`` stay true | deg/s |
    | ``actuator_lag`` | each surface follows its static deflection: ``delta' = (u - delta) / tau``, delta(0) = 0, and the plant sees delta | s |
    | ``faults`` | per-array events (:class:`sj_gym.model.Fault`): ``loss`` (eta -> value), ``dead`` (eta = 0), ``stuck`` (deflection frozen; with lag, the surface), ``drift`` (theta* drifting linearly) | s |

    All three go through the same exact step (lag augments the matrix exponential's state).

    ## Arguments
    ``scenario``: ``"paper"`` (Sec. VII.A), ``"paper_disturbed"`` (Sec. VII.B), ``"randomized"``
    or a :class:`sj_gym.Scenario`. ``render_mode``: ``None`` or ``"rgb_array"``. Keyword
    overrides (``dt``, ``reference``, ``disturbance``, ``theta1``, ``v_min``, ``x0``, ...):
    see :func:`sj_gym.scenarios.with_overrides`. ``env.unwrapped.prior`` is what a
    controller designer may know; the truth is hidden.

    ## Numerics
    Exact: one matrix exponential at construction gives the step map of plant, reference
    model, reference and disturbances together (``sj_gym.dynamics``). Every env steps
    through the same compiled kernel (``sj_gym.kernel``), so a sub-env of the batched env
    and this env give the same bits. Gyro noise comes from a per-episode counter-based
    stream (SplitMix64, keyed from ``np_random`` at reset).

    ## Version History
    * v0: initial release; sensor noise, actuator lag and faults added as options (off by default, v0 unchanged);
      the step compiled (last-bit round-off changed; sensor-noise draws changed, same statistics); sj-gym 0.2.0: a
      stuck array with actuator lag freezes its surface, not only its static command (no frozen suite has both);
      sj-gym 0.3.2: the exact step map and the design computed in one order of operations, the same bits on every CPU
      (last-bit round-off changed).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}  # per instance: 1 / dt, so videos play in real time

    def __init__(self, scenario: str | Scenario = "paper", render_mode: str | None = None, **overrides: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise SJGymValueError(f"render_mode: expected None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        sc = with_overrides(scenario, **overrides)
        self._scenario = sc
        self.scenario = sc.public()  # the truth (jets, faults, lag) stays private: reveal_truth()
        self.prior: Prior = sc.prior
        self.render_mode = render_mode
        self._truth: Truth = sc.truth
        self._sim = Simulator(sc, 1)  # the physics: sj_gym.dynamics' exact step, compiled (sj_gym.kernel)
        low, high = observation_bounds(sc)
        self.action_space = spaces.Box(-1.0, 1.0, (N_ARRAYS,), np.float32)
        self.observation_space = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
        self._dt = sc.dt
        self._started = False
        self._terminated = False
        self._k = 0
        fps = 1.0 / sc.dt
        self.metadata = {**type(self).metadata, "render_fps": round(fps) if abs(fps - round(fps)) < 1e-9 else fps}
        n_hist = min(max(2, round(10.0 / sc.dt)), 20_000) if render_mode is not None else 2  # (at most 10 s, 20 000 samples)
        self._history = np.zeros((n_hist, dynamics.N_AUG + N_ARRAYS))  # ring buffer of (x, x_m, v)
        self._n_history = 0
        self._renderer: Any = None

    @property
    def _w(self) -> np.ndarray | None:
        """The state (x, x_m[, delta]) of the episode (a view), None before the first reset."""
        return self._sim.state[0, : self._sim.disc.n_state] if self._started else None

    # ------------------------------------------------------------------ public maps

    def action_to_voltage(self, a: Any) -> np.ndarray:
        """Normalized action(s) in [-1, 1] -> array input signals v in [v_min, v_max]."""
        return self.prior.action_to_voltage(a)

    def voltage_to_action(self, v: Any) -> np.ndarray:
        """Array input signals v > 0 -> normalized actions (inverse of :meth:`action_to_voltage`)."""
        return self.prior.voltage_to_action(v)

    def reveal_truth(self) -> Truth:
        """The current episode's true parameters. For oracle controllers and tests only."""
        return self._truth

    # ------------------------------------------------------------------ gym API

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        sc = self._scenario
        truth, x0, xm0 = sc.truth, sc.x0, sc.xm0
        if sc.randomization is not None:
            truth, x0, xm0 = sc.randomization.sample(self.np_random, sc.truth)
        x0, xm0, self._k = parse_reset_options(options, x0, xm0, sc)
        self._truth = truth
        key = int(self.np_random.integers(2**63)) if self._sim.noisy else 0  # the episode's gyro-noise stream
        self._sim.set_rows(_ROW, truth, np.concatenate([x0, xm0]), self._k, key)
        self._started, self._terminated = True, bool(np.abs(x0).max() > sc.x_max)
        self._n_history = 0
        return self._sim.observe(_ROW)[0], {"t": self._k * sc.dt}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._terminated or not self._started:
            if not self._started:
                raise SJGymStateError("step() called before reset(): call env.reset() first")
            raise SJGymStateError("step() called after the episode terminated (|x| > x_max): call env.reset()")
        sim = self._sim
        if sim.step(as_action(action, (N_ARRAYS,))) >= 0:
            raise non_finite_action(action)
        self._k += 1
        res = sim.res[:, 0]  # the step's own outputs (fresh arrays): handed out without copies
        terminated = self._terminated = bool(sim.flags[FLAG_TERMINATED, 0])
        info = step_info(res, sim.flags[:, 0], self._k * self._dt)  # (e: the true error, the reward's, not the measured)
        if self.render_mode is not None:
            self._history[self._n_history % len(self._history)] = np.concatenate((sim.state[0, : dynamics.N_AUG], res[RES_V]))
            self._n_history += 1
        return sim.obs[0], float(res[RES_REWARD]), terminated, False, info

    def render(self) -> np.ndarray | None:
        """An HxWx3 uint8 frame: the last 10 s of x against x_m per axis, and the six input signals."""
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode; make the env with render_mode='rgb_array'")
            return None
        if self._renderer is None:
            from sj_gym.render import RateRenderer

            self._renderer = RateRenderer(self.prior)
        cap, n = len(self._history), self._n_history
        window = self._history[:n] if n <= cap else np.roll(self._history, -(n % cap), axis=0)
        return self._renderer.frame(window[:, : dynamics.N_AUG], window[:, dynamics.N_AUG :])

    def close(self) -> None:
        self._renderer = None
