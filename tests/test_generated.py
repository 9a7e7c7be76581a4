"""Generated means regenerated: the sections of README.md and docs/sections/ that come from committed result files
are rebuilt from those files alone and must equal the committed text; a missing source is an error naming both."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import pytest

from agents.benchmark import reports
from agents.benchmark.reports.sources import Sources

ROOT = Path(__file__).resolve().parents[1]


def test_every_section_rebuilds_from_committed_files_to_its_committed_text() -> None:
    rendered = reports.render(ROOT)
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
            assert len(homes) == 1 and reports.generated_path(ROOT, name).is_file(), (name, homes)
    assert not any(re.search(r"<!-- BEGIN generated:", t) for t in pages.values())


def test_a_missing_source_is_an_error_naming_the_section_and_the_file(tmp_path: Path) -> None:
    (tmp_path / "README.md").write_text((ROOT / "README.md").read_text())
    with pytest.raises(
        reports.MissingSource, match=r"generated section 'excerpt': source docs/data/committed_leaderboard.json is missing"
    ):
        reports.render(tmp_path, ("excerpt",))


def test_a_changed_source_changes_its_section(tmp_path: Path) -> None:
    """The check can fail: a committed copy with one number changed no longer rebuilds to the committed text."""
    import shutil

    shutil.copytree(ROOT / "docs" / "data", tmp_path / "docs" / "data")
    shutil.copytree(ROOT / "docs" / "sections", tmp_path / "docs" / "sections")
    path = tmp_path / "docs" / "data" / "bench_learners.json"
    path.write_text(re.sub(r'("timesteps": )(\d+)', lambda m: m.group(1) + str(int(m.group(2)) + 1), path.read_text(), count=1))
    (tmp_path / "benchmarks").mkdir()  # (the provenance rows read the benchmark's MEASURES)
    shutil.copy(ROOT / "benchmarks" / "bench_learners.py", tmp_path / "benchmarks")
    committed, rebuilt = reports.render(tmp_path, ("learners",))["learners"]
    assert committed != rebuilt


def test_every_committed_measured_file_is_read_by_a_section() -> None:
    """No orphan under docs/data/ or docs/figures/: a file no section reads is a stale number nobody regenerates.
    ``cross_cpu_spread.json`` is read by the tests' tolerances (:mod:`agents.benchmark.cross_cpu`), not a section."""
    src = Sources(ROOT)
    reports.render(ROOT, src=src)
    read = src.read
    committed = {p.relative_to(ROOT / "docs").as_posix() for d in ("data", "figures") for p in (ROOT / "docs" / d).iterdir()}
    assert committed - read == {"data/cross_cpu_spread.json"}


BOARDS = ("committed_leaderboard", "third_party_leaderboard", "seeds_leaderboard")


def _copies_that_differ(data: Path) -> list[str]:
    """The boards under ``data`` whose markdown copy is not the markdown of their JSON."""
    import json

    from agents.benchmark.leaderboard import markdown

    return [
        b
        for b in BOARDS
        if (data / f"{b}.md").is_file()
        and (data / f"{b}.md").read_text() != markdown(json.loads((data / f"{b}.json").read_text()))
    ]


def test_every_committed_markdown_board_is_the_markdown_of_its_json(tmp_path: Path) -> None:
    """The tables render from the JSON; the .md copies beside it are that rendering, and a hand-edited cell is caught."""
    import shutil

    assert _copies_that_differ(ROOT / "docs" / "data") == []
    shutil.copytree(ROOT / "docs" / "data", tmp_path / "data")
    md = tmp_path / "data" / "committed_leaderboard.md"
    text = md.read_text()
    cell = re.search(r"\| ppo-paper \(10 seeds\) \| ([0-9.]+) ", text)
    assert cell is not None
    md.write_text(text.replace(cell.group(0), cell.group(0).replace(cell.group(1), str(float(cell.group(1)) * 0.9)), 1))
    assert _copies_that_differ(tmp_path / "data") == ["committed_leaderboard"]


def _board_and_records(read: Callable[[Path], list[dict]], name: str = "committed") -> tuple[dict, list[dict]]:
    import json

    board = json.loads((ROOT / "docs" / "data" / f"{name}_leaderboard.json").read_text())
    assert board["episodes"] == f"docs/data/{name}_episodes.jsonl.gz"  # named relative to the repository root
    return board, read(ROOT / board["episodes"])


@pytest.mark.parametrize("name", ["committed", "third_party"])
@pytest.mark.long
def test_every_cell_of_a_committed_board_recomputes_from_its_per_episode_records(
    name: str, committed_episodes: Callable[[Path], list[dict]]
) -> None:
    """IQMs, CIs (the board's bootstrap seed), P(improvement), fronts: all from the committed records alone; the board
    names the commit, date, machine and numeric environment of its run."""
    from agents.benchmark.leaderboard import recompute

    board, records = _board_and_records(committed_episodes, name)
    n = sum(c["n_runs"] for c in board["controllers"]) * sum(
        board["cells"][board["baseline"]][s]["n_episodes"] for s in board["suites"]
    )
    assert len(records) == n == len({(r["controller"], r["run"], r["suite"], r["episode"]) for r in records})
    again = recompute(board, records)
    for key in ("cells", "pareto_front", "bootstrap_seed", "controllers", "suites"):
        assert again[key] == board[key], key
    for key in ("commit", "date", "machine", "numeric_environment", "sj_gym_version"):
        assert board["provenance"][key], key


def test_a_changed_per_episode_record_changes_the_recomputed_board(committed_episodes: Callable[[Path], list[dict]]) -> None:
    """The recomputation can fail: one episode's ISE moved by 1 % changes that row's cell."""
    from agents.benchmark.leaderboard import recompute

    board, records = _board_and_records(committed_episodes)
    suites = ["unknown-jets-v1"]
    small = {**board, "suites": suites, "suite_wall_s": {s: board["suite_wall_s"][s] for s in suites}}
    recs = [r for r in records if r["suite"] in suites]
    assert recompute(small, recs)["cells"]["ppo-paper"]["unknown-jets-v1"] == board["cells"]["ppo-paper"]["unknown-jets-v1"]
    row = sorted((r for r in recs if r["controller"] == "ppo-paper"), key=lambda r: r["ise_charged"])
    row[len(row) // 2]["ise_charged"] *= 1.01  # a middle record (the IQM trims the tails by design)
    assert recompute(small, recs)["cells"]["ppo-paper"]["unknown-jets-v1"] != board["cells"]["ppo-paper"]["unknown-jets-v1"]


def test_refreshing_reads_a_fresh_result_and_writes_only_when_told(tmp_path: Path) -> None:
    """update's reader: a benchmark's fresh result is read in its committed copy's place, nothing under docs/ changes
    while the sections are built, and Sources.write (the one writer) then copies it there."""
    import shutil

    from agents.benchmark.reports import measured

    shutil.copytree(ROOT / "docs" / "data", tmp_path / "docs" / "data")
    (tmp_path / "benchmarks" / "results").mkdir(parents=True)
    shutil.copy(ROOT / "benchmarks" / "bench_learners.py", tmp_path / "benchmarks")
    fresh = tmp_path / "benchmarks" / "results" / "learners.json"
    text = (ROOT / "docs" / "data" / "bench_learners.json").read_text()
    fresh.write_text(re.sub(r'("timesteps": )(\d+)', lambda m: m.group(1) + str(int(m.group(2)) + 1), text, count=1))
    before = {p: p.read_bytes() for p in (tmp_path / "docs").rglob("*") if p.is_file()}
    src = Sources(tmp_path, refresh=True)
    refreshed = measured.learners(src)
    assert {p: p.read_bytes() for p in (tmp_path / "docs").rglob("*") if p.is_file()} == before  # reading wrote nothing
    assert refreshed != measured.learners(Sources(tmp_path))  # the fresh number, not the committed copy's
    assert src.write() == [tmp_path / "docs" / "data" / "bench_learners.json"]
    assert measured.learners(Sources(tmp_path)) == refreshed
