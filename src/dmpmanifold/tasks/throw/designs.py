"""Data-set designs over the meta-parameter box (paper Section 4.3).

All designs return meta parameters in SI units and radians: ``(R_m, beta_rad, h_m)``,
each of shape (n,).

- :func:`factorial`: ``q`` equally spaced values per axis, ``q^3`` tuples, used for kernel
  estimation (ordered data are fine for a least-squares fit).
- :func:`uniform`: ``n`` tuples drawn uniformly over the box with a seed, used for the
  network, the manifold analysis and test sets.
- :func:`robot`: the paper's physical design, 3 h x 3 R x 5 beta = 45 tuples.
- :func:`robot_test`: a 12-tuple test set over the robot design's range; the paper does not
  list its 12 physical test points, so we draw them uniformly with a seed.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from ..._validation import positive_int
from ...errors import ValidationError
from .columns import META_BOX

DESIGNS: tuple[str, ...] = ("factorial", "uniform", "robot", "robot_test")

MAX_DESIGN_TUPLES: int = 1_000_000
"""Most tuples a design may have (q <= 100 per axis for a factorial): a million ballistic throws
take about a minute and a gigabyte; far more would exhaust the machine before failing."""

ROBOT_H_M: tuple[float, ...] = (0.4, 0.9, 1.4)
ROBOT_R_M: tuple[float, ...] = (0.5, 0.6, 0.7)
ROBOT_BETA_DEG: tuple[float, ...] = (-10.0, -5.0, 0.0, 5.0, 10.0)
ROBOT_BOX: dict[str, tuple[float, float]] = {"R_m": (0.5, 0.7), "beta_deg": (-10.0, 10.0), "h_m": (0.4, 1.4)}

Meta = tuple[np.ndarray, np.ndarray, np.ndarray]


def _box_rad(box: Mapping[str, tuple[float, float]] | None) -> tuple[tuple[float, float], ...]:
    b = dict(META_BOX if box is None else box)
    missing = {"R_m", "beta_deg", "h_m"} - set(b)
    if missing:
        raise ValidationError(f"box needs ranges for {sorted(missing)}")
    out = []
    for key in ("R_m", "beta_deg", "h_m"):
        lo, hi = (float(v) for v in b[key])
        if not (np.isfinite(lo) and np.isfinite(hi)) or lo > hi:
            raise ValidationError(f"box[{key!r}] must be a finite (low, high) with low <= high, got {b[key]!r}")
        if key == "beta_deg":
            lo, hi = np.deg2rad(lo), np.deg2rad(hi)
        out.append((lo, hi))
    return tuple(out)


def factorial_size(q: int) -> int:
    """The number of tuples of a ``q``-level factorial, refusing sizes above :data:`MAX_DESIGN_TUPLES`."""
    q = positive_int(q, "q", minimum=2)
    if q**3 > MAX_DESIGN_TUPLES:
        raise ValidationError(
            f"q = {q} asks for {q**3:,} tuples (q^3), above the limit of {MAX_DESIGN_TUPLES:,} "
            f"(q <= {round(MAX_DESIGN_TUPLES ** (1 / 3))})"
        )
    return q**3


def factorial(q: int, box: Mapping[str, tuple[float, float]] | None = None) -> Meta:
    """Full factorial design with ``q`` equally spaced values per axis (``q^3`` tuples).

    The order is R slowest, then beta, then h (C order of ``meshgrid(..., indexing="ij")``).
    """
    q = positive_int(q, "q", minimum=2)
    factorial_size(q)
    axes = [np.linspace(lo, hi, q) for lo, hi in _box_rad(box)]
    R, beta, h = np.meshgrid(*axes, indexing="ij")
    return R.ravel(), beta.ravel(), h.ravel()


def uniform(n: int, seed: int, box: Mapping[str, tuple[float, float]] | None = None) -> Meta:
    """``n`` tuples drawn independently and uniformly over the box, reproducible by ``seed``."""
    n = positive_int(n, "n")
    if n > MAX_DESIGN_TUPLES:
        raise ValidationError(f"n = {n:,} tuples is above the limit of {MAX_DESIGN_TUPLES:,}")
    rng = np.random.default_rng(seed)
    (r0, r1), (b0, b1), (h0, h1) = _box_rad(box)
    u = rng.random((n, 3))  # (n, 3)
    return r0 + (r1 - r0) * u[:, 0], b0 + (b1 - b0) * u[:, 1], h0 + (h1 - h0) * u[:, 2]


def robot() -> Meta:
    """The paper's 45-tuple physical training design: h x R x beta = 3 x 3 x 5."""
    R, beta, h = np.meshgrid(
        np.array(ROBOT_R_M), np.deg2rad(np.array(ROBOT_BETA_DEG)), np.array(ROBOT_H_M), indexing="ij"
    )
    return R.ravel(), beta.ravel(), h.ravel()


ROBOT_TEST_SEED: int = 12
"""Seed of :func:`robot_test` when none is given."""


def robot_test(seed: int = ROBOT_TEST_SEED, n: int = 12) -> Meta:
    """A 12-tuple test set over the robot design's range (R 0.5-0.7 m, beta +-10 deg, h 0.4-1.4 m)."""
    return uniform(n, seed, ROBOT_BOX)


#: the arguments each design draws with (any other is refused, not ignored)
DESIGN_ARGS: dict[str, tuple[str, ...]] = {"factorial": ("q",), "uniform": ("n", "seed"), "robot": (),
                                           "robot_test": ("seed",)}


def refuse_unused_design_args(design: str, *, q: int | None = None, n: int | None = None,
                              seed: int | None = None, as_flags: bool = False) -> None:
    """Refuse an argument (not None) that ``design`` does not use: ignored, it would be recorded
    in the data file's metadata as if it had drawn the data (a seed that drew nothing).

    The one check of the single throw's :func:`make_design` and of ``dataset`` (the library's
    designs: their functions default ``q`` and ``seed``, so only the command line knows what
    was given). ``as_flags`` names the arguments as the command line's flags (``--design robot
    does not use --seed``). An unknown design passes: its dispatch names it.

    Raises
    ------
    ValidationError
        ``design '<name>' does not use <args>: it takes <its args>``.
    """
    takes = DESIGN_ARGS.get(design, ("q", "n", "seed"))
    unused = [k for k, v in (("q", q), ("n", n), ("seed", seed)) if v is not None and k not in takes]
    if unused:
        spell = (lambda k: f"--{k}") if as_flags else (lambda k: k)
        uses = ", ".join(map(spell, takes)) or "nothing (it is fixed)"
        what = f"--design {design}" if as_flags else f"design {design!r}"
        raise ValidationError(f"{what} does not use {', '.join(map(spell, unused))}: it takes {uses}")


def make_design(
    design: str,
    *,
    q: int | None = None,
    n: int | None = None,
    seed: int | None = None,
    box: Mapping[str, tuple[float, float]] | None = None,
) -> Meta:
    """Dispatch by name: ``factorial`` needs ``q``; ``uniform`` needs ``n`` and ``seed``;
    ``robot`` takes nothing; ``robot_test`` an optional ``seed`` (default 12).

    An argument the design does not use is refused (:func:`refuse_unused_design_args`).
    """
    refuse_unused_design_args(design, q=q, n=n, seed=seed)
    if design == "factorial":
        if q is None:
            raise ValidationError("design 'factorial' needs q (values per axis)")
        return factorial(q, box)
    if design == "uniform":
        if n is None or seed is None:
            raise ValidationError("design 'uniform' needs n (number of tuples) and seed")
        return uniform(n, seed, box)
    if design == "robot":
        return robot()
    if design == "robot_test":
        return robot_test(ROBOT_TEST_SEED if seed is None else seed)
    raise ValidationError(f"design must be one of {', '.join(DESIGNS)}; got {design!r}")
