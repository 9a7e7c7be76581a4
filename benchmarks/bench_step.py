"""Single-env step time through gymnasium.make, against Pendulum-v1 in the same process.

Both envs are stepped in interleaved rounds (resetting at episode ends) and the
median round is reported; the ratio is ours / Pendulum's (lower is faster).
Usage: python benchmarks/bench_step.py [--steps 20000] [--rounds 7]
"""

from __future__ import annotations

import argparse
import statistics
import time

import _common
import gymnasium as gym
import numpy as np


def time_steps(env: gym.Env, action: np.ndarray, n: int) -> float:
    env.reset(seed=0)
    start = time.perf_counter()
    for _ in range(n):
        _, _, term, trunc, _ = env.step(action)
        if term or trunc:
            env.reset()
    return (time.perf_counter() - start) / n


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--steps", type=int, default=20000)
    p.add_argument("--rounds", type=int, default=7)
    args = p.parse_args()
    ours = gym.make("sj_gym:sj_gym/SyntheticJet-v0")
    pend = gym.make("Pendulum-v1")
    # a stabilizing-ish constant action keeps episodes long; resets are timed too, as in Pendulum
    a_ours = ours.unwrapped.voltage_to_action(ours.unwrapped.prior.theta1_init / ours.unwrapped.prior.theta2_init).astype(
        np.float32
    )
    a_pend = np.zeros(1, np.float32)
    t_ours, t_pend = [], []
    for _ in range(args.rounds):
        t_ours.append(time_steps(ours, a_ours, args.steps))
        t_pend.append(time_steps(pend, a_pend, args.steps))
    mo, mp = statistics.median(t_ours), statistics.median(t_pend)
    rows = [["sj_gym/SyntheticJet-v0", mo * 1e6], ["Pendulum-v1", mp * 1e6]]
    print(_common.table(rows, ["env (gymnasium.make)", "us/step"]))
    print(f"ratio ours/Pendulum-v1: {mo / mp:.3f}  (issue targets: <= 1.0, and <= 0.6)")
    _common.save(
        "step",
        {
            "us_per_step": {"sj_gym/SyntheticJet-v0": mo * 1e6, "Pendulum-v1": mp * 1e6},
            "ratio_vs_pendulum": mo / mp,
            "steps": args.steps,
            "rounds": args.rounds,
        },
    )


if __name__ == "__main__":
    main()
