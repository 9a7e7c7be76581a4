"""train.py on Ray Tune: one trial per (env id, seed), or a hyperparameter search (Optuna searcher, ASHA stopping).

Ray runs embedded on this machine by default and unchanged on a cluster (``--address``). Each trial
is today's ``train.py`` run, writing exactly today's run directory under the sweep directory; a
trial that crashes is retried (``FailureConfig``), a sweep interrupted at the driver resumes with
``--resume`` (finished trials are kept, unfinished ones continue from their own checkpoints).
After training, every trial's best policy is evaluated on the benchmark suites (one batch per
suite) and aggregated over seeds (IQM, stratified-bootstrap CIs; ``sweep_summary.json``, ``benchmark/``).

Search space (``--tune N``): the hyperparameter file's entry may hold ``search_space``, a mapping of
hyperparameter -> one of ``{"loguniform": [low, high]}``, ``{"uniform": [low, high]}``,
``{"randint": [low, high]}`` (high exclusive) or ``{"choice": [values]}``; ``train.py`` itself ignores it.

Fault injection for the tests: with ``SJ_GYM_SWEEP_CRASH_ONCE=PATH`` in the driver's environment, the first
trial to start crashes once (creating PATH), so that the retry can be checked.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from pathlib import Path
from typing import Any

from agents.config import SweepConfig, TrainConfig, command_part, parse_json_object, reject_inapplicable
from agents.errors import InputError
from agents.files import atomic_write_json, atomic_write_text, ensure_writable
from agents.learning.rundir import locked

ROOT = Path(__file__).resolve().parents[2]
INSTALL_HINT = 'a sweep needs Ray Tune: pip install -e ".[sweep]"'


def parse_seeds(text: str) -> list[int]:
    """``"0-4"`` -> [0, 1, 2, 3, 4]; ``"0,2,7-9"`` -> [0, 2, 7, 8, 9]."""
    out: list[int] = []
    for part in (p.strip() for p in str(text).split(",")):
        try:
            if "-" in part[1:]:
                lo, hi = part.split("-", 1) if not part.startswith("-") else (part, "")
                out += list(range(int(lo), int(hi) + 1))
            else:
                out.append(int(part))
        except ValueError:
            raise InputError(f"--seeds: expected ranges and lists of ints such as '0-4' or '0,2,7-9', got {text!r}") from None
    if not out or len(set(out)) != len(out):
        raise InputError(f"--seeds: expected distinct seeds, got {text!r}")
    return out


def parse_env_ids(text: str) -> list[str]:
    import sj_gym

    ids = [s.strip() for s in text.split(",") if s.strip()]
    for i in ids:
        if i not in sj_gym.ENV_IDS:
            raise InputError(f"--env-id: expected ids from {sorted(sj_gym.ENV_IDS)}, got {i!r}")
    if not ids or len(set(ids)) != len(ids):
        raise InputError(f"--env-id: expected distinct registered ids, got {text!r}")
    return ids


def run_dir_of(sweep_dir: Path, env_id: str, seed: int, algo: str = "ppo") -> Path:
    return sweep_dir / f"{env_id.split('/')[-1]}__{algo}__seed{seed}"


def default_sweep_dir(cfg: Any, env_ids: list[str]) -> Path:
    """``runs/sweep__<envs>[__<algo>]__seeds<seeds>`` (``tune__`` for a search); the seeds' commas become ``_``."""
    names = "+".join(e.split("/")[-1] for e in env_ids) + ("" if cfg.algo == "ppo" else f"__{cfg.algo}")
    seeds = str(cfg.seeds or cfg.seed).replace(",", "_").replace(" ", "")
    return Path("runs") / f"{'tune' if cfg.tune else 'sweep'}__{names}__seeds{seeds}"


def _trial(config: dict[str, Any]) -> None:
    """One Ray Tune trial: a train.py run in its own run directory, continued from its own checkpoint if it has one."""
    from ray import tune

    from agents.learning.checkpoints import checkpoints_in
    from agents.learning.training import train

    if config.get("crash_once") and not Path(config["crash_once"]).exists():  # fault injection for the tests
        Path(config["crash_once"]).write_text("crashed once\n")
        raise RuntimeError("injected crash (the retry must succeed)")
    if config.get("grid"):  # a seed sweep: the run directory of each (env id, seed) is fixed
        run_dir = run_dir_of(Path(config["sweep_dir"]), config["env_id"], config["seed"], config["train"].get("algo", "ppo"))
    else:  # a search trial
        run_dir = Path(config["sweep_dir"]) / f"trial_{tune.get_context().get_trial_id()}"
    cfg = TrainConfig(**{**config["train"], "env_id": config["env_id"], "seed": config["seed"], "run_dir": str(run_dir)})
    if (run_dir / "COMPLETE").exists():  # a finished trial of an interrupted sweep
        tune.report({"ise": best_ise(run_dir), "timesteps": -1})
        return
    resume = bool(checkpoints_in(run_dir / "checkpoints"))
    cfg = dataclasses.replace(cfg, resume=resume, torch_threads=cfg.torch_threads or 1)  # the trial's one CPU
    train(cfg, on_eval=lambda n, ise: tune.report({"ise": ise, "timesteps": n}), hp_overrides=config.get("hp"))
    tune.report({"ise": best_ise(run_dir), "timesteps": -1})


def best_ise(run_dir: Path) -> float:
    """The validation ISE of a run's best model (the lowest in its learning curve; at a budget, the lowest within it)."""
    from agents.learning.callbacks import selected

    config = run_dir / "config.json"
    budget = json.loads(config.read_text()).get("hyperparams_resolved", {}).get("budget", 0.0) if config.exists() else 0.0
    row = selected(run_dir / "learning_curve.csv", budget)
    return float("inf") if row is None else row["ise"]


def _search_space(entry: dict[str, Any], source: str) -> dict[str, Any]:
    from ray import tune

    raw = entry.get("search_space")
    if not isinstance(raw, dict) or not raw:
        raise InputError(
            f"--tune: {source} has no 'search_space' mapping (hyperparameter -> {{loguniform|uniform|randint|choice: ...}})"
        )
    space: dict[str, Any] = {}
    makers = {"loguniform": tune.loguniform, "uniform": tune.uniform, "randint": tune.randint}
    for key, spec in raw.items():
        if not isinstance(spec, dict) or len(spec) != 1:
            raise InputError(
                f"--tune: {source}.search_space.{key}: expected one of loguniform, uniform, randint, choice; got {spec!r}"
            )
        ((kind, args),) = spec.items()
        if kind == "choice" and isinstance(args, list) and args:
            space[key] = tune.choice(args)
        elif kind in makers and isinstance(args, list) and len(args) == 2:
            space[key] = makers[kind](*args)
        else:
            raise InputError(
                f"--tune: {source}.search_space.{key}: expected loguniform/uniform/randint [low, high] or choice [values], got {spec!r}"
            )
    return space


def sweep_main(cfg: SweepConfig) -> Path:
    """``train.py --seeds ...`` or ``--tune N``: validate everything, run the trials on Ray Tune, evaluate, summarize."""
    import sj_gym  # noqa: F401
    from agents.learning.algorithms import algorithm
    from agents.learning.hyperparams import default_hyperparams, load_hyperparams, override_hyperparams
    from sj_gym.suites import MAX_TRAIN_SEED, suite_names

    if not algorithm(cfg.algo).trainer:
        try:
            import ray  # noqa: F401 - the install hint, before any work
            from ray import tune  # noqa: F401
        except ImportError:
            raise InputError(INSTALL_HINT) from None

    env_ids = parse_env_ids(cfg.env_id)
    seeds = parse_seeds(cfg.seeds) if cfg.seeds else [cfg.seed]
    if any(not 0 <= s < MAX_TRAIN_SEED for s in seeds):
        raise InputError(f"--seeds: expected ints in [0, {MAX_TRAIN_SEED}) (seeds above are the test suites'), got {cfg.seeds!r}")
    if cfg.tune < 0 or (cfg.tune and len(env_ids) != 1):
        raise InputError(f"--tune: expected a number of trials >= 1 for one --env-id, got {cfg.tune} for {env_ids}")
    if cfg.max_concurrent < 0:
        raise InputError(f"--max-concurrent: expected an int >= 0 (0: the cores), got {cfg.max_concurrent}")
    if cfg.evaluate_suites != "none":
        suite_names(cfg.evaluate_suites)
    parse_json_object(cfg.env_kwargs)
    reject_inapplicable(cfg, ("run_dir",), SweepConfig.APPLIES)
    algorithm(cfg.algo)
    cfg = dataclasses.replace(cfg, hyperparams=cfg.hyperparams or default_hyperparams(cfg.algo))
    overrides = parse_json_object(cfg.hp_overrides, "--hp-overrides")
    specs = {  # every entry checked, with the overrides each trial applies, before any trial
        e: override_hyperparams(load_hyperparams(cfg.hyperparams, e), overrides, f"{cfg.hyperparams}[{e}] + --hp-overrides")
        for e in env_ids
    }
    sweep_dir = Path(cfg.sweep_dir or default_sweep_dir(cfg, env_ids)).resolve()
    if algorithm(cfg.algo).trainer:
        return _vmapped_seeds(cfg, env_ids, seeds, specs, sweep_dir)
    ensure_writable(sweep_dir, "--sweep-dir")
    with locked(sweep_dir, "--sweep-dir"):  # one driver per sweep directory
        return _run_sweep(cfg, env_ids, seeds, specs, sweep_dir)


def _vmapped_seeds(cfg: Any, env_ids: list[str], seeds: list[int], specs: dict[str, Any], sweep_dir: Path) -> Path:
    """``--seeds`` of an algorithm with its own trainer (``jax-ppo``): every seed in this process, one ``vmap`` axis of
    one compiled program (no Ray), then the sweep's summary and benchmark as a Tune sweep writes them."""
    from agents.learning.training import SB3_ONLY, train_vmapped

    why = f"to --algo {cfg.algo}'s seeds (they train in this process, one vmapped program)"
    if cfg.tune or len(env_ids) != 1:
        raise InputError(f"--tune and several --env-id: do not apply {why}; got --tune {cfg.tune}, --env-id {cfg.env_id!r}")
    reject_inapplicable(cfg, (*SB3_ONLY, "max_concurrent", "address"), why)
    env_id, env_kwargs = env_ids[0], parse_json_object(cfg.env_kwargs)
    spec = specs[env_id]
    spec = dataclasses.replace(spec, n_timesteps=cfg.total_timesteps or spec.n_timesteps, n_envs=cfg.n_envs or spec.n_envs)
    spec.check_algo(cfg.algo, f"{cfg.hyperparams}[{env_id}]")
    runs = {s: run_dir_of(sweep_dir, env_id, s, cfg.algo) for s in seeds}
    ensure_writable(sweep_dir, "--sweep-dir")
    with locked(sweep_dir, "--sweep-dir"):
        held = [str(r) for r in runs.values() if (r / "config.json").exists()]
        if held:
            raise InputError(f"--sweep-dir: {sweep_dir} already holds runs ({held[0]}, ...); choose another directory")
        t0 = time.perf_counter()
        train_vmapped(dataclasses.replace(command_part(cfg, TrainConfig), compare=False), spec, env_kwargs, runs)
        summary: dict[str, Any] = {
            "env_ids": env_ids, "seeds": seeds, "vmapped": True, "wall_s": time.perf_counter() - t0,
            "trials": [{"env_id": env_id, "seed": s, "error": None, "run_dir": str(r)} for s, r in runs.items()],
        }  # fmt: skip
        if cfg.evaluate_suites != "none":
            summary["benchmark"] = _evaluate(cfg, sweep_dir, env_ids)
        atomic_write_json(sweep_dir / "sweep_summary.json", summary)
    return sweep_dir


def _search(cfg: Any, env_ids: list[str], seeds: list[int], specs: dict[str, Any], param_space: dict[str, Any]) -> dict[str, Any]:
    """``--tune N``: the search space of the file's entry (into ``param_space``) and Tune's Optuna search with ASHA."""
    import yaml
    from ray.tune.schedulers import ASHAScheduler
    from ray.tune.search.optuna import OptunaSearch

    entry = yaml.safe_load(Path(cfg.hyperparams).read_text())[env_ids[0]]
    param_space.update(env_id=env_ids[0], seed=seeds[0], hp=_search_space(entry, f"{cfg.hyperparams}[{env_ids[0]}]"))
    spec = specs[env_ids[0]]
    total = cfg.total_timesteps or spec.n_timesteps
    return {
        "num_samples": cfg.tune,
        "search_alg": OptunaSearch(metric="ise", mode="min", seed=seeds[0]),
        "scheduler": ASHAScheduler(
            time_attr="timesteps",
            metric="ise",
            mode="min",
            max_t=total,
            grace_period=max(1, min(total, 2 * spec.eval_freq)),
            reduction_factor=3,
        ),  # fmt: skip
    }


def _trials(grid: Any, sweep_dir: Path, algo: str) -> list[dict[str, Any]]:
    """One record per trial of a finished Tune run: its env id, seed, sample, first error line, ISE and run folder."""
    trials = []
    for res in grid:
        c = res.config
        run_dir = run_dir_of(sweep_dir, c["env_id"], c["seed"], algo) if c.get("grid") else Path(res.path)
        trials.append({
            "env_id": c["env_id"], "seed": c["seed"], "hp": c.get("hp"), "error": None if res.error is None else str(res.error).splitlines()[0][:300],
            "ise": (res.metrics or {}).get("ise"), "run_dir": str(run_dir) if run_dir else None,
        })  # fmt: skip
    return trials


def _run_sweep(cfg: Any, env_ids: list[str], seeds: list[int], specs: dict[str, Any], sweep_dir: Path) -> Path:
    """:func:`sweep_main` once the sweep directory is this driver's."""
    from ray import tune

    tune_dir = sweep_dir / "tune"
    if tune_dir.exists() and not cfg.resume:
        raise InputError(
            f"--sweep-dir: {sweep_dir} already holds a sweep; pass --resume to continue it or choose another directory"
        )
    if cfg.resume and not tune_dir.exists():
        raise InputError(f"--resume: no sweep in {sweep_dir}")
    base = dataclasses.asdict(command_part(cfg, TrainConfig))  # each trial's run settings
    base.update(resume=False, compare=False, progress_bar="false")
    param_space: dict[str, Any] = {
        "root": str(ROOT),
        "sweep_dir": str(sweep_dir),
        "train": base,
        "crash_once": os.environ.get("SJ_GYM_SWEEP_CRASH_ONCE"),
    }
    tune_config = _search(cfg, env_ids, seeds, specs, param_space) if cfg.tune else {}
    if not cfg.tune:
        param_space.update(env_id=tune.grid_search(env_ids), seed=tune.grid_search(seeds))

    grid, cores, concurrent, wall = _fit(cfg, param_space, tune_config, sweep_dir)
    trials = _trials(grid, sweep_dir, cfg.algo)
    summary: dict[str, Any] = {
        "env_ids": env_ids,
        "seeds": seeds,
        "max_concurrent": concurrent,
        "cores": cores,
        "address": cfg.address or "embedded",
        "wall_s": wall,
        "trials": trials,
    }
    failed = [t for t in trials if t["error"]]
    if cfg.tune:
        best = grid.get_best_result(metric="ise", mode="min", scope="all")
        raw = {**specs[env_ids[0]].to_json(), **best.config["hp"]}
        import yaml

        atomic_write_text(
            sweep_dir / "best_hyperparams.yml",
            "# train.py --hyperparams accepts this file (rl-baselines3-zoo layout)\n"
            + yaml.safe_dump({env_ids[0]: raw}, sort_keys=False),
        )
        summary["best"] = {"hp": best.config["hp"], "ise": best.metrics.get("ise")}
    elif cfg.evaluate_suites != "none" and not failed:
        summary["benchmark"] = _evaluate(cfg, sweep_dir, env_ids)
    atomic_write_json(sweep_dir / "sweep_summary.json", summary)
    print(json.dumps({k: v for k, v in summary.items() if k != "trials"}, indent=1, default=str)[:4000])
    if failed:
        raise InputError(f"{len(failed)} trial(s) failed after retries, e.g. {failed[0]['error']}; see {tune_dir}, then --resume")
    return sweep_dir


def _fit(cfg: Any, param_space: dict[str, Any], tune_config: dict[str, Any], sweep_dir: Path) -> tuple[Any, int, int, float]:
    """Ray up (embedded, or ``--address``'s cluster), the trials run (or resumed), Ray down: the result grid, the
    cluster's cores, the trials run at once and the wall time."""
    import ray
    from ray import tune

    ray.init(
        address=cfg.address or None,
        include_dashboard=False,
        ignore_reinit_error=True,
        log_to_driver=False,
        configure_logging=False,
    )
    try:
        cores = int(ray.cluster_resources().get("CPU", os.cpu_count() or 1))
        concurrent = cfg.max_concurrent or cores
        trainable = tune.with_resources(_trial, {"cpu": 1})
        if cfg.resume:
            tuner = tune.Tuner.restore(str(sweep_dir / "tune"), trainable=trainable, resume_unfinished=True, resume_errored=True)
        else:
            param_space["grid"] = not cfg.tune
            tuner = tune.Tuner(
                trainable,
                param_space=param_space,
                tune_config=tune.TuneConfig(max_concurrent_trials=concurrent, **tune_config),
                run_config=tune.RunConfig(
                    name="tune", storage_path=str(sweep_dir), failure_config=tune.FailureConfig(max_failures=2), verbose=0
                ),
            )
        start = time.perf_counter()
        grid = tuner.fit()
        return grid, cores, concurrent, time.perf_counter() - start
    finally:
        ray.shutdown()


def _evaluate(cfg: Any, sweep_dir: Path, env_ids: list[str]) -> dict[str, Any]:
    """Every trial's best policy on the suites (one batch per suite), aggregated over seeds; per-seed ISE too."""
    import numpy as np
    from scipy import stats

    from agents.benchmark.runner import BoardRow
    from agents.benchmark.scoring import run_benchmark

    a = cfg.algo
    rows = [BoardRow("adaptive-inverse", ("adaptive-inverse",))]
    for e in env_ids:  # the trials' run directories themselves (no string round trip: any path works)
        runs = sorted(sweep_dir.glob(f"{e.split('/')[-1]}__{a}__seed*"), key=lambda p: int(p.name.rsplit("seed", 1)[-1]))
        rows.append(BoardRow(f"{a}-{e.split('/')[-1]}", tuple(f"policy:{p}" for p in runs), learned=True))
    out = sweep_dir / "benchmark"
    board = run_benchmark(cfg.evaluate_suites, rows, out, batch=True, figures=True, verbose=False)
    records = json.loads((out / "metrics.json").read_text())
    per_seed: dict[str, dict[str, dict[str, float]]] = {}
    for r in records:
        if r["controller"] == "adaptive-inverse":
            continue
        seed = r["run_name"].rsplit("seed", 1)[-1]
        per_seed.setdefault(r["controller"], {}).setdefault(seed, {}).setdefault(r["suite"], []).append(r["ise_charged"])
    per_seed_iqm = {  # IQM: the mean of the middle 50 % (rliable's aggregate_iqm)
        c: {s: {suite: float(stats.trim_mean(np.array(v), 0.25)) for suite, v in d.items()} for s, d in seeds.items()}
        for c, seeds in per_seed.items()
    }
    return {"leaderboard": str(out / "leaderboard.md"), "wall_s": board["wall_s"], "per_seed_iqm_ise": per_seed_iqm,
            "iqm_ise": {c["label"]: {s: board["cells"][c["label"]][s]["ise"] for s in board["suites"]} for c in board["controllers"]}}  # fmt: skip
