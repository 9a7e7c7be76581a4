"""train.py on Ray Tune: a 2-seed sweep interrupted and resumed; a residual sweep on a 2-node cluster with a crash
retried; a search."""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agents.cli.commands import run_cli, train_main
from tests.test_scripts import ROOT, TINY, in_process, run

# the tests that start Ray run where ray[tune] is installed (the test extra); the one for a machine without Ray runs anywhere
needs_ray = pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="needs ray[tune] (the test extra)")
pytestmark = pytest.mark.xdist_group("ray")  # one Ray instance at a time (pyproject.toml: --dist loadgroup)

SHORT = '{"duration": 5.0}'
SEARCH = "  search_space: {learning_rate: {loguniform: [1.0e-4, 1.0e-3]}, n_epochs: {choice: [1, 2]}}\n"


@pytest.fixture(scope="module")
def yml(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("hp") / "tiny.yml"
    p.write_text(
        TINY.replace("sj_gym/SyntheticJetDisturbed-v0: *tiny\n", "") + SEARCH + "sj_gym/SyntheticJetDisturbed-v0: *tiny\n"
    )
    return p


def sweep_args(yml: Path, sweep_dir: Path, *extra: str) -> list[str]:
    return ["--hyperparams", str(yml), "--env-kwargs", SHORT, "--sweep-dir", str(sweep_dir), "--evaluate-suites", "paper", *extra]


def sweep(yml: Path, sweep_dir: Path, *extra: str, env: dict | None = None, check: bool = True) -> subprocess.CompletedProcess:
    args = sweep_args(yml, sweep_dir, *extra)
    if env is None:
        return run("train.py", *args, cwd=sweep_dir.parent, check=check, timeout=400)
    out = subprocess.run([sys.executable, str(ROOT / "train.py"), *args], cwd=sweep_dir.parent, capture_output=True, text=True,
                         timeout=400, env={**os.environ, "PYTHONPATH": str(ROOT), **env})  # fmt: skip
    assert not check or out.returncode == 0, out.stderr[-3000:]
    return out


@needs_ray
def test_a_two_seed_sweep_interrupted_and_resumed_writes_todays_run_dirs_and_a_summary(yml: Path, tmp_path: Path) -> None:
    """A seed list with a comma, into a directory whose name holds a comma, a space and glob characters; SIGINT once
    the first trial is complete, then --resume: the finished trial kept as it was, the other run, the summary and the
    benchmark over both; a trial is exactly today's run; a second start without --resume is refused."""
    d = tmp_path / "sweep, [a] b"
    extra = ["--seeds", "0,2", "--max-concurrent", "1", "--total-timesteps", "3072"]
    args = [sys.executable, str(ROOT / "train.py"), *sweep_args(yml, d, *extra)]
    proc = subprocess.Popen(args, cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(ROOT)}, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # fmt: skip
    try:
        deadline = time.time() + 240
        while time.time() < deadline and not (d / "SyntheticJet-v0__ppo__seed0" / "COMPLETE").exists():
            time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    first = (d / "SyntheticJet-v0__ppo__seed0" / "learning_curve.csv").read_text()
    assert not all((d / f"SyntheticJet-v0__ppo__seed{s}" / "COMPLETE").exists() for s in (0, 2))
    sweep(yml, d, *extra, "--resume")
    for seed in (0, 2):
        rd = d / f"SyntheticJet-v0__ppo__seed{seed}"
        assert (rd / "COMPLETE").exists() and (rd / "best_model.zip").exists() and (rd / "learning_curve.csv").exists()
    assert (d / "SyntheticJet-v0__ppo__seed0" / "learning_curve.csv").read_text() == first  # finished trials are kept
    summary = json.loads((d / "sweep_summary.json").read_text())
    assert [(t["seed"], t["error"]) for t in sorted(summary["trials"], key=lambda t: t["seed"])] == [(0, None), (2, None)]
    assert set(summary["benchmark"]["per_seed_iqm_ise"]["ppo-SyntheticJet-v0"]) == {"0", "2"}
    board = json.loads((d / "benchmark" / "leaderboard.json").read_text())
    assert [c["n_runs"] for c in board["controllers"]] == [1, 2]  # both seeds in the row
    assert (d / "benchmark" / "leaderboard.md").exists()
    # a trial is exactly today's run: the same seed outside Ray gives the same learning curve
    plain = tmp_path / "plain"  # (train.py's entry point in this process: the run is the same)
    assert run_cli(train_main, ["--hyperparams", str(yml), "--env-kwargs", SHORT, "--seed", "2", "--total-timesteps",
                                "3072", "--run-dir", str(plain), "--compare", "false"]) == 0  # fmt: skip
    assert (plain / "learning_curve.csv").read_text().split("\n")[1].split(",")[:2] == (
        d / "SyntheticJet-v0__ppo__seed2" / "learning_curve.csv"
    ).read_text().split("\n")[1].split(",")[:2]
    res = in_process(train_main, *sweep_args(yml, d, *extra))  # a second start without --resume is refused
    assert res.returncode == 2 and "already holds a sweep" in res.stderr


@needs_ray
def test_a_residual_sweep_on_a_two_node_cluster_retries_a_crashed_trial(tmp_path: Path) -> None:
    """One sweep, three behaviours (each once was a sweep of its own): the trials spread over a 2-node cluster; run
    dirs named <env>__residual-ppo__seed<s>, the algo in each config and in the benchmark's row; the first trial's
    injected crash retried to completion, with the --hp-overrides value (the file says n_epochs 1)."""
    from ray.cluster_utils import Cluster

    from tests.test_contenders import RESIDUAL
    from tests.test_contenders import TINY as RANDOMIZED

    hp = tmp_path / "residual.yml"
    hp.write_text(RANDOMIZED.replace("  train_lagged_envs: 1\n", "") + RESIDUAL)
    marker = tmp_path / "crashed"
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    try:
        cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        d, address = tmp_path / "sweep", cluster.address  # (None once the cluster is shut down)
        sweep(hp, d, "--algo", "residual-ppo", "--env-id", "sj_gym/SyntheticJetRandomized-v0", "--seeds", "3,4",
              "--address", address, "--max-concurrent", "2", "--hp-overrides", '{"n_epochs": 2}',
              env={"SJ_GYM_SWEEP_CRASH_ONCE": str(marker)})  # fmt: skip
    finally:
        cluster.shutdown()
    summary = json.loads((d / "sweep_summary.json").read_text())
    assert summary["cores"] == 2 and summary["address"] == address
    assert sorted((t["seed"], t["error"]) for t in summary["trials"]) == [(3, None), (4, None)]
    assert marker.exists()  # a first attempt crashed, and its retry finished
    for seed in (3, 4):
        trial = d / f"SyntheticJetRandomized-v0__residual-ppo__seed{seed}"
        cfg = json.loads((trial / "config.json").read_text())
        assert (trial / "COMPLETE").exists() and cfg["algo"] == "residual-ppo" and cfg["seed"] == seed
        assert cfg["hyperparams_resolved"]["n_epochs"] == 2
    assert "residual-ppo-SyntheticJetRandomized-v0" in summary["benchmark"]["iqm_ise"]


@needs_ray
def test_search_writes_zoo_hyperparameters_train_accepts(yml: Path, tmp_path: Path) -> None:
    from agents.learning.hyperparams import load_hyperparams

    d = tmp_path / "search"
    sweep(yml, d, "--tune", "2", "--evaluate-suites", "none")
    best = d / "best_hyperparams.yml"
    spec = load_hyperparams(best, "sj_gym/SyntheticJet-v0")
    summary = json.loads((d / "sweep_summary.json").read_text())
    assert spec.learner["learning_rate"] == summary["best"]["hp"]["learning_rate"] and len(summary["trials"]) == 2


def test_without_ray_a_sweep_says_what_to_install(tmp_path: Path) -> None:
    code = "import sys; sys.modules['ray'] = None; sys.path.insert(0, sys.argv[1]); import train; from agents.cli.commands import run_cli; sys.exit(run_cli(train.main, ['--seeds', '0-1']))"
    out = subprocess.run([sys.executable, "-c", code, str(ROOT)], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and 'pip install -e ".[sweep]"' in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_the_default_sweep_directory_has_no_comma() -> None:
    from agents.config import SweepConfig
    from agents.learning.tuning import default_sweep_dir

    cfg = SweepConfig(seeds="0,2,7-9", algo="residual-ppo")
    assert str(default_sweep_dir(cfg, ["sj_gym/SyntheticJet-v0"])) == "runs/sweep__SyntheticJet-v0__residual-ppo__seeds0_2_7-9"


@needs_ray
def test_options_that_do_not_apply_to_a_sweep_or_a_run_are_refused(yml: Path, tmp_path: Path) -> None:
    """Through train.py's entry point in this process (refused before any work: the process is not what is tested)."""
    res = in_process(train_main, *sweep_args(yml, tmp_path / "s", "--seeds", "0-1", "--run-dir", str(tmp_path / "r")))
    assert res.returncode == 2 and "--run-dir: does not apply to a sweep" in res.stderr, res.stderr
    assert not (tmp_path / "s").exists()
    res = in_process(train_main, "--run-dir", str(tmp_path / "r"), "--sweep-dir", str(tmp_path / "s"))
    assert res.returncode == 2 and "--sweep-dir: does not apply to a single run" in res.stderr, res.stderr
    assert not (tmp_path / "r").exists()
    res = in_process(train_main, *sweep_args(yml, tmp_path / "s", "--seeds", "0-1", "--hp-overrides", '{"n_stepz": 1}'))
    assert res.returncode == 2 and "+ --hp-overrides: unknown key(s) ['n_stepz']" in res.stderr, res.stderr
    assert not (tmp_path / "s").exists()  # refused before Ray starts or any trial runs


@needs_ray
def test_a_sweep_directory_in_use_is_refused(yml: Path, tmp_path: Path) -> None:
    from agents.learning.rundir import locked

    d = tmp_path / "busy"
    with locked(d, "--sweep-dir"):
        res = sweep(yml, d, "--seeds", "0-1", check=False)
    assert res.returncode == 2 and "is in use by another process" in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and not (d / "tune").exists()
