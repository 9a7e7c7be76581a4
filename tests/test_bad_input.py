"""Each defect class of the bad-input pass, with the input that showed it (tests/test_fuzz.py generalizes them)."""

from __future__ import annotations

import json
import re
import tracemalloc
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import sj_gym
import sj_gym.vector
from agents.errors import InputError
from sj_gym import kernel as kernel_module
from tests.test_scripts import ROOT, TINY, in_process, run


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"dt": 1e3}, "dt: expected"),  # once: NaN observations
        ({"dt": 80.0}, "dt: the exact step map over dt = 80.0 s overflows"),  # once: NaN (the unstable mode grows e^(0.45 * 80))
        (
            {"reference": {"kind": "sines", "amplitudes": [1e300], "omegas": [1.0]}},
            r"reference.amplitude: expected \|values\| <= 1e\+06",
        ),
        (
            {"reference": {"kind": "sines", "amplitudes": [1.0], "omegas": [1e300]}},
            r"reference.omega: expected \|values\| <= 1e\+06",
        ),
        ({"k3": [1e300] * 6}, r"k3: expected \|values\| <= 1e\+06"),  # once: OverflowError deep inside
        ({"true_A": [[1e300, 0, 0], [0, 1, 0], [0, 0, 1]]}, r"A: expected \|values\| <= 1e\+06"),
        ({"x_max": 1e30}, r"x_max: expected \|value\| <= 1e\+06"),
        ({"v_min": 1e-300}, r"v_min: expected a value in \[1e-06, 1e\+06\]"),
        ({"dt": 1e-64}, r"dt: expected a sampling period in \[1e-06, 100\] s"),  # once: a 10/dt render buffer
    ],
)
def test_extreme_values_are_refused_at_construction(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        gym.make("sj_gym/SyntheticJetDisturbed-v0", **kwargs)


def test_accepted_extremes_stay_finite() -> None:
    """The largest accepted amplitudes and a long dt still give finite observations and rewards."""
    env = gym.make(
        "sj_gym/SyntheticJetDisturbed-v0",
        k3=[1e6] * 6,
        dt=5.0,
        x_max=1e6,
        reference={"kind": "sines", "amplitudes": [1e6], "omegas": [1e6]},
    )
    obs, _ = env.reset(seed=0)
    for _ in range(20):
        obs, r, term, trunc, _ = env.step(np.ones(6, np.float32))
        assert np.all(np.isfinite(obs)) and np.isfinite(r)
        if term:
            break


def test_late_start_times_need_no_memory_and_match_the_single_env(monkeypatch: pytest.MonkeyPatch) -> None:
    """t0 far beyond the episode: once gigabytes of exogenous tables in the batched env; now rows computed per step."""
    tracemalloc.start()
    venv = sj_gym.vector.SyntheticJetVectorEnv(2, scenario="paper_disturbed")
    venv.reset(seed=0, options={"t0": 1e8})
    for _ in range(5):
        venv.step(np.zeros((2, 6), np.float32))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 50e6, peak
    monkeypatch.setattr(kernel_module, "TABLE_STEPS", 8)  # the per-step path from step 8 on
    venv = sj_gym.vector.SyntheticJetVectorEnv(2, scenario="paper_disturbed", max_episode_steps=50)
    single = [sj_gym.env.SyntheticJetEnv("paper_disturbed") for _ in range(2)]
    ov, _ = venv.reset(seed=3, options={"t0": np.array([0.0, 1234.5])})
    for i, e in enumerate(single):
        np.testing.assert_array_equal(ov[i], e.reset(seed=3 + i, options={"t0": [0.0, 1234.5][i]})[0])
    rng = np.random.default_rng(0)
    for _ in range(30):
        a = rng.uniform(-0.2, 0.2, (2, 6)).astype(np.float32)
        ov, rv, *_ = venv.step(a)
        for i, e in enumerate(single):
            o, r, *_ = e.step(a[i])
            np.testing.assert_array_equal(ov[i], o)  # one kernel, row by row: the same bits
            assert rv[i] == r


@pytest.mark.parametrize(
    ("options", "exc", "match"),
    [
        ([1, 2], TypeError, "options: expected None or a mapping, got list"),
        ("t0", TypeError, "options: expected None or a mapping, got str"),
        ({"t0": 1e12}, ValueError, r"options\['t0'\]: expected \|value\| <= 1e\+09"),
        ({"x0": [20.0, 0, 0]}, ValueError, r"options\['x0'\]: expected \|x0\| <= x_max = 10.0"),  # once: terminated at reset
        ({"t1": 3}, TypeError, "unknown key"),
    ],
)
def test_bad_reset_options(options: object, exc: type, match: str) -> None:
    with pytest.raises(exc, match=match):
        gym.make("sj_gym/SyntheticJet-v0").reset(options=options)


def test_batched_reset_takes_per_env_options_and_numpy_seeds() -> None:
    """Once an IndexError ('x0' per sub-env) and 'not iterable' (np.int64 seed)."""
    venv = sj_gym.vector.make_vec("sj_gym/SyntheticJet-v0", num_envs=3)
    x0 = np.array([[0.1, 0, 0], [0.2, 0, 0], [0.3, 0, 0]])
    obs, _ = venv.reset(seed=np.int64(4), options={"x0": x0, "t0": np.array([0.0, 1.0, 2.0])})
    np.testing.assert_allclose(obs[:, :3], x0, atol=1e-7)
    single = gym.make("sj_gym/SyntheticJet-v0")
    np.testing.assert_array_equal(obs[2], single.reset(seed=6, options={"x0": x0[2], "t0": 2.0})[0])
    with pytest.raises(ValueError, match=r"options\['x0'\]: expected one value per sub-env \(3\), got 2"):
        venv.reset(options={"x0": x0[:2]})


def test_unwritable_out_fails_before_any_work(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    res = run("evaluate.py", "--out", str(blocker / "sub"), cwd=tmp_path, check=False)
    assert res.returncode == 2 and "--out: cannot write to" in res.stderr and "Traceback" not in res.stderr
    res = run("train.py", "--run-dir", str(blocker / "run"), "--total-timesteps", "64", cwd=tmp_path, check=False)
    assert res.returncode == 2 and "--run-dir: cannot write to" in res.stderr


def test_ppo_config_without_a_key_is_named(tmp_path: Path) -> None:
    run_dir = tmp_path / "SyntheticJet-v0_9"
    src = ROOT / "policies" / "ppo" / "SyntheticJet-v0_1"
    run_dir.mkdir()
    (run_dir / "SyntheticJet-v0.zip").write_bytes((src / "SyntheticJet-v0.zip").read_bytes())
    cfg = json.loads((src / "config.json").read_text())
    del cfg["hyperparams_resolved"]
    (run_dir / "config.json").write_text(json.dumps(cfg))
    res = run("evaluate.py", "--controllers", f"ppo:{run_dir}", "--out", str(tmp_path / "o"), cwd=tmp_path, check=False)
    assert res.returncode == 2 and "is not a train.py config (KeyError: 'hyperparams_resolved')" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("args", "hp", "message"),
    [
        (["--torch-threads", "-1"], None, "--torch-threads: expected an int >= 0 (0: one per core), got -1"),
        (["--eval-episodes", "-2"], None, "--eval-episodes: expected an int >= 1, got -2"),
        (["--n-envs", "1"], "  n_steps: 1\n  batch_size: 2\n", "n_steps * n_envs = 1"),
        (["--seed", "1.5"], None, "argument --seed: invalid int value: '1.5'"),
    ],
)
def test_train_rejects_what_sb3_would(tmp_path: Path, args: list[str], hp: str | None, message: str) -> None:
    yml = tmp_path / "hp.yml"
    yml.write_text(TINY.replace("sj_gym/SyntheticJetDisturbed-v0: *tiny\n", "") + (hp or ""))
    res = run("train.py", "--hyperparams", str(yml), *args, "--run-dir", str(tmp_path / "r"), cwd=tmp_path, check=False)
    assert res.returncode == 2 and message in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and not (tmp_path / "r" / "config.json").exists()


def test_unreadable_yaml_is_named(tmp_path: Path) -> None:
    bad = tmp_path / "binary.yml"
    bad.write_bytes(b"\xff\xfe\x00garbage")
    res = run("train.py", "--hyperparams", str(bad), "--run-dir", str(tmp_path / "r"), cwd=tmp_path, check=False)
    assert res.returncode == 2 and str(bad) in res.stderr, res.stderr


def test_sweep_without_episodes_writes_nothing(tmp_path: Path) -> None:
    res = run("evaluate.py", "--sweep", "mismatch", "--episodes", "0", "--out", str(tmp_path / "o"), cwd=tmp_path, check=False)
    assert res.returncode == 2 and "--episodes: expected >= 1, got 0" in res.stderr
    assert not (tmp_path / "o").exists()


def test_failed_start_can_simply_be_run_again(tmp_path: Path) -> None:
    """A run directory with a config but no checkpoint (a start that failed) is not 'already a run'."""
    run_dir = tmp_path / "r"
    run_dir.mkdir()
    (run_dir / "config.json").write_text("{}")
    res = run("train.py", "--run-dir", str(run_dir), "--torch-threads", "-1", cwd=tmp_path, check=False)
    assert "already holds a run" not in res.stderr and "--torch-threads" in res.stderr


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--sweep", "all", "--figures", "false"], "--figures: does not apply to --sweep"),
        (["--sweep", "mismatch", "--sweep-scales", "1,2"], "--sweep-scales: does not apply to --sweep mismatch"),
        (["--sweep-scales", "1,2"], r"--sweep-scales: does not apply without --suite or --sweep"),
        (["--jobs", "2"], r"--jobs: does not apply without --suite or --sweep"),
        (["--suite", "paper", "--env-id", "sj_gym/SyntheticJetDisturbed-v0"], "--env-id: does not apply to --suite"),
        (["--sweep", "all", "--env-id", "sj_gym/SyntheticJetDisturbed-v0"], "--env-id: does not apply to --sweep"),
    ],
)
def test_each_evaluate_command_takes_its_own_flags_only(tmp_path: Path, argv: list[str], message: str) -> None:
    """evaluate.py's commands (EvalConfig, SuiteConfig, RobustnessConfig): a flag another command holds, given away
    from its default, is one line naming it, before any work."""
    import evaluate

    res = in_process(evaluate.main, *argv, "--out", str(tmp_path / "o"))
    assert res.returncode == 2 and re.search(message, res.stderr) and not (tmp_path / "o").exists(), res.stderr


def test_a_command_is_its_fields_and_a_script_parses_all_its_commands_flags() -> None:
    from agents.cli.commands import EVALUATE_COMMANDS, TRAIN_COMMANDS, _evaluate_command, _train_command
    from agents.config import (
        EvalConfig,
        RobustnessConfig,
        SuiteConfig,
        SweepConfig,
        TrainConfig,
        arg,
        flags_of,
        parse_command,
    )  # fmt: skip

    cfg = parse_command(TRAIN_COMMANDS, _train_command, ["--seeds", "0-1", "--algo", "sac"], "t")
    assert type(cfg) is SweepConfig and cfg.seeds == "0-1" and cfg.algo == "sac"
    assert type(parse_command(TRAIN_COMMANDS, _train_command, ["--seed", "3"], "t")) is TrainConfig
    picked = {a: type(parse_command(EVALUATE_COMMANDS, _evaluate_command, a, "e")) for a in (("--suite", "paper"), ())}
    assert picked == {("--suite", "paper"): SuiteConfig, (): EvalConfig}
    cfg = parse_command(EVALUATE_COMMANDS, _evaluate_command, ["--sweep", "disturbance", "--seed", "4"], "e")
    assert type(cfg) is RobustnessConfig and cfg.seed == 4 and not hasattr(cfg, "figures")
    with pytest.raises(InputError, match="--sweep-dir: does not apply to a single run"):
        parse_command(TRAIN_COMMANDS, _train_command, ["--sweep-dir", "x"], "t")
    import dataclasses

    other = dataclasses.make_dataclass("Other", [("out", str, arg("elsewhere", "output directory"))])
    with pytest.raises(ValueError, match="flags_of: out expected one default and help"):
        flags_of((EvalConfig, other), "Flags")
