"""The result of a DMP roll-out: sampled time, position, velocity and acceleration."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Rollout"]


@dataclass(frozen=True, eq=False)
class Rollout:
    """A sampled motion, single or batched.

    All quantities are physical (SI): ``velocity = dx/dt`` [m/s] and
    ``acceleration = d^2x/dt^2`` [m/s^2], i.e. the DMP's tau-scaled velocity ``v`` divided
    by ``tau`` and ``dv/dt`` divided by ``tau``.

    The arrays are usually transposed views of one product (not C-contiguous); call
    ``np.ascontiguousarray`` where a C layout matters. A roll-out asked for some ``fields``
    only (``DMP.rollout(..., fields=("position",))``) holds C-contiguous arrays for those
    and ``None`` for the others.

    Attributes
    ----------
    t : ndarray, shape (n_steps,)
        Sample times [s], starting at 0.
    position : ndarray, shape (n_steps, n_dims) or (n_batch, n_steps, n_dims)
    velocity : ndarray, same shape as ``position``
    acceleration : ndarray, same shape as ``position``
        Each may be None when the roll-out was asked for other fields only.
    """

    t: np.ndarray
    position: np.ndarray | None
    velocity: np.ndarray | None
    acceleration: np.ndarray | None

    def _first(self) -> np.ndarray:
        for a in (self.position, self.velocity, self.acceleration):
            if a is not None:
                return a
        raise ValueError("a Rollout needs at least one of position, velocity, acceleration")

    @property
    def is_batch(self) -> bool:
        """True when the arrays carry a leading batch axis."""
        return self._first().ndim == 3

    @property
    def n_steps(self) -> int:
        """Number of samples in time."""
        return int(self.t.shape[0])

    @property
    def dt(self) -> float:
        """Sample period [s]."""
        return float(self.t[1] - self.t[0]) if self.t.shape[0] > 1 else 0.0

    def __getitem__(self, index: int | slice) -> "Rollout":
        """Select batch member(s): ``batch[i]`` is the single roll-out ``i``."""
        if not self.is_batch:
            raise TypeError("only a batched Rollout can be indexed")
        pick = [None if a is None else a[index] for a in (self.position, self.velocity, self.acceleration)]
        return Rollout(self.t, *pick)

    def __len__(self) -> int:
        if not self.is_batch:
            raise TypeError("a single Rollout has no length; use n_steps")
        return int(self._first().shape[0])
