"""The paper's printed numbers of Sec. VII, and closed-form checks of the model pieces.

Expected values are typed from the paper (4 printed decimals, so tolerance 6e-5 unless
a print slip is documented), never from our own output.
"""

from __future__ import annotations

import numpy as np
import pytest

from sj_gym import BASELINE_JET, Jet, Plant, Prior, array_parameters, design_control
from sj_gym.model import ActionMap, jet_deflection

PRINT_TOL = 6e-5  # half a unit in the 4th printed decimal, plus the paper's own rounding of A and B


@pytest.fixture(scope="module")
def prior() -> Prior:
    return Prior()


def test_care_solution_p1(prior: Prior) -> None:
    expected = [[0.2202, 0.0, -1.7969], [0.0, 0.0029, 0.0], [-1.7969, 0.0, 15.2286]]
    np.testing.assert_allclose(prior.design.P1, expected, atol=PRINT_TOL)


def test_lqr_gain_k1(prior: Prior) -> None:
    expected = [
        [-0.0708, 0.0003, 0.5679],
        [0.0708, 0.0003, -0.5679],
        [0.0913, 0.0005, -0.8058],
        [-0.0913, 0.0005, 0.8058],
        [-0.4365, -0.0001, 3.6948],
        [0.4365, -0.0001, -3.6948],
    ]
    np.testing.assert_allclose(prior.design.K1, expected, atol=PRINT_TOL)


def test_reference_model_matrix_eq33(prior: Prior) -> None:
    expected = [[-61.1446, 0, -7.5238], [0, -174.3473, 0], [-7.1579, 0, -1.4007]]
    np.testing.assert_allclose(prior.reference_model, expected, atol=PRINT_TOL)


def test_open_and_closed_loop_poles(prior: Prior) -> None:
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(prior.plant.A).real), [-174.3472, -62.0293, 0.4477], atol=PRINT_TOL)
    np.testing.assert_allclose(
        np.sort(np.linalg.eigvals(prior.reference_model).real), [-174.3473, -62.0328, -0.5125], atol=PRINT_TOL
    )


def test_lyapunov_matrix_p(prior: Prior) -> None:
    expected = [[0.2137, 0, -1.1270], [0, 0.0287, 0], [-1.1270, 0, 9.6232]]
    np.testing.assert_allclose(prior.design.P, expected, atol=PRINT_TOL)
    # and it solves Eq. 15 with Q = 10 I
    Am = prior.reference_model
    np.testing.assert_allclose(prior.design.P @ Am + Am.T @ prior.design.P, -10 * np.eye(3), atol=1e-10)


def test_final_value_matrix_w(prior: Prior) -> None:
    """Eq. 34: W = -(A - B K1)^-1 B. Rows 1-2 match the print; row 3 has a print slip.

    The paper prints W[2, :4] = (0.0357, -0.0357, -0.0517, 0.0517); the printed A - B K1
    (Eq. 33) and B give (0.03545, -0.03545, -0.05129, 0.05129), as does the CARE design.
    We test the computed value, with the printed row 3 to 5e-4.
    """
    W = -np.linalg.solve(prior.reference_model, prior.plant.B)
    printed = np.array(
        [
            [-0.0081, 0.0081, 0.0026, -0.0026, -0.0292, 0.0292],
            [0.0003, 0.0003, 0.0005, 0.0005, -0.0001, -0.0001],
            [0.0357, -0.0357, -0.0517, 0.0517, 0.2333, -0.2333],
        ]
    )
    np.testing.assert_allclose(W[:2], printed[:2], atol=PRINT_TOL)
    np.testing.assert_allclose(W[2, 4:], printed[2, 4:], atol=PRINT_TOL)
    np.testing.assert_allclose(W[2, :4], printed[2, :4], atol=5e-4)
    # the independent route: the printed Eq. 33 matrix
    Am_printed = np.array([[-61.1446, 0, -7.5238], [0, -174.3473, 0], [-7.1579, 0, -1.4007]])
    np.testing.assert_allclose(
        -np.linalg.solve(Am_printed, prior.plant.B)[2, :4], [0.03545, -0.03545, -0.05129, 0.05129], atol=1e-4
    )


def test_bk2_and_final_value(prior: Prior) -> None:
    np.testing.assert_allclose(prior.Bk2, [-1.7517, 0.0, 0.3096], atol=PRINT_TOL)
    xm_inf = -np.linalg.solve(prior.reference_model, prior.Bk2) * 0.5  # Eq. 34, a = 0.5
    np.testing.assert_allclose(xm_inf, [-0.0752, 0.0, 0.4950], atol=1.2e-4)


def test_angular_accelerations_eq31_eq32(prior: Prior) -> None:
    """From x = 0: x' = B u. The paper prints x2' = -0.2955 for u1 = 5; B gives +0.2995 (sign and digit slip)."""
    u1 = np.array([5.0, 0, 0, 0, 0, 0])
    u2 = np.array([0, 5.0, 0, 0, 0, 0])
    np.testing.assert_allclose(prior.plant.B @ u1, [-1.146, 0.2995, -0.0420], atol=1e-12)
    np.testing.assert_allclose(prior.plant.B @ u2, [1.146, 0.2995, 0.0420], atol=1e-12)
    assert (prior.plant.B @ u1)[1] > 0  # not the printed -0.2955


def test_baseline_jet_sec_2d() -> None:
    """Sec. II.D: p1 = 15, p2 = p3 = 0.05, p4 = 5, f = 60, c = 2, U = 200 give u = 15 - 33.33 / v."""
    assert BASELINE_JET.theta2 == 15.0
    assert BASELINE_JET.theta1 == pytest.approx(100 / 3, abs=1e-12)  # 0.05^2 200^3 / (60 * 2 * 5)
    assert float(jet_deflection(np.array(2.0), BASELINE_JET.theta1, BASELINE_JET.theta2, 1.0)) == pytest.approx(15 - 100 / 6)


def test_array_aggregation_eq4() -> None:
    jets = [Jet(p1=10.0), Jet(p1=14.0, p4=10.0)]
    theta1, theta2 = array_parameters(jets, alpha=[0.25, 0.75])
    assert theta2 == pytest.approx(0.25 * 10 + 0.75 * 14)
    assert theta1 == pytest.approx(0.25 * (100 / 3) + 0.75 * (100 / 6))
    # the aggregated model equals the weighted sum of the jets' outputs at any v
    v = 2.7
    outputs = [j.theta2 - j.theta1 / v for j in jets]
    assert theta2 - theta1 / v == pytest.approx(0.25 * outputs[0] + 0.75 * outputs[1])


def test_action_map_round_trip_and_endpoints() -> None:
    m = ActionMap(1.0, 10.0)
    np.testing.assert_allclose(m.to_voltage(np.array([-1.0, 0.0, 1.0])), [1.0, np.sqrt(10.0), 10.0])
    a = np.linspace(-1, 1, 11)
    np.testing.assert_allclose(m.to_action(m.to_voltage(a)), a, atol=1e-14)


@pytest.mark.parametrize("a", [-1.0, 0.5, 3.0])
def test_design_matches_the_closed_form_for_a_decoupled_plant(a: float) -> None:
    """A = a I, B = [I 0] (so B R^-1 B^T = 2 I): the CARE 2 a p - 2 p^2 + 1 = 0 per axis gives
    p = (a + sqrt(a^2 + 2)) / 2, K1 = R^-1 B^T P1 = 2 [p I; 0], A_m = (a - 2 p) I and, from Eq. 15
    with Q = 10 I, P = 10 / (2 (2 p - a)) I; the prior's reference model is that A_m."""
    B = np.hstack([np.eye(3), np.zeros((3, 3))])
    plant = Plant(A=a * np.eye(3), B=B)
    p = (a + np.sqrt(a**2 + 2)) / 2
    design = design_control(plant)
    np.testing.assert_allclose(design.P1, p * np.eye(3), rtol=1e-10)
    np.testing.assert_allclose(design.K1, np.vstack([2 * p * np.eye(3), np.zeros((3, 3))]), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(design.P, 10 / (2 * (2 * p - a)) * np.eye(3), rtol=1e-10)
    prior = Prior(plant=plant)
    np.testing.assert_allclose(prior.reference_model, (a - 2 * p) * np.eye(3), rtol=1e-10, atol=1e-12)


def test_the_paper_design_is_solved_once_per_plant_and_shared_read_only(monkeypatch: pytest.MonkeyPatch) -> None:
    """A run builds its scenario's Prior several times: the CARE is solved once per nominal plant, and the shared
    design cannot be written; another plant gets its own."""
    from sj_gym import model

    real, calls = model.design_control, []
    monkeypatch.setattr(model, "design_control", lambda plant: calls.append(plant) or real(plant))
    monkeypatch.setattr(model, "_DESIGNS", {})
    a, b = model.Prior(), model.Prior()
    assert a.design is b.design and len(calls) == 1
    np.testing.assert_array_equal(a.design.P, real(model.Plant()).P)  # the shared design is the design
    with pytest.raises(ValueError, match="read-only"):
        a.design.K1[0, 0] = 0.0
    c = model.Prior(plant=model.Plant(A=model.Plant().A * 1.01))
    assert len(calls) == 2 and c.design is not a.design and not np.array_equal(c.design.K1, a.design.K1)
