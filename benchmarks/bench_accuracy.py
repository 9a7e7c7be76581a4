"""Integration accuracy: the env's exact step map against scipy solve_ivp (DOP853, rtol 1e-12) on the same episode.

Random zero-order-hold actions, Table 3 disturbances, a gain switch and reference components
switching on; at dt = 0.01 and 0.001. Usage: python benchmarks/bench_accuracy.py [--steps 300]
"""

from __future__ import annotations

import argparse

import _common
import numpy as np

from sj_gym.env import SyntheticJetEnv
from sj_gym.testing import EVERY_FAULT, SWITCHING_REFERENCE, compare_with_solve_ivp

MEASURES = [
    "sj_gym/dynamics.py",
    "sj_gym/kernel.py",
    "sj_gym/model.py",
]  # the paths this benchmark measures: its result is stale once one changes


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--steps", type=int, default=300)
    args = _common.parse_args(p)
    rows, res = [], {}
    for dt in (0.01, 0.001):
        env = SyntheticJetEnv(
            "paper_disturbed",
            dt=dt,
            reference=SWITCHING_REFERENCE,
            eta_after=np.full(6, 0.8),
            eta_switch_time=0.8 * args.steps * dt,
        )
        env.reset(seed=0)
        actions = np.random.default_rng(1).uniform(-1.0, 1.0, (args.steps, 6))
        worst, _ = compare_with_solve_ivp(env, actions)
        rows.append([dt, "none", args.steps, worst])
        res[str(dt)] = worst
    realism = {}
    for name, kw in (
        ("actuator lag", {"actuator_lag": 0.05}),
        ("every fault kind", {"faults": EVERY_FAULT}),
        ("both", {"actuator_lag": 0.05, "faults": EVERY_FAULT}),
    ):
        env = SyntheticJetEnv("paper_disturbed", dt=0.01, reference=SWITCHING_REFERENCE, **kw)
        env.reset(seed=0)
        worst, _ = compare_with_solve_ivp(env, np.random.default_rng(2).uniform(-1.0, 1.0, (args.steps, 6)))
        rows.append([0.01, name, args.steps, worst])
        realism[name] = worst
    print(_common.table(rows, ["dt (s)", "realism option", "steps", "worst relative state error vs solve_ivp"]))
    print("issue target: <= 1e-9")
    _common.save("accuracy", {"worst_relative_error": res, "realism_worst_relative_error": realism, "steps": args.steps})


if __name__ == "__main__":
    main()
