"""Train SB3 PPO on an sj_gym env, then compare it with the paper's controller on the same episodes.

``python train.py`` (no arguments) is the project's main job: PPO on
``sj_gym/SyntheticJet-v0`` with the committed defaults (configs/ppo.yml), then an
evaluation against the adaptive inverse and the fixed inverse, printed as a table.

The run directory holds config.json (resolved config and hyperparameters), model.zip,
best_model.zip (EvalCallback), vecnormalize.pkl, checkpoints/, progress.csv,
evaluations.npz, learning_curve.csv (paper-scenario ISE against timesteps), the
comparison under eval/, and COMPLETE once everything is written. Ctrl-C saves a
checkpoint (so does SIGTERM, whatever signal disposition the process inherited; the exit status is
128 + the signal number); ``--resume`` continues from the newest readable one, keeping the timestep count.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import signal
import sys
import threading
import time
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from agents.cli import CLIError, arg, atomic_write_json, atomic_write_text, parse_config, run_cli

DEFAULT_HYPERPARAMS = str(Path(__file__).resolve().parent / "configs" / "ppo.yml")


@dataclass
class TrainConfig:
    """Train SB3 PPO (MlpPolicy) on a registered sj_gym env."""

    env_id: str = arg("sj_gym/SyntheticJet-v0", "registered sj_gym env id")
    seed: int = arg(0, "seed of everything (training envs seed+i, eval env seed+10000, torch, numpy)")
    total_timesteps: int = arg(0, "agent steps to train (0: the hyperparameter file's n_timesteps)")
    n_envs: int = arg(0, "parallel training envs (0: the hyperparameter file's n_envs)")
    env_kwargs: str = arg("{}", "JSON object of env keyword overrides (training and evaluation)")
    algo: str = arg("ppo", "ppo; residual-ppo (PPO correcting the adaptive inverse, agents/residual.py); "
                    "recurrent-ppo (sb3-contrib RecurrentPPO, an LSTM policy)")  # fmt: skip
    hyperparams: str = arg("", "YAML file in rl-baselines3-zoo's layout (env id -> settings; default: configs/<algo>.yml)")
    run_dir: str = arg("", "run directory (default: runs/<env>__<algo>__seed<seed>)")
    resume: bool = arg(False, "continue the run in --run-dir from its newest checkpoint")
    vec_env: str = arg("native", "training VecEnv: native (sj_gym's batched env), dummy (DummyVecEnv) or subproc (SubprocVecEnv)")
    eval_episodes: int = arg(1, "episodes per comparison controller after training (and per EvalCallback evaluation)")
    compare: bool = arg(True, "after training, evaluate PPO against adaptive-inverse and fixed-inverse")
    torch_threads: int = arg(1, "torch CPU threads (1 is as fast for small nets and leaves a core for the envs)")
    progress_bar: str = arg("auto", "SB3's progress bar: auto (when stderr is a terminal), true or false")
    seeds: str = arg("", "a sweep on Ray Tune: seeds as ranges and lists ('0-4', '0,2,7-9'), one trial per (env id, seed); "
                     "--env-id may then list several ids, comma-separated")  # fmt: skip
    sweep_dir: str = arg("", "sweep directory (default: runs/sweep__<env names>__seeds<seeds>); with --resume, continue it")
    max_concurrent: int = arg(0, "sweep: trials at a time (0: the machine's cores, each trial on 1 CPU and 1 torch thread)")
    address: str = arg("", "sweep: an existing Ray cluster ('auto' or host:port; default: start Ray embedded)")
    tune: int = arg(0, "hyperparameter search with N trials (Optuna searcher, ASHA early stopping on the evaluation ISE) "
                    "over the 'search_space' of the hyperparameter file's entry; writes best_hyperparams.yml")  # fmt: skip
    evaluate_suites: str = arg(
        "all", "sweep: benchmark suites to evaluate every trial's best policy on afterwards ('none' to skip)"
    )


def default_run_dir(cfg: TrainConfig) -> Path:
    return Path("runs") / f"{cfg.env_id.split('/')[-1]}__{cfg.algo}__seed{cfg.seed}"


def default_hyperparams(algo: str) -> str:
    return DEFAULT_HYPERPARAMS if algo == "ppo" else str(Path(DEFAULT_HYPERPARAMS).with_name(f"{algo}.yml"))


def build_vec_env(cfg: TrainConfig, env_kwargs: dict[str, Any], spec: Any, n_envs: int, seed: int, full_episode: bool) -> Any:
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from agents.ppo import make_training_env
    from sj_gym.model import JET_LAG_TAU

    def thunk(i: int) -> Any:
        lagged = not full_episode and i >= n_envs - spec.train_lagged_envs
        kw = {**env_kwargs, "actuator_lag": JET_LAG_TAU} if lagged else env_kwargs
        return lambda: Monitor(make_training_env(cfg.env_id, kw, spec, full_episode=full_episode))

    if cfg.vec_env not in ("dummy", "subproc", "native"):
        raise CLIError(f"--vec-env: expected dummy, subproc or native, got {cfg.vec_env!r}")
    # the native batched env shares one step map and has no per-env base controller: a residual policy or a mixed
    # lagged batch trains on DummyVecEnv instead
    if cfg.vec_env == "native" and not full_episode and spec.residual_bound == 0 and spec.train_lagged_envs == 0:
        venv = make_native_vec_env(cfg.env_id, env_kwargs, spec, n_envs)
        venv.seed(seed)
        return venv
    cls = SubprocVecEnv if (cfg.vec_env == "subproc" and not full_episode) else DummyVecEnv
    venv = cls([thunk(i) for i in range(n_envs)])
    venv.seed(seed)
    return venv


def make_native_vec_env(env_id: str, env_kwargs: dict[str, Any], spec: Any, n_envs: int) -> Any:
    """The batched env behind SB3's VecEnv API, with the training wrappers done in batch (sj_gym.sb3)."""
    import sj_gym
    from agents.ppo import action_center
    from sj_gym.sb3 import NativeVecEnv
    from sj_gym.vector import SyntheticJetVectorEnv

    scenario = sj_gym.with_overrides(sj_gym.ENV_IDS[env_id], **{**env_kwargs, **spec.train_env_kwargs})
    steps = max(1, round(spec.train_episode_seconds / scenario.dt))
    venv = SyntheticJetVectorEnv(n_envs, scenario=scenario, max_episode_steps=steps)
    return NativeVecEnv(
        venv,
        action_repeat=spec.action_repeat,
        termination_penalty=spec.termination_penalty,
        reward_scale=spec.reward_scale,
        action_center=action_center(venv, spec),
        action_scale=spec.action_scale,
        start_time_max=spec.train_start_time_max,
        obs_scale=spec.obs_scale,
    )


def train(cfg: TrainConfig, on_eval: Any = None, hp_overrides: dict[str, Any] | None = None) -> Path:
    """Train (or resume), write the run directory, optionally compare; return the run directory.

    ``on_eval(timesteps, ise)`` is called after each evaluation (a sweep reports it to Ray Tune);
    ``hp_overrides`` replace hyperparameters of the file's entry (a search trial's sample).
    """
    import torch
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback, EvalCallback
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecNormalize

    import sj_gym
    from agents.ppo import ALGOS, LearningCurve, algo_class, load_hyperparams
    from evaluate import parse_env_kwargs
    from sj_gym.suites import MAX_TRAIN_SEED

    if cfg.algo not in ALGOS:
        raise CLIError(f"--algo: expected one of {list(ALGOS)}, got {cfg.algo!r}")
    if not cfg.hyperparams:
        cfg = dataclasses.replace(cfg, hyperparams=default_hyperparams(cfg.algo))

    if not 0 <= cfg.seed < MAX_TRAIN_SEED:
        raise CLIError(f"--seed: expected an int in [0, {MAX_TRAIN_SEED}) (seeds above are the test suites'), got {cfg.seed}")
    if cfg.env_id not in sj_gym.ENV_IDS:
        raise CLIError(f"--env-id: expected one of {sorted(sj_gym.ENV_IDS)}, got {cfg.env_id!r}")
    env_kwargs = parse_env_kwargs(cfg.env_kwargs)
    sj_gym.with_overrides(sj_gym.ENV_IDS[cfg.env_id], **env_kwargs)  # fail fast on bad kwargs
    progress_bar = _progress_bar(cfg.progress_bar)
    run_dir = Path(cfg.run_dir) if cfg.run_dir else default_run_dir(cfg)
    spec = load_hyperparams(cfg.hyperparams, cfg.env_id)
    if hp_overrides:
        from agents.ppo import TrainingSpec

        spec = TrainingSpec.from_mapping({**spec.to_json(), **hp_overrides}, f"{cfg.hyperparams}[{cfg.env_id}] + search sample")
    if (spec.residual_bound > 0) != (cfg.algo == "residual-ppo"):
        raise CLIError(
            f"--algo {cfg.algo}: expected residual_bound {'> 0' if cfg.algo == 'residual-ppo' else '= 0'} in {cfg.hyperparams}"
            f"[{cfg.env_id}], got {spec.residual_bound}"
        )
    if (cfg.algo == "recurrent-ppo") != (spec.ppo.get("policy", "MlpPolicy") == "MlpLstmPolicy"):
        raise CLIError(f"--algo {cfg.algo}: expected policy {'MlpLstmPolicy' if cfg.algo == 'recurrent-ppo' else 'MlpPolicy'}")
    if cfg.total_timesteps < 0 or cfg.n_envs < 0:
        raise CLIError(f"--total-timesteps and --n-envs: expected >= 0, got {cfg.total_timesteps}, {cfg.n_envs}")
    if cfg.vec_env not in ("dummy", "subproc", "native"):
        raise CLIError(f"--vec-env: expected dummy, subproc or native, got {cfg.vec_env!r}")
    if cfg.torch_threads < 1:
        raise CLIError(f"--torch-threads: expected an int >= 1, got {cfg.torch_threads}")
    if cfg.eval_episodes < 1:
        raise CLIError(f"--eval-episodes: expected an int >= 1, got {cfg.eval_episodes}")
    spec = dataclasses.replace(
        spec,
        n_timesteps=cfg.total_timesteps or spec.n_timesteps,
        n_envs=cfg.n_envs or spec.n_envs,
    )
    spec.validate(f"{cfg.hyperparams}[{cfg.env_id}] with --n-envs {spec.n_envs}")
    checkpoints = run_dir / "checkpoints"
    resume_from: Path | None = None
    if cfg.resume:
        resume_from = newest_readable_checkpoint(checkpoints)
    elif (run_dir / "config.json").exists() and (
        (run_dir / "COMPLETE").exists()
        or (checkpoints.is_dir() and any(checkpoints.glob("*.zip")))
        or (run_dir / "model.zip").exists()
    ):
        raise CLIError(f"--run-dir: {run_dir} already holds a run; pass --resume to continue it or choose another directory")
    # (a run directory without any checkpoint is a run that failed at start-up: it is simply run again)
    from evaluate import ensure_writable

    try:
        ensure_writable(run_dir)
    except CLIError as exc:
        raise CLIError(str(exc).replace("--out", "--run-dir")) from None

    # ---- one seeding block
    set_random_seed(cfg.seed)
    torch.set_num_threads(cfg.torch_threads)

    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "COMPLETE").unlink(missing_ok=True)
    config = {
        **dataclasses.asdict(cfg),
        "run_dir": str(run_dir),
        "hyperparams_resolved": spec.to_json(),
        "sj_gym": sj_gym.__version__,
    }
    atomic_write_json(run_dir / "config.json", config)

    venv = build_vec_env(cfg, env_kwargs, spec, spec.n_envs, cfg.seed, full_episode=False)
    eval_env = build_vec_env(cfg, env_kwargs, spec, 1, cfg.seed + 10_000, full_episode=True)
    if spec.normalize:
        norm = {"gamma": spec.ppo.get("gamma", 0.99), **spec.normalize}
        stats_path = _checkpoint_stats(resume_from) if resume_from else None
        if stats_path is not None:
            venv = VecNormalize.load(str(stats_path), venv)
            venv.training = True
        else:
            venv = VecNormalize(venv, **norm)
        eval_env = VecNormalize(eval_env, training=False, norm_obs=bool(norm.get("norm_obs", True)), norm_reward=False)

    if resume_from is not None:
        model = algo_class(cfg.algo).load(resume_from, env=venv, device="cpu")
        done_before = model.num_timesteps
    else:
        Algo = algo_class(cfg.algo)
        model = Algo(spec.ppo.get("policy", "MlpPolicy"), venv, seed=cfg.seed, device="cpu", verbose=0, **spec.ppo_kwargs())
        done_before = 0
    model.set_logger(configure(str(run_dir), ["csv", "tensorboard"] if _has_tensorboard() else ["csv"]))

    n_envs = spec.n_envs
    # appends (a resumed run continues the same file); without a progress bar, one line per evaluation on stderr
    curve = LearningCurve(run_dir / "learning_curve.csv", log=not progress_bar, on_eval=on_eval)
    eval_cb = EvalCallback(
        eval_env,
        best_model_save_path=str(run_dir),
        log_path=str(run_dir),
        eval_freq=max(1, spec.eval_freq // n_envs),
        n_eval_episodes=cfg.eval_episodes,
        deterministic=True,
        callback_after_eval=curve,
        verbose=0,
    )
    ckpt_cb = CheckpointCallback(
        save_freq=max(1, spec.eval_freq // n_envs), save_path=str(checkpoints), name_prefix="ppo", save_vecnormalize=True
    )
    remaining = max(0, spec.n_timesteps - done_before)
    start = time.perf_counter()
    try:
        with checkpoint_on_signals():
            model.learn(
                total_timesteps=remaining,
                callback=CallbackList([ckpt_cb, eval_cb]),
                reset_num_timesteps=resume_from is None,
                progress_bar=progress_bar,
            )
    except KeyboardInterrupt as exc:
        path = checkpoints / f"ppo_{model.num_timesteps}_steps.zip"
        _save_model(model, path)
        if isinstance(model.get_env(), VecNormalize):
            model.get_env().save(str(checkpoints / f"ppo_vecnormalize_{model.num_timesteps}_steps.pkl"))
        signum = getattr(exc, "signum", signal.SIGINT)
        print(
            f"interrupted by {signal.Signals(signum).name} at {model.num_timesteps} steps; checkpoint {path}; "
            f"continue with --resume --run-dir {run_dir}",
            file=sys.stderr,
        )
        raise SystemExit(128 + signum) from None
    wall = time.perf_counter() - start
    _save_model(model, run_dir / "model.zip")
    if isinstance(model.get_env(), VecNormalize):
        model.get_env().save(str(run_dir / "vecnormalize.pkl"))
    if not (run_dir / "best_model.zip").exists():
        _save_model(model, run_dir / "best_model.zip")
    summary = {"num_timesteps": int(model.num_timesteps), "train_wall_s": wall, "agent_steps_per_s": remaining / max(wall, 1e-9)}
    atomic_write_json(run_dir / "train_summary.json", summary)
    print(
        f"trained {model.num_timesteps} agent steps in {wall:.1f} s ({summary['agent_steps_per_s']:.0f} steps/s); run dir {run_dir}"
    )
    venv.close()
    eval_env.close()

    if cfg.compare:
        from evaluate import EvalConfig, evaluate

        evaluate(
            EvalConfig(
                env_id=cfg.env_id,
                controllers=f"ppo:{run_dir},adaptive-inverse,fixed-inverse",
                episodes=cfg.eval_episodes,
                seed=cfg.seed + 20_000 if cfg.env_id.endswith("Randomized-v0") else 0,
                env_kwargs=cfg.env_kwargs,
                out=str(run_dir / "eval"),
            )
        )
    atomic_write_text(run_dir / "COMPLETE", time.strftime("%Y-%m-%dT%H:%M:%S\n"))
    return run_dir


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM during training: checkpoint, then exit with 128 + the signal number."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@contextlib.contextmanager
def checkpoint_on_signals() -> Iterator[None]:
    """Turn SIGINT and SIGTERM (what schedulers and Ray send) into :class:`Interrupted`, whatever disposition the
    process inherited (started in the background from a non-interactive shell, SIGINT arrives ignored)."""
    if threading.current_thread() is not threading.main_thread():  # signal handlers live in the main thread only
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise Interrupted(signum)

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def newest_readable_checkpoint(checkpoints: Path) -> Path:
    """The checkpoint with the most steps whose zip is intact; a truncated newer one is skipped, saying so."""
    zips = list(checkpoints.glob("ppo_*_steps.zip")) if checkpoints.is_dir() else []
    if not zips:
        raise CLIError(f"--resume: no checkpoint in {checkpoints}")
    for path in sorted(zips, key=_steps_of, reverse=True):
        try:
            with zipfile.ZipFile(path) as zf:
                bad = zf.testzip()
            if bad is None:
                return path
            reason = f"corrupt member {bad}"
        except (zipfile.BadZipFile, OSError) as exc:
            reason = str(exc)
        print(f"--resume: checkpoint {path.name} is unreadable ({reason}); falling back to the one before", file=sys.stderr)
    raise CLIError(f"--resume: no readable checkpoint in {checkpoints}")


def _steps_of(path: Path) -> int:
    try:
        return int(path.stem.split("_")[1])
    except (IndexError, ValueError):
        return -1


def _progress_bar(setting: str) -> bool:
    if setting not in ("auto", "true", "false"):
        raise CLIError(f"--progress-bar: expected auto, true or false, got {setting!r}")
    return sys.stderr.isatty() if setting == "auto" else setting == "true"


def _save_model(model: Any, path: Path) -> None:
    """SB3 save through a temporary file and a rename (atomic)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp.zip")
    model.save(str(tmp))
    os.replace(tmp, path)


def _checkpoint_stats(ckpt: Path) -> Path | None:
    steps = ckpt.stem.split("_")[-2]
    p = ckpt.parent / f"ppo_vecnormalize_{steps}_steps.pkl"
    return p if p.exists() else None


def _has_tensorboard() -> bool:
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        return False
    return True


def main(argv: list[str] | None = None) -> None:
    cfg = parse_config(TrainConfig, argv)
    if cfg.seeds or cfg.tune:
        from agents.sweep import sweep_main

        sweep_main(cfg)
    else:
        train(cfg)


if __name__ == "__main__":
    from agents.ppo import HyperparameterError  # noqa: F401 - a ValueError, reported by run_cli

    sys.exit(run_cli(main))
