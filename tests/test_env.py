"""The Gymnasium envs: API checkers, determinism, exactness against solve_ivp, reward, bad input."""

from __future__ import annotations

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import sj_gym
from sj_gym.env import SJGymStateError, SyntheticJetEnv

IDS = sorted(sj_gym.ENV_IDS)


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env_without_warnings(env_id: str) -> None:
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env_without_warnings(env_id: str) -> None:
    from stable_baselines3.common.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(env_id).unwrapped, warn=True)


def test_make_from_code_that_never_imported_us(tmp_path) -> None:
    code = "import gymnasium as gym; e = gym.make('sj_gym:sj_gym/SyntheticJet-v0'); print(e.spec.max_episode_steps)"
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "10000"  # 100 s at dt = 0.01 s


def test_registered_time_limits() -> None:
    for env_id in IDS:
        assert gym.spec(env_id).max_episode_steps == 10_000
    env = sj_gym.make("sj_gym/SyntheticJet-v0", dt=0.001)
    assert env.spec.max_episode_steps == 100_000


def test_paper_initial_state_and_layout() -> None:
    env = gym.make("sj_gym/SyntheticJet-v0")
    obs, _ = env.reset(seed=123)
    np.testing.assert_allclose(obs[:3], [0.05, 0.008, -0.5], rtol=1e-7)
    np.testing.assert_allclose(obs[3:6], [0.06, 0.004, -0.3], rtol=1e-7)
    assert obs[6] == 0.0  # r(0) = 0.5 sin(0)
    np.testing.assert_allclose(obs[7:13], 0.0)  # d(0) = sin(0)
    np.testing.assert_allclose(obs[13:16], obs[:3] - obs[3:6], atol=1e-7)


def _rollout(env: gym.Env, seed: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    for _ in range(n):
        obs, r, term, trunc, _ = env.step(rng.uniform(-1, 1, 6).astype(np.float32))
        observations.append(obs)
        rewards.append(r)
        if term or trunc:
            obs, _ = env.reset()
            observations.append(obs)
    return np.array(observations), np.array(rewards)


@pytest.mark.parametrize("env_id", IDS)
def test_seeded_determinism(env_id: str) -> None:
    a = _rollout(gym.make(env_id), 7, 300)
    b = _rollout(gym.make(env_id), 7, 300)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_randomized_env_draws_truth_per_episode_and_keeps_prior_valid() -> None:
    env = gym.make("sj_gym/SyntheticJetRandomized-v0").unwrapped
    truths = []
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        tr = env.reveal_truth()
        truths.append(tr.theta1.copy())
        assert np.all(env.prior.theta1_lower <= tr.theta1) and np.all(env.prior.theta2_lower <= tr.theta2)
        assert env.observation_space.contains(obs)
    assert len({tuple(t) for t in truths}) == 5
    env.reset(seed=3)
    np.testing.assert_array_equal(env.reveal_truth().theta1, truths[3])


def test_truth_never_in_observation(env_pair) -> None:  # noqa: ANN001 - fixture
    """Two envs differing only in theta*, eta and k3 give the same first observation and the same prior; and along
    whole episodes every observation is the documented function of the flight state and time alone, (x, x_m, r(t),
    sin(omega t), x - x_m), clipped to the space, so nothing of the truth can ride along."""
    a, b = env_pair
    np.testing.assert_array_equal(a.reset(seed=0)[0], b.reset(seed=0)[0])
    assert not any(k in dir(a.prior) for k in ("theta1", "theta2", "k3", "eta"))
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (300, 6)).astype(np.float32)
    for env in (a, b):
        obs, _ = env.reset(seed=0)
        low, high = env.observation_space.low, env.observation_space.high
        for k, act in enumerate(actions, start=1):
            obs, *_ = env.step(act)
            x, xm, t = env._w[:3], env._w[3:6], k * env.scenario.dt
            expected = np.concatenate([x, xm, [env.scenario.reference(t)], np.sin(env.prior.omega * t), x - xm])
            np.testing.assert_allclose(obs, np.clip(expected, low, high).astype(np.float32), rtol=1e-6, atol=1e-6)
    assert not np.allclose(a._w, b._w)  # the two worlds flew differently


@pytest.mark.long
def test_integration_matches_solve_ivp() -> None:
    """Exact discretization vs solve_ivp (rtol 1e-12) with disturbances, a gain switch and a reference switch."""
    from sj_gym.testing import SWITCHING_REFERENCE, compare_with_solve_ivp

    env = SyntheticJetEnv(
        "paper_disturbed", dt=0.01, reference=SWITCHING_REFERENCE, eta_after=np.full(6, 0.8), eta_switch_time=0.8
    )
    env.reset(seed=0)
    actions = np.random.default_rng(1).uniform(-1.2, 1.2, (200, 6))
    worst_state, worst_u = compare_with_solve_ivp(env, actions)
    assert worst_state <= 1e-9, worst_state
    assert worst_u <= 1e-13, worst_u


def test_return_is_minus_sampled_ise() -> None:
    env = gym.make("sj_gym/SyntheticJetDisturbed-v0")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    total, ise = 0.0, 0.0
    for _ in range(500):
        obs, r, term, trunc, info = env.step(rng.uniform(-0.3, 0.3, 6).astype(np.float32))
        total += r
        e = info["e"]
        ise += 0.01 * float(e @ e)
        np.testing.assert_allclose(e, obs[:3].astype(float) - obs[3:6], atol=1e-6)
        assert isinstance(r, float) and isinstance(term, bool)
    assert total == pytest.approx(-ise, rel=1e-12)


def test_step_reference_reaches_final_value() -> None:
    """x_m follows Eq. 13 to the closed-form final value of Eq. 34 for a step r = 0.5."""
    env = SyntheticJetEnv("paper", reference="step", x_max=1e6)
    env.reset(seed=0)
    for _ in range(2500):  # 25 s >> 1 / 0.5125 s; x itself diverges (open loop) but x_m does not depend on it
        env.step(np.zeros(6, np.float32))
    xm_inf = -np.linalg.solve(env.prior.reference_model, env.prior.Bk2) * 0.5
    np.testing.assert_allclose(env._w[3:], xm_inf, atol=1e-4)


def test_divergence_terminates_and_observation_stays_in_box() -> None:
    env = gym.make("sj_gym/SyntheticJet-v0")
    env.reset(seed=0)
    for _ in range(10_000):
        obs, r, term, trunc, info = env.step(np.ones(6, np.float32))
        assert np.all(np.isfinite(obs)) and np.isfinite(r)
        assert env.observation_space.contains(obs)
        if term:
            break
    assert term and not trunc
    assert np.abs(info["e"]).max() > 0
    with pytest.raises(SJGymStateError, match="terminated"):
        env.unwrapped.step(np.zeros(6, np.float32))


def test_action_clipping_is_flagged() -> None:
    env = gym.make("sj_gym/SyntheticJet-v0").unwrapped
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.full(6, 3.0, np.float32))
    assert info["action_clipped"]
    np.testing.assert_allclose(info["v"], env.prior.v_max)
    _, _, _, _, info = env.step(np.zeros(6, np.float32))
    assert not info["action_clipped"]


def test_public_action_map_round_trip() -> None:
    env = gym.make("sj_gym/SyntheticJet-v0").unwrapped
    v = np.array([1.0, 2.0, 3.0, 5.0, 8.0, 10.0])
    np.testing.assert_allclose(env.action_to_voltage(env.voltage_to_action(v)), v)


def test_gain_switch_changes_deflection() -> None:
    env = SyntheticJetEnv("paper", eta_after=np.full(6, 0.5), eta_switch_time=0.05)
    env.reset(seed=0)
    a = np.zeros(6, np.float32)
    u_before = [env.step(a)[4]["u"] for _ in range(5)][-1]
    u_after = env.step(a)[4]["u"]
    np.testing.assert_allclose(u_after, 0.5 * u_before)


def test_render_rgb_array() -> None:
    env = gym.make("sj_gym/SyntheticJet-v0", render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(20):
        env.step(np.zeros(6, np.float32))
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert not np.array_equal(img, env.unwrapped._renderer.background)  # the traces were drawn
    env.close()


@pytest.mark.parametrize(("dt", "fps"), [(0.01, 100), (0.02, 50), (0.001, 1000)])
def test_render_fps_is_simulated_time(dt: float, fps: int) -> None:
    """One frame per step: a recorded video plays at the simulated speed."""
    env = gym.make("sj_gym/SyntheticJet-v0", render_mode="rgb_array", dt=dt)
    assert env.metadata["render_fps"] == fps and env.unwrapped.metadata["render_fps"] == fps
    assert sj_gym_env_cls_fps() == 100  # the class default is untouched


def sj_gym_env_cls_fps() -> int:
    return SyntheticJetEnv.metadata["render_fps"]


def test_reset_options_set_initial_state() -> None:
    env = gym.make("sj_gym/SyntheticJet-v0")
    obs, _ = env.reset(seed=0, options={"x0": [0.1, 0.2, 0.3], "xm0": [0.0, 0.0, 0.0]})
    np.testing.assert_allclose(obs[:6], [0.1, 0.2, 0.3, 0, 0, 0], rtol=1e-6)


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("action", "match"),
    [
        (np.array([np.nan, 0, 0, 0, 0, 0]), r"action: expected finite"),
        (np.array([np.inf, 0, 0, 0, 0, 0]), r"action: expected finite"),
        (np.zeros(5), r"action: expected shape \(6,\), got \(5,\)"),
        (np.zeros((1, 6)), r"action: expected shape \(6,\), got \(1, 6\)"),
    ],
)
def test_bad_actions_raise(action: np.ndarray, match: str) -> None:
    env = gym.make("sj_gym/SyntheticJet-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(action)


def test_non_numeric_action_raises() -> None:
    env = SyntheticJetEnv()
    env.reset(seed=0)
    with pytest.raises(TypeError, match=r"action: expected real numbers, got dtype <U1"):
        env.step(np.array(list("abcdef")))


def test_step_before_reset() -> None:
    with pytest.raises(SJGymStateError, match=r"before reset"):
        SyntheticJetEnv().step(np.zeros(6))


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"theta1": [-1.0, 29.9, 26.8, 23.8, 20.5, 17.75]}, ValueError, r"theta1: expected all > 0"),
        (
            {"theta1_lower": np.full(6, 35.0), "theta1_init": np.full(6, 40.0)},
            ValueError,
            r"theta1_lower: expected <= true theta1",
        ),
        ({"theta1_init": np.full(6, 0.05)}, ValueError, r"theta1_init: expected >= theta1_lower"),
        ({"dt": 0.0}, ValueError, r"dt: expected > 0, got 0.0"),
        ({"dt": -0.01}, ValueError, r"dt: expected > 0, got -0.01"),
        ({"reference": "square"}, ValueError, r"reference: expected a name in .* got 'square'"),
        ({"A": np.eye(2)}, ValueError, r"A: expected shape \(3, 3\), got \(2, 2\)"),
        ({"true_B": np.ones((3, 5))}, ValueError, r"B: expected shape \(3, 6\), got \(3, 5\)"),
        ({"v_max": 0.5}, ValueError, r"v_max: expected > v_min"),
        ({"x0": [100.0, 0, 0]}, ValueError, r"x0: expected \|x0\| <= x_max"),
        ({"wind": 3}, TypeError, r"__init__\(\) got an unexpected keyword argument 'wind'; expected some of \['A', 'B'"),
    ],
)
def test_invalid_scenarios_raise_at_construction(kwargs: dict, exc: type, match: str) -> None:
    with pytest.raises(exc, match=match):
        gym.make("sj_gym/SyntheticJet-v0", **kwargs)


def test_bad_reset_options() -> None:
    env = SyntheticJetEnv()
    with pytest.raises(ValueError, match=r"options\['x0'\]: expected shape \(3,\)"):
        env.reset(options={"x0": [1.0, 2.0]})
    with pytest.raises(TypeError, match=r"unknown key\(s\) \['x1'\]"):
        env.reset(options={"x1": [1.0, 2.0, 3.0]})


def test_info_arrays_are_copies() -> None:
    env = SyntheticJetEnv()
    obs, _ = env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(6, np.float32))
    state = env._w.copy()
    for key in ("e", "u", "v"):
        info[key][:] = 1e9
    np.testing.assert_array_equal(env._w, state)


def test_record_video_works(tmp_path) -> None:
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(
        gym.make("sj_gym/SyntheticJet-v0", render_mode="rgb_array", max_episode_steps=12),
        str(tmp_path / "videos"),
        episode_trigger=lambda e: True,
        disable_logger=True,
    )
    env.reset(seed=0)
    for _ in range(12):
        *_, term, trunc, _ = env.step(np.zeros(6, np.float32))
        if term or trunc:
            break
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000
