"""Shipped shipped scores: the adaptive inverse's per-episode metrics on every suite, as data beside the code that
computes them.

A leaderboard is paired against the paper's controller (:data:`agents.benchmark.statistics.PAIRED_AGAINST`). These files let a
leaderboard of third-party controllers alone compute its paired ratios without running it, with the same result as
a run that includes ``adaptive-inverse`` (the records are the same numbers, JSON round-trips floats exactly).

``agents/benchmark/shipped_data/<suite>-v<version>.adaptive-inverse.json`` holds the records of
:func:`agents.benchmark.runner.run_suite` without their wall times. Its SHA-256 is pinned in that folder's
``pins.json`` with the SHA-256 of the suite file it was computed on (a suite written anew leaves its old scores
unpinned: :func:`load` refuses them), and ``tests/test_shipped_scores.py`` recomputes every file and compares every metric (<= 1e-9
relative), so they cannot drift from the code. Regenerate after a change of the numerics (a new version of a suite
or of the kernel): ``python -m agents.benchmark.shipped_scores --write`` (prints the new pins for :data:`PINNED`).
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

from agents.benchmark.statistics import PAIRED_AGAINST
from agents.errors import InputError
from agents.files import atomic_write_text
from sj_gym import suites
from sj_gym.suites import SUITES, load_suite

VOLATILE = ("wall_s",)  # fields that measure the machine, not the controller: not shipped


DATA = Path(__file__).resolve().with_name("shipped_data")
PINS = DATA / "pins.json"  # suite name -> the SHA-256 of its scores file and of the suite file it was computed on


def read_pins() -> dict[str, dict[str, str]]:
    return json.loads(PINS.read_text()) if PINS.is_file() else {}


def pinned() -> dict[str, str]:
    """Suite name -> the SHA-256 of its scores file, for the registered suites whose file is the one it was
    computed on."""
    return {n: pin["sha256"] for n, pin in read_pins().items() if n in SUITES and pin["suite_sha256"] == SUITES[n][1]}


PINNED: dict[str, str] = pinned()


class ShippedScoresError(InputError):
    """A scores file that is missing or does not match its pin."""


def scores_path(name: str) -> Path:
    version = SUITES[name][0]
    return DATA / f"{name}-v{version}.{PAIRED_AGAINST}.json"


def compute(name: str) -> list[dict[str, Any]]:
    """The adaptive inverse's records on suite ``name``, as the benchmark computes them (one batch)."""
    from agents.benchmark.runner import BoardRow, run_suite

    res = run_suite(load_suite(name), [BoardRow(PAIRED_AGAINST, (PAIRED_AGAINST,))])
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in res.records]


def _serialize(name: str, records: list[dict[str, Any]]) -> bytes:
    suite = load_suite(name)
    head = {"suite": suite.id, "controller": PAIRED_AGAINST, "regenerate": "python -m agents.benchmark.shipped_scores --write"}
    lines = ",\n".join("  " + json.dumps(r, sort_keys=True) for r in records)
    return (json.dumps(head)[:-1] + ', "records": [\n' + lines + "\n]}\n").encode()


def load(name: str) -> list[dict[str, Any]]:
    """The shipped records of suite ``name``, checked against their pin."""
    if name not in PINNED:
        raise ShippedScoresError(f"shipped scores: expected a suite from {list(PINNED)}, got {name!r}")
    path = scores_path(name)
    if not path.is_file():
        raise ShippedScoresError(
            f"shipped scores: {path.name} is missing (regenerate: python -m agents.benchmark.shipped_scores --write)"
        )
    raw = path.read_bytes()
    actual = hashlib.sha256(raw).hexdigest()
    if actual != PINNED[name]:
        raise ShippedScoresError(
            f"shipped scores {path.name}: SHA-256 {actual}, expected {PINNED[name] or '(no pin)'}; "
            "regenerate with python -m agents.benchmark.shipped_scores --write and pin the printed digests"
        )
    return json.loads(raw)["records"]


ENVIRONMENT = DATA / "numeric-env.json"  # where the shipped records were computed (sj_gym.numeric_env)


def pinned_environment() -> dict[str, Any]:
    """The numeric environment the shipped records were computed in."""
    return json.loads(ENVIRONMENT.read_text())


def write(names: list[str] | None = None) -> None:
    """The one command for the suites' data: write each suite of ``names`` (default: all; a frozen file must not
    change), recompute its shipped scores here, and rewrite every pin (the suites' and the scores' ``pins.json``)."""
    from sj_gym.numeric_env import numeric_environment

    names = names or list(suites.SUITE_SPECS)
    written = suites.write(tuple(names))
    ENVIRONMENT.write_text(json.dumps(numeric_environment(), indent=1) + "\n")
    pins = read_pins()
    for name in names:
        raw = _serialize(name, compute(name))
        scores_path(name).write_bytes(raw)
        PINNED[name] = hashlib.sha256(raw).hexdigest()
        pins[name] = {"suite_sha256": written[name], "sha256": PINNED[name]}
        print(f"{name}: suite {written[name][:12]}, scores {PINNED[name][:12]}")
    atomic_write_text(PINS, json.dumps(pins, indent=1) + "\n")


if __name__ == "__main__":
    if sys.argv[1:2] != ["--write"]:
        sys.exit(
            "usage: python -m agents.benchmark.shipped_scores --write [SUITE ...]  (writes the suites, their shipped scores and every pin)"
        )
    write(sys.argv[2:] or None)
