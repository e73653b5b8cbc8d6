"""Where a task->meta map is supported: the range and the convex hull of its training inputs."""

from __future__ import annotations

import math
from decimal import ROUND_CEILING, ROUND_FLOOR, Decimal
from typing import Sequence

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from .._validation import check_columns_vary
from ..errors import ValidationError

#: the convex-hull test's allowance for the round-off of a facet's a . z + b (standardised units)
_HULL_ROUNDOFF = 1e-9
#: least spread (RMS, in units of each input's training range) of training inputs across their
#: thinnest direction: thinner, their hull is flat to within the range test's slack (1e-6)
MIN_REGION_THICKNESS: float = 1e-6


def _bound_text(x: float, digits: int, low: bool) -> str:
    """``x`` to ``digits`` significant digits (``%g``) as text that reads back inside the range
    it bounds: to nearest when that does, else rounded up (``low``) or down (a high bound)."""
    text = f"{x:.{digits}g}"
    if not math.isfinite(x) or (float(text) >= x if low else float(text) <= x):
        return text
    q = Decimal(x)  # exact: directed rounding of the double itself, not of its shortest text
    step = Decimal(1).scaleb(q.adjusted() - digits + 1)
    return f"{float(q.quantize(step, rounding=ROUND_CEILING if low else ROUND_FLOOR)):.{digits}g}"


def range_texts(value: float, low: float, high: float, digits: int = 6) -> tuple[str, str, str]:
    """``value`` and the range ``[low, high]`` it lies outside, as text for a refusal's
    ``value outside [low, high]``, in the fewest significant digits from ``digits`` up to 17
    at which both printed bounds read back inside ``[low, high]`` and numbers that differ read
    differently.

    A bound printed to nearest can read back outside its own range (the strike's learned
    ``d_m`` range ``[0.990502, 1.83122]``: its top is 1.831216..., so the printed 1.83122 was
    refused when typed back); such a bound is rounded towards the range's inside instead (the
    high bound down: 1.83121). The value keeps nearest rounding (as
    :func:`~dmpmanifold._validation.distinct_numbers`) and, reading apart from the bounds,
    reads outside them.

    Examples
    --------
    >>> range_texts(3.0, 0.99050162, 1.83121646)
    ('3', '0.990502', '1.83121')
    >>> range_texts(1.5, 0.0, 1.0)
    ('1.5', '0', '1')
    """
    xs = (float(value), float(low), float(high))
    for d in range(max(1, int(digits)), 18):
        texts = (f"{xs[0]:.{d}g}", _bound_text(xs[1], d, True), _bound_text(xs[2], d, False))
        shown = [float(t) for t in texts]
        if not xs[1] <= shown[1] <= shown[2] <= xs[2]:
            continue
        if all(texts[i] != texts[j] for i, j in ((0, 1), (0, 2), (1, 2)) if xs[i] != xs[j]):
            return texts
    return tuple(f"{x:.17g}" for x in xs)  # type: ignore[return-value]  # 17 digits read back exactly


def _hyperplane(d: int) -> str:
    return {1: "point", 2: "line", 3: "plane"}.get(d, f"{d - 1}-dimensional hyperplane")


def check_spans_region(X: np.ndarray, names: Sequence[str], source: str = "table") -> None:
    """Refuse training inputs that span no region of the input space.

    A map supports the targets inside the range and hull of its training inputs
    (:class:`TrainingSupport`); inputs that do not span a region (a column with one value,
    e.g. the same row repeated, or every row in one plane) support no target, and a map
    fitted on them predicts far off everywhere (10 identical throws: R off by about half a
    metre on real targets). Both :class:`~dmpmanifold.tasks.throw.map.TaskMetaMap` and
    :class:`~dmpmanifold.core.task_map.TaskMap` call this at ``fit``.

    Parameters
    ----------
    X : ndarray, shape (n, d)
        Finite training inputs (table units).
    names : sequence of str, length d
        Their column names, for the message.
    source : str
        Named in the message (a file or table).

    Raises
    ------
    ValidationError
        A column with the same value in every row (named, with the value), or rows that lie
        in one hyperplane of the inputs (thinner than :data:`MIN_REGION_THICKNESS`).
    """
    X = np.asarray(X, dtype=np.float64)
    d = X.shape[1]
    why = "so the map would support no target (its support is the hull of the training inputs)"
    lo, hi = check_columns_vary(X, names, source, f"the inputs span no region, {why}")
    z = (X - lo) / (hi - lo)  # (n, d), each column spanning [0, 1]
    z -= z.mean(axis=0)
    # the spread across the thinnest direction, from the d x d covariance: one pass over the
    # rows (an SVD of all n rows costs 20x more on 10^6 of them), and its round-off (~1e-8
    # here) is far below the threshold
    thinnest = math.sqrt(max(float(np.linalg.eigvalsh(z.T @ z / len(z))[0]), 0.0))
    if thinnest <= MIN_REGION_THICKNESS:
        plane = _hyperplane(d)
        raise ValidationError(f"{source}: the rows' inputs ({', '.join(names)}) all lie in one {plane}: they span "
                              f"no region of the {d} inputs, {why}; a map of {d} inputs needs rows that do not all "
                              f"lie in one {plane} (at least {d + 1})")


class TrainingSupport:
    """Range and hull of the training inputs of a map, in standardised coordinates.

    Parameters
    ----------
    inputs : ndarray, shape (n_train, n_in)
        The training inputs (table units, e.g. r_m, alpha_deg, h_m).
    names : sequence of str
        Their column names.
    range_slack : float
        Fraction of each input's range accepted beyond the training extremes (round-off).
    """

    def __init__(self, inputs: np.ndarray, names: tuple[str, ...], range_slack: float = 1e-6):
        self.inputs = np.asarray(inputs, float)  # (n_train, n_in)
        self.names = tuple(names)
        self.low = self.inputs.min(axis=0)
        self.high = self.inputs.max(axis=0)
        span = self.high - self.low
        self.scale = np.where(span > 0, span, 1.0)
        self.slack = range_slack
        z = (self.inputs - self.low) / self.scale
        # facets as half-spaces a.z + b <= 0: the inside test is one small product per query.
        # With one input the hull is the range (Qhull takes no 1-D data: "Need at least 2-D data")
        self._facets = None
        if z.shape[1] >= 2 and len(z) > z.shape[1]:
            try:
                self._facets = ConvexHull(z).equations  # (n_facets, n_in + 1)
            except QhullError:  # degenerate (e.g. a flat factorial in one input)
                pass
        # the same half-spaces on raw inputs, [a / scale | b - (a / scale) . low], so that one
        # query costs one product (equal to the standardised test to round-off)
        if self._facets is not None:
            a_raw = self._facets[:, :-1] / self.scale
            self._facets_raw = np.ascontiguousarray(np.column_stack([a_raw, self._facets[:, -1] - a_raw @ self.low]))

        self._range_floats = tuple(zip(self.low.tolist(), self.scale.tolist()))  # for surely_inside

    def surely_inside(self, x: list[float], margin: float = 1e-9) -> bool:
        """True when :meth:`in_range` and :meth:`in_hull` both accept one query, decided on
        Python floats (the run-time path of one plan; a NumPy test on a (1, n) array costs
        more than its arithmetic).

        The range test is :meth:`in_range`'s arithmetic; the hull must hold the query by more
        than ``margin`` (:meth:`hull_excess` equals :meth:`in_hull`'s test only to round-off).
        False says nothing: the caller asks the vectorised tests, which also word a refusal.

        Parameters
        ----------
        x : list of float, length n_in
            One finite query (table units).
        """
        for v, (lo, s) in zip(x, self._range_floats):
            if not -self.slack <= (v - lo) / s <= 1.0 + self.slack:
                return False
        return self.hull_excess(x) < -margin

    def holds(self, x: list[float], margin: float) -> bool:
        """True when one query lies inside what :meth:`in_range` and :meth:`in_hull` accept by
        at least ``margin`` (standardised units: fractions of each input's training range), so
        that every path that tests it -- these, :meth:`surely_inside`, a library's stacked test,
        each equal to the others only to round-off -- accepts it.

        A training input passes with any ``margin`` up to the slack (``range_slack``): the
        acceptance reaches that far beyond the training extremes and the hull's facets.

        Parameters
        ----------
        x : list of float, length n_in
            One finite query (table units).
        margin : float
            How far inside the accepted region, standardised units.
        """
        for v, (lo, s) in zip(x, self._range_floats):
            if not margin - self.slack <= (v - lo) / s <= 1.0 + self.slack - margin:
                return False
        return self.hull_excess(x) <= -margin

    @property
    def facets(self) -> np.ndarray | None:
        """The hull's half-spaces ``a . z + b <= 0`` in standardised coordinates, (n_facets, n_in + 1),
        unit normals; None when the hull is degenerate (the range is the whole test)."""
        return self._facets

    def _z(self, X: np.ndarray) -> np.ndarray:
        return (X - self.low) / self.scale

    def in_range(self, X: np.ndarray) -> np.ndarray:
        """(n,) bool: inside the per-input training range."""
        z = self._z(X)
        return np.all((z >= -self.slack) & (z <= 1 + self.slack), axis=1)

    def in_hull(self, X: np.ndarray) -> np.ndarray:
        """(n,) bool: inside the convex hull of the training inputs (range only if degenerate)."""
        if self._facets is None:
            return self.in_range(X)
        z = self._z(X)
        return np.max(z @ self._facets[:, :-1].T + self._facets[:, -1], axis=1) <= _HULL_ROUNDOFF + self.slack

    def hull_excess(self, x: list[float]) -> float:
        """How far one query lies outside what :meth:`in_hull` accepts (<= 0: inside).

        The largest ``a . z + b`` over the hull's facets less the tolerance of
        :meth:`in_hull` (over the range's bounds when the hull is degenerate), in standardised
        units; equal to that test to round-off, for a caller that decides near the boundary
        with the vectorised one.

        Parameters
        ----------
        x : list of float, length n_in
            One finite query (table units).
        """
        if self._facets is None:
            z = [(v - lo) / s for v, (lo, s) in zip(x, self._range_floats)]
            return max(max(-v - self.slack, v - 1.0 - self.slack) for v in z)
        return float((self._facets_raw @ np.array(x + [1.0])).max()) - (_HULL_ROUNDOFF + self.slack)

    def nearest(self, X: np.ndarray, keep: tuple[str, ...] = (), among: np.ndarray | None = None) -> np.ndarray:
        """(n, n_in): the training input nearest to each query (standardised distance).

        Inputs named in ``keep`` (e.g. the user's chosen height) weigh 100 times more, so
        the suggestion changes them only if no training target shares them. ``among``
        ((n_train,) bool) restricts the answer to those training inputs (e.g. the ones an
        adapter accepts), in the same standardised coordinates.
        """
        pool = self.inputs if among is None else self.inputs[np.asarray(among, dtype=bool)]
        return pool[np.argmin(self.distances2(X, pool, keep), axis=1)]

    def distances2(self, X: np.ndarray, pool: np.ndarray | None = None, keep: tuple[str, ...] = ()) -> np.ndarray:
        """(n, n_pool): the squared standardised distance of each query to each of ``pool``
        (default: the training inputs), the distance :meth:`nearest` ranks by (``keep`` as there).
        """
        pool = self.inputs if pool is None else pool
        w = np.array([100.0 if n in keep else 1.0 for n in self.names])
        # A query more than one span outside (r 1e308) is moved to one span outside: its
        # squares would overflow, and so far out that one axis would outweigh the kept ones.
        with np.errstate(over="ignore", invalid="ignore"):
            z = np.clip(self._z(X), -1.0, 2.0)
        zt = self._z(pool)
        return (w * (z[:, None, :] - zt[None, :, :]) ** 2).sum(axis=2)  # (n, n_pool)
