"""One registry per kind of thing: each test adds a toy entry, with nothing else changed, and runs it end to end."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from agents.benchmark import shipped_scores
from agents.controllers import registry
from agents.controllers.base import Controller
from agents.learning import algorithms
from sj_gym import suites
from sj_gym.model import N_ARRAYS


class HoldAtNominal(Controller):
    """A toy prior controller: the action of the prior's nominal voltages, for every row of a batch."""

    name = "hold-at-nominal"

    def __init__(self, prior) -> None:  # noqa: ANN001
        self.prior = prior
        v = prior.theta1_init / prior.theta2_init
        self.action = np.asarray(prior.action_map.to_action(v), dtype=np.float64)  # the prior's only

    def reset(self, seed: int | None = None) -> None:
        self.steps = 0

    def act(self, obs: np.ndarray) -> np.ndarray:
        self.steps += 1
        return np.broadcast_to(self.action, (*obs.shape[:-1], N_ARRAYS)).copy()

    def diagnostics(self) -> dict:
        return {"steps": self.steps}


def test_a_registered_controller_is_scored_on_a_suite_by_name_alone(tmp_path: Path) -> None:
    from agents.benchmark.scoring import run_benchmark

    registry.register("toy-hold", f"{__name__}:HoldAtNominal", "prior", "the prior's nominal voltages")
    try:
        assert "toy-hold" in registry.controller_names()
        board = run_benchmark("paper", "adaptive-inverse,toy-hold", tmp_path / "out", figures=False)
    finally:
        registry.unregister("toy-hold")
    cells = board["cells"]["toy-hold"]["paper-v1"]
    assert np.isfinite(cells["ise"]["iqm"]) and cells["ise"]["iqm"] > board["cells"]["adaptive-inverse"]["paper-v1"]["ise"]["iqm"]
    with pytest.raises(registry.UnknownControllerError, match="expected one of .* got 'toy-hold'"):
        import sj_gym

        registry.make_controller("toy-hold", sj_gym.make("sj_gym/SyntheticJet-v0"))


def test_the_controller_registry_refuses_a_malformed_entry() -> None:
    with pytest.raises(ValueError, match="kind expected"):
        registry.register("x", "m:C", "truth", "")
    with pytest.raises(ValueError, match="a prefix ending with ':'"):
        registry.register("x", "m:C", "policy", "")
    with pytest.raises(ValueError, match="already registered"):
        registry.register("adaptive-inverse", "m:C", "prior", "")


def test_a_registered_algorithm_is_checked_and_carded_from_its_entry_alone() -> None:
    from agents.learning.export import algorithm as card_text
    from agents.learning.hyperparams import HyperparameterError, TrainingSpec

    algorithms.register(algorithms.Algorithm(
        "toy-ppo", learner="stable_baselines3:PPO", keys={k: v for k, v in algorithms.ON_POLICY_KEYS.items() if k != "clip_range"}, card="a toy PPO",
    ))  # fmt: skip
    try:
        spec = TrainingSpec.from_mapping({"n_envs": 4, "n_steps": 8, "batch_size": 32, "clip_range": 0.2}, "toy")
        with pytest.raises(HyperparameterError, match=r"\['clip_range'\] do not apply to --algo toy-ppo"):
            spec.check_algo("toy-ppo", "toy")
        from stable_baselines3 import PPO

        assert algorithms.algorithm("toy-ppo").learner_class() is PPO
        assert card_text({"algo": "toy-ppo", "hyperparams_resolved": {}}) == "a toy PPO"
    finally:
        algorithms.unregister("toy-ppo")
    with pytest.raises(algorithms.UnknownAlgorithmError, match="--algo: expected one of .* got 'toy-ppo'"):
        algorithms.algorithm("toy-ppo")


def test_an_algorithm_reads_its_own_file_or_the_one_its_entry_names() -> None:
    """rl-zoo3's train_sbx pattern: SBX's SAC trains with SB3 SAC's committed file, and its activations are Flax's."""
    import flax.linen as nn
    import torch

    from agents.learning.hyperparams import TrainingSpec, default_hyperparams

    assert Path(default_hyperparams("sac")).name == Path(default_hyperparams("sbx-sac")).name == "sac.yml"
    assert Path(default_hyperparams("sbx-residual-sac")).name == "residual-sac.yml"
    assert Path(default_hyperparams("residual-ppo")).name == "residual-ppo.yml"
    spec = TrainingSpec.from_mapping({"n_envs": 4, "policy_kwargs": {"activation_fn": "tanh"}}, "toy")
    assert spec.learner_kwargs("sbx-sac")["policy_kwargs"]["activation_fn"] is nn.tanh
    assert spec.learner_kwargs("sac")["policy_kwargs"]["activation_fn"] is torch.nn.Tanh


def test_a_registered_algorithm_trains_end_to_end(tmp_path: Path) -> None:
    """The toy entry reuses SB3's PPO under a new name: train.py takes it with its own hyperparameter file."""
    from agents.config import TrainConfig
    from agents.learning.training import train

    hp = tmp_path / "toy.yml"
    hp.write_text(
        "sj_gym/SyntheticJet-v0:\n  n_timesteps: 256\n  n_envs: 2\n  action_repeat: 5\n  train_episode_seconds: 5.0\n"
        "  n_steps: 64\n  batch_size: 64\n  n_epochs: 1\n  eval_freq: 256\n  policy_kwargs: {net_arch: [8]}\n"
    )
    algorithms.register(
        algorithms.Algorithm("toy-ppo", learner="stable_baselines3:PPO", keys=algorithms.ON_POLICY_KEYS, card="a toy PPO")
    )
    try:
        run = train(TrainConfig(algo="toy-ppo", hyperparams=str(hp), run_dir=str(tmp_path / "run"), env_kwargs='{"duration": 5.0}',
                                progress_bar="false"))  # fmt: skip
    finally:
        algorithms.unregister("toy-ppo")
    assert json.loads((run / "config.json").read_text())["algo"] == "toy-ppo" and (run / "best_model.zip").is_file()


def test_a_registered_suite_is_written_pinned_and_scored_with_one_command(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A toy suite: one register_suite call, then the one command writes its file, its shipped scores and its pins."""
    for name in ("paper", "unknown-jets"):  # the toy's data folder holds copies of the pinned files it is built beside
        (tmp_path / suites.suite_path(name, 1).name).write_bytes(suites.suite_path(name, 1).read_bytes())
    shipped = json.loads(suites.PINS.read_text())
    (tmp_path / "pins.json").write_text(suites.PINS.read_text())
    monkeypatch.setattr(suites, "DATA", tmp_path)
    monkeypatch.setattr(suites, "PINS", tmp_path / "pins.json")
    shipped_pins = json.loads(shipped_scores.PINS.read_text())
    (tmp_path / "shipped_data").mkdir()
    (tmp_path / "shipped_data" / "pins.json").write_text(shipped_scores.PINS.read_text())
    monkeypatch.setattr(shipped_scores, "DATA", tmp_path / "shipped_data")
    monkeypatch.setattr(shipped_scores, "PINS", tmp_path / "shipped_data" / "pins.json")
    monkeypatch.setattr(shipped_scores, "ENVIRONMENT", tmp_path / "shipped_data" / "numeric-env.json")
    build = lambda draws: ("two short paper episodes", [  # noqa: E731
        {"env_id": "sj_gym/SyntheticJet-v0", "seed": suites.TEST_SEED_BASE + 900_000 + i, "overrides": {"duration": 2.0}} for i in range(2)
    ])  # fmt: skip
    suites.register_suite(suites.SuiteSpec("toy-short", 1, "in", build))
    try:
        with pytest.raises(Exception, match="not pinned"):
            suites.load_suite("toy-short")
        shipped_scores.write(["toy-short"])
        pins = json.loads((tmp_path / "pins.json").read_text())
        ref_pins = json.loads((tmp_path / "shipped_data" / "pins.json").read_text())
        assert set(pins["toy-short"]) == {"version", "sha256"}
        assert ref_pins["toy-short"]["suite_sha256"] == pins["toy-short"]["sha256"] and ref_pins["toy-short"]["sha256"]
        assert len(suites.load_suite("toy-short").episodes) == 2 and len(shipped_scores.load("toy-short")) == 2
        assert "toy-short" in suites.suite_names("everything") and {k: v for k, v in pins.items() if k != "toy-short"} == shipped
        assert {k: v for k, v in ref_pins.items() if k != "toy-short"} == shipped_pins
    finally:
        suites.unregister_suite("toy-short")
        shipped_scores.PINNED.pop("toy-short", None)


def test_the_help_texts_list_every_registered_algorithm_controller_and_suite() -> None:
    """The command lines' lists come from the registries: a toy entry appears in them, and leaves with its entry."""
    from agents.cli.commands import evaluate_helps, train_helps
    from agents.config import EvalConfig, parse_config

    algorithms.register(
        algorithms.Algorithm("toy-ppo", learner="stable_baselines3:PPO", keys=algorithms.ON_POLICY_KEYS, card="a toy PPO")
    )
    registry.register("toy-hold", f"{__name__}:HoldAtNominal", "prior", "the prior's nominal voltages")
    try:
        assert "toy-ppo (a toy PPO)" in train_helps()["algo"]
        assert all(f"{name} (" in train_helps()["algo"] for name in algorithms.ALGORITHMS)
        helps = evaluate_helps()
        assert "toy-hold (the prior's nominal voltages)" in helps["controllers"]
        assert all(name in helps["controllers"] for name in registry.CONTROLLERS)
        assert all(name in helps["suite"] for name in suites.SUITE_SPECS) and "'everything'" in helps["suite"]
    finally:
        algorithms.unregister("toy-ppo")
        registry.unregister("toy-hold")
    assert "toy-ppo" not in train_helps()["algo"] and "toy-hold" not in evaluate_helps()["controllers"]
    with pytest.raises(ValueError, match=r"helps expected fields of EvalConfig, got \['nope'\]"):
        parse_config(EvalConfig, [], helps={"nope": "x"})
