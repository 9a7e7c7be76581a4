"""Suite evaluation wall time: each suite as one batch of the native vector env against one episode at a time
(``run_suite(batch=False)``: each episode a batch of one, what ``evaluate.py --batch false`` runs).

Both run in this process, on the same episodes and controllers, and their metric
records are compared (every metric but wall time must be bit-identical). Part 1: the 100-s
unknown-jets suite x the four classical controllers. Part 2: every suite x the leaderboard's
controllers, the committed PPO policies included (``--sequential-all false`` skips the slow
one-at-a-time side of part 2).
Usage: python benchmarks/bench_suites.py [--sequential-all true]
"""

from __future__ import annotations

import argparse
import time

import _common

from agents.benchmark.runner import parse_controllers, run_suite
from sj_gym.suites import load_suite, suite_names

MEASURES = [
    "agents/benchmark/runner.py",
    "agents/benchmark/episodes.py",
    "sj_gym/vector.py",
    "sj_gym/kernel.py",
    "sj_gym/suites.py",
]  # the paths this benchmark measures: its result is stale once one changes

CLASSICAL = "adaptive-inverse,fixed-inverse,baseline-inverse,perfect-inverse"
LEADERBOARD = (
    CLASSICAL + ",ppo-paper=ppo:policies/ppo/SyntheticJet-v0_1,ppo-randomized=ppo:policies/ppo/SyntheticJetRandomized-v0_1"
)


def timed(batch: bool, suites, specs) -> tuple[float, list[dict]]:  # noqa: ANN001
    start = time.perf_counter()
    records = [r for s in suites for r in run_suite(s, specs, batch=batch).records]
    return time.perf_counter() - start, records


def same(a: list[dict], b: list[dict]) -> bool:
    key = lambda r: (r["suite"], r["controller"], r["episode"])  # noqa: E731
    strip = lambda r: {k: v for k, v in r.items() if "wall" not in k}  # noqa: E731
    return sorted(map(strip, a), key=key) == sorted(map(strip, b), key=key)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--sequential-all", default="true", choices=["true", "false"])
    args = _common.parse_args(p)
    out: dict = {}
    suites, specs = [load_suite("unknown-jets")], parse_controllers(CLASSICAL)
    tb, rb = timed(True, suites, specs)
    ts, rs = timed(False, suites, specs)
    out["unknown_jets_classical"] = {"batched_s": tb, "sequential_s": ts, "speedup": ts / tb, "identical": same(rb, rs)}
    suites, specs = [load_suite(n) for n in suite_names("all")], parse_controllers(LEADERBOARD)
    tb, rb = timed(True, suites, specs)
    part = {"batched_s": tb, "episodes": sum(len(s.episodes) for s in suites), "controller_runs": len(specs)}
    if args.sequential_all == "true":
        ts, rs = timed(False, suites, specs)
        part.update(sequential_s=ts, speedup=ts / tb, identical=same(rb, rs))
    out["all_suites_leaderboard"] = part
    rows = [
        [k, v["batched_s"], v.get("sequential_s", float("nan")), v.get("speedup", float("nan")), v.get("identical", "-")]
        for k, v in out.items()
    ]
    print(_common.table(rows, ["evaluation", "batched (s)", "one at a time (s)", "speedup", "bit-identical"]))
    print("issue targets: unknown-jets x 4 classical <= 10 s; --suite all, every controller, <= 120 s")
    _common.save("suites", out)


if __name__ == "__main__":
    main()
