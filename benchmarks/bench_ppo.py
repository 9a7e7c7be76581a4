"""PPO end-to-end throughput (agent steps/s, and base env-steps/s) with the native adapter vs DummyVecEnv.

Same n_envs, hyperparameters (configs/ppo.yml) and budget; torch on 1 thread.
Usage: python benchmarks/bench_ppo.py [--n-envs 16] [--timesteps 40960]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import _common
import torch
from stable_baselines3 import PPO

from agents.learning.envs import build_vec_env, make_native_vec_env
from agents.learning.hyperparams import default_hyperparams, load_hyperparams

MEASURES = [
    "agents/learning/vec_env.py",
    "agents/learning/pipeline.py",
    "sj_gym/vector.py",
    "sj_gym/kernel.py",
    "agents/learning/envs.py",
    "configs/ppo.yml",
]  # the paths this benchmark measures: its result is stale once one changes

DEFAULT_HYPERPARAMS = default_hyperparams("ppo")

ENV = "sj_gym/SyntheticJet-v0"


def throughput(kind: str, n_envs: int, timesteps: int) -> float:
    spec = dataclasses.replace(load_hyperparams(DEFAULT_HYPERPARAMS, ENV), n_envs=n_envs)
    if kind == "native":
        venv = make_native_vec_env(ENV, {}, spec, n_envs)
        venv.seed(0)
    else:
        venv = build_vec_env(ENV, {}, spec, n_envs, 0, full_episode=False, vec_env="dummy")
    ppo_kw = spec.learner_kwargs()
    model = PPO("MlpPolicy", venv, seed=0, device="cpu", **ppo_kw)
    model.learn(n_envs * spec.learner.get("n_steps", 256))  # warm-up: one rollout and update
    start = time.perf_counter()
    model.learn(timesteps, reset_num_timesteps=False)
    return timesteps / (time.perf_counter() - start)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--n-envs", type=int, default=16)
    p.add_argument("--timesteps", type=int, default=40960)
    args = _common.parse_args(p)
    torch.set_num_threads(1)
    repeat = load_hyperparams(DEFAULT_HYPERPARAMS, ENV).action_repeat
    res = {k: throughput(k, args.n_envs, args.timesteps) for k in ("dummy", "native")}
    rows = [[k, v, v * repeat] for k, v in res.items()]
    print(_common.table(rows, ["VecEnv", "agent steps/s", "base env-steps/s"]))
    ratio = res["native"] / res["dummy"]
    print(f"native / DummyVecEnv: {ratio:.2f}x at n_envs = {args.n_envs} (issue target >= 1.3x)")
    _common.save(
        "ppo",
        {
            "agent_steps_per_s": res,
            "ratio_native_vs_dummy": ratio,
            "n_envs": args.n_envs,
            "timesteps": args.timesteps,
            "action_repeat": repeat,
        },
    )


if __name__ == "__main__":
    main()
