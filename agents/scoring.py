"""Score controllers on the frozen suites and write the leaderboard: the benchmark's one entry point, from the CLI
(``evaluate.py --suite``) or from Python (a sweep, a training script elsewhere)."""

from __future__ import annotations

import glob
import os
import time
from pathlib import Path
from typing import Any

from agents.benchmark import ControllerSpec, parse_controllers, run_suite, run_suite_batched


def run_benchmark(
    suites: str,
    controllers: str | list[str] | list[ControllerSpec],
    out: str | Path,
    batch: bool = True,
    figures: bool = True,
    verbose: bool = True,
    command: str | None = None,
) -> dict[str, Any]:
    """Every controller on the frozen suites; writes metrics.json, leaderboard.{json,md}, figures; returns the board.

    ``suites``: 'all' or comma-separated suite names; ``controllers``: a ``--controllers`` string, its items, or
    ready :class:`ControllerSpec` rows; paired against :data:`agents.statistics.BASELINE`, which must be among them.
    ``command`` is recorded in the board (the evaluate.py line that reproduces it; default: built from the arguments).
    """
    import shlex

    from agents import make_controller
    from agents.cli import CLIError, atomic_write_json, atomic_write_text, ensure_writable
    from agents.report import figures as write_figures
    from agents.report import finite_board, leaderboard, markdown
    from agents.statistics import BASELINE
    from sj_gym.suites import load_suite, suite_names

    names = suite_names(suites)
    if isinstance(controllers, list) and controllers and all(isinstance(c, ControllerSpec) for c in controllers):
        specs = list(controllers)
    else:
        specs = parse_controllers(controllers)  # type: ignore[arg-type]
    if BASELINE not in [s.label for s in specs]:
        raise CLIError(f"--controllers: the leaderboard is paired against {BASELINE!r}; include it")
    loaded = [load_suite(n) for n in names]
    out = Path(out)
    ensure_writable(out)
    probe_env = loaded[0].episodes[0].make_env()
    for spec in specs:  # fail before running anything: every policy loads
        for name in spec.runs:
            make_controller(name, probe_env)
    start = time.perf_counter()
    results = []
    for suite in loaded:
        if verbose:
            print(f"{suite.id}: {len(suite.episodes)} episodes x {sum(s.n_runs for s in specs)} controller runs", flush=True)
        results.append((run_suite_batched if batch else run_suite)(suite, specs, verbose=verbose))
    board = leaderboard(results, specs)
    board["wall_s"] = time.perf_counter() - start
    if command is None:
        items = [_item(s) for s in specs]
        args = ["--suite", suites, "--controllers", ",".join(i or "" for i in items), "--out", str(out)]
        args += [] if batch else ["--batch", "false"]
        command = "python evaluate.py " + shlex.join(args) if all(items) else "agents.scoring.run_benchmark (runs in config.json)"
    board["command"] = command
    records = [r for res in results for r in res.records]
    atomic_write_json(out / "config.json", {"suite": suites, "controllers": [dataclasses_asdict(s) for s in specs],
                                            "out": str(out), "batch": batch, "figures": figures})  # fmt: skip
    atomic_write_json(out / "metrics.json", records)
    atomic_write_json(out / "leaderboard.json", finite_board(board))
    text = markdown(board)
    atomic_write_text(out / "leaderboard.md", text)
    if figures:
        write_figures(board, results, specs, out / "figures")
    if verbose:
        print(text)
        print(f"wall time {board['wall_s']:.0f} s; written to {out}")
    return board


def _item(spec: ControllerSpec) -> str | None:
    """A row as one ``--controllers`` item (its name, or a glob matching exactly its runs); None if no item can say it."""
    if len(spec.runs) == 1:
        name = spec.runs[0]
    else:
        prefix = spec.runs[0].partition(":")[0]
        paths = [r.partition(":")[2] for r in spec.runs]
        name = f"{prefix}:{glob.escape(os.path.commonprefix(paths))}*"
        if sorted(glob.glob(name.partition(":")[2])) != sorted(paths):
            return None
    item = name if spec.label == name else f"{spec.label}={name}"
    return f'"{item}"' if "," in item or item != item.strip() else item


def dataclasses_asdict(spec: ControllerSpec) -> dict[str, Any]:
    return {"label": spec.label, "runs": list(spec.runs), "learned": spec.learned}
