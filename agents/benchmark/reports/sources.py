"""Where a generated section's numbers come from: a :class:`Sources`, the checkout it reads and its mode.

A section reads the committed copies under ``docs/`` of measured files. In the refresh mode (``update``) a fresh
file that a run left in ``results/``, ``runs/`` or ``benchmarks/results/`` is read in its copy's place, and the copy
(or a figure to draw) is recorded, not made: reading never writes. :meth:`Sources.write` is the one writer, run once
every section is built. A missing copy is an error naming the section and the file."""

from __future__ import annotations

import dataclasses
import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any


def load(path: Path) -> Any:
    return json.loads(path.read_text()) if path.is_file() else None


class MissingSource(FileNotFoundError):
    """A generated section's source file is not committed."""


@dataclasses.dataclass
class Sources:
    """The checkout ``root`` whose committed copies the sections read; ``refresh``: read a run's fresh files in their
    place and record the copies. ``read``: every docs/ file a section has read (tests: no committed copy is an
    orphan); ``pending``: docs/ name -> what :meth:`write` puts there (a fresh file, JSON, or a figure's drawing)."""

    root: Path
    refresh: bool = False
    read: set[str] = dataclasses.field(default_factory=set)
    pending: dict[str, Path | dict | Callable[[Path], None]] = dataclasses.field(default_factory=dict)

    @property
    def docs(self) -> Path:
        return self.root / "docs"

    @property
    def results(self) -> Path:
        return self.root / "results"

    @property
    def bench_results(self) -> Path:
        return self.root / "benchmarks" / "results"

    @property
    def ppo_run(self) -> Path:  # the default run (python train.py)
        return self.root / "runs" / "SyntheticJet-v0__ppo__seed0"

    @property
    def benchmark(self) -> Path:  # the one leaderboard: every committed policy, every suite (benchmarks/run_all.sh)
        return self.results / "committed"

    @property
    def seed_sweep(self) -> Path:
        return self.root / "runs" / "sweep__SyntheticJet-v0__seeds0-4"

    @property
    def third_party(self) -> Path:
        return self.results / "third-party"

    def keep(self, fresh: Path, name: str, copy: bool = True) -> Path:
        """The file a section reads for ``docs/<name>``: the fresh one when refreshing (and ``copy``) and a run left
        it (its copy recorded), else the committed copy."""
        self.read.add(name)
        dst = self.docs / name
        if copy and self.refresh and fresh.is_file() and fresh.resolve() != dst.resolve():
            self.pending[name] = fresh
            return fresh
        return self.pending_path(name, dst)

    def pending_path(self, name: str, dst: Path) -> Path:
        fresh = self.pending.get(name)
        return fresh if isinstance(fresh, Path) else dst

    def rel(self, name: str) -> str:
        """``docs/<name>`` relative to the checkout (the README's links)."""
        return (self.docs / name).relative_to(self.root).as_posix()

    def source(self, fresh: Path, name: str, section: str, copy: bool = True) -> Path:
        """:meth:`keep`'s file; missing, an error naming the section and the file."""
        path = self.keep(fresh, name, copy)
        if not path.is_file() and name not in self.pending:
            raise MissingSource(
                f"generated section {section!r}: source {self.rel(name)} is missing (a run writes {fresh.relative_to(fresh.parents[2])})"
            )
        return path

    def data(self, fresh: Path, name: str, section: str, copy: bool = True) -> Any:
        """:meth:`source`'s file, read as JSON (a pending JSON write: that content)."""
        path = self.source(fresh, name, section, copy)
        pending = self.pending.get(name)
        return pending if isinstance(pending, dict) else load(path)

    def figure(self, fresh: Path, name: str, section: str) -> str:
        """:meth:`source`'s figure, as a README-relative path."""
        self.source(fresh, name, section)
        return self.rel(name)

    def draw(self, name: str, drawing: Callable[[Path], None], section: str) -> str:
        """A figure drawn from data (not copied): recorded when refreshing (:meth:`write` draws it), else its
        committed copy; its README-relative path."""
        if self.refresh:
            self.pending[name] = drawing
        return self.figure(self.docs / name, name, section)

    def bench(self, name: str, section: str = "benchmarks") -> Any:
        """A benchmark's result, from its copy docs/data/bench_<name>.json (refreshed from benchmarks/results/)."""
        return self.data(self.bench_results / f"{name}.json", f"data/bench_{name}.json", section)

    def ise_table(self, dirs: dict[str, Path], section: str) -> tuple[list[str], dict[str, dict[str, float]]]:
        cols, rows = [], {}
        for col, d in dirs.items():
            summary = self.data(d / "summary.json", f"data/{d.name}_summary.json", section)
            cols.append(col)
            for ctrl, s in summary["controllers"].items():
                rows.setdefault(ctrl, {})[col] = s["mean"]
        return cols, rows

    def board(self, fresh: Path, name: str, section: str) -> Any:
        """A committed leaderboard ``docs/data/<name>_leaderboard.json`` with its markdown and per-episode records
        beside it, refreshed from a run's folder ``fresh``: the records are copied to
        ``docs/data/<name>_episodes.jsonl.gz`` and the board's ``episodes`` names that copy (relative to the
        repository)."""
        from agents.benchmark.leaderboard import EPISODES_FILE

        episodes = f"data/{name}_episodes.jsonl.gz"
        run = load(fresh / "leaderboard.json")
        if run is not None and self.refresh and "episodes" in run:
            self.keep(fresh / run["episodes"], episodes)
            self.pending[f"data/{name}_leaderboard.json"] = {**run, "episodes": f"docs/{episodes}"}
        out = self.data(fresh / "leaderboard.json", f"data/{name}_leaderboard.json", section, copy=False)
        self.source(fresh / "leaderboard.md", f"data/{name}_leaderboard.md", section)
        if "episodes" in out:
            self.source(fresh / EPISODES_FILE, episodes, section, copy=False)
        return out

    def records_path(self, board: dict) -> Path:
        """The per-episode records a board names (relative to the repository): the pending fresh file, if any."""
        name = board["episodes"].removeprefix("docs/")
        return self.pending_path(name, self.root / board["episodes"])

    def write(self) -> list[Path]:
        """Make the recorded copies, JSON and figures under docs/ (the one writer); returns the paths whose content
        changed."""
        from agents.files import atomic_write_json

        written = []
        for name, what in self.pending.items():
            dst = self.docs / name
            dst.parent.mkdir(parents=True, exist_ok=True)
            before = dst.read_bytes() if dst.is_file() else None
            if isinstance(what, Path):
                shutil.copyfile(what, dst)
            elif isinstance(what, dict):
                atomic_write_json(dst, what)
            else:
                what(dst)
            if dst.read_bytes() != before:
                written.append(dst)
        self.pending.clear()
        return written


def md_table(header: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)
