"""Error measures of the paper: MAE (Eq. 7) for angles, MSAE (Eq. 8) for radii and heights.

Column names carry their unit (:mod:`dmpmanifold.tasks.throw.columns`), and :func:`meta_errors`
chooses the measure from it:

========================  ==============================================================
name ends with            reported
========================  ==============================================================
``_deg`` or ``_rad``      ``{"mae": ...}`` in the column's unit (an angle: a relative
                          error of an angle near 0 is meaningless)
``_m``                    ``{"msae": ..., "mae": ...}``: MSAE as a fraction (0.03 = 3 %),
                          and MAE in metres
========================  ==============================================================

Any other suffix is refused rather than guessed.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from .._validation import as_float_array
from ..errors import ValidationError

__all__ = ["mae", "msae", "meta_errors", "ANGLE_SUFFIXES", "LENGTH_SUFFIXES"]

ANGLE_SUFFIXES: tuple[str, ...] = ("_deg", "_rad")
LENGTH_SUFFIXES: tuple[str, ...] = ("_m",)


def _pair(y_true: Any, y_pred: Any) -> tuple[np.ndarray, np.ndarray]:
    t = as_float_array(y_true, "y_true", ndim=(1, 2), min_len=1)
    p = as_float_array(y_pred, "y_pred", ndim=(1, 2), min_len=1)
    if t.shape != p.shape:
        raise ValidationError(f"y_true and y_pred must have the same shape, got {t.shape} and {p.shape}")
    return t, p


def _per_column(v: np.ndarray, one_d: bool) -> float | np.ndarray:
    if not np.all(np.isfinite(v)):
        raise ValidationError("the errors overflow float64: y values too large (or y_true too close to 0 for MSAE)")
    return float(v) if one_d else v


def mae(y_true: Any, y_pred: Any) -> float | np.ndarray:
    r"""Mean absolute error per column, Eq. 7: :math:`\frac{1}{n}\sum_t |y_t - \hat y_t|`.

    Parameters
    ----------
    y_true, y_pred : array-like of shape (n,) or (n, n_columns)

    Returns
    -------
    float for 1-D input, else ndarray of shape (n_columns,); in the unit of ``y``.
    """
    t, p = _pair(y_true, y_pred)
    with np.errstate(over="ignore", invalid="ignore"):  # checked for finiteness instead
        err = np.mean(np.abs(t - p), axis=0)
    return _per_column(err, t.ndim == 1)


def msae(y_true: Any, y_pred: Any) -> float | np.ndarray:
    r"""Mean scaled absolute error per column, Eq. 8:
    :math:`\frac{1}{n}\sum_t |y_t - \hat y_t| / y_t`.

    For radii and heights, which are positive; a fraction (0.03 = 3 %).

    Parameters
    ----------
    y_true : array-like of shape (n,) or (n, n_columns), every entry > 0
    y_pred : array-like of the same shape

    Returns
    -------
    float for 1-D input, else ndarray of shape (n_columns,)

    Raises
    ------
    ValidationError
        If any ``y_true`` is <= 0 (the ratio is undefined or changes sign).
    """
    t, p = _pair(y_true, y_pred)
    if np.any(t <= 0):
        bad = int(np.count_nonzero(t <= 0))
        raise ValidationError(f"y_true must be > 0 for MSAE (Eq. 8); {bad} value(s) are <= 0")
    with np.errstate(over="ignore", invalid="ignore"):  # checked for finiteness instead
        err = np.mean(np.abs(t - p) / t, axis=0)
    return _per_column(err, t.ndim == 1)


def meta_errors(y_true: Any, y_pred: Any, names: Sequence[str] | None = None) -> dict[str, dict[str, float]]:
    """The paper's error report per column, measure chosen by the unit suffix of the name.

    Parameters
    ----------
    y_true, y_pred : array-like of shape (n, n_columns)
        pandas DataFrames are accepted; then ``names`` defaults to ``y_true``'s columns.
    names : sequence of str, optional
        One name per column, e.g. ``("R_m", "beta_deg", "h_m")``.

    Returns
    -------
    dict
        ``{name: {"mae": ...}}`` for ``*_deg`` / ``*_rad`` and
        ``{name: {"msae": ..., "mae": ...}}`` for ``*_m`` (see the module table).
        For example ``meta_errors(Y, Y_hat, ("R_m", "beta_deg"))`` ->
        ``{"R_m": {"msae": 0.021, "mae": 0.012}, "beta_deg": {"mae": 0.8}}``.

    Raises
    ------
    ValidationError
        Shapes differ, ``names`` has the wrong length or an unknown unit suffix, or a
        ``*_m`` column of ``y_true`` is not > 0.
    """
    if names is None:
        cols = getattr(y_true, "columns", None)
        if cols is None:
            raise ValidationError("names is required unless y_true is a DataFrame with named columns")
        names = [str(c) for c in cols]
    names = [str(s) for s in names]
    t, p = _pair(y_true, y_pred)
    if t.ndim == 1:
        t, p = t[:, None], p[:, None]
    if len(names) != t.shape[1]:
        raise ValidationError(f"names must have one entry per column ({t.shape[1]}), got {len(names)}")
    out: dict[str, dict[str, float]] = {}
    for j, name in enumerate(names):
        if name.endswith(ANGLE_SUFFIXES):
            out[name] = {"mae": float(mae(t[:, j], p[:, j]))}
        elif name.endswith(LENGTH_SUFFIXES):
            try:
                rel = float(msae(t[:, j], p[:, j]))
            except ValidationError as exc:
                raise ValidationError(f"column {name!r}: {exc}") from None
            out[name] = {"msae": rel, "mae": float(mae(t[:, j], p[:, j]))}
        else:
            raise ValidationError(
                f"column {name!r} has no known unit suffix: use {' / '.join(ANGLE_SUFFIXES)} for angles "
                f"(MAE) or {' / '.join(LENGTH_SUFFIXES)} for lengths (MSAE and MAE)"
            )
    return out
