"""Property-based fuzz of the public boundary (hypothesis): env keyword overrides, reset options, actions, CLI arguments.

Invariant everywhere: a clear ``SJGym*Error`` (the CLIs: one ``error:`` line and exit 2), or finite observations,
rewards and metrics. Default profile ``ci`` (small, in the suite); ``pytest --hypothesis-profile soak tests/test_fuzz.py``
for a long run.
"""

from __future__ import annotations

import json
import math

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import sj_gym
import sj_gym.vector
from sj_gym._validation import SJGymTypeError, SJGymValueError
from sj_gym.env import SJGymStateError
from sj_gym.scenarios import OVERRIDE_KEYS
from tests.test_scripts import in_process

SJ_ERRORS = (SJGymValueError, SJGymTypeError)
IDS = sorted(sj_gym.ENV_IDS)

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([0.0, -1.0, 1e-300, 1e-9, 1e-3, 0.01, 0.5, 1.0, 10.0, 1e6, 1e7, 1e12, 1e300, -1e300]),
    st.integers(min_value=-(10**12), max_value=10**12),
)
scalars = st.one_of(numbers, st.booleans(), st.none(), st.text(max_size=4))
vectors = st.lists(numbers, min_size=0, max_size=7)
matrices = st.lists(st.lists(numbers, min_size=3, max_size=6), min_size=2, max_size=4)
fault = st.fixed_dictionaries(
    {"kind": st.sampled_from(["loss", "dead", "stuck", "drift", "melt"]), "array": st.integers(-1, 7), "time": numbers},
    optional={"value": scalars, "theta1_rate": numbers, "theta2_rate": numbers, "until": numbers},
)
randomization = st.dictionaries(
    st.sampled_from(["p1", "p2", "p3", "p4", "k3", "jets_per_array", "x0_halfwidth", "xm0_halfwidth", "wind"]),
    st.one_of(scalars, st.lists(numbers, min_size=0, max_size=3)),
    max_size=3,
)
reference = st.one_of(
    st.sampled_from(["eq36", "step", "zero", "sines", "square"]),
    st.fixed_dictionaries({"kind": st.just("sines"), "amplitudes": vectors, "omegas": vectors}),
    st.fixed_dictionaries({"kind": st.just("step")}, optional={"amplitude": numbers, "t_step": numbers}),
)
value_for = {
    "A": matrices, "B": matrices, "true_A": matrices, "true_B": matrices,
    "faults": st.one_of(st.lists(fault, max_size=3), scalars), "randomization": st.one_of(randomization, scalars),
    "reference": st.one_of(reference, scalars), "disturbance": scalars,
}  # fmt: skip
overrides = st.lists(st.sampled_from(sorted(OVERRIDE_KEYS)), max_size=3, unique=True).flatmap(
    lambda keys: st.fixed_dictionaries({k: value_for.get(k, st.one_of(scalars, vectors)) for k in keys})
)


def _finite_episode(env: gym.Env, steps: int, seed: int) -> None:
    obs, _ = env.reset(seed=seed)
    assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        obs, reward, term, trunc, info = env.step(rng.uniform(-1.2, 1.2, 6).astype(np.float32))
        assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
        assert math.isfinite(reward)
        assert all(np.all(np.isfinite(v)) for v in info.values() if isinstance(v, (np.ndarray, float)))
        if term or trunc:
            obs, _ = env.reset()


@settings(suppress_health_check=[HealthCheck.too_slow])
@given(env_id=st.sampled_from(IDS), kw=overrides, seed=st.integers(0, 2**31))
def test_env_overrides_raise_clearly_or_run_finite(env_id: str, kw: dict, seed: int) -> None:
    try:
        env = gym.make(env_id, **kw)
    except SJ_ERRORS as exc:
        event(f"refused: {type(exc).__name__}")
        return
    event("made and stepped")
    _finite_episode(env, 30, seed)


reset_options = st.one_of(
    st.none(),
    scalars,
    st.lists(numbers, max_size=2),
    st.dictionaries(
        st.sampled_from(["x0", "xm0", "t0", "t1"]), st.one_of(scalars, vectors, st.lists(vectors, max_size=3)), max_size=3
    ),
)


@given(options=reset_options, seed=st.one_of(st.integers(0, 2**31), st.none()), np_seed=st.booleans())
def test_reset_options_raise_clearly_or_run_finite(options: object, seed: int | None, np_seed: bool) -> None:
    env = gym.make("sj_gym/SyntheticJetRandomized-v0")
    try:
        obs, _ = env.reset(seed=seed, options=options)
    except SJ_ERRORS:
        event("refused")
        return
    event("accepted")
    assert np.all(np.isfinite(obs))
    _finite_episode(env, 10, 0)
    venv = sj_gym.vector.make_vec("sj_gym/SyntheticJetRandomized-v0", num_envs=3)
    batch_seed = None if seed is None else (np.int64(seed) if np_seed else seed)
    try:
        obs, _ = venv.reset(seed=batch_seed, options=options)
    except SJ_ERRORS:
        return
    assert np.all(np.isfinite(obs))


actions = st.one_of(
    st.lists(numbers, min_size=0, max_size=8).map(np.array),
    st.lists(st.lists(numbers, min_size=6, max_size=6), min_size=1, max_size=4).map(np.array),
    st.sampled_from([np.zeros(6, np.int8), np.full(6, True), np.array(["a"] * 6), np.zeros(6, complex), None, "go", 3.0]),
)


@given(action=actions)
def test_actions_raise_clearly_or_step_finite(action: object) -> None:
    env = gym.make("sj_gym/SyntheticJetDisturbed-v0").unwrapped
    env.reset(seed=0)
    try:
        obs, reward, *_ = env.step(action)
    except SJ_ERRORS:
        return
    assert np.all(np.isfinite(obs)) and math.isfinite(reward)
    venv = sj_gym.vector.SyntheticJetVectorEnv(num_envs=np.shape(action)[0] if np.ndim(action) == 2 else 2, scenario="paper")
    venv.reset(seed=0)
    try:
        obs, reward, *_ = venv.step(action)
    except SJ_ERRORS:
        return
    assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))


def test_step_order_errors() -> None:
    env = gym.make("sj_gym/SyntheticJet-v0").unwrapped
    with pytest.raises(SJGymStateError):
        env.step(np.zeros(6))


def _cli(main: object, argv: list[str]) -> tuple[int, str]:
    res = in_process(main, *argv)
    return res.returncode, res.stderr


cli_values = st.one_of(
    st.sampled_from(["0", "-1", "1", "2", "nan", "inf", "1e9", "", "x", "{}", "[]", '{"dt": 0}', '{"x_max": 1e7}', "true"]),
    st.text(alphabet='abc01-_.,:{}"', max_size=8),
)
eval_flags = st.sampled_from(
    ["--episodes", "--seed", "--env-kwargs", "--controllers", "--suite", "--sweep", "--sweep-scales", "--env-id", "--figures"]
)


@given(pairs=st.lists(st.tuples(eval_flags, cli_values), min_size=1, max_size=3))
def test_evaluate_cli_fails_in_one_line_or_writes_finite_metrics(tmp_path_factory: pytest.TempPathFactory, pairs: list) -> None:
    import evaluate

    out = tmp_path_factory.mktemp("fuzz") / "out"
    argv = [x for p in pairs for x in p]
    flags = {f for f, _ in pairs}
    # keep any run short: one controller and 0.5 s episodes unless the fuzz sets them (its values name no suite or sweep)
    argv += [] if "--env-kwargs" in flags else ["--env-kwargs", '{"duration": 0.5}']
    argv += [] if "--controllers" in flags else ["--controllers", "fixed-inverse"]
    code, err = _cli(evaluate.main, [*argv, "--out", str(out), "--figures", "false"])
    assert code in (0, 2), err
    if code == 2:
        assert err.startswith("error: ") and len(err.strip().splitlines()) == 1, err
        return
    text = (out / "metrics.json").read_text() if (out / "metrics.json").exists() else "[]"
    assert "NaN" not in text and "Infinity" not in text
    json.loads(text)


@given(
    pairs=st.lists(
        st.tuples(
            st.sampled_from(
                [
                    "--seed",
                    "--torch-threads",
                    "--n-envs",
                    "--total-timesteps",
                    "--env-kwargs",
                    "--vec-env",
                    "--eval-episodes",
                    "--hyperparams",
                    "--env-id",
                ]
            ),
            cli_values,
        ),
        min_size=1,
        max_size=3,
    )
)
def test_train_cli_bad_arguments_fail_before_any_run_dir(tmp_path_factory: pytest.TempPathFactory, pairs: list) -> None:
    import train

    run_dir = tmp_path_factory.mktemp("fuzz") / "run"
    argv = [x for p in pairs for x in p] + ["--run-dir", str(run_dir), "--total-timesteps", "-1"]  # never trains
    code, err = _cli(train.main, argv)
    assert code == 2 and err.startswith("error: ") and len(err.strip().splitlines()) == 1, err
    assert not (run_dir / "config.json").exists()
