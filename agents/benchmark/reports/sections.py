"""The generated sections of the committed leaderboards: the benchmark (in distribution, its targets, who wins where
and the training table), out of distribution, the third-party controllers, the README's excerpts and the seed
sweep. Every number comes from a committed file (:mod:`agents.benchmark.reports.sources`) through
:mod:`agents.benchmark.reports.findings`."""

from __future__ import annotations

from agents.benchmark.leaderboard import markdown
from agents.benchmark.reports import findings, measured
from agents.benchmark.reports.sources import Sources, md_table


def records_line(src: Sources, board: dict) -> list[str]:
    """Where a board's cells come from: its per-episode records file, its size and count, and its provenance."""
    if "episodes" not in board:
        return []
    from agents.benchmark.leaderboard import read_episodes

    path = src.records_path(board)
    n = len(read_episodes(path))
    return [
        "",
        f"Every cell recomputes from the committed per-episode records, `{board['episodes']}` ({n:,} records, one per "
        f"row label, run, suite and episode; {path.stat().st_size / 2**20:.1f} MiB gzipped), with the board's bootstrap "
        f"seed {board['bootstrap_seed']} (`tests/test_generated.py`). Run on {where(board)}, libm "
        f"`{board['provenance']['numeric_environment']['libm_fingerprint']}`.",
    ]


def where(board: dict) -> str:
    """The machine, date and commit a board was run on (its ``provenance``), or that they were not recorded."""
    p = board.get("provenance")
    if not p:
        return "a machine this board does not record (run before boards recorded their provenance)"
    m = p["machine"]
    return f"{m['cpu']} ({m['cores']} cores), {p['date']}, commit `{p['commit'].split('+')[0][:10]}`"


def committed_board(src: Sources, section: str) -> dict:
    """The committed leaderboard (``docs/data/committed_leaderboard.json``) with its per-episode records
    (``docs/data/committed_episodes.jsonl.gz``, named by the board's ``episodes``) and its markdown copy beside it: a
    section renders from the JSON alone; the copies are refreshed from a run's ``results/committed``."""
    board = src.board(src.benchmark, "committed", section)
    return board


def in_distribution(md: str) -> str:
    """The in-distribution block of a leaderboard.md (the out-of-distribution block is the ood section's)."""
    cut = md.find("**Out of distribution**")
    return (md if cut < 0 else md[:cut]).strip()


def leaderboard(src: Sources) -> str | None:
    """The benchmark section: the committed leaderboard's in-distribution block, verbatim, its figures, the targets
    and who wins where."""
    board = committed_board(src, "leaderboard")
    figs = {
        n: src.figure(src.benchmark / "figures" / f"{n}.png", f"figures/benchmark_{n}.png", "leaderboard")
        for n in ("performance_profile", "pareto", "fault_response", "learning_curves")
    }
    cells, base = board["cells"], board["baseline"]
    lines = [
        "## Benchmark: the frozen suites",
        "",
        f"`{board['command']}` — **{board['wall_s'] / 60:.1f} min** wall on {where(board)} "
        f"({sum(len(c['runs']) for c in board['controllers'])} controller runs x {sum(cells[base][s]['n_episodes'] for s in board['suites'])} "
        "episodes, in and out of distribution). Every learned row is every committed seed of its contender "
        "(`policies/<contender>/<EnvName>_<n>`, a test checks each row's glob against the committed runs); "
        "`benchmarks/run_all.sh` holds the command.",
        *records_line(src, board),
        "",
        in_distribution(markdown(board)),
        "",
    ]
    for st in findings.standings(board):
        left = [f"{n} of {total} on {s}" for s, n, total in st.out]
        lines.append(
            f"- `{st.label}` ({st.n_runs} seed{'s' if st.n_runs > 1 else ''}): ISE below the adaptive inverse's with the whole 95 % CI on "
            f"{', '.join(st.wins) or 'no suite'}, above it on {', '.join(st.loses) or 'no suite'}; lower on the single episodes of {', '.join(st.single_wins) or 'none'}; "
            f"more control effort (IQM ratio > 1) on {', '.join(st.more_effort) or 'no suite'}; episodes that left the envelope: {', '.join(left) or 'none'}."
        )
    lines += targets_table(board, [c for c in board["controllers"] if c["label"] != board["baseline"]])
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
        *training_table(src, board),
    ]
    return "\n".join(lines)


def training_table(src: Sources, board: dict) -> list[str]:
    """Each contender's training, from its committed folders (:func:`findings.training`): agent steps, wall time and
    rate (median over seeds; see the contenders page for how many trained at once), and the validation ISE of the selected
    model (median, range)."""
    import numpy as np

    rows = [[
        f"`{t.label}`", str(t.seeds), f"{t.agent_steps:,}", f"{t.wall_min:.1f}", f"{t.agent_steps_per_s:.0f}",
        f"{np.median(t.selected_ise):.3g} [{min(t.selected_ise):.3g}, {max(t.selected_ise):.3g}]",
    ] for t in findings.training(board, src.root)]  # fmt: skip
    if not rows:
        return []
    return [
        "",
        "Training of each contender (its committed folders' `train_summary.json` and `learning_curve.csv`; how many "
        "trained at once, per row, is on the contenders page, so a wall may measure a shared machine; the learners' own rates are "
        "the time-to-quality benchmark's limit probe, on the performance page):",
        "",
        md_table(
            [
                "contender",
                "seeds",
                "agent steps",
                "wall min (median)",
                "agent steps/s (median)",
                "validation ISE of the selected model, median [range]",
            ],
            rows,
        ),  # fmt: skip
    ]


def winners(board: dict) -> list[str]:
    """Who wins where (:func:`findings.winners`), as the leaderboard section's list."""
    out = []
    for w in findings.winners(board):
        text = (f"{findings.short(w.suite)}: lowest ISE `{w.best}` ({w.ratio:.3g}x the adaptive inverse's; effort {w.effort:.3g}x, "
                f"smoothness {w.smoothness:.3g}x, {w.out} out of the envelope)")  # fmt: skip
        if w.frugal is not None and w.frugal != w.best:
            text += f"; within effort and smoothness <= 1 and never out `{w.frugal}` ({w.frugal_ratio:.3g}x)"
        elif w.frugal is None:
            text += "; no controller within effort and smoothness <= 1 that never left the envelope"
        out.append(text)
    return [
        "",
        "Who wins where (realizable controllers; paired IQM ratios to `" + board["baseline"] + "`; out of distribution at each "
        "ladder's most severe level):",
        "",
        *(f"- {t}." for t in out),
    ]


def targets_table(board: dict, rows_of: list[dict]) -> list[str]:
    """The targets (issues 19 and 28, :func:`findings.target_checks`) for each row but the reference: which
    controller holds which target."""
    if not findings.in_distribution(board) or not rows_of:
        return []
    rows = []
    for c in rows_of:
        checks = findings.target_checks(board, c["label"])
        cols = [
            f"{ch.value:.3g} {'✓' if ch.met else '✗'}" if isinstance(ch.value, float) else f"{ch.value} {'✓' if ch.met else '✗'}"
            for ch in checks
        ]
        seeds = f" ({c['n_runs']} seed{'s' if c['n_runs'] > 1 else ''})" if c["learned"] else ""
        rows.append([f"`{c['label']}`{seeds}", *cols])
    header = ["controller", *(ch.target for ch in findings.target_checks(board, rows_of[0]["label"]))]
    return [
        "",
        "Targets for a controller that dominates the paper's (issues 19 and 28), for every row against the adaptive "
        "inverse, each the worst over the in-distribution suites (paper and paper-disturbed included) of the paired IQM "
        "ratio; episodes out: the most on one suite, over all seeds; OOD: the worst ratio over the "
        f"{sum(s.startswith('ood-') for s in board['suites'])} out-of-distribution suites and their episodes out, summed:",
        "",
        md_table(header, rows),
    ]


def seeds(src: Sources) -> str | None:
    """The default configuration over 5 seeds on Ray Tune (train.py --seeds 0-4), against the same 5 runs one after another."""
    summary = src.data(src.seed_sweep / "sweep_summary.json", "data/seeds_sweep_summary.json", "seeds")
    board = src.data(src.seed_sweep / "benchmark" / "leaderboard.json", "data/seeds_leaderboard.json", "seeds")
    per_seed = summary["benchmark"]["per_seed_iqm_ise"]["ppo-SyntheticJet-v0"]
    suites = board["suites"]
    short = [x.rsplit("-v", 1)[0] for x in suites]
    cells = board["cells"]
    rows = [[f"seed {sd}"] + [f"{per_seed[sd][x]:.3g}" for x in suites] for sd in sorted(per_seed, key=int)]
    ppo = cells["ppo-SyntheticJet-v0"]
    rows.append(
        [f"**IQM [95 % CI], {len(per_seed)} seeds**"]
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
        f"## The default configuration over {len(per_seed)} seeds (Ray Tune)",
        "",
        f"`python train.py --seeds 0-4` (the defaults of `configs/ppo.yml`; one trial per seed on Ray Tune, embedded, "
        f"{summary['max_concurrent']} trials at a time on this {summary['cores']}-core machine), then every trial's best policy "
        "on the benchmark suites (one batch per suite, `--batch`). ISE (terminated episodes charged), IQM over each suite's episodes per "
        "seed, and over seeds x episodes with a stratified-bootstrap CI:",
        "",
        md_table(["", *short], rows),
        "",
        f"Wall time of the training (Ray Tune's fit): **{summary['wall_s'] / 60:.1f} min** for the {len(per_seed)} seeds, "
        f"{summary['max_concurrent']} at a time. Training is chaotic in the last bits of every step, "
        "so on another CPU family the same command trains other policies of the same distribution: compare the spread, "
        "not the seeds.",
        *measured.data_rows(src, ["seeds_sweep_summary.json", "seeds_leaderboard.json"]),
    ])  # fmt: skip


def third_party(src: Sources) -> str | None:
    """Third-party controllers (examples/) scored on every suite against the shipped scores."""
    board = src.board(src.third_party, "third_party", "third_party")
    cells = board["cells"]
    rows = [c for c in board["controllers"] if c["label"] != board["baseline"]]
    suites = board["suites"]

    def cell(c: dict, s: str) -> str:
        r = cells[c["label"]][s]["ise_charged_ratio"]
        ci = "" if r["ci_low"] is None else f" [{r['ci_low']:.3g}, {r['ci_high']:.3g}]"
        return f"{r['iqm']:.3g}{ci}"

    table = md_table(
        ["controller", *(s.rsplit("-v", 1)[0] for s in suites)], [[c["label"], *(cell(c, s) for s in suites)] for c in rows]
    )
    return "\n".join([
        "### Third-party controllers on every suite (measured)",
        "",
        f"`{board['command']}` — {board['wall_s']:.0f} s wall on {where(board)}; the adaptive inverse's scores "
        f"{'shipped with the suites (not re-run)' if board.get('reference') == 'shipped' else 'run here'}.",
        "",
        "ISE ratio to the adaptive inverse, IQM [95 % CI] over the suite's episodes (untrained nets of the two torch "
        "examples: they show the plumbing, not a controller; `lqr-fixed` is the paper's LQR through the prior's initial "
        "jet estimates, without adaptation):",
        "",
        table,
        "",
        "Full leaderboard: `docs/data/third_party_leaderboard.md`.",
        *measured.data_rows(src, ["third_party_leaderboard.json"]),
    ])  # fmt: skip


def ood(src: Sources) -> str | None:
    """Every committed policy and the classical controllers on every suite, in and out of distribution."""
    board = committed_board(src, "ood")
    fig = src.figure(src.benchmark / "figures" / "severity.png", "figures/benchmark_severity.png", "ood")
    md = markdown(board)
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
        d = findings.degradation(board, c["label"])
        graceful = [k for k, v in d.items() if not v]
        cliffs = [f"{k}: cliff (" + "; ".join(
            f"level {x.level}: ratio {x.ratio:.3g} (from {x.previous:.3g}), {100 * x.out_fraction:.0f} % out of the envelope" for x in v
        ) + ")" for k, v in d.items() if v]  # fmt: skip
        lines.append(
            f"- `{c['label']}`: graceful on {', '.join(graceful) or 'no ladder'}"
            + (f"; {'; '.join(cliffs)}" if cliffs else "")
            + "."
        )
    lines += ["", f"![severity ladders]({fig})"]
    return "\n".join(lines)


def excerpt(src: Sources) -> str | None:
    """The README's leaderboard excerpt, from the committed board's JSON: per in-distribution suite, the ISE ratio
    beside the effort and jet-rate ratios, so no row reads as ISE alone."""
    board = committed_board(src, "excerpt")
    return "\n".join([
        "Paired ratios to the paper's adaptive inverse on each in-distribution suite's episodes (< 1: lower than the "
        "paper's controller), each cell **ISE IQM [95 % CI] / control effort IQM / jet rate IQM** (jet rate: mean "
        "|du/dt|, how fast the jets move); a row below 1 in ISE but above 1 in effort or jet rate buys its tracking "
        "with more actuator. Every row from committed files only (every committed seed of each learned contender; "
        f"`docs/data/committed_leaderboard.json`, {board.get('wall_s', 0) / 60:.1f} min): `{board.get('command', '')}`",
        "",
        three_number_table(board),
    ])  # fmt: skip


def three_number_table(board: dict) -> str:
    """ISE [CI] / effort / jet rate per row and in-distribution suite (paired IQM ratios), from a board's cells."""
    from agents.benchmark.leaderboard import _ci, _fmt

    suites = [s for s in board["suites"] if not s.startswith("ood-")]
    rows = []
    for c in board["controllers"]:
        cl = board["cells"][c["label"]]
        name = f"{c['label']} ({c['n_runs']} seeds)" if c["learned"] and c["n_runs"] > 1 else c["label"]
        rows.append([name, *(
            f"{_ci(cl[s]['ise_charged_ratio'])} / {_fmt(cl[s]['control_effort_ratio']['iqm'])} / {_fmt(cl[s]['smoothness_u_ratio']['iqm'])}"
            for s in suites
        )])  # fmt: skip
    return md_table(["controller", *(s.rsplit("-v", 1)[0] for s in suites)], rows)


def third_party_excerpt(src: Sources) -> str | None:
    """The README's third-party line: the examples/ controllers scored on every in-distribution suite (the committed
    copy of the third-party leaderboard in docs/data), the ISE, effort and jet-rate ratios' IQMs per suite."""
    board = src.board(src.third_party, "third_party", "third_party_excerpt")
    cells = board["cells"]
    rows = [[f"`{c['label']}`", *(
        f"{cells[c['label']][s]['ise_charged_ratio']['iqm']:.3g} / {cells[c['label']][s]['control_effort_ratio']['iqm']:.3g} / "
        f"{cells[c['label']][s]['smoothness_u_ratio']['iqm']:.3g}" for s in board["suites"]
    )] for c in board["controllers"]]  # fmt: skip
    return "\n".join([
        "Third-party controllers (the CleanRL-style actor, the TorchRL policy and the LQR factory of `examples/`, "
        f"the two nets untrained: the point is the path, not the score) on every in-distribution suite, paired IQM ratios "
        f"ISE / effort / jet rate, {board['wall_s']:.0f} s: `{board['command']}`",
        "",
        md_table(["controller", *(s.rsplit("-v", 1)[0] for s in board["suites"])], rows),
    ])  # fmt: skip


def frontier(src: Sources) -> str | None:
    """ISE against actuator budget (:mod:`agents.benchmark.frontier`): the committed board's rows and the classical
    family's gain sets (``docs/data/bench_frontier.json``, paired here on the test suites' episodes), the best of each
    family within each budget of the ladder, and the figure."""
    from agents.benchmark import frontier as fr
    from agents.benchmark.figures import frontier_figure
    from agents.benchmark.leaderboard import read_episodes
    from agents.benchmark.statistics import PAIRED_AGAINST

    board = committed_board(src, "frontier")
    data = src.bench("frontier", "frontier")
    cells = fr.paired_cells(data["records"], PAIRED_AGAINST)
    suites = fr.in_distribution(board["suites"])
    if sorted(data["suites"]) != sorted(suites):
        raise ValueError(f"frontier: expected the board's in-distribution suites {suites}, got {data['suites']}")
    extra = [fr.point(label, "classical", cells[label], suites) for label in data["gain_sets"] if label != PAIRED_AGAINST]
    points = fr.board_points(board) + extra
    seeds = fr.seed_points(board, read_episodes(src.records_path(board)))
    fig = src.draw("figures/frontier.png", lambda path: frontier_figure(points + seeds, fr.LADDER, path), "frontier")
    best = {fam: fr.frontier([p for p in points if p.family == fam]) for fam in ("learned", "classical")}

    def cell(p: fr.Point | None) -> str:
        return "none within it" if p is None else f"`{p.label}`: {p.ise:.3g} / {p.effort:.3g} / {p.jet_rate:.3g}"

    rows = [[f"{b:g}", cell(best["learned"][b]), cell(best["classical"][b])] for b in fr.LADDER]
    gains = ", ".join(f"`{k}` (validation budget {v['validation']['budget']:.3g}, ISE {v['validation']['ise']:.3g})"
                      for k, v in data["gain_sets"].items() if k != PAIRED_AGAINST)  # fmt: skip
    return "\n".join([
        "Each controller as one point: its ISE ratio against its budget, the larger of its effort and jet-rate ratios, "
        "each number the largest over the in-distribution suites (paired IQM ratios to the paper's adaptive inverse; "
        "a learned row pools its seeds, none picked on test episodes). Per budget of the ladder, the lowest ISE of each "
        "family within it, **ISE / effort / jet rate**:",
        "",
        md_table(["budget", "learned", "classical"], rows),
        "",
        f"Classical: the board's classical rows and the adaptive inverse at the gain sets on the validation front of "
        f"the all-conditions gain search ({gains}), flown on the test suites' episodes by `{data['command']}` "
        f"({data['wall_s'] / 60:.1f} min). The oracle (handed the truth) and each learned seed alone (faint dots: "
        f"{sum(p.budget <= 1 for p in seeds)} of the {len(seeds)} seeds fly within budget 1) are drawn, not ranked.",
        "",
        f"![ISE against actuator budget]({fig})",
        *measured.provenance_rows(src, ["frontier"]),
    ])  # fmt: skip
