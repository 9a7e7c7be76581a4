"""One place for boundary checks, python-control style: name the field, say expected vs actual."""

from __future__ import annotations

from typing import Any

import numpy as np

# Every user-facing number is bounded so that no accepted value can overflow float32 observations or the
# float64 step (a state bounded by x_max, a step map bounded by STEP_MAP_MAX): physical values here are far smaller.
MAX_MAGNITUDE = 1e6
MAX_TIME = 1e9  # s, for times (durations, event times, start times)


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
    max_abs: float | None = MAX_MAGNITUDE,
) -> np.ndarray:
    """Return ``value`` as a new read-only float array, or raise naming ``name``.

    ``shape`` entries of -1 accept any length on that axis; ``max_abs`` bounds every entry's magnitude.
    """
    if isinstance(value, (str, bytes)):
        raise SJGymTypeError(f"{name}: expected a numeric array, got {value!r} (str)")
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
    if max_abs is not None and arr.size and np.abs(arr).max() > max_abs:
        raise SJGymValueError(f"{name}: expected |values| <= {max_abs:g}, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def check_scalar(
    value: Any, name: str, *, positive: bool = False, nonnegative: bool = False, max_abs: float | None = MAX_MAGNITUDE
) -> float:
    """Return ``value`` as a finite float of magnitude at most ``max_abs``, or raise naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise SJGymTypeError(f"{name}: expected a real number, got {value!r} ({type(value).__name__})")
    out = float(value)
    if not np.isfinite(out):
        raise SJGymValueError(f"{name}: expected a finite number, got {out}")
    if positive and out <= 0:
        raise SJGymValueError(f"{name}: expected > 0, got {out}")
    if nonnegative and out < 0:
        raise SJGymValueError(f"{name}: expected >= 0, got {out}")
    if max_abs is not None and abs(out) > max_abs:
        raise SJGymValueError(f"{name}: expected |value| <= {max_abs:g}, got {out}")
    return out


def frozen_set(obj: Any, field: str, value: Any) -> None:
    """Set a field of a frozen dataclass inside its ``__post_init__`` (after validation)."""
    object.__setattr__(obj, field, value)
