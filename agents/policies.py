"""Committed reference policies, in rl-trained-agents' layout: ``policies/<algo>/<EnvName>_<n>/``.

Each folder holds ``<EnvName>.zip`` (the run's best model), ``config.json`` (the resolved
train.py config, which ``evaluate.py`` reads to rebuild the observation and action
transforms), ``config.yml`` (the hyperparameters in rl-baselines3-zoo's format, accepted by
``train.py --hyperparams``), ``vecnormalize.pkl``, ``learning_curve.csv``,
``train_summary.json`` and ``paper_ise.json`` (its ISE on the paper scenario when
exported, checked by the tests). ``evaluate.py --controllers ppo:policies/ppo/SyntheticJet-v0_1``
runs one without training.

Export a finished run: ``python -m agents.policies RUN_DIR policies/ppo/SyntheticJet-v0_1``.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

from agents.cli import atomic_write_json, atomic_write_text

COPIED = ("config.json", "vecnormalize.pkl", "learning_curve.csv", "train_summary.json")


def export_policy(run_dir: Path, dest: Path) -> Path:
    """Copy the parts of a finished train.py run that reproduce its policy; measure its paper-scenario ISE."""
    import yaml

    run_dir, dest = Path(run_dir), Path(dest)
    if not (run_dir / "COMPLETE").is_file():
        raise FileNotFoundError(f"{run_dir}: not a finished train.py run (no COMPLETE marker)")
    cfg = json.loads((run_dir / "config.json").read_text())
    env_name = cfg["env_id"].split("/")[-1]
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(run_dir / "best_model.zip", dest / f"{env_name}.zip")
    for name in COPIED:
        if (run_dir / name).is_file():
            shutil.copyfile(run_dir / name, dest / name)
    hp = {cfg["env_id"]: cfg["hyperparams_resolved"]}
    atomic_write_text(
        dest / "config.yml",
        "# train.py --hyperparams accepts this file (rl-baselines3-zoo layout)\n" + yaml.safe_dump(hp, sort_keys=False),
    )
    measure_paper_ise(dest)
    return dest


def measure_paper_ise(dest: Path) -> float:
    """Write ``paper_ise.json``: the committed policy's ISE on the paper scenario (seed 0) under today's env."""
    import sj_gym
    from agents import make_controller
    from agents.evaluation import run_episode

    env = sj_gym.make("sj_gym/SyntheticJet-v0")
    rec = run_episode(env, make_controller(f"ppo:{dest}", env), seed=0, record_estimates=False)
    ise = float((rec.e**2).sum() * rec.dt)
    atomic_write_json(Path(dest) / "paper_ise.json", {"env_id": "sj_gym/SyntheticJet-v0", "seed": 0, "ise": ise})
    return ise


USAGE = "usage: python -m agents.policies RUN_DIR DEST  |  python -m agents.policies --remeasure DEST"

if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(USAGE)
    if sys.argv[1] == "--remeasure":  # after a change of the env's numerics (e.g. the compiled kernel's round-off)
        print(measure_paper_ise(Path(sys.argv[2])))
    else:
        print(export_policy(Path(sys.argv[1]), Path(sys.argv[2])))
