"""The Minari dataset command: written, loaded back, and equal to a fresh roll-out of the same seeds."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import sj_gym
from agents.controllers import make_controller
from agents.learning.datasets import DATASET_SEED_BASE, dataset_id, write_dataset
from sj_gym.suites import MAX_TRAIN_SEED, TEST_SEED_BASE

ROOT = Path(__file__).resolve().parents[1]


def test_dataset_ids_and_the_seed_range() -> None:
    assert dataset_id("adaptive-inverse") == "sj_gym/adaptive-inverse-v0"
    assert (
        dataset_id("policy:policies/residual-ppo/SyntheticJetRandomized-v0_1")
        == "sj_gym/residual-ppo-syntheticjetrandomized-1-v0"
    )
    assert MAX_TRAIN_SEED <= DATASET_SEED_BASE < TEST_SEED_BASE  # disjoint from training and from every suite
    with pytest.raises(ValueError, match="--episodes: expected >= 1"):
        write_dataset(episodes=0)


@pytest.mark.parametrize("controller", ["adaptive-inverse", "policy:policies/residual-ppo/SyntheticJetRandomized-v0_1"])
def test_a_written_dataset_loads_back_as_the_same_roll_outs(
    tmp_path: Path, controller: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    minari = pytest.importorskip("minari")
    pytest.importorskip("h5py")
    kw = {"duration": 2.0}
    name = controller if ":" not in controller else f"policy:{ROOT / controller.split(':', 1)[1]}"
    written = write_dataset(name, episodes=2, out=tmp_path, env_kwargs=kw, name=dataset_id(controller))
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    ds = minari.load_dataset(dataset_id(controller))
    assert ds.total_episodes == 2 == written.total_episodes
    env = sj_gym.make("sj_gym/SyntheticJetRandomized-v0", **kw)
    ctrl = make_controller(name, env)
    for i, ep in enumerate(ds.iterate_episodes()):
        obs, _ = env.reset(seed=DATASET_SEED_BASE + i)
        ctrl.reset(seed=DATASET_SEED_BASE + i)
        w = env.unwrapped._w
        observations, actions, rewards, terms, truncs, es, us = [obs], [], [], [], [], [w[:3] - w[3:6]], [np.zeros(6)]
        done = False
        while not done:
            a = ctrl.act(obs)
            obs, r, te, tr, info = env.step(a)
            observations.append(obs), actions.append(a), rewards.append(r), terms.append(te), truncs.append(tr)
            es.append(info["e"]), us.append(info["u"])
            done = te or tr
        np.testing.assert_array_equal(ep.observations, np.array(observations))
        np.testing.assert_allclose(ep.actions, np.array(actions), rtol=0, atol=1e-7)  # stored as the action space's float32
        np.testing.assert_array_equal(ep.rewards, rewards)
        np.testing.assert_array_equal(ep.terminations, terms)
        np.testing.assert_array_equal(ep.truncations, truncs)
        np.testing.assert_array_equal(ep.infos["e"], np.array(es))
        np.testing.assert_array_equal(ep.infos["u"], np.array(us))
        assert len(rewards) == 200 and truncs[-1]
