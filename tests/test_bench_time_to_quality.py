"""benchmarks/bench_time_to_quality.py --train retrains one contender at a time: the others' records must stay.

The retrained result file is what the seed-by-seed table's process seconds come from, so a retrain of one contender
that dropped the others' records would silently blank their column.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from types import ModuleType

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture
def bench(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> ModuleType:
    monkeypatch.syspath_prepend(str(BENCH))  # the script imports its sibling _common
    spec = importlib.util.spec_from_file_location("bench_time_to_quality", BENCH / "bench_time_to_quality.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "bench_time_to_quality", module)
    spec.loader.exec_module(module)
    monkeypatch.setattr(module._common, "RESULTS", tmp_path / "results")
    monkeypatch.setattr(module, "ROOT", tmp_path)
    return module


def _write(path: Path, rev: str, contenders: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"quality": rev, "contenders": contenders}))


def test_earlier_records_come_from_the_run_else_the_committed_copy(bench: ModuleType, tmp_path: Path) -> None:
    rev = bench.QUALITY
    committed = tmp_path / "docs" / "data" / "bench_time_to_quality_retrained.json"
    _write(committed, rev, {"ppo-paper": {"from": "docs"}})
    assert bench._earlier("time_to_quality_retrained") == {"ppo-paper": {"from": "docs"}}
    _write(tmp_path / "results" / "time_to_quality_retrained.json", rev, {"ppo-paper": {"from": "run"}})
    assert bench._earlier("time_to_quality_retrained") == {"ppo-paper": {"from": "run"}}  # this run's copy wins


def test_earlier_records_against_another_quality_are_dropped(bench: ModuleType, tmp_path: Path) -> None:
    _write(tmp_path / "results" / "time_to_quality_retrained.json", "another bar", {"ppo-paper": {"seeds": []}})
    assert bench._earlier("time_to_quality_retrained") == {}
    assert bench._earlier("no_such_result") == {}


def test_a_retrained_contender_replaces_its_record_and_keeps_the_others(bench: ModuleType, tmp_path: Path) -> None:
    earlier = {"ppo-paper": {"run": 1}, "generalist-ppo": {"run": 1}}
    _write(tmp_path / "results" / "time_to_quality_retrained.json", bench.QUALITY, earlier)
    merged = bench.with_earlier("time_to_quality_retrained", {"generalist-ppo": {"run": 2}})
    assert merged == {"ppo-paper": {"run": 1}, "generalist-ppo": {"run": 2}}
