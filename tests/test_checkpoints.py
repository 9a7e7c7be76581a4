"""A run's checkpoint names (agents/learning/checkpoints.py): the names training resumes from and reselection flies
are the names SB3's CheckpointCallback writes; a truncated newest checkpoint is skipped, saying so."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

from agents.errors import InputError
from agents.learning.checkpoints import (
    CHECKPOINT_PREFIX,
    checkpoint_files,
    checkpoint_steps,
    checkpoints_in,
    newest_readable_checkpoint,
    stats_of,
)


def test_the_names_are_those_sb3s_checkpoint_callback_writes(tmp_path: Path) -> None:
    from stable_baselines3.common.callbacks import CheckpointCallback

    cb = CheckpointCallback(save_freq=1, save_path=str(tmp_path), name_prefix=CHECKPOINT_PREFIX)
    cb.num_timesteps = 12_345
    model, stats = checkpoint_files(tmp_path, 12_345)
    assert str(model) == cb._checkpoint_path(extension="zip")
    assert str(stats) == cb._checkpoint_path("vecnormalize_", extension="pkl")
    assert checkpoint_steps(model) == 12_345 and checkpoint_steps(tmp_path / "best_model.zip") == -1


def _zip(path: Path) -> Path:
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("data", "x" * 1000)
    return path


def test_statistics_are_found_under_either_prefix_and_none_where_nothing_was_saved(tmp_path: Path) -> None:
    new, old = checkpoint_files(tmp_path, 64)[0], _zip(tmp_path / "ppo_32_steps.zip")
    assert stats_of(new) is None
    (tmp_path / "ppo_vecnormalize_32_steps.pkl").write_bytes(b"")
    assert stats_of(old) == tmp_path / "ppo_vecnormalize_32_steps.pkl"
    assert checkpoints_in(tmp_path / "absent") == [] and checkpoints_in(tmp_path) == [old]


def test_a_truncated_newest_checkpoint_is_skipped_saying_so(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(InputError, match="--resume: no checkpoint in"):
        newest_readable_checkpoint(tmp_path)
    older = _zip(checkpoint_files(tmp_path, 100)[0])
    newer = _zip(checkpoint_files(tmp_path, 200)[0])
    newer.write_bytes(newer.read_bytes()[:40])  # killed mid-write
    assert newest_readable_checkpoint(tmp_path) == older
    assert f"checkpoint {newer.name} is unreadable" in capsys.readouterr().err
    older.write_bytes(b"not a zip")
    with pytest.raises(InputError, match="--resume: no readable checkpoint in"):
        newest_readable_checkpoint(tmp_path)
