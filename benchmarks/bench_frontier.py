"""The classical family of the frontier (ISE against actuator budget, :mod:`agents.benchmark.frontier`).

The adaptive inverse at each gain set on the validation front of the all-conditions gain search (chosen on
validation episodes only), and at the paper's gains, on every episode of every in-distribution test suite, one batch
per suite and gain set. The README's frontier section pairs them on those episodes and draws the figure.

    python benchmarks/bench_frontier.py      # writes benchmarks/results/frontier.json (then update_readme.py)
"""

from __future__ import annotations

import argparse
import hashlib
import time
from pathlib import Path

import _common

from agents.benchmark.frontier import fly, validation_budget, validation_front
from sj_gym.suites import IN_DISTRIBUTION

MEASURES = [
    "sj_gym/kernel.py",
    "sj_gym/dynamics.py",
    "sj_gym/model.py",
    "sj_gym/suites.py",
    "agents/controllers/adaptive_inverse.py",
    "agents/controllers/tuned.py",
    "agents/benchmark/runner.py",
    "agents/benchmark/episodes.py",
    "agents/benchmark/frontier.py",
]
ROOT = Path(__file__).resolve().parents[1]
SEARCH = "docs/data/gain_search_all_conditions.json"


def main() -> None:
    import json

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--search", default=SEARCH, help="the gain search's record (relative to the repository)")
    args = _common.parse_args(p)
    text = (ROOT / args.search).read_bytes()
    front = validation_front(json.loads(text)["trials"])
    gain_sets = {"adaptive-inverse": None} | {f"gains-{t['trial']}": t["gains"] for t in front if t["trial"] != 0}
    start = time.perf_counter()
    flown = fly(gain_sets, IN_DISTRIBUTION)
    wall = time.perf_counter() - start
    validation = {f"gains-{t['trial']}" if t["trial"] else "adaptive-inverse": dict(
        zip(("budget", "ise"), validation_budget(t["ratios"]), strict=True)) for t in front}  # fmt: skip
    path = _common.save("frontier", {
        "command": "python benchmarks/bench_frontier.py",
        "search": {"file": args.search, "sha256": hashlib.sha256(text).hexdigest()},
        "gain_sets": {label: {"gains": g, "validation": validation[label]} for label, g in gain_sets.items()},
        "suites": list(flown["adaptive-inverse"]),
        "wall_s": wall,
        "records": flown,
    })  # fmt: skip
    rows = [
        [label, v["validation"]["budget"], v["validation"]["ise"]]
        for label, v in json.loads(path.read_text())["gain_sets"].items()
    ]
    print(_common.table(rows, ["gain set", "validation budget", "validation ISE"]))
    print(f"{len(gain_sets)} gain sets x {len(IN_DISTRIBUTION)} suites in {wall:.0f} s; wrote {path}")


if __name__ == "__main__":
    main()
