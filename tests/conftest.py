"""Shared test helpers."""

from __future__ import annotations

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


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The tests marked ``long`` first, the rest in file order (a stable sort). xdist hands them out in this order,
    after its groups (the Ray sweeps, the tests of one trained run): started late, a long test would leave the other
    worker idle at the end."""
    items.sort(key=lambda item: item.get_closest_marker("long") is None)
