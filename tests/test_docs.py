"""The docs site builds from the checkout with warnings as errors, with the env cards generated from the docstrings."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.long
def test_the_docs_build_with_warnings_as_errors(tmp_path: Path) -> None:
    pytest.importorskip("sphinx")
    pytest.importorskip("furo")
    pytest.importorskip("myst_parser")
    out = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", str(ROOT / "docs"), str(tmp_path / "html")],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-4000:]
    for page in (
        "index",
        "getting-started",
        "environments",
        "realism",
        "benchmark",
        "contenders",
        "scaling",
        "performance",
        "paper",
        "api",
    ):
        assert (tmp_path / "html" / f"{page}.html").is_file(), page
    cards = (tmp_path / "html" / "environments.html").read_text()
    assert "Version History" in cards and "SyntheticJetVectorEnv" in cards  # generated from the docstrings
    api = (tmp_path / "html" / "api.html").read_text()
    assert "agents.benchmark.scoring.score" in api and "sj_gym.suites.load_suite" in api
