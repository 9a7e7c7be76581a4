"""The generated sections of measured runs: the paper reproduction, the default PPO run, the robustness sweeps and
the performance benchmarks (each from its committed copy, :mod:`agents.benchmark.reports.sources`)."""

from __future__ import annotations

import json
import statistics
from pathlib import Path
from typing import Any

import numpy as np

from agents.benchmark.reports.sources import MissingSource, Sources, load, md_table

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


def reproduction(src: Sources) -> str:
    dirs = {
        "SyntheticJet-v0, dt 0.01": src.results / "paper",
        "SyntheticJet-v0, dt 0.001": src.results / "paper_dt0.001",
        "SyntheticJetDisturbed-v0, dt 0.01": src.results / "paper_disturbed",
        "SyntheticJetDisturbed-v0, dt 0.001": src.results / "paper_disturbed_dt0.001",
    }
    cols, rows = src.ise_table(dirs, "reproduction")
    lines = [
        "## Reproduction of Sec. VII",
        "",
        "ISE (sum of ‖e‖² dt over 100 s, one episode each; `evaluate.py`, see `benchmarks/run_all.sh`):",
        "",
    ]
    lines.append(
        md_table(["controller", *cols], [[c, *(f"{r[k]:.4g}" if k in r else "–" for k in cols)] for c, r in rows.items()])
    )
    m = src.data(src.results / "paper" / "metrics.json", "data/paper_metrics.json", "reproduction")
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
        png = src.results / ("paper" if env == "SyntheticJet-v0" else "paper_disturbed") / "figures" / f"{stem}.png"
        lines.append(f"| ![{stem}]({src.figure(png, f'figures/{stem}.png', 'reproduction')}) | {text} |")
    lines += data_rows(src, ["paper_metrics.json", *(f"{d.name}_summary.json" for d in dirs.values())])
    return "\n".join(lines)


def ppo(src: Sources) -> str:
    """The default training run (``python train.py``) against the classical controllers, from its committed copies."""
    summary = src.data(src.ppo_run / "train_summary.json", "data/ppo_train_summary.json", "ppo")
    cfg = src.data(src.ppo_run / "config.json", "data/ppo_config.json", "ppo")
    dirs = {
        "SyntheticJet-v0": src.ppo_run / "eval",
        "SyntheticJetDisturbed-v0": src.results / "ppo_disturbed",
        "SyntheticJetRandomized-v0 (mean over episodes)": src.results / "ppo_randomized",
    }
    cols, rows = src.ise_table(dirs, "ppo")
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
    curve = src.source(src.ppo_run / "learning_curve.csv", "data/ppo_learning_curve.csv", "ppo")
    pts = [line.split(",") for line in curve.read_text().splitlines()[1:]]
    sample = pts[:: max(1, len(pts) // 8)] + ([pts[-1]] if pts and pts[-1] not in pts[:: max(1, len(pts) // 8)] else [])

    def draw(png: Path) -> None:  # the figure from the curve's points (drawn by Sources.write, when refreshing)
        from agents.benchmark.figures import bar_plot

        bar_plot({"ppo (default run)": {t: float(i) for t, i, _ in pts}}, png, "agent steps",
                 "PPO: validation ISE against agent steps (deterministic policy)")  # fmt: skip

    lines += [
        "",
        "Learning curve (mean validation ISE of the deterministic policy against agent steps, `learning_curve.csv`):",
        "",
        md_table(["agent steps", "ISE", "wall s"], [[f"{int(t):,}", f"{float(i):.4g}", w] for t, i, w in sample]),
        "",
        f"![learning curve]({src.draw('figures/ppo_learning_curve.png', draw, 'ppo')})",
        "",
        "Tracking errors of the three controllers on the paper scenario:",
        "",
        f"![ppo tracking errors]({src.figure(src.ppo_run / 'eval' / 'figures' / 'tracking_errors_SyntheticJet-v0.png', 'figures/ppo_tracking_errors_SyntheticJet-v0.png', 'ppo')})",
        *data_rows(src, ["ppo_train_summary.json", "ppo_config.json", "ppo_learning_curve.csv"]),
    ]
    return "\n".join(lines)


def sweep(src: Sources) -> str:
    dist = src.data(src.results / "sweep" / "sweep_disturbance.json", "data/sweep_disturbance.json", "sweep")
    mis = src.data(src.results / "sweep" / "sweep_mismatch.json", "data/sweep_mismatch.json", "sweep")
    per = {}
    for r in mis or []:
        per[r["controller"]] = per.get(r["controller"], 0) + 1
    ctrls = list(dist) if dist is not None else list(per)
    lines = [
        "## Robustness sweeps",
        "",
        f"`python evaluate.py --sweep all --controllers {','.join(ctrls)} --episodes {max(per.values(), default=0)} --out results/sweep`",
        "",
    ]
    if dist is not None:
        scales = list(next(iter(dist.values())))
        lines += [
            "ISE on SyntheticJetDisturbed-v0 with k3* scaled (multiples of Table 3):",
            "",
            md_table(["controller", *scales], [[c, *(f"{r[s]:.4g}" for s in scales)] for c, r in dist.items()]),
            "",
            "Across the scales each controller's ISE moves by at most "
            f"{100 * max((max(r.values()) - min(r.values())) / min(r.values()) for r in dist.values()):.2g} % of its lowest "
            "value. Table 3 gives equal amplitudes and frequencies to each symmetric pair of arrays, whose B columns are "
            "opposite in roll and yaw, so the disturbance acts on the pitch axis only; the randomized env draws each "
            "array's amplitude independently.",
            "",
        ]
        lines.append(
            f"![disturbance sweep]({src.figure(src.results / 'sweep' / 'sweep_disturbance.png', 'figures/sweep_disturbance.png', 'sweep')})"
        )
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
        lines += [
            "",
            f"![mismatch sweep]({src.figure(src.results / 'sweep' / 'sweep_mismatch.png', 'figures/sweep_mismatch.png', 'sweep')})",
        ]
    lines += data_rows(src, ["sweep_disturbance.json", "sweep_mismatch.json"])
    return "\n".join(lines)


def target(value: float, op: str, bound: float, unit: str = "") -> str:
    """``target <= 0.6: met`` / ``missed``: a generated sentence states a missed target as missed."""
    ok = {"<=": value <= bound, "<": value < bound, ">=": value >= bound}[op]
    sign = {"<=": "≤", "<": "<", ">=": "≥"}[op]
    return f"target {sign} {bound:g}{unit}: {'met' if ok else '**missed**'}"


def made(src: Sources, name: str) -> tuple[list[str], str | None]:
    """Where committed data file ``docs/data/<name>`` was made, as a table row (file, machine, date, commit: recorded,
    or that it records none and the commit that committed it), and the commit it dates from."""
    from agents import provenance

    path = src.docs / "data" / name
    content = src.pending_path(f"data/{name}", path)  # (refreshing: the fresh file about to be copied there)
    rec = src.data(content, f"data/{name}", "provenance") if name.endswith(".json") and content.is_file() else None
    prov = rec.get("provenance") if isinstance(rec, dict) else None
    m = (prov or {}).get("machine") or (rec.get("machine") if isinstance(rec, dict) else None)
    recorded = (prov or {}).get("commit") or (rec.get("commit") if isinstance(rec, dict) else None)
    rev = recorded or provenance.last_commit(path)
    row = [
        f"`docs/data/{name}`", f"{m['cpu']}, {m['cores']} cores" if m else "not recorded",
        (prov or {}).get("date") or (m or {}).get("date") or "not recorded",
        f"recorded {recorded.split('+')[0][:10]}" if recorded else f"not recorded; committed in {rev or 'unknown'}",
    ]  # fmt: skip
    return row, rev


def provenance_rows(src: Sources, names: list[str]) -> list[str]:
    """Per benchmark result: where it was made (:func:`made`), and ``stale`` when a path its benchmark measures (its
    ``MEASURES``) changed since that commit."""
    from agents import provenance

    rows = []
    for name in names:
        if not src.bench(name):
            continue
        row, rev = made(src, f"bench_{name}.json")
        changed = provenance.changed_since(rev, benchmark_measures(src, name))
        state = (
            "unknown (commit not in this clone)"
            if changed is None
            else ("**stale**: " + ", ".join(f"`{c}`" for c in changed) + " changed since" if changed else "current")
        )
        rows.append([f"`bench_{name}.json`", *row[1:], state])
    return ["", md_table(["file", "machine", "date", "commit", "the code it measures"], rows)] if rows else []


def data_rows(src: Sources, names: list[str]) -> list[str]:
    """Per committed data file a section reads: where it was made (:func:`made`)."""
    rows = [made(src, name)[0] for name in names]
    return ["", "Where these numbers were made:", "", md_table(["file", "machine", "date", "commit"], rows)]


def benchmark_measures(src: Sources, name: str) -> list[str]:
    """The paths benchmark ``name`` measures: its script's ``MEASURES`` (read from the source, not imported)."""
    import ast

    scripts = src.root / "benchmarks"
    script = scripts / f"bench_{name}.py"
    if not script.is_file():
        script = scripts / f"probe_{name}.py"
    for node in ast.parse(script.read_text()).body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "MEASURES" for t in node.targets):
            return list(ast.literal_eval(node.value))
    raise MissingSource(f"benchmarks/{script.name}: expected a MEASURES list of the paths it measures")


def benchmarks(src: Sources) -> str | None:
    lines = [
        "## Performance",
        "",
        "Measured by the scripts in `benchmarks/` (each prints its table and writes `benchmarks/results/*.json`; the figures below come from those files, copied into `docs/data/`).",
    ]
    step, vec, ppo_b, rep, mem, acc, render, startup, suites = (
        src.bench(n) for n in ("step", "vector", "ppo", "reproduction", "memory", "accuracy", "render", "startup", "suites")
    )
    if not any((step, vec, ppo_b, rep, mem, acc, render, startup, suites)):
        return None
    lines += ["", "Where and when each figure below was measured, and whether the code it measures has changed since:"]
    lines += provenance_rows(
        src, ["accuracy", "step", "vector", "startup", "suites", "ppo", "reproduction", "render", "obs_clipping", "memory"]
    )
    if acc:
        _acc_lines(lines, acc)
    lines += [
        "",
        "Every env steps through one compiled kernel (`sj_gym/kernel.py`, numba, `cache=True`), laid out as structure of "
        "arrays (a quantity of every row contiguous; each operation a loop over the rows).",
    ]
    if step:
        _step_lines(lines, step)
    if vec:
        _vec_lines(lines, vec)
    if startup:
        _startup_lines(lines, startup)
    if suites:
        _suites_lines(lines, suites)
    if ppo_b:
        _ppo_b_lines(lines, ppo_b)
    if rep:
        _rep_lines(lines, rep)
    if render:
        _render_lines(lines, render)
    clip = src.bench("obs_clipping")
    if clip:
        _clip_lines(lines, clip)
    if mem:
        _mem_lines(lines, mem)
    return "\n".join(lines)


def _acc_lines(lines: list[str], acc: Any) -> None:
    errs = ", ".join(f"{e:.1e} at dt = {dt}" for dt, e in acc["worst_relative_error"].items())
    lines += [
        "",
        f"- Integration accuracy against `solve_ivp` (DOP853, rtol 1e-12), {acc['steps']} random ZOH steps (`bench_accuracy.py`): worst relative state error {errs} ({target(max(acc['worst_relative_error'].values()), '<=', 1e-9)})"
        + (
            "; with the realism options at dt = 0.01: "
            + ", ".join(f"{k} {v:.1e}" for k, v in acc["realism_worst_relative_error"].items())
            if "realism_worst_relative_error" in acc
            else ""
        )
        + ".",
    ]


def _step_lines(lines: list[str], step: Any) -> None:
    u = step["us_per_step"]
    lines += [
        "",
        f"- Single env step through `gymnasium.make` (`bench_step.py`): {u['sj_gym/SyntheticJet-v0']:.2f} µs vs Pendulum-v1 {u['Pendulum-v1']:.2f} µs, "
        f"ratio **{step['ratio_vs_pendulum']:.2f}** ({target(step['ratio_vs_pendulum'], '<=', 0.6)}).",
    ]
    if "realism_ratio_vs_off" in step:
        lines[-1] += (
            " Realism options on, time per step as a ratio to off ("
            + target(max(step["realism_ratio_vs_off"].values()), "<=", 1.15)
            + "): "
            + ", ".join(f"{k} {v:.2f}" for k, v in step["realism_ratio_vs_off"].items())
            + "."
        )


def _vec_lines(lines: list[str], vec: Any) -> None:
    rows = [
        [n, f"{r['sj_gym']:.3g}", f"{r['CartPoleVectorEnv']:.3g}", f"{r['ratio']:.2f}",
         target(r["ratio"], ">=", 1.5) if n in ("1024", "16384") else "–"]
        for n, r in vec["env_steps_per_s"].items()
    ]  # fmt: skip
    par = f"; the rows are spread over the cores from N = {vec['parallel_min_rows']}" if "parallel_min_rows" in vec else ""
    lines += [
        "",
        f"- Batched env-steps/s against Gymnasium's CartPoleVectorEnv (`bench_vector.py`; target ≥ 1.5 at N = 1024 and 16384{par}):",
        "",
        md_table(["N", "sj_gym", "CartPoleVectorEnv", "ratio", "target"], rows),
    ]
    if "realism_ratio_vs_off" in vec:
        lines += [
            "",
            f"  Realism options at N = {vec['realism_n']}, time per step as a ratio to off "
            f"({target(max(vec['realism_ratio_vs_off'].values()), '<=', 1.15)}): "
            + ", ".join(f"{k} {v:.2f}" for k, v in vec["realism_ratio_vs_off"].items())
            + ".",
        ]


def _startup_lines(lines: list[str], startup: Any) -> None:
    c, w = startup["cold"], startup["warm_median"]
    lines += [
        "",
        f"- Start-up in a fresh process (`bench_startup.py`): `import sj_gym` {w['import_s']:.2f} s; `gym.make` + reset + first step "
        f"**{w['make_first_step_s']:.2f} s** with a warm numba cache ({target(w['make_first_step_s'], '<', 2, ' s')}), {c['make_first_step_s']:.2f} s the first time "
        f"(compiling the kernel); the parallel kernel's first compile {c['vector_make_first_step_s']:.2f} s, then {w['vector_make_first_step_s']:.2f} s.",
    ]


def _suites_lines(lines: list[str], suites: Any) -> None:
    u, a = suites["unknown_jets_classical"], suites["all_suites_leaderboard"]
    seq = (
        f" against {a['sequential_s']:.0f} s one episode at a time ({a['speedup']:.1f}x, bit-identical metrics: {a['identical']})"
        if "sequential_s" in a
        else ""
    )
    lines += [
        "",
        f"- Suite evaluation (`bench_suites.py`, each suite one batch of the native vector env per controller, `evaluate.py --suite`'s default): "
        f"unknown-jets × the 4 classical controllers **{u['batched_s']:.1f} s** ({target(u['batched_s'], '<=', 10, ' s')}) against {u['sequential_s']:.1f} s one episode at a time "
        f"({u['speedup']:.1f}x; bit-identical metrics: {u['identical']}); every suite ({a['episodes']} episodes) × {a['controller_runs']} controllers, "
        f"the committed PPO policies included, **{a['batched_s']:.0f} s** ({target(a['batched_s'], '<=', 120, ' s')}){seq}.",
    ]


def _ppo_b_lines(lines: list[str], ppo_b: Any) -> None:
    r = ppo_b["agent_steps_per_s"]
    lines += [
        "",
        f"- PPO end to end at n_envs = {ppo_b['n_envs']} (`bench_ppo.py`): native adapter {r['native']:.0f} agent steps/s vs DummyVecEnv {r['dummy']:.0f}, "
        f"**{ppo_b['ratio_native_vs_dummy']:.2f}x** ({target(ppo_b['ratio_native_vs_dummy'], '>=', 1.3, 'x')}); each agent step is {ppo_b['action_repeat']} env steps.",
    ]


def _rep_lines(lines: list[str], rep: Any) -> None:
    ivp = sum(rep["solve_ivp_s"].values()) / len(rep["solve_ivp_s"])
    lines += [
        "",
        f"- Paper reproduction, 2 scenarios × 4 controllers × 100 s at dt = 0.01 (`bench_reproduction.py`): **{rep['wall_s']:.2f} s** wall ({target(rep['wall_s'], '<=', 5, ' s')}); "
        f"one closed-loop run {rep['per_run_s']:.2f} s vs {ivp:.2f} s for `solve_ivp` (RK45, rtol 1e-8) on the same continuous closed loop ({rep['speedup_vs_solve_ivp']:.1f}x).",
    ]


def _render_lines(lines: list[str], render: Any) -> None:
    lines += [
        "",
        f"- Rendering (`bench_render.py`): **{render['ms_per_frame']:.2f} ms** per rgb_array frame with a full 10 s window "
        f"(real time at dt = {render['dt']} needs ≤ {render['real_time_budget_ms']:g} ms; the first frame, which draws the static background, "
        f"{render['first_frame_ms']:.0f} ms); `render_fps` = {render['render_fps']}, one frame per simulated step.",
    ]


def _clip_lines(lines: list[str], clip: Any) -> None:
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


def _mem_lines(lines: list[str], mem: Any) -> None:
    lines += [
        "",
        f"- Memory over {mem['rss_mib'][-1][0]:,} steps of the randomized env (`bench_memory.py`): RSS {mem['rss_mib'][1][1]:.1f} → {mem['rss_mib'][-1][1]:.1f} MiB "
        f"({mem['growth_mib']:+.2f} MiB).",
    ]


def learners(src: Sources) -> str | None:
    """Training rates of the contenders against plain PPO (benchmarks/bench_learners.py)."""
    data = src.bench("learners", "learners")
    rows = [
        [k, f"{v:.0f}", f"{data['env_steps_per_s'][k]:.0f}", f"{data['ratio_to_plain_ppo'][k]:.2f}"]
        for k, v in data["agent_steps_per_s"].items()
    ]
    return "\n".join([
        "### Learners on the native batch (measured)",
        "",
        f"`python benchmarks/bench_learners.py` ({data['timesteps']} agent steps per row after a warm-up rollout, the "
        f"best of {data['rounds']} rounds with the rows interleaved, one process, `configs/residual-ppo.yml`'s PPO "
        "hyperparameters for every row but the 0.11 and 0.12 recipes', on `" + data["env_id"] + "`; the ratio is of env steps/s, "
        "agent steps/s times the row's hold, so that rows of different holds compare):",
        "",
        md_table(["learner (VecEnv)", "agent steps/s", "env steps/s", "x plain PPO"], rows),
        *provenance_rows(src, ["learners"]),
    ])  # fmt: skip


def statistics_speed(src: Sources) -> str | None:
    """The leaderboard's statistics against the simulation, and evaluate.py --suite as a process (bench_statistics.py)."""
    d = src.bench("statistics", "statistics_speed")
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
        f"Statistics / simulation {d['statistics_s'] / sim:.2f} ({target(d['statistics_s'] / sim, '<=', 0.1)}); the whole process "
        f"{d['process_batched_s']:.1f} s ({target(d['process_batched_s'], '<=', 6, ' s')}), "
        f"{d['process_sequential_s'] / d['process_batched_s']:.1f}x the one-episode-at-a-time process "
        f"({target(d['process_sequential_s'] / d['process_batched_s'], '>=', 10, 'x')}).",
        *provenance_rows(src, ["statistics"]),
    ])  # fmt: skip


def time_to_quality(src: Sources) -> str | None:
    """Each contender's wall time to its quality beside the limit probe (benchmarks/bench_time_to_quality.py)."""
    d = src.bench("time_to_quality", "time_to_quality")

    def rate(v: float | None) -> str:
        return "—" if v is None else f"{v:,.0f}"  # None: the probe does not apply (see the script)

    rows = []
    for label, c in d["contenders"].items():
        s, lim = c["summary"], c["limit"]
        walls = s["wall_to_quality_s"]
        steps = [x["steps_to_quality"] for x in c["seeds"] if x["steps_to_quality"] is not None]
        rows.append([
            f"`{label}`", f"{c['quality_ise']:.3g}", f"{s['seeds_at_quality']} / {s['n_seeds']}",
            "never" if walls is None else f"{walls[1]:.0f} [{walls[0]:.0f}, {walls[2]:.0f}]",
            f"{s['train_wall_s'][0]:.0f}–{s['train_wall_s'][1]:.0f}", rate(s["agent_steps_per_s_median"]),
            rate(lim["collect_steps_per_s"]),
            f"{rate(lim['update_steps_per_s'])} ({rate(lim['update_steps_per_s_1_thread'])})",
            rate(lim["network_steps_per_s"]),
            "—" if not steps else f"{statistics.median(steps):,.0f}",
        ])  # fmt: skip
    paper = d["contenders"].get("ppo-paper")
    ai_val = {c.get("adaptive_inverse_validation_ise") for c in d["contenders"].values()} - {None}
    floor = (
        f", or the adaptive inverse's mean ISE on the same validation episodes, {min(ai_val):.3g}, where that is lower"
        ": a learned row must beat the paper's controller"
        if ai_val
        else ""
    )
    lines = [
        "### Time to quality and the learners' limit (measured)",
        "",
        "`python benchmarks/bench_time_to_quality.py`: each committed seed's wall seconds until its validation ISE first "
        f"reaches the contender's quality (the median validation ISE of its own committed selected models, "
        f"{d['quality']}{floor}), from its committed learning curve and training summary (timed where and as each seed was "
        "trained, one at a time or two at once: `docs/contenders.md`); beside it the limit probe, run here "
        "in one process with one torch thread per core: agent steps/s of rollout collection alone, of the learner's "
        "own update alone (in brackets: with one thread, `--torch-threads 1`), and of a bare "
        "forward, backward and Adam step of the same network at the same batch size (the most any SB3 learner with "
        "this network and these batches could reach on this CPU; — where it does not apply). Agent steps to "
        "quality: the median over the seeds that reached it (a count of samples, the same on any machine; over a "
        "limit's rate, the seconds that part alone would take here).",
        "",
        md_table(
            [
                "contender",
                "quality (validation ISE)",
                "seeds at quality",
                "s to quality, median [range]",
                "training s",
                "agent steps/s",
                "limit: collect",
                "limit: update (1 thread)",
                "limit: network",
                "agent steps to quality, median",
            ],
            rows,
        ),  # fmt: skip
    ]
    timed = {}
    for label, c in d["contenders"].items():
        lm = c.get("limit_measured") or {"machine": d["machine"], "commit": d.get("commit")}
        key = f"{lm['machine']['cpu']}, {lm['machine']['date']}, commit {(lm.get('commit') or 'not recorded').split('+')[0][:10]}"
        timed.setdefault(key, []).append(f"`{label}`")
    lines += ["", "The limit probe was timed on " + "; ".join(f"{k} ({', '.join(v)})" for k, v in timed.items()) + ".",
              *provenance_rows(src, ["time_to_quality"])]  # fmt: skip
    if paper is not None and "minibatch_ms" in paper:
        cost = ", ".join(f"{ms:.1f} ms at {int(b):,} rows" for b, ms in paper["minibatch_ms"].items())
        lines += ["", f"`ppo-paper`'s PPO update per minibatch (SB3's `train()`, same network, one thread per core): {cost}."]
    if paper is not None:
        lines += ["", *_default_per_seed(src, paper, d["paper_ise_max"])]
    return "\n".join(lines)


def _default_per_seed(src: Sources, paper: dict[str, Any], paper_ise_max: float) -> list[str]:
    """The default (``ppo-paper``) seed by seed: time and steps to its quality, the selected model, the paper ISE; and
    the whole ``python train.py`` processes of the retrained run (``--train``)."""
    records = src.data(src.results / "paper" / "metrics.json", "data/paper_metrics.json", "time_to_quality")
    (ai,) = [r["ise"] for r in records if r["controller"] == "adaptive-inverse"]
    again = src.bench("time_to_quality_retrained", "time_to_quality")["contenders"].get("ppo-paper", {})
    retrained = {x["seed"]: x for x in again.get("seeds", [])}

    def num(v: float | None, fmt: str) -> str:
        return "never" if v is None else format(v, fmt)

    rows = [
        [
            str(x["seed"]), num(x["wall_to_quality_s"], ".0f"), num(x["steps_to_quality"], ","),
            f"{x['selected_validation_ise']:.3g}", f"{x['paper_ise']:.3g}", f"{x['train_wall_s']:.0f}",
            num(retrained.get(x["seed"], {}).get("process_wall_s"), ".0f"), f"{x['agent_steps_per_s']:,.0f}",
        ]
        for x in paper["seeds"]
    ]  # fmt: skip
    ises = [x["paper_ise"] for x in paper["seeds"]]
    return [
        f"`ppo-paper`, the default (`python train.py --seed S`), seed by seed: the seconds and agent steps until the "
        f"validation ISE first reached {paper['quality_ise']:.3g}, the selected model's validation ISE, its paper-scenario "
        f"ISE (the bar: {paper_ise_max:g}; the adaptive inverse's: {ai:.3g}), the training's seconds, the whole process's "
        "(imports, training, saving; `--train`), and the training rate:",
        "",
        md_table(
            [
                "seed",
                "s to quality",
                "agent steps to quality",
                "selected validation ISE",
                "paper ISE",
                "training s",
                "process s",
                "agent steps/s",
            ],
            rows,
        ),  # fmt: skip
        "",
        f"Paper-scenario ISE {min(ises):.3g}–{max(ises):.3g} over the {len(ises)} seeds (median {float(np.median(ises)):.3g}); "
        f"{sum(v < ai for v in ises)} of {len(ises)} below the adaptive inverse's.",
    ]


def gain_search(src: Sources) -> str | None:
    """The tuned gains' search (the committed one, on agents.benchmark.gain_search.CONDITIONS) beside the same search
    under every in-distribution condition, the fault suites' included (its committed record)."""
    from agents.benchmark.gain_search import CONDITIONS
    from agents.controllers.tuned import TUNED_GAINS

    tuned = load(TUNED_GAINS)
    full = src.data(src.bench_results / "gain_search_all_conditions.json", "data/gain_search_all_conditions.json", "gain_search")
    conditions = full["search"]["conditions"]
    others = [t for t in full["trials"] if t["trial"] != 0]  # trial 0: the paper's gains (enqueued), all ratios 1
    best = min(full["trials"], key=lambda t: t["objective"])
    lower = [t for t in others if all(t["ratios"][c]["ise"] < 1 for c in conditions)]
    rows = [
        [f"`{c}`", str(sum(t["ratios"][c]["ise"] < 1 for t in others)), str(sum(t["ratios"][c]["effort"] > 1 for t in others)),
         str(sum(t["ratios"][c]["smoothness"] > 1 for t in others)), str(sum(t["ratios"][c]["terminated"] > 0 for t in others))]
        for c in conditions
    ]  # fmt: skip
    cmd = f"python -m agents.benchmark.gain_search --trials {full['search']['trials']} --conditions {','.join(conditions)}"
    paper = best["trial"] == 0
    return "\n".join([
        "### The gain search, with and without the fault conditions (measured)",
        "",
        f"The committed gains (`tuned_gains.json`) were searched on {', '.join(f'`{c}`' for c in tuned['search']['conditions'])}"
        f"{' (the default conditions)' if tuple(tuned['search']['conditions']) == CONDITIONS else ''}, "
        f"{tuned['search']['episodes_per_condition']} validation episodes each; "
        f"their best trial's geometric-mean ratios to the paper's gains: "
        + "; ".join(f"{c} ISE {r['ise']:.3g}, effort {r['effort']:.3g}, smoothness {r['smoothness']:.3g}"
                    for c, r in tuned["validation_ratios"].items()) + ".",
        "",
        f"The same search under all {len(conditions)} in-distribution conditions (`{cmd}`, "
        f"{full['search']['episodes_per_condition']} validation episodes each, faults from a validation stream, "
        f"{full['search']['wall_s']:.0f} s): its best trial is "
        + ("the paper's own gains (trial 0, objective 1): no other of its trials beats them on ISE everywhere without "
           "paying in effort, smoothness or the envelope somewhere" if paper
           else f"trial {best['trial']} (objective {best['objective']:.3g})")
        + f". Of its {len(others)} other trials, {len(lower)} have a lower ISE than the paper's gains under every "
        "condition; per condition, how many have a lower ISE, more effort, more jet motion, an episode out:",
        "",
        md_table(["condition", "ISE < 1", "effort > 1", "smoothness > 1", "episodes out"], rows),
        *_always_more(others, conditions),
        *data_rows(src, ["gain_search_all_conditions.json"]),
    ])  # fmt: skip


def gain_tuning(src: Sources) -> str | None:
    """The random search beside gradient descent through the JAX closed loop, measured in one run
    (benchmarks/bench_gain_tuning.py): objective reached and wall time, both scored by the same numba evaluation."""
    from agents.benchmark.gain_search import PENALTY

    d = src.bench("gain_tuning", "gain_tuning")
    s, g = d["search"], d["descent"]
    gd, conditions = g["descent"], list(g["validation_ratios"])

    def ratios(r: dict[str, dict[str, float]]) -> str:
        return "; ".join(f"{c} {r[c]['ise']:.3g} / {r[c]['effort']:.3g} / {r[c]['smoothness']:.4g}" for c in conditions)

    def gains(x: dict[str, Any]) -> str:
        return (
            ", ".join(f"{k} {x[k]:.3g}" for k in ("gamma1", "gamma2", "gamma3")) + ", q " + "/".join(f"{v:.3g}" for v in x["q"])
        )

    rows = [
        ["random search (Optuna TPE, seeded)", f"{s['search']['trials']} trials", f"{s['wall_s']:.0f}", "–",
         f"{s['objective']:.4g}", ratios(s["validation_ratios"]), gains(s["gains"])],
        [f"gradient descent ({gd['optimizer'].split(' ', 2)[-1]})", f"{gd['steps']} steps (best: {g['best_iterate']})",
         f"{gd['wall_s']:.0f}", f"{gd['build_s']:.0f} + {gd['compile_s']:.0f}", f"{g['objective']:.4g}",
         ratios(g["validation_ratios"]), gains(g["gains"])],
    ]  # fmt: skip
    reached = next((i for i, v in enumerate(s["best_so_far"]) if v <= g["objective"]), None)
    curve = [
        [str(r["iterate"]), f"{r['wall_s']:.0f}", f"{r['objective']:.4g}"] for r in g["iterates"][:: max(1, gd["steps"] // 10)]
    ]
    better = g["objective"] < s["objective"]
    lower = [c for c in conditions if g["validation_ratios"][c]["ise"] < s["validation_ratios"][c]["ise"]]
    over = [f"`{c}` {k} {r[k]:.4g}" for c, r in g["validation_ratios"].items() for k in ("effort", "smoothness") if r[k] > 1]
    over += [f"`{c}` {r['terminated']} episodes out" for c, r in g["validation_ratios"].items() if r["terminated"]]
    paid = (f"; its penalty is {PENALTY:g} x the excess of " + ", ".join(over)) if over else "; it pays no penalty"
    still = " (the last: the objective was still falling)" if g["best_iterate"] == gd["steps"] else ""
    return "\n".join([
        "### Gains tuned by gradient (measured)",
        "",
        f"`python benchmarks/bench_gain_tuning.py`, in one process: the search above's recipe (its {s['search']['trials']} "
        f"trials, {s['search']['episodes_per_condition']} validation episodes per condition, {', '.join(f'`{c}`' for c in conditions)}, "
        "its objective and box), then gradient descent on (log gamma_1..3, log q_1..3) from the paper's gains "
        "(`agents.benchmark.gain_gradient`: the JAX twin flown by the paper's controller as pure functions, every "
        "episode a row of one vmap, 100 s in one scan, P solving Eq. 15 inside the program; the kept iterate is the "
        "lowest objective the descent saw). Both winners scored by the same numba evaluation (`gain_search.fly`); the "
        "ratios are ISE / effort / smoothness to the paper's gains, geometric means over the episodes:",
        "",
        md_table(["method", "evaluations", "wall s", "of which build + first gradient (compile) s", "objective",
                  "ratios per condition", "gains"], rows),  # fmt: skip
        "",
        f"The descent's objective is {'lower' if better else 'not lower'} than the search's "
        f"({g['objective']:.4g} against {s['objective']:.4g}): its ISE ratio is lower under {len(lower)} of the "
        f"{len(conditions)} conditions{paid}. Its kept iterate is step {g['best_iterate']}{still}; the search "
        + (f"first reached the descent's objective at trial {reached}" if reached is not None
           else "never reached the descent's objective in its trials")
        + f". What the gradient saw at its kept iterate (the twin: float64 actions, JAX's gyro-noise stream): "
        f"{g['surrogate_objective']:.4g}; the numba env's noise is another draw of the same noise, so the two differ "
        "where `noisy-sensors` sits on a constraint's edge. The descent's objective along its steps (the twin's):",
        "",
        md_table(["iterate", "s", "objective (twin)"], curve),
        "",
        ("The descent's gains beat the committed tuned gains on validation, so they could become a contender."
         if better else "So the committed `tuned-adaptive-inverse` (the search's) stays the tuned row; the descent's "
         "gains are not a contender."),
        *provenance_rows(src, ["gain_tuning"]),
    ])  # fmt: skip


def _always_more(trials: list[dict[str, Any]], conditions: list[str]) -> list[str]:
    """A condition under which every trial spends more effort, or moves the jets more, than the paper's gains."""
    lines = [
        f"Under `{c}` every one of the {len(trials)} moves the jets more than the paper's gains (smoothness ratio "
        f"{min(t['ratios'][c]['smoothness'] for t in trials):.4g} at the least)"
        for c in conditions if all(t["ratios"][c]["smoothness"] > 1 for t in trials)
    ] + [
        f"Under `{c}` every one of the {len(trials)} spends more effort than the paper's gains (effort ratio "
        f"{min(t['ratios'][c]['effort'] for t in trials):.4g} at the least)"
        for c in conditions if all(t["ratios"][c]["effort"] > 1 for t in trials)
    ]  # fmt: skip
    return ["", "; ".join(lines) + "."] if lines else []


def premise(src: Sources) -> str | None:
    """How the residual guarantee's premise (P) fails under the greedy correction, by bound (probe_premise.py)."""
    d = src.bench("premise", "premise")
    rows = []
    for r in d["rows"]:
        ex = r["exit"]
        if ex is None:
            rows.append(
                [
                    f"{r['rho']:g}",
                    "never (100 s)",
                    "–",
                    "–",
                    "–",
                    f"{r['V0']:.3g} / {r['V_max_before_exit']:.3g}",
                    f"{r['max_norm_e_before_exit']:.3g}",
                ]
            )
            continue
        rows.append([
            f"{r['rho']:g}", f"{ex['t_s']:.3g}", f"array {ex['array']}, {ex['edge']} edge (u_d {ex['u_d']:.3g})",
            f"theta1 {ex['theta1_start']:.4g} -> {ex['theta1']:.4g}, theta2 {ex['theta2_start']:.4g} -> {ex['theta2']:.4g}",
            f"lo {ex['lo_start']:.3g} -> {ex['lo']:.3g}, hi {ex['hi_start']:.3g} -> {ex['hi']:.3g}",
            f"{r['V0']:.3g} / {r['V_max_before_exit']:.3g}", f"{r['max_norm_e_before_exit']:.3g}",
        ])  # fmt: skip
    one = next(r for r in d["rows"] if r["rho"] == 1.0)
    return "\n".join([
        "### How the premise (P) fails (measured)",
        "",
        f"`python benchmarks/probe_premise.py`: the greedy correction delta = rho sign(B^T P e) on {d['scenario']}; for each "
        "bound rho, the first time the adaptive inverse's own u_d leaves the inverse's reach, the array that leaves, its "
        "estimates and the reach's edges at the start and at that time, V(0) and the largest V before it (Eq. 18 with "
        "the truth), and the largest ||e||:",
        "",
        md_table(["rho (deg)", "(P) first fails (s)", "where", "estimates: start -> exit", "reach: start -> exit", "V(0) / max V", "max ||e|| (deg/s)"], rows),
        "",
        "The mechanism is the estimates' drift, not a large state: the correction keeps the laws' regressor busy, the "
        "leaving array's estimates move inside the projection set, and the reach's edge moves to u_d while ||e|| is "
        f"still small. At rho = 1 deg the bound V <= max(V(0), V_bar) holds but says little: V_bar = {one['v_bar']:.4g} "
        f"(D = {one['D']:.4g}, the set's size) against V(0) = {one['V0']:.3g}, and the ||e|| bound it gives is "
        f"{one['e_bound_from_V_bar']:.3g} deg/s; the tests check V <= V(0) + 2 beta^2 t / lambda instead (beta = "
        f"{one['beta']:.3g}, lambda = {one['lam']:.3g}), which the greedy correction uses over a tenth of.",
        *provenance_rows(src, ["premise"]),
    ])  # fmt: skip


def jax_ppo(src: Sources) -> str | None:
    """PPO compiled with the env's twin beside SB3's PPO on ppo-paper's task, measured in one run
    (benchmarks/bench_jax_ppo.py): rates, compile, time to the committed quality, the update's ceiling."""
    d = src.bench("jax_ppo", "jax_ppo")
    runs, bar, cap, tg = d["runs"], d["quality_bar"], d["ceiling"], d["targets"]

    def one(name: str) -> dict[str, Any]:
        return runs[name]["summaries"][0]

    sb3 = one("sb3")["agent_steps_per_s"]
    seeds = runs["jax_seeds"]["summaries"]
    together = seeds[0]["agent_steps_per_s_all_seeds"]
    rows = [
        ["SB3 PPO, train.py's one torch thread", f"{sb3:,.0f}", "1", "–"],
        ["SB3 PPO, a torch thread per core", f"{one('sb3_all_cores')['agent_steps_per_s']:,.0f}",
         f"{one('sb3_all_cores')['agent_steps_per_s'] / sb3:.2f}", "–"],
        ["jax-ppo, one seed", f"{one('jax')['agent_steps_per_s']:,.0f}", f"{one('jax')['agent_steps_per_s'] / sb3:.2f}",
         f"{one('jax_cold_cache')['compile_s']:.1f} (empty cache) / {one('jax')['compile_s']:.1f} (cached)"],
        [f"jax-ppo, {len(seeds)} seeds vmapped in one process (all of them)", f"{together:,.0f}", f"{together / sb3:.2f}",
         f"{seeds[0]['compile_s']:.1f}"],
    ]  # fmt: skip
    reached, committed = d["reached"], d["committed_seeds"]
    in_time = [c for c in committed if c["reached"] and c["reached"]["wall_s"] <= tg["quality_s"]]
    median = float(np.median([c["selected_validation_ise"] for c in committed])) if committed else float("nan")
    best = max(one("jax")["agent_steps_per_s"], together) / sb3
    return "\n".join([
        "### jax-ppo: PPO inside the env's JAX twin (measured)",
        "",
        f"`python benchmarks/bench_jax_ppo.py`: `ppo-paper`'s recipe (`configs/ppo.yml`, seed 0) trained by SB3 and by "
        "`--algo jax-ppo` (`agents.learning.jax_ppo`: the rollout on the twin and PPO's epochs, one XLA program per "
        "update), one `python train.py` at a time on this machine, without validations (agent steps/s of training, "
        f"jax-ppo's compile apart); device `{cap['device']}`:",
        "",
        md_table(["learner", "agent steps/s", "x SB3 (one thread)", "compile s"], rows),
        "",
        f"{target(best, '>=', tg['rate_ratio'], 'x SB3')} ({best:.2f}x at best). Where the time goes: PPO's "
        f"{cap['n_epochs']} epochs over a rollout of {cap['rollout']:,} agent steps (minibatches of {cap['batch_size']}) "
        f"alone run at {cap['update_steps_per_s']:,.0f} agent steps/s compiled ({cap['update_steps_per_s'] / sb3:.1f}x "
        f"SB3), the collection alone at {cap['collect_steps_per_s']:,.0f}; their times added give "
        f"{1 / (1 / cap['update_steps_per_s'] + 1 / cap['collect_steps_per_s']):,.0f} agent steps/s, the rate measured "
        "above: the update's arithmetic, not Python, is the wall, and with this recipe's epochs and batch even a free "
        "env would leave the rate at the update's own. Seeds vmapped share the same two cores.",
        "",
        f"Quality: `ppo-paper`'s committed bar, the median selected validation ISE of its committed seeds, is {bar:.4g}. "
        "A jax-ppo run validated as its SB3 twin is (every `eval_freq` agent steps, the same validation episodes) "
        + (f"first reached it after {reached['wall_s']:.1f} s of training ({reached['timesteps']:,.0f} agent steps, "
           f"ISE {reached['ise']:.4g})" if reached else "did not reach it")
        + f": {target(reached['wall_s'] if reached else float('inf'), '<=', tg['quality_s'], ' s')}. The "
        f"{len(committed)} committed jax-ppo seeds (trained two at a time, one core each): median selected validation "
        f"ISE {median:.4g}; {sum(c['reached'] is not None for c in committed)} reached the bar, {len(in_time)} within "
        f"{tg['quality_s']:g} s of training.",
        *provenance_rows(src, ["jax_ppo"]),
    ])  # fmt: skip
