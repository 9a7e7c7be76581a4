"""Shipped reference scores: the adaptive inverse's per-episode metrics on every suite, as data beside the suite.

A leaderboard is paired against the paper's controller (:data:`agents.benchmark.statistics.BASELINE`). These files let a
leaderboard of third-party controllers alone compute its paired ratios without running it, with the same result as
a run that includes ``adaptive-inverse`` (the records are the same numbers, JSON round-trips floats exactly).

``sj_gym/suite_data/<suite>-v<version>.adaptive-inverse.json`` holds the records of
:func:`agents.benchmark.runner.run_suite_batched` without their wall times; its SHA-256 is pinned in :data:`REFERENCES`
like the suite's, and ``tests/test_references.py`` recomputes every file and compares every metric (<= 1e-9
relative), so they cannot drift from the code. Regenerate after a change of the numerics (a new version of a suite
or of the kernel): ``python -m agents.benchmark.references --write`` (prints the new pins for :data:`REFERENCES`).
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

from agents.config import CLIError
from sj_gym.suites import DATA, SUITES, load_suite

BASELINE_NAME = "adaptive-inverse"
VOLATILE = ("wall_s",)  # fields that measure the machine, not the controller: not shipped

# suite name -> SHA-256 of its reference file (for the suite's pinned version)
REFERENCES: dict[str, str] = {
    "paper": "00718389535b2db7ec5ead3d2fb96062e99388751dbd655b40af15b590848e45",
    "paper-disturbed": "6b8655b0187606a7bdf3c538a4030bbca28cdb04837d68df582eceb583281adf",
    "unknown-jets": "9c39485e7e8f1e54a415b3bf7771e63079e6d7202acc94c0fc935e23849a5d6b",
    "jet-damage": "7b6f719a606ea2df189a6cce7eb1658f37918588c88e5ee658ff81ce73f18c23",
    "array-failure": "60dabe0e79c1cbb2ef77c6eef360e9e95a69744d74c4f977492306e26ac453b5",
    "noisy-sensors": "7a6abe42144519c39bbb9035a2395cf607f2c5fcfee415b0e5f37f292690f51d",
    "lagged-actuators": "f980838dddd1718775e99eb4ae989e6494964f1488395748fd44ffc247611ab4",
}
REFERENCES.update({  # the out-of-distribution ladders
    "ood-noise-1": "d471977b62c8bbb900227173cc4e8894dd25893d29112a5bfc90d6f89e9a6812",
    "ood-noise-2": "dceb121cc13e2bdc3cf6c8beb0db7e31ecd744acf9baa4876eb18afd28c568f5",
    "ood-noise-3": "653ca9dc6960d19625dc14f39c5d5a2f643593bf54ba878c744ad9a15a73dc5d",
    "ood-lag-1": "ca338e90b309c2f081591c690aebeaf592845f6513c4ff64a674ac11e8e279dc",
    "ood-lag-2": "3a40d485d923f7a4cba4ec928a4830190dc0c66545b14d0a2db08f851b14099e",
    "ood-lag-3": "2fa5db953d1ed06768b716f6091f2711180e4022a375a338563e1b741518b28c",
    "ood-loss-1": "550a37446fe3bf166298cc60a14bccd3f5b82472982bc76f779b9d7dd608c2b0",
    "ood-loss-2": "b2ab1474f3e23095559da92421dacea14f1465ac9656b3089db090b347261083",
    "ood-loss-3": "3bac08b43bea568db1e36cca6a189c041efdf994621d23fe20e255307aa53b60",
    "ood-failures-1": "7ab4d6899f55b93140200b853a9b0cb056bac1f8c924854443cbd74a04f1b2b8",
    "ood-failures-2": "faf4236b478c420b949c588fa217831f9348f80a9f1fe51cd1551d86133a5196",
    "ood-failures-3": "b4de12d8a0784e38de593c1a8d1c888793570320465a8b5a21f18eaaaee05412",
    "ood-jets-1": "53c664fa4e5fcd7a5c5fba947330d29e792479bd0332ae22596409abd1da6ecd",
    "ood-jets-2": "856d8df8cc6aef400b4d9afcd423424f9c3f26f90a6f9d15085cf36ce67ad81a",
    "ood-jets-3": "daa9dc808de516c490813462305d4e2c1e363afc24b43df1c6c137e9b99f0466",
    "ood-disturbance-1": "f4aa7f8ea9633b9170031faa8c898395a6322247baee71708de53d66561edcbe",
    "ood-disturbance-2": "5b8dc629dcf918fe7f9cf0c16c2c3d8fc0b5412cc217f88d85d1045d88c3ab16",
    "ood-disturbance-3": "f5d695cde8e788800bc67c3da030879ca8d05e1cd2e8c76c495c6ba2d0211bdf",
})


class ReferenceError(CLIError):
    """A reference file that is missing or does not match its pin."""


def reference_path(name: str) -> Path:
    version = SUITES[name][0]
    return DATA / f"{name}-v{version}.{BASELINE_NAME}.json"


def compute(name: str) -> list[dict[str, Any]]:
    """The adaptive inverse's records on suite ``name``, as the benchmark computes them (one batch)."""
    from agents.benchmark.runner import ControllerSpec, run_suite_batched

    res = run_suite_batched(load_suite(name), [ControllerSpec(BASELINE_NAME, (BASELINE_NAME,))])
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in res.records]


def _serialize(name: str, records: list[dict[str, Any]]) -> bytes:
    suite = load_suite(name)
    head = {"suite": suite.id, "controller": BASELINE_NAME, "regenerate": "python -m agents.benchmark.references --write"}
    lines = ",\n".join("  " + json.dumps(r, sort_keys=True) for r in records)
    return (json.dumps(head)[:-1] + ', "records": [\n' + lines + "\n]}\n").encode()


def load(name: str) -> list[dict[str, Any]]:
    """The shipped records of suite ``name``, checked against their pin."""
    if name not in REFERENCES:
        raise ReferenceError(f"reference: expected a suite from {list(REFERENCES)}, got {name!r}")
    path = reference_path(name)
    if not path.is_file():
        raise ReferenceError(f"reference: {path.name} is missing (regenerate: python -m agents.benchmark.references --write)")
    raw = path.read_bytes()
    actual = hashlib.sha256(raw).hexdigest()
    if actual != REFERENCES[name]:
        raise ReferenceError(
            f"reference {path.name}: SHA-256 {actual}, expected {REFERENCES[name] or '(no pin)'}; "
            "regenerate with python -m agents.benchmark.references --write and pin the printed digests"
        )
    return json.loads(raw)["records"]


ENVIRONMENT = DATA / "references.numeric-env.json"  # where the shipped records were computed (sj_gym.numeric_env)


def pinned_environment() -> dict[str, Any]:
    """The numeric environment the shipped records were computed in."""
    return json.loads(ENVIRONMENT.read_text())


def write(names: list[str] | None = None) -> None:
    from sj_gym.numeric_env import numeric_environment

    ENVIRONMENT.write_text(json.dumps(numeric_environment(), indent=1) + "\n")
    for name in names or list(SUITES):
        raw = _serialize(name, compute(name))
        reference_path(name).write_bytes(raw)
        print(f'    "{name}": "{hashlib.sha256(raw).hexdigest()}",')


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python -m agents.benchmark.references --write")
    write()
