"""Frozen, versioned benchmark suites: named lists of episodes (env id, keyword overrides, seed) shipped as data.

A suite file ``sj_gym/suite_data/<name>-v<version>.json`` is part of the benchmark's
definition: every controller runs on exactly its episodes, and its SHA-256 is pinned in
:data:`SUITES`, so a changed file fails to load (and the tests) until it is given a new
version. Each episode carries its jets, disturbance amplitudes, initial states and
faults explicitly, so it stays the same whatever later changes the randomized env's
sampler; ``seed`` seeds the env's reset (the sensor noise stream).

Train/test split: the unknown jets were drawn by ``SyntheticJetRandomized-v0`` reset with
seeds ``TEST_SEED_BASE + i`` (``TEST_SEED_BASE = 10**9``); faults by a generator seeded
with a second stream above that base. ``train.py`` accepts only seeds below
``MAX_TRAIN_SEED = 10**8`` and derives every seed it uses (training envs, evaluation env,
comparison episodes) as ``seed + offset`` with offsets below 10**8, so no training run
ever sees a test episode.

Regenerate (only for a new version): ``python -m sj_gym.suites --write``.
"""

from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sj_gym._validation import SJGymValueError
from sj_gym.model import GYRO_NOISE_SIGMA, JET_LAG_TAU, N_ARRAYS

DATA = Path(__file__).resolve().parent / "suite_data"
TEST_SEED_BASE = 10**9
MAX_TRAIN_SEED = 10**8
N_UNKNOWN_JETS = 50

# name -> (version, SHA-256 of the file): pinned, so that a changed episode list is a new version.
SUITES: dict[str, tuple[int, str]] = {
    "paper": (1, "35ed7be42ed3616af3e190ae68cc009085ff806fd175bbfac6f2341be063fb2d"),
    "paper-disturbed": (1, "12f803269844052789a7828f3fea7e5858ee3d939218cef0c19b85f661c5812e"),
    "unknown-jets": (1, "f0e80b1af853c942c774e2e8a655a6c55506e0fddd68b392b98cd8f2f1df5953"),
    "jet-damage": (1, "0ae2b866bdb5ab639944a70b0836948acd680a43060e0548199d45a8c7bf74fb"),
    "array-failure": (1, "f352fa333a5aaf92fe896cca768b5572549710da47ec69278470f2e58428f949"),
    "noisy-sensors": (1, "8fa614467ecbc2d5c6e5947105096990bdc889c499a2817ee3cede8139c0da63"),
    "lagged-actuators": (1, "58dae6a611c283ecccd776489dc5da3849cff0883a69f3b0204c0cba403f3f3b"),
}
FAULT_SUITES = ("jet-damage", "array-failure")


@dataclass(frozen=True)
class Episode:
    """One benchmark episode: ``sj_gym.make(env_id, **overrides)`` reset with ``seed``."""

    env_id: str
    seed: int
    overrides: dict[str, Any]

    def make_env(self) -> Any:
        import sj_gym

        return sj_gym.make(self.env_id, **self.overrides)

    @property
    def fault_time(self) -> float | None:
        """The first fault's time (s), None if the episode has no fault."""
        faults = self.overrides.get("faults") or []
        return min(f["time"] for f in faults) if faults else None


@dataclass(frozen=True)
class Suite:
    name: str
    version: int
    description: str
    episodes: tuple[Episode, ...]

    @property
    def id(self) -> str:
        return f"{self.name}-v{self.version}"


def suite_path(name: str, version: int) -> Path:
    return DATA / f"{name}-v{version}.json"


def load_suite(name: str) -> Suite:
    """The suite ``name`` (current version), checked against its pinned SHA-256."""
    if name not in SUITES:
        raise SJGymValueError(f"suite: expected one of {list(SUITES)} or 'all', got {name!r}")
    version, digest = SUITES[name]
    path = suite_path(name, version)
    raw = path.read_bytes()
    actual = hashlib.sha256(raw).hexdigest()
    if actual != digest:
        raise SJGymValueError(
            f"suite {name}-v{version}: {path.name} has SHA-256 {actual}, expected {digest} "
            "(a frozen suite never changes: give the new episode list a new version)"
        )
    data = json.loads(raw)
    episodes = tuple(Episode(e["env_id"], int(e["seed"]), e["overrides"]) for e in data["episodes"])
    return Suite(data["name"], int(data["version"]), data["description"], episodes)


def suite_names(spec: str) -> list[str]:
    """``"all"`` or a comma-separated list of suite names."""
    names = list(SUITES) if spec == "all" else [s.strip() for s in spec.split(",") if s.strip()]
    for n in names:
        if n not in SUITES:
            raise SJGymValueError(f"--suite: expected 'all' or names from {list(SUITES)}, got {n!r}")
    if not names:
        raise SJGymValueError("--suite: expected at least one suite name")
    return names


# --------------------------------------------------------------------------- generation (once per version)


def _unknown_jets(n: int) -> list[dict[str, Any]]:
    """Episodes of SyntheticJetRandomized-v0 reset with seeds TEST_SEED_BASE + i, written out explicitly."""
    import sj_gym

    env = sj_gym.make("sj_gym/SyntheticJetRandomized-v0").unwrapped
    out = []
    for i in range(n):
        seed = TEST_SEED_BASE + i
        env.reset(seed=seed)
        tr = env.reveal_truth()
        x0 = env._w[:3].tolist()
        xm0 = env._w[3:6].tolist()
        overrides = {"theta1": tr.theta1.tolist(), "theta2": tr.theta2.tolist(), "k3": tr.k3.tolist(), "x0": x0, "xm0": xm0}
        out.append({"env_id": "sj_gym/SyntheticJetDisturbed-v0", "seed": seed, "overrides": overrides})
    return out


def _with(episodes: list[dict[str, Any]], extra: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{**e, "overrides": {**e["overrides"], **x}} for e, x in zip(episodes, extra, strict=True)]


def generate() -> dict[str, dict[str, Any]]:
    """Every suite's content (what ``--write`` freezes)."""
    jets = _unknown_jets(N_UNKNOWN_JETS)
    rng = np.random.default_rng(np.random.SeedSequence(TEST_SEED_BASE, spawn_key=(1,)))  # the fault stream
    damage, failure = [], []
    for _ in jets:
        n_hit = int(rng.integers(1, 3))
        arrays = sorted(rng.choice(N_ARRAYS, n_hit, replace=False).tolist())
        t = round(float(rng.uniform(20.0, 60.0)), 2)
        damage.append(
            {
                "faults": [
                    {"kind": "loss", "array": a, "time": t, "value": round(1 - float(rng.uniform(0.2, 0.7)), 4)} for a in arrays
                ]
            }
        )
    for _ in jets:
        kind = ["dead", "stuck"][int(rng.integers(0, 2))]
        failure.append(
            {
                "faults": [
                    {"kind": kind, "array": int(rng.integers(0, N_ARRAYS)), "time": round(float(rng.uniform(20.0, 60.0)), 2)}
                ]
            }
        )
    paper_seed = TEST_SEED_BASE + 500_000
    desc = {
        "paper": (
            "Sec. VII.A: Table 2 jets, no disturbance, Eq. 36, the paper's initial states.",
            [{"env_id": "sj_gym/SyntheticJet-v0", "seed": paper_seed, "overrides": {}}],
        ),
        "paper-disturbed": (
            "Sec. VII.B: as Sec. VII.A plus the disturbances of Table 3.",
            [{"env_id": "sj_gym/SyntheticJetDisturbed-v0", "seed": paper_seed, "overrides": {}}],
        ),
        "unknown-jets": (
            f"{N_UNKNOWN_JETS} draws of SyntheticJetRandomized-v0 (jets, k3*, x(0), x_m(0)), seeds {TEST_SEED_BASE}+i.",
            jets,
        ),
        "jet-damage": (
            "unknown-jets, and one or two arrays lose 20-70 % of their effectiveness at one time in [20, 60] s.",
            _with(jets, damage),
        ),
        "array-failure": (
            "unknown-jets, and one array goes dead or sticks (frozen at its deflection) at a time in [20, 60] s.",
            _with(jets, failure),
        ),
        "noisy-sensors": (
            f"unknown-jets with rate-gyro noise sigma = {GYRO_NOISE_SIGMA} deg/s per axis (MEMS class).",
            _with(jets, [{"sensor_noise": GYRO_NOISE_SIGMA}] * len(jets)),
        ),
        "lagged-actuators": (
            f"unknown-jets with a first-order actuator lag tau = {JET_LAG_TAU} s on every array.",
            _with(jets, [{"actuator_lag": JET_LAG_TAU}] * len(jets)),
        ),
    }
    return {
        name: {"name": name, "version": SUITES[name][0], "description": d, "episodes": eps} for name, (d, eps) in desc.items()
    }


def _serialize(content: dict[str, Any]) -> bytes:
    """JSON with one episode per line (diffs of a new version read episode by episode)."""
    head = {k: v for k, v in content.items() if k != "episodes"}
    lines = ",\n".join("  " + json.dumps(e) for e in content["episodes"])
    return (json.dumps(head)[:-1] + ', "episodes": [\n' + lines + "\n]}\n").encode()


def write(force: bool = False) -> None:
    """Write every suite file; an existing file of the same version must not change (unless ``force``)."""
    DATA.mkdir(exist_ok=True)
    for name, content in generate().items():
        path = suite_path(name, content["version"])
        raw = _serialize(content)
        if path.exists() and path.read_bytes() != raw and not force:
            raise SJGymValueError(f"{path.name} exists with other content: a frozen suite needs a new version")
        path.write_bytes(raw)
        print(f'    "{name}": ({content["version"]}, "{hashlib.sha256(raw).hexdigest()}"),')


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python -m sj_gym.suites --write")
    write()
