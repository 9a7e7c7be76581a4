"""Where a generated section's numbers come from: the committed copies under ``docs/`` of measured files (refreshed
from ``results/``, ``runs/`` and ``benchmarks/results/`` when a run left one, except in STRICT mode, which reads the
committed copies only). A missing copy is an error naming the section and the file."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[3]  # the checkout whose committed files the reports read
RESULTS, RUNS, BENCH = ROOT / "results", ROOT / "runs", ROOT / "benchmarks" / "results"
DOCS = ROOT / "docs"
PPO_RUN = RUNS / "SyntheticJet-v0__ppo__seed0"  # the default run (python train.py)
BENCHMARK = RESULTS / "committed"  # the one leaderboard: every committed policy, every suite (benchmarks/run_all.sh)
SEED_SWEEP = RUNS / "sweep__SyntheticJet-v0__seeds0-4"
THIRD_PARTY = RESULTS / "third-party"


def load(path: Path) -> Any:
    return json.loads(path.read_text()) if path.is_file() else None


STRICT = False  # render(): sections from the committed copies only (never refreshed from results/)


class MissingSource(FileNotFoundError):
    """A generated section's source file is not committed."""


READ: set[str] = set()  # every docs/ file a section has read since import (tests: no committed copy is an orphan)


def keep(src: Path, name: str, copy: bool = True) -> str:
    """Copy a source file into docs/ (when it exists, ``copy`` and not in STRICT mode: else the committed copy stays)
    and return its README-relative path."""
    dst = DOCS / name
    READ.add(name)
    dst.parent.mkdir(parents=True, exist_ok=True)
    if copy and src.is_file() and not STRICT and src.resolve() != dst.resolve():
        shutil.copyfile(src, dst)
    return dst.relative_to(ROOT).as_posix()


def source(fresh: Path, name: str, section: str, copy: bool = True) -> Path:
    """The committed copy ``docs/<name>`` of a measured file, refreshed from ``fresh`` when a run left one (not in
    STRICT mode, and ``copy``); missing, an error naming the section and the file."""
    dst = ROOT / keep(fresh, name, copy)
    if not dst.is_file():
        raise MissingSource(
            f"generated section {section!r}: source {dst.relative_to(ROOT)} is missing (a run writes {fresh.relative_to(fresh.parents[2])})"
        )
    return dst


def data(fresh: Path, name: str, section: str) -> Any:
    """:func:`source`'s file, read as JSON."""
    return load(source(fresh, name, section))


def figure(fresh: Path, name: str, section: str) -> str:
    """:func:`source`'s figure, as a README-relative path."""
    return source(fresh, name, section).relative_to(ROOT).as_posix()


def bench(name: str, section: str = "benchmarks") -> Any:
    """A benchmark's result, from its committed copy docs/data/bench_<name>.json (refreshed from benchmarks/results/)."""
    return data(BENCH / f"{name}.json", f"data/bench_{name}.json", section)


def ise_table(dirs: dict[str, Path], section: str) -> tuple[list[str], dict[str, dict[str, float]]]:
    cols, rows = [], {}
    for col, d in dirs.items():
        summary = data(d / "summary.json", f"data/{d.name}_summary.json", section)
        cols.append(col)
        for ctrl, s in summary["controllers"].items():
            rows.setdefault(ctrl, {})[col] = s["mean"]
    return cols, rows


def md_table(header: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def board(fresh: Path, name: str, section: str) -> Any:
    """A committed leaderboard ``docs/data/<name>_leaderboard.json`` with its markdown and per-episode records beside
    it, refreshed from a run's folder ``fresh`` (not in STRICT mode): the records are copied to
    ``docs/data/<name>_episodes.jsonl.gz`` and the board's ``episodes`` names that copy (relative to the repository)."""
    from agents.benchmark.leaderboard import EPISODES_FILE
    from agents.files import atomic_write_json

    episodes = f"data/{name}_episodes.jsonl.gz"
    run = load(fresh / "leaderboard.json")
    if run is not None and not STRICT and "episodes" in run:
        keep(fresh / run["episodes"], episodes)
        atomic_write_json(DOCS / "data" / f"{name}_leaderboard.json", {**run, "episodes": f"docs/{episodes}"})
    out = load(source(fresh / "leaderboard.json", f"data/{name}_leaderboard.json", section, copy=False))
    source(fresh / "leaderboard.md", f"data/{name}_leaderboard.md", section)
    if "episodes" in out:
        source(fresh / EPISODES_FILE, episodes, section, copy=False)
    return out
