"""The hyperparameter schema (agents.learning.schema, agents.learning.hyperparams): each key declared once, its kind's
coercion and error message, the checks across keys, per-algorithm checks, and the docs' table, all from the
declarations. The command-line path is one smoke run each in tests/test_scripts.py and tests/test_bad_input.py."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from agents.learning import algorithms
from agents.learning.hyperparams import HyperparameterError, TrainingSpec, key_table, learner_keys, own_keys
from agents.learning.schema import Bool, Choice, Divisors, Int, Key, Layers, Nested, Number, NumberOr, merge

# (kind, values it takes -> what the spec holds, values it refuses)
KINDS = [
    (Int(1), {1: 1, 7: 7, 3.0: 3}, [0, -1, 2.5, True, "3", None]),
    (Int(0, 5), {0: 0, 5: 5}, [-1, 6]),
    (Number(0, 1), {0: 0.0, 1: 1.0, 0.5: 0.5}, [-1e-12, 1 + 1e-12, math.nan, math.inf, True, "0.5"]),
    (Number(0, lo_open=True), {5e-324: 5e-324, 3: 3.0}, [0, 0.0, -1.0, math.inf]),
    (Number(0, 2, lo_open=True), {2: 2.0, 1e-9: 1e-9}, [0, 2.0000001]),
    (Number(0, lo_open=True, words="lin", as_float=False), {3: 3, "lin_0.1": "lin_0.1"}, ["lin_0", "lin_", "lin", "auto"]),
    (Number(0, words="auto", as_float=False), {"auto": "auto", "auto_0.5": "auto_0.5", 0: 0}, ["auto_", "auto_-1", "lin_1"]),
    (Bool(), {True: True, False: False}, [1, 0, "yes", None]),
    (Choice(("a", "b")), {"a": "a"}, ["c", None, True]),
    (Divisors(), {None: None}, [[1, 0], [1, -2], "1", [True]]),
    (NumberOr(("trim",)), {None: None, "trim": "trim", 0.5: 0.5}, ["mid", math.nan]),
    (Layers(), {}, [[0], [16, "8"], {"pi": [8]}, {"pi": [8], "vf": [8], "qf": [8]}, 16]),
]


@pytest.mark.parametrize(("kind", "takes", "refuses"), KINDS, ids=lambda v: type(v).__name__ if hasattr(v, "text") else "")
def test_each_kind_takes_its_values_and_names_the_key_the_expectation_and_the_value_otherwise(kind, takes, refuses) -> None:
    for val, held in takes.items():
        out = kind(val, "k", "src")
        assert out == held and type(out) is type(held)
    for val in refuses:
        with pytest.raises(HyperparameterError, match=rf"^src: k expected {__import__('re').escape(kind.text)}, got "):
            kind(val, "k", "src")


def test_layers_and_nested_mappings_take_sb3s_forms_and_name_an_inner_key() -> None:
    assert Layers()([64, 64], "net_arch", "s") == [64, 64]
    assert Layers()({"pi": [], "vf": [8]}, "net_arch", "s") == {"pi": [], "vf": [8]}  # a linear actor
    inner = Nested((Key("eps", Number(0, lo_open=True)),))
    with pytest.raises(HyperparameterError, match=r"^s: opt.eps expected a finite number > 0, got 0$"):
        inner({"eps": 0}, "opt", "s")
    with pytest.raises(HyperparameterError, match=r"^s: opt has unknown key\(s\) \['fused'\]; expected some of \['eps'\]$"):
        inner({"fused": True}, "opt", "s")


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        ({"n_steps": "128"}, "toy: n_steps expected an int >= 1, got '128'"),
        ({"n_stepz": 128}, "toy: unknown key(s) ['n_stepz']; expected some of ["),
        ({"gamma": True}, "toy: gamma expected a finite number in [0, 1], got True"),
        ({"gamma": 1.5}, "toy: gamma expected a finite number in [0, 1], got 1.5"),
        ({"error_scale": -0.1}, "toy: error_scale expected a finite number >= 0, got -0.1"),
        ({"reward_scale": 0}, "toy: reward_scale expected a finite number > 0, got 0"),
        ({"n_envs": 0}, "toy: n_envs expected an int >= 1, got 0"),
        ({"action_scale": 2.5}, "toy: action_scale expected a finite number in (0, 2], got 2.5"),
        ({"obs_scale": [1.0, 0.0]}, "toy: obs_scale expected null or a list of positive numbers, got [1.0, 0.0]"),
        ({"action_center": "mid"}, "toy: action_center expected null, 'trim' or a number, got 'mid'"),
        ({"normalize": 3}, "toy: normalize expected a mapping or false, got 3"),
        ({"residual_target": "u"}, "toy: residual_target expected one of ['action', 'desired_control'], got 'u'"),
        ({"policy_kwargs": {"net_arch": [0]}}, "toy: policy_kwargs.net_arch expected a list of layer widths >= 1"),
        ({"policy_kwargs": {"activation_fn": "gelu"}}, "toy: policy_kwargs.activation_fn expected one of ['tanh', 'relu']"),
        ({"policy_kwargs": {"optimizer_kwargs": {"eps": -1}}}, "toy: policy_kwargs.optimizer_kwargs.eps expected a finite"),
        ({"policy_kwargs": {"depth": 3}}, "toy: policy_kwargs has unknown key(s) ['depth']"),
        ({"learning_rate": "lin_x"}, "toy: learning_rate expected a finite number > 0 or 'lin_<number>', got 'lin_x'"),
        ({"ent_coef": "autox"}, "toy: ent_coef expected a finite number >= 0 or a finite number >= 0, 'auto' or"),
        ({"tau": 0}, "toy: tau expected a finite number in (0, 1], got 0"),
        ({"batch_size": 1}, "expected 2 <= batch_size <= n_steps * n_envs"),
        ({"n_steps": 16, "batch_size": 512, "n_envs": 2}, "batch_size = 512, n_steps * n_envs = 32"),
        ({"buffer_size": 10, "batch_size": 64}, "toy: expected 1 <= batch_size <= buffer_size, got 64"),
        ({"train_lagged_envs": 9, "n_envs": 8}, "train_lagged_envs expected an int in [0, n_envs = 8], got 9"),
        ({"residual_action_bound": 2.5}, "toy: residual_action_bound expected a finite number in [0, 2], got 2.5"),
        ({"residual_bound": 10.5}, "toy: residual_bound expected a finite number in [0, 10], got 10.5"),
        ({"residual_bound": 1.0, "residual_action_bound": 0.2}, "expected one of them > 0, got 1.0 and 0.2"),
        ({"residual_bound": 0.5, "action_center": "trim"}, "a residual policy's action is a correction"),
        ({"residual_action_bound": 0.5, "action_scale": 0.5}, "a residual policy's action is a correction"),
        # the legacy residual_target (committed folders' configs): read into today's keys, or refused naming both
        ({"residual_target": "action", "residual_bound": 2.5}, "toy: residual_action_bound expected a finite number in [0, 2]"),
        ({"residual_target": "action", "residual_bound": 0.2, "residual_action_bound": 0.3}, "got both (0.2, 0.3)"),
        (
            {"residual_target": "desired_control", "residual_action_bound": 0.3},
            "expected residual_bound, got residual_action_bound",
        ),
    ],
)
def test_a_bad_entry_is_refused_naming_the_source_the_key_the_expectation_and_the_value(raw: dict, message: str) -> None:
    """What train.py --hyperparams, --hp-overrides and a search sample are checked by (tests/test_scripts.py runs one
    through the command line)."""
    with pytest.raises(HyperparameterError) as info:
        TrainingSpec.from_mapping(raw, "toy")
    assert message in str(info.value)


def test_every_declared_key_is_one_kind_and_a_good_value_round_trips() -> None:
    own, theirs = own_keys(), learner_keys()
    assert not set(own) & set(theirs)  # sj_gym's keys and the learners' never share a name
    assert set(own) == {f.name for f in dataclasses.fields(TrainingSpec)} - {"learner", "terms"}
    default = TrainingSpec()
    for name, key in own.items():  # each default is a value its own kind takes, unchanged
        assert key.kind(getattr(default, name), name, "d") == getattr(default, name)
    spec = TrainingSpec.from_mapping({"n_steps": 64, "batch_size": 64, "ent_coef": 0.01, "learning_rate": "lin_3e-4"}, "s")
    assert TrainingSpec.from_mapping(spec.to_json(), "again") == spec


def test_a_key_is_checked_against_the_runs_own_algorithm() -> None:
    """``ent_coef: auto`` is SAC's, not PPO's; SAC takes no ``n_steps``, PPO no ``tau``; policy_kwargs per learner."""
    sac = TrainingSpec.from_mapping({"ent_coef": "auto", "buffer_size": 1000, "batch_size": 64}, "f")
    sac.check_algo("sac", "f")
    with pytest.raises(HyperparameterError, match=r"^f \(--algo ppo\): ent_coef expected a finite number >= 0, got 'auto'$"):
        TrainingSpec.from_mapping({"ent_coef": "auto", "n_steps": 64, "batch_size": 64}, "f").check_algo("ppo", "f")
    ppo = TrainingSpec.from_mapping({"n_steps": 64, "batch_size": 64, "policy_kwargs": {"ortho_init": False}}, "f")
    ppo.check_algo("ppo", "f")
    with pytest.raises(HyperparameterError, match=r"f \(--algo sac\): policy_kwargs has unknown key\(s\) \['ortho_init'\]"):
        TrainingSpec.from_mapping({"policy_kwargs": {"ortho_init": False}}, "f").check_algo("sac", "f")
    with pytest.raises(HyperparameterError, match=r"key\(s\) \['n_steps'\] do not apply to --algo sac"):
        TrainingSpec.from_mapping({"n_steps": 64, "batch_size": 64}, "f").check_algo("sac", "f")
    with pytest.raises(
        HyperparameterError, match=r"--algo residual-ppo: expected residual_bound or residual_action_bound > 0 in f"
    ):
        ppo.check_algo("residual-ppo", "f")
    with pytest.raises(HyperparameterError, match=r"--algo recurrent-ppo: expected policy MlpLstmPolicy, got MlpPolicy"):
        ppo.check_algo("recurrent-ppo", "f")
    with pytest.raises(HyperparameterError, match=r"f: n_envs expected an int >= 1, got 0"):  # a replaced value too
        dataclasses.replace(ppo, n_envs=0).check_algo("ppo", "f")


def test_a_toy_algorithms_own_key_is_one_declaration_in_its_entry() -> None:
    """Registering the entry is all: files then accept the key, check it by its kind, refuse it for other learners,
    and the docs' table lists it."""
    knob = Key("toy_knob", Int(2), "a toy learner's knob")
    algorithms.register(algorithms.Algorithm(
        "toy-knob-ppo", learner="stable_baselines3:PPO", keys=merge(algorithms.ON_POLICY_KEYS, (knob,)), card="toy",
    ))  # fmt: skip
    try:
        spec = TrainingSpec.from_mapping({"n_steps": 64, "batch_size": 64, "toy_knob": 3}, "f")
        spec.check_algo("toy-knob-ppo", "f")
        assert spec.learner["toy_knob"] == 3
        with pytest.raises(HyperparameterError, match=r"^f: toy_knob expected an int >= 2, got 1$"):
            TrainingSpec.from_mapping({"toy_knob": 1}, "f")
        with pytest.raises(HyperparameterError, match=r"\['toy_knob'\] do not apply to --algo ppo"):
            spec.check_algo("ppo", "f")
        assert "| `toy_knob` | an int >= 2 | SB3's | `toy-knob-ppo` | a toy learner's knob |" in key_table()
    finally:
        algorithms.unregister("toy-knob-ppo")
    with pytest.raises(HyperparameterError, match=r"unknown key\(s\) \['toy_knob'\]"):
        TrainingSpec.from_mapping({"toy_knob": 3}, "f")


def test_an_entry_that_redeclares_a_key_of_sj_gyms_own_or_misnames_one_is_refused() -> None:
    with pytest.raises(ValueError, match=r"a mapping name -> Key of that name"):
        algorithms.register(algorithms.Algorithm("bad", learner="m:C", keys={"x": Key("y", Int())}, card=""))
    with pytest.raises(ValueError, match=r"'gamma' is declared twice, differently"):
        merge(algorithms.COMMON_KEYS, (Key("gamma", Int()),))
    algorithms.register(algorithms.Algorithm("bad", learner="m:C", keys={"n_envs": Key("n_envs", Int())}, card=""))
    try:
        with pytest.raises(HyperparameterError, match=r"--algo bad: its key 'n_envs' is one of sj_gym's own"):
            TrainingSpec.from_mapping({}, "f")
    finally:
        algorithms.unregister("bad")


def test_the_docs_table_lists_every_declared_key_once_per_kind() -> None:
    table = key_table()
    for name, key in own_keys().items():
        assert f"| `{name}` | {key.kind.text} | `{key.default!r}` | every `--algo` |" in table
    for entry in algorithms.ALGORITHMS.values():
        for name in entry.schema:
            assert f"| `{name}` |" in table
    assert "| `policy_kwargs.lstm_hidden_size` | an int >= 1 | SB3's | `recurrent-ppo` |" in table


def test_a_file_without_the_entry_or_not_yaml_is_named(tmp_path) -> None:
    from agents.learning.hyperparams import load_hyperparams

    f = tmp_path / "hp.yml"
    f.write_text("sj_gym/SyntheticJetDisturbed-v0: {}")
    with pytest.raises(HyperparameterError, match=r"has no entry for 'sj_gym/SyntheticJet-v0' \(has \['sj_gym/Synth"):
        load_hyperparams(f, "sj_gym/SyntheticJet-v0")
    f.write_text("sj_gym/SyntheticJet-v0: [1, 2")
    with pytest.raises(HyperparameterError, match=r"is not valid YAML"):
        load_hyperparams(f, "sj_gym/SyntheticJet-v0")
    f.write_text("sj_gym/SyntheticJet-v0: [1, 2]")
    with pytest.raises(HyperparameterError, match=r"\['sj_gym/SyntheticJet-v0'\] expected a mapping, got list"):
        load_hyperparams(f, "sj_gym/SyntheticJet-v0")
    with pytest.raises(HyperparameterError, match=r"--hyperparams: file not found"):
        load_hyperparams(tmp_path / "none.yml", "sj_gym/SyntheticJet-v0")


@pytest.mark.parametrize(("target", "today"), [("action", "residual_action_bound"), ("desired_control", "residual_bound")])
def test_the_legacy_residual_target_reads_into_todays_keys_and_a_run_started_with_it_resumes(
    tmp_path: Path, target: str, today: str
) -> None:
    """Committed folders' configs say ``residual_target`` (with ``action``, ``residual_bound`` was the command's
    bound): read as today's key, never written; a run started with it resumes with its own hyperparameters."""
    import json

    from agents.errors import InputError
    from agents.learning.training import _check_same_hyperparams

    spec = TrainingSpec.from_mapping({today: 0.2}, "t")
    assert spec.residual and getattr(spec, today) == 0.2 and "residual_target" not in spec.to_json()
    legacy = {k: v for k, v in spec.to_json().items() if k != "residual_action_bound"}
    legacy.update(residual_bound=0.2, residual_target=target)  # the form train.py wrote before
    assert TrainingSpec.from_mapping(legacy, "old") == spec
    (tmp_path / "config.json").write_text(json.dumps({"hyperparams_resolved": legacy}))
    _check_same_hyperparams(tmp_path, spec)  # the same run, compared in today's keys
    with pytest.raises(InputError, match=rf"started with other hyperparameters: {today} 0.2 \(now 0.3\)"):
        _check_same_hyperparams(tmp_path, dataclasses.replace(spec, **{today: 0.3}))
