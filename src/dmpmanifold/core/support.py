"""Where a task->meta map is supported: the range and the convex hull of its training inputs."""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

#: the convex-hull test's allowance for the round-off of a facet's a . z + b (standardised units)
_HULL_ROUNDOFF = 1e-9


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
        # facets as half-spaces a.z + b <= 0: the inside test is one small product per query
        try:
            self._facets = ConvexHull(z).equations if len(z) > z.shape[1] else None  # (n_facets, n_in + 1)
        except QhullError:  # degenerate (e.g. a flat factorial in one input)
            self._facets = None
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
        w = np.array([100.0 if n in keep else 1.0 for n in self.names])
        # A query more than one span outside (r 1e308) is moved to one span outside: its
        # squares would overflow, and so far out that one axis would outweigh the kept ones.
        with np.errstate(over="ignore", invalid="ignore"):
            z = np.clip(self._z(X), -1.0, 2.0)
        pool = self.inputs if among is None else self.inputs[np.asarray(among, dtype=bool)]
        zt = self._z(pool)
        d2 = (w * (z[:, None, :] - zt[None, :, :]) ** 2).sum(axis=2)  # (n, n_pool)
        return pool[np.argmin(d2, axis=1)]
