"""The residual's guarantee (docs/contenders.md, "What it guarantees"), at the contenders' rho = 1 deg.

The correction limit as a function (both edges, in and out of reach, seven wrong limits caught); flights under the
greedy correction delta_i = rho sign((B^T P e)_i) and under adversaries that attack the upper edge of the reach as
well as the lower, and along committed residual policies' own trajectories: no saturation or violation of (7) caused
by the correction, the estimates inside the projection set, and while (P) holds V <= V(0) + 2 beta^2 t / lambda and
the mean-square bound, each used over a tenth by the greedy correction (not vacuous). The mutations that would make
the guarantee false are tests too: laws fed the uncorrected regressor, the theta or the k3 projection removed, the
correction limit removed or one-edged; each makes a check fail. And r = 0 is the paper's controller bit for bit
through all three paths (the wrapper, PolicyController, the pipeline's ResidualOnUd).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import sj_gym
from agents.controllers.adaptive_inverse import AdaptiveInverseController
from agents.controllers.residual import guarantee_constants

ROOT = Path(__file__).resolve().parents[1]
RHO = 1.0  # the contenders' bound (configs/residual-ppo.yml, residual-sac.yml, residual-tqc.yml: residual_bound)


class WrongRegressor(AdaptiveInverseController):
    """MUTANT: the corrected command reaches the jets, but the laws see the uncorrected u_d's regressor."""

    def act(self, obs, ud_correction=None):  # noqa: ANN001, ANN201
        if ud_correction is None:
            return super().act(obs)
        saved = (self.theta1.copy(), self.theta2.copy(), self.k3.copy())
        action = super().act(obs, ud_correction)  # the applied action (the inverse runs before the laws)
        self.theta1, self.theta2, self.k3 = saved
        super().act(obs)  # the laws advanced with the uncorrected regressor
        return action


class NoLimit(AdaptiveInverseController):
    """MUTANT: the correction is added to u_d as it is (no limit to the inverse's reach)."""

    def limit_correction(self, ud, delta):  # noqa: ANN001, ANN201
        return delta


def _effective_truth(env):  # noqa: ANN001, ANN202 - a test may read the truth: the jets' u = eta (theta2* - theta1*/v)
    tr = env.reveal_truth()
    return tr.eta * tr.theta1, tr.eta * tr.theta2, tr.k3


def greedy(e, ud, lo, hi, B, P, k, rho):  # noqa: ANN001, ANN201 - maximizes 2 e^T P B delta in V'
    return rho * np.sign(B.T @ P @ e)


def nearest_edge(e, ud, lo, hi, B, P, k, rho):  # noqa: ANN001, ANN201 - toward each array's nearer edge of the reach
    return np.where(hi - ud < ud - lo, rho, -rho)


def upper_vertex(e, ud, lo, hi, B, P, k, rho):  # noqa: ANN001, ANN201 - a constant vertex: every array up
    return np.full(6, rho)


def mixed_vertex(e, ud, lo, hi, B, P, k, rho):  # noqa: ANN001, ANN201 - a constant vertex of mixed signs
    return rho * np.array([1.0, -1.0, 1.0, 1.0, -1.0, -1.0])


def random_box(e, ud, lo, hi, B, P, k, rho):  # noqa: ANN001, ANN201 - a fresh uniform draw in the box every step
    return np.random.default_rng(k).uniform(-rho, rho, 6)


def _flight(env_id: str, seed: int, rho: float, cls: type = AdaptiveInverseController, dt: float | None = None,
            seconds: float = 100.0, adversary=greedy) -> dict:  # noqa: ANN001  # fmt: skip
    """A correction of bound rho chosen by ``adversary`` (default: the greedy one); per step V (Eq. 18 with the
    effective truth), its predicted change dt (-e^T Q e + 2 e^T P B delta), int ||e||^2, ||e||, whether u_d itself
    was in the inverse's reach, and how often the limit cut a correction at the reach's lower and upper edges."""
    env = sj_gym.make(env_id, **({} if dt is None else {"dt": dt})).unwrapped
    obs, _ = env.reset(seed=seed)
    ctrl = cls(env.prior)
    ctrl.reset()
    th1, th2, k3 = _effective_truth(env)
    p = ctrl.prior  # the controller's own design: the paper's, or a tuned one (agents.controllers.tuned)
    P, B, Am = p.design.P, p.plant.B, p.reference_model
    Q = -(P @ Am + Am.T @ P)

    def lyapunov() -> float:
        e = env._w[:3] - env._w[3:6]
        v = float(e @ P @ e) + float(
            np.sum((ctrl.theta1 - th1) ** 2) / ctrl.gamma1 + np.sum((ctrl.theta2 - th2) ** 2) / ctrl.gamma2
        )
        return v + (float(np.sum((ctrl.k3 - k3) ** 2) / ctrl.gamma3) if ctrl.disturbance else 0.0)

    V, pred, ise, enorm, ud_in, uc_in, boxed = [lyapunov()], [], [0.0], [], [], [], True
    cut_low = cut_high = 0
    for k in range(round(seconds / env.prior.dt)):
        e = env._w[:3] - env._w[3:6]
        ud = ctrl.desired_control(obs[:3], obs[6], obs[7:13], ctrl.k3 if ctrl.disturbance else None)
        lo, hi = ctrl.theta2 - ctrl.theta1 / p.v_min, ctrl.theta2 - ctrl.theta1 / p.v_max  # the inverse's reach
        delta = adversary(e, ud, lo, hi, B, P, k, rho)
        applied = ctrl.limit_correction(ud, delta)
        cut = applied != delta
        cut_low += int(np.sum(cut & (delta < 0)))  # the lower edge lo = theta2 - theta1 / v_min stopped it
        cut_high += int(np.sum(cut & (delta > 0)))  # the upper edge hi = theta2 - theta1 / v_max (assumption 7's side)
        ud_in.append(bool(np.all((ud >= lo) & (ud <= hi))))
        before = ctrl.saturations + ctrl.assumption7_violations
        obs, _, terminated, _, info = env.step(ctrl.act(obs, ud_correction=delta))
        uc_in.append(ctrl.saturations + ctrl.assumption7_violations == before)  # the corrected command was reached
        if terminated:
            break
        V.append(lyapunov())
        pred.append(p.dt * (-(e @ Q @ e) + 2 * e @ P @ B @ applied))
        ise.append(ise[-1] + float(info["e"] @ info["e"]) * p.dt)
        enorm.append(float(np.linalg.norm(info["e"])))
        boxed &= bool(np.all((ctrl.theta1 <= p.theta1_upper) & (ctrl.theta2 <= p.theta2_upper) & (np.abs(ctrl.k3) <= p.k3_bound)))
    consts = guarantee_constants(p, rho, disturbance=ctrl.disturbance)
    ud_in = np.array(ud_in)
    exit_step = int(np.argmin(ud_in)) if not ud_in.all() else len(ud_in)  # the premise holds on steps [0, exit_step)
    return {"V": np.array(V), "pred": np.array(pred), "ise": np.array(ise), "enorm": np.array(enorm), "dt": p.dt,
            "ud_in": ud_in, "uc_in": np.array(uc_in), "exit": exit_step, "boxed": boxed, "diag": ctrl.diagnostics(),
            "terminated": terminated, "cut_low": cut_low, "cut_high": cut_high, **consts}  # fmt: skip


def _premise_bounds(f: dict) -> dict:
    """The stated bounds on the steps where the premise (P) holds, and how much of each bound the flight uses.

    V' <= -e^T Q e + 2 e^T P B delta <= -lam ||e||^2 + 2 beta ||e|| <= -lam ||e||^2 / 2 + 2 beta^2 / lam (Young), so
    V(t) <= V(0) + 2 beta^2 t / lam and int_0^t ||e||^2 <= 2 (V(0) - V(t)) / lam + 4 beta^2 t / lam^2."""
    n = f["exit"]
    t = np.arange(n + 1) * f["dt"]
    lam, beta, V, ise = f["lam"], f["beta"], f["V"][: n + 1], f["ise"][: n + 1]
    v_bound = V[0] + 2 * beta**2 * t / lam
    mean_square = 2 * (V[0] - V) / lam + 4 * beta**2 * t / lam**2
    return {
        "v_holds": bool(np.all(V <= v_bound * (1 + 1e-6))),
        "ms_holds": bool(np.all(ise <= mean_square * (1 + 1e-3) + 1e-9)),
        "v_used": float(np.max((V[1:] - V[0]) / (2 * beta**2 * t[1:] / lam))) if n else 0.0,  # share of the growth allowed
        "ms_used": float(np.max(ise[1:] / mean_square[1:])) if n else 0.0,
    }


CASES = [
    ("sj_gym/SyntheticJet-v0", 0),
    ("sj_gym/SyntheticJetDisturbed-v0", 0),
    *[("sj_gym/SyntheticJetRandomized-v0", s) for s in (1, 2, 3)],
]


@pytest.mark.parametrize(("env_id", "seed"), CASES)
def test_every_stated_bound_holds_under_the_worst_residual_at_the_contenders_rho(env_id: str, seed: int) -> None:
    """The premise is the paper's own: its command u_d stays in the inverse's reach. The correction never takes the
    command out of reach by itself (every step, the whole episode); the bounds hold while the premise does. At
    rho = 1 deg the worst residual does drive u_d out of reach after a few seconds: the guarantee says nothing after."""
    f = _flight(env_id, seed, RHO)
    assert np.all(f["uc_in"] | ~f["ud_in"])  # a command out of reach only where u_d itself was: never the correction
    assert f["boxed"]  # the estimates in the projection set, the whole episode
    n = f["exit"]
    assert n >= 100, n  # at least 1 s of premise to check the bounds on
    b = _premise_bounds(f)
    assert b["v_holds"] and b["ms_holds"], b
    # not vacuous: the greedy residual uses over a tenth of each bound's allowance, so a bound 10x too tight fails
    assert b["v_used"] > 0.1 and b["ms_used"] > 0.1, b
    ise = f["ise"][: n + 1]
    if env_id == "sj_gym/SyntheticJet-v0":
        assert n < len(f["ud_in"]) and n * f["dt"] < 10.0  # docs: the premise fails within seconds at rho = 1 deg
    calm = _flight(env_id, seed, 0.0)
    assert calm["ud_in"].all()  # the paper's controller alone keeps its premise on these episodes
    assert ise[-1] >= 1.5 * calm["ise"][n]  # the worst residual really hurts: the checks are not vacuous


# ---- the correction limit, as a function: both edges, in and out of reach


def _limit_cases(n: int = 20_000) -> tuple:
    """Estimates anywhere in the projection set, u_d in, below and above the reach (exact edges included), and
    corrections anywhere in the box (its vertices included)."""
    prior = sj_gym.make("sj_gym/SyntheticJet-v0").unwrapped.prior
    rng = np.random.default_rng(44)
    th1 = rng.uniform(prior.theta1_lower, prior.theta1_upper, (n, 6))
    th2 = rng.uniform(prior.theta2_lower, prior.theta2_upper, (n, 6))
    lo, hi = th2 - th1 / prior.v_min, th2 - th1 / prior.v_max
    where = rng.uniform(-0.4, 1.4, (n, 6))
    where[:200] = 0.0  # exactly on the lower edge
    where[200:400] = 1.0  # exactly on the upper edge
    ud = lo + where * (hi - lo)
    delta = rng.uniform(-RHO, RHO, (n, 6))
    delta[::7] = RHO * np.sign(delta[::7])  # the box's vertices
    return prior, th1, th2, lo, hi, ud, delta


def limit_violations(limit) -> list[str]:  # noqa: ANN001 - limit(ctrl, ud, delta) -> the applied correction
    """Which of the correction limit's stated properties a limit breaks on :func:`_limit_cases`."""
    prior, th1, th2, lo, hi, ud, delta = _limit_cases()
    ctrl = AdaptiveInverseController(prior)
    ctrl.theta1, ctrl.theta2 = th1, th2
    got = np.asarray(limit(ctrl, ud, delta), dtype=float)
    u, inside, below, above = ud + got, (ud >= lo) & (ud <= hi), ud < lo, ud > hi
    tol = 1e-12 * np.maximum(1.0, np.abs(ud))
    checks = {
        "|delta'| <= rho": np.all(np.abs(got) <= RHO),
        "delta' between 0 and delta (it only shrinks)": np.all((got * delta >= 0) & (np.abs(got) <= np.abs(delta))),
        "in reach: u_d + delta' stays in [lo, hi]": np.all(
            (u[inside] >= lo[inside] - tol[inside]) & (u[inside] <= hi[inside] + tol[inside])
        ),
        "below reach: moves up only, never past hi": np.all((got[below] >= 0) & (u[below] <= hi[below] + tol[below])),
        "above reach: moves down only, never past lo": np.all((got[above] <= 0) & (u[above] >= lo[above] - tol[above])),
        "in reach: delta' is delta clipped to the reach (the closest allowed)": np.allclose(
            got[inside], np.clip(delta, lo - ud, hi - ud)[inside], rtol=0, atol=1e-12
        ),
        "the upper edge binds somewhere": np.any((delta > got) & inside & (delta > 0)),
        "the lower edge binds somewhere": np.any((delta < got) & inside & (delta < 0)),
    }
    return [name for name, ok in checks.items() if not ok]


LIMIT_MUTANTS = {
    "lower edge only": lambda c, ud, d: np.maximum(d, np.minimum(0.0, c.reach()[0] - ud)),
    "upper edge only": lambda c, ud, d: np.minimum(d, np.maximum(0.0, c.reach()[1] - ud)),
    "clip(delta, lo - u_d, hi - u_d)": lambda c, ud, d: np.clip(d, c.reach()[0] - ud, c.reach()[1] - ud),
    "no limit": lambda c, ud, d: d,
    "edges swapped (v_min for v_max)": lambda c, ud, d: np.minimum(
        np.maximum(d, np.minimum(0.0, c.reach()[1] - ud)), np.maximum(0.0, c.reach()[0] - ud)
    ),
    "zero (never corrects)": lambda c, ud, d: 0.0 * d,
    "box clip only": lambda c, ud, d: np.clip(d, -RHO, RHO),
}


def test_the_correction_limit_keeps_every_stated_property_on_both_edges_in_and_out_of_reach() -> None:
    assert limit_violations(lambda c, ud, d: c.limit_correction(ud, d)) == []


@pytest.mark.parametrize("mutant", list(LIMIT_MUTANTS))
def test_a_wrong_correction_limit_breaks_a_stated_property(mutant: str) -> None:
    assert limit_violations(LIMIT_MUTANTS[mutant]) != [], mutant


ADVERSARIES = [nearest_edge, upper_vertex, mixed_vertex, random_box]


class NearUpperEdge(AdaptiveInverseController):
    """Initial estimates (inside the set) that put the reach's upper edge at 0.5 deg: u_d meets it within seconds."""

    def __init__(self, prior, **kwargs):  # noqa: ANN001, ANN003
        super().__init__(prior, theta2_init=prior.theta1_init / prior.v_max + 0.5, **kwargs)


class NearLowerEdge(AdaptiveInverseController):
    """Initial estimates (inside the set) that put the reach's lower edge at -0.5 deg."""

    def __init__(self, prior, **kwargs):  # noqa: ANN001, ANN003
        super().__init__(prior, theta1_init=(prior.theta2_init + 0.5) * prior.v_min, **kwargs)


@pytest.mark.parametrize(
    ("env_id", "seed", "cls"),
    [("sj_gym/SyntheticJet-v0", 0, NearUpperEdge), ("sj_gym/SyntheticJet-v0", 0, NearLowerEdge),
     ("sj_gym/SyntheticJetRandomized-v0", 2, NearUpperEdge), ("sj_gym/SyntheticJetRandomized-v0", 2, NearLowerEdge)],
)  # fmt: skip
def test_adversaries_on_both_edges_of_the_reach_never_cause_a_saturation_and_the_bounds_hold(
    env_id: str, seed: int, cls: type
) -> None:
    """Corrections that push toward each array's nearer edge, constant vertices and random ones, from estimates that
    put an edge of the reach near u_d: the limit is met at the upper edge as well as the lower, the correction never
    takes the command out of reach by itself, the estimates stay in the set, and while (P) holds V and the mean square
    stay inside their bounds."""
    cuts = {"low": 0, "high": 0}
    for adversary in ADVERSARIES:
        f = _flight(env_id, seed, RHO, cls, seconds=10.0, adversary=adversary)
        assert np.all(f["uc_in"] | ~f["ud_in"]), adversary.__name__
        assert f["boxed"], adversary.__name__
        b = _premise_bounds(f)
        assert b["v_holds"] and b["ms_holds"], (adversary.__name__, b)
        cuts["low"] += f["cut_low"]
        cuts["high"] += f["cut_high"]
    assert cuts["high" if cls is NearUpperEdge else "low"] > 0, cuts  # the edge near u_d was attacked, and held
    f = _flight(env_id, seed, RHO, cls, seconds=10.0, adversary=greedy)
    assert np.all(f["uc_in"] | ~f["ud_in"]) and f["boxed"]


def test_a_limit_with_one_edge_lets_an_upper_edge_adversary_saturate() -> None:
    """The flight-level check catches the reviewer's one-edge limit: the nearest-edge adversary then drives the command
    past the upper edge (assumption 7's side) by itself."""

    class LowerEdgeOnly(NearUpperEdge):
        def limit_correction(self, ud, delta):  # noqa: ANN001, ANN201
            return LIMIT_MUTANTS["lower edge only"](self, ud, delta)

    f = _flight("sj_gym/SyntheticJet-v0", 0, RHO, LowerEdgeOnly, seconds=10.0, adversary=nearest_edge)
    assert np.sum(~f["uc_in"] & f["ud_in"]) > 0


def _policy_flight(folder: str, suite: str, index: int, seconds: float = 30.0) -> dict:
    """A committed residual policy on one suite episode: per step V (Eq. 18, the policy's base controller and the
    episode's effective truth), int ||e||^2, whether the base's own u_d was in reach and whether the corrected command
    was reached; the fields :func:`_premise_bounds` reads."""
    from agents.controllers import make_controller
    from sj_gym.suites import load_suite

    ep = load_suite(suite).episodes[index]
    env = ep.make_env()
    obs, _ = env.reset(seed=ep.seed)
    raw = env.unwrapped
    ctrl = make_controller(f"policy:{ROOT / 'policies' / folder}", env)
    ctrl.reset()
    base = ctrl.base
    p = base.prior
    th1, th2, k3 = _effective_truth(raw)
    P = p.design.P

    def lyapunov() -> float:
        e = raw._w[:3] - raw._w[3:6]
        v = float(e @ P @ e) + float(
            np.sum((base.theta1 - th1) ** 2) / base.gamma1 + np.sum((base.theta2 - th2) ** 2) / base.gamma2
        )
        return v + (float(np.sum((base.k3 - k3) ** 2) / base.gamma3) if base.disturbance else 0.0)

    V, ise, ud_in, uc_in, boxed = [lyapunov()], [0.0], [], [], True
    for _ in range(round(seconds / p.dt)):
        ud = base.desired_control(obs[:3], obs[6], obs[7:13], base.k3 if base.disturbance else None)
        lo, hi = base.reach()
        ud_in.append(bool(np.all((ud >= lo) & (ud <= hi))))
        before = base.saturations + base.assumption7_violations
        obs, _, terminated, truncated, info = env.step(ctrl.act(obs))
        uc_in.append(base.saturations + base.assumption7_violations == before)
        V.append(lyapunov())
        ise.append(ise[-1] + float(info["e"] @ info["e"]) * p.dt)
        boxed &= bool(np.all((base.theta1 <= p.theta1_upper) & (base.theta2 <= p.theta2_upper) & (np.abs(base.k3) <= p.k3_bound)))
        if terminated or truncated:
            break
    ud_in = np.array(ud_in)
    exit_step = int(np.argmin(ud_in)) if not ud_in.all() else len(ud_in)
    assert ctrl.residual_bound == RHO and (exit_step == len(ud_in)) == (int(base.reach_exit_step) < 0)  # (P) as reported
    return {"V": np.array(V), "ise": np.array(ise), "dt": p.dt, "exit": exit_step, "ud_in": ud_in, "uc_in": np.array(uc_in),
            "boxed": boxed, **guarantee_constants(p, RHO, disturbance=base.disturbance)}  # fmt: skip


@pytest.mark.parametrize(
    "folder",
    [
        "residual-ppo/SyntheticJetRandomized-v0_1",
        "residual-ppo/SyntheticJetRandomized-v0_6",
        "residual-sac/SyntheticJetRandomized-v0_1",
    ],
)
def test_the_bounds_hold_along_the_committed_residual_policies_own_trajectories(folder: str) -> None:
    """The deployed policies, not an adversary: on the paper scenarios and two unknown-jets episodes (the suites inside
    the paper's assumptions: no fault, lag or gyro noise) the correction never takes the command out of reach, the
    estimates stay in the set, (P) as the controller reports it, and V and the mean square inside their bounds while
    (P) holds."""
    pytest.importorskip("stable_baselines3")
    for suite, index in (("paper", 0), ("paper-disturbed", 0), ("unknown-jets", 0), ("unknown-jets", 1)):
        f = _policy_flight(folder, suite, index)
        assert np.all(f["uc_in"] | ~f["ud_in"]) and f["boxed"], (suite, index)
        b = _premise_bounds(f)
        assert b["v_holds"] and b["ms_holds"], (suite, index, b)


def test_mutant_laws_fed_the_uncorrected_regressor_break_the_lyapunov_identity() -> None:
    """V' = -e^T Q e + 2 e^T P B delta: the sampled mismatch halves with dt for the controller, not for the mutant."""

    def mismatch(cls: type) -> list[float]:
        flights = [_flight("sj_gym/SyntheticJet-v0", 0, RHO, cls, dt=dt, seconds=6.0) for dt in (0.01, 0.005, 0.0025)]
        t_exit = min(f["exit"] * f["dt"] for f in flights)  # over the same span, where the premise holds
        assert t_exit >= 2.0
        return [float(np.abs(np.diff(f["V"]) - f["pred"])[: round(t_exit / f["dt"])].sum()) for f in flights]

    good, bad = mismatch(AdaptiveInverseController), mismatch(WrongRegressor)
    assert good[1] <= 0.6 * good[0] and good[2] <= 0.6 * good[1], good
    assert not (bad[1] <= 0.6 * bad[0] and bad[2] <= 0.6 * bad[1]), bad
    assert bad[-1] > 5 * good[-1]


def test_mutant_without_the_correction_limit_takes_the_command_out_of_reach_by_itself() -> None:
    f, g = _flight("sj_gym/SyntheticJet-v0", 0, RHO), _flight("sj_gym/SyntheticJet-v0", 0, RHO, NoLimit)
    assert np.all(f["uc_in"] | ~f["ud_in"])
    assert np.sum(~g["uc_in"] & g["ud_in"]) > 10  # saturations that the correction alone caused


FREE, FLOOR = np.full(6, 1e6), np.full(6, 1e-9)  # a bound out of reach; a lower bound near 0 (the prior needs > 0)
PROJECTION_MUTANTS = {  # the prior's bounds a mutant changes, and which estimates must then leave the set
    "theta upper bounds removed": ({"theta1_upper": FREE, "theta2_upper": FREE}, {"theta1", "theta2"}),
    "k3 projection removed": ({"k3_bound": FREE}, {"k3"}),
    "theta lower bounds (Eq. 16's theta^a) dropped to 1e-9": (
        {"theta1_lower": FLOOR, "theta2_lower": FLOOR},
        {"theta1 low", "theta2 low"},
    ),
}


def _escapes(changes: dict) -> set[str]:
    """Which estimates leave the projection set on the out-of-distribution episode that drives them farthest (a lag of
    the jets, outside every assumption), with the controller's prior bounds changed by ``changes``."""
    from sj_gym.suites import load_suite

    ep = load_suite("ood-lag-3").episodes[3]
    env = ep.make_env()
    obs, _ = env.reset(seed=ep.seed)
    bounds = env.unwrapped.prior
    c = AdaptiveInverseController(dataclasses.replace(bounds, **changes))
    c.reset()
    peak = dict.fromkeys(("theta1", "theta2", "k3", "theta1 low", "theta2 low"), 0.0)
    for _ in range(10_000):
        obs, _, terminated, truncated, _ = env.step(c.act(obs))
        now = {"theta1": np.max(c.theta1 / bounds.theta1_upper), "theta2": np.max(c.theta2 / bounds.theta2_upper),
               "k3": np.max(np.abs(c.k3) / bounds.k3_bound), "theta1 low": np.max(bounds.theta1_lower / c.theta1),
               "theta2 low": np.max(bounds.theta2_lower / c.theta2)}  # fmt: skip
        peak = {k: max(peak[k], float(v)) for k, v in now.items()}
        if terminated or truncated:
            break
    return {name for name, p in peak.items() if p > 1.0}


def test_the_projection_bounds_the_estimates_whatever_drives_them() -> None:
    """Bounded estimates need no assumption: theta1, theta2 and k3 all stay in the set on the episode that drives them
    farthest."""
    assert _escapes({}) == set()


@pytest.mark.parametrize("mutant", list(PROJECTION_MUTANTS))
def test_a_projection_mutant_lets_its_estimates_leave_the_set(mutant: str) -> None:
    free, escaping = PROJECTION_MUTANTS[mutant]
    assert _escapes(free) & escaping, mutant


def test_the_compact_set_contains_every_suites_truth() -> None:
    """The projection's premise: theta* (with eta) and k3* inside the set on every episode of every suite."""
    from sj_gym.suites import SUITES, load_suite

    prior = sj_gym.make("sj_gym/SyntheticJet-v0").unwrapped.prior
    for name in SUITES:
        for i, ep in enumerate(load_suite(name).episodes):
            tr = sj_gym.with_overrides(sj_gym.ENV_IDS[ep.env_id], **ep.overrides).truth  # the batch's row truth
            if i < 2:  # the env's own truth after its reset is the same (the benchmark's batches rely on it)
                env = ep.make_env().unwrapped
                env.reset(seed=ep.seed)
                for field in ("theta1", "theta2", "eta", "k3"):
                    np.testing.assert_array_equal(getattr(env.reveal_truth(), field), getattr(tr, field))
            th1, th2, k3 = tr.eta * tr.theta1, tr.eta * tr.theta2, tr.k3
            assert np.all(th1 <= prior.theta1_upper) and np.all(th2 <= prior.theta2_upper), (name, ep.seed)
            assert np.all(np.abs(k3) <= prior.k3_bound), (name, ep.seed)


def test_a_zero_residual_is_the_paper_controller_through_policy_controller_and_the_pipeline() -> None:
    """r = 0 bit for bit: a committed residual-ppo policy with its output layer zeroed (PolicyController), and the
    pipeline's action map on a batch (ResidualOnUd), against the adaptive inverse of the same prior."""
    pytest.importorskip("stable_baselines3")
    import torch

    from agents.controllers import make_controller
    from agents.learning.pipeline import ResidualOnUd

    env = sj_gym.make("sj_gym/SyntheticJetRandomized-v0")
    ctrl = make_controller(f"policy:{ROOT / 'policies' / 'residual-ppo' / 'SyntheticJetRandomized-v0_1'}", env)
    with torch.no_grad():
        ctrl.model.policy.action_net.weight.zero_()
        ctrl.model.policy.action_net.bias.zero_()
    from agents.learning.forward import network_of

    ctrl.network = network_of(ctrl.model)
    paper = AdaptiveInverseController(ctrl.base.prior)
    native = ResidualOnUd(ctrl.base.prior, 3, RHO, 1, False, False)
    batch = AdaptiveInverseController(ctrl.base.prior)
    obs, _ = env.reset(seed=4)
    ctrl.reset()
    paper.reset()
    batch.reset()
    native.start(np.stack([obs] * 3))
    rng = np.random.default_rng(0)
    for _ in range(300):
        a, b = ctrl.act(obs), paper.act(obs)
        np.testing.assert_array_equal(a, b)
        rows = np.stack([obs, obs + rng.normal(0, 0.1, 16).astype(np.float32), obs])
        native.observe(rows)
        native.decide(np.zeros((3, 6), np.float32))
        np.testing.assert_array_equal(native.env_action(), batch.act(rows))
        obs, *_ = env.step(a)


# ---- the tuned adaptive inverse (agents.controllers.tuned): other gamma_i and Q, the same proof


def _tuned(prior):  # noqa: ANN001, ANN202
    from agents.controllers.tuned import TunedAdaptiveInverseController

    return TunedAdaptiveInverseController(prior)


class TunedWrongP(AdaptiveInverseController):
    """MUTANT: the committed tuned gains, but the laws' P b_i from another P than the one Eq. 15 gives for its Q."""

    def __init__(self, prior):  # noqa: ANN001
        from agents.controllers.tuned import load_gains, tuned_prior

        super().__init__(tuned_prior(prior, **load_gains()))
        wrong = self.prior.design.P @ np.diag([1.0, 3.0, 0.3])
        self._PBT = (self.prior.plant.B.T @ (0.5 * (wrong + wrong.T))).T.copy()


def test_the_tuned_gains_are_positive_and_q_gives_a_positive_definite_p() -> None:
    """The premises of Eq. 18 for the committed values (the search's output file), checked as the code enforces them."""
    from agents.controllers.tuned import load_gains, tuned_prior

    g = load_gains()
    paper = sj_gym.make("sj_gym/SyntheticJet-v0").unwrapped.prior
    prior = tuned_prior(paper, **g)
    assert min(prior.gamma1, prior.gamma2, prior.gamma3) > 0
    Am, P = prior.reference_model, prior.design.P
    np.testing.assert_allclose(-(P @ Am + Am.T @ P), np.diag(g["q"]), rtol=1e-9, atol=1e-9 * max(g["q"]))  # Eq. 15
    assert np.all(np.linalg.eigvalsh(P) > 0)
    assert prior.design.K1 is paper.design.K1 and np.array_equal(prior.reference_model, paper.reference_model)


@pytest.mark.parametrize(
    ("gains", "message"),
    [
        ({"gamma1": 0.0}, "gamma1: expected a finite number > 0"),
        ({"gamma3": -1.0}, "gamma3: expected a finite number > 0"),
        ({"q": [1.0, 0.0, 1.0]}, r"q: expected 3 finite numbers > 0"),
        ({"q": [1.0, 1.0]}, r"q: expected 3 finite numbers > 0"),
    ],
)
def test_a_tuned_prior_outside_the_proofs_premises_is_refused(gains: dict, message: str) -> None:
    from agents.controllers.tuned import load_gains, tuned_prior
    from sj_gym._validation import SJGymValueError

    with pytest.raises(SJGymValueError, match=message):
        tuned_prior(sj_gym.make("sj_gym/SyntheticJet-v0").unwrapped.prior, **{**load_gains(), **gains})


def test_the_tuned_controller_keeps_the_lyapunov_identity_and_its_wrong_p_mutant_does_not() -> None:
    """V' = -e^T Q e for the tuned controller (rho = 0): V stays below V(0) and falls, and the sampled mismatch halves
    with dt, as for the paper's gains; with the laws fed another P the mismatch does not shrink."""

    def mismatch(cls) -> list[float]:  # noqa: ANN001
        flights = [_flight("sj_gym/SyntheticJet-v0", 0, 0.0, cls, dt=dt, seconds=6.0) for dt in (0.01, 0.005, 0.0025)]
        for f in flights:
            assert f["exit"] == len(f["ud_in"])  # the premise holds the whole time: the identity applies throughout
        return [float(np.abs(np.diff(f["V"]) - f["pred"]).sum()) for f in flights], flights

    good, flights = mismatch(_tuned)
    assert good[1] <= 0.6 * good[0] and good[2] <= 0.6 * good[1], good
    for f in flights:  # V' <= -e^T Q e <= 0: V never above V(0), and it falls (e is not zero at the start)
        assert np.all(f["V"] <= f["V"][0] * (1 + 1e-9)) and f["V"][-1] < f["V"][0]
    bad, _ = mismatch(TunedWrongP)
    assert not (bad[1] <= 0.6 * bad[0] and bad[2] <= 0.6 * bad[1]), bad
    assert bad[-1] > 5 * good[-1]


# ---- residual_ramp: the correction ramps over each hold; it stays in the box the proof assumes


def _ramp_stays_in_the_box(ramp) -> bool:  # noqa: ANN001 - every step of every hold inside [-rho, rho]^6, ends on target
    rng = np.random.default_rng(3)
    for hold_steps in (2, 5, 20):
        r = ramp(hold_steps, (4, 6))
        for _ in range(30):
            target = rng.uniform(-RHO, RHO, (4, 6))
            r.decide(target)
            steps = np.stack([r.next() for _ in range(hold_steps)])
            if np.abs(steps).max() > RHO * (1 + 1e-12) or not np.allclose(steps[-1], target, rtol=0, atol=1e-12):
                return False
    return True


class OvershootRamp:
    """MUTANT: a ramp that overshoots its target halfway through the hold (leaves the box near its faces)."""

    def __init__(self, hold_steps: int, shape: tuple[int, ...]) -> None:
        from agents.controllers.residual import CorrectionRamp

        self.inner = CorrectionRamp(hold_steps, shape)

    def decide(self, target):  # noqa: ANN001, ANN201
        self.inner.decide(target)

    def next(self):  # noqa: ANN201
        d = self.inner.next()
        k, hold_steps = self.inner._k, self.inner.hold_steps
        return d + 0.5 * np.sin(np.pi * k / hold_steps) * (self.inner._to - self.inner._from)


def test_a_ramped_correction_stays_in_the_box_ends_on_its_decision_and_an_overshoot_is_caught() -> None:
    from agents.controllers.residual import CorrectionRamp, ramped_correction

    assert _ramp_stays_in_the_box(CorrectionRamp)
    assert not _ramp_stays_in_the_box(OvershootRamp)  # the check can fail
    # closed form: linear in k from the correction in force (0 at an episode's start) to the decision
    r = CorrectionRamp(4, (6,))
    r.decide(np.full(6, 0.8))
    np.testing.assert_allclose([r.next()[0] for _ in range(4)], [0.2, 0.4, 0.6, 0.8], rtol=0, atol=1e-15)
    r.decide(np.full(6, -0.8))
    np.testing.assert_allclose([r.next()[0] for _ in range(4)], [0.4, 0.0, -0.4, -0.8], rtol=0, atol=1e-15)
    r.reset_rows()
    np.testing.assert_array_equal(r.applied, 0.0)
    np.testing.assert_array_equal(ramped_correction(np.ones(6), -np.ones(6), 1, 2), 0.0)
