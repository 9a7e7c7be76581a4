"""ISE, effort and smoothness of trained runs against the adaptive inverse, on validation episodes only.

A probe for choosing training weights (issue 28, ask 4: ``effort_penalty``, ``smoothness_penalty``) without touching
a test episode: each run flies ``validation_suite(N)`` (the episodes that select a run's best model), clean and
with gyro noise, and the script prints the paired median ratio of each metric to the adaptive inverse on the same
episodes, and the episodes that left the envelope. The leaderboard, not this, is the result of record.

    python benchmarks/probe_validation_tradeoff.py LABEL=ppo:RUN_DIR [LABEL=policy:FOLDER ...] [--episodes 40]
"""

from __future__ import annotations

import argparse

import _common  # noqa: F401  (the repository on sys.path)
import numpy as np

from agents.benchmark.runner import parse_controllers, run_suite_batched
from agents.benchmark.statistics import paired_ratio
from sj_gym.suites import validation_suite

METRICS = ("ise", "control_effort", "smoothness_u")
CONDITIONS = {"clean": None, "noisy": {"sensor_noise": 0.03}}  # the noisy-sensors suite's sigma


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="LABEL=ppo:RUN_DIR or LABEL=policy:FOLDER (evaluate.py's controller names)")
    p.add_argument("--episodes", type=int, default=40, help="validation episodes per condition")
    args = p.parse_args()
    specs = parse_controllers(["adaptive-inverse", *args.runs])
    for condition, overrides in CONDITIONS.items():
        records = run_suite_batched(validation_suite(args.episodes, overrides), specs).records
        for spec in specs[1:]:
            rows = [r for r in records if r["controller"] == spec.label]
            ratios = {k: float(np.median(paired_ratio(records, spec.label, k))) for k in METRICS}
            out = sum(r["terminated"] for r in rows)
            cells = "  ".join(f"{k} {v:.3g}" for k, v in ratios.items())
            print(f"{condition:6s} {spec.label:12s} {cells}  out {out}/{len(rows)}", flush=True)


if __name__ == "__main__":
    main()
