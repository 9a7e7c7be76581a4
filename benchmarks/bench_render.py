"""Time per rgb_array frame, and whether a recorded episode plays in real time.

Runs the adaptive inverse on the paper scenario and renders after every step (as
RecordVideo does), median over rounds of ``--frames`` frames once the 10 s window is
full. Real time at dt = 0.01 needs <= 10 ms per frame; ``render_fps`` must be 1 / dt.
Usage: python benchmarks/bench_render.py [--frames 300] [--rounds 5]
"""

from __future__ import annotations

import argparse
import statistics
import time

import _common
import gymnasium as gym

MEASURES = ["sj_gym/render.py"]  # the paths this benchmark measures: its result is stale once one changes


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--rounds", type=int, default=5)
    args = _common.parse_args(p)
    from agents.controllers import make_controller

    env = gym.make("sj_gym/SyntheticJet-v0", render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    ctrl = make_controller("adaptive-inverse", env)
    t0 = time.perf_counter()
    env.render()
    first = time.perf_counter() - t0  # the one-time background
    for _ in range(1000):  # fill the 10 s window
        obs, *_ = env.step(ctrl.act(obs))
    rounds = []
    for _ in range(args.rounds):
        total = 0.0
        for _ in range(args.frames):
            obs, *_ = env.step(ctrl.act(obs))
            t0 = time.perf_counter()
            env.render()
            total += time.perf_counter() - t0
        rounds.append(total / args.frames)
    ms = 1000 * statistics.median(rounds)
    fps = env.metadata["render_fps"]
    payload = {"ms_per_frame": ms, "first_frame_ms": 1000 * first, "render_fps": fps, "dt": 0.01, "real_time_budget_ms": 10.0}
    print(_common.table([[ms, 1000 * first, fps]], ["ms per frame", "first frame ms", "render_fps"]))
    print(f"wrote {_common.save('render', payload)}")


if __name__ == "__main__":
    main()
