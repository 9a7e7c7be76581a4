"""Import time, the kernel's first-use compile time (empty numba cache) and gym.make + first step (warm cache).

Each number is a fresh Python process, timed inside it; the cold run points NUMBA_CACHE_DIR
at an empty folder, the warm runs at one the cold run filled (median of ``--runs``).
Usage: python benchmarks/bench_startup.py [--runs 5]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import _common

MEASURES = [
    "sj_gym/__init__.py",
    "sj_gym/env.py",
    "sj_gym/kernel.py",
]  # the paths this benchmark measures: its result is stale once one changes

PROBE = r"""
import json, time
t0 = time.perf_counter()
import gymnasium as gym
import sj_gym

t1 = time.perf_counter()
env = gym.make("sj_gym/SyntheticJet-v0")
env.reset(seed=0)
env.step(env.action_space.sample())
t2 = time.perf_counter()
venv = gym.make_vec("sj_gym/SyntheticJet-v0", num_envs=8192, vectorization_mode="vector_entry_point")
venv.reset(seed=0)
venv.step(venv.action_space.sample())
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "make_first_step_s": t2 - t1, "vector_make_first_step_s": t3 - t2}))
"""


def probe(cache: Path) -> dict[str, float]:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True, timeout=600)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--runs", type=int, default=5)
    args = _common.parse_args(p)
    with tempfile.TemporaryDirectory() as tmp:
        cold = probe(Path(tmp))  # compiles the serial kernel (single env) and the parallel one (8192 rows)
        warm = [probe(Path(tmp)) for _ in range(args.runs)]
    med = {k: statistics.median(w[k] for w in warm) for k in warm[0]}
    rows = [[k, cold[k], med[k]] for k in cold]
    print(_common.table(rows, ["fresh process", "cold numba cache (s)", "warm cache, median (s)"]))
    print("issue target: gym.make + first step < 2 s with a warm cache")
    _common.save("startup", {"cold": cold, "warm_median": med, "runs": args.runs})


if __name__ == "__main__":
    main()
