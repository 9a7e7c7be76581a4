"""The compiled step kernel: the same bits for any batch, serial or spread over the cores; its noise generator."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import sj_gym
import sj_gym.vector
from sj_gym import kernel
from sj_gym.model import GYRO_NOISE_SIGMA, Fault

EVERY_OPTION = {
    "sensor_noise": GYRO_NOISE_SIGMA,
    "actuator_lag": 0.05,
    "faults": [
        Fault("loss", 0, 0.3, value=0.5),
        Fault("stuck", 1, 0.5),
        Fault("drift", 2, 0.2, theta1_rate=0.1),
        Fault("dead", 3, 0.4),
    ],
}


def _splitmix64(seed: int, n: int) -> int:
    """The n-th output of Vigna's splitmix64.c (state += gamma, then mix), in Python integers."""
    mask = (1 << 64) - 1
    z = (seed + (n + 1) * 0x9E3779B97F4A7C15) & mask
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
    return z ^ (z >> 31)


def test_noise_stream_is_splitmix64_and_box_muller() -> None:
    assert _splitmix64(0, 0) == 0xE220A8397B1DCDAF  # the published first output of splitmix64 seeded with 0
    key, k = 123456789, 7
    u = [((_splitmix64(key, 4 * k + j) >> 11) + 0.5) / 2.0**53 for j in range(4)]
    sigma = np.array([0.1, 0.2, 0.3])
    expected = [
        0.1 * math.sqrt(-2 * math.log(u[0])) * math.cos(2 * math.pi * u[1]),
        0.2 * math.sqrt(-2 * math.log(u[0])) * math.sin(2 * math.pi * u[1]),
        0.3 * math.sqrt(-2 * math.log(u[2])) * math.cos(2 * math.pi * u[3]),
    ]
    np.testing.assert_allclose(kernel.gyro_noise(key, k, sigma), expected, rtol=1e-13)


@pytest.mark.parametrize("scenario", ["randomized", "paper_disturbed"])
@pytest.mark.long
@pytest.mark.xdist_group("parallel_kernel")  # both on one worker: the second finds the parallel kernels compiled
def test_parallel_kernel_gives_the_serial_bits(monkeypatch: pytest.MonkeyPatch, scenario: str) -> None:
    """Rows spread over the cores (numba prange) against one thread, every realism option on."""

    def rollout() -> list[np.ndarray]:
        venv = sj_gym.vector.SyntheticJetVectorEnv(6, scenario=scenario, max_episode_steps=40, **EVERY_OPTION)
        out = [venv.reset(seed=4)[0]]
        rng = np.random.default_rng(1)
        for _ in range(60):  # past the episode ends: autoreset included
            obs, r, term, trunc, info = venv.step(rng.uniform(-1.2, 1.2, (6, 6)).astype(np.float32))
            out += [obs, r, term, trunc, *(info[key] for key in sorted(info))]
        return out

    serial = rollout()
    monkeypatch.setattr(kernel, "PARALLEL_MIN_ROWS", 1)
    assert sj_gym.vector.SyntheticJetVectorEnv(2)._sim._kernel is kernel.step_rows_parallel
    for a, b in zip(serial, rollout(), strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_sub_env_gives_the_single_env_bits_with_every_option() -> None:
    """Each row's arithmetic does not depend on the batch: sub-env i is the single env seeded seed + i, exactly."""
    n = 3
    venv = sj_gym.vector.SyntheticJetVectorEnv(n, scenario="randomized", **EVERY_OPTION)
    envs = [gym.make("sj_gym/SyntheticJetRandomized-v0", **EVERY_OPTION).unwrapped for _ in range(n)]
    ov, _ = venv.reset(seed=20)
    for i, e in enumerate(envs):
        np.testing.assert_array_equal(ov[i], e.reset(seed=20 + i)[0])
    rng = np.random.default_rng(2)
    for _ in range(100):
        a = rng.uniform(-1, 1, (n, 6)).astype(np.float32)
        ov, rv, tv, _, iv = venv.step(a)
        for i, e in enumerate(envs):
            o, r, t, _, info = e.step(a[i])
            np.testing.assert_array_equal(ov[i], o)
            assert (rv[i], tv[i]) == (r, t)
            for key in ("e", "u", "v", "deflection"):
                np.testing.assert_array_equal(iv[key][i], info[key])


def test_a_non_finite_action_changes_nothing() -> None:
    venv = sj_gym.vector.SyntheticJetVectorEnv(3, scenario="paper")
    venv.reset(seed=0)
    state = venv._sim.state.copy(), venv._sim.ik.copy()
    a = np.zeros((3, 6), np.float32)
    a[2, 4] = np.nan
    with pytest.raises(ValueError, match=r"action: expected finite values, got non-finite entries in rows \[2\]"):
        venv.step(a)
    np.testing.assert_array_equal(venv._sim.state, state[0])
    np.testing.assert_array_equal(venv._sim.ik, state[1])


def test_the_faults_array_holds_each_schedule_by_name_padded_with_events_that_never_happen() -> None:
    """pack_faults / fault_fields round trip: every field of a schedule read back by name; the padding is gain
    switches at +inf and drifts of rate 0 (factors of exactly 1), so a row with fewer events steps as it would alone."""
    from sj_gym import dynamics
    from sj_gym.model import Truth

    truth = Truth(faults=(Fault("loss", 2, 5.0, value=0.4), Fault("dead", 4, 7.0), Fault("stuck", 1, 3.0, value=0.25),
                          Fault("drift", 0, 1.0, theta1_rate=0.01, theta2_rate=-0.02, until=9.0)))  # fmt: skip
    sched = dynamics.fault_schedule(truth, 100.0)
    G, E = len(sched.gain_times) + 2, len(sched.drift_t0) + 1
    col = kernel.pack_faults(sched, G, E)
    assert col.shape == (kernel.fault_rows(G, E),)
    f = kernel.fault_fields(np.ascontiguousarray(np.stack([col, col], axis=1)), kernel.fault_offsets(G, E), G, E)
    g, e = len(sched.gain_times), len(sched.drift_t0)
    np.testing.assert_array_equal(f[0][:g, 0], sched.gain_times)
    assert np.all(np.isinf(f[0][g:, 0]))
    np.testing.assert_array_equal(f[1][: g + 1, :, 1], sched.gain_set)
    np.testing.assert_array_equal(f[2][: g + 1, :, 1], sched.gain_value)
    np.testing.assert_array_equal(f[3][:e, 0], sched.drift_t0)
    np.testing.assert_array_equal(f[4][:e, 0], sched.drift_t1)
    np.testing.assert_array_equal(f[5][:e, :, 0], sched.drift_rates[:, 0])
    np.testing.assert_array_equal(f[6][:e, :, 0], sched.drift_rates[:, 1])
    assert not f[5][e:].any() and not f[6][e:].any()
    np.testing.assert_array_equal(f[7][:, 0], sched.stuck_time)
    np.testing.assert_array_equal(f[8][:, 0], sched.stuck_value)
    with pytest.raises(ValueError, match="pack_faults: expected at most 0 gain switches and 0 drifts, got"):
        kernel.pack_faults(sched, 0, 0)


@pytest.mark.parametrize("scenario", ["paper", "randomized"])
def test_every_sub_env_of_a_wide_batch_is_the_single_env_through_autoresets(scenario: str) -> None:
    """67 rows (SIMD lanes and scalar remainders, two blocks over the cores where parallel) through several episode
    ends: each row, its restarts included (the compiled restart of the same episode, its noise keys), is the single
    env seeded seed + i and reset the way Gymnasium's NEXT_STEP autoreset resets it, bit for bit."""
    n, steps = 67, 70
    kw = {"max_episode_steps": 25, **EVERY_OPTION}
    venv = sj_gym.vector.SyntheticJetVectorEnv(n, scenario=scenario, **kw)
    env_id = {"paper": "sj_gym/SyntheticJet-v0", "randomized": "sj_gym/SyntheticJetRandomized-v0"}[scenario]
    envs = [gym.make(env_id, **kw) for _ in range(n)]
    ov, _ = venv.reset(seed=40)
    for i, e in enumerate(envs):
        np.testing.assert_array_equal(ov[i], e.reset(seed=40 + i)[0])
    rng = np.random.default_rng(3)
    done, restarts = np.zeros(n, dtype=bool), 0
    for k in range(steps):
        a = rng.uniform(-1.1, 1.1, (n, 6)).astype(np.float32)
        ov, rv, tv, trv, iv = venv.step(a)
        for i, e in enumerate(envs):
            if done[i]:
                o, info = e.reset()
                restarts += 1
                r, t, tr = 0.0, False, False
            else:
                o, r, t, tr, info = e.step(a[i])
            np.testing.assert_array_equal(ov[i], o, err_msg=f"step {k}, row {i}")
            assert (rv[i], tv[i], trv[i]) == (r, t, tr), f"step {k}, row {i}"
            assert iv["t"][i] == info["t"]
            if not done[i]:
                for key in ("e", "u", "v"):
                    np.testing.assert_array_equal(iv[key][i], info[key])
        done = tv | trv
    assert restarts >= 2 * n  # every row through at least two restarts (the time limit: 25 steps)


def test_the_kernels_jets_are_dynamics_effective_gain_and_drift_factors() -> None:
    """The kernel's deflections u_i = eta_i(t) (theta2_i f2_i(t) - theta1_i f1_i(t) / v_i) (Eqs. 2-4 under the fault
    schedule) against :mod:`sj_gym.dynamics`' own look-ups, at every step of an episode with gain losses at two times
    and two overlapping drifts: the jet physics has one definition, which the compiled kernel follows."""
    from sj_gym import dynamics

    faults = [Fault("loss", 0, 0.05, value=0.5), Fault("dead", 3, 0.12), Fault("drift", 2, 0.0, theta1_rate=0.4, until=0.1),
              Fault("drift", 2, 0.08, theta2_rate=-0.3, until=0.28), Fault("drift", 4, 0.03, theta1_rate=0.2, until=0.08)]  # fmt: skip
    env = sj_gym.make("sj_gym/SyntheticJet-v0", faults=faults)
    env.reset(seed=0)
    truth = env.unwrapped.reveal_truth()
    sched = dynamics.fault_schedule(truth, env.unwrapped.scenario.duration)
    action_map = env.unwrapped.prior.action_map
    rng = np.random.default_rng(0)
    for k in range(40):
        a = rng.uniform(-1.2, 1.2, 6).astype(np.float32)
        _, _, _, _, info = env.step(a)
        t = k * env.unwrapped.scenario.dt
        v = action_map.to_voltage(np.clip(a.astype(np.float64), -1.0, 1.0))
        f1, f2 = dynamics.drift_factors(t, sched)
        u = dynamics.effective_gain(t, truth.eta, sched) * (truth.theta2 * f2 - truth.theta1 * f1 / v)
        np.testing.assert_allclose(info["u"], u, rtol=1e-14, atol=0, err_msg=f"step {k}")


def test_float32_and_float64_actions_give_the_same_bits_through_one_compiled_block() -> None:
    """SB3 hands the env float32 actions, a controller float64 ones: the step widens float32 (exactly) before the
    block, so both fly the same bits and the block (most of the compile: about 10 s on a cold cache) is compiled once,
    for float64 actions, in every process that meets both dtypes."""
    rng = np.random.default_rng(3)
    a32 = rng.uniform(-1.2, 1.2, (40, 4, 6)).astype(np.float32)
    runs = []
    for dtype in (np.float32, np.float64):
        env = gym.make("sj_gym/SyntheticJetRandomized-v0", **EVERY_OPTION).unwrapped
        venv = sj_gym.vector.SyntheticJetVectorEnv(4, scenario="paper_disturbed", max_episode_steps=15, **EVERY_OPTION)
        out = [env.reset(seed=5)[0], venv.reset(seed=5)[0]]  # (a fixed scenario: the autoreset's kernel too)
        for a in a32.astype(dtype):
            out += [*env.step(a[0])[:2], *venv.step(a)[:2]]
        runs.append(out)
    for x, y in zip(*runs, strict=True):
        np.testing.assert_array_equal(x, y)
    assert {str(sig[3].dtype) for sig in kernel.step_rows.signatures} >= {"float32", "float64"}  # both met the step
    assert _block_action_dtypes() == {"float64"}


def _block_action_dtypes() -> set[str]:
    """The action dtypes ``_block`` is compiled for (its sixth argument: lo, hi, rows, model, passes, a, ...): in this
    process, and in numba's cache index. A step loaded from the cache never loads its block, so with a warm cache (a
    second run of the tests) the process holds none; the index holds each one compiled for this source."""
    compiled = {str(sig[5].dtype) for sig in kernel._block.signatures}
    cached = {str(key[0][5].dtype) for key in kernel._block._cache._cache_file._load_index()}  # (sig, magic, code)
    return compiled | cached
