"""Memory over 10^6 env steps: resident set size sampled every 10^5 steps (single env through gymnasium.make).

Flat means no growth beyond noise. Usage: python benchmarks/bench_memory.py [--steps 1000000]
"""

from __future__ import annotations

import argparse
import resource

import _common
import gymnasium as gym
import numpy as np

MEASURES = ["sj_gym/vector.py", "sj_gym/kernel.py"]  # the paths this benchmark measures: its result is stale once one changes


def rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * resource.getpagesize() / 2**20


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--steps", type=int, default=1_000_000)
    args = _common.parse_args(p)
    env = gym.make("sj_gym:sj_gym/SyntheticJetRandomized-v0")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.2, 0.2, (1000, 6)).astype(np.float32)
    samples = [(0, rss_mb())]
    for k in range(1, args.steps + 1):
        _, _, term, trunc, _ = env.step(actions[k % 1000])
        if term or trunc:
            env.reset()
        if k % (args.steps // 10) == 0:
            samples.append((k, rss_mb()))
    rows = [[k, m] for k, m in samples]
    print(_common.table(rows, ["steps", "RSS MiB"]))
    growth = samples[-1][1] - samples[1][1]
    print(f"growth from {samples[1][0]} to {samples[-1][0]} steps: {growth:+.2f} MiB")
    _common.save("memory", {"rss_mib": samples, "growth_mib": growth})


if __name__ == "__main__":
    main()
