"""The native batched env and its SB3 adapter: equivalence with single envs and with the DummyVecEnv stack."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import sj_gym
from sj_gym.vector import SyntheticJetVectorEnv

IDS = sorted(sj_gym.ENV_IDS)


@pytest.mark.parametrize("env_id", IDS)
def test_batched_equals_single_envs_over_full_episodes_with_autoreset(env_id: str) -> None:
    """N single envs (seeds s + i, Gymnasium's next-step autoreset by hand) vs one batched env."""
    N, T = 3, 120
    venv = gym.make_vec(env_id, num_envs=N, vectorization_mode="vector_entry_point", max_episode_steps=T)
    assert isinstance(venv.unwrapped, SyntheticJetVectorEnv)
    envs = [gym.make(env_id, max_episode_steps=T) for _ in range(N)]
    ov, _ = venv.reset(seed=10)
    np.testing.assert_array_equal(ov, np.array([e.reset(seed=10 + i)[0] for i, e in enumerate(envs)]))
    rng = np.random.default_rng(0)
    prev = np.zeros(N, dtype=bool)
    n_trunc = n_term = 0
    for _ in range(3 * T):
        a = rng.uniform(-1, 1, (N, 6)).astype(np.float32) * rng.uniform(0, 1)
        ov, rv, tv, trv, _ = venv.step(a)
        for i, env in enumerate(envs):
            if prev[i]:
                o, _ = env.reset()
                r, te, tr = 0.0, False, False
            else:
                o, r, te, tr, _ = env.step(a[i])
            np.testing.assert_allclose(ov[i], o, rtol=0, atol=1e-12)
            assert abs(rv[i] - r) <= 1e-12 * max(1.0, abs(r))
            assert (tv[i], trv[i]) == (te, tr)
            prev[i] = te or tr
            n_trunc += tr
            n_term += te
    assert n_trunc > 0  # full episodes ended by the time limit were covered


def test_metadata_and_same_step_autoreset() -> None:
    venv = SyntheticJetVectorEnv(2, max_episode_steps=5, autoreset_mode=AutoresetMode.SAME_STEP)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    assert gym.make_vec("sj_gym/SyntheticJet-v0", num_envs=2).metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs0, _ = venv.reset(seed=0)
    for _ in range(5):
        obs, _, _, trunc, info = venv.step(np.zeros((2, 6), np.float32))
    assert trunc.all() and info["_final_obs"].all() and info["_final_info"].all()
    np.testing.assert_allclose(obs, obs0)  # reset in the same step
    assert not np.allclose(np.stack(info["final_obs"]), obs0)


def test_per_env_parameters_in_randomized_batch() -> None:
    venv = SyntheticJetVectorEnv(4, scenario="randomized")
    venv.reset(seed=3)
    thetas = {tuple(venv.reveal_truth(i).theta1) for i in range(4)}
    assert len(thetas) == 4
    single = gym.make("sj_gym/SyntheticJetRandomized-v0").unwrapped
    single.reset(seed=5)
    np.testing.assert_array_equal(single.reveal_truth().theta1, venv.reveal_truth(2).theta1)


def test_batched_bad_input() -> None:
    venv = SyntheticJetVectorEnv(3)
    with pytest.raises(RuntimeError, match="before reset"):
        venv.step(np.zeros((3, 6)))
    venv.reset(seed=0)
    bad = np.zeros((3, 6))
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match=r"action: expected finite values, got non-finite entries in rows \[1\]"):
        venv.step(bad)
    with pytest.raises(ValueError, match=r"action: expected shape \(3, 6\), got \(6,\)"):
        venv.step(np.zeros(6))
    _, _, _, _, info = venv.step(np.full((3, 6), 2.0))
    assert info["action_clipped"].all()
    with pytest.raises(ValueError, match=r"num_envs: expected an int >= 1, got 0"):
        SyntheticJetVectorEnv(0)


def test_make_vec_helper_keeps_duration() -> None:
    from sj_gym.vector import make_vec

    venv = make_vec("sj_gym/SyntheticJet-v0", num_envs=2, dt=0.02)
    assert venv.unwrapped.max_episode_steps == 5000


def _spec(**kw):  # noqa: ANN202
    from agents.learning.hyperparams import TrainingSpec

    base = {
        "train_episode_seconds": 3.0,
        "action_center": "trim",
        "action_scale": 0.5,
        "train_start_time_max": 40.0,
        "termination_penalty": 10.0,
        "reward_scale": 2.0,
        "train_env_kwargs": {"x_max": 2.0},
        "obs_scale": [0.1, 0.002, 0.5, 0.1, 0.002, 0.5, 1, 1, 1, 1, 1, 1, 1, 0.01, 0.001, 0.05],
    }
    return TrainingSpec.from_mapping({**base, **kw}, "test_vector")  # read as a file's entry is (a reward term too)


RESIDUAL_ACTION = {
    "residual_action_bound": 1.0,
    "action_center": None,
    "action_scale": 1.0,
    "action_repeat": 7,
    "train_env_kwargs": {"x_max": 0.8},
}  # large corrections, a tight envelope: rows end mid-repeat, apart
RESIDUAL_UD = {
    "residual_bound": 3.0,
    "action_center": None,
    "action_scale": 1.0,
    "action_repeat": 7,
    "train_env_kwargs": {"x_max": 0.8},
}


@pytest.mark.parametrize(
    ("env_id", "kw"),
    [
        ("sj_gym/SyntheticJet-v0", {}),
        ("sj_gym/SyntheticJetRandomized-v0", {}),
        ("sj_gym/SyntheticJetRandomized-v0", RESIDUAL_ACTION),  # the adaptive inverse in batch, laws row by row
        ("sj_gym/SyntheticJetRandomized-v0", RESIDUAL_UD),
        ("sj_gym/SyntheticJetRandomized-v0", {**RESIDUAL_UD, "residual_ramp": True}),  # the ramp restarts per episode
        ("sj_gym/SyntheticJetRandomized-v0", {**RESIDUAL_UD, "residual_obs_mean": True, "train_lagged_envs": 1}),
        ("sj_gym/SyntheticJetRandomized-v0", {**RESIDUAL_UD, "residual_ramp": True, "residual_obs_mean": True}),
        ("sj_gym/SyntheticJetRandomized-v0", {"train_lagged_envs": 1}),  # a mixed batch: two step maps, stacked
        # three parts: noisy, noise-free, lagged (and noisy)
        (
            "sj_gym/SyntheticJetRandomized-v0",
            {"train_lagged_envs": 1, "train_noise_free_envs": 1, "train_env_kwargs": {"x_max": 2.0, "sensor_noise": 0.03}},
        ),
        ("sj_gym/SyntheticJetDisturbed-v0", {**RESIDUAL_ACTION, "train_lagged_envs": 2}),
        # the control cost (effort and rate terms, large enough to dominate the reward), the rate reset per episode
        ("sj_gym/SyntheticJetRandomized-v0", {"effort_penalty": 0.01, "smoothness_penalty": 0.1, "train_lagged_envs": 1}),
        # the robust error reward (before the penalty, the cost and the scale), on the plain and the residual batch
        ("sj_gym/SyntheticJetRandomized-v0", {"error_scale": 0.1, "effort_penalty": 0.01, "train_lagged_envs": 1}),
        ("sj_gym/SyntheticJetDisturbed-v0", {**RESIDUAL_ACTION, "error_scale": 0.3}),
        (
            "sj_gym/SyntheticJetRandomized-v0",
            {
                **RESIDUAL_UD,
                "effort_penalty": 0.01,
                "smoothness_penalty": 0.1,
                "train_env_kwargs": {"x_max": 0.8, "randomization": {"paper_jets_probability": 0.5}},
            },
        ),
    ],
)
def test_native_adapter_equals_dummy_vec_env_stack(env_id: str, kw: dict) -> None:
    """Same observations, rewards, dones, terminal observations and Monitor statistics as the DummyVecEnv stack of
    the training wrappers (residual wrappers and lagged envs included)."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from agents.learning.envs import build_vec_env, make_training_env
    from sj_gym.model import JET_LAG_TAU

    spec, N = _spec(**kw), 3
    k, c = spec.train_lagged_envs, spec.train_noise_free_envs
    row = lambda i: {"actuator_lag": JET_LAG_TAU} if i >= N - k else {"sensor_noise": 0.0} if i >= N - k - c else {}  # noqa: E731
    dummy = DummyVecEnv([lambda i=i: Monitor(make_training_env(env_id, {}, spec, row=row(i))) for i in range(N)])
    native = build_vec_env(env_id, {}, spec, N, 5, full_episode=False, vec_env="native")
    dummy.seed(5)
    assert type(native).__name__ == ("StackedVecEnv" if k or c else "NativeVecEnv")
    np.testing.assert_array_equal(dummy.reset(), native.reset())
    rng = np.random.default_rng(0)
    episodes = 0
    for _ in range(300):
        a = rng.uniform(-1, 1, (N, 6)).astype(np.float32)
        od, rd, dd, infd = dummy.step(a)
        on, rn, dn, infn = native.step(a)
        np.testing.assert_array_equal(od, on)
        np.testing.assert_array_equal(rn, rd)  # the same float64 sums in the same order, cast to float32
        np.testing.assert_array_equal(dd, dn)
        for i in np.flatnonzero(dd):
            episodes += 1
            np.testing.assert_array_equal(infd[i]["terminal_observation"], infn[i]["terminal_observation"])
            assert infd[i]["TimeLimit.truncated"] == infn[i]["TimeLimit.truncated"]
            assert infd[i]["episode"]["l"] == infn[i]["episode"]["l"]
            assert infd[i]["episode"]["r"] == infn[i]["episode"]["r"]
    assert episodes >= 3


def test_short_ppo_run_on_native_adapter() -> None:
    import torch
    from stable_baselines3 import PPO

    from agents.learning.envs import make_native_vec_env

    torch.set_num_threads(1)
    venv = make_native_vec_env("sj_gym/SyntheticJet-v0", {}, _spec(), 4)
    venv.seed(0)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(512)
    assert model.num_timesteps == 512
    assert len(model.ep_info_buffer) > 0  # Monitor-style statistics reached SB3
