"""Evaluate controllers on the same seeded episodes of an sj_gym env, with the same reward; or benchmark them on the
frozen suites (``--suite``); or sweep their robustness (``--sweep``).

The plain evaluation writes OUT/metrics.json (one record per controller and episode), OUT/summary.json (mean, IQM and
95 % percentile-bootstrap CIs per controller), OUT/config.json and the paper-style figures under OUT/figures/, and
prints a summary table (:mod:`agents.benchmark.evaluation`). ``--suite`` writes the paired leaderboard
(:func:`agents.benchmark.scoring.run_benchmark`); ``--sweep`` the robustness tables (:mod:`agents.benchmark.robustness`).

Example:
    python evaluate.py --env-id sj_gym/SyntheticJet-v0 \\
        --controllers adaptive-inverse,fixed-inverse,baseline-inverse,perfect-inverse --out results/paper
"""

from __future__ import annotations

import sys

from agents.cli.commands import evaluate_main as main
from agents.cli.commands import run_cli

if __name__ == "__main__":
    sys.exit(run_cli(main))
