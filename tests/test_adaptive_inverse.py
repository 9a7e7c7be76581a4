"""The paper's adaptive inverse controller: Lyapunov decrease, projection, tracking, no truth, dt -> 0."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import sj_gym
from agents.benchmark.episodes import run_episode
from agents.controllers import AdaptiveInverseController, FixedInverseController, PerfectInverseController, make_controller
from sj_gym.env import SyntheticJetEnv

PAPER_IDS = ["sj_gym/SyntheticJet-v0", "sj_gym/SyntheticJetDisturbed-v0"]


def lyapunov(env: SyntheticJetEnv, ctrl: AdaptiveInverseController) -> float:
    """Eq. 18 (Eq. 28 with the k3 term when the controller adapts k3). Reads truth: a test may."""
    tr = env.reveal_truth()
    e = env._w[:3] - env._w[3:]
    V = float(e @ env.prior.design.P @ e)
    V += float(np.sum((ctrl.theta1 - tr.theta1) ** 2) / ctrl.gamma1 + np.sum((ctrl.theta2 - tr.theta2) ** 2) / ctrl.gamma2)
    if ctrl.disturbance:
        V += float(np.sum((ctrl.k3 - tr.k3) ** 2) / ctrl.gamma3)
    return V


def lyapunov_trace(scenario: str, dt: float, seconds: float) -> np.ndarray:
    env = SyntheticJetEnv(scenario, dt=dt)
    ctrl = AdaptiveInverseController(env.prior)
    obs, _ = env.reset(seed=0)
    V = [lyapunov(env, ctrl)]
    for _ in range(round(seconds / dt)):
        obs, *_ = env.step(ctrl.act(obs))
        V.append(lyapunov(env, ctrl))
    return np.array(V)


@pytest.mark.parametrize("scenario", ["paper", "paper_disturbed"])
def test_lyapunov_function_does_not_increase(scenario: str) -> None:
    """V' = -e^T Q e <= 0 in continuous time (Eqs. 20-22). Sampled at dt, V may rise per step only by
    the local error of zero-order hold and forward Euler, O(dt^2) per step: halving dt must cut the
    largest rise by about 4 (>= 3 asserted), and the summed rises must vanish at first order."""
    V1 = lyapunov_trace(scenario, 0.01, 20.0)
    V2 = lyapunov_trace(scenario, 0.005, 20.0)
    rise1, rise2 = np.diff(V1).clip(min=0), np.diff(V2).clip(min=0)
    assert V1[-1] < 0.9 * V1[0] and V2[-1] < 0.9 * V2[0]  # it decreases overall (the theta~ part need not vanish)
    assert rise1.max() / max(rise2.max(), 1e-300) >= 3.0
    assert rise1.sum() / max(rise2.sum(), 1e-300) >= 1.5
    assert rise1.max() <= 1e-3 * V1[0]  # each rise is tiny against V itself


def test_projection_holds_estimates_at_the_lower_bound() -> None:
    env = SyntheticJetEnv("paper")
    prior = env.prior
    ctrl = AdaptiveInverseController(prior, theta1_init=np.full(6, 0.5), theta2_init=np.full(6, 0.5), gamma1=1e4, gamma2=1e4)
    ctrl.reset()
    obs = np.zeros(16, np.float32)
    obs[0:3] = [2.0, 0.0, 2.0]  # a large, persistent error: e^T P b_i < 0 for some i drives theta2_i down hard
    for _ in range(500):
        ctrl.act(obs)
        assert np.all(ctrl.theta1 >= prior.theta1_lower) and np.all(ctrl.theta2 >= prior.theta2_lower)
    assert np.any(ctrl.theta1 == prior.theta1_lower) or np.any(ctrl.theta2 == prior.theta2_lower)


def _episode(env_id: str, name: str, dt: float) -> tuple[np.ndarray, float]:
    env = sj_gym.make(env_id, dt=dt)
    rec = run_episode(env, make_controller(name, env), seed=0, record_estimates=False)
    assert not rec.terminated and np.isclose(rec.t[-1], 100.0)
    return rec.e, float((rec.e**2).sum() * dt)


@pytest.mark.parametrize("env_id", PAPER_IDS)
def test_adaptive_beats_fixed_inverse_tenfold(env_id: str) -> None:
    _, ise_adaptive = _episode(env_id, "adaptive-inverse", 0.01)
    _, ise_fixed = _episode(env_id, "fixed-inverse", 0.01)
    assert ise_adaptive * 10 <= ise_fixed


@pytest.mark.parametrize("env_id", PAPER_IDS)
@pytest.mark.long
def test_tracking_error_decays_tenfold(env_id: str) -> None:
    """RMS ||e|| over the last 10 s <= 1/10 of the first second's.

    Run at dt = 0.001: the paper's laws are continuous-time, and at dt = 0.01 the
    zero-order-hold floor alone (visible in the oracle's residual) leaves the ratio at ~9.9.
    """
    dt = 0.001
    e, _ = _episode(env_id, "adaptive-inverse", dt)
    n1 = round(1 / dt)
    rms = lambda s: float(np.sqrt(np.mean(np.sum(s**2, axis=1))))  # noqa: E731
    assert rms(e[-10 * n1 :]) * 10 <= rms(e[:n1])


def test_controllers_never_read_truth(env_pair) -> None:  # noqa: ANN001 - fixture
    """Built from the prior, controllers act identically whatever the truth behind the env."""
    a, b = env_pair
    for cls in (AdaptiveInverseController, FixedInverseController):
        ca, cb = cls(a.prior), cls(b.prior)
        oa, _ = a.reset(seed=0)
        ob, _ = b.reset(seed=0)
        np.testing.assert_array_equal(ca.act(oa), cb.act(ob))  # the first action: same observation
        # and along a whole observation sequence from env a
        ca.reset(), cb.reset()
        obs, _ = a.reset(seed=0)
        for _ in range(300):
            act_a, act_b = ca.act(obs), cb.act(obs)
            np.testing.assert_array_equal(act_a, act_b)
            obs, *_ = a.step(act_a)
    # the truth is really different: the oracle, which is handed it, acts differently
    pa, pb = PerfectInverseController(a.prior, a.reveal_truth()), PerfectInverseController(b.prior, b.reveal_truth())
    assert not np.allclose(pa.act(oa), pb.act(ob))


@pytest.mark.parametrize(
    "name", ["adaptive-inverse", "fixed-inverse", "baseline-inverse", "policy:policies/ppo/SyntheticJet-v0_1"]
)
def test_make_controller_never_reads_truth(name: str) -> None:
    """The path every reported number takes: a controller from ``make_controller`` acts bit-identically on a
    given observation sequence after the env's hidden truth is replaced; the oracle's actions change."""
    import agents

    obs_seq = []
    env = sj_gym.make("sj_gym/SyntheticJetDisturbed-v0", faults=[{"kind": "loss", "array": 1, "time": 0.5, "value": 0.3}])
    obs, _ = env.reset(seed=0)
    ref = agents.make_controller("adaptive-inverse", env)
    for _ in range(200):
        obs_seq.append(obs)
        obs, *_ = env.step(ref.act(obs))

    original = env.unwrapped._truth

    def actions(controller: str, swap: bool) -> np.ndarray:
        env.reset(seed=0)
        base = env.unwrapped
        base._truth = original
        if swap:  # another world behind the same prior: other jets, gains, disturbances and faults
            base._truth = dataclasses.replace(
                original,
                theta1=original.theta1 * 1.3,
                theta2=original.theta2 * 0.8,
                eta=np.full(6, 0.7),
                k3=np.full(6, 0.1),
                faults=(),
            )
        ctrl = agents.make_controller(controller, env)  # built after the swap: reading the truth at construction shows
        ctrl.reset(seed=0)
        return np.array([ctrl.act(o) for o in obs_seq])

    np.testing.assert_array_equal(actions(name, False), actions(name, True))
    if name == "adaptive-inverse":  # the swap is real: the oracle, handed the truth, acts differently
        assert not np.array_equal(actions("perfect-inverse", False), actions("perfect-inverse", True))


def test_assumption_7_violation_is_handled_and_counted() -> None:
    env = SyntheticJetEnv("paper")
    ctrl = AdaptiveInverseController(env.prior)
    obs = np.zeros(16, np.float32)
    obs[2] = -9.0  # yaw rate: K1 row 5 has 3.69 -> u_d5 = 33 deg > theta2_5(0) = 11
    action = ctrl.act(obs)
    assert ctrl.assumption7_violations >= 1
    assert np.all(np.isfinite(action)) and np.all(np.abs(action) <= 1)
    v = env.action_to_voltage(action)
    assert np.all(v >= env.prior.v_min - 1e-9) and np.all(v <= env.prior.v_max + 1e-9)
    assert np.all(np.isfinite(ctrl.theta1)) and np.all(np.isfinite(ctrl.theta2))
    ctrl.reset()
    assert ctrl.assumption7_violations == 0


def _continuous_closed_loop(env: SyntheticJetEnv, ctrl: AdaptiveInverseController, T: float) -> np.ndarray:
    """Eqs. 6, 13, 14, 23, 24, 26 as one ODE (no projection: it stays inactive, checked by the caller)."""
    tr, prior = env.reveal_truth(), env.prior
    A, B, Am, Bk2 = tr.plant.A, tr.plant.B, prior.reference_model, prior.Bk2
    K1, k2, PB = prior.design.K1, prior.design.k2, prior.plant.B.T @ prior.design.P
    ref = env.scenario.reference

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        x, xm, th1, th2, k3 = y[:3], y[3:6], y[6:12], y[12:18], y[18:24]
        r, d = float(ref(t)), np.sin(prior.omega * t)
        ud = -K1 @ x + k2 * r - k3 * d
        v = th1 / (th2 - ud)
        u = tr.eta * (tr.theta2 - tr.theta1 / v)
        e = x - xm
        ePb = PB @ e
        return np.concatenate(
            [
                A @ x + B @ u + B @ (tr.k3 * d),
                Am @ xm + Bk2 * r,
                -ctrl.gamma1 * ePb * (th2 - ud) / th1,
                ctrl.gamma2 * ePb,
                ctrl.gamma3 * ePb * d,
            ]
        )

    y0 = np.concatenate([env.scenario.x0, env.scenario.xm0, ctrl.theta1_init, ctrl.theta2_init, ctrl.k3_init])
    return solve_ivp(rhs, (0, T), y0, method="DOP853", rtol=1e-11, atol=1e-13).y[:, -1]


def test_sampled_closed_loop_converges_to_continuous_at_first_order() -> None:
    T = 2.0
    errors = []
    for dt in (0.01, 0.005, 0.0025):
        env = SyntheticJetEnv("paper_disturbed", dt=dt)
        ctrl = AdaptiveInverseController(env.prior)
        obs, _ = env.reset(seed=0)
        for _ in range(round(T / dt)):
            obs, *_ = env.step(ctrl.act(obs))
        sampled = np.concatenate([env._w, ctrl.theta1, ctrl.theta2, ctrl.k3])
        exact = _continuous_closed_loop(env, ctrl, T)
        assert np.all(exact[6:18] > 1.0)  # projection (at 0.1) never active: the ODE needs none
        errors.append(np.linalg.norm(sampled - exact))
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(1.6 <= r <= 2.5 for r in ratios), (errors, ratios)


def test_no_nan_from_controllers_on_random_observations() -> None:
    env = SyntheticJetEnv("paper_disturbed")
    rng = np.random.default_rng(0)
    for name in ("adaptive-inverse", "fixed-inverse", "baseline-inverse", "perfect-inverse"):
        ctrl = make_controller(name, env)
        env.reset(seed=0)
        ctrl.reset()
        for _ in range(200):
            obs = rng.uniform(env.observation_space.low, env.observation_space.high).astype(np.float32)
            a = ctrl.act(obs)
            assert a.shape == (6,) and a.dtype == np.float32 and np.all(np.isfinite(a)) and np.all(np.abs(a) <= 1)


def test_paper_controller_never_saturates_on_paper_scenarios() -> None:
    for env_id in PAPER_IDS:
        env = sj_gym.make(env_id)
        ctrl = make_controller("adaptive-inverse", env)
        rec = run_episode(env, ctrl, seed=0, record_estimates=False)
        assert ctrl.saturations == 0 and ctrl.assumption7_violations == 0 and not rec.clipped.any()
        assert rec.v.min() > env.unwrapped.prior.v_min and rec.v.max() < env.unwrapped.prior.v_max
