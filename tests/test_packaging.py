"""Packaging: one version everywhere, and the wheel working in a bare venv outside the repository."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import tomllib

import sj_gym

ROOT = Path(__file__).resolve().parents[1]


def test_one_version_in_pyproject_the_package_the_changelog_and_the_citation() -> None:
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert sj_gym.__version__ == version
    released = re.findall(r"^## \[(\d+\.\d+\.\d+)\] - \d{4}-\d{2}-\d{2}$", (ROOT / "CHANGELOG.md").read_text(), re.M)
    assert released and released[0] == version  # the newest entry first
    assert f"version: {version}" in (ROOT / "CITATION.cff").read_text()
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")


@pytest.mark.skipif(os.environ.get("SJ_GYM_SKIP_WHEEL") == "1", reason="SJ_GYM_SKIP_WHEEL=1")
@pytest.mark.long
@pytest.mark.xdist_group("wheel")  # started second (tests/conftest.py: START)
def test_the_wheel_works_in_a_bare_venv_outside_the_repository(tmp_path: Path) -> None:
    """pip wheel . -> a fresh venv with only the core dependencies -> gym.make, the suites, the paper controller and
    scoring on a suite from another directory; a reference policy by a path that is not there fails in one line."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    dist, venv, work = tmp_path / "dist", tmp_path / "venv", tmp_path / "work"
    work.mkdir()

    def sh(*args: str, cwd: Path = work, check: bool = True) -> subprocess.CompletedProcess:
        out = subprocess.run(list(args), cwd=cwd, env=env, capture_output=True, text=True, timeout=900)
        assert not check or out.returncode == 0, f"{args}\n{out.stdout[-2000:]}\n{out.stderr[-3000:]}"
        return out

    sh(sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(ROOT))
    (wheel,) = dist.glob("sj_gym-*.whl")
    # a venv without its own pip, filled by this one's (pip --python), without byte-compiling: 10 s instead of 30 s
    sh(sys.executable, "-m", "venv", "--without-pip", str(venv))
    py, bindir = venv / "bin" / "python", venv / "bin"
    sh(sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-compile", str(wheel))
    code = (
        "import gymnasium as gym, numpy as np, sj_gym\n"
        "from agents import make_controller\n"
        "from agents.benchmark.episodes import run_episode\n"
        "from sj_gym.suites import load_suite\n"
        "env = gym.make('sj_gym:sj_gym/SyntheticJet-v0', duration=5.0)\n"
        "rec = run_episode(env, make_controller('adaptive-inverse', env), seed=0)\n"
        "assert np.isfinite(rec.e).all() and len(load_suite('unknown-jets').episodes) == 50\n"
        "print('ok', sj_gym.__version__, sj_gym.__file__)\n"
    )
    out = sh(str(py), "-c", code)
    assert out.stdout.startswith(f"ok {sj_gym.__version__} ") and str(venv) in out.stdout  # the installed copy, not the repo's
    sh(str(bindir / "sj-gym-evaluate"), "--suite", "paper,unknown-jets", "--controllers", "adaptive-inverse,fixed-inverse",
       "--out", str(work / "board"), "--figures", "false")  # fmt: skip
    assert (work / "board" / "leaderboard.md").read_text().count("fixed-inverse") >= 1
    res = sh(str(bindir / "sj-gym-evaluate"), "--suite", "paper", "--controllers", "policy:policies/ppo/SyntheticJet-v0_1",
             "--out", str(work / "p"), check=False)  # fmt: skip
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "a wheel does not install" in res.stderr
    # sj-gym-train with its default configs (the wheel's copy of configs/): the training stack (torch, SB3) from this
    # environment's site-packages, behind the wheel's own sj_gym and agents (a .pth path comes after site-packages)
    import stable_baselines3

    site = Path(stable_baselines3.__file__).resolve().parents[1]
    (next((venv / "lib").glob("python3*")) / "site-packages" / "training_stack.pth").write_text(f"{site}\n")
    sh(str(bindir / "sj-gym-train"), "--total-timesteps", "4096", "--env-kwargs", '{"duration": 2.0}', "--compare", "false",
       "--run-dir", str(work / "run"))  # fmt: skip
    config = (work / "run" / "config.json").read_text()
    assert "zoo_configs/ppo.yml" in config and str(ROOT) not in config  # the installed defaults, not the repository's
    assert (work / "run" / "model.zip").is_file()


def test_every_dependency_is_pinned_in_the_constraints() -> None:
    """The README's commands install with -c constraints.txt: every direct dependency of every extra has its exact
    version there (so the measured numbers reproduce elsewhere)."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        if line and not line.startswith("#"):
            name, _, version = line.partition("==")
            pins[re.sub(r"[-_.]+", "-", name).lower()] = version
    reqs = [*project["dependencies"], *(r for extra in project["optional-dependencies"].values() for r in extra)]
    for req in reqs:
        name = re.sub(r"[-_.]+", "-", re.split(r"[\[<>=!~ ;]", req, maxsplit=1)[0]).lower()
        assert name in pins, f"{name} ({req}) has no pin in constraints.txt"
    readme = (ROOT / "README.md").read_text()
    assert readme.count("-c constraints.txt") == 2  # both commands use it
