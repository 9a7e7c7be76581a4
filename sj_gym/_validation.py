"""One place for boundary checks, python-control style: name the field, say expected vs actual."""

from __future__ import annotations

from typing import Any

import numpy as np


class SJGymValueError(ValueError):
    """A value handed to sj_gym is out of range, wrongly shaped or not finite."""


class SJGymTypeError(TypeError):
    """A value handed to sj_gym has the wrong type, or a keyword is unknown."""


def check_array(
    value: Any,
    name: str,
    shape: tuple[int, ...] | None = None,
    *,
    positive: bool = False,
    nonnegative: bool = False,
    finite: bool = True,
    dtype: type = np.float64,
) -> np.ndarray:
    """Return ``value`` as a new read-only float array, or raise naming ``name``.

    ``shape`` entries of -1 accept any length on that axis.
    """
    try:
        arr = np.array(value, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise SJGymTypeError(f"{name}: expected a numeric array, got {value!r} ({exc})") from None
    if shape is not None:
        ok = arr.ndim == len(shape) and all(s in (-1, a) for s, a in zip(shape, arr.shape, strict=False))
        if not ok:
            raise SJGymValueError(f"{name}: expected shape {shape}, got {arr.shape}")
    if finite and not np.all(np.isfinite(arr)):
        raise SJGymValueError(f"{name}: expected finite values, got {arr.tolist()}")
    if positive and not np.all(arr > 0):
        raise SJGymValueError(f"{name}: expected all > 0, got {arr.tolist()}")
    if nonnegative and not np.all(arr >= 0):
        raise SJGymValueError(f"{name}: expected all >= 0, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def check_scalar(value: Any, name: str, *, positive: bool = False, nonnegative: bool = False) -> float:
    """Return ``value`` as a finite float, or raise naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise SJGymTypeError(f"{name}: expected a real number, got {value!r} ({type(value).__name__})")
    out = float(value)
    if not np.isfinite(out):
        raise SJGymValueError(f"{name}: expected a finite number, got {out}")
    if positive and out <= 0:
        raise SJGymValueError(f"{name}: expected > 0, got {out}")
    if nonnegative and out < 0:
        raise SJGymValueError(f"{name}: expected >= 0, got {out}")
    return out


def frozen_set(obj: Any, field: str, value: Any) -> None:
    """Set a field of a frozen dataclass inside its ``__post_init__`` (after validation)."""
    object.__setattr__(obj, field, value)
