"""Score controllers on the frozen suites and write the leaderboard: the benchmark's one entry point, from the CLI
(``evaluate.py --suite``) or from Python (a sweep, a training script elsewhere)."""

from __future__ import annotations

import glob
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.benchmark.leaderboard import leaderboard
from agents.benchmark.runner import BoardRow, SuiteRunError, parse_controllers, run_suite
from agents.controllers.external import ControllerError
from agents.errors import InputError


@dataclass
class Scores:
    """What :func:`score` returns: the per-episode records (one per controller run and episode, the metrics.json
    schema), the leaderboard (``board``: cells per controller and suite) and its rows flattened (``rows``: one dict
    per controller and suite with each paired ratio's IQM and CI), plus what :func:`write` needs."""

    records: list[dict[str, Any]]
    board: dict[str, Any]
    rows: list[dict[str, Any]]
    specs: list[BoardRow]
    results: list[Any] = field(repr=False, default_factory=list)
    reference: str = "run"  # "run": the adaptive inverse ran here; "shipped": its shipped scores were used


def score(
    controllers: str | Mapping[str, Any] | Sequence[Any],
    suites: str = "all",
    *,
    batch: bool = True,
    verbose: bool = False,
    jobs: int = 1,
) -> Scores:
    """Score controllers on the frozen suites, paired per episode against the adaptive inverse.

    ``controllers``: a ``--controllers`` string; a list of its items or of :class:`BoardRow` objects; or a mapping
    ``label -> controller``, where a controller is any ``--controllers`` name (``"adaptive-inverse"``,
    ``"policy:RUN_DIR"``, ``"my_policy.py:act"``, ...) or the object itself: a policy function, a factory
    ``f(prior)``, a torch module or a TorchRL policy (:mod:`agents.controllers.external`). Without ``adaptive-inverse`` among
    them, its shipped per-episode scores (:mod:`agents.benchmark.shipped_scores`) are the baseline: the same numbers as running it.
    ``jobs`` > 1 runs the suites in that many worker processes (spawned; each suite's records are what one process
    gives, since every row's arithmetic is independent of the others): controllers must then be named, not objects.

    Example, at the end of a training script elsewhere::

        from agents.benchmark.scoring import score
        result = score({"mine": lambda obs: my_actor(obs)}, suites="unknown-jets")
        print(result.rows)
    """
    from agents.benchmark.statistics import PAIRED_AGAINST
    from agents.controllers import make_controller
    from sj_gym.suites import load_suite, suite_names

    specs = _specs(controllers)
    loaded = [load_suite(n) for n in suite_names(suites)]
    probe_env = loaded[0].episodes[0].make_env()
    for spec in specs:  # fail before running anything: every controller loads and builds
        for name in spec.runs:
            try:
                make_controller(name, probe_env)
            except ControllerError as exc:
                raise SuiteRunError.at(spec.label, loaded[0].id, 0, exc) from None
    shipped = PAIRED_AGAINST not in [s.label for s in specs]
    start = time.perf_counter()
    results = []
    for suite, res in zip(loaded, _run_suites(loaded, specs, batch, verbose, jobs), strict=True):
        if shipped:
            from agents.benchmark import shipped_scores

            res.records = [dict(r) for r in shipped_scores.load(suite.name)] + res.records
        results.append(res)
    rows_specs = ([BoardRow(PAIRED_AGAINST, (PAIRED_AGAINST,))] if shipped else []) + specs
    board = leaderboard(results, rows_specs)
    board["wall_s"] = time.perf_counter() - start
    board["reference"] = "shipped" if shipped else "run"
    records = [r for res in results for r in res.records]
    return Scores(records, board, flat_rows(board), rows_specs, results, board["reference"])


def _run_one(suite: Any, specs: list[BoardRow], batch: bool, verbose: bool) -> Any:
    """One suite (a worker process gets its name and loads it: the frozen suite is the same pinned file)."""
    from sj_gym.suites import load_suite

    suite = load_suite(suite) if isinstance(suite, str) else suite
    if verbose:
        print(f"{suite.id}: {len(suite.episodes)} episodes x {sum(s.n_runs for s in specs)} controller runs", flush=True)
    return run_suite(suite, specs, verbose=verbose, batch=batch)


def _run_suites(loaded: list[Any], specs: list[BoardRow], batch: bool, verbose: bool, jobs: int) -> list[Any]:
    """Each suite's result, in order: here, or (``jobs`` > 1) in a pool of spawned worker processes."""
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InputError(f"jobs: expected an int >= 1, got {jobs!r}")
    if jobs == 1 or len(loaded) == 1:
        return [_run_one(s, specs, batch, verbose) for s in loaded]
    objects = sorted({r for s in specs for r in s.runs if r.startswith("python:")})
    if objects:
        raise InputError(
            f"jobs: expected 1 with controllers given as Python objects ({', '.join(objects)}: they live in this process "
            f"only), got {jobs}; name them by path (PATH.py:NAME, package.module:NAME) to score them in parallel"
        )
    import multiprocessing

    with multiprocessing.get_context("spawn").Pool(min(jobs, len(loaded))) as pool:
        return pool.starmap(_run_one, [(s.name, specs, batch, verbose) for s in loaded], chunksize=1)


def flat_rows(board: dict[str, Any]) -> list[dict[str, Any]]:
    """One dict per (controller, suite): n_runs, n_episodes, each ratio's IQM and CI, absolute ISE, terminations."""
    out = []
    for c in board["controllers"]:
        for sid in board["suites"]:
            cell = board["cells"][c["label"]][sid]
            row: dict[str, Any] = {
                "controller": c["label"],
                "suite": sid,
                "n_runs": cell["n_runs"],
                "n_episodes": cell["n_episodes"],
            }
            for key, val in cell.items():
                if isinstance(val, dict) and "iqm" in val:
                    row.update({f"{key}_iqm": val["iqm"], f"{key}_ci_low": val["ci_low"], f"{key}_ci_high": val["ci_high"]})
            row.update(terminated=cell["terminated"], p_better_ise=cell["p_better_ise"])
            out.append(row)
    return out


def write(scores: Scores, out: str | Path, figures: bool = True, config: dict[str, Any] | None = None) -> None:
    """metrics.json, leaderboard.json / .md, config.json and (optionally) figures/ under ``out``, each written whole."""
    from agents.benchmark.figures import leaderboard_figures as write_figures
    from agents.benchmark.leaderboard import EPISODES_FILE, episode_lines, finite_board, markdown
    from agents.files import atomic_write_bytes, atomic_write_json, atomic_write_text, ensure_writable

    out = Path(out)
    ensure_writable(out)
    specs = [_spec_json(s) for s in scores.specs]
    atomic_write_json(out / "config.json", {**(config or {}), "controllers": specs, "reference": scores.reference})
    atomic_write_json(out / "metrics.json", scores.records)
    atomic_write_bytes(out / EPISODES_FILE, episode_lines(scores.records))
    atomic_write_json(out / "leaderboard.json", finite_board({**scores.board, "episodes": EPISODES_FILE}))
    atomic_write_text(out / "leaderboard.md", markdown(scores.board))
    if figures:
        write_figures(scores.board, scores.results, scores.specs, out / "figures")


def run_benchmark(
    suites: str,
    controllers: str | Mapping[str, Any] | Sequence[Any],
    out: str | Path,
    batch: bool = True,
    figures: bool = True,
    verbose: bool = True,
    command: str | None = None,
    jobs: int = 1,
) -> dict[str, Any]:
    """:func:`score`, then :func:`write` to ``out`` (checked writable first) and print the leaderboard; returns the
    board. ``command`` is recorded in it (the evaluate.py line that reproduces it; default: built from the rows)."""
    import shlex

    from agents import provenance
    from agents.benchmark.leaderboard import markdown
    from agents.files import ensure_writable
    from sj_gym.suites import suite_names

    specs = _specs(controllers)  # every name checked before the output directory is made
    suite_names(suites)
    ensure_writable(out)
    result = score(specs, suites, batch=batch, verbose=verbose, jobs=jobs)
    if command is None:
        items = [_item(s) for s in specs]
        args = ["--suite", suites, "--controllers", ",".join(i or "" for i in items), "--out", str(out)]
        args += [] if batch else ["--batch", "false"]
        command = (
            "python evaluate.py " + shlex.join(args)
            if all(items)
            else "agents.benchmark.scoring.run_benchmark (runs in config.json)"
        )
    result.board["command"] = command
    result.board["provenance"] = provenance.record()  # the commit, date, machine and numeric environment of this run
    write(result, out, figures, config={"suite": suites, "out": str(out), "batch": batch, "command": command})
    if verbose:
        print(markdown(result.board))
        print(f"wall time {result.board['wall_s']:.0f} s; written to {out}")
    return result.board


def _specs(controllers: Any) -> list[BoardRow]:
    """Rows from any of :func:`score`'s forms (objects are registered under ``python:<label>``)."""
    from agents.controllers.external import register

    if isinstance(controllers, Mapping):
        items = []
        for label, ctrl in controllers.items():
            name = ctrl if isinstance(ctrl, str) else register(ctrl, str(label))
            items.append(f"{label}={name}" if name != label else name)
        return parse_controllers(items)
    if isinstance(controllers, (list, tuple)) and controllers and all(isinstance(c, BoardRow) for c in controllers):
        return list(controllers)
    return parse_controllers(controllers if isinstance(controllers, str) else list(controllers))


def _spec_json(spec: BoardRow) -> dict[str, Any]:
    return {"label": spec.label, "runs": list(spec.runs), "learned": spec.learned}


def _item(spec: BoardRow) -> str | None:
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
