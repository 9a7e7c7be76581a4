"""The adaptive inverse's gains tuned two ways, one after the other in one process on one machine: the committed random
search (agents.benchmark.gain_search: Optuna's TPE, 120 trials from the paper's gains) and gradient descent through the
JAX closed loop (agents.benchmark.gain_gradient, from the paper's gains), on the same validation episodes, the same
objective, the same box. Both winners are scored by the same numba evaluation. Usage: python
benchmarks/bench_gain_tuning.py [--trials 120] [--steps 100]
"""

from __future__ import annotations

import argparse
import time

import _common

from agents.benchmark import gain_gradient, gain_search

MEASURES = [
    "agents/benchmark/gain_search.py",
    "agents/benchmark/gain_gradient.py",
    "agents/controllers/functional.py",
    "sj_gym/functional.py",
]  # the paths this benchmark measures: its result is stale once one changes


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--trials", type=int, default=120, help="the random search's trials")
    p.add_argument("--steps", type=int, default=100, help="the descent's gradient steps")
    p.add_argument("--lr", type=float, default=0.1)
    args = _common.parse_args(p)
    start = time.perf_counter()
    search = gain_search.search(args.trials)
    search_s = time.perf_counter() - start
    descent = gain_gradient.descend(args.steps, args.lr)
    best_so_far, running = [], float("inf")
    for t in search["trials"]:  # the search's best objective after each trial (its record has no per-trial clock)
        running = min(running, t["objective"])
        best_so_far.append(running)
    rows = [
        ["random search (TPE)", f"{args.trials} trials", search_s, search["objective"]],
        ["gradient descent", f"{args.steps} steps", descent["descent"]["wall_s"], descent["objective"]],
    ]
    print(_common.table(rows, ["method", "evaluations", "wall s", "objective (numba, validation)"]))
    _common.save("gain_tuning", {
        "search": {k: search[k] for k in ("gains", "validation_ratios", "objective", "search")} | {"wall_s": search_s,
                   "best_so_far": best_so_far},
        "descent": descent,
    })  # fmt: skip


if __name__ == "__main__":
    main()
