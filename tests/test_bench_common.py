"""benchmarks/_common.py: a run narrowed by its options never lands where update_readme.py reads results."""

from __future__ import annotations

import argparse
import importlib
import json
from pathlib import Path
from types import ModuleType

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture
def common(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> ModuleType:
    monkeypatch.syspath_prepend(str(BENCH))
    module = importlib.import_module("_common")
    monkeypatch.setattr(module, "RESULTS", tmp_path / "results")
    monkeypatch.setattr(module, "_NARROWED", [])
    return module


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser()
    p.add_argument("--sizes", default="1,64,1024,16384")
    p.add_argument("--seconds", type=float, default=1.5)
    return p


def test_a_run_with_the_defaults_writes_the_result_update_readme_reads(common: ModuleType, tmp_path: Path) -> None:
    common.parse_args(_parser(), [])
    path = common.save("vector", {"rows": 1})
    assert path == tmp_path / "results" / "vector.json"
    assert json.loads(path.read_text())["rows"] == 1


def test_a_narrowed_run_goes_to_partial_and_leaves_the_full_result(
    common: ModuleType, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    common.parse_args(_parser(), [])
    full = common.save("vector", {"rows": 4})
    common.parse_args(_parser(), ["--sizes", "1024", "--seconds", "1.5"])  # a default given explicitly narrows nothing
    path = common.save("vector", {"rows": 1})
    assert path == tmp_path / "results" / "partial" / "vector.json"
    assert json.loads(full.read_text())["rows"] == 4
    assert "--sizes not the defaults" in capsys.readouterr().out


def test_every_benchmark_whose_result_update_readme_reads_parses_through_the_guard() -> None:
    # bench_time_to_quality merges per contender (its --train is how a row is timed); bench_kernel_ab is not read
    merged_or_unread = {"bench_time_to_quality.py", "bench_kernel_ab.py"}
    for path in sorted(BENCH.glob("bench_*.py")):
        text = path.read_text()
        if "_common.save(" in text and "add_argument" in text and path.name not in merged_or_unread:
            assert "_common.parse_args(p)" in text and "p.parse_args()" not in text, path.name
