"""Committed reference policies, in rl-trained-agents' layout: ``policies/<algo>/<EnvName>_<n>/``.

Each folder holds ``<EnvName>.zip`` (the run's best model), ``config.json`` (the resolved
train.py config, which ``evaluate.py`` reads to rebuild the observation and action
transforms), ``config.yml`` (the hyperparameters in rl-baselines3-zoo's format, accepted by
``train.py --hyperparams``), ``vecnormalize.pkl``, ``learning_curve.csv``,
``train_summary.json``, ``paper_ise.json`` (its ISE on the paper scenario when
exported, checked by the tests) and ``README.md``, its model card (``python -m agents.learning.export --cards``). ``evaluate.py --controllers policy:policies/ppo/SyntheticJet-v0_1``
runs one without training.

Export a finished run: ``python -m agents.learning.export RUN_DIR policies/ppo/SyntheticJet-v0_1``.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

from agents.files import atomic_write_json, atomic_write_text
from agents.learning.algorithms import ALGORITHMS
from agents.learning.hyperparams import legacy_residual_target

COPIED = (
    "vecnormalize.pkl",
    "learning_curve.csv",
    "train_summary.json",
    "numeric_env.json",
    "reselection.json",
)  # (those present)
PROVENANCE = "provenance.json"  # the commit a folder was trained at and that commit's sj_gym version


def portable_path(text: str) -> str:
    """A machine path made portable: relative to the checkout, else from its ``configs/`` or ``runs/`` part, else its
    last part; anything not absolute is kept."""
    path = Path(text)
    if not path.is_absolute():
        return text
    try:
        return path.relative_to(ROOT).as_posix()
    except ValueError:
        parts = path.parts
        for anchor in ("configs", "runs"):
            if anchor in parts:
                return Path(*parts[parts.index(anchor) :]).as_posix()
        return path.name


def portable_config(cfg: dict) -> dict:
    """A run's config.json without machine paths (:func:`portable_path` on its path fields)."""
    return {
        k: portable_path(v) if k in ("run_dir", "hyperparams", "sweep_dir") and isinstance(v, str) and v else v
        for k, v in cfg.items()
    }


def portable_strings(record: dict) -> dict:
    """A run's JSON record with every absolute path among its top-level strings made portable (:func:`portable_path`;
    e.g. ``train_summary.json``'s JAX compilation cache)."""
    return {k: portable_path(v) if isinstance(v, str) and v.startswith("/") else v for k, v in record.items()}


def write_provenance(dest: Path, commit: str, source: str) -> dict:
    """``provenance.json``: the training commit, its sj_gym version (read from git at that commit), and how the commit
    is known (recorded by training, or inferred for a folder trained before training recorded it)."""
    from agents.provenance import version_at

    record = {"commit": commit, "sj_gym_version": version_at(commit) if commit != "unknown" else None, "commit_source": source}
    atomic_write_json(Path(dest) / PROVENANCE, record)
    return record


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
    atomic_write_json(dest / "config.json", portable_config(cfg))
    write_provenance(dest, cfg.get("commit", "unknown"), "recorded by train.py in the run's config.json")
    for name in COPIED:
        if (run_dir / name).is_file() and name.endswith(".json"):  # a record's machine paths made portable too
            record = json.loads((run_dir / name).read_text())
            atomic_write_json(dest / name, portable_strings(record) if isinstance(record, dict) else record)
        elif (run_dir / name).is_file():
            shutil.copyfile(run_dir / name, dest / name)
    if (run_dir / "best_vecnormalize.pkl").is_file():  # the best model's own statistics
        shutil.copyfile(run_dir / "best_vecnormalize.pkl", dest / "vecnormalize.pkl")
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
    from agents.benchmark.episodes import run_episode
    from agents.controllers import make_controller
    from sj_gym.numeric_env import numeric_environment

    env = sj_gym.make("sj_gym/SyntheticJet-v0")
    rec = run_episode(env, make_controller(f"ppo:{dest}", env), seed=0, record_estimates=False)
    ise = float((rec.e**2).sum() * rec.dt)
    record = {"env_id": "sj_gym/SyntheticJet-v0", "seed": 0, "ise": ise, "numeric_env": numeric_environment()}
    atomic_write_json(Path(dest) / "paper_ise.json", record)
    return ise


def backfill_provenance(folder: Path) -> dict:
    """Provenance for a folder exported before export wrote it: the training commit inferred as the commit that last
    committed its model (the first tree that holds both the model and the code that trained and flies it), the
    numeric environment recorded when its paper ISE was measured at export (``paper_ise.json``; the training's own was
    not exported then), and its config without machine paths."""
    from agents.provenance import _git

    folder = Path(folder)
    cfg = json.loads((folder / "config.json").read_text())
    model = folder / f"{cfg['env_id'].split('/')[-1]}.zip"
    last = _git("log", "-1", "--format=%H", "--", model.relative_to(ROOT).as_posix())
    if not (folder / "numeric_env.json").is_file():
        env = json.loads((folder / "paper_ise.json").read_text())["numeric_env"]
        atomic_write_json(
            folder / "numeric_env.json", {**env, "recorded": "at export (paper_ise.json's measurement), not at training"}
        )
    atomic_write_json(folder / "config.json", portable_config(cfg))
    return write_provenance(
        folder, last or "unknown", "inferred: the commit that committed the model, with the code it was trained with "
        "(the training process reported sj_gym " + str(cfg.get("sj_gym")) + "; a release bumps the version after its trainings)",
    )  # fmt: skip


ROOT = Path(__file__).resolve().parents[2]
BOARD = ROOT / "docs" / "data" / "committed_leaderboard.json"  # the committed policies on every suite (README, ood)
CARD_METRICS = (
    ("ise_charged_ratio", "ISE ratio"),
    ("rms_norm_last_10s_charged_ratio", "steady-state RMS ratio"),
    ("control_effort_ratio", "effort ratio"),
    ("smoothness_u_ratio", "smoothness ratio"),
)


def training_distribution(cfg: dict) -> str:
    """The training distribution of a run, in words, from its resolved config."""
    hp, env_id = cfg["hyperparams_resolved"], cfg["env_id"]
    kw = {**json.loads(cfg.get("env_kwargs", "{}")), **hp.get("train_env_kwargs", {})}
    jets = "randomized jets, k3* and initial states (SyntheticJetRandomized-v0)" if "Randomized" in env_id else (
        "Table 2 jets" + (" with Table 3's disturbances" if "Disturbed" in env_id else "") + " (the paper scenario)")  # fmt: skip
    noise = kw.get("sensor_noise")
    rz = kw.get("randomization", {})
    lagged = hp.get("train_lagged_envs", 0)
    if rz.get("paper_jets_probability"):
        jets += f", the paper's Table 2-3 jets in {100 * rz['paper_jets_probability']:g} % of the episodes"
    cost = [f"{k.split('_')[0]} term {hp[k]:g}" for k in ("effort_penalty", "smoothness_penalty") if hp.get(k)]
    parts = [
        jets,
        (
            f"gyro noise sigma {noise} deg/s"
            + (
                f" (none on {hp['train_noise_free_envs']} of the {hp['n_envs']} training envs)"
                if hp.get("train_noise_free_envs")
                else ""
            )
        )
        if noise
        else "no gyro noise",
        f"actuator lag 0.05 s on {lagged} of the {hp['n_envs']} training envs" if lagged else "no actuator lag",
        f"a fault (1-2 arrays losing 20-70 %, one dead or one stuck) in {100 * rz['fault_probability']:g} % of the episodes, "
        f"at a uniform time in {rz.get('fault_window', [0, 100])} s"
        if rz.get("fault_probability")
        else "no faults",
        f"training envelope x_max = {kw['x_max']} deg/s" if "x_max" in kw else "the env's envelope",
        f"{hp['train_episode_seconds']:g} s episodes starting at a uniform time in [0, {hp['train_start_time_max']:g}] s",
    ]
    if hp.get("error_scale"):
        parts.append(f"training reward the robust error at scale {hp['error_scale']:g} deg/s (sj_gym.wrappers.RobustErrorReward)")
    if cost:
        parts.append("training reward minus the control cost (" + ", ".join(cost) + "; sj_gym.wrappers.ControlCost)")
    if hp.get("budget"):
        parts.append(
            f"at budget {hp['budget']:g}: effort and jet rate each at most {hp['budget']:g} x the adaptive inverse's on the "
            f"same episodes, by Lagrange multipliers stepped on the {hp.get('lagrange_measure', 'validation')} ratios "
            "(agents.learning.budget), the best model the lowest validation ISE within the budget with every validation "
            "episode inside the envelope (else the smallest excess)"
        )
    return "; ".join(parts)


def algorithm(cfg: dict) -> str:
    """The learner of a run in words (a residual's target included)."""
    algo = cfg.get("algo", "ppo")
    entry = ALGORITHMS.get(algo)
    text = entry.card if entry is not None else algo
    hp = legacy_residual_target(cfg["hyperparams_resolved"], "config.json")  # a committed folder's keys, today's
    if entry is not None and entry.residual:
        if hp.get("residual_bound", 0.0) > 0:
            where = f"{hp['residual_bound']:g} deg on the desired deflection u_d (the variant the paper's analysis covers)"
        else:
            where = f"{hp['residual_action_bound']:g} on the normalized command (the ablation)"
        text += f": at most {where}"
    return text


def decisions(cfg: dict) -> str:
    """How often the policy decides and how a residual's correction moves between decisions, in words."""
    hp = cfg["hyperparams_resolved"]
    n = hp.get("action_repeat", 1)
    parts = [f"one per {n} base steps" if n > 1 else "one per base step"]
    if hp.get("residual_ramp"):
        parts.append("the correction ramps over each hold from the one in force to the new one (residual_ramp)")
    if hp.get("residual_obs_mean"):
        parts.append("decided on the mean of the hold's observations (residual_obs_mean)")
    return "; ".join(parts)


def retrain_command(cfg: dict, rel: str) -> str:
    """The command that trains this folder's recipe again: its algorithm, env id, seed and file."""
    return (f"python train.py --algo {cfg.get('algo', 'ppo')} --env-id {cfg['env_id']} --seed {cfg['seed']} "
            f"--hyperparams {rel}/config.yml")  # fmt: skip


def model_card(folder: Path, board: dict | None = None) -> str:
    """The README of a committed policy folder (rl-zoo hub-card style), generated from its files and the committed
    leaderboard (``docs/data/committed_leaderboard.json``)."""
    folder = Path(folder)
    cfg = json.loads((folder / "config.json").read_text())
    summary = json.loads((folder / "train_summary.json").read_text())
    paper = json.loads((folder / "paper_ise.json").read_text())
    prov = json.loads((folder / PROVENANCE).read_text()) if (folder / PROVENANCE).is_file() else None
    algo, env_id, rel = cfg.get("algo", "ppo"), cfg["env_id"], folder.relative_to(ROOT).as_posix()
    board = board if board is not None else (json.loads(BOARD.read_text()) if BOARD.is_file() else None)
    lines = [
        f"# {algo} on {env_id} ({folder.name})",
        "",
        "Generated by `python -m agents.learning.export --cards` from this folder's files and the committed leaderboard; do not edit.",
        "",
        "| | |",
        "|---|---|",
        f"| algorithm | `{algo}` ({algorithm(cfg)}) |",
        f"| env | `{env_id}` |",
        f"| decisions | {decisions(cfg)} |",
        f"| seed | {cfg['seed']} |",
        f"| training | {summary['num_timesteps']} agent steps in {summary['train_wall_s'] / 60:.1f} min ({summary['agent_steps_per_s']:.0f} steps/s) |",
        f"| training distribution | {training_distribution(cfg)} |",
        f"| paper-scenario ISE (recorded, checked by the tests) | {paper['ise']:.6g} |",
        *(
            [
                f"| trained at | commit `{prov['commit'][:10]}`, sj_gym {prov['sj_gym_version']} ({prov['commit_source']}); "
                "numeric environment: `numeric_env.json` |"
            ]
            if prov
            else []
        ),  # fmt: skip
        f"| hyperparameters | `config.yml` (rl-baselines3-zoo format: `{retrain_command(cfg, rel)}`) |",
        "",
        "Use"
        + (
            f' (the model unpickles with the `{ALGORITHMS[algo].extra}` extra: `pip install -e ".[{ALGORITHMS[algo].extra}]"`)'
            if algo in ALGORITHMS and ALGORITHMS[algo].extra != "train"
            else ""
        )
        + ":",
        "",
        "```bash",
        f'python evaluate.py --suite all --controllers "mine=policy:{rel}" --out results/mine',
        "```",
        "",
    ]
    if board is not None:
        runs = {c["label"]: c["runs"] for c in board["controllers"]}
        label = next((lab for lab, r in runs.items() if any(x.endswith(rel) for x in r)), None)
        if label is not None:
            ind = [s for s in board["suites"] if not s.startswith("ood-")]
            ood = [s for s in board["suites"] if s.startswith("ood-")]
            for title, suites in (("In distribution", ind), ("Out of distribution", ood)):
                if not suites:
                    continue
                n = len(runs[label])
                lines += [f"**{title}**: paired IQM ratios to the adaptive inverse on the same episodes (< 1: better), "
                          f"row `{label}` of the committed leaderboard (this contender's {n} seed{'s' if n > 1 else ''} together)", "",
                          "| suite | " + " | ".join(n for _, n in CARD_METRICS) + " | out of the envelope |",
                          "|---" * (len(CARD_METRICS) + 2) + "|"]  # fmt: skip
                for s in suites:
                    cell = board["cells"][label][s]
                    vals = " | ".join(f"{cell[k]['iqm']:.3g}" for k, _ in CARD_METRICS)
                    lines.append(f"| {s} | {vals} | {cell['terminated']} of {cell['n_episodes'] * cell['n_runs']} |")
                lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def write_cards() -> list[Path]:
    written = []
    for folder in sorted(p for p in (ROOT / "policies").glob("*/*") if p.is_dir()):
        atomic_write_text(folder / "README.md", model_card(folder))
        written.append(folder / "README.md")
    return written


USAGE = (
    "usage: python -m agents.learning.export RUN_DIR DEST  |  python -m agents.learning.export --remeasure DEST  |  "
    "python -m agents.learning.export --cards"
)

if __name__ == "__main__":
    if sys.argv[1:] == ["--cards"]:
        print("\n".join(str(p) for p in write_cards()))
        sys.exit(0)
    if sys.argv[1:] == ["--backfill-provenance"]:  # folders exported before export wrote provenance.json
        for folder in sorted(p for p in (ROOT / "policies").glob("*/*") if p.is_dir() and not (p / PROVENANCE).is_file()):
            print(folder.relative_to(ROOT), backfill_provenance(folder))
        sys.exit(0)
    if len(sys.argv) != 3:
        sys.exit(USAGE)
    if sys.argv[1] == "--remeasure":  # after a change of the env's numerics (e.g. the compiled kernel's round-off)
        print(measure_paper_ise(Path(sys.argv[2])))
    else:
        print(export_policy(Path(sys.argv[1]), Path(sys.argv[2])))
