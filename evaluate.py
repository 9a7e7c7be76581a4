"""Evaluate controllers on the same seeded episodes of an sj_gym env, with the same reward; or benchmark them on the
frozen suites (``--suite``); or sweep their robustness (``--sweep``).

The plain evaluation writes OUT/metrics.json (one record per controller and episode), OUT/summary.json (mean, IQM and
95 % percentile-bootstrap CIs per controller), OUT/config.json and the paper-style figures under OUT/figures/, and
prints a summary table (:mod:`agents.comparison`). ``--suite`` writes the paired leaderboard
(:func:`agents.scoring.run_benchmark`); ``--sweep`` the robustness tables (:mod:`agents.robustness`).

Example:
    python evaluate.py --env-id sj_gym/SyntheticJet-v0 \\
        --controllers adaptive-inverse,fixed-inverse,baseline-inverse,perfect-inverse --out results/paper
"""

from __future__ import annotations

import shlex
import sys

from agents.cli import CLIError, parse_config, reject_inapplicable, run_cli
from agents.configs import EvalConfig

PLAIN_ONLY = ("env_id", "episodes", "seed", "env_kwargs")  # the suites fix their own envs, episodes and seeds


def main(argv: list[str] | None = None) -> None:
    cfg = parse_config(EvalConfig, argv)
    if cfg.suite != "none" and cfg.sweep != "none":
        raise CLIError("--suite and --sweep: expected one of them, got both")
    if cfg.suite != "none":
        from agents.scoring import run_benchmark

        reject_inapplicable(cfg, (*PLAIN_ONLY, "sweep_scales"), "to --suite (the suites fix their envs, episodes and seeds)")
        command = "python evaluate.py " + shlex.join(sys.argv[1:] if argv is None else argv)
        run_benchmark(cfg.suite, cfg.controllers, cfg.out, batch=cfg.batch, figures=cfg.figures, command=command)
        return
    reject_inapplicable(cfg, ("batch",), "without --suite")
    if cfg.sweep != "none":
        from agents.robustness import run_sweeps

        reject_inapplicable(cfg, ("env_id",), "to --sweep (each sweep names its env)")
        run_sweeps(cfg)
    else:
        from agents.comparison import evaluate

        reject_inapplicable(cfg, ("sweep_scales",), "without --sweep disturbance or all")
        evaluate(cfg)


if __name__ == "__main__":
    sys.exit(run_cli(main))
