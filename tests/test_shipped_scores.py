"""The shipped scores (agents.benchmark.shipped_scores) recomputed from the code: they cannot drift from it."""

from __future__ import annotations

import warnings
from typing import Any

import pytest

from agents.benchmark import cross_cpu, shipped_scores
from sj_gym.suites import SUITES


def _close(a: Any, b: Any, path: str, rel_tol: float) -> None:
    if isinstance(b, dict):
        assert set(a) == set(b), path
        for k in b:
            _close(a[k], b[k], f"{path}.{k}", rel_tol)
    elif isinstance(b, float) and not isinstance(a, bool):
        assert cross_cpu.close(a, b, rel_tol), f"{path}: shipped {a!r}, computed {b!r} (relative tolerance {rel_tol:g})"
    else:
        assert a == b, f"{path}: shipped {a!r}, computed {b!r}"


@pytest.mark.parametrize("name", list(SUITES))
def test_the_shipped_scores_equal_a_fresh_computation(name: str) -> None:
    """Bit for bit where libm is the pinning machine's (sj_gym.numeric_env), else to the measured cross-CPU spread."""
    shipped, fresh = shipped_scores.load(name), shipped_scores.compute(name)
    rel_tol = cross_cpu.tolerance("references", shipped_scores.pinned_environment()["libm_fingerprint"], name)
    assert len(shipped) == len(fresh) == len({r["episode"] for r in fresh})
    if rel_tol is None:  # parted on this libm: the suite's statistics, not its episodes one by one
        warnings.warn(
            f"{name}: this CPU's libm parts this suite's episodes (measured spread x {cross_cpu.MARGIN:g} >= "
            f"{cross_cpu.LIMIT}); its records are not checked one by one, only its ISE, effort and jet-rate IQMs "
            "against a quarter of their CI's width",
            stacklevel=1,
        )
        for metric, (a, b, allowed) in cross_cpu.stable_statistics(shipped, fresh).items():
            assert abs(a - b) <= allowed, f"{name} {metric}: IQM shipped {a!r}, computed {b!r} (allowed {allowed:g})"
        return
    for i, (a, b) in enumerate(zip(shipped, fresh, strict=True)):
        _close(a, b, f"{name}[{i}]", rel_tol)


def test_every_suite_has_pinned_scores_and_a_changed_file_is_refused(tmp_path, monkeypatch) -> None:  # noqa: ANN001
    assert set(shipped_scores.PINNED) == set(SUITES) and all(len(v) == 64 for v in shipped_scores.PINNED.values())
    fake = tmp_path / "paper-v1.adaptive-inverse.json"
    fake.write_bytes(shipped_scores.scores_path("paper").read_bytes().replace(b'"terminated": false', b'"terminated": true'))
    monkeypatch.setattr(shipped_scores, "scores_path", lambda name: fake)
    with pytest.raises(shipped_scores.ShippedScoresError, match=f"SHA-256 .* expected {shipped_scores.PINNED['paper'][:8]}"):
        shipped_scores.load("paper")
