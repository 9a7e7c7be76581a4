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
REFERENCES.update({  # the out-of-distribution ladders
    "ood-noise-1": "d6d3fff610a9f6537b256ac79eb2df2ba19ac065e8e5d22541794c368280b8c0",
    "ood-noise-2": "c5a8bbe3f79f4b4ad87ca391028da2e2d75c1a893749a5e0ba662efca0324bd2",
    "ood-noise-3": "54d917a0e65a9943a9f94b62cdef8bf155d1a68a6fea9955e6fb90f370887433",
    "ood-lag-1": "140ff51dc7eea87aac223bb630661c72dad5b2d56d96976867f1b9502ec8bc9d",
    "ood-lag-2": "ee7ae3cb72cbd3eb45fe7c4c566048d8fd6932af5d335b2b02a3a19e5bcf2c46",
    "ood-lag-3": "ecffa6eb8d7628d0ad6845a3ab710dd00bd7d26cb308b87f7ce0336c9adec707",
    "ood-loss-1": "4cb98709b21599ce9f25357348bfdc6934c73c827441e4bf29fc52f3d50aa005",
    "ood-loss-2": "d835a02e73e6d5ae9cb7649e908fa4b76d2516023aeeea8943f2a7994350c651",
    "ood-loss-3": "a79851e5ece7353837bf7e54f5e7bde32f4f2b9ce3a1405e8facacce57cc71d4",
    "ood-failures-1": "b9a1a33947e010dc232deabcae1cee1a909fb2a1755817af16d19b913861ef51",
    "ood-failures-2": "d8404ce4ed90120d29746f43e82327a19c15c6de36fac0c522bc7e23d02d4176",
    "ood-failures-3": "95dd54c565ab39ccfeeac854ec17993934fb6d3128428ccc0603bbb097a3fb48",
    "ood-jets-1": "6198e14aa4c16a456f549548763c8855dcd59748801c83c1bc03b8b65a93821b",
    "ood-jets-2": "745bebd67b20dd38eb49efc4d63fce16d2f1e0b046e592a73afdaca2a3b5e73e",
    "ood-jets-3": "db1dbf83d4bf5c4d927e806bbe338ce8ff1fbbfd61735e51c2974ff4bb930d55",
    "ood-disturbance-1": "746c5fd19c78c7434281a52530fdc6d2faabd24d28fee54393f2b1fb19d0b63c",
    "ood-disturbance-2": "4b47d7052311ad2720fdd5607fa77e92dd1f2e2307b62302342d0eca41984a5d",
    "ood-disturbance-3": "c98709ef2e03899e0bae0bff0078d153b2f56e2c8d676133c134dd28bb680ff0",
})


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
    for name in names or list(SUITES):
        raw = _serialize(name, compute(name))
        reference_path(name).write_bytes(raw)
        print(f'    "{name}": "{hashlib.sha256(raw).hexdigest()}",')


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python -m agents.references --write")
    write()
