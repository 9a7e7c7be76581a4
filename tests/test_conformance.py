"""Conformance with the ecosystem: Gymnasium's vector conventions (side by side with SyncVectorEnv) and TorchRL."""

from __future__ import annotations

import importlib.util

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import sj_gym

IDS = sorted(sj_gym.ENV_IDS)


def _assert_same_info(native: dict, sync: dict, path: str = "info") -> None:
    assert set(native) == set(sync), f"{path}: keys {sorted(native)} vs SyncVectorEnv's {sorted(sync)}"
    for key, ref in sync.items():
        got = native[key]
        if isinstance(ref, dict):
            _assert_same_info(got, ref, f"{path}[{key!r}]")
        elif ref.dtype == object:  # final_obs: one entry per sub-env, None where it did not end
            assert got.dtype == object and got.shape == ref.shape, f"{path}[{key!r}]"
            for g, r in zip(got, ref, strict=True):
                assert (g is None) == (r is None), f"{path}[{key!r}]"
                if r is not None:
                    np.testing.assert_allclose(g, r, rtol=0, atol=1e-6)
        else:
            assert got.dtype == ref.dtype and got.shape == ref.shape, (
                f"{path}[{key!r}]: {got.dtype}{got.shape} vs {ref.dtype}{ref.shape}"
            )
            np.testing.assert_allclose(got, ref, rtol=0, atol=1e-6 if key != "t" else 1e-12, err_msg=f"{path}[{key!r}]")


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("env_id", IDS)
def test_native_batched_env_matches_sync_vector_env(env_id: str, mode: AutoresetMode) -> None:
    """Same seeds, same actions: identical observations, flags, rewards (round-off) and info layout at every step."""
    N, T = 4, 150
    kw = {"num_envs": N, "max_episode_steps": T, "x_max": 0.6}  # a tight envelope: sub-envs end at different steps
    native = gym.make_vec(env_id, vectorization_mode="vector_entry_point", autoreset_mode=mode, **kw)  # its own kwargs
    sync = gym.make_vec(env_id, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode}, **kw)
    assert native.autoreset_mode == sync.autoreset_mode == mode
    o1, i1 = native.reset(seed=7)
    o2, i2 = sync.reset(seed=7)
    np.testing.assert_allclose(o1, o2, rtol=0, atol=1e-6)
    _assert_same_info(i1, i2)
    rng = np.random.default_rng(0)
    endings = partial = 0
    for _ in range(3 * T):
        a = rng.uniform(-1, 1, (N, 6)).astype(np.float32)  # some leave the envelope
        o1, r1, te1, tr1, i1 = native.step(a)
        o2, r2, te2, tr2, i2 = sync.step(a)
        np.testing.assert_allclose(o1, o2, rtol=0, atol=1e-6)
        np.testing.assert_allclose(r1, r2, rtol=1e-12, atol=1e-15)
        np.testing.assert_array_equal(te1, te2)
        np.testing.assert_array_equal(tr1, tr2)
        _assert_same_info(i1, i2)
        endings += int((te1 | tr1).sum())
        partial += 0 < int((te1 | tr1).sum()) < N
    assert endings > N and partial > 0  # ending steps, some of only part of the batch, were covered


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_info_layout_equals_sync_vector_envs_on_every_step_kind(mode: AutoresetMode) -> None:
    """No reset, a partial reset and an all-reset step (every sub-env truncated together by the time limit): keys,
    masks and values as SyncVectorEnv's, in both autoreset modes."""
    env_id, N, T = "sj_gym/SyntheticJet-v0", 3, 40
    kw = {"num_envs": N, "max_episode_steps": T, "x_max": 0.6}  # a constant push leaves this envelope in about 20 steps
    native = gym.make_vec(env_id, vectorization_mode="vector_entry_point", autoreset_mode=mode, **kw)
    sync = gym.make_vec(env_id, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode}, **kw)
    native.reset(seed=11)
    sync.reset(seed=11)
    kinds: set[str] = set()
    prev = np.zeros(N, dtype=bool)
    for k in range(4 * T):
        a = np.zeros((N, 6), dtype=np.float32)
        if T <= k < 2 * T:  # after the first, synchronous ending: push sub-env 0 out of the envelope alone
            a[0] = np.linspace(-1, 1, 6)
        o1, r1, te1, tr1, i1 = native.step(a)
        o2, r2, te2, tr2, i2 = sync.step(a)
        np.testing.assert_allclose(o1, o2, rtol=0, atol=1e-6)
        np.testing.assert_array_equal(te1 | tr1, te2 | tr2)
        _assert_same_info(i1, i2, f"step {k}")
        reset = prev if mode == AutoresetMode.NEXT_STEP else te2 | tr2
        kinds.add("none" if not reset.any() else "all" if reset.all() else "partial")
        prev = te2 | tr2
    assert kinds == {"none", "partial", "all"}


def test_disabled_autoreset_with_reset_mask() -> None:
    N = 2
    native = gym.make_vec("sj_gym/SyntheticJet-v0", num_envs=N, vectorization_mode="vector_entry_point", max_episode_steps=3,
                          autoreset_mode=AutoresetMode.DISABLED)  # fmt: skip
    sync = gym.make_vec("sj_gym/SyntheticJet-v0", num_envs=N, vectorization_mode="sync", max_episode_steps=3,
                        vector_kwargs={"autoreset_mode": AutoresetMode.DISABLED})  # fmt: skip
    native.reset(seed=0)
    sync.reset(seed=0)
    a = np.zeros((N, 6), np.float32)
    for _ in range(3):
        native.step(a)
        sync.step(a)
    with pytest.raises(RuntimeError, match="reset them first"):
        native.step(a)
    mask = np.array([True, False])
    o1, i1 = native.reset(options={"reset_mask": mask})
    o2, i2 = sync.reset(options={"reset_mask": mask})
    np.testing.assert_allclose(o1, o2, atol=1e-6)
    _assert_same_info(i1, i2)
    with pytest.raises(TypeError, match=r"`options\['reset_mask'\]` must have `dtype=np.bool_`"):
        native.reset(options={"reset_mask": np.array([1, 0])})


def test_unknown_keyword_reads_like_pythons_own() -> None:
    """TorchRL drops ``frameskip`` only when the TypeError reads like Python's; the valid keys are still listed."""
    with pytest.raises(TypeError, match=r"got an unexpected keyword argument 'frameskip'; expected some of \[.*'dt'"):
        gym.make("sj_gym/SyntheticJet-v0", frameskip=1)


# the TorchRL tests run where torchrl is installed (the test extra); the tests above and below run anywhere
needs_torchrl = pytest.mark.skipif(importlib.util.find_spec("torchrl") is None, reason="needs torchrl (the test extra)")


@needs_torchrl
@pytest.mark.parametrize("env_id", IDS)
def test_torchrl_gym_env_single_and_batched(env_id: str) -> None:
    from torchrl.envs import GymEnv, GymWrapper
    from torchrl.envs.utils import check_env_specs

    env = GymEnv(env_id)
    check_env_specs(env)
    td = env.rollout(50)
    assert td["next", "observation"].shape == (50, 16)
    batched = GymEnv(f"sj_gym:{env_id}", num_envs=4)  # AsyncVectorEnv workers import sj_gym through the module prefix
    check_env_specs(batched)
    assert batched.rollout(20)["next", "reward"].shape == (4, 20, 1)
    batched.close()
    native = GymWrapper(
        gym.make_vec(env_id, num_envs=4, vectorization_mode="vector_entry_point", autoreset_mode=AutoresetMode.SAME_STEP)
    )
    check_env_specs(native)
    assert native.rollout(20)["next", "observation"].shape == (4, 20, 16)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_termination_on_the_time_limits_last_step_reports_both_flags(mode: AutoresetMode) -> None:
    """TimeLimit (and so SyncVectorEnv) reports terminated and truncated together when the last allowed step also
    leaves the envelope; the native batched env must too."""
    env_id, kw = "sj_gym/SyntheticJet-v0", {"x_max": 0.6}
    actions = np.tile(np.linspace(-1, 1, 6, dtype=np.float32), (400, 1))  # a constant push that leaves the envelope
    single = gym.make(env_id, **kw)
    single.reset(seed=3)
    k_end = next(k + 1 for k, a in enumerate(actions) if single.step(a)[2])  # the step that terminates
    assert k_end > 5
    vkw = {"num_envs": 2, "max_episode_steps": k_end, **kw}
    native = gym.make_vec(env_id, vectorization_mode="vector_entry_point", autoreset_mode=mode, **vkw)
    sync = gym.make_vec(env_id, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode}, **vkw)
    native.reset(seed=3)
    sync.reset(seed=3)
    for k in range(k_end):
        a = np.stack([actions[k], actions[k]])
        _, _, te1, tr1, _ = native.step(a)
        _, _, te2, tr2, _ = sync.step(a)
        np.testing.assert_array_equal(te1, te2, err_msg=f"terminated at step {k + 1}")
        np.testing.assert_array_equal(tr1, tr2, err_msg=f"truncated at step {k + 1}")
    assert te2.all() and tr2.all()  # the case is real: SyncVectorEnv reports both on the last step
