"""The residual's guarantee (docs/contenders.md, "What it guarantees"), at the contenders' rho = 1 deg.

Under the worst correction of bound rho, delta_i = rho sign((B^T P e)_i) (it maximizes 2 e^T P B delta in V'), on the
paper scenario and on randomized episodes: no saturation and no violation of (7) caused by the correction, the
estimates inside the projection set, the mean-square bound, V <= max(V(0), V_bar) and the bound on ||e|| it gives.
The mutations that would make the guarantee false are tests too: laws fed the uncorrected regressor, the projection
onto the compact set removed, the correction limit removed; each makes a check fail. And r = 0 is the paper's
controller bit for bit through all three paths (the wrapper, PolicyController, NativeResidual).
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


def _flight(env_id: str, seed: int, rho: float, cls: type = AdaptiveInverseController, dt: float | None = None,
            seconds: float = 100.0) -> dict:  # fmt: skip
    """The worst correction of bound rho; per step V (Eq. 18 with the effective truth), its predicted change
    dt (-e^T Q e + 2 e^T P B delta), int ||e||^2, ||e||, whether u_d itself was in the inverse's reach."""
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
    for _ in range(round(seconds / env.prior.dt)):
        e = env._w[:3] - env._w[3:6]
        delta = rho * np.sign(B.T @ P @ e)
        ud = ctrl.desired_control(obs[:3], obs[6], obs[7:13], ctrl.k3 if ctrl.disturbance else None)
        lo, hi = ctrl.theta2 - ctrl.theta1 / p.v_min, ctrl.theta2 - ctrl.theta1 / p.v_max  # the inverse's reach
        applied = ctrl.limit_correction(ud, delta)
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
            "terminated": terminated, **consts}  # fmt: skip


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
    t = np.arange(n + 1) * f["dt"]
    lam, beta, V, ise = f["lam"], f["beta"], f["V"][: n + 1], f["ise"][: n + 1]
    mean_square = 2 * (V[0] - V) / lam + 4 * beta**2 * t / lam**2
    assert np.all(ise <= mean_square * (1 + 1e-3) + 1e-9), float(np.max(ise[1:] / mean_square[1:]))
    v_cap = max(V[0], f["v_bar"])
    assert np.all(V <= v_cap * (1 + 1e-6))
    assert np.all(f["enorm"][:n] <= np.sqrt(v_cap / f["lam_min_P"]))
    if env_id == "sj_gym/SyntheticJet-v0":
        assert n < len(f["ud_in"]) and n * f["dt"] < 10.0  # docs: the premise fails within seconds at rho = 1 deg
    calm = _flight(env_id, seed, 0.0)
    assert calm["ud_in"].all()  # the paper's controller alone keeps its premise on these episodes
    assert ise[-1] >= 1.5 * calm["ise"][n]  # the worst residual really hurts: the checks are not vacuous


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


def test_the_projection_bounds_the_estimates_whatever_drives_them_and_its_mutant_does_not() -> None:
    """Bounded estimates need no assumption: on the out-of-distribution episode that drives them farthest (a lag of
    the jets, outside every assumption) they stay in the set; with the upper bounds removed they leave it."""
    from sj_gym.suites import load_suite

    ep = load_suite("ood-lag-3").episodes[3]

    def peak(free: bool) -> tuple[float, float]:
        env = ep.make_env()
        obs, _ = env.reset(seed=ep.seed)
        p = env.unwrapped.prior
        if free:
            p = dataclasses.replace(p, theta1_upper=np.full(6, 1e6), theta2_upper=np.full(6, 1e6), k3_bound=np.full(6, 1e6))
        c = AdaptiveInverseController(p)
        c.reset()
        m1 = m2 = 0.0
        for _ in range(10_000):
            obs, _, terminated, truncated, _ = env.step(c.act(obs))
            m1, m2 = max(m1, float(c.theta1.max())), max(m2, float(c.theta2.max()))
            if terminated or truncated:
                break
        return m1, m2

    prior = sj_gym.make("sj_gym/SyntheticJet-v0").unwrapped.prior
    m1, m2 = peak(False)
    assert m1 <= prior.theta1_upper.max() and m2 <= prior.theta2_upper.max()
    f1, f2 = peak(True)
    assert f1 > prior.theta1_upper.max() or f2 > prior.theta2_upper.max()


def test_the_compact_set_contains_every_suites_truth() -> None:
    """The projection's premise: theta* (with eta) and k3* inside the set on every episode of every suite."""
    from sj_gym.suites import SUITES, load_suite

    prior = sj_gym.make("sj_gym/SyntheticJet-v0").unwrapped.prior
    for name in SUITES:
        for ep in load_suite(name).episodes:
            env = ep.make_env().unwrapped
            env.reset(seed=ep.seed)
            th1, th2, k3 = _effective_truth(env)
            assert np.all(th1 <= prior.theta1_upper) and np.all(th2 <= prior.theta2_upper), (name, ep.seed)
            assert np.all(np.abs(k3) <= prior.k3_bound), (name, ep.seed)


def test_a_zero_residual_is_the_paper_controller_through_policy_controller_and_native_residual() -> None:
    """r = 0 bit for bit: a committed residual-ppo policy with its output layer zeroed (PolicyController), and the
    native batch's residual hook (NativeResidual), against the adaptive inverse of the same prior."""
    pytest.importorskip("stable_baselines3")
    import torch

    from agents.controllers import make_controller
    from agents.controllers.residual import NativeResidual

    env = sj_gym.make("sj_gym/SyntheticJetRandomized-v0")
    ctrl = make_controller(f"policy:{ROOT / 'policies' / 'residual-ppo' / 'SyntheticJetRandomized-v0_1'}", env)
    with torch.no_grad():
        ctrl.model.policy.action_net.weight.zero_()
        ctrl.model.policy.action_net.bias.zero_()
    from agents.learning.forward import network_of

    ctrl.network = network_of(ctrl.model)
    paper = AdaptiveInverseController(ctrl._base.prior)
    native = NativeResidual(ctrl._base.prior, 3, RHO, "desired_control")
    batch = AdaptiveInverseController(ctrl._base.prior)
    obs, _ = env.reset(seed=4)
    ctrl.reset()
    paper.reset()
    batch.reset()
    rng = np.random.default_rng(0)
    for _ in range(300):
        a, b = ctrl.act(obs), paper.act(obs)
        np.testing.assert_array_equal(a, b)
        rows = np.stack([obs, obs + rng.normal(0, 0.1, 16).astype(np.float32), obs])
        held = native.hold(np.zeros((3, 6), np.float32))
        np.testing.assert_array_equal(native.action(rows, held, None), batch.act(rows))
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
    for hold in (2, 5, 20):
        r = ramp(hold, (4, 6))
        for _ in range(30):
            target = rng.uniform(-RHO, RHO, (4, 6))
            r.decide(target)
            steps = np.stack([r.next() for _ in range(hold)])
            if np.abs(steps).max() > RHO * (1 + 1e-12) or not np.allclose(steps[-1], target, rtol=0, atol=1e-12):
                return False
    return True


class OvershootRamp:
    """MUTANT: a ramp that overshoots its target halfway through the hold (leaves the box near its faces)."""

    def __init__(self, hold: int, shape: tuple[int, ...]) -> None:
        from agents.controllers.residual import CorrectionRamp

        self.inner = CorrectionRamp(hold, shape)

    def decide(self, target):  # noqa: ANN001, ANN201
        self.inner.decide(target)

    def next(self):  # noqa: ANN201
        d = self.inner.next()
        k, hold = self.inner._k, self.inner.hold
        return d + 0.5 * np.sin(np.pi * k / hold) * (self.inner._to - self.inner._from)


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
