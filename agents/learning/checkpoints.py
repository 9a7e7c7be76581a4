"""A run's checkpoint files, named in one place: ``checkpoints/model_<steps>_steps.zip`` and the normalization
statistics saved beside it, ``model_vecnormalize_<steps>_steps.pkl``, for any algorithm. Training writes and
resumes them; reselection (:func:`agents.learning.callbacks.reselect`) flies them again."""

from __future__ import annotations

import os
import sys
import zipfile
from pathlib import Path

from agents.errors import InputError

CHECKPOINT_PREFIX = "model"
PREFIXES = (CHECKPOINT_PREFIX, "ppo")  # ppo_: the name of every algorithm's checkpoints before 0.4, still resumed


def checkpoint_files(checkpoints: Path, steps: int) -> tuple[Path, Path]:
    """The model and the statistics a run saves at ``steps`` agent steps (the names it writes)."""
    base = Path(checkpoints) / CHECKPOINT_PREFIX
    return Path(f"{base}_{steps}_steps.zip"), Path(f"{base}_vecnormalize_{steps}_steps.pkl")


def checkpoints_in(checkpoints: Path) -> list[Path]:
    """Every checkpoint zip in a folder, under either prefix; none for a missing folder."""
    checkpoints = Path(checkpoints)
    return [p for prefix in PREFIXES for p in checkpoints.glob(f"{prefix}_*_steps.zip")] if checkpoints.is_dir() else []


def checkpoint_steps(path: Path) -> int:
    """The agent steps in a checkpoint's name (``model_<steps>_steps.zip``); -1 for another name."""
    try:
        return int(Path(path).stem.split("_")[-2])
    except (IndexError, ValueError):
        return -1


def stats_of(ckpt: Path) -> Path | None:
    """The statistics saved with a checkpoint zip (either prefix), or None where the run normalized nothing."""
    steps = checkpoint_steps(ckpt)
    for p in (ckpt.parent / f"{prefix}_vecnormalize_{steps}_steps.pkl" for prefix in PREFIXES):
        if p.exists():
            return p
    return None


def newest_readable_checkpoint(checkpoints: Path) -> Path:
    """The checkpoint with the most steps whose zip is intact; a truncated newer one is skipped, saying so."""
    zips = checkpoints_in(checkpoints)
    if not zips:
        raise InputError(f"--resume: no checkpoint in {checkpoints}")
    for path in sorted(zips, key=checkpoint_steps, reverse=True):
        try:
            with zipfile.ZipFile(path) as zf:
                bad = zf.testzip()
            if bad is None:
                return path
            reason = f"corrupt member {bad}"
        except (zipfile.BadZipFile, OSError) as exc:
            reason = str(exc)
        print(f"--resume: checkpoint {path.name} is unreadable ({reason}); falling back to the one before", file=sys.stderr)
    raise InputError(f"--resume: no readable checkpoint in {checkpoints}")


def save_model(model: object, path: Path) -> None:
    """SB3's ``save`` through a temporary file and a rename: a reader never sees half a zip."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp.zip")
    model.save(str(tmp))  # type: ignore[attr-defined]
    os.replace(tmp, path)
