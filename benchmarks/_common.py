"""Shared bits of the benchmark scripts: machine description and result files."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).resolve().parent / "results"
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def machine() -> dict[str, Any]:
    """Where a measurement ran (:func:`agents.provenance.machine`), with numpy's version and the date."""
    import numpy

    from agents.provenance import machine as cpu

    return {**cpu(), "numpy": numpy.__version__, "date": time.strftime("%Y-%m-%d")}


def commit() -> str:
    """The checkout's commit (``+dirty`` when tracked files differ from it): what a measurement measured."""
    from agents.provenance import commit as head

    return head()


_NARROWED: list[str] = []  # the options of this run that differ from their defaults (parse_args)


def parse_args(parser: argparse.ArgumentParser, argv: list[str] | None = None) -> argparse.Namespace:
    """``parser.parse_args``, remembering the options given other than their defaults: :func:`save` then writes the
    result under ``results/partial/``, which ``update_readme.py`` never reads, so a narrowed run (``--sizes 1024``)
    cannot replace the committed table of the full one."""
    args = parser.parse_args(argv)
    _NARROWED[:] = [f"--{k.replace('_', '-')}" for k, v in vars(args).items() if v != parser.get_default(k)]
    return args


def save(name: str, payload: dict[str, Any]) -> Path:
    from agents.files import atomic_write_json

    folder = RESULTS / "partial" if _NARROWED else RESULTS
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.json"
    atomic_write_json(path, {"machine": machine(), "commit": commit(), **payload})
    if _NARROWED:
        print(f"{', '.join(_NARROWED)} not the defaults: the result is {path}, which update_readme.py does not read")
    return path


def table(rows: list[list[Any]], header: list[str]) -> str:
    cells = [header] + [[f"{c:.4g}" if isinstance(c, float) else str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(header))]
    lines = ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def dump(obj: Any) -> str:
    return json.dumps(obj, indent=2)
