"""PPO compiled with the env's JAX twin (``train.py --algo jax-ppo``) beside SB3's PPO on ``ppo-paper``'s task
(configs/ppo.yml on SyntheticJet-v0, seed 0), measured in one run on this machine, one training at a time, each
``python train.py`` as a user runs it:

* **rate**: agent steps/s of training alone (no validations: ``eval_freq`` past the run; jax-ppo's compile apart),
  SB3 at train.py's one torch thread and at one per core, jax-ppo alone and ten seeds vmapped in one process;
* **compile**: jax-ppo's compile seconds with an empty persistent cache and again with the cache the first run filled;
* **quality**: the committed ``ppo-paper`` bar (the median over its committed seeds of the selected validation ISE,
  as benchmarks/bench_time_to_quality.py) and the training seconds at which jax-ppo's validation ISE (every
  ``eval_freq``, as its SB3 twin validates) first reaches it: a run here, and each committed jax-ppo seed's curve;
* **the ceiling**: the jax-ppo update alone (PPO's epochs on one rollout) and its collection alone, compiled, in
  agent steps/s: what no rate of this recipe can pass on this CPU.

Usage: python benchmarks/bench_jax_ppo.py   (runs under runs/bench_jax_ppo/)
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import _common
import numpy as np

MEASURES = [
    "agents/learning/jax_ppo.py",
    "agents/learning/training.py",
    "agents/learning/vec_env.py",
    "agents/learning/pipeline.py",
    "sj_gym/functional.py",
    "configs/ppo.yml",
]  # the paths this benchmark measures: its result is stale once one changes

ROOT = Path(__file__).resolve().parents[1]
ENV_ID = "sj_gym/SyntheticJet-v0"
NO_VALIDATION = json.dumps({"eval_freq": 10**9})
QUALITY_S = 5.0  # issue 47: the committed ppo-paper quality within this many seconds of training
RATE_RATIO = 10.0  # ... at this many times ppo-paper's SB3 agent steps/s


def _train(args: list[str], out: Path, cache: Path) -> dict[str, Any]:
    """``python train.py ARGS`` (one process, timed whole); its train_summary.json (each seed's) and curve."""
    env = {**os.environ, "SJ_GYM_JAX_CACHE": str(cache)}
    t0 = time.perf_counter()
    subprocess.run([sys.executable, str(ROOT / "train.py"), *args, "--compare", "false"], check=True, cwd=ROOT, env=env)
    wall = time.perf_counter() - t0
    runs = sorted(out.glob("*__seed*")) if (out / "sweep_summary.json").exists() else [out]
    summaries = [json.loads((r / "train_summary.json").read_text()) for r in runs]
    curves = [_curve(r / "learning_curve.csv") for r in runs]
    return {"process_wall_s": wall, "summaries": summaries, "curves": curves}


def _curve(path: Path) -> list[dict[str, float]]:
    """A learning curve's rows as numbers (none for a missing file): the reader training itself resumes with."""
    from agents.learning.callbacks import LearningCurve

    return LearningCurve(path).rows()


def first_reaching(curve: list[dict[str, float]], bar: float) -> dict[str, float] | None:
    """The first evaluation at or below ``bar`` (its steps, training seconds and ISE), or None."""
    return next(({"timesteps": r["timesteps"], "wall_s": r["wall_s"], "ise": r["ise"]} for r in curve if r["ise"] <= bar), None)


def committed_bar() -> float:
    """The median over ppo-paper's committed seeds of the selected model's validation ISE (its curve's min)."""
    from agents.learning.contenders import contender

    c = contender("ppo-paper")
    return float(
        np.median(
            [min(r["ise"] for r in _curve(c.policy_dir(s, ROOT / "policies") / "learning_curve.csv")) for s in range(c.seeds)]
        )
    )


def committed_jax_seeds(bar: float) -> list[dict[str, Any]]:
    """Each committed jax-ppo seed: its selected validation ISE and when its curve first reached ``bar``."""
    from agents.learning.contenders import contender

    c, out = contender("jax-ppo"), []
    for s in range(c.seeds):
        folder = c.policy_dir(s, ROOT / "policies")
        if not (folder / "learning_curve.csv").is_file():
            continue
        curve, summary = _curve(folder / "learning_curve.csv"), json.loads((folder / "train_summary.json").read_text())
        out.append({"seed": s, "selected_validation_ise": min(r["ise"] for r in curve), "reached": first_reaching(curve, bar),
                    "agent_steps_per_s": summary["agent_steps_per_s"], "train_wall_s": summary["train_wall_s"]})  # fmt: skip
    return out


def ceiling(reps: int = 20) -> dict[str, float]:
    """The compiled update alone and the compiled collection alone of jax-ppo's recipe, agent steps/s (seed 0)."""
    import jax
    import jax.numpy as jnp

    from agents.learning import jax_ppo
    from agents.learning.hyperparams import load_hyperparams

    spec = load_hyperparams(ROOT / "configs" / "ppo.yml", ENV_ID)
    hp = jax_ppo.hyper_of(spec, "configs/ppo.yml")
    with jax.enable_x64(True):
        task = jax_ppo.task_of(spec, ENV_ID, {})
        r = jax_ppo.start(task, hp, 0)
        collect = jax.jit(
            lambda r: jax.lax.scan(jax_ppo.make_collect(task, hp), (r.net, r.env, r.obs, r.ret, r.rms, r.key), None, hp.n_steps)
        )
        (_, _, obs, *_), traj = collect(r)
        last = jax_ppo.policy(r.net, obs)[1]
        learn = jax.jit(lambda net, opt, traj: jax_ppo.learn(hp, net, opt, traj, last, jnp.asarray(0), jax.random.key(1))[0])

        def rate(f: Any, *a: Any) -> float:
            jax.block_until_ready(f(*a))
            t0 = time.perf_counter()
            for _ in range(reps):
                jax.block_until_ready(f(*a))
            return reps * hp.rollout / (time.perf_counter() - t0)

        return {"update_steps_per_s": rate(learn, r.net, r.opt, traj), "collect_steps_per_s": rate(collect, r),
                "device": str(jax.devices()[0]), "n_epochs": hp.n_epochs, "rollout": hp.rollout,
                "batch_size": hp.batch_size}  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--seeds", type=int, default=10, help="seeds vmapped in one process")
    args = _common.parse_args(p)
    work = ROOT / "runs" / "bench_jax_ppo"
    shutil.rmtree(work, ignore_errors=True)
    cache = work / "jax_cache"
    common = ["--env-id", ENV_ID, "--hyperparams", "configs/ppo.yml", "--seed", "0"]
    runs = {
        "sb3": _train([*common, "--algo", "ppo", "--hp-overrides", NO_VALIDATION, "--run-dir", str(work / "sb3")], work / "sb3", cache),
        "sb3_all_cores": _train([*common, "--algo", "ppo", "--hp-overrides", NO_VALIDATION, "--torch-threads", "0",
                                 "--run-dir", str(work / "sb3_all_cores")], work / "sb3_all_cores", cache),
        "jax_cold_cache": _train([*common, "--algo", "jax-ppo", "--hp-overrides", NO_VALIDATION, "--run-dir",
                                  str(work / "jax_cold")], work / "jax_cold", cache),
        "jax": _train([*common, "--algo", "jax-ppo", "--hp-overrides", NO_VALIDATION, "--run-dir", str(work / "jax")],
                      work / "jax", cache),
        "jax_seeds": _train([*common, "--algo", "jax-ppo", "--hp-overrides", NO_VALIDATION, "--seeds", f"0-{args.seeds - 1}",
                             "--evaluate-suites", "none", "--sweep-dir", str(work / "jax_seeds")], work / "jax_seeds", cache),
        "jax_validated": _train([*common, "--algo", "jax-ppo", "--run-dir", str(work / "jax_validated")], work / "jax_validated", cache),
    }  # fmt: skip
    bar = committed_bar()
    sb3_rate = runs["sb3"]["summaries"][0]["agent_steps_per_s"]
    jax_rate = runs["jax"]["summaries"][0]["agent_steps_per_s"]
    seeds_rate = runs["jax_seeds"]["summaries"][0]["agent_steps_per_s_all_seeds"]
    result = {
        "runs": runs, "quality_bar": bar, "ceiling": ceiling(), "committed_seeds": committed_jax_seeds(bar),
        "reached": first_reaching(runs["jax_validated"]["curves"][0], bar), "targets": {"rate_ratio": RATE_RATIO, "quality_s": QUALITY_S},
    }  # fmt: skip
    rows = [
        ["SB3 PPO (train.py's 1 torch thread)", f"{sb3_rate:.0f}", "1"],
        ["SB3 PPO (a torch thread per core)", f"{runs['sb3_all_cores']['summaries'][0]['agent_steps_per_s']:.0f}",
         f"{runs['sb3_all_cores']['summaries'][0]['agent_steps_per_s'] / sb3_rate:.2f}"],
        ["jax-ppo (one seed)", f"{jax_rate:.0f}", f"{jax_rate / sb3_rate:.2f}"],
        [f"jax-ppo ({args.seeds} seeds vmapped, all together)", f"{seeds_rate:.0f}", f"{seeds_rate / sb3_rate:.2f}"],
    ]  # fmt: skip
    print(_common.table(rows, ["learner", "agent steps/s", "x SB3"]))
    print(f"device {result['ceiling']['device']}; jax-ppo compile {runs['jax_cold_cache']['summaries'][0]['compile_s']:.1f} s "
          f"(empty cache), {runs['jax']['summaries'][0]['compile_s']:.1f} s (cached); quality bar {bar:.4g}: reached "
          f"{result['reached']}")  # fmt: skip
    _common.save("jax_ppo", result)


if __name__ == "__main__":
    main()
