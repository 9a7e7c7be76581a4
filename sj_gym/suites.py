"""Frozen, versioned benchmark suites: named lists of episodes (env id, keyword overrides, seed) shipped as data.

A suite file ``sj_gym/suite_data/<name>-v<version>.json`` is part of the benchmark's
definition: every controller runs on exactly its episodes, and its SHA-256 is pinned (``pins.json``, read into
:data:`SUITES`), so a changed file fails to load (and the tests) until it is given a new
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

Every suite is one entry of :data:`SUITE_SPECS` (:func:`register_suite`: its name, version, group and the
function that builds its episodes); its pins (the version and the file's SHA-256) are data, in
``suite_data/pins.json``. One command regenerates a suite and rewrites every pin:
``python -m agents.benchmark.shipped_scores --write [NAME ...]`` (only for a new version: a frozen file never changes).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass, field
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

PINS = DATA / "pins.json"  # name -> version and the file's SHA-256 (the shipped scores pin theirs in agents)
FAULT_SUITES = ("jet-damage", "array-failure")
# the multi-episode in-distribution suites whose conditions validation_conditions() puts on validation episodes
VALIDATION_CONDITIONS = ("unknown-jets", "jet-damage", "array-failure", "noisy-sensors", "lagged-actuators")

# Out-of-distribution severity ladders: each level a suite of the shared jets, beyond every contender's training
# distribution (README, "Training distributions"); never in any training mix (their seeds are test seeds).
# ladder -> (what varies, unit, the training distribution's most severe value, the three levels); COUNTERPART: the
# in-distribution suite each ladder's level 1 is compared with (how gracefully a controller degrades)
LADDERS: dict[str, tuple[str, str, float, tuple[float, ...]]] = {
    "noise": ("rate-gyro noise sigma", "deg/s", GYRO_NOISE_SIGMA, (0.06, 0.12, 0.24)),
    "lag": ("actuator lag tau", "s", JET_LAG_TAU, (0.1, 0.2, 0.4)),
    "loss": ("arrays losing 80-90 % of their effectiveness", "arrays", 2, (2, 3, 4)),
    "failures": ("arrays dead or stuck", "arrays", 1, (2, 3, 4)),
    "jets": ("theta1* scale (theta2* scaled by its inverse square root)", "x", 1.0, (1.5, 2.0, 3.0)),
    "disturbance": ("disturbance amplitude k3* scale", "x", 1.0, (3.0, 6.0, 10.0)),
}
COUNTERPART = {"noise": "noisy-sensors", "lag": "lagged-actuators", "loss": "jet-damage", "failures": "array-failure",
               "jets": "unknown-jets", "disturbance": "unknown-jets"}  # fmt: skip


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
    if name not in SUITE_SPECS:
        raise SJGymValueError(f"suite: expected one of {list(SUITE_SPECS)} or 'all', got {name!r}")
    if name not in SUITES:
        raise SJGymValueError(
            f"suite {name}: not pinned in {PINS.name} (write it: python -m agents.benchmark.shipped_scores --write {name})"
        )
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
    groups = {"all": group("in"), "ood": group("ood"), "everything": tuple(SUITE_SPECS)}
    names: list[str] = []
    for item in (x.strip() for x in spec.split(",") if x.strip()):
        for n in groups.get(item, (item,)):
            if n not in SUITE_SPECS:
                raise SJGymValueError(
                    f"--suite: expected 'all', 'ood', 'everything' or names from {list(SUITE_SPECS)}, got {n!r}"
                )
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


def validation_conditions(n: int = N_VALIDATION) -> dict[str, Suite]:
    """The validation episodes under each multi-episode in-distribution suite's condition, keyed by that suite's
    name: clean (``unknown-jets``), the two fault suites' faults (drawn by the suites' own builders from a stream of
    ``VALIDATION_SEED_BASE``, not the test suites'), gyro noise and actuator lag. For choosing what to train or
    select on validation episodes without touching a test episode (``benchmarks/probe_validation_tradeoff.py``)."""
    draws, out = Draws(VALIDATION_SEED_BASE, n), {}  # validation_suite(n)'s jets, and fault streams of its base
    for name in VALIDATION_CONDITIONS:
        _, episodes = SUITE_SPECS[name].build(draws)
        eps = tuple(Episode(e["env_id"], e["seed"], e["overrides"]) for e in episodes)
        out[name] = Suite(
            f"validation:{name}", 1, f"{n} validation episodes (seeds {VALIDATION_SEED_BASE} + i), {name}'s condition", eps
        )
    return out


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


class Draws:
    """What the suites share, drawn once per generation in a fixed order: the unknown jets, and two fault streams
    (spawn key 1: the in-distribution fault suites', 2: the ladders'), consumed by the builders in registry order."""

    def __init__(self, base: int = TEST_SEED_BASE, n: int = N_UNKNOWN_JETS) -> None:
        self.jets = _unknown_jets(n, base)
        self.faults = np.random.default_rng(np.random.SeedSequence(base, spawn_key=(1,)))
        self.ood_faults = np.random.default_rng(np.random.SeedSequence(base, spawn_key=(2,)))


Build = Callable[[Draws], tuple[str, list[dict[str, Any]]]]  # draws -> (description, episodes)


@dataclass(frozen=True)
class SuiteSpec:
    """One registered suite: ``build`` returns its description and episodes from the shared draws; ``group`` is
    ``"in"`` (in distribution) or ``"ood"`` (a severity ladder's level, ``severity`` in the ladder's unit)."""

    name: str
    version: int
    group: str
    build: Build = field(repr=False)
    ladder: str | None = None
    severity: float | None = None


SUITE_SPECS: dict[str, SuiteSpec] = {}
SUITES: dict[str, tuple[int, str]] = {}  # name -> (version, SHA-256 of its file): the registered suites' pins


def read_pins() -> dict[str, dict[str, Any]]:
    return json.loads(PINS.read_text()) if PINS.is_file() else {}


def register_suite(spec: SuiteSpec) -> SuiteSpec:
    """Add a suite to :data:`SUITE_SPECS` (and, once pinned in ``pins.json`` at its version, to :data:`SUITES`)."""
    if spec.group not in ("in", "ood"):
        raise SJGymValueError(f"register_suite: group expected 'in' or 'ood', got {spec.group!r}")
    if spec.name in SUITE_SPECS or spec.name in ("all", "ood", "everything"):
        raise SJGymValueError(f"register_suite: {spec.name!r} is already a suite or a group")
    SUITE_SPECS[spec.name] = spec
    pin = read_pins().get(spec.name)
    if pin is not None and pin["version"] == spec.version:
        SUITES[spec.name] = (spec.version, pin["sha256"])
    return spec


def unregister_suite(name: str) -> None:
    """Remove a suite (a test's toy entry)."""
    SUITE_SPECS.pop(name)
    SUITES.pop(name, None)


def group(name: str) -> tuple[str, ...]:
    """The registered suites of a group (``"in"`` or ``"ood"``), in registry order."""
    return tuple(n for n, sp in SUITE_SPECS.items() if sp.group == name)


def _static(description: str, env_id: str) -> Build:
    paper_seed = TEST_SEED_BASE + 500_000
    return lambda draws: (description, [{"env_id": env_id, "seed": paper_seed, "overrides": {}}])


def _damage(draws: Draws) -> tuple[str, list[dict[str, Any]]]:
    rng, extra = draws.faults, []
    for _ in draws.jets:
        n_hit = int(rng.integers(1, 3))
        arrays = sorted(rng.choice(N_ARRAYS, n_hit, replace=False).tolist())
        t = round(float(rng.uniform(20.0, 60.0)), 2)
        extra.append({"faults": [
            {"kind": "loss", "array": a, "time": t, "value": round(1 - float(rng.uniform(0.2, 0.7)), 4)} for a in arrays
        ]})  # fmt: skip
    return "unknown-jets, and one or two arrays lose 20-70 % of their effectiveness at one time in [20, 60] s.", _with(
        draws.jets, extra
    )


def _failure(draws: Draws) -> tuple[str, list[dict[str, Any]]]:
    rng, extra = draws.faults, []
    for _ in draws.jets:
        kind = ["dead", "stuck"][int(rng.integers(0, 2))]
        extra.append(
            {
                "faults": [
                    {"kind": kind, "array": int(rng.integers(0, N_ARRAYS)), "time": round(float(rng.uniform(20.0, 60.0)), 2)}
                ]
            }
        )
    return "unknown-jets, and one array goes dead or sticks (frozen at its deflection) at a time in [20, 60] s.", _with(
        draws.jets, extra
    )


def _level(ladder: str, sev: float) -> Build:
    """A severity ladder's level on the shared jets (its faults from the ladders' stream)."""
    what, unit, trained, _ = LADDERS[ladder]

    def build(draws: Draws) -> tuple[str, list[dict[str, Any]]]:
        rng, extra = draws.ood_faults, []
        for ep in draws.jets:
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
                        {"kind": "loss", "array": a, "time": t, "value": round(float(rng.uniform(0.1, 0.2)), 4)} for a in arrays
                    ]
                else:
                    faults = [{"kind": ["dead", "stuck"][int(rng.integers(0, 2))], "array": a, "time": t} for a in arrays]
                extra.append({"faults": faults})
            elif ladder == "jets":
                extra.append({"theta1": [sev * v for v in o["theta1"]], "theta2": [v / sev**0.5 for v in o["theta2"]]})
            else:
                extra.append({"k3": [sev * v for v in o["k3"]]})
        desc = f"out of distribution: unknown-jets with {what} = {sev:g} {unit} (training: at most {trained:g})."
        return desc, _with(draws.jets, extra)

    return build


def generate(names: tuple[str, ...] = ()) -> dict[str, dict[str, Any]]:
    """Every registered suite's content (what :func:`write` freezes), or those of ``names``. Every builder runs, in
    registry order, so a suite's draws never depend on which are asked for."""
    draws, out = Draws(), {}
    for name, spec in SUITE_SPECS.items():
        description, episodes = spec.build(draws)
        if names and name not in names:
            continue
        content: dict[str, Any] = {"name": name, "version": spec.version, "description": description}
        if spec.group == "ood":
            content.update(ladder=spec.ladder, severity=float(spec.severity))
        out[name] = {**content, "episodes": episodes}
    return out


def _serialize(content: dict[str, Any]) -> bytes:
    """JSON with one episode per line (diffs of a new version read episode by episode)."""
    head = {k: v for k, v in content.items() if k != "episodes"}
    lines = ",\n".join("  " + json.dumps(e) for e in content["episodes"])
    return (json.dumps(head)[:-1] + ', "episodes": [\n' + lines + "\n]}\n").encode()


def write(only: tuple[str, ...] = (), force: bool = False) -> dict[str, str]:
    """Write the suite files of ``only`` (default: every registered suite) and their pins' SHA-256 in ``pins.json``;
    an existing file of the same version must not change (unless ``force``). Returns name -> the new SHA-256."""
    DATA.mkdir(exist_ok=True)
    written = {}
    for name, content in generate(only).items():
        path = suite_path(name, content["version"])
        raw = _serialize(content)
        if path.exists() and path.read_bytes() != raw and not force:
            raise SJGymValueError(f"{path.name} exists with other content: a frozen suite needs a new version")
        path.write_bytes(raw)
        written[name] = hashlib.sha256(raw).hexdigest()
    pins = read_pins()
    for name, digest in written.items():
        pins[name] = {"version": SUITE_SPECS[name].version, "sha256": digest}
        SUITES[name] = (SUITE_SPECS[name].version, digest)
    write_pins(pins)
    return written


def write_pins(pins: dict[str, dict[str, Any]]) -> None:
    """``pins.json``, whole or not at all."""
    tmp = PINS.with_name(f".{PINS.name}.tmp")
    tmp.write_text(json.dumps(pins, indent=1) + "\n")
    tmp.replace(PINS)


# ---- the registry: every suite, in the order their draws are made
for _name, _desc, _env in (
    ("paper", "Sec. VII.A: Table 2 jets, no disturbance, Eq. 36, the paper's initial states.", "sj_gym/SyntheticJet-v0"),
    ("paper-disturbed", "Sec. VII.B: as Sec. VII.A plus the disturbances of Table 3.", "sj_gym/SyntheticJetDisturbed-v0"),
):
    register_suite(SuiteSpec(_name, 1, "in", _static(_desc, _env)))
register_suite(SuiteSpec("unknown-jets", 1, "in", lambda d: (
    f"{N_UNKNOWN_JETS} draws of SyntheticJetRandomized-v0 (jets, k3*, x(0), x_m(0)), seeds {TEST_SEED_BASE}+i.", d.jets
)))  # fmt: skip
register_suite(SuiteSpec("jet-damage", 1, "in", _damage))
register_suite(SuiteSpec("array-failure", 1, "in", _failure))
register_suite(SuiteSpec("noisy-sensors", 1, "in", lambda d: (
    f"unknown-jets with rate-gyro noise sigma = {GYRO_NOISE_SIGMA} deg/s per axis (MEMS class).",
    _with(d.jets, [{"sensor_noise": GYRO_NOISE_SIGMA}] * len(d.jets)),
)))  # fmt: skip
register_suite(SuiteSpec("lagged-actuators", 1, "in", lambda d: (
    f"unknown-jets with a first-order actuator lag tau = {JET_LAG_TAU} s on every array.",
    _with(d.jets, [{"actuator_lag": JET_LAG_TAU}] * len(d.jets)),
)))  # fmt: skip
for _ladder, (*_, _levels) in LADDERS.items():
    for _i, _sev in enumerate(_levels, start=1):
        register_suite(SuiteSpec(f"ood-{_ladder}-{_i}", 1, "ood", _level(_ladder, _sev), _ladder, float(_sev)))
IN_DISTRIBUTION = group("in")  # the built-in suites (a suite registered later is in its group's group())
OOD_SUITES = group("ood")
