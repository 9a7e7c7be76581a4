"""Training rates of the learned contenders, agent steps/s in one process: plain PPO on the native batched env (the
baseline) against the residual on the native batch (the adaptive inverse batched, agents.controllers.residual.NativeResidual)
and on the DummyVecEnv stack it replaces, with the committed residual configuration (configs/residual-ppo.yml:
8 envs, 2 of them lagged, stacked as two native batches), every row with that file's PPO hyperparameters; and
RecurrentPPO with its own (configs/recurrent-ppo.yml) on the native batch and on DummyVecEnv.

Usage: python benchmarks/bench_learners.py [--timesteps 20480]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import _common
import torch

from agents.learning.algorithms import algorithm
from agents.learning.envs import build_vec_env
from agents.learning.hyperparams import default_hyperparams, load_hyperparams

ENV = "sj_gym/SyntheticJetRandomized-v0"


def rate(algo: str, vec_env: str, timesteps: int, lagged: bool = True, own: bool = False) -> float:
    """Agent steps/s; ``own``: the algorithm's own committed hyperparameters (else the residual config's PPO ones)."""
    spec = load_hyperparams(default_hyperparams(algo if own else "residual-ppo"), ENV)
    if algo == "ppo" and not own:  # the plain baseline: the same PPO without the residual's base controller
        spec = dataclasses.replace(spec, residual_bound=0.0)
    if not lagged:
        spec = dataclasses.replace(spec, train_lagged_envs=0)
    venv = build_vec_env(ENV, {}, spec, spec.n_envs, 0, full_episode=False, vec_env=vec_env)
    model = algorithm(algo).learner_class()(
        spec.learner.get("policy", "MlpPolicy"), venv, seed=0, device="cpu", **spec.learner_kwargs()
    )
    model.learn(spec.n_envs * spec.learner.get("n_steps", 256))  # warm-up: one rollout and update (and the kernel's compile)
    start = time.perf_counter()
    model.learn(timesteps, reset_num_timesteps=False)
    return timesteps / (time.perf_counter() - start)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--timesteps", type=int, default=20480)
    args = _common.parse_args(p)
    torch.set_num_threads(1)
    res = {
        "ppo (native, 6 + 2 lagged stacked)": rate("ppo", "native", args.timesteps),
        "residual-ppo (native, 6 + 2 lagged stacked)": rate("residual-ppo", "native", args.timesteps),
        "residual-ppo (DummyVecEnv, 6 + 2 lagged)": rate("residual-ppo", "dummy", args.timesteps),
        "ppo (native, 8 unlagged)": rate("ppo", "native", args.timesteps, lagged=False),
        "residual-ppo (native, 8 unlagged)": rate("residual-ppo", "native", args.timesteps, lagged=False),
        "recurrent-ppo (native, stacked; configs/recurrent-ppo.yml)": rate(
            "recurrent-ppo", "native", args.timesteps // 4, own=True
        ),
        "recurrent-ppo (DummyVecEnv; configs/recurrent-ppo.yml)": rate("recurrent-ppo", "dummy", args.timesteps // 4, own=True),
    }
    base = res["ppo (native, 6 + 2 lagged stacked)"]
    print(_common.table([[k, v, v / base] for k, v in res.items()], ["learner (VecEnv)", "agent steps/s", "x plain PPO"]))
    _common.save("learners", {"agent_steps_per_s": res, "ratio_to_plain_ppo": {k: v / base for k, v in res.items()},
                              "timesteps": args.timesteps, "env_id": ENV})  # fmt: skip


if __name__ == "__main__":
    main()
