"""Smoke runs of evaluate.py and train.py with tiny budgets, and their bad-input rules: as subprocesses where the
process is what is tested (the main job, signals, locks, exit codes), else through the scripts' entry points."""

from __future__ import annotations

import contextlib
import importlib
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
TINY = """
sj_gym/SyntheticJet-v0: &tiny
  n_timesteps: 1024
  n_envs: 2
  action_repeat: 5
  train_episode_seconds: 5.0
  train_start_time_max: 20.0
  action_center: trim
  action_scale: 0.5
  normalize: {norm_obs: true, norm_reward: true}
  n_steps: 128
  batch_size: 64
  n_epochs: 1
  eval_freq: 512
  policy_kwargs: {net_arch: [16, 16], log_std_init: -2.0}
sj_gym/SyntheticJetDisturbed-v0: *tiny
"""
SHORT = '{"duration": 5.0}'


def run(script: str, *args: str, cwd: Path, check: bool = True, timeout: float = 240) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run(
        [sys.executable, str(ROOT / script), *args], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env
    )
    if check and out.returncode != 0:
        raise AssertionError(f"{script} {args} exited {out.returncode}\n{out.stdout}\n{out.stderr}")
    return out


def in_process(main: object, *args: str) -> subprocess.CompletedProcess:
    """``main(args)`` as its script runs it (``run_cli``), in this process: the exit status and what it printed (the
    scripts' parser raises its errors, so bad flags come back as status 2 too). A subprocess would add 3-4 s of
    imports; :func:`run` is for the runs whose process is what is tested."""
    from agents.cli.commands import run_cli

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = run_cli(main, list(args))
    return subprocess.CompletedProcess(list(args), code, out.getvalue(), err.getvalue())


@pytest.fixture(scope="module")
def tiny_yaml(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("hp") / "tiny.yml"
    p.write_text(TINY)
    return p


# the tests of one trained run share a worker: the module-scoped fixture trains once, not once per xdist worker
TRAINED_RUN_WORKER = pytest.mark.xdist_group("trained_run")


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory, tiny_yaml: Path) -> Path:
    d = tmp_path_factory.mktemp("run")
    run("train.py", "--hyperparams", str(tiny_yaml), "--run-dir", str(d / "r"), "--env-kwargs", SHORT, "--seed", "3", cwd=d)
    return d / "r"


def test_evaluate_writes_metrics_and_figures(tmp_path: Path) -> None:
    out = tmp_path / "ev"
    names = "adaptive-inverse,fixed-inverse,baseline-inverse,perfect-inverse"
    res = run(
        "evaluate.py",
        "--env-id",
        "sj_gym/SyntheticJetDisturbed-v0",
        "--controllers",
        names,
        "--episodes",
        "2",
        "--env-kwargs",
        SHORT,
        "--out",
        str(out),
        cwd=tmp_path,
    )
    records = json.loads((out / "metrics.json").read_text())
    assert len(records) == 8
    keys = {
        "controller",
        "env_id",
        "seed",
        "episode",
        "return",
        "ise",
        "rms_error",
        "rms_error_last_10s",
        "max_abs_error",
        "control_effort",
        "clipped_fraction",
        "assumption7_violations",
        "final_estimates",
    }
    for r in records:
        assert keys <= set(r)
        assert r["return"] == pytest.approx(-r["ise"], rel=1e-9)  # one reward for every controller
        assert r["steps"] == 500
    assert {r["seed"] for r in records} == {0, 1}
    assert set(records[0]["final_estimates"]) == {"theta1", "theta2", "k3"}
    figs = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert len(figs) == 6 and all(p.stat().st_size > 1000 for p in (out / "figures").glob("*.png"))
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["controllers"]) == set(names.split(","))
    assert "adaptive-inverse" in res.stdout and "ISE" in res.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--env-id", "CartPole-v1"], "--env-id: expected one of"),
        (["--controllers", "pid"], "controller: expected one of"),
        (["--env-kwargs", "{not json"], "--env-kwargs: expected a JSON object"),
        (["--env-kwargs", '{"dt": -1}'], "dt: expected > 0, got -1.0"),
        (["--controllers", "ppo:/nonexistent/run"], "no such run directory or model file"),
        (["--episodes", "0"], "--episodes: expected >= 1, got 0"),
    ],
)
def test_evaluate_bad_input_is_one_clear_line(tmp_path: Path, args: list[str], message: str) -> None:
    res = run("evaluate.py", *args, "--out", str(tmp_path / "o"), cwd=tmp_path, check=False)
    assert res.returncode == 2
    assert message in res.stderr and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


@TRAINED_RUN_WORKER
def test_train_writes_a_loadable_complete_run_dir(trained_run: Path) -> None:
    for name in (
        "config.json",
        "model.zip",
        "best_model.zip",
        "vecnormalize.pkl",
        "progress.csv",
        "learning_curve.csv",
        "train_summary.json",
        "COMPLETE",
    ):
        assert (trained_run / name).is_file(), name
    cfg = json.loads((trained_run / "config.json").read_text())
    assert cfg["seed"] == 3 and cfg["hyperparams_resolved"]["n_timesteps"] == 1024
    assert json.loads((trained_run / "train_summary.json").read_text())["num_timesteps"] >= 1024
    records = json.loads((trained_run / "eval" / "metrics.json").read_text())
    assert [r["controller"] for r in records] == [f"policy:{trained_run}", "adaptive-inverse", "fixed-inverse"]


@TRAINED_RUN_WORKER
def test_saved_policy_round_trip_and_action_repeat_schedule(trained_run: Path) -> None:
    """The controller from the run dir acts like the SB3 model through the training wrappers."""
    import sj_gym
    from agents.controllers import make_controller
    from agents.learning.envs import make_training_env
    from agents.learning.hyperparams import TrainingSpec
    from agents.learning.policy import PolicyController

    env = sj_gym.make("sj_gym/SyntheticJet-v0", duration=5.0)
    c1, c2 = make_controller(f"ppo:{trained_run}", env), PolicyController.load(str(trained_run / "best_model.zip"), env)
    cfg = json.loads((trained_run / "config.json").read_text())["hyperparams_resolved"]
    spec = TrainingSpec.from_mapping({k: cfg[k] for k in ("action_repeat", "action_center", "action_scale")}, "test")
    wrapped = make_training_env("sj_gym/SyntheticJet-v0", {"duration": 5.0}, spec, full_episode=True)
    obs, _ = env.reset(seed=0)
    wobs, _ = wrapped.reset(seed=0)
    for c in (c1, c2):
        c.reset()
    for k in range(50):
        a1, a2 = c1.act(obs), c2.act(obs)
        np.testing.assert_array_equal(a1, a2)
        if k % spec.action_repeat == 0:  # a decision step: the wrapped env sees the same observation
            np.testing.assert_array_equal(wobs, obs)
            from agents.learning.policy import row_wise_actions
            from sj_gym.wrappers import affine_action

            z = c1.normalize(wobs)
            raw = row_wise_actions(c1.model, z[None])[0]  # the fixed-order float64 forward: torch's float32 to round-off
            np.testing.assert_allclose(raw, c1.model.predict(z, deterministic=True)[0], rtol=0, atol=2e-5)
            wobs, *_ = wrapped.step(raw)
            np.testing.assert_array_equal(a1, affine_action(np.clip(raw, -1, 1), c1._map.center, c1._map.scale))
        obs, *_ = env.step(a1)


@TRAINED_RUN_WORKER
def test_evaluate_ppo_beside_paper_controller(trained_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "ev"
    run(
        "evaluate.py",
        "--controllers",
        f"adaptive-inverse,fixed-inverse,ppo:{trained_run}",
        "--env-kwargs",
        SHORT,
        "--out",
        str(out),
        cwd=tmp_path,
    )
    records = json.loads((out / "metrics.json").read_text())
    assert [r["controller"] for r in records] == ["adaptive-inverse", "fixed-inverse", f"ppo:{trained_run}"]
    assert all(np.isfinite(r["ise"]) for r in records)


def resume(
    run_dir: Path, hyperparams: Path, total: int, cwd: Path, *extra: str, check: bool = True
) -> subprocess.CompletedProcess:
    from agents.cli.commands import train_main

    res = in_process(train_main, "--hyperparams", str(hyperparams), "--run-dir", str(run_dir), "--resume",
                     "--total-timesteps", str(total), "--compare", "false", *extra)  # fmt: skip
    assert not check or res.returncode == 0, res.stderr
    return res


@TRAINED_RUN_WORKER
def test_resume_continues_the_timestep_count(trained_run: Path, tiny_yaml: Path, tmp_path: Path) -> None:
    import shutil

    d = tmp_path / "r"
    shutil.copytree(trained_run, d)
    resume(d, tiny_yaml, 2048, tmp_path, "--env-kwargs", SHORT)
    assert json.loads((d / "train_summary.json").read_text())["num_timesteps"] == 2048
    steps = [int(line.split(",")[0]) for line in (d / "learning_curve.csv").read_text().splitlines()[1:]]
    assert steps == sorted(steps) and steps[-1] == 2048


def _interrupt(tiny_yaml: Path, run_dir: Path, cwd: Path, sig: int, inherited: object) -> subprocess.CompletedProcess:
    """Start a long train.py run with SIGINT's disposition set to ``inherited``, send ``sig`` once it trains (its
    first validation is on record: under load, a fixed wait after start-up could land before it).

    The child is always killed in the end (a run from a background shell would otherwise inherit SIGINT
    ignored and never stop)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    args = [sys.executable, str(ROOT / "train.py"), "--hyperparams", str(tiny_yaml), "--run-dir", str(run_dir)]
    args += ["--total-timesteps", "10000000", "--compare", "false"]
    proc = subprocess.Popen(
        args, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, inherited),
    )  # fmt: skip
    try:
        deadline = time.time() + 120
        while time.time() < deadline and not (run_dir / "learning_curve.csv").exists():
            time.sleep(0.5)
        time.sleep(2.0)
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=120)
        return subprocess.CompletedProcess(args, proc.returncode, out, err)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.mark.long
@pytest.mark.parametrize(
    ("sig", "inherited", "code"),
    [
        (signal.SIGINT, signal.SIG_DFL, 130),
        (signal.SIGINT, signal.SIG_IGN, 130),  # started from a background shell: SIGINT inherited ignored
        (signal.SIGTERM, signal.SIG_DFL, 143),  # what schedulers and Ray send
    ],
)
def test_signals_save_a_checkpoint_and_resume_continues(
    tiny_yaml: Path, tmp_path: Path, sig: int, inherited: object, code: int
) -> None:
    d = tmp_path / "r"
    res = _interrupt(tiny_yaml, d, tmp_path, sig, inherited)
    assert res.returncode == code, res.stderr
    assert f"interrupted by {signal.Signals(sig).name}" in res.stderr
    ckpts = sorted((d / "checkpoints").glob("model_*_steps.zip"))
    assert ckpts and not (d / "COMPLETE").exists()
    done = max(int(p.stem.split("_")[1]) for p in ckpts)
    assert "validation ISE" in res.stderr  # stderr is not a terminal: one line per evaluation instead of a progress bar
    if sig != signal.SIGINT or inherited != signal.SIG_DFL:
        return
    (d / "checkpoints" / "model_99999999_steps.zip").write_bytes(b"PK\x03\x04 truncated")  # a newer, truncated checkpoint
    res = resume(d, tiny_yaml, done + 512, tmp_path)
    assert "model_99999999_steps.zip is unreadable" in res.stderr and "falling back" in res.stderr
    assert json.loads((d / "train_summary.json").read_text())["num_timesteps"] >= done + 512
    assert (d / "COMPLETE").exists()


@pytest.mark.parametrize(
    ("hp", "message"),
    [  # one bad value and one unreadable file through the command line; every kind of bad entry: tests/test_hyperparams.py
        ("sj_gym/SyntheticJet-v0: {n_steps: '128'}", "n_steps expected an int >= 1, got '128'"),
        ("sj_gym/SyntheticJet-v0: [1, 2", "is not valid YAML"),
    ],
)
def test_train_bad_hyperparameters(tmp_path: Path, hp: str, message: str) -> None:
    f = tmp_path / "hp.yml"
    f.write_text(hp)
    res = run("train.py", "--hyperparams", str(f), "--run-dir", str(tmp_path / "r"), cwd=tmp_path, check=False)
    assert res.returncode == 2 and message in res.stderr and "Traceback" not in res.stderr, res.stderr
    assert not (tmp_path / "r").exists()  # nothing half-made


def test_train_unregistered_env_id(tmp_path: Path) -> None:
    res = run("train.py", "--env-id", "sj_gym/Nope-v0", "--run-dir", str(tmp_path / "r"), cwd=tmp_path, check=False)
    assert res.returncode == 2 and "--env-id: expected one of" in res.stderr and not (tmp_path / "r").exists()


@TRAINED_RUN_WORKER
def test_broken_run_dirs_are_refused(trained_run: Path, tmp_path: Path) -> None:
    import shutil

    no_stats = tmp_path / "no_stats"
    shutil.copytree(trained_run, no_stats)
    (no_stats / "vecnormalize.pkl").unlink()
    (no_stats / "best_vecnormalize.pkl").unlink()  # the best model's own statistics: gone too
    corrupt = tmp_path / "corrupt"
    shutil.copytree(trained_run, corrupt)
    for name in ("best_model.zip", "model.zip"):
        (corrupt / name).write_bytes(b"not a zip")
    from agents.cli.commands import evaluate_main  # evaluate.py's entry point, in this process

    for d, message in ((no_stats, "trained on normalized observations but"), (corrupt, "cannot load model")):
        res = in_process(evaluate_main, "--controllers", f"ppo:{d}", "--env-kwargs", SHORT, "--out", str(tmp_path / "o"))
        assert res.returncode == 2 and message in res.stderr and "Traceback" not in res.stderr, res.stderr


def test_robustness_sweeps_write_tables_and_plots(tmp_path: Path) -> None:
    out = tmp_path / "sw"
    res = run(
        "evaluate.py", "--sweep", "all", "--controllers", "adaptive-inverse,fixed-inverse", "--episodes", "3",
        "--sweep-scales", "0,2", "--env-kwargs", '{"duration": 2.0}', "--out", str(out), cwd=tmp_path,
    )  # fmt: skip
    dist = json.loads((out / "sweep_disturbance.json").read_text())
    assert set(dist) == {"adaptive-inverse", "fixed-inverse"} and set(dist["fixed-inverse"]) == {"0", "2"}
    rows = json.loads((out / "sweep_mismatch.json").read_text())
    assert len(rows) == 6 and all(r["mismatch"] > 0 and np.isfinite(r["ise"]) for r in rows)
    # the same seeded episodes for every controller: identical jet draws
    assert [r["mismatch"] for r in rows[:3]] == [r["mismatch"] for r in rows[3:]]
    assert (out / "sweep_disturbance.png").stat().st_size > 1000 and (out / "sweep_mismatch.png").stat().st_size > 1000
    assert "ISE against disturbance amplitude" in res.stdout


@pytest.mark.long
def test_evaluate_suites_write_a_finite_leaderboard(tmp_path: Path) -> None:
    """evaluate.py --suite (its entry point, in this process; as a process: the wheel's sj-gym-evaluate and the CleanRL
    module's run): every controller on the same suite episodes; leaderboard paired against the adaptive inverse."""
    from agents.cli.commands import evaluate_main, run_cli

    ctrls = "adaptive-inverse,fixed-inverse,perfect-inverse,ppo-paper=ppo:" + str(ROOT / "policies/ppo/SyntheticJet-v0_1")
    out = tmp_path / "bench"
    res = in_process(evaluate_main, "--suite", "paper,paper-disturbed", "--controllers", ctrls, "--out", str(out))
    assert res.returncode == 0, res.stderr
    records = json.loads((out / "metrics.json").read_text())
    assert len(records) == 2 * 4
    assert {(r["suite"], r["seed"]) for r in records} == {("paper-v1", 1000500000), ("paper-disturbed-v1", 1000500000)}
    board_text = (out / "leaderboard.json").read_text()
    assert "NaN" not in board_text and "Infinity" not in board_text
    board = json.loads(board_text)
    cell = board["cells"]["adaptive-inverse"]["paper-v1"]
    assert cell["ise_charged_ratio"]["iqm"] == 1.0 and cell["n_episodes"] == 1
    fixed = [r for r in records if r["controller"] == "fixed-inverse" and r["suite"] == "paper-v1"][0]
    adaptive = [r for r in records if r["controller"] == "adaptive-inverse" and r["suite"] == "paper-v1"][0]
    assert board["cells"]["fixed-inverse"]["paper-v1"]["ise_charged_ratio"]["iqm"] == pytest.approx(
        fixed["ise"] / adaptive["ise"]
    )
    assert "ISE ratio" in (out / "leaderboard.md").read_text() and "ppo-paper (1 seed)" in res.stdout
    # no multi-episode or fault suite here; the learned row recorded a learning curve
    assert {p.name for p in (out / "figures").glob("*.png")} == {"pareto.png", "learning_curves.png"}
    # --batch false: the one-episode-at-a-time path, the same numbers bit for bit (every suite kind against the batched
    # path: tests/test_benchmark.py; here the flag reaches it, on one suite and two of the controllers)
    sequential = tmp_path / "sequential"
    two = "adaptive-inverse,ppo-paper=ppo:" + str(ROOT / "policies/ppo/SyntheticJet-v0_1")
    assert run_cli(evaluate_main, ["--suite", "paper", "--controllers", two, "--out", str(sequential), "--batch", "false"]) == 0
    batched = [r for r in records if r["suite"] == "paper-v1" and r["controller"] in ("adaptive-inverse", "ppo-paper")]
    for a, b in zip(batched, json.loads((sequential / "metrics.json").read_text()), strict=True):
        assert (a["controller"], a["suite"]) == (b["controller"], b["suite"])
        assert {k: v for k, v in a.items() if "wall" not in k} == {k: v for k, v in b.items() if "wall" not in k}


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--suite", "nonsense"], "--suite: expected 'all', 'ood', 'everything' or names from"),
        (["--suite", "paper", "--episodes", "3"], "--episodes: does not apply to --suite"),
        (["--suite", "paper", "--controllers", "adaptive-inverse,x=ppo:/nowhere/*"], "matches no run directory"),
        (["--suite", "paper", "--sweep", "all"], "--suite and --sweep: expected one of them"),
    ],
)
def test_evaluate_suite_bad_input_is_one_clear_line(tmp_path: Path, args: list[str], message: str) -> None:
    res = run("evaluate.py", *args, "--out", str(tmp_path / "o"), cwd=tmp_path, check=False)
    assert res.returncode == 2, res.stderr
    assert message in res.stderr and "Traceback" not in res.stderr
    assert not (tmp_path / "o").exists()  # nothing half-written


def test_train_refuses_seeds_of_the_test_stream(tmp_path: Path) -> None:
    res = run("train.py", "--seed", str(10**8), "--run-dir", str(tmp_path / "r"), cwd=tmp_path, check=False)
    assert res.returncode == 2 and "--seed: expected an int in [0, 100000000)" in res.stderr
    assert not (tmp_path / "r").exists()


def test_two_trainings_in_one_run_dir_one_is_refused(tiny_yaml: Path, tmp_path: Path) -> None:
    """Started together on the same --run-dir, one trains and the other exits 2 in one line; nothing is written twice."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    d = tmp_path / "shared"
    args = [sys.executable, str(ROOT / "train.py"), "--hyperparams", str(tiny_yaml), "--run-dir", str(d)]
    args += ["--env-kwargs", SHORT, "--compare", "false"]
    procs = [
        subprocess.Popen(args, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)
    ]
    try:
        outs = [p.communicate(timeout=240) for p in procs]
    finally:
        for p in procs:
            p.kill()
    codes = sorted(p.returncode for p in procs)
    assert codes == [0, 2], outs
    refused = outs[[p.returncode for p in procs].index(2)][1]
    assert refused.startswith("error: --run-dir: ") and len(refused.strip().splitlines()) == 1, refused
    assert "in use by another process" in refused or "already holds a run" in refused
    steps = [line.split(",")[0] for line in (d / "learning_curve.csv").read_text().splitlines()[1:]]
    assert steps and len(steps) == len(set(steps))  # each evaluation row once


def test_a_run_dir_in_use_is_refused_and_a_dead_holders_lock_is_not(tiny_yaml: Path, tmp_path: Path) -> None:
    from agents.learning.rundir import LOCK_NAME, locked

    d = tmp_path / "r"
    with locked(d):  # this process holds it: train.py (and --resume) must refuse, writing nothing
        for extra in ((), ("--resume",)):
            res = run("train.py", "--hyperparams", str(tiny_yaml), "--run-dir", str(d), *extra, cwd=tmp_path, check=False)
            assert res.returncode == 2 and f"is in use by another process (pid {os.getpid()})" in res.stderr, res.stderr
            assert len(res.stderr.strip().splitlines()) == 1 and not (d / "config.json").exists()
    # a holder killed with SIGKILL leaves the lock file behind, but not the lock
    code = "import sys, time; from agents.learning.rundir import locked\nwith locked(sys.argv[1]):\n    print('held', flush=True); time.sleep(120)"
    holder = subprocess.Popen([sys.executable, "-c", code, str(d)], env={**os.environ, "PYTHONPATH": str(ROOT)},
                              stdout=subprocess.PIPE, text=True)  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(ValueError, match="in use by another process"), locked(d):
            pass
        holder.send_signal(signal.SIGKILL)
        holder.wait(timeout=30)
    finally:
        holder.kill()
    assert (d / LOCK_NAME).exists()
    with locked(d):
        pass


def test_help_describes_what_the_scripts_do(tmp_path: Path) -> None:
    train_help = run("train.py", "--help", cwd=tmp_path).stdout
    flat = " ".join(train_help.split())
    assert "residual-ppo (SB3 PPO correcting the adaptive inverse)" in flat and "sbx-sac (" in flat and "Ray Tune" in flat
    assert "Train SB3 PPO (MlpPolicy)" not in train_help
    eval_help = " ".join(run("evaluate.py", "--help", cwd=tmp_path).stdout.split())
    assert "policy:RUN_DIR_OR_MODEL" in eval_help and "ppo:RUN_DIR_OR_MODEL (legacy alias of policy:" in eval_help
    assert "ood-noise-3" in eval_help.replace(" ", "") and "'everything'" in eval_help  # every suite, the OOD ladders too


@TRAINED_RUN_WORKER
def test_model_selection_flies_the_validation_episodes_never_a_test_episode(trained_run: Path) -> None:
    """best_model.zip is the policy with the lowest mean ISE on the validation episodes (recomputed here), and those
    episodes are disjoint from every frozen suite's (seeds and jets)."""
    from agents.benchmark.runner import batch_metrics, run_batch, suite_batch
    from agents.learning.policy import PolicyController
    from sj_gym.suites import SUITES, TEST_SEED_BASE, VALIDATION_SEED_BASE, load_suite, validation_suite

    suite = validation_suite(overrides=json.loads(SHORT))
    assert all(VALIDATION_SEED_BASE <= e.seed < TEST_SEED_BASE for e in suite.episodes)
    test_jets = {tuple(e.overrides.get("theta1", ())) for n in SUITES for e in load_suite(n).episodes}
    assert not any(tuple(e.overrides["theta1"]) in test_jets for e in suite.episodes)
    venv, seeds, options = suite_batch(suite)
    ctrl = PolicyController.load(str(trained_run / "best_model.zip"), venv)
    recs = run_batch(venv, seeds, options, ctrl)
    ise = np.mean([m["ise_charged"] for m in batch_metrics(suite, recs, ctrl.name)])
    curve = [float(line.split(",")[1]) for line in (trained_run / "learning_curve.csv").read_text().splitlines()[1:]]
    assert len(curve) >= 2 and ise == pytest.approx(min(curve), rel=1e-5)


def test_a_signal_during_a_save_is_raised_when_the_save_is_done() -> None:
    """An interrupt never lands inside a checkpoint's write (torch's zip writer then fails with a half-written file):
    it is held while signals_deferred runs and raised at its end."""
    from agents.learning.signals import Interrupted, checkpoint_on_signals, signals_deferred

    written = []
    with pytest.raises(Interrupted) as info, checkpoint_on_signals():
        with signals_deferred():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.05)  # the handler has run by now: the signal is held
            written.append("checkpoint")
        written.append("never: the held signal is raised first")
    assert written == ["checkpoint"] and info.value.signum == signal.SIGTERM


def test_hp_overrides_reach_the_learner_and_the_saved_config(tiny_yaml: Path, tmp_path: Path) -> None:
    import zipfile

    d = tmp_path / "r"
    from agents.cli.commands import train_main

    res = in_process(train_main, "--hyperparams", str(tiny_yaml), "--run-dir", str(d), "--env-kwargs", SHORT, "--compare",
                     "false", "--hp-overrides", '{"n_timesteps": 512, "n_steps": 64}')  # fmt: skip
    assert res.returncode == 0, res.stderr
    resolved = json.loads((d / "config.json").read_text())["hyperparams_resolved"]
    assert (resolved["n_timesteps"], resolved["n_steps"], resolved["batch_size"]) == (512, 64, 64)
    assert json.loads((d / "train_summary.json").read_text())["num_timesteps"] == 512  # the file says 1024
    with zipfile.ZipFile(d / "model.zip") as z:
        assert json.loads(z.read("data"))["n_steps"] == 64  # the file says 128


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ('{"n_stepz": 1}', "+ --hp-overrides: unknown key(s) ['n_stepz']"),
        ('{"gamma": true}', "+ --hp-overrides: gamma expected a finite number in [0, 1], got True"),
        ("[1]", "--hp-overrides: expected a JSON object, got list"),
        ("{n_steps: 1}", "--hp-overrides: expected a JSON object, got '{n_steps: 1}'"),
    ],
)
def test_train_bad_hp_overrides(tiny_yaml: Path, tmp_path: Path, overrides: str, message: str) -> None:
    res = run("train.py", "--hyperparams", str(tiny_yaml), "--run-dir", str(tmp_path / "r"), "--hp-overrides", overrides,
              cwd=tmp_path, check=False)  # fmt: skip
    assert res.returncode == 2 and message in res.stderr and "Traceback" not in res.stderr, res.stderr
    assert not (tmp_path / "r").exists()


@TRAINED_RUN_WORKER
def test_resume_refuses_other_hyperparameters(trained_run: Path, tiny_yaml: Path, tmp_path: Path) -> None:
    import shutil

    d = tmp_path / "r"
    shutil.copytree(trained_run, d)
    before = (d / "config.json").read_text()
    res = resume(d, tiny_yaml, 2048, tmp_path, "--env-kwargs", SHORT, "--hp-overrides", '{"n_epochs": 2}', check=False)
    assert res.returncode == 2 and "--resume:" in res.stderr and "n_epochs 1 (now 2)" in res.stderr, res.stderr
    assert (d / "config.json").read_text() == before  # the run is left as it was


@TRAINED_RUN_WORKER
def test_the_validation_probe_rows_every_checkpoint_and_the_paper_against_itself_is_one(
    trained_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """benchmarks/probe_validation_tradeoff.py: the paper's controller against itself is 1 / 1 / 1 under every
    condition (the ratio is paired); --checkpoints gives one row per checkpoint, in training order; a run without
    checkpoints is one clear line."""
    from sj_gym.suites import VALIDATION_CONDITIONS

    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))
    probe = importlib.import_module("probe_validation_tradeoff")  # its main in this process (no 3-4 s of imports)

    def stdout(*args: str) -> str:
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            probe.main(list(args))
        return out.getvalue()

    steps = sorted(int(p.name.split("_")[1]) for p in (trained_run / "checkpoints").glob("model_*_steps.zip"))
    assert steps
    out = stdout("--episodes", "1", "paper=adaptive-inverse")
    row = next(line for line in out.splitlines() if line.startswith("paper "))
    assert row.count(" 1/1/1") == len(VALIDATION_CONDITIONS) + 1 and all(c in row for c in VALIDATION_CONDITIONS)
    labels = [line.split()[0] for line in stdout("--episodes", "1", "--checkpoints", str(trained_run)).splitlines()[1:]]
    assert labels == [f"{trained_run.name}@{s}" for s in steps]
    with pytest.raises(SystemExit, match="holds no model_<steps>_steps.zip"):
        probe.main(["--checkpoints", str(tmp_path)])
