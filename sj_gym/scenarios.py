"""Scenarios: a truth, a prior, a reference and initial conditions, as one frozen object.

Variants are made with :func:`with_overrides` (or ``dataclasses.replace``), which is
what the envs' keyword arguments go through.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sj_gym._validation import MAX_TIME, SJGymTypeError, SJGymValueError, check_array, check_scalar, frozen_set
from sj_gym.model import (
    N_STATES,
    TABLE3_K3,
    Plant,
    Prior,
    Randomization,
    Reference,
    Truth,
    eq36_reference,
    make_reference,
    validate_truth_against_prior,
)

# Sec. VII.A initial conditions, deg/s.
PAPER_X0 = (0.05, 0.008, -0.5)
PAPER_XM0 = (0.06, 0.004, -0.3)


@dataclass(frozen=True, eq=False)
class Scenario:
    """Everything one env needs. ``truth`` is hidden from controllers; ``prior`` is public."""

    name: str
    truth: Truth = field(default_factory=Truth)
    prior: Prior = field(default_factory=Prior)
    reference: Reference = field(default_factory=eq36_reference)
    x0: np.ndarray = field(default_factory=lambda: np.array(PAPER_X0))
    xm0: np.ndarray = field(default_factory=lambda: np.array(PAPER_XM0))
    x_max: float = 10.0  # safe envelope |x_i| <= x_max deg/s; beyond it the episode terminates
    duration: float = 100.0  # s; the registered time limit is round(duration / dt) steps
    randomization: Randomization | None = None
    sensor_noise: np.ndarray = field(default_factory=lambda: np.zeros(N_STATES))  # rate-gyro sigma per axis, deg/s

    def __post_init__(self) -> None:
        frozen_set(self, "x0", check_array(self.x0, "x0", (N_STATES,)))
        frozen_set(self, "xm0", check_array(self.xm0, "xm0", (N_STATES,)))
        frozen_set(self, "x_max", check_scalar(self.x_max, "x_max", positive=True))
        frozen_set(self, "duration", check_scalar(self.duration, "duration", positive=True, max_abs=MAX_TIME))
        noise = self.sensor_noise
        noise = [noise] * N_STATES if np.ndim(noise) == 0 and not isinstance(noise, str) else noise
        frozen_set(self, "sensor_noise", check_array(noise, "sensor_noise", (N_STATES,), nonnegative=True))
        if not isinstance(self.reference, Reference):
            raise SJGymTypeError(f"reference: expected a Reference, got {type(self.reference).__name__}")
        if self.randomization is not None and not isinstance(self.randomization, Randomization):
            raise SJGymTypeError(
                f"randomization: expected a Randomization, a dict or None, got {type(self.randomization).__name__}"
            )
        validate_truth_against_prior(self.truth, self.prior)
        for name, val in (("x0", self.x0), ("xm0", self.xm0)):
            if np.any(np.abs(val) > self.x_max):
                raise SJGymValueError(f"{name}: expected |{name}| <= x_max = {self.x_max}, got {val.tolist()}")
        self._validate_randomization()
        self._validate_drift()

    def _validate_randomization(self) -> None:
        """Every draw must keep the prior valid (theta^a <= theta*) and start inside the envelope."""
        rz = self.randomization
        if rz is None:
            return
        t1_min, t2_min = rz.theta_lower_bounds()
        for name, low in (("theta1", t1_min), ("theta2", t2_min)):
            lower = getattr(self.prior, f"{name}_lower")
            if np.any(lower > low):
                raise SJGymValueError(
                    f"randomization: expected every draw of {name}* >= {name}_lower {lower.tolist()}, "
                    f"but the ranges allow {name}* = {low:.4g}"
                )
        for name in ("x0_halfwidth", "xm0_halfwidth"):
            if getattr(rz, name) > self.x_max:
                raise SJGymValueError(f"randomization.{name}: expected <= x_max = {self.x_max}, got {getattr(rz, name)}")

    def _validate_drift(self) -> None:
        """A drifting theta* must stay positive and above the prior's lower bound over the episode."""
        from sj_gym.dynamics import drift_factors, fault_schedule

        sched = fault_schedule(self.truth, self.duration)
        if not sched.has_drift:
            return
        times = np.concatenate([[0.0, self.duration], sched.drift_t0, sched.drift_t1])
        low = drift_factors(times, sched).min(axis=0)  # factors are piecewise linear in t: extremes at breakpoints
        t_min = self.randomization.theta_lower_bounds() if self.randomization is not None else None
        for q, name in enumerate(("theta1", "theta2")):
            base = getattr(self.truth, name) if t_min is None else np.full(6, t_min[q])
            lower = getattr(self.prior, f"{name}_lower")
            if np.any(low[q] <= 0) or np.any(base * low[q] < lower):
                raise SJGymValueError(
                    f"faults: a drift takes {name}* to {(base * low[q]).round(4).tolist()}, expected > 0 and >= "
                    f"{name}_lower {lower.tolist()} over the episode"
                )

    def public(self) -> ScenarioInfo:
        """What may be shown to anyone (controllers included): everything but the truth."""
        return ScenarioInfo(
            name=self.name,
            prior=self.prior,
            reference=self.reference,
            x0=self.x0,
            xm0=self.xm0,
            x_max=self.x_max,
            duration=self.duration,
            randomization=self.randomization,
            sensor_noise=self.sensor_noise,
        )

    dt = property(lambda self: _dt(self))
    max_episode_steps = property(lambda self: _max_episode_steps(self))


def _dt(sc: Scenario | ScenarioInfo) -> float:
    return sc.prior.dt


def _max_episode_steps(sc: Scenario | ScenarioInfo) -> int:
    """The registered time limit: round(duration / dt) steps."""
    return max(1, round(sc.duration / sc.prior.dt))


@dataclass(frozen=True, eq=False)
class ScenarioInfo:
    """The public part of a :class:`Scenario` (``env.unwrapped.scenario``): no truth, no faults, no lag."""

    name: str
    prior: Prior
    reference: Reference
    x0: np.ndarray
    xm0: np.ndarray
    x_max: float
    duration: float
    randomization: Randomization | None
    sensor_noise: np.ndarray

    dt = property(lambda self: _dt(self))
    max_episode_steps = property(lambda self: _max_episode_steps(self))


def paper_scenario() -> Scenario:
    """Sec. VII.A: Table 2 jets, no disturbance, Eq. 36 reference, paper initial states, 100 s."""
    return Scenario(name="paper")


def paper_disturbed_scenario() -> Scenario:
    """Sec. VII.B: as Sec. VII.A plus the boundary-layer disturbances of Table 3."""
    return Scenario(
        name="paper_disturbed",
        truth=Truth(k3=np.array(TABLE3_K3)),
        prior=Prior(disturbance_model=True),
    )


def randomized_scenario() -> Scenario:
    """Jets, disturbance amplitudes and initial states drawn per episode (see :class:`Randomization`)."""
    base = paper_disturbed_scenario()
    return dataclasses.replace(base, name="randomized", randomization=Randomization())


SCENARIOS = {
    "paper": paper_scenario,
    "paper_disturbed": paper_disturbed_scenario,
    "randomized": randomized_scenario,
}

_PRIOR_KEYS = {f.name for f in dataclasses.fields(Prior) if f.init} - {"plant", "design"}
_TRUTH_KEYS = {"theta1", "theta2", "eta", "eta_after", "eta_switch_time", "k3", "faults", "actuator_lag"}
_SCENARIO_KEYS = {"reference", "x0", "xm0", "x_max", "duration", "randomization", "sensor_noise"}
_SPECIAL_KEYS = {"disturbance", "A", "B", "true_A", "true_B"}
OVERRIDE_KEYS = frozenset(_PRIOR_KEYS | _TRUTH_KEYS | _SCENARIO_KEYS | _SPECIAL_KEYS)


def get_scenario(scenario: str | Scenario) -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario
    if scenario not in SCENARIOS:
        raise SJGymValueError(f"scenario: expected one of {sorted(SCENARIOS)}, got {scenario!r}")
    return SCENARIOS[scenario]()


def with_overrides(scenario: str | Scenario, **kwargs: Any) -> Scenario:
    """Return ``scenario`` with keyword overrides applied (the envs' ``**kwargs``).

    Keys: any :class:`Prior` field (``dt``, ``v_min``, ``v_max``, ``gamma1``, ...),
    truth fields (``theta1``, ``theta2``, ``eta``, ``eta_after``, ``eta_switch_time``,
    ``k3``), realism options (``faults``: a list of :class:`~sj_gym.model.Fault` or dicts;
    ``actuator_lag``: lag time constant(s) in s; ``sensor_noise``: rate-gyro sigma(s) in
    deg/s), ``reference`` (name, dict or Reference), ``x0``, ``xm0``, ``x_max``,
    ``duration``, ``randomization`` (dict of :class:`Randomization` fields, or None),
    ``disturbance`` (bool: Table 3 amplitudes and a prior that models them, or none),
    ``A``/``B`` (nominal and true plant, design recomputed) and ``true_A``/``true_B``
    (the true plant only: model mismatch the prior does not know of).
    """
    sc = get_scenario(scenario)
    unknown = sorted(set(kwargs) - OVERRIDE_KEYS)
    if unknown:
        # Python's own wording (TorchRL, among others, parses it to drop keywords such as frameskip).
        raise SJGymTypeError(
            f"SyntheticJetEnv.__init__() got an unexpected keyword argument {unknown[0]!r}"
            + (f" (and {unknown[1:]})" if len(unknown) > 1 else "")
            + f"; expected some of {sorted(OVERRIDE_KEYS)}"
        )
    truth, prior = sc.truth, sc.prior
    if "disturbance" in kwargs:
        on = kwargs["disturbance"]
        if not isinstance(on, bool):
            raise SJGymTypeError(f"disturbance: expected a bool, got {on!r}")
        truth = dataclasses.replace(truth, k3=np.array(TABLE3_K3) if on else np.zeros(6))
        prior = dataclasses.replace(prior, disturbance_model=on)
    if "A" in kwargs or "B" in kwargs:
        plant = Plant(A=kwargs.get("A", prior.plant.A), B=kwargs.get("B", prior.plant.B))
        prior = dataclasses.replace(prior, plant=plant, design=None)
        truth = dataclasses.replace(truth, plant=plant)
    if "true_A" in kwargs or "true_B" in kwargs:
        truth = dataclasses.replace(
            truth, plant=Plant(A=kwargs.get("true_A", truth.plant.A), B=kwargs.get("true_B", truth.plant.B))
        )
    truth_kw = {k: kwargs[k] for k in _TRUTH_KEYS & kwargs.keys()}
    prior_kw = {k: kwargs[k] for k in _PRIOR_KEYS & kwargs.keys()}
    if truth_kw:
        truth = dataclasses.replace(truth, **truth_kw)
    if prior_kw:
        prior = dataclasses.replace(prior, **prior_kw)
    sc_kw: dict[str, Any] = {k: kwargs[k] for k in _SCENARIO_KEYS & kwargs.keys()}
    if "reference" in sc_kw:
        sc_kw["reference"] = make_reference(sc_kw["reference"])
    if "randomization" in sc_kw and isinstance(sc_kw["randomization"], dict):
        rz = sc_kw["randomization"]
        try:
            sc_kw["randomization"] = Randomization(**{k: tuple(v) if isinstance(v, list) else v for k, v in rz.items()})
        except TypeError as exc:
            raise SJGymTypeError(f"randomization: {exc}") from None
    return dataclasses.replace(sc, truth=truth, prior=prior, **sc_kw)
