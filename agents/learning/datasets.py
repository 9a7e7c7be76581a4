"""Offline datasets: roll-outs of a controller written as a Minari dataset (``sj_gym/<controller>-v0``).

    python -m agents.learning.datasets --controller adaptive-inverse --episodes 10 --out data/minari
    python -m agents.learning.datasets --controller policy:policies/residual-ppo/SyntheticJetRandomized-v0_1 --out data/minari

Each dataset holds the observations, actions, rewards, terminations and truncations of every step, and the infos
that matter: ``e`` (the true tracking error, the reward's) and ``u`` (the jets' deflections); at the reset step,
``e`` is the initial error and ``u`` zero (no command applied yet). Episodes are ``SyntheticJetRandomized-v0``
reset with seeds ``DATASET_SEED_BASE + i`` (``2 * 10**8 + i``): disjoint from training seeds (below ``10**8``) and
from every test suite (``10**9`` and above). Writing needs ``minari[create]`` (the ``dataset`` extra); reading needs
``minari`` alone: ``minari.load_dataset("sj_gym/adaptive-inverse-v0")`` with ``MINARI_DATASETS_PATH`` set to
``--out``.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np

from agents.errors import InputError

DATASET_SEED_BASE = 2 * 10**8
ENV_ID = "sj_gym/SyntheticJetRandomized-v0"
INFO_KEYS = ("e", "u")
INSTALL_HINT = 'writing a Minari dataset needs minari[create]: pip install -e ".[dataset]"'


def dataset_id(controller: str) -> str:
    """``sj_gym/<name>-v0``: ``adaptive-inverse`` -> ``sj_gym/adaptive-inverse-v0``; a committed policy
    ``policy:policies/residual-ppo/SyntheticJetRandomized-v0_1`` -> ``sj_gym/residual-ppo-syntheticjetrandomized-1-v0``."""
    if ":" in controller and controller.split(":", 1)[0] in ("policy", "ppo"):
        parts = Path(controller.split(":", 1)[1]).parts
        name = "-".join(parts[-2:]) if len(parts) >= 2 else parts[-1]
        name = re.sub(r"-v\d+_", "-", name)
    else:
        name = controller.rsplit(":", 1)[-1]
    name = re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-") or "controller"
    return f"sj_gym/{name}-v0"


def write_dataset(
    controller: str = "adaptive-inverse",
    episodes: int = 10,
    out: str | Path = "data/minari",
    env_kwargs: dict[str, Any] | None = None,
    seed_base: int = DATASET_SEED_BASE,
    name: str | None = None,
) -> Any:
    """Roll ``controller`` out for ``episodes`` episodes and write them as a Minari dataset under ``out``."""
    if episodes < 1:
        raise InputError(f"--episodes: expected >= 1, got {episodes}")
    if not (10**8 <= seed_base and seed_base + episodes <= 10**9):
        raise InputError(f"seed_base: expected seeds in [1e8, 1e9) (disjoint from training and test), got {seed_base}")
    try:
        import minari  # noqa: F401
        from minari import DataCollector  # noqa: F401 - minari[create]
    except ImportError:
        raise ImportError(INSTALL_HINT) from None
    previous = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(Path(out).resolve())
    try:
        return _collect(controller, episodes, env_kwargs, seed_base, name)
    finally:
        if previous is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = previous


def _collect(controller: str, episodes: int, env_kwargs: dict[str, Any] | None, seed_base: int, name: str | None) -> Any:
    """:func:`write_dataset` once MINARI_DATASETS_PATH points at the output."""
    import minari
    from minari import DataCollector, StepDataCallback

    import sj_gym
    from agents.controllers import make_controller

    class Step(StepDataCallback):
        """The step data with the infos that matter (the same keys at reset and at every step)."""

        def __call__(self, env, obs, info, action=None, rew=None, terminated=None, truncated=None):  # noqa: ANN001, ANN204
            data = super().__call__(env, obs, info, action, rew, terminated, truncated)
            if "e" in info:
                data["info"] = {k: np.asarray(info[k], dtype=np.float64) for k in INFO_KEYS}
            else:  # the reset step
                w = env.unwrapped._w  # the recorder, not a controller: the initial true error
                data["info"] = {"e": np.asarray(w[:3] - w[3:6], dtype=np.float64), "u": np.zeros(6)}
            return data

    env = DataCollector(sj_gym.make(ENV_ID, **(env_kwargs or {})), step_data_callback=Step, record_infos=True)
    ctrl = make_controller(controller, env)
    for i in range(episodes):
        obs, _ = env.reset(seed=seed_base + i)
        ctrl.reset(seed=seed_base + i)
        done = False
        while not done:
            obs, _, terminated, truncated, _ = env.step(ctrl.act(obs))
            done = terminated or truncated
    did = name or dataset_id(controller)
    try:
        minari.delete_dataset(did)  # a re-run replaces the dataset instead of failing on the existing one
    except (FileNotFoundError, ValueError):
        pass
    import warnings

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="`author_email` is set to None")  # no mailbox for the project
        warnings.filterwarnings("ignore", message="`code_permalink` is set to None")  # the version is in the description
        return env.create_dataset(
            dataset_id=did,
            eval_env=env.unwrapped.spec,
            algorithm_name=controller,
            author="sj-gym",
            description=f"sj-gym {sj_gym.__version__}: {episodes} episodes of {controller} on {ENV_ID} {env_kwargs or ''}, seeds "
            f"{seed_base} + i; infos e (true tracking error, deg/s) and u (jet deflections, deg).",
        )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--controller", default="adaptive-inverse", help="any evaluate.py controller name")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--out", default="data/minari", help="MINARI_DATASETS_PATH of the written dataset")
    p.add_argument("--duration", type=float, default=0.0, help="episode length in s (0: the scenario's 100 s)")
    args = p.parse_args(argv)
    try:
        ds = write_dataset(args.controller, args.episodes, args.out, {"duration": args.duration} if args.duration else None)
    except (ValueError, TypeError, ImportError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{ds.spec.dataset_id}: {ds.total_episodes} episodes, {ds.total_steps} steps, under {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
