"""ISE, effort and smoothness of trained runs against the adaptive inverse, on validation episodes only.

A probe for choosing training weights or a selection rule (issue 28, ask 4: ``effort_penalty``,
``smoothness_penalty``) without touching a test episode: each run flies the validation episodes under every
multi-episode in-distribution suite's condition (:func:`sj_gym.suites.validation_conditions`: clean, the two fault
suites' faults, gyro noise, actuator lag), and the script prints, per condition, the paired IQM ratio of each metric
to the adaptive inverse on the same episodes (the leaderboard's statistic) and the episodes that left the envelope,
and the worst ratio over the conditions. ``--checkpoints`` gives one row per checkpoint of each run directory
instead (the trade-off along a training). The leaderboard, not this, is the result of record.

    python benchmarks/probe_validation_tradeoff.py LABEL=policy:RUN_DIR [LABEL=policy:FOLDER ...] [--episodes 20]
    python benchmarks/probe_validation_tradeoff.py --checkpoints RUN_DIR [RUN_DIR ...]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import _common  # noqa: F401  (the repository on sys.path)

from agents.benchmark.runner import parse_controllers, run_suite
from agents.benchmark.statistics import iqm, paired_ratio
from agents.learning.checkpoints import CHECKPOINT_PREFIX, checkpoint_steps, checkpoints_in
from sj_gym.suites import validation_conditions

METRICS = ("ise", "control_effort", "smoothness_u")


def checkpoint_specs(run_dirs: list[str]) -> list[str]:
    """``LABEL=policy:FILE`` for every checkpoint of each run, in training order (LABEL: run name @ agent steps)."""
    specs = []
    for run in map(Path, run_dirs):
        found = sorted(checkpoints_in(run / "checkpoints"), key=checkpoint_steps)
        if not found:
            raise SystemExit(f"--checkpoints: {run}/checkpoints holds no {CHECKPOINT_PREFIX}_<steps>_steps.zip")
        specs += [f"{run.name}@{checkpoint_steps(path)}=policy:{path}" for path in found]
    return specs


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="LABEL=policy:RUN_DIR (evaluate.py's controller names), or with "
                   "--checkpoints run directories")  # fmt: skip
    p.add_argument("--checkpoints", action="store_true", help="one row per checkpoint of each run directory")
    p.add_argument("--episodes", type=int, default=20, help="validation episodes per condition")
    args = p.parse_args(argv)
    if args.episodes < 1:
        raise SystemExit(f"--episodes: expected a positive count, got {args.episodes}")
    specs = parse_controllers(["adaptive-inverse", *(checkpoint_specs(args.runs) if args.checkpoints else args.runs)])
    table: dict[str, dict[str, tuple[float, float, float, int]]] = {s.label: {} for s in specs[1:]}
    for condition, suite in validation_conditions(args.episodes).items():
        records = run_suite(suite, specs).records
        for spec in specs[1:]:
            ratios = tuple(float(iqm(paired_ratio(records, spec.label, k))) for k in METRICS)
            out = sum(r["terminated"] for r in records if r["controller"] == spec.label)
            table[spec.label][condition] = (*ratios, out)
    print(f"paired IQM ratio to the adaptive inverse, ISE / effort / smoothness, {args.episodes} validation episodes "
          "per condition (! episodes out of the envelope)")  # fmt: skip
    for label, row in table.items():
        worst = "/".join(f"{max(v[j] for v in row.values()):.3g}" for j in range(3))
        cells = "  ".join(f"{c} {v[0]:.3g}/{v[1]:.3g}/{v[2]:.3g}" + (f" !{v[3]}" if v[3] else "") for c, v in row.items())
        print(f"{label}  worst {worst}  |  {cells}", flush=True)


if __name__ == "__main__":
    main()
