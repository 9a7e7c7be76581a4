"""Batched env-steps/s of sj_gym's native vector env against Gymnasium's CartPoleVectorEnv, same N.

Usage: python benchmarks/bench_vector.py [--sizes 1,64,1024,16384] [--seconds 1.5]
"""

from __future__ import annotations

import argparse
import statistics
import time

import _common
import gymnasium as gym
import numpy as np


def rate(env_id: str, n: int, seconds: float, rounds: int = 3) -> float:
    env = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    if "CartPole" in env_id:
        actions = [rng.integers(0, 2, n) for _ in range(16)]
    else:
        actions = [rng.uniform(-0.3, 0.3, (n, 6)).astype(np.float32) for _ in range(16)]
    out = []
    for _ in range(rounds):
        steps, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds / rounds:
            for a in actions:
                env.step(a)
            steps += len(actions)
        out.append(steps * n / (time.perf_counter() - start))
    env.close()
    return statistics.median(out)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--sizes", default="1,64,1024,16384")
    p.add_argument("--seconds", type=float, default=1.5)
    args = p.parse_args()
    rows, res = [], {}
    for n in (int(s) for s in args.sizes.split(",")):
        ours = rate("sj_gym:sj_gym/SyntheticJet-v0", n, args.seconds)
        cart = rate("CartPole-v1", n, args.seconds)
        rows.append([n, ours, cart, ours / cart])
        res[str(n)] = {"sj_gym": ours, "CartPoleVectorEnv": cart, "ratio": ours / cart}
    print(_common.table(rows, ["N", "sj_gym env-steps/s", "CartPoleVectorEnv env-steps/s", "ratio"]))
    print("issue target: ratio >= 1.0 at N = 1024")
    _common.save("vector", {"env_steps_per_s": res})


if __name__ == "__main__":
    main()
