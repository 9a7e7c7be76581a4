"""Training at an actuator budget (agents/learning/budget.py): the paired shadow rows, the constraint costs, the dual
ascent, model selection within the budget, and the keys' errors."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from agents.learning.budget import PairedBudget, budgets_of, dual_ascent, dual_ascent_callback, rollout_ratios, step_costs
from agents.learning.hyperparams import HyperparameterError, TrainingSpec, override_hyperparams

ENV = "sj_gym/SyntheticJetRandomized-v0"
# unknown jets, a fault in every episode, gyro noise, random start times: everything the shadow must pair
TRAIN_KW = {"x_max": 10.0, "sensor_noise": 0.03, "randomization": {"fault_probability": 1.0, "fault_window": [0.0, 3.0]}}


def _spec(**kw: object) -> TrainingSpec:
    base = {"train_episode_seconds": 2.0, "train_start_time_max": 40.0, "train_env_kwargs": TRAIN_KW, "normalize": None,
            "action_repeat": 1, "budget": 1.0, "termination_penalty": 0.0}  # fmt: skip
    return dataclasses.replace(TrainingSpec(), **{**base, **kw})


def test_step_costs_in_closed_form() -> None:
    u = np.array([[1.0, -2.0, 0.0, 0.0, 3.0, 0.5], [0.0] * 6])
    prev = np.array([[0.0, -1.0, 0.0, 1.0, 3.0, 0.0], [1.0] * 6])
    got = step_costs(u, prev, np.array([False, True]), 0.01)
    np.testing.assert_allclose(got, [[0.01 * (1 + 4 + 9 + 0.25), 1 + 1 + 1 + 0.5], [0.0, 0.0]], rtol=1e-15)


def test_dual_ascent_is_projected_gradient_ascent() -> None:
    np.testing.assert_allclose(dual_ascent(np.array([0.0, 0.02]), np.array([1.5, 0.5]), 1.0, 0.1), [0.05, 0.0])
    np.testing.assert_allclose(dual_ascent(np.array([2.0, 2.0]), np.array([0.9, 3.0]), 0.8, 0.5), [2.05, 3.1])
    np.testing.assert_array_equal(rollout_ratios(np.array([[3.0, 1.0], [2.0, 0.0]])), [1.5, 1.0])


def _fly(venv, steps: int, policy) -> tuple[list[np.ndarray], np.ndarray | None]:
    """``steps`` agent steps of ``policy(obs, None)`` (told of restarts by ``policy(obs, done)``) on a native batch;
    the rewards and, at a budget, the rollout sums."""
    obs, rewards = venv.reset(), []
    for _ in range(steps):
        obs, r, done, _ = venv.step(policy(obs, None))
        policy(obs, done)
        rewards.append(r)
    return rewards, None if venv.budget is None else venv.budget.take_rollout()


class _Inverse:
    """The adaptive inverse flown as the policy (as the shadow flies it): rows restart when the batch's do."""

    def __init__(self, prior, n: int) -> None:
        from agents.controllers.residual import BatchedBase

        self.base = BatchedBase(prior, n)

    def __call__(self, obs, done):
        if done is None:
            return self.base.act(obs, None)
        if done.any():
            self.base.reset_rows(done)


def _batch(spec: TrainingSpec, n: int = 3):
    from agents.learning.envs import make_native_vec_env

    venv = make_native_vec_env(ENV, {}, spec, n)
    venv.seed(5)
    return venv


def test_a_policy_flying_the_inverse_pays_nothing_and_its_ratios_are_one() -> None:
    """The shadow rows start the policy rows' episodes (randomized jets, faults, gyro noise, start times, restarts):
    a policy that is the adaptive inverse spends exactly the shadow's effort and jet rate, so the costs are 0 and
    the shaped reward is the training reward over 1 + sum lambda."""
    spec = _spec()
    venv, plain = _batch(spec), _batch(dataclasses.replace(spec, budget=0.0))
    venv.budget.lambdas = np.array([0.7, 1.3])
    rewards, sums = _fly(venv, 450, _Inverse(venv.venv.prior, 3))  # 2 s episodes: two restarts per row
    plain_rewards, _ = _fly(plain, 450, _Inverse(plain.venv.prior, 3))
    assert sums[0, 0] > 0 and sums[0, 1] > 0
    np.testing.assert_array_equal(sums[0], sums[1])
    np.testing.assert_array_equal(rollout_ratios(sums), [1.0, 1.0])
    np.testing.assert_allclose(np.array(rewards), np.array(plain_rewards) / 3.0, rtol=2e-7)  # float32 casts only


def test_the_shadow_does_not_depend_on_the_policy() -> None:
    """The inverse's sums are the same whatever the policy does (the shadow flies its own rows, reset with the
    policy's: here no row leaves the envelope, so the restarts are the time limit's)."""
    spec = _spec()
    venv = _batch(spec)
    _, own = _fly(venv, 300, _Inverse(venv.venv.prior, 3))
    rng = np.random.default_rng(1)
    _, random = _fly(_batch(spec), 300, lambda obs, done: rng.uniform(-1, 1, (3, 6)) if done is None else None)
    np.testing.assert_array_equal(own[1], random[1])
    assert random[0, 1] > 3 * random[1, 1]  # random commands every 0.01 s: far more jet motion than the inverse's


def test_mutant_a_shadow_restarted_without_the_start_times_is_no_longer_paired(monkeypatch: pytest.MonkeyPatch) -> None:
    """The pairing test above fails when the shadow rows restart at other times than the policy's rows."""
    monkeypatch.setattr(
        PairedBudget, "reset_rows", lambda self, mask, options: self._restart(mask, self.shadow.reset_rows(mask, None))
    )
    venv = _batch(_spec())
    _, sums = _fly(venv, 450, _Inverse(venv.venv.prior, 3))
    assert not np.array_equal(sums[0], sums[1])


def test_the_callback_takes_one_dual_step_per_rollout_and_a_checkpoint_keeps_the_multipliers(tmp_path: Path) -> None:
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    venv = _batch(_spec(), n=4)
    seen: list[np.ndarray] = []
    part = budgets_of(venv)[0]
    take = part.take_rollout
    part.take_rollout = lambda: seen.append(take().copy()) or seen[-1]  # type: ignore[method-assign]
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(256, callback=dual_ascent_callback(0.8, 0.5, "rollout"))  # two rollouts of 4 x 32
    assert len(seen) == 2
    lam = np.zeros(2)
    for sums in seen:
        lam = np.maximum(0.0, lam + 0.5 * (sums[0] / sums[1] - 0.8))
    np.testing.assert_allclose(model.budget_lambdas, [lam], rtol=1e-12)
    assert lam.max() > 0  # a random policy spends more than the inverse: the multipliers rose
    np.testing.assert_array_equal(part.lambdas, lam)
    model.save(tmp_path / "m.zip")
    assert PPO.load(tmp_path / "m.zip", device="cpu").budget_lambdas == model.budget_lambdas


def test_the_validation_measure_steps_on_the_deployed_policys_ratios_only() -> None:
    """``lagrange_measure: validation``: rollouts leave the multipliers alone; each validation's worst-condition
    ratios take one dual step, shared by every part of a mixed batch."""
    import torch
    from stable_baselines3 import PPO

    from agents.learning.envs import build_vec_env

    torch.set_num_threads(1)
    spec = _spec(train_lagged_envs=1, train_noise_free_envs=1, n_envs=3)
    venv = build_vec_env(ENV, {}, spec, 3, 0, full_episode=False)
    dual = dual_ascent_callback(1.0, 0.5, "validation")
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=48, n_epochs=1, seed=0, device="cpu")
    model.learn(96, callback=dual)
    parts = budgets_of(venv)
    assert len(parts) == 3 and all((p.lambdas == 0).all() for p in parts)
    dual.validation_step((1.4, 0.6))  # (the callback hands it the two ratios, not the episodes out)
    dual.validation_step((1.2, 1.1))
    for p in parts:
        np.testing.assert_allclose(p.lambdas, [0.5 * 0.4 + 0.5 * 0.2, 0.05], rtol=1e-12)
    assert model.budget_lambdas == [p.lambdas.tolist() for p in parts]


def test_validation_flights_equal_each_suite_flown_alone() -> None:
    """The validation conditions flown in shared batches give each suite's metrics exactly as flying it alone."""
    from agents.benchmark.runner import batch_metrics, run_batch, suite_batch
    from agents.controllers import make_controller
    from agents.learning.callbacks import ValidationFlights
    from sj_gym.suites import validation_conditions

    conditions = {k: dataclasses.replace(s, episodes=s.episodes[:2]) for k, s in validation_conditions(2).items()}
    flights = ValidationFlights(conditions)
    assert len(flights.batches) == 3  # clean and both fault conditions together; noise; lag
    flown = flights.fly(lambda venv: make_controller("adaptive-inverse", venv))
    for name in ("jet-damage", "noisy-sensors"):
        venv, seeds, options = suite_batch(conditions[name])
        alone = batch_metrics(conditions[name], run_batch(venv, seeds, options, make_controller("adaptive-inverse", venv)), "a")
        for got, want in zip(flown[name], alone, strict=True):
            assert (got["ise"], got["control_effort"], got["smoothness_u"]) == (
                want["ise"],
                want["control_effort"],
                want["smoothness_u"],
            )


def test_model_selection_keeps_the_lowest_ise_within_the_budget(tmp_path: Path) -> None:
    from agents.learning.callbacks import selected

    curve = tmp_path / "learning_curve.csv"
    curve.write_text(
        "timesteps,ise,wall_s,effort_ratio,jet_ratio\n1,0.1,1,1.3,0.5\n2,0.4,2,0.9,1.0\n3,0.3,3,0.7,1.01\n4,0.5,4,0.2,0.3\n"
    )
    assert selected(curve, 1.0)["timesteps"] == 2  # 0.1 and 0.3 spend more than the budget
    assert selected(curve, 0.0)["timesteps"] == 1  # no budget: the lowest ISE
    curve.write_text("timesteps,ise,wall_s,effort_ratio,jet_ratio\n1,0.1,1,1.3,0.5\n2,0.4,2,1.1,1.2\n")
    assert selected(curve, 1.0)["timesteps"] == 2  # none within: the smallest excess
    # an evaluation with episodes out of the envelope is never within the budget (it spent less by flying less)
    curve.write_text("timesteps,ise,wall_s,effort_ratio,jet_ratio,out\n1,9e3,1,0.2,0.3,4\n2,0.4,2,1.1,1.2,0\n3,0.3,3,1.2,1.3,0\n")
    assert selected(curve, 1.0)["timesteps"] == 2
    curve.write_text("timesteps,ise,wall_s,effort_ratio,jet_ratio,out\n1,9e3,1,0.2,0.3,4\n2,5e3,2,0.3,0.2,1\n")
    assert selected(curve, 1.0)["timesteps"] == 2  # every one out: the lowest ISE


def test_budget_keys_are_checked_where_they_apply() -> None:
    from agents.errors import InputError
    from agents.learning.envs import build_vec_env

    with pytest.raises(HyperparameterError, match="lagrange_lr applies to training at a budget; expected budget > 0, got 0.0"):
        override_hyperparams(TrainingSpec(), {"lagrange_lr": 0.1}, "test")
    with pytest.raises(HyperparameterError, match="lagrange_measure applies to training at a budget"):
        override_hyperparams(TrainingSpec(), {"lagrange_measure": "rollout"}, "test")
    with pytest.raises(
        HyperparameterError, match=r"train_noise_free_envs expected an int in \[0, n_envs - train_lagged_envs = 1\], got 2"
    ):
        override_hyperparams(
            TrainingSpec(),
            {"n_envs": 2, "train_lagged_envs": 1, "train_noise_free_envs": 2, "train_env_kwargs": {"sensor_noise": 0.1}},
            "test",
        )
    with pytest.raises(HyperparameterError, match="train_noise_free_envs applies to training with gyro noise"):
        override_hyperparams(TrainingSpec(), {"n_envs": 2, "train_noise_free_envs": 1}, "test")
    with pytest.raises(HyperparameterError, match="budget expected a finite number >= 0, got -1"):
        override_hyperparams(TrainingSpec(), {"budget": -1}, "test")
    with pytest.raises(InputError, match="--vec-env: training at a budget .* expected 'native', got 'dummy'"):
        build_vec_env(ENV, {}, _spec(), 2, 0, full_episode=False, vec_env="dummy")
