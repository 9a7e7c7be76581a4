"""Robustness sweeps of the plain evaluation: ISE against the disturbance amplitude and against the jet mismatch."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from agents.benchmark.evaluation import controller_names, make_eval_env
from agents.config import RobustnessConfig, parse_json_object
from agents.errors import InputError
from agents.files import atomic_write_json, ensure_writable


def sweep_disturbance(cfg: RobustnessConfig, names: list[str]) -> dict[str, dict[str, float]]:
    """ISE of every controller on SyntheticJetDisturbed-v0 with k3* scaled (the prior's k3(0) unchanged)."""
    from agents.benchmark.episodes import run_episode
    from agents.controllers import make_controller
    from sj_gym.model import TABLE3_K3

    env_kwargs = parse_json_object(cfg.env_kwargs)
    table: dict[str, dict[str, float]] = {n: {} for n in names}
    for scale in (float(x) for x in cfg.sweep_scales.split(",")):  # checked by run_sweeps
        env = make_eval_env("sj_gym/SyntheticJetDisturbed-v0", {**env_kwargs, "k3": [scale * k for k in TABLE3_K3]})
        for n in names:
            rec = run_episode(env, make_controller(n, env), cfg.seed, record_estimates=False)
            table[n][f"{scale:g}"] = float((rec.e**2).sum() * rec.dt)
    return table


def sweep_mismatch(cfg: RobustnessConfig, names: list[str]) -> list[dict[str, Any]]:
    """Per-episode ISE on SyntheticJetRandomized-v0 with each episode's relative jet-parameter mismatch
    ``||theta* - theta(0)|| / ||theta(0)||`` (read from the env by this harness, never by a controller)."""
    from agents.benchmark.episodes import run_episode
    from agents.controllers import make_controller

    env = make_eval_env("sj_gym/SyntheticJetRandomized-v0", parse_json_object(cfg.env_kwargs))
    prior = env.unwrapped.prior
    theta0 = np.concatenate([prior.theta1_init, prior.theta2_init])
    rows: list[dict[str, Any]] = []
    for n in names:
        ctrl = make_controller(n, env)
        for ep in range(cfg.episodes):
            rec = run_episode(env, ctrl, cfg.seed + ep, record_estimates=False)
            true = np.concatenate([rec.truth.theta1, rec.truth.theta2])
            mismatch = float(np.linalg.norm(true - theta0) / np.linalg.norm(theta0))
            rows.append(
                {
                    "controller": n,
                    "seed": cfg.seed + ep,
                    "mismatch": mismatch,
                    "ise": float((rec.e**2).sum() * rec.dt),
                    "terminated": rec.terminated,
                }
            )
    return rows


def run_sweeps(cfg: RobustnessConfig) -> None:
    from agents.benchmark.episodes import check_finite
    from agents.benchmark.figures import bar_plot
    from agents.controllers import make_controller

    out = Path(cfg.out)
    if cfg.sweep not in ("disturbance", "mismatch", "all"):
        raise InputError(f"--sweep: expected none, disturbance, mismatch or all, got {cfg.sweep!r}")
    if cfg.episodes < 1:
        raise InputError(f"--episodes: expected >= 1, got {cfg.episodes}")
    names = controller_names(cfg.controllers)
    try:
        scales = [float(x) for x in cfg.sweep_scales.split(",")]
    except ValueError:
        raise InputError(f"--sweep-scales: expected comma-separated numbers, got {cfg.sweep_scales!r}") from None
    if not scales or not all(np.isfinite(x) and x >= 0 for x in scales):
        raise InputError(f"--sweep-scales: expected finite numbers >= 0, got {cfg.sweep_scales!r}")
    probe = make_eval_env("sj_gym/SyntheticJetDisturbed-v0", parse_json_object(cfg.env_kwargs))
    for n in names:  # fail before running anything
        make_controller(n, probe)
    ensure_writable(out)
    if cfg.sweep in ("disturbance", "all"):
        table = sweep_disturbance(cfg, names)
        check_finite(table, "sweep_disturbance")
        atomic_write_json(out / "sweep_disturbance.json", table)
        bar_plot(
            table,
            out / "sweep_disturbance.png",
            "k3* / Table 3 value",
            "ISE against disturbance amplitude (SyntheticJetDisturbed-v0)",
        )
        scales = list(next(iter(table.values())))
        print("ISE against disturbance amplitude (multiples of Table 3's k3*):")
        print(f"{'controller':<28}" + "".join(f"{s:>10}" for s in scales))
        for n, row in table.items():
            print(f"{n:<28}" + "".join(f"{row[s]:>10.4g}" for s in scales))
    if cfg.sweep in ("mismatch", "all"):
        rows = sweep_mismatch(cfg, names)
        check_finite(rows, "sweep_mismatch")
        atomic_write_json(out / "sweep_mismatch.json", rows)
        edges = np.quantile([r["mismatch"] for r in rows], [0, 1 / 3, 2 / 3, 1])
        binned: dict[str, dict[str, float]] = {}
        for n in names:
            for lo, hi in zip(edges[:-1], edges[1:], strict=True):
                sel = [r["ise"] for r in rows if r["controller"] == n and lo <= r["mismatch"] <= hi]
                if sel:
                    binned.setdefault(n, {})[f"{(lo + hi) / 2:.3f}"] = float(np.median(sel))
        bar_plot(
            binned,
            out / "sweep_mismatch.png",
            "relative jet-parameter mismatch ||theta* - theta(0)|| / ||theta(0)|| (tercile centres)",
            "median ISE against jet mismatch (SyntheticJetRandomized-v0)",
        )
        print("median ISE against jet-parameter mismatch (terciles of the drawn episodes):")
        cols = list(next(iter(binned.values())))
        print(f"{'controller':<28}" + "".join(f"{c:>10}" for c in cols))
        for n, row in binned.items():
            print(f"{n:<28}" + "".join(f"{row.get(c, float('nan')):>10.4g}" for c in cols))
    atomic_write_json(out / "config.json", dataclasses.asdict(cfg))
