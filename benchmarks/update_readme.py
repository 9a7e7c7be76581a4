"""Regenerate README.md's generated sections from measured results (never typed by hand).

Reads evaluate.py outputs under results/, the default training run under runs/, and
benchmarks/results/*.json; copies the figures and the source JSON into docs/ so the
README's numbers stay traceable to committed files. Run benchmarks/run_all.sh first
(or the individual commands it lists).
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RESULTS, RUNS, BENCH = ROOT / "results", ROOT / "runs", ROOT / "benchmarks" / "results"
DOCS = ROOT / "docs"
PPO_RUN = RUNS / "SyntheticJet-v0__ppo__seed0"
RANDOM_RUN = RUNS / "SyntheticJetRandomized-v0__ppo__seed0"

# What the paper states about each reproduced figure (Sec. VII).
PAPER_SAYS = {
    "tracking_errors_SyntheticJet-v0": "Fig. 9: e(t) asymptotically approaches zero; a transient at 50 s from the change of r(t), after which the error again approaches zero.",
    "desired_control_SyntheticJet-v0": "Fig. 10: the control signals u_d(t) of Eq. 11; beyond 50 s they are governed by the reference of Eq. 36.",
    "input_signals_SyntheticJet-v0": "Fig. 11: v_i(t) depend on r(t), hence their sinusoidal components and the change at 50 s.",
    "control_errors_SyntheticJet-v0": "Fig. 12: u_i - u_di do not converge to zero; some approach values that are not insignificant.",
    "weighted_control_errors_SyntheticJet-v0": "Fig. 13: the weighted control error B(u - u_d) is much closer to zero than the individual u_i - u_di.",
    "parameter_estimates_SyntheticJet-v0": "Sec. VII.A: the parameter errors converge to fixed constants (only boundedness is guaranteed, not convergence to theta*).",
    "tracking_errors_SyntheticJetDisturbed-v0": "Fig. 14: with disturbances the errors still go to zero; the transient is slightly more pronounced and lasts longer.",
    "control_errors_SyntheticJetDisturbed-v0": "Fig. 15: u_i - u_di do not all converge to zero, as in the no-disturbance case.",
}


def load(path: Path) -> Any:
    return json.loads(path.read_text()) if path.is_file() else None


STRICT = False  # render(): sections from the committed copies only (never refreshed from results/)
CHECKED = ("excerpt", "third_party_excerpt", "leaderboard", "third_party", "ood", "reproduction", "ppo", "sweep", "benchmarks",
           "learners", "statistics_speed", "seeds")  # every section: rebuilt from committed files alone (tests/test_generated.py)


class MissingSource(FileNotFoundError):
    """A generated section's source file is not committed."""


def keep(src: Path, name: str) -> str:
    """Copy a source file into docs/ (when it exists, and not in STRICT mode: else the committed copy stays) and
    return its README-relative path."""
    dst = DOCS / name
    dst.parent.mkdir(parents=True, exist_ok=True)
    if src.is_file() and not STRICT and src.resolve() != dst.resolve():
        shutil.copyfile(src, dst)
    return dst.relative_to(ROOT).as_posix()


def source(fresh: Path, name: str, section: str) -> Path:
    """The committed copy ``docs/<name>`` of a measured file, refreshed from ``fresh`` when a run left one (not in
    STRICT mode); missing, an error naming the section and the file."""
    dst = ROOT / keep(fresh, name)
    if not dst.is_file():
        raise MissingSource(f"generated section {section!r}: source {dst.relative_to(ROOT)} is missing (a run writes {fresh.relative_to(fresh.parents[2])})")
    return dst


def data(fresh: Path, name: str, section: str) -> Any:
    """:func:`source`'s file, read as JSON."""
    return load(source(fresh, name, section))


def figure(fresh: Path, name: str, section: str) -> str:
    """:func:`source`'s figure, as a README-relative path."""
    return source(fresh, name, section).relative_to(ROOT).as_posix()


def ise_table(dirs: dict[str, Path], section: str) -> tuple[list[str], dict[str, dict[str, float]]]:
    cols, rows = [], {}
    for col, d in dirs.items():
        summary = data(d / "summary.json", f"data/{d.name}_summary.json", section)
        cols.append(col)
        for ctrl, s in summary["controllers"].items():
            rows.setdefault(ctrl, {})[col] = s["mean"]
    return cols, rows


def md_table(header: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def reproduction() -> str:
    dirs = {
        "SyntheticJet-v0, dt 0.01": RESULTS / "paper",
        "SyntheticJet-v0, dt 0.001": RESULTS / "paper_dt0.001",
        "SyntheticJetDisturbed-v0, dt 0.01": RESULTS / "paper_disturbed",
        "SyntheticJetDisturbed-v0, dt 0.001": RESULTS / "paper_disturbed_dt0.001",
    }
    cols, rows = ise_table(dirs, "reproduction")
    lines = [
        "## Reproduction of Sec. VII",
        "",
        "ISE (sum of ‖e‖² dt over 100 s, one episode each; `evaluate.py`, see `benchmarks/run_all.sh`):",
        "",
    ]
    lines.append(
        md_table(["controller", *cols], [[c, *(f"{r[k]:.4g}" if k in r else "–" for k in cols)] for c, r in rows.items()])
    )
    m = data(RESULTS / "paper" / "metrics.json", "data/paper_metrics.json", "reproduction")
    for rec in m:
        if rec["controller"] == "adaptive-inverse":
            lines += [
                "",
                f"Adaptive inverse on SyntheticJet-v0 (dt 0.01): RMS error over the last 10 s "
                f"{json.dumps({k: round(v, 5) for k, v in rec['rms_error_last_10s'].items()})} deg/s; "
                f"assumption-(7) violations {rec['assumption7_violations']}, saturations {rec['saturations']}.",
            ]
    lines += ["", "| reproduced figure | what the paper states |", "|---|---|"]
    for stem, text in PAPER_SAYS.items():
        env = stem.rsplit("_", 1)[1]
        src = RESULTS / ("paper" if env == "SyntheticJet-v0" else "paper_disturbed") / "figures" / f"{stem}.png"
        lines.append(f"| ![{stem}]({figure(src, f'figures/{stem}.png', 'reproduction')}) | {text} |")
    return "\n".join(lines)


def ppo() -> str:
    """The default training run (``python train.py``) against the classical controllers, from its committed copies."""
    summary = data(PPO_RUN / "train_summary.json", "data/ppo_train_summary.json", "ppo")
    cfg = data(PPO_RUN / "config.json", "data/ppo_config.json", "ppo")
    dirs = {
        "SyntheticJet-v0": PPO_RUN / "eval",
        "SyntheticJetDisturbed-v0": RESULTS / "ppo_disturbed",
        "SyntheticJetRandomized-v0 (mean over episodes)": RESULTS / "ppo_randomized",
    }
    cols, rows = ise_table(dirs, "ppo")
    rows = {("ppo (default run)" if k.startswith("ppo:") else k): v for k, v in rows.items()}
    lines = [
        "## PPO against the paper's controller (the default run)",
        "",
        f"`python train.py` (defaults of `configs/ppo.yml`, seed {cfg['seed']}): {summary['num_timesteps']:,} agent steps "
        f"({summary['num_timesteps'] * cfg['hyperparams_resolved']['action_repeat']:,} env steps) in {summary['train_wall_s'] / 60:.1f} min of training "
        f"({summary['agent_steps_per_s']:.0f} agent steps/s). The policy is the best model on the validation episodes (seeds 3e8 + i, never a suite's); it was trained on SyntheticJet-v0 only and "
        "is evaluated unchanged on the other ids (same seeded episodes for every controller). ISE:",
        "",
        md_table(["controller", *cols], [[c, *(f"{r[k]:.4g}" if k in r else "–" for k in cols)] for c, r in rows.items()]),
    ]
    if "ppo (default run)" in rows and "fixed-inverse" in rows and "SyntheticJet-v0" in rows["ppo (default run)"]:
        p, f, a = (
            rows["ppo (default run)"]["SyntheticJet-v0"],
            rows["fixed-inverse"]["SyntheticJet-v0"],
            rows["adaptive-inverse"]["SyntheticJet-v0"],
        )
        lines += [
            "",
            f"On the paper scenario PPO's ISE is 1/{f / p:.0f} of the fixed inverse's (target: at most 1/40) and {p / a:.2f}x the adaptive inverse's.",
        ]
    curve = source(PPO_RUN / "learning_curve.csv", "data/ppo_learning_curve.csv", "ppo")
    pts = [line.split(",") for line in curve.read_text().splitlines()[1:]]
    sample = pts[:: max(1, len(pts) // 8)] + ([pts[-1]] if pts and pts[-1] not in pts[:: max(1, len(pts) // 8)] else [])
    png = DOCS / "figures" / "ppo_learning_curve.png"
    if not STRICT:  # the figure is drawn from the committed curve (render only reads it)
        from agents.benchmark.figures import bar_plot

        bar_plot({"ppo (default run)": {t: float(i) for t, i, _ in pts}}, png, "agent steps",
                 "PPO: validation ISE against agent steps (deterministic policy)")  # fmt: skip
    lines += [
        "",
        "Learning curve (mean validation ISE of the deterministic policy against agent steps, `learning_curve.csv`):",
        "",
        md_table(["agent steps", "ISE", "wall s"], [[f"{int(t):,}", f"{float(i):.4g}", w] for t, i, w in sample]),
        "",
        f"![learning curve]({figure(png, 'figures/ppo_learning_curve.png', 'ppo')})",
        "",
        "Tracking errors of the three controllers on the paper scenario (PPO's small fast oscillations are visible in pitch):",
        "",
        f"![ppo tracking errors]({figure(PPO_RUN / 'eval' / 'figures' / 'tracking_errors_SyntheticJet-v0.png', 'figures/ppo_tracking_errors_SyntheticJet-v0.png', 'ppo')})",
    ]
    return "\n".join(lines)


def sweep() -> str:
    dist = data(RESULTS / "sweep" / "sweep_disturbance.json", "data/sweep_disturbance.json", "sweep")
    mis = data(RESULTS / "sweep" / "sweep_mismatch.json", "data/sweep_mismatch.json", "sweep")
    lines = [
        "## Robustness sweeps",
        "",
        "`python evaluate.py --sweep all --controllers ... --episodes 30 --out results/sweep`",
        "",
    ]
    if dist is not None:
        scales = list(next(iter(dist.values())))
        lines += [
            "ISE on SyntheticJetDisturbed-v0 with k3* scaled (multiples of Table 3):",
            "",
            md_table(["controller", *scales], [[c, *(f"{r[s]:.4g}" for s in scales)] for c, r in dist.items()]),
            "",
            "Table 3 gives equal amplitudes and frequencies to each symmetric pair of arrays, whose B columns are opposite in roll and yaw: "
            "the disturbance then acts on the strongly damped pitch axis only, which is why the amplitude barely matters here. "
            "The randomized env draws each array's amplitude independently.",
            "",
        ]
        lines.append(f"![disturbance sweep]({figure(RESULTS / 'sweep' / 'sweep_disturbance.png', 'figures/sweep_disturbance.png', 'sweep')})")
    if mis is not None:
        import numpy as np

        names = list(dict.fromkeys(r["controller"] for r in mis))
        rows = []
        for n in names:
            v = np.array([r["ise"] for r in mis if r["controller"] == n])
            mm = np.array([r["mismatch"] for r in mis if r["controller"] == n])
            rows.append(
                [
                    n,
                    str(len(v)),
                    f"{np.median(v):.4g}",
                    f"{np.mean(v):.4g}",
                    f"{np.corrcoef(mm, v)[0, 1]:+.2f}" if len(v) > 2 else "–",
                ]
            )
        lines += [
            "",
            "SyntheticJetRandomized-v0, per-episode jet mismatch ‖theta* − theta(0)‖ / ‖theta(0)‖:",
            "",
            md_table(["controller", "episodes", "median ISE", "mean ISE", "corr(mismatch, ISE)"], rows),
        ]
        lines += ["", f"![mismatch sweep]({figure(RESULTS / 'sweep' / 'sweep_mismatch.png', 'figures/sweep_mismatch.png', 'sweep')})"]
    return "\n".join(lines)


def bench(name: str, section: str = "benchmarks") -> Any:
    """A benchmark's result, from its committed copy docs/data/bench_<name>.json (refreshed from benchmarks/results/)."""
    return data(BENCH / f"{name}.json", f"data/bench_{name}.json", section)


def benchmarks() -> str | None:
    lines = [
        "## Performance",
        "",
        "Measured by the scripts in `benchmarks/` (each prints its table and writes `benchmarks/results/*.json`; the figures below come from those files, copied into `docs/data/`).",
    ]
    step, vec, ppo_b, rep, mem, acc, render, startup, suites = (
        bench(n) for n in ("step", "vector", "ppo", "reproduction", "memory", "accuracy", "render", "startup", "suites")
    )
    if not any((step, vec, ppo_b, rep, mem, acc, render, startup, suites)):
        return None
    anym = next((b for b in (step, vec, ppo_b, rep, mem, acc, render, startup, suites) if b), None)
    if anym:
        m = anym["machine"]
        lines += ["", f"Machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, numpy {m['numpy']}, {m['date']}."]
    if acc:
        errs = ", ".join(f"{e:.1e} at dt = {dt}" for dt, e in acc["worst_relative_error"].items())
        lines += [
            "",
            f"- Integration accuracy against `solve_ivp` (DOP853, rtol 1e-12), {acc['steps']} random ZOH steps (`bench_accuracy.py`): worst relative state error {errs} (target ≤ 1e-9)"
            + (
                "; with the realism options at dt = 0.01: "
                + ", ".join(f"{k} {v:.1e}" for k, v in acc["realism_worst_relative_error"].items())
                if "realism_worst_relative_error" in acc
                else ""
            )
            + ".",
        ]
    lines += ["", "Every env steps through one compiled kernel (`sj_gym/kernel.py`, numba, `cache=True`), laid out as structure of "
              "arrays (a quantity of every row contiguous; each operation a loop over the rows)."]
    if step:
        u = step["us_per_step"]
        lines += [
            "",
            f"- Single env step through `gymnasium.make` (`bench_step.py`): {u['sj_gym/SyntheticJet-v0']:.2f} µs vs Pendulum-v1 {u['Pendulum-v1']:.2f} µs, "
            f"ratio **{step['ratio_vs_pendulum']:.2f}** (target ≤ 0.6).",
        ]
        if "realism_ratio_vs_off" in step:
            lines[-1] += (
                " Realism options on, time per step as a ratio to off (target ≤ 1.15): "
                + ", ".join(f"{k} {v:.2f}" for k, v in step["realism_ratio_vs_off"].items())
                + "."
            )
    if vec:
        rows = [
            [n, f"{r['sj_gym']:.3g}", f"{r['CartPoleVectorEnv']:.3g}", f"{r['ratio']:.2f}"]
            for n, r in vec["env_steps_per_s"].items()
        ]
        par = f"; the rows are spread over the cores from N = {vec['parallel_min_rows']}" if "parallel_min_rows" in vec else ""
        lines += [
            "",
            f"- Batched env-steps/s against Gymnasium's CartPoleVectorEnv (`bench_vector.py`; target ≥ 1.5 at N = 1024 and 16384{par}):",
            "",
            md_table(["N", "sj_gym", "CartPoleVectorEnv", "ratio"], rows),
        ]
        if "realism_ratio_vs_off" in vec:
            lines += [
                "",
                f"  Realism options at N = {vec['realism_n']}, time per step as a ratio to off (target ≤ 1.15): "
                + ", ".join(f"{k} {v:.2f}" for k, v in vec["realism_ratio_vs_off"].items())
                + ".",
            ]
    if startup:
        c, w = startup["cold"], startup["warm_median"]
        lines += [
            "",
            f"- Start-up in a fresh process (`bench_startup.py`): `import sj_gym` {w['import_s']:.2f} s; `gym.make` + reset + first step "
            f"**{w['make_first_step_s']:.2f} s** with a warm numba cache (target < 2 s), {c['make_first_step_s']:.2f} s the first time "
            f"(compiling the kernel); the parallel kernel's first compile {c['vector_make_first_step_s']:.2f} s, then {w['vector_make_first_step_s']:.2f} s.",
        ]
    if suites:
        u, a = suites["unknown_jets_classical"], suites["all_suites_leaderboard"]
        seq = (
            f" against {a['sequential_s']:.0f} s one episode at a time ({a['speedup']:.1f}x, bit-identical metrics: {a['identical']})"
            if "sequential_s" in a
            else ""
        )
        lines += [
            "",
            f"- Suite evaluation (`bench_suites.py`, each suite one batch of the native vector env per controller, `evaluate.py --suite`'s default): "
            f"unknown-jets × the 4 classical controllers **{u['batched_s']:.1f} s** (target ≤ 10 s) against {u['sequential_s']:.1f} s one episode at a time "
            f"({u['speedup']:.1f}x; bit-identical metrics: {u['identical']}); every suite ({a['episodes']} episodes) × {a['controller_runs']} controllers, "
            f"the committed PPO policies included, **{a['batched_s']:.0f} s** (target ≤ 120 s){seq}.",
        ]
    if ppo_b:
        r = ppo_b["agent_steps_per_s"]
        lines += [
            "",
            f"- PPO end to end at n_envs = {ppo_b['n_envs']} (`bench_ppo.py`): native adapter {r['native']:.0f} agent steps/s vs DummyVecEnv {r['dummy']:.0f}, "
            f"**{ppo_b['ratio_native_vs_dummy']:.2f}x** (target ≥ 1.3x); each agent step is {ppo_b['action_repeat']} env steps.",
        ]
    if rep:
        ivp = sum(rep["solve_ivp_s"].values()) / len(rep["solve_ivp_s"])
        lines += [
            "",
            f"- Paper reproduction, 2 scenarios × 4 controllers × 100 s at dt = 0.01 (`bench_reproduction.py`): **{rep['wall_s']:.2f} s** wall (target ≤ 5 s); "
            f"one closed-loop run {rep['per_run_s']:.2f} s vs {ivp:.2f} s for `solve_ivp` (RK45, rtol 1e-8) on the same continuous closed loop ({rep['speedup_vs_solve_ivp']:.1f}x).",
        ]
    if render:
        lines += [
            "",
            f"- Rendering (`bench_render.py`): **{render['ms_per_frame']:.2f} ms** per rgb_array frame with a full 10 s window "
            f"(real time at dt = {render['dt']} needs ≤ {render['real_time_budget_ms']:g} ms; the first frame, which draws the static background, "
            f"{render['first_frame_ms']:.0f} ms); `render_fps` = {render['render_fps']}, one frame per simulated step.",
        ]
    clip = bench("obs_clipping")
    if clip:
        parts = []
        for cfg, by_noise in clip["clipped_fraction"].items():
            for noise, frac in by_noise.items():
                name, worst = max(frac.items(), key=lambda kv: kv[1])
                parts.append(f"`{cfg}` at sigma = {float(noise):g} deg/s: {name} {worst:.1%}")
        lines += [
            "",
            f"- Observation clipping (`bench_obs_clipping.py`, the adaptive inverse on {clip['episodes']} unknown-jets episodes): the most "
            "clipped scaled entry, as a fraction of steps at ScaleObservation's ±10, " + "; ".join(parts) + ".",
        ]
    if mem:
        lines += [
            "",
            f"- Memory over {mem['rss_mib'][-1][0]:,} steps of the randomized env (`bench_memory.py`): RSS {mem['rss_mib'][1][1]:.1f} → {mem['rss_mib'][-1][1]:.1f} MiB "
            f"({mem['growth_mib']:+.2f} MiB).",
        ]
    return "\n".join(lines)


BENCHMARK = RESULTS / "committed"  # the one leaderboard: every committed policy, every suite (benchmarks/run_all.sh)


def in_distribution(md: str) -> str:
    """The in-distribution block of a leaderboard.md (the out-of-distribution block is the ood section's)."""
    cut = md.find("**Out of distribution**")
    return (md if cut < 0 else md[:cut]).strip()


def leaderboard() -> str | None:
    """The benchmark section: the committed leaderboard's in-distribution block, verbatim, its figures, the targets
    and who wins where."""
    board = load(source(BENCHMARK / "leaderboard.json", "data/committed_leaderboard.json", "leaderboard"))
    board_md = source(BENCHMARK / "leaderboard.md", "data/committed_leaderboard.md", "leaderboard").read_text()
    figs = {
        n: figure(BENCHMARK / "figures" / f"{n}.png", f"figures/benchmark_{n}.png", "leaderboard")
        for n in ("performance_profile", "pareto", "fault_response", "learning_curves")
    }
    cells, base = board["cells"], board["baseline"]
    learned = [c for c in board["controllers"] if c["learned"]]
    ind = [s for s in board["suites"] if not s.startswith("ood-")]
    lines = [
        "## Benchmark: the frozen suites",
        "",
        f"`{board['command']}` — **{board['wall_s'] / 60:.1f} min** wall on this 2-core machine "
        f"({sum(len(c['runs']) for c in board['controllers'])} controller runs x {sum(cells[base][s]['n_episodes'] for s in board['suites'])} "
        "episodes, in and out of distribution). Every learned row is every committed seed of its contender "
        "(`policies/<contender>/<EnvName>_<n>`, a test checks each row's glob against the committed runs); "
        "`benchmarks/run_all.sh` holds the command.",
        "",
        in_distribution(board_md),
        "",
    ]
    multi = [s for s in ind if cells[base][s]["n_episodes"] > 1]
    single = [s for s in ind if s not in multi]
    name = lambda s: s.rsplit("-v", 1)[0]  # noqa: E731
    for c in learned:
        cl = cells[c["label"]]
        wins = [name(s) for s in multi if cl[s]["ise_charged_ratio"]["ci_high"] < 1]
        loses = [name(s) for s in multi if cl[s]["ise_charged_ratio"]["ci_low"] > 1]
        single_wins = [name(s) for s in single if cl[s]["ise_charged_ratio"]["iqm"] < 1]
        eff = [name(s) for s in ind if cl[s]["control_effort_ratio"]["iqm"] > 1]
        left = [
            f"{cl[s]['terminated']} of {cl[s]['n_episodes'] * cl[s]['n_runs']} on {name(s)}"
            for s in ind
            if cl[s]["terminated"]
        ]
        lines.append(
            f"- `{c['label']}` ({c['n_runs']} seed{'s' if c['n_runs'] > 1 else ''}): ISE below the adaptive inverse's with the whole 95 % CI on "
            f"{', '.join(wins) or 'no suite'}, above it on {', '.join(loses) or 'no suite'}; lower on the single episodes of {', '.join(single_wins) or 'none'}; "
            f"more control effort (IQM ratio > 1) on {', '.join(eff) or 'no suite'}; episodes that left the envelope: {', '.join(left) or 'none'}."
        )
    lines += targets_table(board, learned)
    lines += winners(board)
    lines += [
        "",
        "| performance profiles (ISE ratio, the in-distribution multi-episode suites pooled) | ISE against effort per suite |",
        "|---|---|",
        f"| ![profiles]({figs['performance_profile']}) | ![pareto]({figs['pareto']}) |",
        "",
        f"![fault response]({figs['fault_response']})",
        "",
        "Learning curves per contender (validation ISE on the model-selection episodes, seeds 3e8 + i, disjoint from "
        "every suite; median and range over the committed seeds):",
        "",
        f"![learning curves]({figs['learning_curves']})",
        *training_table(learned),
    ]
    return "\n".join(lines)


def training_table(learned: list[dict]) -> list[str]:
    """Each contender's training, from its committed folders: agent steps, wall time and rate (median over seeds;
    trained two at a time on this 2-core machine), and the validation ISE of the selected model (median, range)."""
    import numpy as np

    rows = []
    for c in learned:
        folders = [ROOT / r.partition(":")[2] for r in c["runs"]]
        summaries = [load(f / "train_summary.json") for f in folders]
        curves = [np.atleast_1d(np.genfromtxt(f / "learning_curve.csv", delimiter=",", names=True)) for f in folders]
        if any(s is None for s in summaries):
            continue
        best = [float(np.min(cv["ise"])) for cv in curves]
        wall = [s["train_wall_s"] / 60 for s in summaries]
        rows.append([
            f"`{c['label']}`", str(len(folders)), f"{summaries[0]['num_timesteps']:,}", f"{np.median(wall):.1f}",
            f"{np.median([s['agent_steps_per_s'] for s in summaries]):.0f}",
            f"{np.median(best):.3g} [{min(best):.3g}, {max(best):.3g}]",
        ])  # fmt: skip
    if not rows:
        return []
    return [
        "",
        "Training of each contender (its committed folders' `train_summary.json` and `learning_curve.csv`; two trainings "
        "side by side on this 2-core machine, so each had about one core):",
        "",
        md_table(["contender", "seeds", "agent steps", "wall min (median)", "agent steps/s (median)",
                  "validation ISE of the selected model, median [range]"], rows),  # fmt: skip
    ]


def winners(board: dict) -> list[str]:
    """Per in-distribution suite: the realizable controller (no oracle) with the lowest paired ISE ratio, and the one
    with the lowest ratio among those that are within the effort and smoothness targets (both <= 1) and never left
    the envelope; per out-of-distribution ladder the same at its most severe level."""
    cells, base = board["cells"], board["baseline"]
    labels = [c["label"] for c in board["controllers"] if "oracle" not in c["label"]]
    out = []
    suites = [s for s in board["suites"] if not s.startswith("ood-")] + [s for s in board["suites"] if s.startswith("ood-") and s.rsplit("-v", 1)[0].endswith("-3")]
    for s in suites:
        ratio = {lab: cells[lab][s]["ise_charged_ratio"]["iqm"] for lab in labels}
        best = min(ratio, key=ratio.get)
        frugal = [
            lab for lab in labels
            if cells[lab][s]["control_effort_ratio"]["iqm"] <= 1 and cells[lab][s]["smoothness_u_ratio"]["iqm"] <= 1
            and cells[lab][s]["terminated"] == 0
        ]  # fmt: skip
        fb = min(frugal, key=ratio.get) if frugal else None
        eff = cells[best][s]["control_effort_ratio"]["iqm"]
        smooth = cells[best][s]["smoothness_u_ratio"]["iqm"]
        out_n = cells[best][s]["terminated"]
        text = (f"{s.rsplit('-v', 1)[0]}: lowest ISE `{best}` ({ratio[best]:.3g}x the adaptive inverse's; effort {eff:.3g}x, "
                f"smoothness {smooth:.3g}x, {out_n} out of the envelope)")  # fmt: skip
        if fb is not None and fb != best:
            text += f"; within effort and smoothness <= 1 and never out `{fb}` ({ratio[fb]:.3g}x)"
        elif fb is None:
            text += "; no controller within effort and smoothness <= 1 that never left the envelope"
        out.append(text)
    return [
        "",
        "Who wins where (realizable controllers; paired IQM ratios to `" + base + "`; out of distribution at each "
        "ladder's most severe level):",
        "",
        *(f"- {t}." for t in out),
    ]


def targets_table(board: dict, learned: list[dict]) -> list[str]:
    """Issue 19's targets for each learned row, paired per episode against the adaptive inverse, the worst over every
    in-distribution suite (paper and paper-disturbed included; the CI over the multi-episode suites, a single
    episode has none), and over the out-of-distribution suites: ISE ratio <= 1 and no episode out of the envelope."""
    cells = board["cells"]
    ind = [s for s in board["suites"] if not s.startswith("ood-")]
    ood = [s for s in board["suites"] if s.startswith("ood-")]
    if not ind or not learned:
        return []

    def worst(label: str, key: str, suites: list[str], field: str = "iqm") -> float:
        vals = [cells[label][s][key][field] for s in suites]
        vals = [v for v in vals if v is not None]
        return max(vals) if vals else float("nan")

    rows = []
    for c in learned:
        lab = c["label"]
        cl = cells[lab]
        checks = [
            (worst(lab, "ise_charged_ratio", ind), 0.5), (worst(lab, "ise_charged_ratio", ind, "ci_high"), 1.0 - 1e-12),
            (worst(lab, "rms_norm_last_10s_charged_ratio", ind), 1.0), (worst(lab, "control_effort_ratio", ind), 1.0),
            (worst(lab, "smoothness_u_ratio", ind), 1.0),
        ]  # fmt: skip
        cols = [f"{v:.3g} {'✓' if v <= t else '✗'}" for v, t in checks]
        out = max(cl[s]["terminated"] for s in ind)
        cols.append(f"{out} {'✓' if out == 0 else '✗'}")
        if ood:
            w = worst(lab, "ise_charged_ratio", ood)
            o = sum(cl[s]["terminated"] for s in ood)
            cols += [f"{w:.3g} {'✓' if w <= 1 else '✗'}", f"{o} {'✓' if o == 0 else '✗'}"]
        rows.append([f"`{lab}` ({c['n_runs']} seed{'s' if c['n_runs'] > 1 else ''})", *cols])
    header = [
        "controller", "ISE ratio IQM (≤ 0.5)", "its CI high (< 1)", "RMS last 10 s (≤ 1)", "effort (≤ 1)",
        "smoothness (≤ 1)", "episodes out (0)",
    ]  # fmt: skip
    if ood:
        header += ["OOD: ISE ratio (≤ 1)", "OOD: episodes out (0)"]
    return [
        "",
        "Targets for a learned controller (issue 19), each the worst over the in-distribution suites (paper and "
        "paper-disturbed included) of the paired IQM ratio to the adaptive inverse; episodes out: the most on one "
        "suite, over all seeds; OOD: the worst ratio over the 18 out-of-distribution suites and their episodes out, summed:",
        "",
        md_table(header, rows),
    ]


SEED_SWEEP = RUNS / "sweep__SyntheticJet-v0__seeds0-4"
SEQUENTIAL = RUNS / "sequential"


def seeds() -> str | None:
    """The default configuration over 5 seeds on Ray Tune (train.py --seeds 0-4), against the same 5 runs one after another."""
    summary = data(SEED_SWEEP / "sweep_summary.json", "data/seeds_sweep_summary.json", "seeds")
    board = data(SEED_SWEEP / "benchmark" / "leaderboard.json", "data/seeds_leaderboard.json", "seeds")
    per_seed = summary["benchmark"]["per_seed_iqm_ise"]["ppo-SyntheticJet-v0"]
    suites = board["suites"]
    short = [x.rsplit("-v", 1)[0] for x in suites]
    cells = board["cells"]
    rows = [[f"seed {sd}"] + [f"{per_seed[sd][x]:.3g}" for x in suites] for sd in sorted(per_seed, key=int)]
    ppo = cells["ppo-SyntheticJet-v0"]
    rows.append(
        ["**IQM [95 % CI], 5 seeds**"]
        + [f"{ppo[x]['ise']['iqm']:.3g} [{ppo[x]['ise']['ci_low']:.3g}, {ppo[x]['ise']['ci_high']:.3g}]" for x in suites]
    )
    rows.append(["adaptive inverse (IQM)"] + [f"{cells['adaptive-inverse'][x]['ise']['iqm']:.3g}" for x in suites])
    rows.append(
        ["**ratio to the adaptive inverse, IQM [95 % CI]**"]
        + [
            f"{ppo[x]['ise_charged_ratio']['iqm']:.3g} [{ppo[x]['ise_charged_ratio']['ci_low']:.3g}, {ppo[x]['ise_charged_ratio']['ci_high']:.3g}]"
            for x in suites
        ]
    )
    return "\n".join([
        "## The default configuration over 5 seeds (Ray Tune)",
        "",
        f"`python train.py --seeds 0-4` (the defaults of `configs/ppo.yml`; one trial per seed on Ray Tune, embedded, "
        f"{summary['max_concurrent']} trials at a time on this {summary['cores']}-core machine), then every trial's best policy "
        "on the benchmark suites (one batch per suite, `--batch`). ISE (terminated episodes charged), IQM over each suite's episodes per "
        "seed, and over seeds x episodes with a stratified-bootstrap CI:",
        "",
        md_table(["", *short], rows),
        "",
        f"Wall time of the training: **{summary['wall_s'] / 60:.1f} min** for the 5-seed sweep.",
        "",
        "This sweep ran before the compiled step kernel and the portable numerics, which changed the last bits of every "
        "step; training is chaotic in them, so the same command now trains other policies of the same distribution: "
        "this table is a record of that code, not a reproduction of today's.",
    ])  # fmt: skip


THIRD_PARTY = RESULTS / "third-party"


def third_party() -> str | None:
    """Third-party controllers (examples/) scored on every suite against the shipped reference scores."""
    board = load(source(THIRD_PARTY / "leaderboard.json", "data/third_party_leaderboard.json", "third_party"))
    source(THIRD_PARTY / "leaderboard.md", "data/third_party_leaderboard.md", "third_party")
    cells = board["cells"]
    rows = [c for c in board["controllers"] if c["label"] != board["baseline"]]
    suites = board["suites"]

    def cell(c: dict, s: str) -> str:
        r = cells[c["label"]][s]["ise_charged_ratio"]
        ci = "" if r["ci_low"] is None else f" [{r['ci_low']:.3g}, {r['ci_high']:.3g}]"
        return f"{r['iqm']:.3g}{ci}"

    table = md_table(["controller", *(s.rsplit("-v", 1)[0] for s in suites)], [[c["label"], *(cell(c, s) for s in suites)] for c in rows])
    return "\n".join([
        "### Third-party controllers on every suite (measured)",
        "",
        f"`{board['command']}` — {board['wall_s']:.0f} s wall on this 2-core machine; the adaptive inverse's scores "
        f"{'shipped with the suites (not re-run)' if board.get('reference') == 'shipped' else 'run here'}.",
        "",
        "ISE ratio to the adaptive inverse, IQM [95 % CI] over the suite's episodes (untrained nets of the two torch "
        "examples: they show the plumbing, not a controller; `lqr-fixed` is the paper's LQR through the prior's initial "
        "jet estimates, without adaptation):",
        "",
        table,
        "",
        "Full leaderboard: `docs/data/third_party_leaderboard.md`.",
    ])  # fmt: skip


COMMITTED = RESULTS / "committed"
COUNTERPART = {"noise": "noisy-sensors", "lag": "lagged-actuators", "loss": "jet-damage", "failures": "array-failure",
               "jets": "unknown-jets", "disturbance": "unknown-jets"}  # fmt: skip


def degradation(board: dict, label: str) -> dict[str, str]:
    """Per ladder: 'cliff' where a level has >= 10 % of its episodes out of the envelope or an ISE ratio IQM >= 10x
    the level before (level 1: the in-distribution counterpart suite), else 'graceful'; with the numbers."""
    cells = board["cells"][label]
    sid = {s.rsplit("-v", 1)[0]: s for s in board["suites"]}
    out = {}
    for ladder, suite in COUNTERPART.items():
        levels = [sid.get(f"ood-{ladder}-{i}") for i in (1, 2, 3)]
        if None in levels or suite not in sid:
            continue
        prev = cells[sid[suite]]["ise_charged_ratio"]["iqm"]
        cliff = []
        for i, s in enumerate(levels, start=1):
            c = cells[s]
            ratio, out_frac = c["ise_charged_ratio"]["iqm"], c["terminated"] / (c["n_episodes"] * c["n_runs"])
            if out_frac >= 0.1 or ratio >= 10 * prev:
                cliff.append(f"level {i}: ratio {ratio:.3g} (from {prev:.3g}), {100 * out_frac:.0f} % out of the envelope")
            prev = ratio
        out[ladder] = "cliff (" + "; ".join(cliff) + ")" if cliff else "graceful"
    return out


def ood() -> str | None:
    """Every committed policy and the classical controllers on every suite, in and out of distribution."""
    board = load(source(COMMITTED / "leaderboard.json", "data/committed_leaderboard.json", "ood"))
    fig = figure(COMMITTED / "figures" / "severity.png", "figures/benchmark_severity.png", "ood")
    md = source(COMMITTED / "leaderboard.md", "data/committed_leaderboard.md", "ood").read_text()
    block = md[md.index("**Out of distribution**") :].strip()
    lines = [
        "### Out of distribution: committed policies only (measured)",
        "",
        "The same run as the leaderboard above (every committed seed of every learned row); the CIs are in "
        "`docs/data/committed_leaderboard.json`.",
        "",
        block,
        "",
        "Degradation per ladder (a *cliff*: a level with >= 10 % of its episodes out of the envelope, or an ISE ratio "
        ">= 10x the level before it, level 1 against its in-distribution counterpart suite):",
        "",
    ]
    for c in board["controllers"]:
        d = degradation(board, c["label"])
        graceful = [k for k, v in d.items() if v == "graceful"]
        cliffs = [f"{k}: {v}" for k, v in d.items() if v != "graceful"]
        lines.append(f"- `{c['label']}`: graceful on {', '.join(graceful) or 'no ladder'}" + (f"; {'; '.join(cliffs)}" if cliffs else "") + ".")
    lines += ["", f"![severity ladders]({fig})"]
    return "\n".join(lines)


def learners() -> str | None:
    """Training rates of the contenders against plain PPO (benchmarks/bench_learners.py)."""
    data = bench("learners", "learners")
    rows = [[k, f"{v:.0f}", f"{data['ratio_to_plain_ppo'][k]:.2f}"] for k, v in data["agent_steps_per_s"].items()]
    return "\n".join([
        "### Learners on the native batch (measured)",
        "",
        f"`python benchmarks/bench_learners.py` ({data['timesteps']} agent steps per row after a warm-up rollout, one "
        "process, `configs/residual-ppo.yml`'s PPO hyperparameters for every row, on `" + data["env_id"] + "`):",
        "",
        md_table(["learner (VecEnv)", "agent steps/s", "x plain PPO"], rows),
    ])  # fmt: skip


def statistics_speed() -> str | None:
    """The leaderboard's statistics against the simulation, and evaluate.py --suite as a process (bench_statistics.py)."""
    d = bench("statistics", "statistics_speed")
    sim = d["simulation_s"]
    rows = [
        ["simulation: unknown-jets x 4 classical controllers, one batch each", f"{sim:.2f}", "1"],
        ["the leaderboard's statistics of those records (vectorized, rliable's semantics)", f"{d['statistics_s']:.3f}", f"{d['statistics_s'] / sim:.3f}"],
        ["`evaluate.py --suite unknown-jets` (whole process, batched)", f"{d['process_batched_s']:.1f}", f"{d['process_batched_s'] / sim:.2f}"],
        ["the same with `--batch false` (one episode at a time)", f"{d['process_sequential_s']:.1f}", f"{d['process_sequential_s'] / sim:.1f}"],
    ]  # fmt: skip
    return "\n".join([
        "### Statistics and suite evaluation (measured)",
        "",
        "`python benchmarks/bench_statistics.py` (one process for the first two rows, warm; subprocesses for the others):",
        "",
        md_table(["what", "s", "x simulation"], rows),
        "",
        f"Statistics / simulation {d['statistics_s'] / sim:.2f} (issue target <= 0.10); the whole process "
        f"{d['process_batched_s']:.1f} s (target <= 6 s), {d['process_sequential_s'] / d['process_batched_s']:.1f}x the "
        "one-episode-at-a-time process (target >= 10x).",
    ])  # fmt: skip


SECTIONS = {
    "statistics_speed": statistics_speed,
    "learners": learners,
    "ood": ood,
    "third_party": third_party,
    "reproduction": reproduction,
    "ppo": ppo,
    "sweep": sweep,
    "benchmarks": benchmarks,
    "leaderboard": leaderboard,
    "seeds": seeds,
}


def excerpt() -> str | None:
    """The README's leaderboard excerpt: the ISE-ratio table of the committed benchmark leaderboard (docs/data)."""
    text = source(BENCHMARK / "leaderboard.md", "data/committed_leaderboard.md", "excerpt").read_text()
    table = text[text.index("**ISE ratio**") :].split("\n\n")[1]
    board = load(source(BENCHMARK / "leaderboard.json", "data/committed_leaderboard.json", "excerpt"))
    return "\n".join([
        "Paired ISE ratio to the paper's adaptive inverse, IQM [95 % CI] over each in-distribution suite's episodes "
        "(< 1: better), every row from committed files only (every committed seed of each learned contender; "
        f"`docs/data/committed_leaderboard.md`, {board.get('wall_s', 0) / 60:.1f} min): `{board.get('command', '')}`",
        "",
        table.strip(),
    ])  # fmt: skip


SECTIONS["excerpt"] = excerpt


def third_party_excerpt() -> str | None:
    """The README's third-party line: the examples/ controllers scored on every in-distribution suite (the committed
    copy of the third-party leaderboard in docs/data), ISE ratio IQM per suite."""
    board = load(source(THIRD_PARTY / "leaderboard.json", "data/third_party_leaderboard.json", "third_party_excerpt"))
    rows = [[f"`{c['label']}`", *(f"{board['cells'][c['label']][s]['ise_charged_ratio']['iqm']:.3g}" for s in board["suites"])]
            for c in board["controllers"]]  # fmt: skip
    return "\n".join([
        "Third-party controllers (the CleanRL-style actor, the TorchRL policy and the LQR factory of `examples/`, "
        f"the two nets untrained: the point is the path, not the score) on every in-distribution suite, paired ISE ratio IQM, "
        f"{board['wall_s']:.0f} s: `{board['command']}`",
        "",
        md_table(["controller", *(s.rsplit("-v", 1)[0] for s in board["suites"])], rows),
    ])  # fmt: skip


SECTIONS["third_party_excerpt"] = third_party_excerpt


def targets() -> list[Path]:
    """README.md and the docs pages: every file that may hold a generated section."""
    return [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]


def _pattern(name: str) -> re.Pattern[str]:
    return re.compile(rf"(<!-- BEGIN generated:{name} -->\n).*?(<!-- END generated:{name} -->)", re.S)


def render(path: Path, names: tuple[str, ...] = CHECKED) -> dict[str, tuple[str, str]]:
    """For each section of ``names`` in ``path``: (its committed text, the text rebuilt from committed files alone)."""
    global STRICT
    text, out = path.read_text(), {}
    STRICT = True
    try:
        for name in names:
            m = _pattern(name).search(text)
            if m is None:
                continue
            body = SECTIONS[name]()
            if path.parent == DOCS:
                body = body.replace("](docs/", "](")
            out[name] = (text[m.end(1) : m.start(2)], body + "\n" if body else "")
    finally:
        STRICT = False
    return out


def main(only: list[str] | None = None) -> None:
    """Regenerate the generated sections wherever their markers are (README.md, docs/*.md); ``only``: just these.
    A section whose sources are absent is left as it is. In docs pages, figure paths are made relative to docs/."""
    from agents.files import atomic_write_text

    for path in targets():
        text = path.read_text()
        new = text
        for name, fn in SECTIONS.items():
            if (only and name not in only) or f"<!-- BEGIN generated:{name} -->" not in new:
                continue
            body = fn()
            if body is None:
                continue
            if path.parent == DOCS:
                body = body.replace("](docs/", "](")
            pattern = re.compile(rf"(<!-- BEGIN generated:{name} -->\n).*?(<!-- END generated:{name} -->)", re.S)
            new = pattern.sub(lambda m, body=body: m.group(1) + (body + "\n" if body else "") + m.group(2), new)
        if new != text:
            atomic_write_text(path, new)
            print(f"{path.relative_to(ROOT)} updated")


if __name__ == "__main__":
    import sys

    sys.path.insert(0, str(ROOT))
    main(sys.argv[1:] or None)
