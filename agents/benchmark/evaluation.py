"""The plain evaluation: controllers on the same seeded episodes of one env, with the same reward.

Writes OUT/metrics.json (one record per controller and episode), OUT/summary.json (mean, IQM and 95 % percentile
bootstrap CIs per controller), OUT/config.json and the paper-style figures under OUT/figures/.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from agents.config import EvalConfig, parse_json_object
from agents.errors import InputError
from agents.files import atomic_write_json, ensure_writable


def make_eval_env(env_id: str, env_kwargs: dict[str, Any]) -> Any:
    """The env every controller is evaluated on; the time limit follows dt (sj_gym.make)."""
    import sj_gym

    if env_id not in sj_gym.ENV_IDS:
        raise InputError(f"--env-id: expected one of {sorted(sj_gym.ENV_IDS)}, got {env_id!r}")
    return sj_gym.make(env_id, **env_kwargs)


def evaluate(cfg: EvalConfig, verbose: bool = True) -> list[dict[str, Any]]:
    """Run every controller of ``cfg`` and write the outputs; return the metric records."""
    from agents import provenance
    from agents.benchmark.episodes import episode_metrics, run_episode
    from agents.benchmark.figures import paper_figures
    from agents.benchmark.statistics import bootstrap_summary
    from agents.controllers import make_controller

    if cfg.episodes < 1:
        raise InputError(f"--episodes: expected >= 1, got {cfg.episodes}")
    env_kwargs = parse_json_object(cfg.env_kwargs)
    names = controller_names(cfg.controllers)
    env = make_eval_env(cfg.env_id, env_kwargs)
    controllers = {n: make_controller(n, env) for n in names}  # fail before running anything
    out = Path(cfg.out)
    ensure_writable(out)
    records: list[dict[str, Any]] = []
    first: dict[str, Any] = {}
    for label, ctrl in controllers.items():
        for ep in range(cfg.episodes):
            seed = cfg.seed + ep
            rec = run_episode(env, ctrl, seed)
            m = episode_metrics(rec, ctrl.name, ctrl.diagnostics(), cfg.env_id, seed, ep)
            m["controller"] = label
            records.append(m)
            if ep == 0:
                first[label] = rec
    summary = {
        label: bootstrap_summary(np.array([r["ise"] for r in records if r["controller"] == label])) for label in controllers
    }
    atomic_write_json(out / "config.json", dataclasses.asdict(cfg))
    atomic_write_json(out / "metrics.json", records)
    atomic_write_json(
        out / "summary.json", {"metric": "ise", "env_id": cfg.env_id, "controllers": summary, "provenance": provenance.record()}
    )
    if cfg.figures:
        paper_figures(first, env.unwrapped.reveal_truth().plant.B, out / "figures", cfg.env_id.split("/")[-1])
    if verbose:
        print(format_table(records, summary))
    env.close()
    return records


def format_table(records: list[dict[str, Any]], summary: dict[str, dict[str, float]]) -> str:
    """A fixed-width summary: ISE statistics and mean tracking metrics per controller."""
    head = (
        f"{'controller':<28}{'ISE mean':>11}{'IQM':>11}{'95% CI':>24}{'RMS last10s':>13}{'max|e|':>9}{'clip%':>7}{'A7 viol':>8}"
    )
    lines = [head, "-" * len(head)]
    for label, s in summary.items():
        rows = [r for r in records if r["controller"] == label]
        rms10 = np.mean([np.sqrt(np.mean(np.square(list(r["rms_error_last_10s"].values())))) for r in rows])
        maxe = np.mean([r["max_abs_error"] for r in rows])
        clip = 100 * np.mean([r["clipped_fraction"] for r in rows])
        viol = sum(r.get("assumption7_violations", 0) for r in rows)
        ci = "n/a (1 episode)" if s["ci95_low"] is None else f"[{s['ci95_low']:.4g}, {s['ci95_high']:.4g}]"
        lines.append(f"{label:<28}{s['mean']:>11.4g}{s['iqm']:>11.4g}{ci:>24}{rms10:>13.4g}{maxe:>9.3g}{clip:>7.1f}{viol:>8d}")
    return "\n".join(lines)


def controller_names(text: str) -> list[str]:
    """The plain evaluation's controllers: the ``--controllers`` items (quoted paths kept whole), labels not taken."""
    from agents.benchmark.runner import split_controllers

    names = split_controllers(text)
    if not names:
        raise InputError("--controllers: expected at least one controller name")
    return names
