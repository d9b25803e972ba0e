"""Input checks shared by the public entry points.

Each ``check_*`` validates one value, raises :class:`InvalidInputError` with a message that
names the parameter and what was expected, and returns the cleaned value.
"""

from __future__ import annotations

import math
import os
import tempfile
from enum import StrEnum
from pathlib import Path
from typing import TypeVar

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .errors import InvalidInputError


def _is_real_scalar(value: object) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


def check_finite(name: str, value: object) -> float:
    """Return ``value`` as a float, which must be a finite real number."""
    if not _is_real_scalar(value):
        raise InvalidInputError(f"{name}: expected a finite number, got {value!r}")
    out = float(value)  # type: ignore[arg-type]
    if not math.isfinite(out):
        raise InvalidInputError(f"{name}: expected a finite number, got {out!r}")
    return out


def check_positive(name: str, value: object) -> float:
    """Return ``value`` as a float, which must be finite and > 0."""
    if not _is_real_scalar(value) or not math.isfinite(float(value)):  # type: ignore[arg-type]
        raise InvalidInputError(f"{name}: expected a finite number > 0, got {value!r}")
    out = float(value)  # type: ignore[arg-type]
    if out <= 0.0:
        raise InvalidInputError(f"{name}: expected a finite number > 0, got {out!r}")
    return out


def check_fraction(name: str, value: object) -> float:
    """Return ``value`` as a float in (0, 1]."""
    out = check_positive(name, value)
    if out > 1.0:
        raise InvalidInputError(f"{name}: expected a number in (0, 1], got {out!r}")
    return out


def check_nonnegative(name: str, value: object) -> float:
    """Return ``value`` as a float, which must be finite and >= 0."""
    if not _is_real_scalar(value) or not math.isfinite(float(value)):  # type: ignore[arg-type]
        raise InvalidInputError(f"{name}: expected a finite number >= 0, got {value!r}")
    out = float(value)  # type: ignore[arg-type]
    if out < 0.0:
        raise InvalidInputError(f"{name}: expected a finite number >= 0, got {out!r}")
    return out


_Member = TypeVar("_Member", bound=StrEnum)


def check_member(name: str, value: object, kind: type[_Member]) -> _Member:
    """``value`` as a member of the string enumeration ``kind`` (a member or its string)."""
    try:
        return kind(str(value))
    except ValueError:
        expected = ", ".join(m.value for m in kind)
        raise InvalidInputError(f"{name}: expected one of {expected}, got {value!r}") from None


def check_int(name: str, value: object, minimum: int) -> int:
    """Return ``value`` as an int, which must be an integer >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InvalidInputError(f"{name}: expected an integer >= {minimum}, got {value!r}")
    return int(value)


def check_array(
    name: str, value: npt.ArrayLike, last_dim: int | None = None, min_rows: int = 0
) -> NDArray[np.float64]:
    """Return ``value`` as a finite float array, optionally with a fixed last dimension."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name}: expected an array of numbers, got {value!r}") from exc
    if last_dim is not None and (arr.ndim == 0 or arr.shape[-1] != last_dim):
        raise InvalidInputError(
            f"{name}: expected an array whose last axis has length {last_dim}, got shape {arr.shape}"
        )
    if arr.ndim > 0 and min_rows and arr.shape[0] < min_rows:
        raise InvalidInputError(
            f"{name}: expected at least {min_rows} entries along the first axis, got {arr.shape[0]}"
        )
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name}: expected finite numbers, got non-finite values")
    return arr


def check_output_dir(name: str, path: str | os.PathLike[str]) -> Path:
    """Return ``path`` as a :class:`~pathlib.Path` to a directory that can be written.

    The directory may exist or not; where it does not, its nearest existing ancestor must be
    a writable directory, in which it would be created. Nothing is left behind: whether the
    directory can be written is probed with a temporary file that is removed at once.
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise InvalidInputError(f"{name}: expected a directory, got {str(out)!r}, an existing file")
    base = out
    while not base.exists() and base != base.parent:
        base = base.parent
    if not base.is_dir():
        raise InvalidInputError(
            f"{name}: cannot create the directory {str(out)!r}: {str(base)!r} is an existing file"
        )
    try:
        with tempfile.TemporaryFile(dir=base):
            pass
    except OSError as exc:
        what = "write to" if base == out else f"create {str(out)!r} in"
        raise InvalidInputError(
            f"{name}: expected a writable directory, cannot {what} {str(base)!r} ({exc.strerror})"
        ) from None
    return out
