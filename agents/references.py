"""Shipped reference scores: the adaptive inverse's per-episode metrics on every suite, as data beside the suite.

A leaderboard is paired against the paper's controller (:data:`agents.statistics.BASELINE`). These files let a
leaderboard of third-party controllers alone compute its paired ratios without running it, with the same result as
a run that includes ``adaptive-inverse`` (the records are the same numbers, JSON round-trips floats exactly).

``sj_gym/suite_data/<suite>-v<version>.adaptive-inverse.json`` holds the records of
:func:`agents.benchmark.run_suite_batched` without their wall times; its SHA-256 is pinned in :data:`REFERENCES`
like the suite's, and ``tests/test_references.py`` recomputes every file and compares every metric (<= 1e-9
relative), so they cannot drift from the code. Regenerate after a change of the numerics (a new version of a suite
or of the kernel): ``python -m agents.references --write`` (prints the new pins for :data:`REFERENCES`).
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

from sj_gym.suites import DATA, SUITES, load_suite

BASELINE_NAME = "adaptive-inverse"
VOLATILE = ("wall_s",)  # fields that measure the machine, not the controller: not shipped

# suite name -> SHA-256 of its reference file (for the suite's pinned version)
REFERENCES: dict[str, str] = {
    "paper": "886050e610ad0c5c6d301d0d3cbee005c603fa96fdb610fb9a6ae639f8311713",
    "paper-disturbed": "3a4ea4ded142c89d49272897c7943fd04a8d04e056c301b77a1ae4c0cadbd5e0",
    "unknown-jets": "51e6b5f054ad1e45f508769b008c3c8ad3706e6f4aa7e5a64aeb20d893539a82",
    "jet-damage": "3ef5442af24d5a3493d2f239ee6d45e99487bd2cb91722f98f6135e7e35e7528",
    "array-failure": "b3d7571ed5b9f2904fc8ab7b7d864972558e6cd04d560bb46e918568d44fd41b",
    "noisy-sensors": "d336834dcf367bb23e3745d165d39e8f8d24b15f79775fc2a4e0e5ab6d422ad9",
    "lagged-actuators": "367ec98d2400ef66f3310a9fdf7eaf27e22117f8c808c338af0eead01db1af2e",
}


class ReferenceError(ValueError):
    """A reference file that is missing or does not match its pin."""


def reference_path(name: str) -> Path:
    version = SUITES[name][0]
    return DATA / f"{name}-v{version}.{BASELINE_NAME}.json"


def compute(name: str) -> list[dict[str, Any]]:
    """The adaptive inverse's records on suite ``name``, as the benchmark computes them (one batch)."""
    from agents.benchmark import ControllerSpec, run_suite_batched

    res = run_suite_batched(load_suite(name), [ControllerSpec(BASELINE_NAME, (BASELINE_NAME,))])
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in res.records]


def _serialize(name: str, records: list[dict[str, Any]]) -> bytes:
    suite = load_suite(name)
    head = {"suite": suite.id, "controller": BASELINE_NAME, "regenerate": "python -m agents.references --write"}
    lines = ",\n".join("  " + json.dumps(r, sort_keys=True) for r in records)
    return (json.dumps(head)[:-1] + ', "records": [\n' + lines + "\n]}\n").encode()


def load(name: str) -> list[dict[str, Any]]:
    """The shipped records of suite ``name``, checked against their pin."""
    if name not in REFERENCES:
        raise ReferenceError(f"reference: expected a suite from {list(REFERENCES)}, got {name!r}")
    path = reference_path(name)
    if not path.is_file():
        raise ReferenceError(f"reference: {path.name} is missing (regenerate: python -m agents.references --write)")
    raw = path.read_bytes()
    actual = hashlib.sha256(raw).hexdigest()
    if actual != REFERENCES[name]:
        raise ReferenceError(
            f"reference {path.name}: SHA-256 {actual}, expected {REFERENCES[name] or '(no pin)'}; "
            "regenerate with python -m agents.references --write and pin the printed digests"
        )
    return json.loads(raw)["records"]


def write(names: list[str] | None = None) -> None:
    for name in names or list(REFERENCES):
        raw = _serialize(name, compute(name))
        reference_path(name).write_bytes(raw)
        print(f'    "{name}": "{hashlib.sha256(raw).hexdigest()}",')


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python -m agents.references --write")
    write()
