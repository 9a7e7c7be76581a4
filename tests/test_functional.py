"""The JAX functional twin (sj_gym/functional.py) against the numba env: noise-free episodes step for step in float64,
for every fault kind, lag and disturbances, under random actions and the paper's controller; the randomized draws and
the gyro noise in distribution; every registered id jitted and vmapped."""

from __future__ import annotations

import numpy as np
import pytest

jax = pytest.importorskip("jax")
pytest.importorskip("gymnax")
jnp = jax.numpy

import sj_gym  # noqa: E402

REL = 1e-12  # per step from the same state: of the step's largest state entry, of its largest u and v


pytestmark = pytest.mark.usefixtures("float64")  # the twin in float64 (tests/conftest.py)


def _close(got: np.ndarray, want: np.ndarray) -> float:
    """The largest difference over the largest entry (0 for two zero vectors)."""
    scale = max(float(np.abs(want).max()), 1e-300)
    return float(np.abs(np.asarray(got) - want).max()) / scale


def _same_float32(got: np.ndarray, want: np.ndarray, size: float | np.ndarray, where: str) -> None:
    """The float32 observations: the same cast of float64 values REL x the state's size apart, so equal or one float32
    rounding apart (a float32 subnormal, below 1.2e-38, that XLA's CPU flushes to 0 included)."""
    got, want = np.asarray(got, np.float64), np.asarray(want, np.float64)
    bound = np.spacing(np.abs(want).astype(np.float32)).astype(np.float64) + REL * size + np.finfo(np.float32).tiny
    assert (np.abs(got - want) <= bound).all(), where


def _compare(env_id: str, kw: dict, steps: int, policy: str, seed: int = 0, k0: int = 0) -> int:
    """Fly the numba env, then the twin's step from each of its states at once (vmapped): every step's next state,
    e, u, v and reward to REL of that step's size, the observations the same float32 cast, the flags equal. From the
    same state each step, not two open-loop copies: the plant's unstable mode (+0.448 /s) would amplify round-off
    e^(0.448 t) between them, 10^15 over 80 s. The actions: random (past both ends now and then: the clipping too), or
    the adaptive inverse's on the numba env's observations; the episodes start at t0 = k0 dt. Returns the steps flown."""
    from agents.controllers.adaptive_inverse import AdaptiveInverseController
    from sj_gym import functional

    env = sj_gym.make(env_id, **kw)
    obs, _ = env.reset(seed=seed, options={"t0": k0 * env.unwrapped.scenario.dt} if k0 else None)
    fenv, params = functional.make(env_id, **kw)
    fobs, first = fenv.reset_at(jax.random.key(seed), params, jnp.array(k0))
    _same_float32(fobs, obs, float(np.abs(env.unwrapped._w).max()), "reset")
    assert int(first.k) == k0 and int(first.time) == 0, "reset's step"
    rng = np.random.default_rng(seed)
    inverse = AdaptiveInverseController(env.unwrapped.prior)
    rec: dict[str, list] = {k: [] for k in ("w0", "u0", "a", "w1", "obs", "r", "e", "u", "v", "flags")}
    u_prev = np.zeros(6)
    for _ in range(steps):
        a = rng.uniform(-1.05, 1.05, 6) if policy == "random" else inverse.act(obs)
        rec["w0"].append(np.array(env.unwrapped._w))
        rec["u0"].append(u_prev)
        obs, r, term, trunc, info = env.step(a)
        u_prev = np.array(info["u"])
        for key, val in (("a", a), ("w1", env.unwrapped._w), ("obs", obs), ("r", r), ("e", info["e"]), ("u", info["u"]),
                         ("v", info["v"]), ("flags", (term, trunc, info["action_clipped"]))):  # fmt: skip
            rec[key].append(np.array(val))
        if term or trunc:
            break
    R = {k: np.asarray(v) for k, v in rec.items()}
    n = len(R["a"])
    states = first.replace(w=jnp.asarray(R["w0"]), u_prev=jnp.asarray(R["u0"]), k=k0 + jnp.arange(n), time=jnp.arange(n))
    states = jax.tree.map(lambda x: x if x.shape[:1] == (n,) else jnp.broadcast_to(x, (n, *x.shape)), states)
    keys = jax.random.split(jax.random.key(seed), n)
    fobs, out, fr, _, finfo = jax.jit(jax.vmap(fenv.step_env, in_axes=(0, 0, 0, None)))(keys, states, jnp.asarray(R["a"]), params)
    size = np.maximum(np.abs(R["w0"]).max(1), np.abs(R["w1"]).max(1))  # each step's largest state entry
    assert (np.abs(np.asarray(out.w) - R["w1"]).max(1) <= REL * size).all(), "w"
    for key in ("u", "v"):
        assert (np.abs(np.asarray(finfo[key]) - R[key]).max(1) <= REL * np.abs(R[key]).max(1)).all(), key
    assert (np.abs(np.asarray(finfo["e"]) - R["e"]).max(1) <= REL * size).all(), "e"  # e = x - x_m: of the state's size
    dt = env.unwrapped.scenario.dt
    assert (np.abs(np.asarray(fr) - R["r"]) <= 2 * dt * np.abs(R["e"]).sum(1) * REL * size + 1e-300).all(), "reward"
    _same_float32(fobs, R["obs"], size[:, None], "observations")
    flags = np.stack([np.asarray(finfo[k]) for k in ("terminated", "truncated", "action_clipped")], axis=1)
    np.testing.assert_array_equal(flags, R["flags"])
    return n


FAULTS = [
    {"kind": "loss", "array": 1, "time": 0.5, "value": 0.4},
    {"kind": "dead", "array": 4, "time": 0.2},
    {"kind": "loss", "array": 4, "time": 0.9, "value": 0.7},  # a later event on the dead array replaces it
    {"kind": "stuck", "array": 2, "time": 0.3},
    {"kind": "stuck", "array": 0, "time": 0.4, "value": -3.0},
    {"kind": "drift", "array": 5, "time": 0.1, "theta1_rate": 0.05, "theta2_rate": -0.02, "until": 2.0},
]
CASES = {
    "paper": ("sj_gym/SyntheticJet-v0", {}),
    "disturbed": ("sj_gym/SyntheticJetDisturbed-v0", {}),
    "lagged": ("sj_gym/SyntheticJetDisturbed-v0", {"actuator_lag": 0.05}),
    "faults": ("sj_gym/SyntheticJetDisturbed-v0", {"faults": FAULTS}),
    "faults-lagged": ("sj_gym/SyntheticJetDisturbed-v0", {"faults": FAULTS, "actuator_lag": 0.05}),
    "gain-switch": ("sj_gym/SyntheticJetDisturbed-v0", {"eta_after": [1.0, 0.5, 1.0, 0.8, 1.0, 1.0], "eta_switch_time": 0.6}),
}


@pytest.mark.parametrize("case", list(CASES))
def test_random_actions_fly_the_numba_envs_episode(case: str) -> None:
    """Random actions until the episode leaves the envelope (the open-loop plant diverges within seconds)."""
    env_id, kw = CASES[case]
    assert _compare(env_id, kw, 3000, "random") > 300


@pytest.mark.parametrize("case", ["disturbed", "faults-lagged"])
def test_the_paper_controllers_episode_is_the_numba_envs(case: str) -> None:
    """The adaptive inverse's actions (on the numba env's observations) to both: the whole 100 s episode, step for
    step."""
    env_id, kw = CASES[case]
    assert _compare(env_id, kw, 10_000, "inverse") == 10_000


@pytest.mark.parametrize("k0", [37, 4321])
def test_an_episode_started_at_t0_is_the_numba_envs(k0: int) -> None:
    """``reset_at(key, params, k0)`` is the numba env's ``reset(options={"t0": k0 dt})``: the reset observation (r and d
    at t0) and every step after, under the adaptive inverse, with faults some of which are already past at t0 = 0.37 s
    (training's random start times)."""
    env_id, kw = CASES["faults"]
    assert _compare(env_id, kw, 2000, "inverse", k0=k0) == 2000


def _mutated_params(monkeypatch: pytest.MonkeyPatch, change) -> None:  # noqa: ANN001
    """The twin's params built by sj_gym's code, then ``change``d (a mutant)."""
    from sj_gym import functional

    original = functional.params_of
    monkeypatch.setattr(functional, "params_of", lambda sc: change(original(sc)))


def test_mutant_a_start_one_step_early_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """The comparison fails when the twin's start-time reset reads the signals of the step before t0."""
    _mutated_params(monkeypatch, lambda p: p.replace(signals=jnp.concatenate([p.signals[:1], p.signals[:-1]])))
    with pytest.raises(AssertionError, match="reset"):
        _compare("sj_gym/SyntheticJetDisturbed-v0", {}, 10, "inverse", k0=4321)


def test_a_randomized_episodes_truth_as_overrides_is_the_same_episode() -> None:
    """The numba env's draw (jets, k3*, x(0), x_m(0), a fault) written as overrides, as the suites write theirs."""
    env = sj_gym.make("sj_gym/SyntheticJetRandomized-v0", randomization={"fault_probability": 1.0, "fault_window": [0.1, 1.0]})
    env.reset(seed=11)
    tr, w = env.unwrapped.reveal_truth(), env.unwrapped._w
    faults = [{"kind": f.kind, "array": f.array, "time": f.time, "value": f.value} for f in tr.faults]
    assert faults
    kw = {"theta1": tr.theta1.tolist(), "theta2": tr.theta2.tolist(), "k3": tr.k3.tolist(), "x0": w[:3].tolist(),
          "xm0": w[3:6].tolist(), "faults": faults}  # fmt: skip
    assert _compare("sj_gym/SyntheticJetDisturbed-v0", kw, 3000, "random") > 300


def test_mutant_a_table_one_step_late_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """The comparison fails when the twin reads the exogenous table one step late."""
    _mutated_params(monkeypatch, lambda p: p.replace(table=jnp.concatenate([p.table[:1], p.table[:-1]])))
    with pytest.raises(AssertionError):
        _compare("sj_gym/SyntheticJetDisturbed-v0", {}, 3000, "random")


@pytest.mark.long
def test_every_registered_id_jits_and_vmaps() -> None:
    from sj_gym import functional

    keys = jax.random.split(jax.random.key(0), 4)
    for env_id in sj_gym.ENV_IDS:
        env, params = functional.make(env_id, sensor_noise=0.03, actuator_lag=0.05)
        obs, state = jax.jit(jax.vmap(env.reset, in_axes=(0, None)))(keys, params)
        step = jax.jit(jax.vmap(env.step, in_axes=(0, 0, 0, None)))
        obs, state, reward, done, info = step(keys, state, jnp.zeros((4, 6)), params)
        assert obs.shape == (4, 16) and obs.dtype == jnp.float32 and np.isfinite(np.asarray(obs)).all()
        assert reward.shape == (4,) and not np.asarray(done).any()
        assert env.observation_space(params).shape == (16,) and env.action_space(params).shape == (6,)
    with pytest.raises(ValueError, match="env_id: expected one of"):
        functional.make("sj_gym/Nope-v0")


def test_randomized_resets_draw_the_randomizations_distribution() -> None:
    """Jets, k3*, x(0) and the fault's occurrence: the twin's draws against Randomization.sample's (two-sample KS,
    a binomial bound)."""
    from scipy import stats

    from sj_gym import functional

    rz = {"fault_probability": 0.5, "fault_window": [0.0, 100.0], "paper_jets_probability": 0.25}
    env, params = functional.make("sj_gym/SyntheticJetRandomized-v0", randomization=rz)
    n = 3000
    _, st = jax.vmap(env.reset, in_axes=(0, None))(jax.random.split(jax.random.key(1), n), params)
    ref = sj_gym.make("sj_gym/SyntheticJetRandomized-v0", randomization=rz).unwrapped
    sc, rng = ref._scenario if hasattr(ref, "_scenario") else ref.scenario, np.random.default_rng(2)
    draws = [sc.randomization.sample(rng, sc.truth) for _ in range(n)]
    for name, twin, numpy_draws in (
        ("theta1", st.theta1[:, 0], [d[0].theta1[0] for d in draws]),
        ("theta2", st.theta2[:, 3], [d[0].theta2[3] for d in draws]),
        ("k3", st.k3[:, 5], [d[0].k3[5] for d in draws]),
        ("x0", st.w[:, 1], [d[1][1] for d in draws]),
    ):
        assert stats.ks_2samp(np.asarray(twin), numpy_draws).pvalue > 1e-4, name
    faulted = np.isfinite(np.asarray(st.gain_time)).any(-1) | np.isfinite(np.asarray(st.stuck_time)).any(-1)
    assert abs(faulted.mean() - 0.5) < 5 * np.sqrt(0.25 / n)


def test_gyro_noise_has_the_scenarios_sigma_and_is_white() -> None:
    """The measured e minus the true e over 64 short episodes (inside the Box: no clipping): mean 0, variance
    sigma^2 (chi-square), no correlation from one step to the next."""
    from scipy import stats

    from sj_gym import functional

    sigma = np.array([0.03, 0.05, 0.02])
    env, params = functional.make("sj_gym/SyntheticJet-v0", sensor_noise=sigma.tolist())

    def episode(key: jax.Array) -> jax.Array:
        _, state = env.reset_env(key, params)

        def one(state, k):  # noqa: ANN001, ANN202
            obs, state, _, _, info = env.step_env(k, state, jnp.zeros(6), params)
            return state, obs[13:16].astype(jnp.float64) - info["e"]

        return jax.lax.scan(one, state, jax.random.split(key, 25))[1]

    z = np.asarray(jax.jit(jax.vmap(episode))(jax.random.split(jax.random.key(3), 64))) / sigma  # (64, 25, 3)
    n = z.size
    assert abs(z.mean()) < 5 / np.sqrt(n)
    chi = float((z**2).sum())
    assert stats.chi2.cdf(chi, n) > 1e-5 and stats.chi2.sf(chi, n) > 1e-5
    assert abs(np.corrcoef(z[:, :-1].ravel(), z[:, 1:].ravel())[0, 1]) < 5 / np.sqrt(n)


@pytest.mark.parametrize("env_id", ["sj_gym/SyntheticJet-v0", "sj_gym/SyntheticJetDisturbed-v0"])
def test_the_jax_adaptive_inverse_is_the_numpy_controller(env_id: str) -> None:
    """Over the paper's whole episode, on the same observations: the estimates and the voltage to 1e-12 relative each
    step, the float32 actions equal (one compiled scan)."""
    from agents.controllers import functional as ctrl
    from agents.controllers.adaptive_inverse import AdaptiveInverseController

    env = sj_gym.make(env_id)
    obs, _ = env.reset(seed=0)
    numpy_ctrl = AdaptiveInverseController(env.unwrapped.prior)
    seen, actions, est = [], [], []
    for _ in range(env.unwrapped.scenario.max_episode_steps):
        seen.append(obs)
        actions.append(numpy_ctrl.act(obs))
        est.append(np.concatenate([numpy_ctrl.theta1, numpy_ctrl.theta2, numpy_ctrl.k3]))
        obs, _, term, trunc, _ = env.step(actions[-1])
        if term or trunc:
            break
    params = ctrl.inverse_params(env.unwrapped.prior)

    def one(state, o):  # noqa: ANN001, ANN202
        a, state = ctrl.act(params, state, o)
        return state, (a, jnp.concatenate([state.theta1, state.theta2, state.k3]))

    _, (a, e) = jax.jit(lambda obs: jax.lax.scan(one, ctrl.init(params), obs))(jnp.asarray(np.asarray(seen)))
    est = np.asarray(est)
    assert len(est) == 10_000
    assert (np.abs(np.asarray(e) - est) <= 1e-12 * np.abs(est)).all()
    np.testing.assert_array_max_ulp(np.asarray(a), np.asarray(actions), 1)


def test_the_jax_adaptive_inverse_has_gradients_in_its_gains() -> None:
    """d(ISE)/d(gamma1) through 2 s of closed loop on the twin equals a central difference. Step 0.05: the twin's
    float32 observations quantize the ISE, so a smaller step measures that noise (h = 1e-3: 6.5e-4 apart) and a
    larger one the O(h^2) term (h = 1: 4e-3); at 0.05 they agreed to 1.1e-5."""
    from agents.controllers import functional as ctrl
    from sj_gym import functional

    env, p = functional.make("sj_gym/SyntheticJetDisturbed-v0")
    prior = sj_gym.make("sj_gym/SyntheticJetDisturbed-v0").unwrapped.prior

    def ise(gamma1: jax.Array) -> jax.Array:
        cp = ctrl.inverse_params(prior).replace(gamma1=gamma1)
        obs, state = env.reset_env(jax.random.key(0), p)

        def one(carry, k):  # noqa: ANN001, ANN202
            obs, state, cs = carry
            a, cs = ctrl.act(cp, cs, obs, cast=False)  # (a float32 action would quantize the difference quotient)
            obs, state, r, _, _ = env.step_env(k, state, a, p)
            return (obs, state, cs), -r

        return jax.lax.scan(one, (obs, state, ctrl.init(cp)), jax.random.split(jax.random.key(1), 200))[1].sum()

    g = float(jax.jit(jax.grad(ise))(20.0))
    f = jax.jit(ise)
    fd = float((f(20.05) - f(19.95)) / 0.1)
    assert g != 0 and abs(g - fd) <= 1e-4 * abs(fd), (g, fd)
