"""A JAX functional twin of the sj_gym envs: a gymnax ``Environment`` whose ``reset(key, params)`` and
``step(key, state, action, params)`` are pure, jittable and vmappable, for learners that compile the env and the
learner into one program (PureJaxRL, rejax).

``env, params = sj_gym.functional.make(env_id, **env_kwargs)`` for every registered id and realism option. The
params are computed once, by sj_gym's own code: the scenario's exact step map and observation maps
(:mod:`sj_gym.dynamics`), the exogenous table (the reference's and the disturbances' part of every step, as the
numba kernel reads it), the truth and its fault schedule, the action map, the envelope, the gyro noise. Nothing of
the physics is written twice: the twin's step is the kernel's block (:mod:`sj_gym.kernel`) in ``jax.numpy``:

- jets: ``v = sqrt(v_min v_max) exp(clip(a, -1, 1) log(v_max / v_min) / 2)``, ``u_i = eta_i(t) (theta2_i* f2_i(t) -
  theta1_i* f1_i(t) / v_i)`` under the fault schedule (gain switches: the latest event that set an array wins; drifts;
  stuck arrays, with lag the surface itself);
- the step-end vector ``table[k] + sum_q k3*_q d_q(t_k) D_q + (w, u) maps``: (x, x_m, r, d, e, lagged surfaces) at
  t_{k+1};
- reward ``-dt ||e||^2`` (the true e), termination ``|x_i| > x_max``, truncation after the scenario's steps;
- the observation clipped to the Box (float32 after the cast): with gyro noise, x and e carry N(0, sigma^2) each step.

**Equal to the numba env** (``tests/test_functional.py``, float64: ``jax.config.update("jax_enable_x64", True)``):
noise-free episodes step for step to 1e-12 relative, under random actions and the paper's controller, for every
fault kind, with and without lag and disturbances; observations equal after the same float32 cast (but where the
numba env's is a float32 subnormal, below 1.2e-38, which XLA's CPU flushes to 0). **In
distribution only:** the gyro noise (JAX's PRNG, not the kernel's SplitMix64 stream) and the randomized scenario's
draws at reset (jets, k3*, x(0), x_m(0), faults; the same distributions as :meth:`sj_gym.model.Randomization.sample`,
drawn by JAX): a seed of the numba env and a key of the twin are different episodes. A fixed truth (the paper's, or
any ``theta1`` / ``theta2`` / ``k3`` / ``faults`` override, as the suites write their episodes) is the same episode.

Without x64, JAX computes in float32 (the usual setting on a GPU): the same step, to float32's precision. Importing
this module imports JAX (the ``jax`` extra); the rest of sj_gym never does.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct
from gymnax.environments import environment, spaces

from sj_gym import dynamics
from sj_gym._validation import SJGymValueError
from sj_gym.model import BASELINE_JET, N_ARRAYS, N_STATES

OBS_DIM = dynamics.OBS_DIM
N_AUG = dynamics.N_AUG
E_COL = OBS_DIM - N_STATES  # the step-end vector's e (as the kernel's)
DELTA_COL = OBS_DIM  # its first lagged surface
MAX_EVENTS = 8  # gain events a fixed truth may carry (each distinct switch time of its schedule)


@struct.dataclass
class EnvParams:
    """Everything a step reads, apart from the state: the scenario's step map and exogenous table, its truth (the
    episode's unless randomized), the action map, the envelope, the noise, and (``randomized``) the draws' ranges."""

    maps: jax.Array  # (n_state + 6 + 12, out_dim): sj_gym.dynamics.observation_map, then disturbance_map
    table: jax.Array  # (max_steps + 1, out_dim + 12): the exogenous rows of steps k = 0, 1, ... (sj_gym.dynamics)
    signals: jax.Array  # (max_steps + 1, 7): r(t_k), d(t_k) of a reset observation at step k (a start time t0 = k dt)
    theta1: jax.Array
    theta2: jax.Array
    eta: jax.Array
    k3: jax.Array
    gain_time: jax.Array  # (MAX_EVENTS,) the truth's gain events (+inf: none) ...
    gain_set: jax.Array  # (MAX_EVENTS, 6) ... which arrays each one sets ...
    gain_value: jax.Array  # (MAX_EVENTS, 6) ... and to what (cumulative, as sj_gym.dynamics.FaultSchedule)
    drift_t0: jax.Array  # (E,)
    drift_t1: jax.Array
    drift_rate1: jax.Array  # (E, 6)
    drift_rate2: jax.Array
    stuck_time: jax.Array  # (6,) +inf: never
    stuck_value: jax.Array  # (6,) NaN: where it is
    x0: jax.Array
    xm0: jax.Array
    v_mid: float
    half_log_ratio: float
    dt: float
    x_max: float
    sigma: jax.Array  # (3,) gyro noise, deg/s
    obs_low: jax.Array
    obs_high: jax.Array
    # the randomized scenario's ranges (sj_gym.model.Randomization); unused unless randomized
    p_low: jax.Array  # (4,) p1..p4
    p_high: jax.Array
    k3_range: jax.Array  # (2,)
    x0_halfwidth: float
    xm0_halfwidth: float
    fault_probability: float
    fault_window: jax.Array  # (2,)
    paper_jets_probability: float
    max_steps_in_episode: int = struct.field(pytree_node=False, default=10_000)
    n_state: int = struct.field(pytree_node=False, default=N_AUG)
    randomized: bool = struct.field(pytree_node=False, default=False)
    jets_per_array: int = struct.field(pytree_node=False, default=4)


@struct.dataclass
class EnvState:
    """One episode's state: w = (x, x_m[, lagged surfaces]), the previous deflections, the step index, and the
    episode's truth (drawn at reset when randomized)."""

    w: jax.Array
    u_prev: jax.Array
    k: jax.Array
    time: jax.Array  # steps taken in this episode (gymnax's ``time``)
    theta1: jax.Array
    theta2: jax.Array
    k3: jax.Array
    gain_time: jax.Array  # the truth's events, then one drawn at reset (randomized)
    gain_set: jax.Array
    gain_value: jax.Array
    stuck_time: jax.Array
    stuck_value: jax.Array


def _draw_fault(key: jax.Array, params: EnvParams) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array, jax.Array]:
    """A random fault as :meth:`sj_gym.model.Randomization._sample_faults` draws one (in distribution): none with
    probability 1 - fault_probability; else at a uniform time, damage (1-2 arrays lose 20-70 %), one dead or one
    stuck array. Returns (gain time, gain set, gain value, stuck time, stuck value)."""
    k_any, k_t, k_kind, k_n, k_perm, k_loss, k_one = jax.random.split(key, 7)
    happens = jax.random.uniform(k_any) < params.fault_probability
    t = jax.random.uniform(k_t, minval=params.fault_window[0], maxval=params.fault_window[1])
    kind = jax.random.randint(k_kind, (), 0, 3)
    two = jax.random.randint(k_n, (), 1, 3) == 2
    order = jax.random.permutation(k_perm, N_ARRAYS)
    damaged = (order == 0) | (two & (order == 1))  # one or two distinct arrays
    loss = 1.0 - jax.random.uniform(k_loss, (N_ARRAYS,), minval=0.2, maxval=0.7)
    one = jax.nn.one_hot(jax.random.randint(k_one, (), 0, N_ARRAYS), N_ARRAYS, dtype=bool)
    gain_set = happens & jnp.where(kind == 0, damaged, (kind == 1) & one)
    gain_value = jnp.where(kind == 0, loss, 0.0) * gain_set
    gain_time = jnp.where(happens & (kind < 2), t, jnp.inf)
    stuck = happens & (kind == 2) & one
    return gain_time, gain_set, gain_value, jnp.where(stuck, t, jnp.inf), jnp.full(N_ARRAYS, jnp.nan)


class SyntheticJetFunctional(environment.Environment[EnvState, EnvParams]):
    """The sj_gym env as pure functions of (key, state, action, params): see the module docstring. Observations
    (16,) float32 (x, x_m, r, d, e: the Gymnasium env's layout), actions (6,) in [-1, 1], reward ``-dt ||e||^2``;
    ``done`` is terminated or truncated (gymnax's one flag), ``info`` holds both, the true e, u, v and t."""

    def __init__(self, env_id: str, default: EnvParams) -> None:
        super().__init__()
        self.env_id, self._default = env_id, default

    @property
    def default_params(self) -> EnvParams:
        return self._default

    @property
    def name(self) -> str:
        return self.env_id

    @property
    def num_actions(self) -> int:
        return N_ARRAYS

    def action_space(self, params: EnvParams | None = None) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, (N_ARRAYS,), jnp.float32)

    def observation_space(self, params: EnvParams | None = None) -> spaces.Box:
        p = self._default if params is None else params
        return spaces.Box(p.obs_low, p.obs_high, (OBS_DIM,), jnp.float32)

    def reset_env(self, key: jax.Array, params: EnvParams) -> tuple[jax.Array, EnvState]:
        """The scenario's episode at t = 0, or (randomized) one drawn from its ranges; the observation measured."""
        return self.reset_at(key, params, jnp.array(0))

    def reset_at(self, key: jax.Array, params: EnvParams, k0: jax.Array) -> tuple[jax.Array, EnvState]:
        """:meth:`reset_env` starting at t = k0 dt (the numba env's ``reset(options={"t0": k0 * dt})``: x(0), x_m(0)
        as at t = 0, the exogenous signals and the fault schedule at t0); ``k0`` in [0, max_steps] (traced: a vmapped
        batch may start each row elsewhere). The episode's own step count (gymnax's ``time``) starts at 0."""
        k_draw, k_fault, k_paper, k_noise = jax.random.split(key, 4)
        theta1, theta2, k3, x0, xm0 = params.theta1, params.theta2, params.k3, params.x0, params.xm0
        extra = (jnp.full((1,), jnp.inf), jnp.zeros((1, N_ARRAYS), bool), jnp.zeros((1, N_ARRAYS)))
        stuck_time, stuck_value = params.stuck_time, params.stuck_value
        if params.randomized:
            theta1, theta2, k3, x0, xm0 = _draw_jets(k_draw, params)
            own = jax.random.uniform(k_paper) < params.paper_jets_probability  # the scenario's own jets and k3*
            theta1, theta2, k3 = (
                jnp.where(own, a, b) for a, b in ((params.theta1, theta1), (params.theta2, theta2), (params.k3, k3))
            )
            g_t, g_set, g_val, s_t, s_v = _draw_fault(k_fault, params)
            extra = (g_t[None], g_set[None], g_val[None])
            earlier = s_t < stuck_time  # the earliest stuck event of an array wins
            stuck_time, stuck_value = jnp.where(earlier, s_t, stuck_time), jnp.where(earlier, s_v, stuck_value)
        w = jnp.zeros(params.n_state).at[:N_STATES].set(x0).at[N_STATES:N_AUG].set(xm0)
        state = EnvState(
            w=w, u_prev=jnp.zeros(N_ARRAYS), k=jnp.asarray(k0), time=jnp.array(0), theta1=theta1, theta2=theta2, k3=k3,
            gain_time=jnp.concatenate([params.gain_time, extra[0]]),
            gain_set=jnp.concatenate([params.gain_set, extra[1]]),
            gain_value=jnp.concatenate([params.gain_value, extra[2]]),
            stuck_time=stuck_time, stuck_value=stuck_value,
        )  # fmt: skip
        true = jnp.concatenate([w[:N_AUG], params.signals[k0], w[:N_STATES] - w[N_STATES:N_AUG]])
        return _measure(k_noise, true, params), state

    def step_env(
        self, key: jax.Array, state: EnvState, action: jax.Array, params: EnvParams
    ) -> tuple[jax.Array, EnvState, jax.Array, jax.Array, dict[str, Any]]:
        end, u, v, clipped = _step_end(state, jnp.asarray(action, dtype=params.maps.dtype), params)  # (a float32 action too)
        roll_pitch_yaw = end[:N_STATES]  # x at t_{k+1} (deg/s)
        e = end[E_COL : E_COL + N_STATES]  # the true tracking error
        reward = -params.dt * jnp.sum(e * e)
        terminated = jnp.any(jnp.abs(roll_pitch_yaw) > params.x_max)
        time = state.time + 1
        truncated = time >= params.max_steps_in_episode
        new = state.replace(w=jnp.concatenate([end[:N_AUG], end[DELTA_COL:]]), u_prev=u, k=state.k + 1, time=time)
        info = {"e": e, "u": u, "v": v, "action_clipped": clipped, "t": (state.k + 1) * params.dt,
                "terminated": terminated, "truncated": truncated}  # fmt: skip
        return _measure(key, end[:OBS_DIM], params), new, reward, terminated | truncated, info

    def is_terminal(self, state: EnvState, params: EnvParams) -> jax.Array:
        x = state.w[:N_STATES]
        return jnp.any(jnp.abs(x) > params.x_max) | (state.time >= params.max_steps_in_episode)


def _draw_jets(key: jax.Array, params: EnvParams) -> tuple[jax.Array, ...]:
    """Jets (Eq. 3 per jet, Eq. 4's mean per array), k3*, x(0), x_m(0) as :meth:`Randomization.sample` draws them."""
    kp, kk, kx, km = jax.random.split(key, 4)
    p = jax.random.uniform(kp, (4, N_ARRAYS, params.jets_per_array), minval=params.p_low[:, None, None],
                           maxval=params.p_high[:, None, None])  # fmt: skip
    jet = BASELINE_JET
    theta1 = (p[1] * p[2] * jet.u_inf**3 / (jet.f * jet.c * p[3])).mean(-1)
    theta2 = p[0].mean(-1)
    k3 = jax.random.uniform(kk, (N_ARRAYS,), minval=params.k3_range[0], maxval=params.k3_range[1])
    x0 = jax.random.uniform(kx, (N_STATES,), minval=-params.x0_halfwidth, maxval=params.x0_halfwidth)
    xm0 = jax.random.uniform(km, (N_STATES,), minval=-params.xm0_halfwidth, maxval=params.xm0_halfwidth)
    return theta1, theta2, k3, x0, xm0


def _jets(state: EnvState, a: jax.Array, params: EnvParams) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """The kernel's :func:`sj_gym.kernel._jets` for one row: the voltages, the deflections, the surfaces (lag) and
    whether the action was clipped."""
    clipped = jnp.any((a < -1.0) | (a > 1.0))
    v = params.v_mid * jnp.exp(jnp.clip(a, -1.0, 1.0) * params.half_log_ratio)
    t = state.k * params.dt
    f1, f2 = jnp.ones(N_ARRAYS), jnp.ones(N_ARRAYS)
    for e in range(params.drift_t0.shape[0]):  # in the kernel's order: 1 + el_0 r_0 + el_1 r_1 + ...
        el = jnp.clip(t - params.drift_t0[e], 0.0, params.drift_t1[e] - params.drift_t0[e])
        f1, f2 = f1 + el * params.drift_rate1[e], f2 + el * params.drift_rate2[e]
    eta, latest = params.eta, jnp.full(N_ARRAYS, -jnp.inf)
    for g in range(state.gain_time.shape[0]):  # the latest event passed that set an array wins (ties: the later listed)
        wins = (t >= state.gain_time[g]) & state.gain_set[g] & (state.gain_time[g] >= latest)
        eta, latest = jnp.where(wins, state.gain_value[g], eta), jnp.where(wins, state.gain_time[g], latest)
    u = eta * (state.theta2 * f2 - state.theta1 * f1 / v)
    stuck = t >= state.stuck_time
    surface = state.w[N_AUG:]
    if params.n_state > N_AUG:  # with lag the surface itself freezes (at its value, or where it is): u = delta
        surface = jnp.where(stuck & ~jnp.isnan(state.stuck_value), state.stuck_value, surface)
        u = jnp.where(stuck, surface, u)
    else:  # without lag the surface is u: at its value, or the previous step's
        u = jnp.where(stuck, jnp.where(jnp.isnan(state.stuck_value), state.u_prev, state.stuck_value), u)
    return v, u, surface, clipped


def _step_end(state: EnvState, a: jax.Array, params: EnvParams) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """The step-end vector (x, x_m, r, d, e, lagged surfaces at t_{k+1}) of one step under action ``a``."""
    v, u, surface, clipped = _jets(state, a, params)
    out_dim = params.maps.shape[1]
    row = params.table[jnp.minimum(state.k, params.table.shape[0] - 1)]
    d0 = params.n_state + N_ARRAYS  # maps' disturbance rows
    dist = row[out_dim:] * jnp.concatenate([state.k3, state.k3])  # b_i k3_i* sin(omega_i t_k) (and cos)
    end = row[:out_dim]
    for q in range(2 * N_ARRAYS):  # in the kernel's order (so its round-off): the disturbances, then (w, u) row by row
        end = end + dist[q] * params.maps[d0 + q]
    src = jnp.concatenate([state.w[:N_AUG], surface, u])
    for r in range(d0):
        end = end + src[r] * params.maps[r]
    if params.n_state > N_AUG:  # a stuck lagged surface ends the step where it froze
        end = end.at[DELTA_COL:].set(jnp.where(state.k * params.dt >= state.stuck_time, u, end[DELTA_COL:]))
    return end, u, v, clipped


def _measure(key: jax.Array, true: jax.Array, params: EnvParams) -> jax.Array:
    """The observation: gyro noise on x and e (zero where sigma is), clipped to the Box, as float32."""
    noise = params.sigma * jax.random.normal(key, (N_STATES,), dtype=true.dtype)
    obs = true.at[:N_STATES].add(noise).at[E_COL : E_COL + N_STATES].add(noise)
    return jnp.clip(obs, params.obs_low, params.obs_high).astype(jnp.float32)


def make(env_id: str, **env_kwargs: Any) -> tuple[SyntheticJetFunctional, EnvParams]:
    """``(env, params)`` for a registered id with sj_gym's overrides (as ``sj_gym.make`` takes them): the params built
    by sj_gym's own code from the scenario (its truth apart: the env never reveals it but through ``params``)."""
    import sj_gym

    if env_id not in sj_gym.ENV_IDS:
        raise SJGymValueError(f"env_id: expected one of {sorted(sj_gym.ENV_IDS)}, got {env_id!r}")
    params = params_of(sj_gym.with_overrides(sj_gym.ENV_IDS[env_id], **env_kwargs))
    return SyntheticJetFunctional(env_id, params), params


def params_of(sc: Any) -> EnvParams:
    """The :class:`EnvParams` of a :class:`~sj_gym.scenarios.Scenario` (float64 under ``jax_enable_x64``)."""
    disc = dynamics.discretize_scenario(sc)
    maps = np.concatenate([dynamics.observation_map(disc), dynamics.disturbance_map(disc)])
    steps = sc.max_episode_steps
    T, Ud = dynamics.exogenous_at(np.arange(steps + 1), disc, sc.reference.amplitude)
    r_k, d_k = dynamics.observed_signals(np.arange(steps + 1) * sc.dt, disc, sc.reference.amplitude)
    sched = dynamics.fault_schedule(sc.truth, sc.duration)
    G = len(sched.gain_times)
    if G > MAX_EVENTS:
        raise SJGymValueError(f"faults: expected at most {MAX_EVENTS} distinct gain-event times, got {G}")
    gain_time = np.full(MAX_EVENTS, np.inf)
    gain_time[:G] = sched.gain_times
    gain_set = np.zeros((MAX_EVENTS, N_ARRAYS), bool)
    gain_value = np.zeros((MAX_EVENTS, N_ARRAYS))
    gain_set[:G], gain_value[:G] = sched.gain_set[1:], sched.gain_value[1:]  # cumulative: the latest passed wins
    low, high = dynamics.observation_bounds(sc)
    rz, am = sc.randomization, sc.prior.action_map
    f = jnp.asarray
    t = sc.truth
    return EnvParams(
        maps=f(maps), table=f(np.concatenate([T, Ud], axis=-1)), signals=f(np.concatenate([r_k[:, None], d_k], axis=-1)),
        theta1=f(t.theta1), theta2=f(t.theta2), eta=f(t.eta), k3=f(t.k3),
        gain_time=f(gain_time), gain_set=f(gain_set), gain_value=f(gain_value),
        drift_t0=f(sched.drift_t0), drift_t1=f(sched.drift_t1),
        drift_rate1=f(sched.drift_rates[:, 0]), drift_rate2=f(sched.drift_rates[:, 1]),
        stuck_time=f(sched.stuck_time), stuck_value=f(sched.stuck_value), x0=f(sc.x0), xm0=f(sc.xm0),
        v_mid=float(am._mid), half_log_ratio=float(am._half_log_ratio), dt=float(sc.dt), x_max=float(sc.x_max),
        sigma=f(np.asarray(sc.sensor_noise, np.float64)), obs_low=f(low), obs_high=f(high),
        p_low=f([getattr(rz, n)[0] for n in ("p1", "p2", "p3", "p4")] if rz else np.zeros(4)),
        p_high=f([getattr(rz, n)[1] for n in ("p1", "p2", "p3", "p4")] if rz else np.ones(4)),
        k3_range=f(rz.k3 if rz else (0.0, 0.0)), x0_halfwidth=float(rz.x0_halfwidth if rz else 0.0),
        xm0_halfwidth=float(rz.xm0_halfwidth if rz else 0.0),
        fault_probability=float(rz.fault_probability if rz else 0.0),
        fault_window=f(rz.fault_window if rz else (0.0, 0.0)),
        paper_jets_probability=float(rz.paper_jets_probability if rz else 0.0),
        max_steps_in_episode=int(steps), n_state=int(disc.n_state), randomized=rz is not None,
        jets_per_array=int(rz.jets_per_array if rz else 4),
    )  # fmt: skip
