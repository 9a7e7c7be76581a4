"""Evaluate controllers on the same seeded episodes of an sj_gym env, with the same reward.

Writes OUT/metrics.json (one record per controller and episode), OUT/summary.json
(mean, IQM and 95% bootstrap CIs per controller), OUT/config.json and the paper-style
figures under OUT/figures/, and prints a summary table.

Example:
    python evaluate.py --env-id sj_gym/SyntheticJet-v0 \\
        --controllers adaptive-inverse,fixed-inverse,baseline-inverse,perfect-inverse --out results/paper
"""

from __future__ import annotations

import dataclasses
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.cli import CLIError, arg, atomic_write_json, atomic_write_text, parse_config, run_cli


@dataclass
class EvalConfig:
    """Evaluate controllers on the same seeded episodes of an sj_gym env."""

    env_id: str = arg("sj_gym/SyntheticJet-v0", "registered sj_gym env id")
    controllers: str = arg(
        "adaptive-inverse,fixed-inverse,baseline-inverse,perfect-inverse",
        "comma-separated: adaptive-inverse, fixed-inverse, baseline-inverse, perfect-inverse (oracle), ppo:RUN_DIR_OR_MODEL",
    )
    episodes: int = arg(1, "episodes per controller; episode i is reset with seed + i")
    seed: int = arg(0, "seed of the first episode")
    env_kwargs: str = arg("{}", "JSON object of keyword overrides passed to the env (e.g. '{\"dt\": 0.001}')")
    out: str = arg("results/eval", "output directory")
    figures: bool = arg(True, "write the paper-style figures (first episode of each controller)")
    sweep: str = arg(
        "none",
        "robustness sweep instead of the plain evaluation: disturbance (ISE vs k3 scale on SyntheticJetDisturbed-v0), "
        "mismatch (ISE vs jet-parameter mismatch on SyntheticJetRandomized-v0), all, or none",
    )
    sweep_scales: str = arg("0,0.5,1,2,4", "disturbance sweep: multiples of Table 3's k3*")
    suite: str = arg(
        "none",
        "benchmark instead of the plain evaluation: 'all' or comma-separated frozen suites (paper, paper-disturbed, "
        "unknown-jets, jet-damage, array-failure, noisy-sensors, lagged-actuators); writes a leaderboard paired against "
        "adaptive-inverse (which must be among --controllers). --env-id, --episodes, --seed and --env-kwargs are the suites' own then",
    )
    batch: bool = arg(
        True,
        "with --suite: run each suite's episodes as one batch of the native vector env per controller (the default; "
        "bit-identical to the one-episode-at-a-time path, which --batch false runs)",
    )


def parse_env_kwargs(text: str) -> dict[str, Any]:
    try:
        kw = json.loads(text)
    except json.JSONDecodeError as exc:
        raise CLIError(f"--env-kwargs: expected a JSON object, got {text!r} ({exc.msg})") from None
    if not isinstance(kw, dict):
        raise CLIError(f"--env-kwargs: expected a JSON object, got {type(kw).__name__}")
    return kw


def make_eval_env(env_id: str, env_kwargs: dict[str, Any]) -> Any:
    """The env every controller is evaluated on; the time limit follows dt (sj_gym.make)."""
    import sj_gym

    if env_id not in sj_gym.ENV_IDS:
        raise CLIError(f"--env-id: expected one of {sorted(sj_gym.ENV_IDS)}, got {env_id!r}")
    return sj_gym.make(env_id, **env_kwargs)


def evaluate(cfg: EvalConfig, verbose: bool = True) -> list[dict[str, Any]]:
    """Run every controller of ``cfg`` and write the outputs; return the metric records."""
    from agents import make_controller
    from agents.evaluation import bootstrap_summary, episode_metrics, run_episode
    from agents.plots import paper_figures

    if cfg.episodes < 1:
        raise CLIError(f"--episodes: expected >= 1, got {cfg.episodes}")
    env_kwargs = parse_env_kwargs(cfg.env_kwargs)
    names = [n.strip() for n in cfg.controllers.split(",") if n.strip()]
    if not names:
        raise CLIError("--controllers: expected at least one controller name")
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
            m = episode_metrics(rec, ctrl, cfg.env_id, seed, ep)
            m["controller"] = label
            records.append(m)
            if ep == 0:
                first[label] = rec
    summary = {
        label: bootstrap_summary(np.array([r["ise"] for r in records if r["controller"] == label])) for label in controllers
    }
    atomic_write_json(out / "config.json", dataclasses.asdict(cfg))
    atomic_write_json(out / "metrics.json", records)
    atomic_write_json(out / "summary.json", {"metric": "ise", "env_id": cfg.env_id, "controllers": summary})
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
        ci = f"[{s['ci95_low']:.4g}, {s['ci95_high']:.4g}]"
        lines.append(f"{label:<28}{s['mean']:>11.4g}{s['iqm']:>11.4g}{ci:>24}{rms10:>13.4g}{maxe:>9.3g}{clip:>7.1f}{viol:>8d}")
    return "\n".join(lines)


def sweep_disturbance(cfg: EvalConfig, names: list[str]) -> dict[str, dict[str, float]]:
    """ISE of every controller on SyntheticJetDisturbed-v0 with k3* scaled (the prior's k3(0) unchanged)."""
    from agents import make_controller
    from agents.evaluation import run_episode
    from sj_gym.model import TABLE3_K3

    env_kwargs = parse_env_kwargs(cfg.env_kwargs)
    table: dict[str, dict[str, float]] = {n: {} for n in names}
    for scale in (float(x) for x in cfg.sweep_scales.split(",")):  # checked by run_sweeps
        env = make_eval_env("sj_gym/SyntheticJetDisturbed-v0", {**env_kwargs, "k3": [scale * k for k in TABLE3_K3]})
        for n in names:
            rec = run_episode(env, make_controller(n, env), cfg.seed, record_estimates=False)
            table[n][f"{scale:g}"] = float((rec.e**2).sum() * rec.dt)
    return table


def sweep_mismatch(cfg: EvalConfig, names: list[str]) -> list[dict[str, Any]]:
    """Per-episode ISE on SyntheticJetRandomized-v0 with each episode's relative jet-parameter mismatch
    ``||theta* - theta(0)|| / ||theta(0)||`` (read from the env by this harness, never by a controller)."""
    from agents import make_controller
    from agents.evaluation import run_episode

    env = make_eval_env("sj_gym/SyntheticJetRandomized-v0", parse_env_kwargs(cfg.env_kwargs))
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


def run_sweeps(cfg: EvalConfig) -> None:
    from agents import make_controller
    from agents.evaluation import check_finite
    from agents.plots import bar_plot

    names = [n.strip() for n in cfg.controllers.split(",") if n.strip()]
    out = Path(cfg.out)
    if cfg.sweep not in ("disturbance", "mismatch", "all"):
        raise CLIError(f"--sweep: expected none, disturbance, mismatch or all, got {cfg.sweep!r}")
    if cfg.episodes < 1:
        raise CLIError(f"--episodes: expected >= 1, got {cfg.episodes}")
    if not names:
        raise CLIError("--controllers: expected at least one controller name")
    try:
        scales = [float(x) for x in cfg.sweep_scales.split(",")]
    except ValueError:
        raise CLIError(f"--sweep-scales: expected comma-separated numbers, got {cfg.sweep_scales!r}") from None
    if not scales or not all(np.isfinite(x) and x >= 0 for x in scales):
        raise CLIError(f"--sweep-scales: expected finite numbers >= 0, got {cfg.sweep_scales!r}")
    probe = make_eval_env("sj_gym/SyntheticJetDisturbed-v0", parse_env_kwargs(cfg.env_kwargs))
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


def ensure_writable(out: Path) -> None:
    """Fail before any work if ``out`` cannot be created or written."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise CLIError(f"--out: cannot write to {out} ({exc.strerror or exc})") from None


def run_benchmark(cfg: EvalConfig, verbose: bool = True) -> dict[str, Any]:
    """Every controller on the frozen suites; writes metrics.json, leaderboard.{json,md}, figures; returns the board."""
    import time

    from agents.benchmark import parse_controllers, run_suite, run_suite_batched
    from agents.report import figures, finite_board, leaderboard, markdown
    from agents.statistics import BASELINE
    from sj_gym.suites import load_suite, suite_names

    names = suite_names(cfg.suite)
    specs = parse_controllers(cfg.controllers)
    if BASELINE not in [s.label for s in specs]:
        raise CLIError(f"--controllers: the leaderboard is paired against {BASELINE!r}; include it")
    suites = [load_suite(n) for n in names]
    out = Path(cfg.out)
    ensure_writable(out)
    from agents import make_controller

    probe_env = suites[0].episodes[0].make_env()
    for spec in specs:  # fail before running anything: every policy loads
        for name in spec.runs:
            make_controller(name, probe_env)
    start = time.perf_counter()
    results = []
    for suite in suites:
        if verbose:
            print(f"{suite.id}: {len(suite.episodes)} episodes x {sum(s.n_runs for s in specs)} controller runs", flush=True)
        results.append((run_suite_batched if cfg.batch else run_suite)(suite, specs, verbose=verbose))
    board = leaderboard(results, specs)
    board["wall_s"] = time.perf_counter() - start
    import shlex

    args = ["--suite", cfg.suite, "--controllers", cfg.controllers, "--out", cfg.out] + (
        [] if cfg.batch else ["--batch", "false"]
    )
    board["command"] = "python evaluate.py " + shlex.join(args)
    records = [r for res in results for r in res.records]
    atomic_write_json(out / "config.json", dataclasses.asdict(cfg))
    atomic_write_json(out / "metrics.json", records)
    atomic_write_json(out / "leaderboard.json", finite_board(board))
    text = markdown(board)
    atomic_write_text(out / "leaderboard.md", text)
    if cfg.figures:
        figures(board, results, specs, out / "figures")
    if verbose:
        print(text)
        print(f"wall time {board['wall_s']:.0f} s; written to {out}")
    return board


def main(argv: list[str] | None = None) -> None:
    cfg = parse_config(EvalConfig, argv)
    if cfg.suite != "none" and cfg.sweep != "none":
        raise CLIError("--suite and --sweep: expected one of them, got both")
    if cfg.suite != "none":
        run_benchmark(cfg)
    elif cfg.sweep != "none":
        run_sweeps(cfg)
    else:
        evaluate(cfg)


if __name__ == "__main__":
    sys.exit(run_cli(main))
