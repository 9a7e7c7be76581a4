"""The learned contenders: each trains, saves, loads and evaluates (batched as one at a time); residual PPO on the adaptive
inverse, recurrent PPO, the generalist training distribution."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import sj_gym
from agents.cli.commands import run_cli, train_main
from agents.controllers import make_controller
from agents.controllers.adaptive_inverse import AdaptiveInverseController
from agents.controllers.residual import ResidualOnAdaptiveInverse, residual_action
from sj_gym.model import Randomization

ROOT = Path(__file__).resolve().parents[1]
TINY = """
sj_gym/SyntheticJetRandomized-v0:
  n_timesteps: 512
  n_envs: 2
  action_repeat: 5
  train_episode_seconds: 5.0
  train_env_kwargs: {sensor_noise: 0.03, randomization: {fault_probability: 0.5, fault_window: [0.0, 5.0]}}
  train_lagged_envs: 1
  normalize: {norm_obs: false, norm_reward: true}
  obs_scale: [0.1, 0.002, 0.5, 0.1, 0.002, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.01, 0.001, 0.05]
  n_steps: 64
  batch_size: 64
  n_epochs: 1
  eval_freq: 256
  policy_kwargs: {net_arch: [16], log_std_init: -2.0}
"""
RESIDUAL = "  residual_action_bound: 0.2\n"
RECURRENT = "  policy: MlpLstmPolicy\n"
# the off-policy learners' own arguments in place of PPO's rollout settings
OFF_POLICY = "  buffer_size: 2000\n  learning_starts: 64\n  batch_size: 32\n  train_freq: 1\n  gradient_steps: 1\n  tau: 0.01\n"
COST = "  effort_penalty: 5.0e-5\n  smoothness_penalty: 2.0e-4\n"
UD = "  residual_bound: 0.5\n"


def _train(tmp: Path, algo: str, extra: str) -> Path:
    hp = tmp / f"{algo}.yml"
    text = TINY.replace("  policy_kwargs: {net_arch: [16], log_std_init: -2.0}\n", "")
    if "buffer_size" in extra:  # SAC / TQC: no rollout settings
        text = text.replace("  n_steps: 64\n  batch_size: 64\n  n_epochs: 1\n", "")
    pk = "  policy_kwargs: {net_arch: [16], log_std_init: -2.0" + (
        ", lstm_hidden_size: 8}\n" if algo == "recurrent-ppo" else ", n_quantiles: 5}\n" if algo.endswith("tqc") else "}\n"
    )
    hp.write_text(text + extra + pk)
    run_dir = tmp / algo
    args = ["--algo", algo, "--env-id", "sj_gym/SyntheticJetRandomized-v0", "--hyperparams", str(hp)]
    args += ["--run-dir", str(run_dir), "--env-kwargs", '{"duration": 5.0}', "--compare", "false"]
    # train.py's own entry point, in this process (its flags, its run folder; a subprocess would add 3-4 s of imports
    # per contender, and tests/test_scripts.py already runs train.py as a process)
    assert run_cli(train_main, args) == 0
    return run_dir


def test_a_zero_residual_is_the_adaptive_inverse_and_the_correction_is_bounded() -> None:
    env = ResidualOnAdaptiveInverse(gym.make("sj_gym/SyntheticJetDisturbed-v0"), bound=0.2)
    ref_env = gym.make("sj_gym/SyntheticJetDisturbed-v0")
    ref = AdaptiveInverseController(ref_env.unwrapped.prior)
    obs, _ = env.reset(seed=0)
    ref_obs, _ = ref_env.reset(seed=0)
    for _ in range(300):  # r = 0: the paper's controller, bit for bit
        a = ref.act(ref_obs)
        np.testing.assert_array_equal(obs[16:], a)  # the policy sees the base command
        obs, r, *_ = env.step(np.zeros(6, np.float32))
        ref_obs, ref_r, *_ = ref_env.step(a)
        np.testing.assert_array_equal(obs[:16], ref_obs)
        assert r == ref_r
    rng = np.random.default_rng(0)
    base = rng.uniform(-1, 1, (100, 6)).astype(np.float32)
    applied = residual_action(base, rng.uniform(-5, 5, (100, 6)), 0.2)
    assert np.all(np.abs(applied - base) <= 0.2 + 1e-6) and np.all(np.abs(applied) <= 1)


def test_fault_randomization_draws_the_suites_kinds_and_is_validated() -> None:
    rz = Randomization(fault_probability=1.0, fault_window=(10.0, 20.0))
    rng = np.random.default_rng(0)
    kinds = []
    for _ in range(300):
        truth, *_ = rz.sample(rng, sj_gym.Truth())
        assert truth.faults and all(10 <= f.time <= 20 for f in truth.faults)
        kinds += [f.kind for f in truth.faults]
        assert all(0.3 <= f.value <= 0.8 for f in truth.faults if f.kind == "loss")
    assert set(kinds) == {"loss", "dead", "stuck"}
    # probability 0: no fault and the same draws as without the option
    a = Randomization().sample(np.random.default_rng(5), sj_gym.Truth())
    b = Randomization(fault_probability=0.0).sample(np.random.default_rng(5), sj_gym.Truth())
    assert not b[0].faults and np.array_equal(a[0].theta1, b[0].theta1) and np.array_equal(a[1], b[1])
    with pytest.raises(ValueError, match=r"randomization.fault_probability: expected a probability in \[0, 1\], got 1.5"):
        Randomization(fault_probability=1.5)
    with pytest.raises(ValueError, match=r"randomization.fault_window: expected low <= high, got \(5.0, 1.0\)"):
        Randomization(fault_window=(5.0, 1.0))


def test_paper_jets_probability_puts_the_papers_jets_in_the_mix() -> None:
    """With probability p an episode keeps the scenario's own jets and k3* (Tables 2-3), else a draw; x(0), x_m(0) and
    faults are drawn either way; p = 0 leaves the stream as without the option."""
    base = sj_gym.with_overrides("randomized").truth
    rz = Randomization(paper_jets_probability=0.25)
    rng = np.random.default_rng(0)
    paper = 0
    for _ in range(400):
        truth, x0, _ = rz.sample(rng, base)
        same = np.array_equal(truth.theta1, base.theta1) and np.array_equal(truth.theta2, base.theta2)
        assert same == np.array_equal(truth.k3, base.k3)
        assert np.all(np.abs(x0) <= 0.5)
        paper += same
    assert 0.25 - 0.07 < paper / 400 < 0.25 + 0.07  # binomial(400, 0.25): sd 0.022
    assert np.array_equal(base.theta1, sj_gym.with_overrides("paper").truth.theta1)  # Table 2
    a = Randomization().sample(np.random.default_rng(5), base)
    b = Randomization(paper_jets_probability=0.0).sample(np.random.default_rng(5), base)
    assert np.array_equal(a[0].theta1, b[0].theta1) and np.array_equal(a[1], b[1])
    with pytest.raises(ValueError, match=r"randomization.paper_jets_probability: expected a probability in \[0, 1\], got 2"):
        Randomization(paper_jets_probability=2)


def agents_metrics(u: np.ndarray, dt: float) -> tuple[float, float]:
    from agents.benchmark.episodes import _smoothness

    return float((u**2).sum() * dt), _smoothness(u, dt)


def test_control_cost_is_the_effort_and_smoothness_integrands() -> None:
    """The wrapper subtracts c_e dt ||u||^2 + c_s ||u_k - u_(k-1)||_1 per step (no rate term on an episode's first step),
    so over an episode the cost is c_e * control effort + c_s * (steps - 1) dt * smoothness, with the metrics of
    agents.benchmark.episodes computed from the same episode."""
    from sj_gym.wrappers import ControlCost

    ce, cs = 3e-3, 2e-2
    plain, wrapped = (
        gym.make("sj_gym/SyntheticJetRandomized-v0"),
        ControlCost(gym.make("sj_gym/SyntheticJetRandomized-v0"), ce, cs),
    )
    ctrl = AdaptiveInverseController(plain.unwrapped.prior)
    for seed in (3, 4):  # two episodes: the rate term restarts at reset
        o1, _ = plain.reset(seed=seed)
        o2, _ = wrapped.reset(seed=seed)
        ctrl.reset()
        diff, us = 0.0, []
        for _ in range(400):
            a = ctrl.act(o1)
            o1, r1, *_, info = plain.step(a)
            o2, r2, *_ = wrapped.step(a)
            diff += r1 - r2
            us.append(info["u"])
        u, dt = np.array(us), plain.unwrapped.scenario.dt
        expected = ce * (u**2).sum() * dt + cs * np.abs(np.diff(u, axis=0)).sum()
        assert diff == pytest.approx(expected, rel=1e-9)
        metrics = agents_metrics(u, dt)  # agents.benchmark.episodes's control_effort and smoothness_u of the same u
        assert expected == pytest.approx(ce * metrics[0] + cs * metrics[1] * dt * (len(u) - 1) * 6, rel=1e-9)
    with pytest.raises(ValueError, match=r"smoothness: expected a finite number >= 0, got -1"):
        ControlCost(plain, 0.0, -1)


def test_robust_error_reward_is_the_cauchy_loss_of_the_true_error_and_the_ise_below_its_scale() -> None:
    """Per step -dt s^2 log1p(||e||^2 / s^2) of info["e"] (the true error: noisy sensors do not enter it); for ||e|| << s
    the env's own -dt ||e||^2 to within dt ||e||^4 / (2 s^2) (the log's Taylor bound), and far above s compressed."""
    from sj_gym.wrappers import RobustErrorReward

    kw = {"sensor_noise": 0.05}
    plain = gym.make("sj_gym/SyntheticJetRandomized-v0", **kw)
    ctrl = AdaptiveInverseController(plain.unwrapped.prior)
    dt = plain.unwrapped.scenario.dt
    for s in (0.05, 30.0):
        wrapped = RobustErrorReward(gym.make("sj_gym/SyntheticJetRandomized-v0", **kw), s)
        o1, _ = plain.reset(seed=3)
        wrapped.reset(seed=3)
        ctrl.reset()
        for _ in range(300):
            a = ctrl.act(o1)
            o1, r1, *_, info = plain.step(a)
            _, r2, *_ = wrapped.step(a)
            e2 = float((np.asarray(info["e"], dtype=np.float64) ** 2).sum())
            assert r2 == pytest.approx(-dt * s**2 * np.log(1.0 + e2 / s**2), rel=1e-9)
            assert r1 == pytest.approx(-dt * e2, rel=1e-5)  # the env's reward is the ISE's integrand of the same e
            assert r1 <= r2 <= r1 + dt * e2**2 / (2 * s**2) + 1e-15  # log1p(z) in [z - z^2/2, z]
    with pytest.raises(ValueError, match=r"scale: expected a finite number > 0 \(deg/s\), got 0"):
        RobustErrorReward(plain, 0.0)


@pytest.mark.parametrize(
    ("algo", "extra"),
    [
        ("residual-ppo", RESIDUAL),
        ("residual-ppo", UD + COST),
        ("recurrent-ppo", RECURRENT),
        ("sac", OFF_POLICY + COST),
        ("tqc", OFF_POLICY),
        ("residual-sac", OFF_POLICY + UD),
        ("residual-tqc", OFF_POLICY + RESIDUAL),
        ("sbx-sac", OFF_POLICY + COST),  # SB3's SAC in JAX (the jax extra): its Flax actor through the same forward pass
        ("sbx-residual-sac", OFF_POLICY + UD),
    ],
)
def test_each_contender_trains_loads_and_evaluates_batched_as_one_at_a_time(tmp_path: Path, algo: str, extra: str) -> None:
    """train.py --algo, then the controller on a suite: the batched path gives the sequential path's bits."""
    from agents.benchmark.runner import parse_controllers, run_suite
    from tests.test_benchmark import on_the_single_env, short_suite, without_wall

    run_dir = _train(tmp_path, algo, extra)
    cfg = json.loads((run_dir / "config.json").read_text())
    assert cfg["algo"] == algo and (run_dir / "COMPLETE").exists()
    env = sj_gym.make("sj_gym/SyntheticJetRandomized-v0")
    ctrl = make_controller(f"ppo:{run_dir}", env)
    obs, _ = env.reset(seed=1)
    for _ in range(20):
        a = ctrl.act(obs)
        assert a.shape == (6,) and np.all(np.abs(a) <= 1)
        obs, *_ = env.step(a)
    suite = short_suite("array-failure")
    specs = parse_controllers(f"c=ppo:{run_dir}")
    assert without_wall(run_suite(suite, specs).records) == without_wall(on_the_single_env(suite, specs))


def test_train_refuses_an_algo_that_does_not_match_its_hyperparameters(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """Each is train.py's one ``error:`` line and exit status 2 (its entry point, in this process), before any work."""
    cases = [
        (
            ["--algo", "a2c"],
            "--algo: expected one of ['ppo', 'residual-ppo', 'recurrent-ppo', 'sac', 'tqc', 'residual-sac', 'residual-tqc', 'sbx-sac', 'sbx-residual-sac', 'jax-ppo'], got 'a2c'",
        ),
        (
            ["--algo", "sac", "--hyperparams", str(ROOT / "configs" / "ppo.yml")],
            "key(s) ['clip_range', 'gae_lambda', 'max_grad_norm', 'n_epochs', 'n_steps'] do not apply to --algo sac",
        ),
        (
            ["--algo", "residual-sac", "--hyperparams", str(ROOT / "configs" / "sac.yml")],
            "expected residual_bound or residual_action_bound > 0",
        ),
        (
            ["--algo", "residual-ppo", "--hyperparams", str(ROOT / "configs" / "ppo.yml")],
            "expected residual_bound or residual_action_bound > 0",
        ),
        (["--algo", "ppo", "--hyperparams", str(ROOT / "configs" / "recurrent-ppo.yml")], "expected policy MlpPolicy"),
    ]
    for args, message in cases:
        assert run_cli(train_main, [*args, "--run-dir", str(tmp_path / "r")]) == 2
        err = capsys.readouterr().err
        assert message in err and err.startswith("error: ") and len(err.strip().splitlines()) == 1, err
        assert not (tmp_path / "r").exists()


class _Spy(gym.Wrapper):
    """Records the actions the wrapped env receives."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.received: list[np.ndarray] = []

    def step(self, action):  # noqa: ANN001, ANN201
        self.received.append(np.array(action))
        return self.env.step(action)


@pytest.mark.parametrize("r", [1.0, -1.0, 0.37, 5.0])
def test_a_nonzero_residual_moves_the_command_by_exactly_the_bounded_correction(r: float) -> None:
    """Stepped with r != 0, the env receives clip(a_inv + bound * clip(r, -1, 1), -1, 1), a_inv the base command the
    policy observed (a wrong bound, or an unclipped r, shows here)."""
    bound = 0.2
    spy = _Spy(gym.make("sj_gym/SyntheticJetDisturbed-v0"))
    env = ResidualOnAdaptiveInverse(spy, bound=bound)
    obs, _ = env.reset(seed=0)
    moved = 0
    for k in range(200):
        residual = np.full(6, r if k % 2 == 0 else -r, np.float32)
        a_inv = obs[16:]
        obs, *_ = env.step(residual)
        expected = np.clip(a_inv + bound * np.clip(residual, -1, 1), -1, 1)
        np.testing.assert_allclose(spy.received[-1], expected, rtol=0, atol=1e-6)
        moved += int(np.any(np.abs(spy.received[-1] - a_inv) > 0.5 * bound * min(abs(r), 1)))
    assert moved > 100  # the correction really moved the command (not everything sat at the clip)


def _lyapunov(env, ctrl) -> float:  # noqa: ANN001 - Eq. 18 (with Eq. 28's k3 term); a test may read the truth
    tr = env.reveal_truth()
    e = env._w[:3] - env._w[3:6]
    v = float(e @ env.prior.design.P @ e)
    v += float(np.sum((ctrl.theta1 - tr.theta1) ** 2) / ctrl.gamma1 + np.sum((ctrl.theta2 - tr.theta2) ** 2) / ctrl.gamma2)
    return v + (float(np.sum((ctrl.k3 - tr.k3) ** 2) / ctrl.gamma3) if ctrl.disturbance else 0.0)


def _adversarial_flight(rho: float, dt: float, seconds: float) -> dict:
    """The paper scenario with the worst bounded correction of u_d, delta_i = rho sign((B^T P e)_i), which maximizes
    2 e^T P B delta; per step V, the predicted dV = dt (-e^T Q e + 2 e^T P B delta), and the running int ||e||^2."""
    from sj_gym.env import SyntheticJetEnv

    env = SyntheticJetEnv("paper", dt=dt)
    ctrl = AdaptiveInverseController(env.prior)
    obs, _ = env.reset(seed=0)
    ctrl.reset()
    P, B, Am = env.prior.design.P, env.prior.plant.B, env.prior.reference_model
    Q = -(P @ Am + Am.T @ P)
    V, pred, ise = [_lyapunov(env, ctrl)], [], [0.0]
    for _ in range(round(seconds / dt)):
        e = env._w[:3] - env._w[3:6]
        delta = rho * np.sign(B.T @ P @ e)
        obs, _, terminated, _, info = env.step(ctrl.act(obs, ud_correction=delta))
        assert not terminated
        V.append(_lyapunov(env, ctrl))
        pred.append(dt * (-(e @ Q @ e) + 2 * e @ P @ B @ delta))
        ise.append(ise[-1] + float(info["e"] @ info["e"]) * dt)
    lam = float(np.linalg.eigvalsh(Q).min())
    beta = float(np.linalg.norm(P @ B, 2) * rho * np.sqrt(6))
    return {"V": np.array(V), "pred": np.array(pred), "ise": np.array(ise), "lam": lam, "beta": beta, "dt": dt,
            "diag": ctrl.diagnostics()}  # fmt: skip


def test_the_desired_control_residual_keeps_the_lyapunov_identity() -> None:
    """V' = -e^T Q e + 2 e^T P B delta exactly in continuous time (the laws still cancel the parameter term): the
    per-step mismatch of the sampled V sums to O(dt), halving with dt. (Laws fed the uncorrected regressor, as in
    the action-residual variant, leave an uncancelled term: the mismatch then stops halving; checked by mutation.)"""
    mismatch = []
    for dt in (0.01, 0.005, 0.0025):
        f = _adversarial_flight(0.2, dt, 10.0)
        assert f["diag"] == {
            "assumption7_violations": 0,
            "saturations": 0,
            "reach_exit_step": -1,
        }  # the derivation's assumptions hold
        mismatch.append(np.abs(np.diff(f["V"]) - f["pred"]).sum())
    assert mismatch[1] <= 0.6 * mismatch[0] and mismatch[2] <= 0.6 * mismatch[1], mismatch
    assert mismatch[-1] < 0.1 * np.abs(f["pred"]).sum()  # and small against the predicted changes themselves


def test_the_derived_bound_holds_under_an_adversarial_residual() -> None:
    """int_0^t ||e||^2 <= 2 (V(0) - V(t)) / lambda + 4 beta^2 t / lambda^2 and V(t) <= V(0) + 2 beta^2 t / lambda along
    100 s of the paper scenario with the worst residual of bound 0.2 deg; the bound is not vacuous (the residual
    really hurts, and the tracking error uses most of the bound)."""
    f = _adversarial_flight(0.2, 0.01, 100.0)
    assert f["diag"] == {"assumption7_violations": 0, "saturations": 0, "reach_exit_step": -1}
    t = np.arange(len(f["V"])) * f["dt"]
    lam, beta, V, ise = f["lam"], f["beta"], f["V"], f["ise"]
    bound = 2 * (V[0] - V) / lam + 4 * beta**2 * t / lam**2
    assert np.all(ise <= bound * (1 + 1e-3) + 1e-12), float(np.max(ise[1:] / bound[1:]))
    assert np.all(V <= V[0] + 2 * beta**2 * t / lam + 1e-9)
    calm = _adversarial_flight(0.0, 0.01, 100.0)["ise"][-1]
    assert ise[-1] >= 10 * calm and np.max(ise[1:] / bound[1:]) >= 0.5


def test_a_desired_control_residual_of_zero_is_the_paper_controller_and_r_moves_u_d_by_the_bound() -> None:
    from agents.controllers.residual import ResidualOnDesiredControl, desired_control_correction

    spy = _Spy(gym.make("sj_gym/SyntheticJetDisturbed-v0"))
    env = ResidualOnDesiredControl(spy, bound_deg=0.5)
    shadow_env = gym.make("sj_gym/SyntheticJetDisturbed-v0")
    shadow = AdaptiveInverseController(shadow_env.unwrapped.prior)
    obs, _ = env.reset(seed=0)
    s_obs, _ = shadow_env.reset(seed=0)
    rng = np.random.default_rng(0)
    for k in range(300):
        r = np.zeros(6, np.float32) if k < 150 else rng.uniform(-3, 3, 6).astype(np.float32)  # r = 0, then r != 0
        np.testing.assert_array_equal(obs[:16], s_obs)
        np.testing.assert_array_equal(obs[16:], shadow.preview(s_obs))  # the policy sees the uncorrected command
        expected = shadow.act(s_obs) if k < 150 else shadow.act(s_obs, ud_correction=desired_control_correction(r, 0.5))
        obs, rew, *_ = env.step(r)
        s_obs, s_rew, *_ = shadow_env.step(expected)
        np.testing.assert_array_equal(spy.received[-1], expected)
        assert rew == s_rew
    assert np.abs(desired_control_correction(np.full(6, 5.0), 0.5)).max() == 0.5


@pytest.mark.parametrize(
    ("raw", "match"),
    [
        ({"residual_ramp": True, "residual_action_bound": 0.2, "action_repeat": 5}, r"got 0.0, 5"),  # on the action
        ({"residual_ramp": True, "residual_bound": 1.0, "action_repeat": 1}, r"got 1.0, 1"),  # no hold to ramp over
        ({"residual_ramp": True, "action_repeat": 5}, r"expected residual_bound > 0"),  # no residual
        ({"residual_ramp": "yes"}, r"toy: residual_ramp expected true or false, got 'yes'"),
        ({"residual_obs_mean": True, "residual_action_bound": 0.2, "action_repeat": 5},
         r"toy: residual_obs_mean applies to a residual on the desired deflection .* got 0.0, 5"),
        ({"residual_obs_mean": 1}, r"residual_obs_mean expected true or false, got 1"),
    ],
)  # fmt: skip
def test_a_residual_ramp_or_hold_mean_that_does_not_apply_is_an_error(raw: dict, match: str) -> None:
    from agents.learning.hyperparams import HyperparameterError, TrainingSpec

    with pytest.raises(HyperparameterError, match=match):
        TrainingSpec.from_mapping(raw, "toy")
    ok = {"residual_bound": 1.0, "action_repeat": 20}
    spec = TrainingSpec.from_mapping({**ok, "residual_ramp": True, "residual_obs_mean": True}, "toy")
    assert spec.residual_ramp and spec.residual_obs_mean


def test_the_residual_hold_in_closed_form_and_its_errors() -> None:
    """The one copy of the hold's bookkeeping (ResidualHold, flown by the wrapper, the native batch and
    PolicyController) checks its inputs where a caller builds it outside the hyperparameter file."""
    from agents.controllers.residual import ResidualHold, ResidualOnDesiredControl

    with pytest.raises(ValueError, match=r"apply to a hold \(action_repeat\) > 1, got 1"):
        ResidualHold(1.0, 1, (6,), ramp=True)
    with pytest.raises(ValueError, match=r"apply to a hold \(action_repeat\) > 1, got 0"):
        ResidualHold(1.0, 0, (6,), mean=True)
    with pytest.raises(ValueError, match=r"residual_bound .* expected a number in \(0, 10\], got 0.0"):
        ResidualOnDesiredControl(gym.make("sj_gym/SyntheticJet-v0"), 0.0)
    held = ResidualHold(0.5, 3, (6,))
    assert held.due  # a decision at the start
    np.testing.assert_array_equal(held.decide(np.full(6, 4.0)), 0.5)  # clipped to the bound
    dues = []
    for _ in range(7):
        dues.append(held.due)
        np.testing.assert_array_equal(held.correction(), 0.5)  # without the ramp: held, a jump at each decision
    assert dues == [True, False, False, True, False, False, True]
    # the hold's mean, closed form: the start's observation alone, then the mean of the hold's observations (each base
    # step's after it), restarted at each decision; rows of a batch restart on their own
    mean = ResidualHold(0.5, 3, (2, 6), mean=True)
    seen = np.arange(2 * 22, dtype=np.float64).reshape(2, 22)
    mean.start(seen)
    np.testing.assert_array_equal(mean.policy_input(None), seen)
    mean.decide(np.zeros((2, 6)))
    for k in (1, 2, 3):
        mean.correction()
        mean.see(seen * k)
    np.testing.assert_allclose(mean.policy_input(None), 2.0 * seen)  # (1 + 2 + 3) / 3
    mean.start(-seen, np.array([True, False]))
    np.testing.assert_allclose(mean.policy_input(None), [-seen[0], 2.0 * seen[1]])


def test_a_ramped_hold_mean_policy_flies_as_the_training_wrapper() -> None:
    """PolicyController with residual_ramp and/or residual_obs_mean sends the env the same commands, step for step, as
    the training wrapper (ResidualOnDesiredControl with the same hold and options) fed the same
    policy's decisions on the wrapper's observations, across a reset; and each option changes the commands (the ramp
    from the first hold on, the hold's mean from the second)."""
    pytest.importorskip("stable_baselines3")
    from agents.controllers import make_controller
    from agents.controllers.residual import ResidualOnDesiredControl
    from agents.learning.policy import PolicyController

    env_id = "sj_gym/SyntheticJetRandomized-v0"
    env = sj_gym.make(env_id, sensor_noise=0.03)
    ctrl = make_controller(f"policy:{ROOT / 'policies' / 'residual-ppo' / 'SyntheticJetRandomized-v0_1'}", env)
    hold_steps, prior = ctrl.action_repeat, ctrl.base.prior
    assert ctrl.spec.residual_bound > 0 and hold_steps > 1
    sent = {}
    for ramp, mean in ((False, False), (True, False), (False, True), (True, True)):
        spec = dataclasses.replace(ctrl.spec, residual_ramp=ramp, residual_obs_mean=mean)
        ctrl = PolicyController(ctrl.model, ctrl._obs_rms, ctrl._clip_obs, ctrl._eps, spec, ctrl.name, prior)
        inner = _Spy(sj_gym.make(env_id, sensor_noise=0.03))
        wrapper = ResidualOnDesiredControl(inner, ctrl.residual_bound, hold_steps, ramp, mean)
        wrapper.base = AdaptiveInverseController(prior)  # the policy's base: its training prior
        for seed in (4, 5):  # a reset between: the ramp and the mean restart
            obs, _ = env.reset(seed=seed)
            w_obs, _ = wrapper.reset(seed=seed)
            ctrl.reset()
            for k in range(3 * hold_steps + 1):
                if k % hold_steps == 0:
                    r = ctrl._decide(w_obs)  # the policy's decision on what the wrapper shows it
                a = ctrl.act(obs)
                w_obs, *_ = wrapper.step(r)
                np.testing.assert_array_equal(a, inner.received[-1])
                obs, *_ = env.step(a)
        sent[ramp, mean] = np.array(inner.received)
    jump = sent[False, False]
    assert np.abs(sent[True, False][:hold_steps] - jump[:hold_steps]).max() > 1e-6  # the ramp is not the jump
    np.testing.assert_array_equal(sent[False, True][:hold_steps], jump[:hold_steps])  # the first decision reads the reset obs
    assert (
        np.abs(sent[False, True][hold_steps : 2 * hold_steps] - jump[hold_steps : 2 * hold_steps]).max() > 1e-6
    )  # then the hold's mean
