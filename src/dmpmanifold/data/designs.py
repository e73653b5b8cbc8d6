"""Data-set designs over any box of meta parameters (paper Section 4.3, for any task).

A box is given as ``(low, high)`` arrays in table units (``ParameterSpace.low``/``high``);
every design returns an array ``(n_rows, n_params)`` in those units.

- :func:`factorial_design`: ``q`` equally spaced values per axis, box edges included,
  ``q^m`` rows, the first axis slowest (kernel estimation: a least-squares fit does not mind
  ordered data).
- :func:`uniform_design`: ``n`` rows drawn independently and uniformly in the box with
  ``numpy.random.default_rng(seed)`` (test sets, the complexity analysis, network training).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from .._validation import as_float_array, positive_int
from ..errors import ValidationError

__all__ = ["DESIGNS", "MAX_DESIGN_ROWS", "check_seed", "factorial_design", "uniform_design", "make_meta_design"]

DESIGNS: tuple[str, ...] = ("factorial", "uniform")
#: most rows of one design (as the throw's data sets: 10^6 executions)
MAX_DESIGN_ROWS: int = 1_000_000


def check_seed(seed: Any, name: str = "seed") -> int:
    """``seed`` as a Python int for ``numpy.random.default_rng``, or a ValidationError naming ``name``.

    The one check of a user's seed (designs, data sets, simulated throws): NumPy's own errors
    ("expected non-negative integer", "SeedSequence expects int") name no argument, and
    ``1.5`` or ``"1"`` must not be cast silently into another stream.

    Parameters
    ----------
    seed : int
        A non-negative integer (Python or NumPy; not a bool).
    name : str
        The argument's name, shown in the error.

    Returns
    -------
    int

    Raises
    ------
    ValidationError
        ``seed`` is not an integer, is a boolean, or is negative.
    """
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValidationError(f"{name} must be a non-negative integer, got {seed!r}")
    return int(seed)


def _box(low: Any, high: Any) -> tuple[np.ndarray, np.ndarray]:
    # strings and bools (also one among numbers, [True, 0.5]) are refused, not cast; the shape
    # and finiteness are checked below, with the box's own message
    lo = np.atleast_1d(as_float_array(low, "low", allow_nonfinite=True))
    hi = np.atleast_1d(as_float_array(high, "high", allow_nonfinite=True))
    if lo.ndim != 1 or lo.shape != hi.shape or lo.size == 0:
        raise ValidationError(f"a box needs low and high of one equal length, got shapes {lo.shape} and {hi.shape}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo < hi)):
        raise ValidationError(f"a box needs finite low < high on every axis, got low {lo.tolist()}, high {hi.tolist()}")
    return lo, hi


def _levels(q: int | Sequence[int], m: int) -> list[int]:
    if isinstance(q, (list, tuple, np.ndarray)):
        if len(q) != m:
            raise ValidationError(f"q must be one integer or one per axis ({m}), got {list(q)}")
        return [positive_int(v, f"q[{i}]", minimum=2, maximum=MAX_DESIGN_ROWS) for i, v in enumerate(q)]
    k = positive_int(q, "q", minimum=2, maximum=MAX_DESIGN_ROWS)
    return [k] * m


def factorial_design(low: Any, high: Any, q: int | Sequence[int]) -> np.ndarray:
    """``q`` (or ``q[i]``) equally spaced values per axis, edges included; the first axis slowest.

    Returns
    -------
    ndarray, shape (prod(q), m)
    """
    lo, hi = _box(low, high)
    levels = _levels(q, lo.size)
    n = int(np.prod(np.asarray(levels, dtype=np.float64)))
    if n > MAX_DESIGN_ROWS:
        raise ValidationError(f"a factorial design of {'x'.join(map(str, levels))} = {n} rows exceeds {MAX_DESIGN_ROWS}")
    axes = [np.linspace(a, b, k) for a, b, k in zip(lo, hi, levels)]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([g.ravel() for g in grid])  # (n, m)


def uniform_design(low: Any, high: Any, n: int, seed: int) -> np.ndarray:
    """``n`` rows uniform in the box, drawn by ``numpy.random.default_rng(seed)``.

    Returns
    -------
    ndarray, shape (n, m)
    """
    lo, hi = _box(low, high)
    n = positive_int(n, "n", minimum=1, maximum=MAX_DESIGN_ROWS)
    rng = np.random.default_rng(check_seed(seed))
    return lo + (hi - lo) * rng.random((n, lo.size))  # (n, m)


def make_meta_design(low: Any, high: Any, design: str = "factorial", *, q: int | Sequence[int] = 5,
                     n: int | None = None, seed: int = 0) -> np.ndarray:
    """The design named ``design`` (``"factorial"`` with ``q``, ``"uniform"`` with ``n`` and ``seed``)."""
    if design == "factorial":
        return factorial_design(low, high, q)
    if design == "uniform":
        if n is None:
            raise ValidationError("n is required for design='uniform' (the number of rows)")
        return uniform_design(low, high, n, seed)
    raise ValidationError(f"design must be one of {', '.join(DESIGNS)}, got {design!r}")
