"""Single-env step time through gymnasium.make, against Pendulum-v1 in the same process; the realism options' cost.

Every env is stepped in interleaved rounds (resetting at episode ends) and the median
round is reported; the ratio is ours / Pendulum's (lower is faster). The realism rows
(sensor noise, actuator lag, faults, all three) are ratios to the same env with them off.
Usage: python benchmarks/bench_step.py [--steps 20000] [--rounds 7]
"""

from __future__ import annotations

import argparse
import statistics
import time

import _common
import gymnasium as gym
import numpy as np

from sj_gym.model import GYRO_NOISE_SIGMA, JET_LAG_TAU, Fault

MEASURES = [
    "sj_gym/env.py",
    "sj_gym/kernel.py",
    "sj_gym/dynamics.py",
    "sj_gym/model.py",
]  # the paths this benchmark measures: its result is stale once one changes

# faults that take effect at once and stay (every episode pays for the look-ups)
FAULTS = [Fault("loss", 0, 0.0, value=0.5), Fault("drift", 2, 0.0, theta1_rate=0.01), Fault("stuck", 5, 0.0)]
REALISM = {
    "off": {},
    "sensor_noise": {"sensor_noise": GYRO_NOISE_SIGMA},
    "actuator_lag": {"actuator_lag": JET_LAG_TAU},
    "faults": {"faults": FAULTS},
    "all three": {"sensor_noise": GYRO_NOISE_SIGMA, "actuator_lag": JET_LAG_TAU, "faults": FAULTS},
}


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
    args = _common.parse_args(p)
    envs = {name: gym.make("sj_gym:sj_gym/SyntheticJet-v0", **kw) for name, kw in REALISM.items()}
    pend = gym.make("Pendulum-v1")
    # a stabilizing-ish constant action keeps episodes long; resets are timed too, as in Pendulum
    u = envs["off"].unwrapped
    a_ours = u.voltage_to_action(u.prior.theta1_init / u.prior.theta2_init).astype(np.float32)
    a_pend = np.zeros(1, np.float32)
    times: dict[str, list[float]] = {name: [] for name in [*envs, "Pendulum-v1"]}
    for _ in range(args.rounds):
        for name, env in envs.items():
            times[name].append(time_steps(env, a_ours, args.steps))
        times["Pendulum-v1"].append(time_steps(pend, a_pend, args.steps))
    med = {name: statistics.median(t) for name, t in times.items()}
    mo, mp = med["off"], med["Pendulum-v1"]
    rows = [["sj_gym/SyntheticJet-v0", mo * 1e6, mo / mp], ["Pendulum-v1", mp * 1e6, 1.0]]
    print(_common.table(rows, ["env (gymnasium.make)", "us/step", "ratio to Pendulum-v1"]))
    print(f"ratio ours/Pendulum-v1: {mo / mp:.3f}  (issue target: <= 0.6)")
    cost = {name: med[name] / mo for name in REALISM if name != "off"}
    print(_common.table([[n, med[n] * 1e6, c] for n, c in cost.items()], ["realism option", "us/step", "ratio to off"]))
    print("issue target: each option <= 1.15x off")
    _common.save(
        "step",
        {
            "us_per_step": {"sj_gym/SyntheticJet-v0": mo * 1e6, "Pendulum-v1": mp * 1e6},
            "ratio_vs_pendulum": mo / mp,
            "realism_us_per_step": {n: med[n] * 1e6 for n in REALISM},
            "realism_ratio_vs_off": cost,
            "steps": args.steps,
            "rounds": args.rounds,
        },
    )


if __name__ == "__main__":
    main()
