"""Bring your own controller: third-party policies, modules and factories scored on the suites, from the CLI and from
Python, with the shipped scores; every bad input one line naming the controller, suite, episode and step."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import sj_gym
from agents.benchmark.runner import SuiteRunError
from agents.benchmark.scoring import score
from agents.controllers.external import ControllerError
from sj_gym.model import Prior
from tests.test_scripts import ROOT, run

EXAMPLES = ROOT / "examples"


def _strip(records: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in records]


def test_a_cleanrl_torch_module_is_scored_from_the_cli_with_the_shipped_reference(tmp_path: Path) -> None:
    out = tmp_path / "cleanrl"
    res = run("evaluate.py", "--suite", "paper,unknown-jets", "--controllers", f"cleanrl={EXAMPLES}/cleanrl_actor.py:actor",
              "--out", str(out), "--figures", "false", cwd=tmp_path)  # fmt: skip
    board = json.loads((out / "leaderboard.json").read_text())
    assert [c["label"] for c in board["controllers"]] == ["adaptive-inverse", "cleanrl"] and board["reference"] == "shipped"
    assert board["cells"]["cleanrl"]["unknown-jets-v1"]["n_episodes"] == 50
    records = json.loads((out / "metrics.json").read_text())
    assert {r["controller"] for r in records} == {"adaptive-inverse", "cleanrl"} and len(records) == 2 * 51
    assert "cleanrl" in res.stdout


def test_a_torchrl_policy_scores_from_python_like_the_same_net_as_a_function() -> None:
    pytest.importorskip("torchrl")
    import torch

    from examples.torchrl_policy import policy

    net = policy.module

    def as_function(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return net(torch.as_tensor(obs, dtype=torch.float32)).numpy()

    a = score({"torchrl": policy}, "paper")
    b = score({"torchrl": as_function}, "paper")
    assert _strip(a.records) == _strip(b.records)
    assert [r["controller"] for r in a.rows] == ["adaptive-inverse", "torchrl"] * 1 and a.rows[1]["suite"] == "paper-v1"


def test_shipped_reference_scores_give_the_board_of_a_run_with_the_adaptive_inverse() -> None:
    with_it = score(["adaptive-inverse", "fixed-inverse"], "paper,jet-damage")
    without = score(["fixed-inverse"], "paper,jet-damage")
    assert with_it.reference == "run" and without.reference == "shipped"
    assert _strip(with_it.records) == _strip(without.records)
    assert with_it.board["cells"] == without.board["cells"] and with_it.board["controllers"] == without.board["controllers"]


def test_a_single_observation_function_works_row_by_row_with_the_batched_results() -> None:
    def batched(obs: np.ndarray) -> np.ndarray:  # elementwise: the same bits for a row and a batch (no BLAS blocking)
        return np.tanh(0.05 * obs[..., 10:] - 0.02 * obs[..., :6])

    def single(obs: np.ndarray) -> np.ndarray:
        if obs.ndim != 1:
            raise ValueError("one observation at a time")
        return batched(obs)

    a = score({"f": batched}, "unknown-jets")
    with pytest.warns(UserWarning, match="takes one observation at a time; called once per row"):
        b = score({"f": single}, "unknown-jets")
    assert _strip(a.records) == _strip(b.records)


def test_a_factory_gets_the_prior_one_object_per_episode_and_never_the_truth() -> None:
    handed: list[object] = []

    class Mine:
        def __init__(self, prior: Prior) -> None:
            handed.append(prior)
            self.steps = 0

        def reset(self) -> None:
            self.steps = 0

        def act(self, obs: np.ndarray) -> np.ndarray:
            assert obs.shape == (16,)  # one episode's observation, never a batch
            self.steps += 1
            return np.full(6, 0.1 if self.steps < 100 else -0.1)

    result = score({"mine": Mine}, "unknown-jets")
    assert all(isinstance(p, Prior) for p in handed) and len(handed) >= 50  # the probe, then one per episode
    assert not any(hasattr(p, name) for p in handed for name in ("theta1", "theta2", "k3", "eta", "faults"))
    assert len([r for r in result.records if r["controller"] == "mine"]) == 50


def test_the_example_factory_never_reads_the_truth() -> None:
    """The truth-swap check of tests/test_adaptive_inverse.py on a third-party factory: the truth replaced before the controller
    is built, the same actions on the same observations."""
    import dataclasses

    import agents

    env = sj_gym.make("sj_gym/SyntheticJetDisturbed-v0")
    obs_seq = [env.reset(seed=0)[0]]
    for _ in range(50):
        obs_seq.append(env.step(np.zeros(6, np.float32))[0])
    original = env.unwrapped._truth
    name = f"{EXAMPLES}/lqr_factory.py:LQRFixedInverse"

    def actions(swap: bool) -> np.ndarray:
        env.unwrapped._truth = (
            dataclasses.replace(original, theta1=original.theta1 * 1.3, eta=np.full(6, 0.7)) if swap else original
        )
        ctrl = agents.make_controller(name, env)
        ctrl.reset()
        return np.array([ctrl.act(o) for o in obs_seq])

    np.testing.assert_array_equal(actions(False), actions(True))


def _bad(tmp_path: Path, body: str) -> str:
    p = tmp_path / "bad.py"
    p.write_text("import numpy as np\n" + body)
    return str(p)


@pytest.mark.parametrize(
    ("body", "attr", "message"),
    [
        (
            "def act(obs):\n    return np.zeros(5)\n",
            "act",
            r"episode 0, step 0: returned an action of shape \(5,\), expected \(6,\)",
        ),
        ("def act(obs):\n    return np.full(obs.shape[:-1] + (6,), 'a')\n", "act", r"step 0: returned an action of dtype <U1"),
        (
            "def act(obs):\n    a = np.zeros(obs.shape[:-1] + (6,))\n    a[..., 2] = np.nan if obs.ndim == 1 else 0\n"
            "    if obs.ndim == 2: a[7, 1] = np.inf\n    return a\n",
            "act",
            r"episode 7, step 0: returned a non-finite action \(inf\)",
        ),
        (
            "class F:\n    def __init__(self, prior):\n        raise RuntimeError('no jets')\n",
            "F",
            r"episode 0, before the first step: its factory raised RuntimeError: no jets",
        ),
        ("def act(obs):\n    return np.zeros(obs.shape[:-1] + (6,))\n", "missing", r"has no attribute 'missing'"),
    ],
)
def test_bad_third_party_controllers_fail_in_one_line_naming_controller_suite_episode_step(
    tmp_path: Path, body: str, attr: str, message: str
) -> None:
    name = f"{_bad(tmp_path, body)}:{attr}"
    with pytest.raises((SuiteRunError, ControllerError), match=message) as info:
        score({"bad": name}, "unknown-jets")
    text = str(info.value)
    assert "\n" not in text and ("controller 'bad', suite unknown-jets-v1" in text or "has no attribute" in text), text


@pytest.mark.parametrize("batch", [True, False])
def test_a_failure_names_the_suites_episode_in_one_batch_and_one_episode_at_a_time(tmp_path: Path, batch: bool) -> None:
    """A factory that fails on its third object (the third episode): the same episode named either way."""
    from agents.benchmark.runner import BoardRow, run_suite
    from sj_gym.suites import load_suite

    body = (
        "made = []\nclass F:\n    def __init__(self, prior):\n        made.append(1)\n        if len(made) == 3:\n"
        "            raise RuntimeError('third')\n    def act(self, obs):\n        return np.zeros(6)\n"
    )
    with pytest.raises(SuiteRunError, match=r"suite unknown-jets-v1, episode 2, before the first step: .*third"):
        run_suite(load_suite("unknown-jets"), [BoardRow("bad", (f"{_bad(tmp_path, body)}:F",))], batch=batch)


def test_a_failing_controller_leaves_earlier_results_whole(tmp_path: Path) -> None:
    out = tmp_path / "o"
    run(
        "evaluate.py", "--suite", "paper", "--controllers", "fixed-inverse", "--out", str(out), "--figures", "false", cwd=tmp_path
    )
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    bad = _bad(tmp_path, "def act(obs):\n    return np.full(obs.shape[:-1] + (6,), np.nan)\n")
    for name in (f"{bad}:act", f"{tmp_path}/nope.py:act"):
        res = run("evaluate.py", "--suite", "paper", "--controllers", f"x={name}", "--out", str(out), cwd=tmp_path, check=False)
        assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
        assert "Traceback" not in res.stderr
    assert "file not found" in res.stderr
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


@pytest.mark.long
def test_suites_in_worker_processes_give_the_records_of_one_process() -> None:
    """score(jobs=2) runs each suite in a spawned worker: the same records, bit for bit, in the same order; a Python
    object cannot cross into a worker, which is an error naming it, not a silent fallback."""
    from agents.benchmark.scoring import score

    ctrls = f"fixed-inverse,ppo-paper=policy:{ROOT / 'policies' / 'ppo' / 'SyntheticJet-v0_1'}"
    one = score(ctrls, "paper,paper-disturbed")
    two = score(ctrls, "paper,paper-disturbed", jobs=2)
    strip = lambda recs: [{k: v for k, v in r.items() if "wall" not in k} for r in recs]  # noqa: E731
    assert strip(one.records) == strip(two.records)
    assert one.rows == two.rows
    with pytest.raises(ValueError, match=r"jobs: expected 1 with controllers given as Python objects \(python:mine"):
        score({"mine": lambda obs: 0.0 * obs[..., :6]}, "paper,paper-disturbed", jobs=2)
    with pytest.raises(ValueError, match=r"jobs: expected an int >= 1, got 0"):
        score("fixed-inverse", "paper,paper-disturbed", jobs=0)


def test_the_example_factory_that_reads_the_plant_designs_from_the_prior_it_is_handed() -> None:
    """docs/api.md's factory contract: examples/lqr_factory.py:OwnLQR computes its LQR from prior.plant (scipy); with
    the paper's weights it is the shipped design (sj_gym.portable's Newton-Kleinman: a second implementation)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("lqr_factory", EXAMPLES / "lqr_factory.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    prior = sj_gym.make("sj_gym/SyntheticJet-v0").unwrapped.prior
    np.testing.assert_allclose(mod.OwnLQR(prior, q1=1.0, r=0.5).K1, prior.design.K1, rtol=1e-10, atol=1e-12)
    tighter = mod.OwnLQR(prior)
    assert np.abs(tighter.K1).sum() > np.abs(prior.design.K1).sum()  # Q1 = 4 I weighs the states more
    result = score({"own": mod.OwnLQR}, "paper")
    own = [r for r in result.records if r["controller"] == "own"]
    assert own and all(np.isfinite(r["ise"]) and r["ise"] > 0 for r in own)
