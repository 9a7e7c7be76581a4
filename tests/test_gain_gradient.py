"""Gains tuned by gradient (agents/benchmark/gain_gradient.py): P solves Eq. 15 as scipy's solver does; the JAX closed
loop scores the search's validation episodes as the numba env does; its gradient is the finite difference's; the
descent keeps the proof's premises and the search's box."""

from __future__ import annotations

import numpy as np
import pytest

jax = pytest.importorskip("jax")
pytest.importorskip("optax")
jnp = jax.numpy

from agents.benchmark import gain_gradient as gg  # noqa: E402

NOISE_FREE = ("unknown-jets", "lagged-actuators")  # the twin equals the numba env on these (noise: in distribution only)
SECONDS = 20.0  # the validation episodes cut to their first 20 s (the search flies 100 s): the same code, 5x fewer steps


def _short(names: tuple[str, ...], n: int, **extra: object) -> dict:
    """The first ``n`` validation episodes of each condition, ``SECONDS`` long (and ``extra`` overrides)."""
    import dataclasses

    from sj_gym.suites import Episode, validation_conditions

    cut = {"duration": SECONDS, **extra}
    return {c: dataclasses.replace(s, episodes=tuple(Episode(e.env_id, e.seed, {**e.overrides, **cut}) for e in s.episodes))
            for c, s in validation_conditions(n).items() if c in names}  # fmt: skip


@pytest.fixture(scope="module")
def short() -> dict:
    """Two short validation episodes of each noise-free condition (built when a test asks: drawing the validation
    episodes resets an env, which collection should not pay for in every worker)."""
    return _short(NOISE_FREE, 2)


@pytest.fixture(scope="module")
def loop(short: dict):
    with jax.enable_x64(True):
        yield gg.ClosedLoop(suites=short)


@pytest.fixture(autouse=True)
def float64():
    with jax.enable_x64(True):
        yield


def test_p_solves_eq_15_as_scipys_lyapunov_solver() -> None:
    from scipy.linalg import solve_continuous_lyapunov

    import sj_gym

    am = sj_gym.make("sj_gym/SyntheticJet-v0").unwrapped.prior.reference_model
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = np.exp(rng.uniform(0, np.log(1000), 3))
        want = solve_continuous_lyapunov(am.T, -np.diag(q))  # A_m^T P + P A_m = -Q
        got = np.asarray(gg.lyapunov(jnp.asarray(am), jnp.asarray(q)))
        np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-13 * np.abs(want).max())
        assert np.all(np.linalg.eigvalsh(got) > 0)


def test_the_closed_loop_scores_the_search_episodes_as_the_numba_env(loop: gg.ClosedLoop, short: dict) -> None:
    """At the paper's gains and at the committed tuned ones, float32 actions as the numpy controller hands them: each
    episode's ISE, effort and smoothness equal the numba env's (gain_search.fly), every step of the episodes."""
    from agents.benchmark.gain_search import fly
    from agents.controllers.tuned import load_gains

    tuned = load_gains()
    metrics = jax.jit(lambda z: loop.metrics(z, cast=True))
    for gains, z in ((None, np.log(gg.PAPER)), (tuned, np.log([*(tuned[k] for k in gg.NAMES[:3]), *tuned["q"]]))):
        got, want = metrics(jnp.asarray(z)), fly(gains, suites=short)
        for c in NOISE_FREE:
            for k in ("ise", "effort", "smoothness"):
                np.testing.assert_allclose(np.asarray(got[c][k]), want[c][k], rtol=1e-7, err_msg=f"{c} {k}")
            np.testing.assert_array_equal(np.asarray(got[c]["terminated"]), want[c]["terminated"])


def test_an_episode_out_of_the_envelope_is_charged_as_the_benchmark_charges_it() -> None:
    """Validation episodes in a narrow envelope (x_max 0.5 deg/s) at the paper's gains: those that leave it are
    frozen there and charged 3 x_max^2 per second not flown, as the benchmark's ``ise_charged``; the numba env
    (gain_search.fly, the benchmark's runner and metrics) gives the same numbers."""
    from agents.benchmark.gain_search import fly

    narrow = _short(("unknown-jets",), 4, x_max=0.5)  # the third leaves within 2 s
    got = gg.ClosedLoop(suites=narrow).metrics(jnp.log(jnp.asarray(gg.PAPER)), cast=True)["unknown-jets"]
    want = fly(None, suites=narrow)["unknown-jets"]
    assert 0 < want["terminated"].sum() < len(want["terminated"])  # some leave, some stay: both branches
    np.testing.assert_array_equal(np.asarray(got["terminated"]), want["terminated"])
    for k in ("ise", "effort", "smoothness"):
        np.testing.assert_allclose(np.asarray(got[k]), want[k], rtol=1e-7, err_msg=k)


@pytest.mark.long
def test_the_gradient_is_the_central_difference(loop: gg.ClosedLoop) -> None:
    """d/dz of a smooth part of the objective (no max kink) against central differences. The observations are
    float32 (the env's), so the loop's value is flat between float32 roundings (about 1e-9 here): the step h = 1e-4
    keeps that noise below 1e-4 of the gradient's size."""
    metrics = jax.jit(loop.metrics)  # (the differences reuse its program: one compile of the loop fewer)
    base = metrics(jnp.log(jnp.asarray(gg.PAPER)))

    def of(m: dict) -> jax.Array:
        ratios = gg.surrogate(m, base)[1]
        return jnp.log(ratios["unknown-jets"]["ise"]) + jnp.log(ratios["lagged-actuators"]["effort"])

    z = jnp.log(jnp.asarray([5.0, 2.0, 0.5, 50.0, 20.0, 10.0]))
    grad = np.asarray(jax.jit(jax.grad(lambda z: of(loop.metrics(z))))(z))
    h = 1e-4
    fd = np.array([(of(metrics(z + h * e)) - of(metrics(z - h * e))) / (2 * h) for e in jnp.eye(6)])
    np.testing.assert_allclose(grad, fd, rtol=1e-3, atol=1e-4 * np.abs(fd).max())
    assert np.abs(grad).min() > 0  # every gain moves the loop


def test_the_descent_keeps_the_premises_and_the_box(monkeypatch: pytest.MonkeyPatch) -> None:
    """A huge step lands on the box's faces, never outside; where the objective is not finite (a stiff gain set
    whose sensitivity overflows: injected here below gamma1 = 0.1) the descent steps halfway back; the gains are
    positive, P > 0 (tuned_prior checks it); the scored objective is the search's on the numba env."""
    import sj_gym
    from agents.benchmark.gain_search import fly, objective, paired_ratios
    from agents.controllers.tuned import tuned_prior

    one = _short(("unknown-jets",), 1)
    metrics = gg.ClosedLoop.metrics

    def stiff(self: gg.ClosedLoop, z: jax.Array, cast: bool = False) -> dict:
        out = metrics(self, z, cast)
        return {c: {**m, "ise": jnp.where(z[0] < np.log(0.1), jnp.nan, 1.0) * m["ise"]} for c, m in out.items()}

    monkeypatch.setattr(gg.ClosedLoop, "metrics", stiff)
    rec = gg.descend(steps=2, lr=50.0, suites=one)
    zs = np.array([r["z"] for r in rec["iterates"]])
    assert len(zs) == 3 and np.all(zs >= gg.LOW - 1e-12) and np.all(zs <= gg.HIGH + 1e-12)
    assert np.any(np.isclose(zs[1:], gg.LOW) | np.isclose(zs[1:], gg.HIGH))  # the step was clipped
    np.testing.assert_allclose(zs[0], np.log(gg.PAPER), rtol=0, atol=1e-15)
    g = rec["gains"]
    assert min(g["gamma1"], g["gamma2"], g["gamma3"], *g["q"]) > 0
    tuned_prior(sj_gym.make("sj_gym/SyntheticJetDisturbed-v0").unwrapped.prior, **g)  # raises unless P > 0
    ratios = paired_ratios(fly(g, suites=one), fly(None, suites=one))
    assert rec["objective"] == objective(ratios)
    assert rec["iterates"][1]["backtracked"] and rec["iterates"][1]["objective"] is None  # (no NaN in the record)
    np.testing.assert_allclose(zs[2], 0.5 * (zs[0] + zs[1]), rtol=1e-15)
    assert rec["surrogate_objective"] == min(r["objective"] for r in rec["iterates"] if not r["backtracked"])
    assert np.isclose(rec["iterates"][0]["objective"], 1.0, rtol=1e-12)  # the paper's gains against themselves


def test_the_loop_refuses_float32() -> None:
    with jax.enable_x64(False), pytest.raises(RuntimeError, match="expected float64"):
        gg.ClosedLoop(1, ("unknown-jets",))


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--lr", "0"], "--lr: expected a finite number > 0, got 0.0"),
        (["--conditions", "unknown-jets,nope"], "--conditions: expected distinct names of"),
        (["--episodes", "0"], "--episodes >= 1: got 100, 0"),
    ],
)
def test_bad_options_are_named(argv: list[str], match: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        gg.main(argv)
    assert match in capsys.readouterr().err
