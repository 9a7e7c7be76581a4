"""The augmented-error adaptive inverse (agents/controllers/augmented.py): what its docstring states, at rho = 1 deg
and past the reach's edges, and the mutations that would make it false.

Stated (continuous time, the paper's assumptions): V_a = e_a^T P e_a + sum theta~^2 / gamma never rises, whatever the
correction and whatever saturates; so the estimates stay in {sum theta~^2 / gamma <= V_a(0)}; e = e_a + x_Delta; with
no correction and nothing saturated it is the paper's controller bit for bit. Sampled at dt, V_a may rise per step by
the local error of zero-order hold and forward Euler only: halving dt cuts the largest rise by about 4 (>= 3 here).
"""

from __future__ import annotations

import numpy as np
import pytest

import sj_gym
from agents.controllers.adaptive_inverse import AdaptiveInverseController
from agents.controllers.augmented import AugmentedErrorInverse
from tests.test_guarantee import _effective_truth, greedy, mixed_vertex, nearest_edge, random_box, upper_vertex

RHO = 1.0


def past_both_edges(e, ud, lo, hi, B, P, k, rho):  # noqa: ANN001, ANN201 - every array commanded past an edge
    """Even arrays 5 deg past the reach's upper edge, odd ones 5 deg past its lower edge: every jet saturates."""
    return np.where(np.arange(6) % 2 == 0, hi - ud + 5.0, lo - ud - 5.0)


def far_below(e, ud, lo, hi, B, P, k, rho):  # noqa: ANN001, ANN201 - every array 20 deg under the reach
    return lo - ud - 20.0


class PlainError(AugmentedErrorInverse):
    """MUTANT: the laws see e, not e_a (the paper's laws under a correction: today's residual design unlimited)."""

    def law_error(self, e):  # noqa: ANN001, ANN201
        return e


class CommandedRegressor(AugmentedErrorInverse):
    """MUTANT: the regressor of the commanded deflection, (theta2 - command) / theta1, where the jets got a saturated v."""

    def theta1_rate(self, ePb, exact, margin, v):  # noqa: ANN001, ANN201
        return -self.gamma1 * ePb * margin / self.theta1


class NoShortfall(AugmentedErrorInverse):
    """MUTANT: x_Delta driven by the correction alone, saturation's shortfall left out."""

    def drive(self, delta, shortfall):  # noqa: ANN001, ANN201
        return delta


def _flight(env_id: str, adversary, cls: type = AugmentedErrorInverse, dt: float | None = None, seconds: float = 20.0) -> dict:  # noqa: ANN001
    """V_a per step (the jets' effective truth, read by the test), the estimates' part of it, and the controller."""
    env = sj_gym.make(env_id, **({} if dt is None else {"dt": dt})).unwrapped
    obs, _ = env.reset(seed=0)
    ctrl = cls(env.prior)
    ctrl.reset()
    th1, th2, k3 = _effective_truth(env)
    p = ctrl.prior
    P, B = p.design.P, p.plant.B

    def parts() -> tuple[float, float]:
        ea = env._w[:3] - env._w[3:6] - ctrl.x_delta
        est = float(np.sum((ctrl.theta1 - th1) ** 2) / ctrl.gamma1 + np.sum((ctrl.theta2 - th2) ** 2) / ctrl.gamma2)
        est += float(np.sum((ctrl.k3 - k3) ** 2) / ctrl.gamma3) if ctrl.disturbance else 0.0
        return float(ea @ P @ ea) + est, est

    V, E = map(list, zip(parts(), strict=True))
    for k in range(round(seconds / p.dt)):
        e = env._w[:3] - env._w[3:6]
        ud = ctrl.desired_control(obs[:3], obs[6], obs[7:13], ctrl.k3 if ctrl.disturbance else None)
        lo, hi = ctrl.reach()
        obs, _, terminated, _, _ = env.step(ctrl.act(obs, ud_correction=adversary(e, ud, lo, hi, B, P, k, RHO)))
        if terminated:  # the envelope: x itself left it (bounded states are regional), V_a is still defined until then
            break
        v, est = parts()
        V.append(v)
        E.append(est)
    return {"V": np.array(V), "est": np.array(E), "ctrl": ctrl, "terminated": terminated}


ADVERSARIES = [greedy, nearest_edge, upper_vertex, mixed_vertex, random_box, past_both_edges, far_below]


@pytest.mark.parametrize("env_id", ["sj_gym/SyntheticJetDisturbed-v0", "sj_gym/SyntheticJetRandomized-v0"])
@pytest.mark.parametrize("adversary", ADVERSARIES, ids=lambda a: a.__name__)
def test_va_never_rises_and_the_estimates_stay_in_their_set_under_any_correction(env_id: str, adversary) -> None:  # noqa: ANN001
    f1 = _flight(env_id, adversary)
    f2 = _flight(env_id, adversary, dt=0.005)
    V1, V2 = f1["V"], f2["V"]
    rise1, rise2 = np.diff(V1).clip(min=0), np.diff(V2).clip(min=0)
    assert V1.max() <= V1[0] * (1 + 1e-9) and V2.max() <= V2[0] * (1 + 1e-9)  # never above V_a(0)
    assert np.all(f1["est"] <= V1[0] * (1 + 1e-9))  # the estimates' set: no drift
    assert rise1.max() / max(rise2.max(), 1e-300) >= 3.0  # what rises is the O(dt^2) sampling error
    assert V1[-1] < V1[0]
    if adversary in (past_both_edges, far_below):  # every jet saturated: the guarantee does not need the reach
        c = f1["ctrl"]  # every array past the reach at every step flown (a saturation, or (7) violated: v = v_max)
        assert c.saturations + c.assumption7_violations >= 6 * (len(V1) - 1) and c.certificate()["shortfall_peak"] > 4
    else:
        assert f1["ctrl"].saturations == 0 and not f1["terminated"]


@pytest.mark.parametrize(
    ("mutant", "adversary", "env_id"),
    [
        (PlainError, greedy, "sj_gym/SyntheticJetDisturbed-v0"),
        (CommandedRegressor, far_below, "sj_gym/SyntheticJetRandomized-v0"),
        (NoShortfall, past_both_edges, "sj_gym/SyntheticJetDisturbed-v0"),
    ],
)
def test_each_mutation_makes_va_rise(mutant: type, adversary, env_id: str) -> None:  # noqa: ANN001
    """Each under the adversary it exposes (the same ones the controller passes above)."""
    f = _flight(env_id, adversary, cls=mutant)
    assert f["V"].max() > f["V"][0] * 1.01, (mutant.__name__, f["V"].max() / f["V"][0])


@pytest.mark.parametrize("env_id", ["sj_gym/SyntheticJet-v0", "sj_gym/SyntheticJetDisturbed-v0"])
def test_no_correction_and_nothing_saturated_is_the_paper_controller_bit_for_bit(env_id: str) -> None:
    env = sj_gym.make(env_id)
    paper, mine = AdaptiveInverseController(env.unwrapped.prior), AugmentedErrorInverse(env.unwrapped.prior)
    obs, _ = env.reset(seed=0)
    for _ in range(10_000):
        a = paper.act(obs)
        np.testing.assert_array_equal(mine.act(obs), a)
        obs, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            break
    for name in ("theta1", "theta2", "k3"):
        np.testing.assert_array_equal(getattr(mine, name), getattr(paper, name), err_msg=name)
    assert paper.saturations == 0 and not mine.x_delta.any() and mine.certificate()["shortfall_peak"] == 0


def test_the_tracking_error_is_e_a_plus_the_linear_response_to_the_correction() -> None:
    """x_Delta against its own definition integrated apart (forward Euler of A_m x + B drive, the drive rebuilt from
    the applied voltages), and e = e_a + x_Delta: what the certificate accounts for."""
    env = sj_gym.make("sj_gym/SyntheticJetDisturbed-v0").unwrapped
    ctrl = AugmentedErrorInverse(env.prior)
    obs, _ = env.reset(seed=0)
    p = ctrl.prior
    Am, B, dt, x_delta = p.reference_model, p.plant.B, p.dt, np.zeros(3)
    for k in range(500):
        ud = ctrl.desired_control(obs[:3], obs[6], obs[7:13], ctrl.k3)
        lo, hi = ctrl.reach()
        delta = (
            past_both_edges(None, ud, lo, hi, None, None, k, RHO)
            if k % 100 < 30
            else mixed_vertex(None, ud, lo, hi, None, None, k, RHO)
        )
        th1, th2 = ctrl.theta1.copy(), ctrl.theta2.copy()
        a = ctrl.act(obs, ud_correction=delta)
        v = np.clip(th1 / np.where(th2 - ud - delta > 0, th2 - ud - delta, np.nan), p.v_min, p.v_max)
        v = np.where(np.isnan(v), p.v_max, v)
        x_delta = x_delta + dt * (Am @ x_delta + B @ (th2 - th1 / v - ud))  # u_hat(v) - u_d
        np.testing.assert_allclose(ctrl.x_delta, x_delta, rtol=1e-9, atol=1e-12)
        obs, *_ = env.step(a)
    assert np.linalg.norm(x_delta) > 0.01  # the correction did move the response


def test_a_batch_keeps_each_rows_state_and_restarts_a_row_alone() -> None:
    """The residual pipeline's batched base (BatchedBase) on the augmented controller: per-row estimates and x_Delta,
    rows left alone while inactive, one row restarted; each row is the single controller, bit for bit."""
    from agents.controllers.residual import BatchedBase

    prior = sj_gym.make("sj_gym/SyntheticJetDisturbed-v0").unwrapped.prior
    batch, singles = BatchedBase(prior, 3, AugmentedErrorInverse), [AugmentedErrorInverse(prior) for _ in range(3)]
    rng = np.random.default_rng(0)
    obs = rng.normal(0, 0.5, (60, 3, 16))
    corr = rng.uniform(-6, 6, (60, 3, 6))  # past the reach at times: x_Delta moves
    for k in range(60):
        active = np.array([True, not 10 <= k < 20, True])
        if k == 25:
            batch.reset_rows(np.array([False, False, True]))
            singles[2].reset()
        a = batch.act(obs[k], active, ud_correction=corr[k])
        for i in np.flatnonzero(active):
            np.testing.assert_array_equal(a[i], singles[i].act(obs[k, i], ud_correction=corr[k, i]), err_msg=f"{k} {i}")
            np.testing.assert_array_equal(batch.ctrl.x_delta[i], singles[i].x_delta)
    assert all(np.abs(s.x_delta).max() > 0 for s in singles)
