"""Training a learned contender: one run directory, resumable, checkpointed on SIGINT/SIGTERM, locked while in use.

The run directory holds config.json (resolved config and hyperparameters), model.zip,
best_model.zip (the best on the validation episodes, :class:`agents.learning.callbacks.ValidationCallback`),
vecnormalize.pkl, checkpoints/, progress.csv, learning_curve.csv (mean validation ISE against timesteps), the
comparison under eval/, and COMPLETE once everything is written. Ctrl-C saves a
checkpoint (so does SIGTERM, whatever signal disposition the process inherited; the exit status is
128 + the signal number); ``resume`` continues from the newest readable one, keeping the timestep count.
Two processes never share a run directory (:mod:`agents.learning.rundir`).
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any

from agents.config import TrainConfig, parse_json_object, reject_inapplicable
from agents.errors import InputError
from agents.files import atomic_write_json, atomic_write_text, ensure_writable
from agents.learning.checkpoints import (
    CHECKPOINT_PREFIX,
    checkpoint_files,
    checkpoints_in,
    newest_readable_checkpoint,
    save_model,
    stats_of,
)
from agents.learning.hyperparams import TrainingSpec, default_hyperparams
from agents.learning.rundir import locked

SB3_ONLY = ("resume", "vec_env", "torch_threads", "progress_bar")  # what SB3's learn() takes and a trainer does not
# Algorithm.trainer -> the function that trains its runs in place of SB3's learn() (and the extra that installs it)
TRAINERS = {"jax": ("agents.learning.jax_ppo:train_runs", "jax")}


def default_run_dir(cfg: TrainConfig) -> Path:
    return Path("runs") / f"{cfg.env_id.split('/')[-1]}__{cfg.algo}__seed{cfg.seed}"


def train(cfg: TrainConfig, on_eval: Any = None, hp_overrides: dict[str, Any] | None = None) -> Path:
    """Train (or resume), write the run directory, optionally compare; return the run directory.

    ``on_eval(timesteps, ise)`` is called after each evaluation (a sweep reports it to Ray Tune);
    ``hp_overrides`` replace hyperparameters of the file's entry (a search trial's sample).
    """
    import sj_gym
    from agents.learning.algorithms import algorithm
    from agents.learning.envs import VEC_ENVS
    from agents.learning.hyperparams import load_hyperparams, override_hyperparams
    from sj_gym.suites import MAX_TRAIN_SEED

    algorithm(cfg.algo)  # an unknown --algo is the first error
    if not cfg.hyperparams:
        cfg = dataclasses.replace(cfg, hyperparams=default_hyperparams(cfg.algo))

    if not 0 <= cfg.seed < MAX_TRAIN_SEED:
        raise InputError(f"--seed: expected an int in [0, {MAX_TRAIN_SEED}) (seeds above are the test suites'), got {cfg.seed}")
    if cfg.env_id not in sj_gym.ENV_IDS:
        raise InputError(f"--env-id: expected one of {sorted(sj_gym.ENV_IDS)}, got {cfg.env_id!r}")
    env_kwargs = parse_json_object(cfg.env_kwargs)
    sj_gym.with_overrides(sj_gym.ENV_IDS[cfg.env_id], **env_kwargs)  # fail fast on bad kwargs
    progress_bar = _progress_bar(cfg.progress_bar)
    run_dir = Path(cfg.run_dir) if cfg.run_dir else default_run_dir(cfg)
    spec = load_hyperparams(cfg.hyperparams, cfg.env_id)
    source = f"{cfg.hyperparams}[{cfg.env_id}]"  # the file's entry, then --hp-overrides, then a search trial's sample
    overrides = parse_json_object(cfg.hp_overrides, "--hp-overrides")
    if overrides:
        source += " + --hp-overrides"
        spec = override_hyperparams(spec, overrides, source)
    spec = override_hyperparams(spec, hp_overrides or {}, f"{source} + search sample")
    if cfg.total_timesteps < 0 or cfg.n_envs < 0:
        raise InputError(f"--total-timesteps and --n-envs: expected >= 0, got {cfg.total_timesteps}, {cfg.n_envs}")
    if cfg.vec_env not in VEC_ENVS:
        raise InputError(f"--vec-env: expected one of {list(VEC_ENVS)}, got {cfg.vec_env!r}")
    if cfg.torch_threads < 0:
        raise InputError(f"--torch-threads: expected an int >= 0 (0: one per core), got {cfg.torch_threads}")
    if cfg.eval_episodes < 1:
        raise InputError(f"--eval-episodes: expected an int >= 1, got {cfg.eval_episodes}")
    spec = dataclasses.replace(
        spec,
        n_timesteps=cfg.total_timesteps or spec.n_timesteps,
        n_envs=cfg.n_envs or spec.n_envs,
    )
    spec.check_algo(cfg.algo, f"{cfg.hyperparams}[{cfg.env_id}]" + (f" with --n-envs {cfg.n_envs}" if cfg.n_envs else ""))
    if algorithm(cfg.algo).trainer:
        reject_inapplicable(cfg, SB3_ONLY, f"to --algo {cfg.algo} (it trains inside the env's JAX twin, not in SB3)")
    ensure_writable(run_dir, "--run-dir")
    with locked(run_dir, "--run-dir"):  # one process per run directory: a second one is refused here
        return _train_locked(cfg, spec, run_dir, env_kwargs, progress_bar, on_eval)


def _train_locked(
    cfg: TrainConfig, spec: Any, run_dir: Path, env_kwargs: dict[str, Any], progress_bar: bool, on_eval: Any
) -> Path:
    """:func:`train` once the run directory is this process's: claim it, seed, build, learn, save, compare."""
    import torch
    from stable_baselines3.common.utils import set_random_seed

    from agents.learning.algorithms import algorithm

    checkpoints = run_dir / "checkpoints"
    resume_from = _resume_point(cfg, run_dir)
    if algorithm(cfg.algo).trainer:
        train_vmapped(cfg, spec, env_kwargs, {cfg.seed: run_dir}, on_eval)
        return run_dir
    if resume_from is not None:
        _check_same_hyperparams(run_dir, spec)

    # ---- one seeding block
    set_random_seed(cfg.seed)
    torch.set_num_threads(cfg.torch_threads or os.cpu_count() or 1)

    _start_run(cfg, spec, run_dir)
    model, venv, done_before = _build_model(cfg, spec, env_kwargs, run_dir, resume_from)
    remaining = max(0, spec.n_timesteps - done_before)
    wall = _learn(model, cfg, spec, env_kwargs, run_dir, checkpoints, remaining, resume_from is None, progress_bar, on_eval)
    save_model(model, run_dir / "model.zip")
    if isinstance(model.get_env(), _vec_normalize()):
        model.get_env().save(str(run_dir / "vecnormalize.pkl"))
    if not (run_dir / "best_model.zip").exists():
        save_model(model, run_dir / "best_model.zip")
    summary = {"num_timesteps": int(model.num_timesteps), "train_wall_s": wall, "agent_steps_per_s": remaining / max(wall, 1e-9)}
    atomic_write_json(run_dir / "train_summary.json", summary)
    print(
        f"trained {model.num_timesteps} agent steps in {wall:.1f} s ({summary['agent_steps_per_s']:.0f} steps/s); run dir {run_dir}"
    )
    venv.close()
    if cfg.compare:
        _compare(cfg, run_dir)
    atomic_write_text(run_dir / "COMPLETE", time.strftime("%Y-%m-%dT%H:%M:%S\n"))
    return run_dir


def _start_run(cfg: TrainConfig, spec: Any, run_dir: Path) -> None:
    """The run directory claimed: not COMPLETE, its config.json (resolved config and hyperparameters, the commit) and
    numeric_env.json (what the run's bits depend on)."""
    import sj_gym
    from agents import provenance
    from sj_gym.numeric_env import numeric_environment

    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "COMPLETE").unlink(missing_ok=True)
    config = {
        **dataclasses.asdict(cfg),
        "run_dir": str(run_dir),
        "hyperparams_resolved": spec.to_json(),
        "sj_gym": sj_gym.__version__,
        "commit": provenance.commit(),  # the code this run trained with (+dirty: with uncommitted changes)
    }
    atomic_write_json(run_dir / "config.json", config)
    atomic_write_json(run_dir / "numeric_env.json", numeric_environment())


def train_vmapped(cfg: TrainConfig, spec: Any, env_kwargs: dict[str, Any], runs: dict[int, Path], on_eval: Any = None) -> None:
    """Runs of an algorithm with its own ``trainer`` (``jax-ppo``): each seed's run directory claimed, the seeds trained
    together (one vmapped program), then each compared and marked COMPLETE."""
    import importlib

    from agents.learning.algorithms import algorithm

    target, extra = TRAINERS[algorithm(cfg.algo).trainer]
    module, _, name = target.partition(":")
    try:
        trainer = getattr(importlib.import_module(module), name)
    except ImportError as exc:
        raise ImportError(f'--algo {cfg.algo} needs {exc.name}: pip install -e ".[{extra}]"') from None
    for seed, run_dir in runs.items():
        _start_run(dataclasses.replace(cfg, seed=seed, run_dir=str(run_dir)), spec, run_dir)
    summaries = trainer(spec, cfg.env_id, env_kwargs, runs, log=cfg.progress_bar != "true", on_eval=on_eval)
    for seed, run_dir in runs.items():
        s = summaries[seed]
        print(f"trained {s['num_timesteps']} agent steps in {s['train_wall_s']:.1f} s ({s['agent_steps_per_s']:.0f} "
              f"steps/s per seed, {s['seeds_vmapped']} seeds vmapped; compile {s['compile_s']:.1f} s, validation "
              f"{s['validation_s']:.1f} s; {s['device']}); run dir {run_dir}")  # fmt: skip
        if cfg.compare:
            _compare(dataclasses.replace(cfg, seed=seed), run_dir)
        atomic_write_text(run_dir / "COMPLETE", time.strftime("%Y-%m-%dT%H:%M:%S\n"))


def _vec_normalize() -> type:
    from stable_baselines3.common.vec_env import VecNormalize

    return VecNormalize


def _resume_point(cfg: TrainConfig, run_dir: Path) -> Path | None:
    """The checkpoint to continue (``--resume``), or None for a fresh run; a directory that already holds a run is an
    error (a directory without any checkpoint is a run that failed at start-up: it is simply run again)."""
    checkpoints = run_dir / "checkpoints"
    if cfg.resume:
        return newest_readable_checkpoint(checkpoints)
    if (run_dir / "config.json").exists() and (
        (run_dir / "COMPLETE").exists() or checkpoints_in(checkpoints) or (run_dir / "model.zip").exists()
    ):
        raise InputError(f"--run-dir: {run_dir} already holds a run; pass --resume to continue it or choose another directory")
    return None


def _check_same_hyperparams(run_dir: Path, spec: Any) -> None:
    """A resumed run continues with the hyperparameters it started with (only ``n_timesteps`` may grow): the same
    ``--hyperparams``, ``--hp-overrides`` and ``--n-envs``, else the run would mix two trainings."""
    config = run_dir / "config.json"
    started = json.loads(config.read_text()).get("hyperparams_resolved", {})
    started = json.loads(json.dumps(TrainingSpec.from_mapping(started, str(config)).to_json()))  # in today's keys
    now = json.loads(json.dumps(spec.to_json()))
    changed = sorted(k for k in set(started) | set(now) if k != "n_timesteps" and started.get(k) != now.get(k))
    if changed:
        diff = ", ".join(f"{k} {started.get(k)!r} (now {now.get(k)!r})" for k in changed)
        raise InputError(f"--resume: {run_dir} started with other hyperparameters: {diff}; expected the run's own "
                       "--hyperparams, --hp-overrides and --n-envs")  # fmt: skip


def _build_model(
    cfg: TrainConfig, spec: Any, env_kwargs: dict[str, Any], run_dir: Path, resume_from: Path | None
) -> tuple[Any, Any, int]:
    """The training envs (normalized as the file says, with a resumed run's statistics) and the learner, fresh or
    loaded from ``resume_from``; with the agent steps already done."""
    from stable_baselines3.common.logger import configure

    from agents.learning.algorithms import algorithm
    from agents.learning.envs import build_vec_env

    VecNormalize = _vec_normalize()
    venv = build_vec_env(cfg.env_id, env_kwargs, spec, spec.n_envs, cfg.seed, full_episode=False, vec_env=cfg.vec_env)
    if spec.normalize:
        stats_path = stats_of(resume_from) if resume_from else None
        if stats_path is not None:
            venv = VecNormalize.load(str(stats_path), venv)
            venv.training = True
        else:
            venv = VecNormalize(venv, **{"gamma": spec.learner.get("gamma", 0.99), **spec.normalize})
    learner = algorithm(cfg.algo).learner_class()
    if resume_from is not None:
        model = learner.load(resume_from, env=venv, device="cpu")
    else:
        model = learner(
            spec.learner.get("policy", "MlpPolicy"), venv, seed=cfg.seed, device="cpu", verbose=0, **spec.learner_kwargs(cfg.algo)
        )
    model.set_logger(configure(str(run_dir), ["csv", "tensorboard"] if _has_tensorboard() else ["csv"]))
    return model, venv, model.num_timesteps if resume_from is not None else 0


def _learn(model: Any, cfg: TrainConfig, spec: Any, env_kwargs: dict[str, Any], run_dir: Path, checkpoints: Path,
           remaining: int, fresh: bool, progress_bar: bool, on_eval: Any) -> float:  # fmt: skip
    """``model.learn`` with model selection on the validation episodes and checkpoints every ``eval_freq`` agent
    steps; SIGINT or SIGTERM checkpoints and exits 128 + the signal. Returns the wall seconds."""
    from stable_baselines3.common.callbacks import CallbackList

    import sj_gym
    from agents.learning.callbacks import Checkpoints, ValidationCallback
    from agents.learning.signals import checkpoint_on_signals

    every = max(1, spec.eval_freq // spec.n_envs)
    train_prior = sj_gym.with_overrides(sj_gym.ENV_IDS[cfg.env_id], **{**env_kwargs, **spec.train_env_kwargs}).prior
    dual = None
    if spec.budget > 0:
        from agents.learning.budget import dual_ascent_callback

        dual = dual_ascent_callback(spec.budget, spec.lagrange_lr, spec.lagrange_measure)
    eval_cb = ValidationCallback(spec, train_prior, env_kwargs, run_dir, every, log=not progress_bar, on_eval=on_eval,
                                 on_ratios=None if dual is None else dual.validation_step)  # fmt: skip
    ckpt_cb = Checkpoints(save_freq=every, save_path=str(checkpoints), name_prefix=CHECKPOINT_PREFIX, save_vecnormalize=True)
    callbacks = [ckpt_cb, eval_cb] if dual is None else [dual, eval_cb, ckpt_cb]  # a checkpoint after the dual step
    start = time.perf_counter()
    try:
        with checkpoint_on_signals():
            model.learn(
                total_timesteps=remaining,
                callback=CallbackList(callbacks),
                reset_num_timesteps=fresh,
                progress_bar=progress_bar,
            )
    except KeyboardInterrupt as exc:
        path, stats = checkpoint_files(checkpoints, model.num_timesteps)
        save_model(model, path)
        if isinstance(model.get_env(), _vec_normalize()):
            model.get_env().save(str(stats))
        signum = getattr(exc, "signum", signal.SIGINT)
        print(
            f"interrupted by {signal.Signals(signum).name} at {model.num_timesteps} steps; checkpoint {path}; "
            f"continue with --resume --run-dir {run_dir}",
            file=sys.stderr,
        )
        raise SystemExit(128 + signum) from None
    return time.perf_counter() - start


def _compare(cfg: TrainConfig, run_dir: Path) -> None:
    """The trained policy against the paper's controller and the fixed inverse on the same seeded episodes."""
    from agents.benchmark.evaluation import evaluate
    from agents.config import EvalConfig

    evaluate(
        EvalConfig(
            env_id=cfg.env_id,
            controllers=f'"policy:{run_dir}",adaptive-inverse,fixed-inverse',
            episodes=cfg.eval_episodes,
            seed=cfg.seed + 20_000 if cfg.env_id.endswith("Randomized-v0") else 0,
            env_kwargs=cfg.env_kwargs,
            out=str(run_dir / "eval"),
        )
    )


def _progress_bar(setting: str) -> bool:
    if setting not in ("auto", "true", "false"):
        raise InputError(f"--progress-bar: expected auto, true or false, got {setting!r}")
    return sys.stderr.isatty() if setting == "auto" else setting == "true"


def _has_tensorboard() -> bool:
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        return False
    return True
