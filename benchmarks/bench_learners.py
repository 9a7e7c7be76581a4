"""Training rates of the learned contenders, agent steps/s in one process: plain PPO on the native batched env (the
baseline) against the residual on the native batch (the adaptive inverse batched, agents.learning.pipeline)
and on the DummyVecEnv stack it replaces, with the committed residual configuration (configs/residual-ppo.yml's
n_envs, train_lagged_envs of them lagged, stacked as two native batches; the row labels give the counts), every row
with that file's PPO hyperparameters (two rows with earlier recipes instead: 0.11's, a decision per 5 base steps on
16 envs x 128 steps, and 0.12's, the committed batch and hold with a correction that jumps and a policy that reads the
last observation; the env steps/s column puts rows of different holds on one scale); and
RecurrentPPO with its own (configs/recurrent-ppo.yml) on the native batch and on DummyVecEnv.

Usage: python benchmarks/bench_learners.py [--timesteps 20480] [--rounds 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from typing import Any

import _common
import torch

from agents.learning.algorithms import algorithm
from agents.learning.envs import build_vec_env
from agents.learning.hyperparams import default_hyperparams, load_hyperparams, override_hyperparams

MEASURES = [
    "agents/learning/training.py",
    "agents/learning/algorithms.py",
    "agents/learning/vec_env.py",
    "agents/learning/pipeline.py",
    "configs/ppo.yml",
    "configs/sac.yml",
]  # the paths this benchmark measures: its result is stale once one changes

ENV = "sj_gym/SyntheticJetRandomized-v0"
# residual-ppo's earlier recipes: 0.12's held and batched as now, with no ramp and no hold mean (each base step's
# preview of the base command is what the hold mean adds to the collection); 0.11's, a decision per 5 base steps
# (gamma 0.99 for the same 5 s horizon), 16 envs x 128
RECIPE_0_12 = {"residual_ramp": False, "residual_obs_mean": False}
RECIPE_0_11 = {**RECIPE_0_12, "action_repeat": 5, "gamma": 0.99, "n_envs": 16, "train_lagged_envs": 4, "n_steps": 128}


def learner(
    algo: str, vec_env: str, lagged: bool = True, own: bool = False, overrides: dict[str, Any] | None = None
) -> tuple[Any, int]:
    """A warmed-up learner (one rollout and update done: the kernel compiled) and its hold (base steps per agent step);
    ``own``: the algorithm's own committed hyperparameters (else the residual config's PPO ones), with ``overrides``
    (train.py's --hp-overrides) on top."""
    spec = load_hyperparams(default_hyperparams(algo if own else "residual-ppo"), ENV)
    spec = override_hyperparams(spec, overrides or {}, "bench_learners")
    if algo == "ppo" and not own:  # the plain baseline: the same PPO without the residual's base controller
        spec = dataclasses.replace(spec, residual_bound=0.0)
    if not lagged:
        spec = dataclasses.replace(spec, train_lagged_envs=0)
    venv = build_vec_env(ENV, {}, spec, spec.n_envs, 0, full_episode=False, vec_env=vec_env)
    model = algorithm(algo).learner_class()(
        spec.learner.get("policy", "MlpPolicy"), venv, seed=0, device="cpu", **spec.learner_kwargs(algo)
    )
    model.learn(spec.n_envs * spec.learner.get("n_steps", 256))
    return model, spec.action_repeat


def best_rates(rows: dict[str, tuple[Any, int, int]], rounds: int) -> dict[str, float]:
    """Agent steps/s of each row (label: learner, hold, timesteps), the best of ``rounds`` rounds, the rows interleaved
    within each round (so that a machine whose speed drifts during the run slows every row alike, and a row's best
    round is its own speed)."""
    best = dict.fromkeys(rows, 0.0)
    for _ in range(rounds):
        for label, (model, _, timesteps) in rows.items():
            start = time.perf_counter()
            model.learn(timesteps, reset_num_timesteps=False)
            best[label] = max(best[label], timesteps / (time.perf_counter() - start))
    return best


def _mixed(n_envs: int, lagged: int) -> str:
    """A row label's env counts: unlagged + lagged."""
    return f"{n_envs - lagged} + {lagged} lagged"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--timesteps", type=int, default=20480, help="agent steps per row and round")
    p.add_argument("--rounds", type=int, default=3, help="timed rounds per row, interleaved; each row's best is kept")
    args = _common.parse_args(p)
    torch.set_num_threads(1)
    spec = load_hyperparams(default_hyperparams("residual-ppo"), ENV)
    n, lagged = spec.n_envs, spec.train_lagged_envs
    mixed, plain = _mixed(n, lagged), f"{n} unlagged"
    stacked = f"{mixed} stacked"
    o = RECIPE_0_11
    old = f"{_mixed(o['n_envs'], o['train_lagged_envs'])} stacked, {o['n_envs']} x {o['n_steps']}, hold {o['action_repeat']}"
    t = args.timesteps
    rows = {
        f"ppo (native, {stacked})": (*learner("ppo", "native"), t),
        f"residual-ppo (native, {stacked})": (*learner("residual-ppo", "native"), t),
        f"residual-ppo (DummyVecEnv, {mixed})": (*learner("residual-ppo", "dummy"), t),
        f"residual-ppo (native, {stacked}, no ramp, no hold mean: the 0.12 recipe)":
            (*learner("residual-ppo", "native", overrides=RECIPE_0_12), t),
        f"residual-ppo (native, {old}: the 0.11 recipe)": (*learner("residual-ppo", "native", overrides=RECIPE_0_11), t),
        f"ppo (native, {plain})": (*learner("ppo", "native", lagged=False), t),
        f"residual-ppo (native, {plain})": (*learner("residual-ppo", "native", lagged=False), t),
        "recurrent-ppo (native, stacked; configs/recurrent-ppo.yml)": (*learner("recurrent-ppo", "native", own=True), t // 4),
        "recurrent-ppo (DummyVecEnv; configs/recurrent-ppo.yml)": (*learner("recurrent-ppo", "dummy", own=True), t // 4),
    }  # fmt: skip
    res = best_rates(rows, args.rounds)
    hold = {k: h for k, (_, h, _) in rows.items()}
    env_rate = {k: v * hold[k] for k, v in res.items()}  # simulated time per second: one scale across holds
    base = env_rate[f"ppo (native, {stacked})"]
    ratio = {k: v / base for k, v in env_rate.items()}
    table = [[k, v, env_rate[k], ratio[k]] for k, v in res.items()]
    print(_common.table(table, ["learner (VecEnv)", "agent steps/s", "env steps/s", "x plain PPO"]))
    _common.save("learners", {"agent_steps_per_s": res, "action_repeat": hold,
                              "env_steps_per_s": env_rate, "ratio_to_plain_ppo": ratio,
                              "timesteps": args.timesteps, "rounds": args.rounds, "env_id": ENV})  # fmt: skip


if __name__ == "__main__":
    main()
