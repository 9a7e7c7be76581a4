"""Batched env-steps/s of sj_gym's native vector env against Gymnasium's CartPoleVectorEnv, same N; realism cost.

Random actions from a fixed pool, autoreset on; rates are the median of rounds within
``--seconds`` per env and N, after one round of warm-up. The realism rows run the same protocol at ``--realism-n``
envs with each option on, as ratios of time per step to the env with them off.
Usage: python benchmarks/bench_vector.py [--sizes 1,64,1024,16384] [--seconds 1.5] [--realism-n 1024]
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

import _common
import gymnasium as gym
import numpy as np
from bench_step import REALISM

from sj_gym import kernel

MEASURES = [
    "sj_gym/vector.py",
    "sj_gym/kernel.py",
    "sj_gym/dynamics.py",
]  # the paths this benchmark measures: its result is stale once one changes


def rate(env_id: str, n: int, seconds: float, rounds: int = 3, **kwargs: Any) -> float:
    env = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    if "CartPole" in env_id:
        actions = [rng.integers(0, 2, n) for _ in range(16)]
    else:
        actions = [rng.uniform(-0.3, 0.3, (n, 6)).astype(np.float32) for _ in range(16)]
    out = []
    for _ in range(rounds + 1):  # (the first round warms up: compiled code loaded, episodes out of step; not counted)
        steps, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds / rounds:
            for a in actions:
                env.step(a)
            steps += len(actions)
        out.append(steps * n / (time.perf_counter() - start))
    env.close()
    return statistics.median(out[1:])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--sizes", default="1,64,1024,16384")
    p.add_argument("--seconds", type=float, default=1.5)
    p.add_argument("--realism-n", type=int, default=1024)
    args = _common.parse_args(p)
    ours_id = "sj_gym:sj_gym/SyntheticJet-v0"
    rows, res = [], {}
    for n in (int(s) for s in args.sizes.split(",")):
        ours = rate(ours_id, n, args.seconds)
        cart = rate("CartPole-v1", n, args.seconds)
        rows.append([n, ours, cart, ours / cart])
        res[str(n)] = {"sj_gym": ours, "CartPoleVectorEnv": cart, "ratio": ours / cart}
    print(_common.table(rows, ["N", "sj_gym env-steps/s", "CartPoleVectorEnv env-steps/s", "ratio"]))
    print(f"issue targets: ratio >= 1.5 at N = 1024 and 16384 (rows spread over the cores from N = {kernel.PARALLEL_MIN_ROWS})")
    n = args.realism_n
    rates = {name: rate(ours_id, n, args.seconds, **kw) for name, kw in REALISM.items()}
    cost = {name: rates["off"] / r for name, r in rates.items() if name != "off"}
    print(
        _common.table(
            [[k, rates[k], c] for k, c in cost.items()], [f"realism option (N = {n})", "env-steps/s", "time ratio to off"]
        )
    )
    _common.save(
        "vector",
        {
            "env_steps_per_s": res,
            "parallel_min_rows": kernel.PARALLEL_MIN_ROWS,
            "realism_n": n,
            "realism_env_steps_per_s": rates,
            "realism_ratio_vs_off": cost,
        },
    )


if __name__ == "__main__":
    main()
