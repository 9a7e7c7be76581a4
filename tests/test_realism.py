"""Realism options: faults, actuator lag and sensor noise, against solve_ivp, closed forms and the batched env."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import sj_gym.vector
from agents.controllers import AdaptiveInverseController
from sj_gym.env import SyntheticJetEnv
from sj_gym.model import GYRO_NOISE_SIGMA, Fault
from sj_gym.testing import EVERY_FAULT, SWITCHING_REFERENCE, compare_with_solve_ivp

REALISM = {
    "lag": {"actuator_lag": 0.05},
    "faults": {"faults": EVERY_FAULT},
    "all": {"actuator_lag": [0.03, 0.05, 0.04, 0.06, 0.05, 0.02], "faults": EVERY_FAULT, "reference": SWITCHING_REFERENCE},
}


@pytest.mark.parametrize("option", sorted(REALISM))
def test_realism_options_match_solve_ivp(option: str) -> None:
    """The exact step with lag and/or every fault kind vs solve_ivp on the continuous system (same held inputs)."""
    env = SyntheticJetEnv("paper_disturbed", **REALISM[option])
    env.reset(seed=0)
    actions = np.random.default_rng(2).uniform(-1, 1, (200, 6))
    worst_state, worst_u = compare_with_solve_ivp(env, actions)
    assert worst_state <= 1e-9, worst_state
    assert worst_u <= 1e-13, worst_u


def test_lag_follows_the_first_order_closed_form() -> None:
    """Constant input from delta(0) = 0: delta(t) = u (1 - exp(-t / tau))."""
    tau = 0.05
    env = SyntheticJetEnv("paper", actuator_lag=tau)
    env.reset(seed=0)
    a = np.full(6, 0.3, np.float32)
    for k in range(1, 31):
        info = env.step(a)[4]
        np.testing.assert_allclose(info["deflection"], info["u"] * (1 - np.exp(-k * 0.01 / tau)), rtol=1e-12)


def test_fault_kinds_act_on_the_deflection_as_documented() -> None:
    faults = [
        {"kind": "loss", "array": 0, "time": 0.05, "value": 0.3},
        {"kind": "dead", "array": 1, "time": 0.05},
        {"kind": "stuck", "array": 2, "time": 0.05},
        {"kind": "stuck", "array": 3, "time": 0.05, "value": -1.5},
    ]
    healthy, faulty = SyntheticJetEnv("paper"), SyntheticJetEnv("paper", faults=faults)
    healthy.reset(seed=0)
    faulty.reset(seed=0)
    rng = np.random.default_rng(0)
    for k in range(10):
        a = rng.uniform(-1, 1, 6).astype(np.float32)
        u0, u1 = healthy.step(a)[4]["u"], faulty.step(a)[4]["u"]
        if k < 5:  # t_k < 0.05 s
            np.testing.assert_array_equal(u0, u1)
            held = u1[2]
        else:
            assert u1[0] == pytest.approx(0.3 * u0[0], rel=1e-14)
            assert u1[1] == 0.0
            assert u1[2] == held  # frozen at its last deflection
            assert u1[3] == -1.5
            np.testing.assert_array_equal(u1[4:], u0[4:])


def test_drift_scales_theta_linearly_then_holds() -> None:
    fault = {"kind": "drift", "array": 5, "time": 0.1, "theta1_rate": 0.5, "theta2_rate": -0.2, "until": 0.3}
    env = SyntheticJetEnv("paper", faults=[fault])
    env.reset(seed=0)
    tr = env.reveal_truth()
    v = env.action_to_voltage(np.zeros(6))
    for k in range(50):
        t = k * 0.01
        el = min(max(t - 0.1, 0.0), 0.2)
        expected = tr.theta2[5] * (1 - 0.2 * el) - tr.theta1[5] * (1 + 0.5 * el) / v[5]
        assert env.step(np.zeros(6, np.float32))[4]["u"][5] == pytest.approx(expected, rel=1e-12)


def test_eta_after_is_a_loss_of_every_array() -> None:
    a = SyntheticJetEnv("paper", eta_after=np.full(6, 0.5), eta_switch_time=0.2)
    b = SyntheticJetEnv("paper", faults=[{"kind": "loss", "array": i, "time": 0.2, "value": 0.5} for i in range(6)])
    a.reset(seed=0)
    b.reset(seed=0)
    for _ in range(40):
        act = np.full(6, 0.2, np.float32)
        np.testing.assert_array_equal(a.step(act)[0], b.step(act)[0])


def test_sensor_noise_changes_observations_only() -> None:
    """The same action sequence gives bit-identical rewards, terminations and true errors with and without noise."""
    clean = gym.make("sj_gym/SyntheticJetRandomized-v0")
    noisy = gym.make("sj_gym/SyntheticJetRandomized-v0", sensor_noise=GYRO_NOISE_SIGMA)
    o0, _ = clean.reset(seed=3)
    o1, _ = noisy.reset(seed=3)
    ctrl = AdaptiveInverseController(clean.unwrapped.prior)  # keeps the episode inside the envelope
    diffs = [o1[:3].astype(float) - o0[:3]]
    obs = o0
    for _ in range(4000):
        a = ctrl.act(obs)
        s0, s1 = clean.step(a), noisy.step(a)
        obs = s0[0]
        assert s0[1] == s1[1] and s0[2] == s1[2]  # reward, terminated: bit-identical
        np.testing.assert_array_equal(s0[4]["e"], s1[4]["e"])
        np.testing.assert_array_equal(s0[0][3:13], s1[0][3:13])  # x_m, r, d untouched
        diffs.append(s1[0][:3].astype(float) - s0[0][:3])
        np.testing.assert_allclose(s1[0][13:] - s0[0][13:], diffs[-1], atol=1e-6)  # the measured e = x + n - x_m
    n = np.array(diffs)
    # white Gaussian noise of sigma 0.03 deg/s: the pooled sample std within 4 of its standard errors (sigma /
    # sqrt(2 N) for N samples: 2.6 % here), the mean within 4 standard errors
    pooled = n.ravel()
    np.testing.assert_allclose(pooled.std(), GYRO_NOISE_SIGMA, rtol=4 / np.sqrt(2 * len(pooled)))
    assert np.all(np.abs(n.mean(axis=0)) < 4 * GYRO_NOISE_SIGMA / np.sqrt(len(n)))
    assert abs(np.corrcoef(n[:-1, 0], n[1:, 0])[0, 1]) < 0.05  # white: no lag-1 correlation


def test_batched_env_equals_single_envs_with_every_realism_option() -> None:
    """Randomized jets, noise, lag and every fault, with next-step autoreset: batch == single envs, row by row."""
    kw = {"sensor_noise": [0.03, 0.02, 0.01], "actuator_lag": 0.05, "faults": EVERY_FAULT}
    N, T = 3, 150
    venv = gym.make_vec(
        "sj_gym/SyntheticJetRandomized-v0", num_envs=N, vectorization_mode="vector_entry_point", max_episode_steps=T, **kw
    )
    envs = [gym.make("sj_gym/SyntheticJetRandomized-v0", max_episode_steps=T, **kw) for _ in range(N)]
    ov, _ = venv.reset(seed=5)
    np.testing.assert_array_equal(ov, np.array([e.reset(seed=5 + i)[0] for i, e in enumerate(envs)]))
    rng = np.random.default_rng(1)
    prev = np.zeros(N, dtype=bool)
    resets = 0
    for _ in range(2 * T + 10):
        a = rng.uniform(-1, 1, (N, 6)).astype(np.float32)
        ov, rv, tv, trv, info = venv.step(a)
        for i, env in enumerate(envs):
            if prev[i]:
                o, _ = env.reset()
                r, te, tr = 0.0, False, False
                resets += 1
            else:
                o, r, te, tr, inf = env.step(a[i])
                np.testing.assert_allclose(info["deflection"][i], inf["deflection"], rtol=0, atol=1e-12)
            np.testing.assert_allclose(ov[i], o, rtol=0, atol=1e-6)
            assert abs(rv[i] - r) <= 1e-12 * max(1.0, abs(r))
            assert (tv[i], trv[i]) == (te, tr)
            prev[i] = te or tr
    assert resets >= N


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"faults": [{"kind": "melt", "array": 0, "time": 1.0}]}, ValueError, "fault.kind: expected one of"),
        (
            {"faults": [{"kind": "loss", "array": 6, "time": 1.0, "value": 0.5}]},
            ValueError,
            r"fault.array: expected an int in \[0, 5\]",
        ),
        ({"faults": [{"kind": "loss", "array": 0, "time": 1.0}]}, ValueError, "needs the remaining gain"),
        ({"faults": [{"kind": "dead", "array": 0, "time": -1.0}]}, ValueError, "fault.time: expected >= 0"),
        ({"faults": [{"kind": "dead", "array": 0, "time": 1.0, "rate": 2}]}, TypeError, "faults\\[0\\]"),
        ({"faults": {"kind": "dead", "array": 0, "time": 1.0}}, TypeError, "faults: expected a list"),
        ({"faults": [{"kind": "drift", "array": 0, "time": 0.0, "theta2_rate": -0.02}]}, ValueError, "a drift takes theta2"),
        ({"actuator_lag": [0.05, 0, 0, 0, 0, 0]}, ValueError, "actuator_lag: expected all zero"),
        ({"actuator_lag": -0.1}, ValueError, "actuator_lag: expected all >= 0"),
        ({"sensor_noise": [0.1, 0.1]}, ValueError, r"sensor_noise: expected shape \(3,\)"),
        ({"sensor_noise": float("nan")}, ValueError, "sensor_noise: expected finite"),
    ],
)
def test_bad_realism_options_raise_at_construction(kwargs: dict, exc: type, match: str) -> None:
    with pytest.raises(exc, match=match):
        gym.make("sj_gym/SyntheticJetDisturbed-v0", **kwargs)


@pytest.mark.parametrize(
    ("randomization", "match"),
    [
        ({"p1": [0.05, 1.0]}, r"every draw of theta2\* >= theta2_lower"),
        ({"p4": [4.5, 1e6]}, r"every draw of theta1\* >= theta1_lower"),
        ({"p2": "wide"}, "randomization.p2: expected a"),
        ({"k3": [0.0, float("inf")]}, r"randomization.k3\[1\]: expected a finite"),
        ({"x0_halfwidth": 20.0}, "x0_halfwidth: expected <= x_max"),
        ({"jets_per_array": 2.5}, "jets_per_array: expected an int"),
    ],
)
def test_randomization_ranges_are_validated_when_the_env_is_made(randomization: dict, match: str) -> None:
    with pytest.raises((ValueError, TypeError), match=match):
        gym.make("sj_gym/SyntheticJetRandomized-v0", randomization=randomization)


def test_truth_is_not_public() -> None:
    """``env.unwrapped.scenario`` holds no truth, faults or lag; only reveal_truth() does."""
    env = gym.make("sj_gym/SyntheticJet-v0", faults=[{"kind": "dead", "array": 0, "time": 1.0}], actuator_lag=0.05)
    public = env.unwrapped.scenario
    assert not any(hasattr(public, k) for k in ("truth", "faults", "actuator_lag", "theta1"))
    venv = sj_gym.vector.make_vec("sj_gym/SyntheticJet-v0", num_envs=2)
    assert not hasattr(venv.unwrapped.scenario, "truth")
    assert env.unwrapped.reveal_truth().faults == (Fault("dead", 0, 1.0),)


@pytest.mark.parametrize("value", [None, 2.5])
def test_a_stuck_array_with_lag_freezes_its_surface(value: float | None) -> None:
    """With actuator lag the stuck array's *surface* freezes (where it is, or at the value), not just its static
    command: the lagged deflection holds from the fault on, while the other arrays keep moving; and the episode
    matches solve_ivp on the same semantics (sj_gym.testing)."""
    fault = {"kind": "stuck", "array": 2, "time": 0.3, **({} if value is None else {"value": value})}
    env = SyntheticJetEnv("paper", actuator_lag=0.05, faults=[fault])
    env.reset(seed=0)
    a = np.full(6, 0.8, np.float32)  # a constant push: every healthy surface still rises after 0.3 s
    deflections = np.array([env.step(a)[4]["deflection"] for _ in range(80)])
    stuck_from = 30  # the step starting at t = 0.3 s
    held = deflections[stuck_from - 1, 2] if value is None else value
    np.testing.assert_array_equal(deflections[stuck_from:, 2], held)
    assert np.all(np.diff(deflections[stuck_from:, 0]) > 0)  # a healthy array keeps moving toward its command
    env.reset(seed=0)
    worst_state, worst_u = compare_with_solve_ivp(env, np.random.default_rng(3).uniform(-1, 1, (80, 6)))
    assert worst_state <= 1e-9 and worst_u <= 1e-13, (worst_state, worst_u)
