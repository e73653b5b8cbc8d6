"""Input checks shared by every public function: one place, one wording of the errors."""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import ValidationError


def as_float_array(
    value: Any,
    name: str,
    *,
    ndim: int | tuple[int, ...] | None = None,
    last_dim: int | None = None,
    min_len: int | None = None,
    allow_nonfinite: bool = False,
) -> np.ndarray:
    """Convert ``value`` to a float64 array and check it, naming ``name`` in any error.

    Parameters
    ----------
    value : array_like
        The user's input.
    name : str
        The argument's name as the user wrote it (shown in the error).
    ndim : int or tuple of int, optional
        Allowed numbers of dimensions.
    last_dim : int, optional
        Required size of the last axis.
    min_len : int, optional
        Minimum size of the first axis.
    allow_nonfinite : bool
        Accept NaN/inf (default: refuse them).
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"{name} must be numeric, got {type(value).__name__}: {exc}") from None
    if ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else tuple(ndim)
        if arr.ndim not in allowed:
            want = " or ".join(str(a) for a in allowed)
            raise ValidationError(f"{name} must have {want} dimension(s), got shape {arr.shape}")
    if last_dim is not None and (arr.ndim == 0 or arr.shape[-1] != last_dim):
        raise ValidationError(f"{name} must have last dimension {last_dim}, got shape {arr.shape}")
    if min_len is not None and (arr.ndim == 0 or arr.shape[0] < min_len):
        raise ValidationError(f"{name} needs at least {min_len} entries along axis 0, got shape {arr.shape}")
    if not allow_nonfinite and not np.all(np.isfinite(arr)):
        bad = int(np.size(arr) - np.count_nonzero(np.isfinite(arr)))
        raise ValidationError(f"{name} contains {bad} NaN or infinite value(s)")
    return arr


def positive_float(value: Any, name: str) -> float:
    """Return ``value`` as a finite float > 0 or raise naming ``name``."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValidationError(f"{name} must be a positive number, got {value!r}") from None
    if not np.isfinite(x) or x <= 0.0:
        raise ValidationError(f"{name} must be a finite number > 0, got {value!r}")
    return x


def nonnegative_float(value: Any, name: str) -> float:
    """Return ``value`` as a finite float >= 0 or raise naming ``name``."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValidationError(f"{name} must be a non-negative number, got {value!r}") from None
    if not np.isfinite(x) or x < 0.0:
        raise ValidationError(f"{name} must be a finite number >= 0, got {value!r}")
    return x


def positive_int(value: Any, name: str, minimum: int = 1) -> int:
    """Return ``value`` as an int >= ``minimum`` or raise naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValidationError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if int(value) < minimum:
        raise ValidationError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)
