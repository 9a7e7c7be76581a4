"""The leaderboard's statistics against the suites' simulation, and `evaluate.py --suite` as a whole process.

Part 1, in this process: the unknown-jets suite x the four classical controllers as one batch per controller (the
simulation), then the leaderboard of those records (the statistics: IQM and stratified-bootstrap CIs of every paired
ratio, probabilities of improvement; agents.benchmark.leaderboard.leaderboard). Part 2, as processes: `python evaluate.py --suite
unknown-jets --controllers <the four> --figures false`, batched (the default) against `--batch false`.
Usage: python benchmarks/bench_statistics.py
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import _common

from agents.benchmark.leaderboard import leaderboard
from agents.benchmark.runner import parse_controllers, run_suite
from sj_gym.suites import load_suite

MEASURES = [
    "agents/benchmark/statistics.py",
    "agents/benchmark/leaderboard.py",
]  # the paths this benchmark measures: its result is stale once one changes

CLASSICAL = "adaptive-inverse,fixed-inverse,baseline-inverse,perfect-inverse"
ROOT = Path(__file__).resolve().parents[1]


def process(*extra: str) -> float:
    with tempfile.TemporaryDirectory() as out:
        args = [sys.executable, str(ROOT / "evaluate.py"), "--suite", "unknown-jets", "--controllers", CLASSICAL]
        start = time.perf_counter()
        subprocess.run([*args, "--figures", "false", "--out", out, *extra], check=True, capture_output=True, cwd=out)
        return time.perf_counter() - start


def main() -> None:
    suite, specs = load_suite("unknown-jets"), parse_controllers(CLASSICAL)
    start = time.perf_counter()
    leaderboard([run_suite(suite, specs)], specs)  # warm-up: the kernel's compile cache, imports (scipy.stats)
    first = time.perf_counter() - start
    start = time.perf_counter()
    result = run_suite(suite, specs)
    sim = time.perf_counter() - start
    start = time.perf_counter()
    leaderboard([result], specs)
    stats = time.perf_counter() - start
    batched, sequential = process(), process("--batch", "false")
    rows = [
        ["simulation (4 controllers x 50 episodes, batched)", sim, 1.0],
        ["leaderboard statistics", stats, stats / sim],
        ["first simulation + statistics of the process (imports, compile cache)", first, first / sim],
        ["evaluate.py --suite unknown-jets (process, batched)", batched, batched / sim],
        ["evaluate.py --suite unknown-jets --batch false (process)", sequential, sequential / sim],
    ]
    print(_common.table(rows, ["what", "s", "x simulation"]))
    print(f"statistics / simulation {stats / sim:.2f} (target <= 0.10); whole process {batched:.1f} s (target <= 6 s), "
          f"{sequential / batched:.1f}x faster than one episode at a time (target >= 10x)")  # fmt: skip
    _common.save("statistics", {"simulation_s": sim, "statistics_s": stats, "first_call_s": first,
                                "process_batched_s": batched, "process_sequential_s": sequential})  # fmt: skip


if __name__ == "__main__":
    main()
