"""How often each scaled observation entry sits at ScaleObservation's +-10 clip, with and without gyro noise.

The adaptive inverse flies the first ``--episodes`` unknown-jets suite episodes (100 s), once noise-free and once with
``sensor_noise = GYRO_NOISE_SIGMA``; each observation is divided by a config's ``obs_scale`` and the clipped fraction
of steps is counted per entry. Why: scales fitted to the noise-free paper scenario turn the noisy pitch channels into
clipped noise.
Usage: python benchmarks/bench_obs_clipping.py [--episodes 5]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import _common
import numpy as np
import yaml

import sj_gym
from agents.controllers import make_controller
from sj_gym.model import GYRO_NOISE_SIGMA
from sj_gym.suites import load_suite

MEASURES = [
    "sj_gym/wrappers.py",
    "agents/controllers/adaptive_inverse.py",
    "configs/ppo.yml",
]  # the paths this benchmark measures: its result is stale once one changes

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = {"configs/ppo.yml": "sj_gym/SyntheticJet-v0", "configs/generalist.yml": "sj_gym/SyntheticJetRandomized-v0"}
NAMES = [
    "x_roll",
    "x_pitch",
    "x_yaw",
    "xm_roll",
    "xm_pitch",
    "xm_yaw",
    "r",
    *(f"d{i}" for i in range(1, 7)),
    "e_roll",
    "e_pitch",
    "e_yaw",
]


def clipped_fraction(scale: np.ndarray, noise: float, episodes: int) -> np.ndarray:
    counts, steps = np.zeros(16), 0
    for ep in load_suite("unknown-jets").episodes[:episodes]:
        env = sj_gym.make(ep.env_id, **{**ep.overrides, "sensor_noise": noise})
        ctrl = make_controller("adaptive-inverse", env)
        obs, _ = env.reset(seed=ep.seed)
        ctrl.reset()
        done = False
        while not done:
            counts += np.abs(obs / scale) >= 10.0
            steps += 1
            obs, _, term, trunc, _ = env.step(ctrl.act(obs))
            done = term or trunc
    return counts / steps


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--episodes", type=int, default=5)
    args = _common.parse_args(p)
    res: dict = {}
    rows = []
    for cfg, env_id in CONFIGS.items():
        scale = np.asarray(yaml.safe_load((ROOT / cfg).read_text())[env_id]["obs_scale"])
        for noise in (0.0, GYRO_NOISE_SIGMA):
            frac = clipped_fraction(scale, noise, args.episodes)
            res.setdefault(cfg, {})[str(noise)] = dict(zip(NAMES, frac.tolist(), strict=True))
            worst = sorted(zip(NAMES, frac, strict=True), key=lambda t: -t[1])[:3]
            rows.append([cfg, noise, ", ".join(f"{n} {f:.1%}" for n, f in worst)])
    print(_common.table(rows, ["obs_scale of", "gyro noise sigma (deg/s)", "most clipped entries (fraction of steps)"]))
    _common.save("obs_clipping", {"episodes": args.episodes, "clipped_fraction": res})


if __name__ == "__main__":
    main()
