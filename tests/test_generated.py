"""Generated means regenerated: the sections of README.md and docs/sections/ that come from committed result files
are rebuilt from those files alone and must equal the committed text; a missing source is an error naming both."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from agents.benchmark import reports
from agents.benchmark.reports import sources

ROOT = Path(__file__).resolve().parents[1]


def test_every_section_rebuilds_from_committed_files_to_its_committed_text() -> None:
    rendered = reports.render()
    assert set(rendered) == set(reports.SECTIONS)
    for name, (committed, rebuilt) in rendered.items():
        assert committed == rebuilt, f"section {name!r} differs from its sources (python benchmarks/update_readme.py {name})"


def test_every_section_has_one_home_that_shows_it() -> None:
    """A README section between its markers there only; a docs section in docs/sections/, included by one page."""
    readme = (ROOT / "README.md").read_text()
    pages = {p.name: p.read_text() for p in (ROOT / "docs").glob("*.md")}
    for name in reports.SECTIONS:
        if name in reports.README_SECTIONS:
            assert readme.count(f"<!-- BEGIN generated:{name} -->") == 1, name
        else:
            homes = [p for p, text in pages.items() if f"```{{include}} sections/{name}.md" in text]
            assert len(homes) == 1 and reports.generated_path(name).is_file(), (name, homes)
    assert not any(re.search(r"<!-- BEGIN generated:", t) for t in pages.values())


def test_a_missing_source_is_an_error_naming_the_section_and_the_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "README.md").write_text((ROOT / "README.md").read_text())
    monkeypatch.setattr(sources, "DOCS", tmp_path / "docs")
    monkeypatch.setattr(sources, "ROOT", tmp_path)
    with pytest.raises(
        reports.MissingSource, match=r"generated section 'excerpt': source docs/data/committed_leaderboard.md is missing"
    ):
        reports.render(("excerpt",))


def test_a_changed_source_changes_its_section(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The check can fail: a committed copy with one number changed no longer rebuilds to the committed text."""
    import shutil

    shutil.copytree(ROOT / "docs" / "data", tmp_path / "docs" / "data")
    shutil.copytree(ROOT / "docs" / "sections", tmp_path / "docs" / "sections")
    path = tmp_path / "docs" / "data" / "bench_learners.json"
    path.write_text(re.sub(r'("timesteps": )(\d+)', lambda m: m.group(1) + str(int(m.group(2)) + 1), path.read_text(), count=1))
    monkeypatch.setattr(sources, "DOCS", tmp_path / "docs")
    monkeypatch.setattr(sources, "ROOT", tmp_path)
    committed, rebuilt = reports.render(("learners",))["learners"]
    assert committed != rebuilt


def test_every_committed_measured_file_is_read_by_a_section() -> None:
    """No orphan under docs/data/ or docs/figures/: a file no section reads is a stale number nobody regenerates.
    ``cross_cpu_spread.json`` is read by the tests' tolerances (:mod:`agents.benchmark.cross_cpu`), not a section."""
    sources.READ.clear()
    reports.render()
    read = set(sources.READ)
    committed = {p.relative_to(ROOT / "docs").as_posix() for d in ("data", "figures") for p in (ROOT / "docs" / d).iterdir()}
    assert committed - read == {"data/cross_cpu_spread.json"}
