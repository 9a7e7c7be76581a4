"""The synthetic-jet aircraft model of the paper, Secs. II-VII, as frozen dataclasses.

Nothing here knows about Gymnasium. Equation and table numbers are the paper's
(``shared/paper/adaptive-compensation-synthetic-jet-arrays.md``).

Units: rates in deg/s, virtual surface deflections in deg, array input signals
``v`` in the paper's units of ``A_pp**2`` (the jet model is ``u = theta2 - theta1 / v``,
so ``theta1`` is in volts-deg as Table 2 prints it), time in s.

The split between :class:`Truth` (what the world is; the env owns it) and
:class:`Prior` (what a controller designer may know) is deliberate: controllers
are built from a ``Prior`` only.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from sj_gym import portable
from sj_gym._validation import MAX_TIME, SJGymTypeError, SJGymValueError, check_array, check_scalar, frozen_set

N_STATES = 3
N_ARRAYS = 6

# Sec. VII: BANTAM linearized at M = 0.455, alpha = 2.7 deg, beta = 0.
BANTAM_A = (
    (-61.1273, 0.0, -7.6409),
    (0.0, -174.3472, 0.0),
    (-7.2692, 0.0, -0.4543),
)
BANTAM_B = (
    (-0.2292, 0.2292, -0.2292, 0.2292, -0.0306, 0.0306),
    (0.0599, 0.0599, 0.0804, 0.0804, -0.0256, -0.0256),
    (-0.0084, 0.0084, -0.0535, 0.0535, 0.1177, -0.1177),
)
# Table 2.
TABLE2_THETA1 = (32.8, 29.9, 26.8, 23.8, 20.5, 17.75)
TABLE2_THETA2 = (14.7, 13.8, 12.8, 11.7, 10.0, 9.5)
TABLE2_THETA1_INIT = (30.0, 29.0, 26.5, 23.0, 20.0, 18.0)
TABLE2_THETA2_INIT = (15.0, 14.0, 13.0, 12.0, 11.0, 10.0)
# Table 3 (the column "deg/s" for omega is read as the frequency of sin(omega t), in rad/s).
TABLE3_K3 = (0.3, 0.3, 0.3, 0.3, 0.3, 0.3)
TABLE3_OMEGA = (0.2, 0.2, 0.3, 0.3, 0.1, 0.1)
TABLE3_K3_INIT = (0.21, 0.19, 0.18, 0.23, 0.22, 0.31)
# Sec. VII: k2 as printed, and the design weights.
PAPER_K2 = (3.6113, -3.6113, 0.0, 0.0, 1.5731, -1.5731)


def _six(value: Any, name: str, **kw: bool) -> np.ndarray:
    return check_array(value, name, (N_ARRAYS,), **kw)


# --------------------------------------------------------------------------- plant


@dataclass(frozen=True, eq=False)
class Plant:
    """Eq. 10: ``x' = A x + B u`` with x = (roll, pitch, yaw rate) in deg/s and u in deg."""

    A: np.ndarray = field(default_factory=lambda: np.array(BANTAM_A))
    B: np.ndarray = field(default_factory=lambda: np.array(BANTAM_B))

    def __post_init__(self) -> None:
        frozen_set(self, "A", check_array(self.A, "A", (N_STATES, N_STATES)))
        frozen_set(self, "B", check_array(self.B, "B", (N_STATES, N_ARRAYS)))


# --------------------------------------------------------------------------- jets


@dataclass(frozen=True)
class Jet:
    """One synthetic jet, Eq. 2: ``u = p1 - p2 p3 U_inf / (f c C_mu)``, ``C_mu = p4 v / U_inf**2``.

    Defaults are the baseline jet of Sec. II.D, for which ``u = 15 - 33.33 / v``.
    """

    p1: float = 15.0  # maximum deflection, deg
    p2: float = 0.05
    p3: float = 0.05
    p4: float = 5.0
    f: float = 60.0  # Hz
    c: float = 2.0  # local chord, ft
    u_inf: float = 200.0  # free-stream velocity, ft/s

    def __post_init__(self) -> None:
        for name in ("p1", "p2", "p3", "p4", "f", "c", "u_inf"):
            check_scalar(getattr(self, name), f"Jet.{name}", positive=True)

    @property
    def theta1(self) -> float:
        """Eq. 3: ``theta1* = p2 p3 U_inf**3 / (f c p4)`` (volts-deg)."""
        return float(jet_theta(self.p1, self.p2, self.p3, self.p4, self.f, self.c, self.u_inf)[0])

    @property
    def theta2(self) -> float:
        """Eq. 3: ``theta2* = p1`` (deg)."""
        return float(jet_theta(self.p1, self.p2, self.p3, self.p4, self.f, self.c, self.u_inf)[1])


def jet_theta(p1: Any, p2: Any, p3: Any, p4: Any, f: Any, c: Any, u_inf: Any) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 3 for one jet or arrays of jets: ``(theta1* = p2 p3 U_inf**3 / (f c p4), theta2* = p1)``."""
    return np.asarray(p2 * p3 * u_inf**3 / (f * c * p4)), np.asarray(p1)


def aggregate(theta_jets: np.ndarray, alpha: np.ndarray | None = None) -> np.ndarray:
    """Eq. 4: ``theta_i* = sum_j alpha_ij theta_ij*`` over the last axis (jets); alpha defaults to 1 / n_i."""
    n = theta_jets.shape[-1]
    weights = np.full(n, 1.0 / n) if alpha is None else alpha
    return theta_jets @ weights  # (BLAS: the frozen suites' truths were drawn with it; kept, so they regenerate)


BASELINE_JET = Jet()


def array_parameters(jets: list[Jet] | tuple[Jet, ...], alpha: Any = None) -> tuple[float, float]:
    """Eq. 4: aggregate one array's jets into ``(theta1_i*, theta2_i*)`` with weights alpha_ij.

    ``alpha`` defaults to ``1 / n_i`` (the array's output is the mean jet output).
    """
    if len(jets) == 0:
        raise SJGymValueError("jets: expected at least one Jet per array, got 0")
    a = None if alpha is None else check_array(alpha, "alpha", (len(jets),), positive=True)
    theta = np.array([[j.theta1 for j in jets], [j.theta2 for j in jets]])
    theta1, theta2 = aggregate(theta, a)
    return float(theta1), float(theta2)


def jet_deflection(v: np.ndarray, theta1: np.ndarray, theta2: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """Eq. 4 with gain uncertainty (Fig. 7): ``u_i = eta_i (theta2_i* - theta1_i* / v_i)``. Batch-safe."""
    return eta * (theta2 - theta1 / v)


# --------------------------------------------------------------------------- action map


@dataclass(frozen=True)
class ActionMap:
    """Logarithmic map of a in [-1, 1] onto v in [v_min, v_max]: ``v = sqrt(v_min v_max) (v_max / v_min) ** (a / 2)``.

    Logarithmic because the jet output depends on 1/v: equal steps in ``a`` give
    comparable relative changes of ``v`` over the whole range. a = 0 is the geometric mean.
    """

    v_min: float
    v_max: float

    def __post_init__(self) -> None:
        for name in ("v_min", "v_max"):
            v = check_scalar(getattr(self, name), name, positive=True)
            if not 1e-6 <= v <= 1e6:
                raise SJGymValueError(f"{name}: expected a value in [1e-06, 1e+06], got {v}")
        if self.v_max <= self.v_min:
            raise SJGymValueError(f"v_max: expected > v_min = {self.v_min}, got {self.v_max}")
        frozen_set(self, "_mid", math.sqrt(self.v_min * self.v_max))
        frozen_set(self, "_half_log_ratio", 0.5 * math.log(self.v_max / self.v_min))

    def to_voltage(self, a: np.ndarray) -> np.ndarray:
        """Normalized action(s) -> array input signals v. Batch-safe."""
        return self._mid * np.exp(a * self._half_log_ratio)

    def to_action(self, v: Any) -> np.ndarray:
        """Array input signals v > 0 -> normalized actions (the inverse map). Batch-safe."""
        return np.log(np.asarray(v, dtype=np.float64) / self._mid) / self._half_log_ratio


# --------------------------------------------------------------------------- faults and realism

# A MEMS rate gyro of the ADXRS290 class: rate noise density about 0.004 deg/s/sqrt(Hz);
# sampled at 1/dt = 100 Hz its white noise over the 50 Hz Nyquist band has
# sigma = 0.004 sqrt(50) = 0.028 deg/s, rounded to 0.03 deg/s per axis.
GYRO_NOISE_SIGMA = 0.03
# Synthetic jets form their flow structures within a few actuation cycles; at the
# baseline jet's f = 60 Hz (Sec. II.D) three cycles take 0.05 s: the default lag time constant.
JET_LAG_TAU = 0.05

FAULT_KINDS = ("loss", "dead", "stuck", "drift")


@dataclass(frozen=True)
class Fault:
    """One in-flight event of array ``array`` (0-based index into the six arrays) from ``time`` (s) on.

    * ``loss``: the gain drops to ``value`` (eta_i = value >= 0, e.g. 0.4 for a 60 % loss);
    * ``dead``: eta_i = 0 (the array produces no deflection);
    * ``stuck``: the array's deflection is frozen at ``value`` deg, or (``value`` None) at the
      deflection it had on the step before (0 deg if it sticks before the first step); with
      actuator lag the frozen deflection is the surface's (set to ``value``, or held where it is);
    * ``drift``: theta1_i* and theta2_i* change by the relative rates ``theta1_rate`` and
      ``theta2_rate`` (1/s) from ``time`` until ``until`` (default: the episode's end), held after.

    Every event takes effect at the first step boundary t_k >= ``time``; later loss/dead events
    of an array replace earlier ones. The events are part of the hidden truth.
    """

    kind: str
    array: int
    time: float
    value: float | None = None
    theta1_rate: float = 0.0
    theta2_rate: float = 0.0
    until: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise SJGymValueError(f"fault.kind: expected one of {list(FAULT_KINDS)}, got {self.kind!r}")
        if isinstance(self.array, bool) or not isinstance(self.array, (int, np.integer)) or not 0 <= self.array < N_ARRAYS:
            raise SJGymValueError(f"fault.array: expected an int in [0, {N_ARRAYS - 1}], got {self.array!r}")
        frozen_set(self, "array", int(self.array))
        frozen_set(self, "time", check_scalar(self.time, "fault.time", nonnegative=True, max_abs=MAX_TIME))
        if self.kind == "loss":
            if self.value is None:
                raise SJGymValueError("fault.value: a 'loss' fault needs the remaining gain eta >= 0, got None")
            frozen_set(self, "value", check_scalar(self.value, "fault.value", nonnegative=True))
        elif self.kind == "stuck" and self.value is not None:
            frozen_set(self, "value", check_scalar(self.value, "fault.value"))
        elif self.kind in ("dead", "drift") and self.value is not None:
            raise SJGymValueError(f"fault.value: a {self.kind!r} fault takes no value, got {self.value!r}")
        for name in ("theta1_rate", "theta2_rate"):
            rate = check_scalar(getattr(self, name), f"fault.{name}")
            if rate != 0 and self.kind != "drift":
                raise SJGymValueError(f"fault.{name}: only a 'drift' fault drifts, got {rate} for a {self.kind!r} fault")
            frozen_set(self, name, rate)
        if self.until is not None:
            if self.kind != "drift":
                raise SJGymValueError(f"fault.until: only a 'drift' fault has an end, got {self.until!r}")
            until = check_scalar(self.until, "fault.until", nonnegative=True, max_abs=MAX_TIME)
            if until < self.time:
                raise SJGymValueError(f"fault.until: expected >= fault.time = {self.time}, got {until}")
            frozen_set(self, "until", until)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly form (what suites store); ``Fault(**d)`` rebuilds it."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def make_faults(spec: Any) -> tuple[Fault, ...]:
    """A tuple of :class:`Fault` from Faults or JSON-friendly dicts (``{"kind": "loss", "array": 2, ...}``)."""
    if spec is None:
        return ()
    if isinstance(spec, (Fault, dict)) or not isinstance(spec, (list, tuple)):
        raise SJGymTypeError(f"faults: expected a list of Fault or dicts, got {type(spec).__name__}")
    out = []
    for i, item in enumerate(spec):
        if isinstance(item, Fault):
            out.append(item)
        elif isinstance(item, dict):
            try:
                out.append(Fault(**item))
            except TypeError as exc:
                raise SJGymTypeError(f"faults[{i}]: {exc}") from None
        else:
            raise SJGymTypeError(f"faults[{i}]: expected a Fault or a dict, got {type(item).__name__}")
    return tuple(out)


# --------------------------------------------------------------------------- truth


@dataclass(frozen=True, eq=False)
class Truth:
    """What the world really is. The env owns it; only an oracle controller may be handed it.

    ``eta`` is the gain uncertainty of Fig. 7; ``eta_after`` (if given) replaces it
    from the first step boundary at or after ``eta_switch_time`` (an actuator turned
    on/off or its power level changed; the same as a ``loss`` :class:`Fault` of every
    array). ``k3`` are the disturbance amplitudes of Eq. 23 (zero: no disturbance).
    ``faults`` is the schedule of in-flight events (:class:`Fault`). ``actuator_lag`` (s) are
    the time constants of a first-order lag between each array's static deflection and
    the surface (unmodelled dynamics the paper ignores; all zero: no lag).
    """

    plant: Plant = field(default_factory=Plant)
    theta1: np.ndarray = field(default_factory=lambda: np.array(TABLE2_THETA1))
    theta2: np.ndarray = field(default_factory=lambda: np.array(TABLE2_THETA2))
    eta: np.ndarray = field(default_factory=lambda: np.ones(N_ARRAYS))
    eta_after: np.ndarray | None = None
    eta_switch_time: float = float("inf")
    k3: np.ndarray = field(default_factory=lambda: np.zeros(N_ARRAYS))
    faults: tuple[Fault, ...] = ()
    actuator_lag: np.ndarray = field(default_factory=lambda: np.zeros(N_ARRAYS))

    def __post_init__(self) -> None:
        frozen_set(self, "faults", make_faults(self.faults))
        tau = self.actuator_lag
        tau = _six([tau] * N_ARRAYS if np.ndim(tau) == 0 and not isinstance(tau, str) else tau, "actuator_lag", nonnegative=True)
        if np.any(tau > 0) and not np.all(tau > 0):
            raise SJGymValueError(f"actuator_lag: expected all zero (no lag) or all > 0 s, got {tau.tolist()}")
        frozen_set(self, "actuator_lag", tau)
        frozen_set(self, "theta1", _six(self.theta1, "theta1", positive=True))
        frozen_set(self, "theta2", _six(self.theta2, "theta2", positive=True))
        frozen_set(self, "eta", _six(self.eta, "eta", positive=True))
        if self.eta_after is not None:
            frozen_set(self, "eta_after", _six(self.eta_after, "eta_after", positive=True))
        ts = self.eta_switch_time
        if isinstance(ts, bool) or not isinstance(ts, (int, float, np.integer, np.floating)) or not ts >= 0:
            raise SJGymValueError(f"eta_switch_time: expected a number >= 0 (inf: never), got {ts!r}")
        frozen_set(self, "k3", _six(self.k3, "k3", nonnegative=True))


# --------------------------------------------------------------------------- design and prior


@dataclass(frozen=True, eq=False)
class ControlDesign:
    """Sec. VII control design, computed (not typed in) from the nominal plant.

    ``K1 = R^-1 B^T P1`` with ``P1`` the stabilizing CARE solution for (Q1, R);
    ``P`` solves Eq. 15 ``P A_m + A_m^T P = -Q`` with ``A_m = A - B K1`` (Eq. 13).
    """

    K1: np.ndarray
    k2: np.ndarray
    P: np.ndarray
    P1: np.ndarray


def design_control(
    plant: Plant,
    Q1: Any = None,
    R: Any = None,
    Q: Any = None,
    k2: Any = PAPER_K2,
) -> ControlDesign:
    """Solve the CARE (scipy) for K1 and the Lyapunov equation Eq. 15 for P."""
    Q1 = np.eye(N_STATES) if Q1 is None else check_array(Q1, "Q1", (N_STATES, N_STATES))
    R = 0.5 * np.eye(N_ARRAYS) if R is None else check_array(R, "R", (N_ARRAYS, N_ARRAYS))
    Q = 10.0 * np.eye(N_STATES) if Q is None else check_array(Q, "Q", (N_STATES, N_STATES))
    try:
        P1_lapack = scipy.linalg.solve_continuous_are(plant.A, plant.B, Q1, R)
        K1_lapack = np.linalg.solve(R, plant.B.T @ P1_lapack)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SJGymValueError(f"A, B: expected a plant with a stabilizing CARE solution for (Q1, R), got none ({exc})") from None
    # LAPACK's answer moves in the last bit with the CPU: it only seeds (rounded) a fixed-order Newton-Kleinman
    # refinement, whose P1, K1 and P are the same bits on every machine (sj_gym.portable)
    K0 = portable.round_significant(K1_lapack)
    if not np.all(np.linalg.eigvals(plant.A - plant.B @ K0).real < 0):
        raise SJGymValueError("A, B: expected the rounded LAPACK gain to stabilize the plant (a seed for Newton-Kleinman)")
    P1 = portable.care(plant.A, plant.B, Q1, R, K0)
    K1 = portable.solve(R, portable.matmul(plant.B.T, P1))
    A_m = plant.A - portable.matmul(plant.B, K1)
    if not np.all(np.linalg.eigvals(A_m).real < 0):
        raise SJGymValueError(f"A - B K1: expected Hurwitz, got eigenvalues {np.linalg.eigvals(A_m)}")
    P = portable.lyapunov(A_m.T, -Q)
    return ControlDesign(
        K1=check_array(K1, "K1", (N_ARRAYS, N_STATES), max_abs=None),
        k2=check_array(k2, "k2", (N_ARRAYS,)),
        P=check_array(0.5 * (P + P.T), "P", (N_STATES, N_STATES), max_abs=None),
        P1=check_array(P1, "P1", (N_STATES, N_STATES), max_abs=None),
    )


_DESIGNS: dict[bytes, ControlDesign] = {}  # the Sec. VII design of each nominal plant a Prior was built on


def _paper_design(plant: Plant) -> ControlDesign:
    """:func:`design_control` with the paper's weights for ``plant``, solved once per plant (a run builds its
    scenario's Prior several times; the CARE's answer is the same bits each time): read-only arrays, shared."""
    key = plant.A.tobytes() + plant.B.tobytes()
    design = _DESIGNS.get(key)
    if design is None:
        design = design_control(plant)
        for a in (design.K1, design.k2, design.P, design.P1):
            a.setflags(write=False)
        if len(_DESIGNS) >= 256:  # (a sweep over many plants: the oldest goes)
            del _DESIGNS[next(iter(_DESIGNS))]
        _DESIGNS[key] = design
    return design


@dataclass(frozen=True, eq=False)
class Prior:
    """Everything a controller designer may know: never the true theta*, eta or k3*.

    Holds the nominal plant, the Sec. VII design (K1, k2, P), the parameter lower
    bounds theta^a and the upper bounds of the projection set, initial estimates theta(0) and k3(0), the known disturbance
    frequencies omega, the adaptation gains of Sec. VII, whether the designer
    expects boundary-layer disturbances, the sampling period and the action map.
    """

    plant: Plant = field(default_factory=Plant)
    design: ControlDesign | None = None
    theta1_lower: np.ndarray = field(default_factory=lambda: np.full(N_ARRAYS, 0.1))
    theta2_lower: np.ndarray = field(default_factory=lambda: np.full(N_ARRAYS, 0.1))
    # the compact set the estimates are projected onto (beside the paper's lower bounds): what a designer knows of any
    # jet of this kind, twice the widest the scenarios draw (theta1* <= 101 volts-deg, theta2* <= 15 deg, |k3*| <= 5
    # deg); bounded estimates make the residual's guarantee cover bounded signals (docs/contenders.md)
    theta1_upper: np.ndarray = field(default_factory=lambda: np.full(N_ARRAYS, 200.0))
    theta2_upper: np.ndarray = field(default_factory=lambda: np.full(N_ARRAYS, 30.0))
    k3_bound: np.ndarray = field(default_factory=lambda: np.full(N_ARRAYS, 10.0))
    theta1_init: np.ndarray = field(default_factory=lambda: np.array(TABLE2_THETA1_INIT))
    theta2_init: np.ndarray = field(default_factory=lambda: np.array(TABLE2_THETA2_INIT))
    k3_init: np.ndarray = field(default_factory=lambda: np.array(TABLE3_K3_INIT))
    omega: np.ndarray = field(default_factory=lambda: np.array(TABLE3_OMEGA))
    gamma1: float = 20.0
    gamma2: float = 4.0
    gamma3: float = 1.0
    disturbance_model: bool = False
    dt: float = 0.01
    v_min: float = 1.0  # below: the model's deflection passes -theta1*+theta2* (about -18 deg), beyond a surface's range
    v_max: float = 10.0  # above: within theta1*/10 (about 3 deg) of the saturated deflection theta2*
    action_map: ActionMap = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.design is None:
            frozen_set(self, "design", _paper_design(self.plant))
        for name in ("theta1_lower", "theta2_lower", "theta1_init", "theta2_init", "theta1_upper", "theta2_upper", "k3_bound"):
            frozen_set(self, name, _six(getattr(self, name), name, positive=True))
        frozen_set(self, "k3_init", _six(self.k3_init, "k3_init"))
        for name in ("theta1", "theta2"):
            init, lower, upper = (getattr(self, f"{name}_{k}") for k in ("init", "lower", "upper"))
            if np.any(upper < np.maximum(init, lower)):
                raise SJGymValueError(
                    f"{name}_upper: expected >= {name}_lower and {name}_init {np.maximum(init, lower).tolist()}, got {upper.tolist()}"
                )
        if np.any(np.abs(self.k3_init) > self.k3_bound):
            raise SJGymValueError(
                f"k3_bound: expected >= |k3_init| {np.abs(self.k3_init).tolist()}, got {self.k3_bound.tolist()}"
            )
        frozen_set(self, "omega", _six(self.omega, "omega", nonnegative=True))
        for name in ("theta1", "theta2"):
            init, lower = getattr(self, f"{name}_init"), getattr(self, f"{name}_lower")
            if np.any(init < lower):
                raise SJGymValueError(f"{name}_init: expected >= {name}_lower {lower.tolist()}, got {init.tolist()}")
        for name in ("gamma1", "gamma2", "gamma3"):
            frozen_set(self, name, check_scalar(getattr(self, name), name, nonnegative=True))
        frozen_set(self, "dt", check_scalar(self.dt, "dt", positive=True, max_abs=100.0))
        if self.dt < 1e-6:
            raise SJGymValueError(f"dt: expected a sampling period in [1e-06, 100] s, got {self.dt}")
        frozen_set(self, "action_map", ActionMap(self.v_min, self.v_max))

    @property
    def reference_model(self) -> np.ndarray:
        """Eq. 13: ``A_m = A - B K1``."""
        return self.plant.A - portable.matmul(self.plant.B, self.design.K1)

    @property
    def Bk2(self) -> np.ndarray:
        """The reference model's input vector ``B k2`` (Sec. VII prints (-1.7517, 0, 0.3096))."""
        return portable.matmul(self.plant.B, self.design.k2)

    def action_to_voltage(self, a: Any) -> np.ndarray:
        """The env's action map (same object the env uses)."""
        return self.action_map.to_voltage(np.asarray(a, dtype=np.float64))

    def voltage_to_action(self, v: Any) -> np.ndarray:
        return self.action_map.to_action(v)


def validate_truth_against_prior(truth: Truth, prior: Prior) -> None:
    """Sec. V: the prior's lower bounds must hold, ``theta^a <= theta*``."""
    for name in ("theta1", "theta2"):
        lower, true = getattr(prior, f"{name}_lower"), getattr(truth, name)
        if np.any(lower > true):
            raise SJGymValueError(f"{name}_lower: expected <= true {name} {true.tolist()}, got {lower.tolist()}")


# --------------------------------------------------------------------------- reference signals


@dataclass(frozen=True, eq=False)
class Reference:
    """``r(t) = sum_k [t >= t_on_k] a_k sin(omega_k t + phi_k)``: sums of sines and steps.

    A component switches on at the first step boundary at or after ``t_on_k`` (exact
    when ``t_on_k`` lies on the step grid, as 50 s does for Eq. 36 at any dt dividing it).
    A step of height a at t0 is the component ``(a, omega=0, phi=pi/2, t_on=t0)``.
    """

    amplitude: np.ndarray
    omega: np.ndarray
    phase: np.ndarray
    t_on: np.ndarray
    name: str = "custom"

    def __post_init__(self) -> None:
        n = len(np.atleast_1d(self.amplitude))
        frozen_set(self, "amplitude", check_array(np.atleast_1d(self.amplitude), "reference.amplitude", (n,)))
        for name in ("omega", "phase", "t_on"):
            bound = MAX_TIME if name == "t_on" else None
            kw = {"max_abs": bound} if bound else {}
            frozen_set(self, name, check_array(np.atleast_1d(getattr(self, name)), f"reference.{name}", (n,), **kw))
        if np.any(self.omega < 0) or np.any(self.t_on < 0):
            raise SJGymValueError(
                f"reference: expected omega >= 0 and t_on >= 0, got omega={self.omega.tolist()} t_on={self.t_on.tolist()}"
            )

    @property
    def bound(self) -> float:
        """A bound on |r(t)|: the sum of the amplitudes."""
        return float(np.abs(self.amplitude).sum())

    def __call__(self, t: Any) -> np.ndarray:
        """Evaluate r at times t (continuous-time, gates at t itself). Batch-safe."""
        t = np.asarray(t, dtype=np.float64)[..., None]
        on = t >= self.t_on
        return (on * self.amplitude * np.sin(self.omega * t + self.phase)).sum(-1)


def eq36_reference() -> Reference:
    """Eq. 36: 0.5 sin(t) for t < 50 s, plus sin(2t) from t = 50 s."""
    return Reference(np.array([0.5, 1.0]), np.array([1.0, 2.0]), np.zeros(2), np.array([0.0, 50.0]), name="eq36")


def step_reference(amplitude: float = 0.5, t_step: float = 0.0) -> Reference:
    """A step r = amplitude for t >= t_step (Sec. VII uses a = 0.5 for the final-value design)."""
    return Reference(np.array([amplitude]), np.zeros(1), np.array([np.pi / 2]), np.array([t_step]), name="step")


def sines_reference(amplitudes: Any, omegas: Any, phases: Any = None, t_on: Any = None) -> Reference:
    """``r(t) = sum_k a_k sin(omega_k t + phi_k)`` (each on from ``t_on_k``, default 0)."""
    a = np.atleast_1d(np.asarray(amplitudes, dtype=float))
    z = np.zeros_like(a)
    return Reference(
        a,
        np.atleast_1d(np.asarray(omegas, dtype=float)),
        z if phases is None else np.atleast_1d(np.asarray(phases, dtype=float)),
        z if t_on is None else np.atleast_1d(np.asarray(t_on, dtype=float)),
        name="sines",
    )


_REFERENCES = {"eq36": eq36_reference, "step": step_reference, "sines": sines_reference, "zero": None}


def make_reference(spec: Any) -> Reference:
    """A :class:`Reference` from a Reference, a name, or a JSON-friendly dict ``{"kind": ..., **params}``."""
    if isinstance(spec, Reference):
        return spec
    if isinstance(spec, str):
        spec = {"kind": spec}
    if not isinstance(spec, dict) or "kind" not in spec:
        raise SJGymValueError(
            f"reference: expected a Reference, a name in {sorted(_REFERENCES)} or a dict with 'kind', got {spec!r}"
        )
    params = {k: v for k, v in spec.items() if k != "kind"}
    kind = spec["kind"]
    if kind not in _REFERENCES:
        raise SJGymValueError(f"reference: expected a name in {sorted(_REFERENCES)}, got {kind!r}")
    if kind == "zero":
        return Reference(np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1), name="zero")
    try:
        return _REFERENCES[kind](**params)
    except TypeError as exc:
        raise SJGymValueError(f"reference {kind!r}: bad parameters {params!r} ({exc})") from None


# --------------------------------------------------------------------------- randomization


@dataclass(frozen=True)
class Randomization:
    """Per-episode draws of the randomized scenario (uniform on each closed range).

    Each array has ``jets_per_array`` jets with physical parameters p1..p4 drawn
    independently (f, c, U_inf stay at the baseline jet's), aggregated by Eq. 4 with
    equal weights. The ranges keep theta* above the prior's lower bounds (0.1).
    """

    p1: tuple[float, float] = (9.0, 16.0)  # -> theta2* in [9, 16] deg
    p2: tuple[float, float] = (0.04, 0.055)
    p3: tuple[float, float] = (0.04, 0.055)
    p4: tuple[float, float] = (4.5, 7.0)  # with p2, p3: theta1* per jet in [15.2, 44.8] volts-deg
    jets_per_array: int = 4
    k3: tuple[float, float] = (0.0, 0.5)  # disturbance amplitudes, deg
    x0_halfwidth: float = 0.5  # x(0) uniform in [-w, w]^3 deg/s
    xm0_halfwidth: float = 0.5  # x_m(0) uniform in [-w, w]^3 deg/s
    # with this probability an episode gets one fault, of the benchmark suites' kinds: one or two arrays lose
    # 20-70 % of their gain, or one array goes dead, or one sticks; at a time uniform in fault_window (s). 0: none
    # drawn (and the generator's stream is as without the option)
    fault_probability: float = 0.0
    fault_window: tuple[float, float] = (0.0, 100.0)
    # with this probability an episode keeps the scenario's own jets and k3* (the paper's Tables 2-3 on the
    # randomized scenario), so a training mix holds the paper's jets; x(0), x_m(0) and faults are drawn as always.
    # 0: never (and the generator's stream is as without the option)
    paper_jets_probability: float = 0.0

    def __post_init__(self) -> None:
        for name in ("p1", "p2", "p3", "p4", "k3"):
            rng = getattr(self, name)
            if isinstance(rng, (str, bytes)) or not hasattr(rng, "__len__") or len(rng) != 2:
                raise SJGymTypeError(f"randomization.{name}: expected a (low, high) pair of numbers, got {rng!r}")
            lo = check_scalar(rng[0], f"randomization.{name}[0]")
            hi = check_scalar(rng[1], f"randomization.{name}[1]")
            if not (0 <= lo <= hi) or (name != "k3" and lo <= 0):
                raise SJGymValueError(
                    f"randomization.{name}: expected 0 {'<=' if name == 'k3' else '<'} low <= high, got {(lo, hi)}"
                )
            frozen_set(self, name, (lo, hi))
        n = self.jets_per_array
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise SJGymValueError(f"randomization.jets_per_array: expected an int >= 1, got {n!r}")
        for name in ("x0_halfwidth", "xm0_halfwidth"):
            frozen_set(self, name, check_scalar(getattr(self, name), f"randomization.{name}", nonnegative=True))
        p = check_scalar(self.fault_probability, "randomization.fault_probability", nonnegative=True)
        if p > 1:
            raise SJGymValueError(f"randomization.fault_probability: expected a probability in [0, 1], got {p}")
        frozen_set(self, "fault_probability", p)
        q = check_scalar(self.paper_jets_probability, "randomization.paper_jets_probability", nonnegative=True)
        if q > 1:
            raise SJGymValueError(f"randomization.paper_jets_probability: expected a probability in [0, 1], got {q}")
        frozen_set(self, "paper_jets_probability", q)
        w = self.fault_window
        if isinstance(w, (str, bytes)) or not hasattr(w, "__len__") or len(w) != 2:
            raise SJGymTypeError(f"randomization.fault_window: expected a (low, high) pair of times, got {w!r}")
        lo = check_scalar(w[0], "randomization.fault_window[0]", nonnegative=True, max_abs=MAX_TIME)
        hi = check_scalar(w[1], "randomization.fault_window[1]", nonnegative=True, max_abs=MAX_TIME)
        if lo > hi:
            raise SJGymValueError(f"randomization.fault_window: expected low <= high, got {(lo, hi)}")
        frozen_set(self, "fault_window", (lo, hi))

    def theta_lower_bounds(self) -> tuple[float, float]:
        """The smallest theta1*, theta2* any draw can give (Eqs. 3-4: the mean of jets at their extremes)."""
        base = BASELINE_JET
        theta1_min = self.p2[0] * self.p3[0] * base.u_inf**3 / (base.f * base.c * self.p4[1])
        return float(theta1_min), float(self.p1[0])

    def sample(self, rng: np.random.Generator, truth: Truth) -> tuple[Truth, np.ndarray, np.ndarray]:
        """Draw (truth, x0, xm0) for one episode from ``rng``; other truth fields are kept."""
        shape = (N_ARRAYS, self.jets_per_array)
        p1, p2, p3, p4 = (rng.uniform(*getattr(self, n), size=shape) for n in ("p1", "p2", "p3", "p4"))
        base = BASELINE_JET  # f, c and U_inf of every jet
        theta1_jets, theta2_jets = jet_theta(p1, p2, p3, p4, base.f, base.c, base.u_inf)
        theta = np.stack([aggregate(theta1_jets), aggregate(theta2_jets)], axis=1)
        k3 = rng.uniform(*self.k3, size=N_ARRAYS)
        x0 = rng.uniform(-self.x0_halfwidth, self.x0_halfwidth, size=N_STATES)
        xm0 = rng.uniform(-self.xm0_halfwidth, self.xm0_halfwidth, size=N_STATES)
        faults = truth.faults + (self._sample_faults(rng) if self.fault_probability > 0 else ())
        if self.paper_jets_probability > 0 and rng.uniform() < self.paper_jets_probability:  # the scenario's own jets
            return dataclasses.replace(truth, faults=faults), x0, xm0
        return dataclasses.replace(truth, theta1=theta[:, 0], theta2=theta[:, 1], k3=k3, faults=faults), x0, xm0

    def _sample_faults(self, rng: np.random.Generator) -> tuple[Fault, ...]:
        if rng.uniform() >= self.fault_probability:
            return ()
        t = float(rng.uniform(*self.fault_window))
        kind = int(rng.integers(0, 3))
        if kind == 0:  # damage: one or two arrays lose 20-70 % of their gain
            arrays = rng.choice(N_ARRAYS, int(rng.integers(1, 3)), replace=False)
            return tuple(Fault("loss", int(a), t, value=1.0 - float(rng.uniform(0.2, 0.7))) for a in arrays)
        return (Fault("dead" if kind == 1 else "stuck", int(rng.integers(0, N_ARRAYS)), t),)
