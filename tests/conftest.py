"""Shared test helpers."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sj_gym.env import SyntheticJetEnv
from sj_gym.model import TABLE2_THETA1, TABLE2_THETA2


@pytest.fixture
def env_pair() -> tuple[SyntheticJetEnv, SyntheticJetEnv]:
    """Two disturbed-scenario envs that differ only in their hidden truth (theta*, k3*, eta)."""
    a = SyntheticJetEnv("paper_disturbed")
    b = SyntheticJetEnv(
        "paper_disturbed",
        theta1=np.array(TABLE2_THETA1) * 1.4,
        theta2=np.array(TABLE2_THETA2) * 0.9,
        k3=np.full(6, 0.05),
        eta=np.full(6, 0.6),
    )
    return a, b


@pytest.fixture(scope="session", autouse=True)
def sb3_logs_in_the_session_tmp(tmp_path_factory: pytest.TempPathFactory) -> None:
    """A test that calls SB3's ``learn`` on a model without a logger of ours (the pipeline always sets one) would
    leave an empty ``SB3-<date>`` folder in the system's temp directory: SB3's default folder is the session's."""
    os.environ.setdefault("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3_logs")))


@pytest.fixture(scope="session")
def committed_episodes() -> Callable[[str | Path], list[dict[str, Any]]]:
    """``read_episodes`` of a committed per-episode file (9 MB of gzip, 144,000 records: about 1 s), parsed once per
    worker: each call returns its own copy of every record, so a test that changes one changes nothing for the next."""
    from agents.benchmark.leaderboard import read_episodes

    parsed: dict[Path, list[dict[str, Any]]] = {}

    def read(path: str | Path) -> list[dict[str, Any]]:
        key = Path(path).resolve()
        if key not in parsed:
            parsed[key] = read_episodes(key)
        return [dict(r) for r in parsed[key]]

    return read


# hypothesis profiles: "ci" (the default, small enough for the suite) and "soak" (pytest --hypothesis-profile soak).
from hypothesis import settings  # noqa: E402

settings.register_profile("ci", max_examples=60, deadline=None, derandomize=True)
settings.register_profile("soak", max_examples=3000, deadline=None)
settings.load_profile("ci")


@pytest.fixture
def float64():
    """JAX in float64 for one test (its x64 flag is process-wide; the JAX twin's tests ask for it, autouse)."""
    jax = pytest.importorskip("jax")
    before = jax.config.jax_enable_x64
    jax.config.update("jax_enable_x64", True)
    yield
    jax.config.update("jax_enable_x64", before)


# The units xdist hands out first, in this order (pyproject.toml: --no-loadscope-reorder keeps it): the Ray sweeps,
# whose first trial compiles the step kernel into the numba cache; the wheel, whose pip install and whose compile in
# its own venv need nothing from that cache; then the trained run's tests, which find the cache warm. (Started
# together, the sweep and the trained run each compiled the kernel.)
START = ("ray", "wheel", "trained_run")


def _start_rank(item: pytest.Item) -> int:
    group = item.get_closest_marker("xdist_group")
    name = (group.args[0] if group.args else group.kwargs.get("name")) if group else None
    if name in START:
        return START.index(name)
    return len(START) + (item.get_closest_marker("long") is None)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The groups of :data:`START`, then the tests marked ``long``, then the rest, each in file order (a stable
    sort). xdist hands them out in this order: started late, a long test would leave the other worker idle at the
    end."""
    items.sort(key=_start_rank)
