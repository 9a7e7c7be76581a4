"""Time to quality of every learned contender, beside the limit a learner could reach on this machine.

**Quality** of a contender: the median validation ISE of its own committed selected models (``policies/``, as checked
out: the bar is what the committed row reached), or the adaptive inverse's on the same validation episodes where that
is lower (a learned row must beat the paper's controller); ``ppo-paper`` also has to fly the paper scenario (seed 0)
at ISE <= 0.03 and below the adaptive inverse's (issue 28). ``--reuse-limits`` recomputes the bar and the seeds'
times from the committed files and keeps the committed limit probe's rates (each row names where they were timed).

**Time to quality**, per committed seed: the wall seconds at which its learning curve (validation ISE every
``eval_freq`` agent steps, ``learning_curve.csv``) first reaches the bar, and the whole training's wall and agent
steps/s (``train_summary.json``), read from the committed folders (``--train``: retrain the seeds here instead, each
as ``python train.py`` trains it, one process at a time, timed whole).

**Limit probe**, per contender: its committed learner, network and batch sizes on its training envs, timed in parts
(one process, one torch thread per core, ``--torch-threads 0``):

* ``collect``: agent steps/s of rollout collection alone (the policy's forward pass and the batched env);
* ``update``: agent steps/s if the learner's own update (SB3's ``train()``) were the only cost (and, on-policy, the
  same with one torch thread: ``--torch-threads 1``, train.py's default);
* ``network``: the same for a bare loop of the network's forward, backward and Adam step at the training's batch
  size (no SB3 bookkeeping): what no SB3 learner with this network and these batches can beat on this CPU.

Usage: python benchmarks/bench_time_to_quality.py [--contenders ppo-paper,...] [--train --seeds 0-9]
Results: benchmarks/results/time_to_quality.json (``--train``: runs under runs/time_to_quality/<contender>/seed<s>).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import _common
import numpy as np

from agents.learning.contenders import CONTENDERS, Contender, contender

MEASURES = [
    "agents/learning/training.py",
    "agents/learning/callbacks.py",
    "agents/learning/vec_env.py",
    "agents/learning/pipeline.py",
    "configs",
]  # the paths this benchmark measures: its result is stale once one changes

ROOT = Path(__file__).resolve().parents[1]
QUALITY = "the committed folders at HEAD"  # whose selected models' median validation ISE is each contender's bar
PAPER_ISE_MAX = 0.03  # issue 28's bar for the default's paper-scenario ISE


def committed_quality(c: Contender) -> float:
    """Median over the contender's committed seeds (``policies/``, as checked out) of the selected model's validation
    ISE (its learning curve's min): the quality its own committed models reached."""
    best = []
    for s in range(c.seeds):
        curve = np.atleast_1d(np.genfromtxt(ROOT / c.policy_dir(s) / "learning_curve.csv", delimiter=",", names=True))
        best.append(float(curve["ise"].min()))
    return float(statistics.median(best))


def paper_controller_validation_ise() -> float:
    """The adaptive inverse's mean ISE on the validation episodes model selection flies (``ValidationCallback``'s)."""
    from agents.benchmark.gain_search import fly
    from sj_gym.suites import N_VALIDATION

    return float(
        fly(None, N_VALIDATION, ("unknown-jets",))["unknown-jets"]["ise"].mean()
    )  # the clean condition: validation_suite's episodes


def train_seed(c: Contender, seed: int, out: Path, target: float) -> dict[str, Any]:
    """One seed as ``python train.py`` trains it (comparison off), timed whole; its curve's crossing of ``target``."""
    from agents.learning.export import export_policy

    run = out / c.label / f"seed{seed}"
    if run.exists():
        import shutil

        shutil.rmtree(run)
    cmd = [sys.executable, "train.py", "--algo", c.algo, "--hyperparams", c.hyperparams, "--env-id", c.env_id,
           "--seed", str(seed), "--run-dir", str(run), "--compare", "false", "--progress-bar", "false"]  # fmt: skip
    start = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, check=True)
    process_wall = time.perf_counter() - start
    folder = run / c.policy_dir(seed).name  # a committed folder's name: the loader finds <EnvName>.zip by it
    paper_ise = json.loads((export_policy(run, folder) / "paper_ise.json").read_text())["ise"]
    return {
        "seed": seed,
        "process_wall_s": process_wall,
        **_training_record(run, target),
        "paper_ise": paper_ise,
        "run_dir": str(run.relative_to(ROOT) if run.is_relative_to(ROOT) else run),
    }


def limit_probe(c: Contender, rounds: int = 3) -> dict[str, float | None]:
    """Agent steps/s of collection alone, of the learner's update alone, and of a bare update of the same network."""
    import torch

    from agents.learning.algorithms import algorithm
    from agents.learning.envs import build_vec_env
    from agents.learning.hyperparams import load_hyperparams

    threads = os.cpu_count() or 1  # train.py --torch-threads 0 (one per core); 1, the default, is measured beside it
    torch.set_num_threads(threads)
    spec = load_hyperparams(ROOT / c.hyperparams, c.env_id)
    venv = build_vec_env(c.env_id, {}, spec, spec.n_envs, 0, full_episode=False)
    model = algorithm(c.algo).learner_class()(
        spec.learner.get("policy", "MlpPolicy"), venv, seed=0, device="cpu", **spec.learner_kwargs(c.algo)
    )
    batch = spec.learner.get("batch_size", 64)
    if spec.off_policy:
        return _off_policy_probe(model, spec, batch, rounds)
    n_steps, n_epochs = spec.learner.get("n_steps", 2048), spec.learner.get("n_epochs", 10)
    rollout = n_steps * spec.n_envs
    model.learn(rollout)  # one rollout and update: compiles the kernel, fills the buffer
    callback = model._init_callback(None)
    collect, update, update_1 = [], [], []
    for _ in range(rounds):
        t = time.perf_counter()
        model.collect_rollouts(model.env, callback, model.rollout_buffer, n_rollout_steps=n_steps)
        collect.append(rollout / (time.perf_counter() - t))
        for n, rates in ((threads, update), (1, update_1)):  # one per core, and train.py's default one
            torch.set_num_threads(n)
            t = time.perf_counter()
            model.train()
            rates.append(rollout / (time.perf_counter() - t))
        torch.set_num_threads(threads)
    return {
        "threads": threads,
        "collect_steps_per_s": float(np.median(collect)),
        "update_steps_per_s": float(np.median(update)),
        "update_steps_per_s_1_thread": float(np.median(update_1)),
        "network_steps_per_s": _bare_on_policy(model, batch, rollout, n_epochs, rounds),
    }


def minibatch_cost(c: Contender, sizes: tuple[int, ...] = (256, 1024, 4096), rounds: int = 3) -> dict[str, float]:
    """Milliseconds per minibatch of the contender's PPO update (SB3's ``train()``, one epoch over a 64 x 64 rollout)
    at each minibatch size: whether the update's cost follows the rows or the number of gradient steps."""
    import torch

    from agents.learning.algorithms import algorithm
    from agents.learning.envs import build_vec_env
    from agents.learning.hyperparams import load_hyperparams, override_hyperparams

    torch.set_num_threads(os.cpu_count() or 1)
    spec = load_hyperparams(ROOT / c.hyperparams, c.env_id)
    spec = override_hyperparams(spec, {"n_envs": 64, "n_steps": 64, "n_epochs": 1}, "probe")
    venv = build_vec_env(c.env_id, {}, spec, spec.n_envs, 0, full_episode=False)
    model = algorithm(c.algo).learner_class()(
        spec.learner.get("policy", "MlpPolicy"), venv, seed=0, device="cpu", **spec.learner_kwargs(c.algo)
    )
    model.learn(64 * 64)
    out = {}
    for size in sizes:
        model.batch_size = size
        times = []
        for _ in range(rounds):
            t = time.perf_counter()
            model.train()
            times.append((time.perf_counter() - t) / (64 * 64 // size))
        out[str(size)] = 1e3 * float(np.median(times))
    return out


def _bare_on_policy(model: Any, batch: int, rollout: int, n_epochs: int, rounds: int) -> float | None:
    """The policy's evaluate_actions, the PPO loss's parts, backward and Adam at ``batch`` rows: agent steps/s when a
    rollout of ``rollout`` samples passes ``n_epochs`` times."""
    import torch

    policy = model.policy
    obs = torch.as_tensor(model.rollout_buffer.observations.reshape(-1, *model.observation_space.shape)[:batch])
    act = torch.as_tensor(model.rollout_buffer.actions.reshape(-1, model.action_space.shape[0])[:batch])
    if getattr(policy, "lstm_actor", None) is not None:
        return None  # RecurrentPPO's update is sequence-shaped: its learner's own update is the probe
    n = max(1, rollout // batch)
    rates = []
    for _ in range(rounds):
        t = time.perf_counter()
        for _ in range(n):
            values, logp, entropy = policy.evaluate_actions(obs, act)
            loss = -logp.mean() + values.pow(2).mean()
            policy.optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(policy.parameters(), 0.5)
            policy.optimizer.step()
        rates.append(n * batch / (time.perf_counter() - t) / n_epochs)
    return float(np.median(rates))


def _off_policy_probe(model: Any, spec: Any, batch: int, rounds: int) -> dict[str, float | None]:
    """SAC/TQC: collection alone (no gradient steps), SB3's ``train`` and a bare critic + actor step, as agent steps/s
    at the configured gradient steps per agent step."""
    import torch

    kw = spec.learner
    steps_per_update = spec.n_envs * kw.get("train_freq", 1) / max(1, kw.get("gradient_steps", 1))
    model.learn(kw.get("learning_starts", 100) + 2 * spec.n_envs)  # fills the buffer past learning_starts
    collect, update = [], []
    for _ in range(rounds):
        n = 200
        t = time.perf_counter()
        model.learning_starts = 10**12  # collect without gradient steps
        model.learn(n * spec.n_envs, reset_num_timesteps=False)
        collect.append(n * spec.n_envs / (time.perf_counter() - t))
        t = time.perf_counter()
        model.train(gradient_steps=n, batch_size=batch)
        update.append(n * steps_per_update / (time.perf_counter() - t))
    return {
        "threads": torch.get_num_threads(),
        "collect_steps_per_s": float(np.median(collect)),
        "update_steps_per_s": float(np.median(update)),
        "update_steps_per_s_1_thread": None,
        "network_steps_per_s": None,  # SB3's off-policy train() is the bare critic + actor step already
    }


def _training_record(folder: Path, target: float) -> dict[str, Any]:
    """A run's training summary and its learning curve's first crossing of ``target`` (a run dir or a policy folder)."""
    summary = json.loads((folder / "train_summary.json").read_text())
    curve = np.atleast_1d(np.genfromtxt(folder / "learning_curve.csv", delimiter=",", names=True))
    reached = curve[curve["ise"] <= target]
    return {
        "train_wall_s": summary["train_wall_s"],
        "agent_steps": summary["num_timesteps"],
        "agent_steps_per_s": summary["agent_steps_per_s"],
        "selected_validation_ise": float(curve["ise"].min()),
        "wall_to_quality_s": float(reached["wall_s"][0]) if len(reached) else None,
        "steps_to_quality": int(reached["timesteps"][0]) if len(reached) else None,
    }


def committed_seed(folder: Path, target: float) -> dict[str, Any]:
    """A committed seed's time to quality, from its folder (learning curve, training summary, paper ISE)."""
    config = json.loads((folder / "config.json").read_text())
    return {
        "seed": config["seed"],
        "folder": folder.relative_to(ROOT).as_posix(),
        "torch_threads": config.get("torch_threads"),
        **_training_record(folder, target),
        "paper_ise": json.loads((folder / "paper_ise.json").read_text())["ise"],
    }


def _seeds(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--contenders", default=",".join(CONTENDERS), help="comma-separated labels")
    p.add_argument("--train", action="store_true", help="retrain the seeds here (else: the committed folders' curves)")
    p.add_argument("--seeds", default="0", help="with --train: the training seeds, N or LO-HI")
    p.add_argument("--out", default="runs/time_to_quality", help="with --train: where the runs go")
    p.add_argument(
        "--reuse-limits", action="store_true", help="keep the committed limit probe's rates (the bar alone is recomputed)"
    )
    args = p.parse_args()
    if not args.train and args.seeds != "0":
        p.error("--seeds applies to --train only (without it every committed seed is read)")
    if args.reuse_limits and args.train:
        p.error("--reuse-limits applies without --train only (a retraining times its own seeds)")
    name = "time_to_quality" + ("_retrained" if args.train else "")
    results = {}
    paper_ise = paper_controller_validation_ise()
    for label in args.contenders.split(","):
        c = contender(label.strip())
        own = committed_quality(c)
        target = min(own, paper_ise)
        row: dict[str, Any] = {"algo": c.algo, "hyperparams": c.hyperparams, "env_id": c.env_id, "quality_ise": target,
                               "committed_median_ise": own, "adaptive_inverse_validation_ise": paper_ise}  # fmt: skip
        if args.reuse_limits:  # the bar moved, the learners did not: the committed probe's rates, with where they were timed
            old = json.loads((ROOT / "docs" / "data" / f"bench_{name}.json").read_text())
            kept = old["contenders"][c.label]
            row["limit"] = kept["limit"]
            row["limit_measured"] = kept.get("limit_measured") or {"machine": old["machine"], "commit": old.get("commit")}
            if "minibatch_ms" in kept:
                row["minibatch_ms"] = kept["minibatch_ms"]
        else:
            row["limit"] = limit_probe(c)
            row["limit_measured"] = {"machine": _common.machine(), "commit": _common.commit()}
            if c.algo == "ppo" and label.strip() == "ppo-paper":
                row["minibatch_ms"] = minibatch_cost(c)
        if args.train:
            row["seeds"] = [train_seed(c, s, (ROOT / args.out).resolve(), target) for s in _seeds(args.seeds)]
        else:
            row["seeds"] = [committed_seed(ROOT / c.policy_dir(s), target) for s in range(c.seeds)]
        row["summary"] = _summary(row["seeds"], c.label)
        results[c.label] = row
        print(_common.dump({c.label: {k: row[k] for k in ("quality_ise", "limit", "summary")}}), flush=True)
    if args.train:  # one contender retrained at a time: the others' retrained records stay
        results = with_earlier(name, results)
    print(_common.save(name, {"quality": QUALITY, "paper_ise_max": PAPER_ISE_MAX, "contenders": results}))


def with_earlier(name: str, results: dict[str, Any]) -> dict[str, Any]:
    """``results`` over the earlier result's contenders: this run's contenders replace theirs, the rest stay."""
    return {**_earlier(name), **results}


def _earlier(name: str) -> dict[str, Any]:
    """The contenders of an earlier result of ``name`` (its run's, else its committed copy), against the same quality."""
    for path in (_common.RESULTS / f"{name}.json", ROOT / "docs" / "data" / f"bench_{name}.json"):
        if path.exists():
            earlier = json.loads(path.read_text())
            return earlier["contenders"] if earlier.get("quality") == QUALITY else {}
    return {}


def _summary(seeds: list[dict[str, Any]], label: str) -> dict[str, Any]:
    """Seeds at quality (ppo-paper: and at its paper ISE bar), and the spread of the walls and rates."""
    ok = [s["wall_to_quality_s"] is not None and (label != "ppo-paper" or s["paper_ise"] <= PAPER_ISE_MAX) for s in seeds]
    walls = [s["wall_to_quality_s"] for s in seeds if s["wall_to_quality_s"] is not None]
    return {
        "seeds_at_quality": int(sum(ok)),
        "n_seeds": len(seeds),
        "wall_to_quality_s": [min(walls), float(np.median(walls)), max(walls)] if walls else None,
        "train_wall_s": [min(s["train_wall_s"] for s in seeds), max(s["train_wall_s"] for s in seeds)],
        "agent_steps_per_s_median": float(np.median([s["agent_steps_per_s"] for s in seeds])),
    }


if __name__ == "__main__":
    main()
