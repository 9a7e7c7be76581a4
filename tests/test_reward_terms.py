"""A training option as one registration (agents.learning.terms): a toy reward term, registered here and nowhere else,
is read, validated, documented, applied by the native pipeline and the single-env path alike, refused by the learner
that does not implement it, and trains end to end."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from agents.learning.schema import HyperparameterError, Key, Number

TOY = "toy_abs_error"


class AbsErrorCost:
    """The toy's cost: ``value * dt * ||e||_1`` per base step (0 on rows not stepped)."""

    def __init__(self, value: float, dt: float, n: int) -> None:
        self.c = value * dt

    def restart(self, mask: np.ndarray) -> None:
        pass

    def __call__(self, info: dict, active: np.ndarray | None) -> np.ndarray:
        cost = self.c * np.abs(np.asarray(info["e"], dtype=np.float64)).sum(axis=-1)
        return cost if active is None else np.where(active, cost, 0.0)


@pytest.fixture
def toy() -> Iterator[None]:
    from agents.learning.terms import register_term, unregister_term

    register_term(Key(TOY, Number(0), "a toy: minus this * dt * ||e||_1 per base step", 0.0), AbsErrorCost)
    try:
        yield
    finally:
        unregister_term(TOY)


def test_the_toy_key_is_read_validated_documented_and_recorded(toy: None) -> None:
    from agents.cli.commands import train_helps
    from agents.learning.hyperparams import TrainingSpec, key_table, override_hyperparams

    spec = TrainingSpec.from_mapping({TOY: 2, "n_envs": 2}, "f")
    assert spec.terms == {TOY: 2} and spec.to_json()[TOY] == 2
    assert override_hyperparams(spec, {"n_envs": 3}, "g").terms == {TOY: 2}  # a whole entry round-trips
    with pytest.raises(HyperparameterError, match=rf"^f: {TOY} expected a finite number >= 0, got -1$"):
        TrainingSpec.from_mapping({TOY: -1}, "f")
    assert f"| `{TOY}` | a finite number >= 0 | `0.0` | every SB3 `--algo` (a reward term) | a toy:" in key_table()
    assert TOY in train_helps()["hp_overrides"]


def test_a_name_already_taken_is_refused_and_an_unregistered_term_is_unknown() -> None:
    from agents.learning.hyperparams import TrainingSpec
    from agents.learning.terms import register_term, unregister_term

    register_term(Key("n_envs", Number(0), "", 0.0), AbsErrorCost)
    try:
        with pytest.raises(HyperparameterError, match=r"reward terms \['n_envs'\]: already hyperparameters"):
            TrainingSpec.from_mapping({"n_envs": 2}, "f")
    finally:
        unregister_term("n_envs")
    with pytest.raises(HyperparameterError, match=rf"unknown key\(s\) \['{TOY}'\]"):
        TrainingSpec.from_mapping({TOY: 1.0}, "f")


def test_the_pipeline_subtracts_the_cost_after_the_control_cost_and_before_the_scale(toy: None) -> None:
    from agents.learning.hyperparams import TrainingSpec
    from agents.learning.pipeline import TrainingReward

    plain = {"reward_scale": 3.0, "termination_penalty": 5.0, "effort_penalty": 0.1}
    with_toy = TrainingSpec.from_mapping({**plain, TOY: 2.0}, "f")
    dt, rng = 0.01, np.random.default_rng(0)
    info = {"e": rng.normal(size=(4, 3)), "u": rng.normal(size=(4, 6))}
    reward, term, active = rng.normal(size=4), np.array([False, True, False, False]), np.array([True, True, True, False])
    got = TrainingReward(with_toy, dt, 4)(reward, info, term, active)
    base = TrainingReward(TrainingSpec.from_mapping(plain, "f"), dt, 4)(reward, info, term, active) / 3.0
    expected = 3.0 * (base - np.where(active, 2.0 * dt * np.abs(info["e"]).sum(axis=1), 0.0))
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    assert np.all(got[:3] < 3.0 * base[:3]) and got[3] == 3.0 * base[3]  # it costs, on the rows that stepped only


def test_the_native_pipeline_and_the_single_env_path_give_the_same_rewards(toy: None) -> None:
    from tests.test_vector import test_native_adapter_equals_dummy_vec_env_stack

    test_native_adapter_equals_dummy_vec_env_stack("sj_gym/SyntheticJetRandomized-v0", {TOY: 0.5, "train_lagged_envs": 1})


def test_jax_ppo_refuses_the_toy_by_name(toy: None) -> None:
    pytest.importorskip("jax")
    from agents.learning import jax_ppo
    from agents.learning.hyperparams import TrainingSpec

    spec = TrainingSpec.from_mapping({"normalize": {"norm_obs": False, "norm_reward": True}, TOY: 1.0}, "f")
    with pytest.raises(HyperparameterError, match=rf"f: {TOY} does not apply to --algo jax-ppo \(a reward term"):
        jax_ppo.hyper_of(spec, "f")


def test_a_run_trains_with_the_toy_end_to_end(toy: None, tmp_path: Path) -> None:
    """train.py's entry point (in this process) on a tiny budget: the run completes, records the toy, and flies."""
    import sj_gym
    from agents.cli.commands import run_cli, train_main
    from agents.controllers import make_controller

    hp = tmp_path / "toy.yml"
    hp.write_text(
        "sj_gym/SyntheticJet-v0:\n  n_timesteps: 256\n  n_envs: 2\n  action_repeat: 5\n  train_episode_seconds: 2.0\n"
        f"  n_steps: 64\n  batch_size: 64\n  n_epochs: 1\n  eval_freq: 128\n  {TOY}: 1.0\n"
        "  policy_kwargs: {net_arch: [8], log_std_init: -2.0}\n"
    )
    run = tmp_path / "run"
    args = ["--hyperparams", str(hp), "--run-dir", str(run), "--env-kwargs", '{"duration": 2.0}', "--compare", "false"]
    assert run_cli(train_main, args) == 0
    assert (run / "COMPLETE").is_file()
    assert json.loads((run / "config.json").read_text())["hyperparams_resolved"][TOY] == 1.0
    env = sj_gym.make("sj_gym/SyntheticJet-v0", duration=2.0)
    ctrl = make_controller(f"policy:{run}", env)
    obs, _ = env.reset(seed=0)
    assert np.all(np.abs(ctrl.act(obs)) <= 1)
