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
``MAX_TRAIN_SEED = 10**8`` and derives every seed it uses (training envs, comparison
episodes) as ``seed + offset`` with offsets below 10**8, so no training run ever sees a test
episode. Model selection uses the validation episodes (:func:`validation_suite`, seeds
``VALIDATION_SEED_BASE + i = 3 * 10**8 + i``); offline datasets use ``2 * 10**8 + i``
(:mod:`agents.learning.datasets`).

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
VALIDATION_SEED_BASE = 3 * 10**8  # model selection: randomized episodes at these seeds, disjoint from every suite
N_VALIDATION = 5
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
IN_DISTRIBUTION = tuple(SUITES)  # the suites above; the out-of-distribution ladders follow (OOD_SUITES)
SUITES.update(
    {
        "ood-noise-1": (1, "95778c6efef47e3a5e5933a802ba63c6379dd1e4a3aa3e87737e45235165f10b"),
        "ood-noise-2": (1, "556a6d1e165a7a8fadaa4f5582fda929d987611b1a89139e07ece5b7c365cea2"),
        "ood-noise-3": (1, "447156c255acb611abb0d271d84e16279aeccbe5bad49313aa7d8287fa502686"),
        "ood-lag-1": (1, "8239be68a2566892958da3abe2f65bb8f0e7f06ecbaaeb621bc9a99ac9bfdbe0"),
        "ood-lag-2": (1, "8d707bdc4ac2d1f3e211cb95d9de6e75f6ca5fc37b55c14a2eebef1f107a7b36"),
        "ood-lag-3": (1, "e990f71be8383109553beea56840009be802dc523dfbf2caef3dc9bd52bbd607"),
        "ood-loss-1": (1, "d7c653c542053905f258adcf76d525dc0e175c3b452524fb388d6c746845ed2b"),
        "ood-loss-2": (1, "e14ff32c6139abb794f09c518f7100811ce5f0137f145a6a069a33c7fb1116c2"),
        "ood-loss-3": (1, "709d039cb8c1f2972c98e9c60aad90569009adb08e21f25a6784b40c13d8c241"),
        "ood-failures-1": (1, "bf449f88ea9bca76b313fb77bca265287c6eb08f214acc1da6d852bd4d0ae641"),
        "ood-failures-2": (1, "8fb5d2f3e42449350c73fe623a9f72e21bff06d526d6782242e1b9df6cff74cf"),
        "ood-failures-3": (1, "1ba43461ae0b9d85d78e3d63b22eef74c15535c57d2ca75dafcabd14769da530"),
        "ood-jets-1": (1, "967ae2f952943e85c3c70dd34ef94a1df83ab06d246059c6a1e05b12ed5d98b2"),
        "ood-jets-2": (1, "89103870b2a50a908b8865bf68f29d9b0a0712face70b39dff44d12b2d60df53"),
        "ood-jets-3": (1, "95213a22ce6a9b5a50342ced46e2fd159538286a54333204ab1276c5ed2d012d"),
        "ood-disturbance-1": (1, "7dd7fc41180fc6cb45a443a1f8fbd165eb58160489c914013ccd6e8daec09b75"),
        "ood-disturbance-2": (1, "4243421d7e5b79cb1d51f898ae12dd5f962d2b832677067b67ec7da3af5c8b56"),
        "ood-disturbance-3": (1, "3be393198cf45f1471c4ee1783209ea5f8d7154c070c6e10a3e745e1cf296a34"),
    }
)
FAULT_SUITES = ("jet-damage", "array-failure")

# Out-of-distribution severity ladders: each level a suite of the shared jets, beyond every contender's training
# distribution (README, "Training distributions"); never in any training mix (their seeds are test seeds).
# ladder -> (what varies, unit, the training distribution's most severe value, the three levels)
LADDERS: dict[str, tuple[str, str, float, tuple[float, ...]]] = {
    "noise": ("rate-gyro noise sigma", "deg/s", GYRO_NOISE_SIGMA, (0.06, 0.12, 0.24)),
    "lag": ("actuator lag tau", "s", JET_LAG_TAU, (0.1, 0.2, 0.4)),
    "loss": ("arrays losing 80-90 % of their effectiveness", "arrays", 2, (2, 3, 4)),
    "failures": ("arrays dead or stuck", "arrays", 1, (2, 3, 4)),
    "jets": ("theta1* scale (theta2* scaled by its inverse square root)", "x", 1.0, (1.5, 2.0, 3.0)),
    "disturbance": ("disturbance amplitude k3* scale", "x", 1.0, (3.0, 6.0, 10.0)),
}
OOD_SUITES = tuple(f"ood-{ladder}-{level}" for ladder in LADDERS for level in (1, 2, 3))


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
    ladder: str | None = None  # an out-of-distribution suite: its severity ladder (LADDERS) ...
    severity: float | None = None  # ... and the level's value, in the ladder's unit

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
    return Suite(data["name"], int(data["version"]), data["description"], episodes, data.get("ladder"), data.get("severity"))


def suite_names(spec: str) -> list[str]:
    """``"all"`` (the in-distribution suites), ``"ood"`` (the out-of-distribution ladders), ``"everything"``, or a
    comma-separated list of those groups and suite names."""
    groups = {"all": IN_DISTRIBUTION, "ood": OOD_SUITES, "everything": tuple(SUITES)}
    names: list[str] = []
    for item in (x.strip() for x in spec.split(",") if x.strip()):
        for n in groups.get(item, (item,)):
            if n not in SUITES:
                raise SJGymValueError(f"--suite: expected 'all', 'ood', 'everything' or names from {list(SUITES)}, got {n!r}")
            if n not in names:
                names.append(n)
    if not names:
        raise SJGymValueError("--suite: expected at least one suite name")
    return names


# --------------------------------------------------------------------------- generation (once per version)


def validation_suite(n: int = N_VALIDATION, overrides: dict[str, Any] | None = None) -> Suite:
    """The validation episodes that select a training run's best model: draws of SyntheticJetRandomized-v0 at seeds
    ``VALIDATION_SEED_BASE + i`` (jets, k3*, x(0), x_m(0) written out, as in unknown-jets), with the run's env
    ``overrides``. Disjoint from training seeds (below ``MAX_TRAIN_SEED``) and from every suite (``TEST_SEED_BASE``
    and above); never a test episode, the deterministic ``paper`` episodes included."""
    eps = tuple(
        Episode(e["env_id"], e["seed"], {**e["overrides"], **(overrides or {})}) for e in _unknown_jets(n, VALIDATION_SEED_BASE)
    )
    return Suite("validation", 1, f"{n} randomized episodes at seeds {VALIDATION_SEED_BASE} + i", eps)


def _unknown_jets(n: int, base: int = TEST_SEED_BASE) -> list[dict[str, Any]]:
    """Episodes of SyntheticJetRandomized-v0 reset with seeds base + i (TEST_SEED_BASE: the suites'), written out."""
    import sj_gym

    env = sj_gym.make("sj_gym/SyntheticJetRandomized-v0").unwrapped
    out = []
    for i in range(n):
        seed = base + i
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
    out = {name: {"name": name, "version": SUITES[name][0], "description": d, "episodes": eps} for name, (d, eps) in desc.items()}
    for name, content in _ood(jets).items():
        out[name] = {"name": name, "version": SUITES.get(name, (1, ""))[0], **content}
    return out


def _ood(jets: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """The severity ladders (LADDERS) on the shared jets; faults from their own stream (spawn key 2)."""
    rng = np.random.default_rng(np.random.SeedSequence(TEST_SEED_BASE, spawn_key=(2,)))
    out: dict[str, dict[str, Any]] = {}
    for ladder, (what, unit, trained, levels) in LADDERS.items():
        for level, sev in enumerate(levels, start=1):
            extra: list[dict[str, Any]] = []
            for ep in jets:
                o = ep["overrides"]
                if ladder == "noise":
                    extra.append({"sensor_noise": sev})
                elif ladder == "lag":
                    extra.append({"actuator_lag": sev})
                elif ladder in ("loss", "failures"):
                    arrays = sorted(rng.choice(N_ARRAYS, int(sev), replace=False).tolist())
                    t = round(float(rng.uniform(20.0, 60.0)), 2)
                    if ladder == "loss":
                        faults = [
                            {"kind": "loss", "array": a, "time": t, "value": round(float(rng.uniform(0.1, 0.2)), 4)}
                            for a in arrays
                        ]
                    else:
                        faults = [{"kind": ["dead", "stuck"][int(rng.integers(0, 2))], "array": a, "time": t} for a in arrays]
                    extra.append({"faults": faults})
                elif ladder == "jets":
                    extra.append({"theta1": [sev * v for v in o["theta1"]], "theta2": [v / sev**0.5 for v in o["theta2"]]})
                else:
                    extra.append({"k3": [sev * v for v in o["k3"]]})
            out[f"ood-{ladder}-{level}"] = {
                "description": f"out of distribution: unknown-jets with {what} = {sev:g} {unit} (training: at most {trained:g}).",
                "ladder": ladder,
                "severity": float(sev),
                "episodes": _with(jets, extra),
            }
    return out


def _serialize(content: dict[str, Any]) -> bytes:
    """JSON with one episode per line (diffs of a new version read episode by episode)."""
    head = {k: v for k, v in content.items() if k != "episodes"}
    lines = ",\n".join("  " + json.dumps(e) for e in content["episodes"])
    return (json.dumps(head)[:-1] + ', "episodes": [\n' + lines + "\n]}\n").encode()


def write(force: bool = False, only: tuple[str, ...] = ()) -> None:
    """Write every suite file; an existing file of the same version must not change (unless ``force``)."""
    DATA.mkdir(exist_ok=True)
    for name, content in generate().items():
        if only and name not in only:
            continue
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
