"""Pose DMP: our position :class:`~dmpmanifold.dmp.dmp.DMP` and an :class:`OrientationDMP` in step.

Position (Hoffmann et al. 2009, paper Eq. 1-2) and orientation (Ude et al. 2014 in the same
gains form, :mod:`dmpmanifold.dmp.orientation`) share K, D, tau, eps and the basis, hence one
phase ``s(t) = exp(-eps t / tau)``: sampled on one time grid the two parts are in step at
every sample. The position part is the existing exact-operator DMP, not a re-implementation.

The TDMP landmark transform applies to the pose (:func:`transform_pose`): a typical pose
trajectory ``(Y, q(t))`` mapped to a new start/goal position by the similarity
``S = k R`` of :func:`~dmpmanifold.dmp.tdmp.similarity_transforms` becomes

    Y' = x0' + (Y - y0) S^T,        q'(t) = q_R ⊗ q(t)     (q_R the quaternion of R),

so a tool axis seen in the world turns with the path (``R(q') a = R R(q) a``).
:meth:`PoseDMP.fit_transformed` refits to it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validation import as_float_array
from ..errors import ValidationError
from .basis import DEFAULT_OVERLAP
from .dmp import DMP, MAX_COORDINATE, FitMethod
from .operator import DEFAULT_OVERSAMPLE
from .orientation import OrientationDMP, OrientationRollout
from .quaternion import check_quaternions, from_matrix, rotate_track
from .rollout import Rollout
from .tdmp import start_to_goal, similarity_transforms

__all__ = ["PoseDMP", "PoseRollout", "transform_pose", "landmark_rotation"]


@dataclass(frozen=True, eq=False)
class PoseRollout(Rollout):
    """A sampled pose motion, single or batched (physical units, world frame).

    Attributes
    ----------
    t : ndarray, shape (n_steps,)
        Sample times [s], from 0.
    position, velocity, acceleration : ndarray, shape (n_steps, 3) or (n_batch, n_steps, 3)
        [m], [m/s], [m/s^2].
    orientation : ndarray, shape (n_steps, 4) or (n_batch, n_steps, 4)
        Unit quaternions ``w, x, y, z`` (sign-continuous).
    angular_velocity, angular_acceleration : ndarray, shape (n_steps, 3) or (n_batch, n_steps, 3)
        [rad/s], [rad/s^2].
    """

    orientation: np.ndarray
    angular_velocity: np.ndarray
    angular_acceleration: np.ndarray

    def __getitem__(self, index: int | slice) -> "PoseRollout":
        """Select batch member(s), orientation included (see :meth:`Rollout.__getitem__`)."""
        if not self.is_batch:
            raise TypeError("only a batched PoseRollout can be indexed")
        return PoseRollout(self.t, self.position[index], self.velocity[index], self.acceleration[index],
                           self.orientation[index], self.angular_velocity[index], self.angular_acceleration[index])


def landmark_rotation(S: np.ndarray) -> np.ndarray:
    """Rotation quaternion ``q_R`` of a TDMP similarity ``S = k R`` (k >= 0), shape (..., 4).

    ``k = det(S)^(1/3)``; ``S = 0`` (new goal at the new start) has no rotation: identity.

    Parameters
    ----------
    S : ndarray, shape (..., 3, 3)
    """
    S = np.asarray(S, dtype=np.float64)
    k = np.cbrt(np.linalg.det(S))  # (...)
    safe = np.where(k > 0.0, k, 1.0)
    R = np.where((k > 0.0)[..., None, None], S / safe[..., None, None], np.eye(3))
    return from_matrix(R)


def transform_pose(
    positions: Any, quaternions: Any, start_position: Any, goal_position: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Map a typical pose trajectory to a new start/goal position (TDMP similarity transform).

    ``S = (|b| / |a|) R`` with ``a = Y[-1] - Y[0]``, ``b = goal - start`` and R the minimal
    rotation taking a onto b (:func:`~dmpmanifold.dmp.tdmp.similarity_transforms`); then
    ``Y' = start + (Y - Y[0]) S^T`` and ``q'(t) = q_R ⊗ q(t)``.

    Parameters
    ----------
    positions : array_like, shape (n, 3)
    quaternions : array_like, shape (n, 4)
        Unit quaternions ``w, x, y, z``.
    start_position, goal_position : array_like, shape (3,)

    Returns
    -------
    positions : ndarray, shape (n, 3)
    quaternions : ndarray, shape (n, 4)
    q_R : ndarray, shape (4,)
        The landmark rotation applied to the orientation.

    Raises
    ------
    ValidationError
        Bad shapes or values, or ``positions`` that end where they start (to 1e-9 of their
        extent: the transform needs a start-to-goal vector).
    """
    y = as_float_array(positions, "positions", ndim=2, last_dim=3, min_len=2, max_abs=MAX_COORDINATE)
    q = check_quaternions(quaternions, "quaternions", ndim=2)
    if q.shape[0] != y.shape[0]:
        raise ValidationError(f"quaternions has {q.shape[0]} samples, positions has {y.shape[0]}")
    x0 = as_float_array(start_position, "start_position", ndim=1, last_dim=3, max_abs=MAX_COORDINATE)
    g = as_float_array(goal_position, "goal_position", ndim=1, last_dim=3, max_abs=MAX_COORDINATE)
    a = start_to_goal(y, "positions")  # (3,); refuses a (nearly) closed path, as TDMP does
    S = similarity_transforms(a, (g - x0)[None, :])[0]  # (3, 3)
    q_R = landmark_rotation(S)  # (4,)
    return x0 + (y - y[0]) @ S.T, rotate_track(q_R, q), q_R


class PoseDMP:
    """Position + orientation DMP sharing one phase.

    Parameters
    ----------
    n_basis, K, D, tau, eps, ridge, overlap
        Shared by both parts, as for :class:`~dmpmanifold.dmp.dmp.DMP` (K = 150, D = 24.9
        in the paper).
    method : {"trajectory", "forcing"}
        Fit method of the position part (the orientation part always regresses the forcing
        term). ``"trajectory"`` needs uniformly sampled times.
    oversample : int
        Position operator oversampling.

    Attributes
    ----------
    position_dmp : DMP
        The position part (3-D).
    orientation_dmp : OrientationDMP
        The orientation part.

    Examples
    --------
    >>> import dmpmanifold as dm
    >>> pose = dm.PoseDMP(n_basis=30, K=150.0, D=24.9, tau=5.0)
    >>> pose.fit(t, positions, quaternions)                        # doctest: +SKIP
    >>> r = pose.rollout(goal_position=g, goal_quaternion=qg)      # doctest: +SKIP
    >>> r.position.shape, r.orientation.shape                      # doctest: +SKIP
    ((5001, 3), (5001, 4))
    """

    def __init__(
        self,
        n_basis: int = 30,
        K: float = 150.0,
        D: float = 24.9,
        tau: float | None = None,
        eps: float | None = None,
        ridge: float = 0.0,
        *,
        overlap: float = DEFAULT_OVERLAP,
        method: FitMethod = "trajectory",
        oversample: int = DEFAULT_OVERSAMPLE,
    ) -> None:
        self.position_dmp = DMP(3, n_basis, K, D, tau, eps, ridge, overlap=overlap, method=method, oversample=oversample)
        self.orientation_dmp = OrientationDMP(n_basis, K, D, tau, eps, ridge, overlap=overlap)

    n_basis = property(lambda self: self.position_dmp.n_basis)
    K = property(lambda self: self.position_dmp.K)
    D = property(lambda self: self.position_dmp.D)
    eps = property(lambda self: self.position_dmp.eps)

    @property
    def tau(self) -> float:
        """Time constant of :meth:`rollout` [s] (the same for both parts)."""
        return self.position_dmp.tau

    @tau.setter
    def tau(self, value: float | None) -> None:
        self.position_dmp.tau = value
        self.orientation_dmp.tau = value

    @property
    def is_fitted(self) -> bool:
        return self.position_dmp.is_fitted and self.orientation_dmp.is_fitted

    def fit(self, t: Any, positions: Any, quaternions: Any) -> "PoseDMP":
        """Fit both parts to one pose demonstration.

        Parameters
        ----------
        t : array_like, shape (T,)
            Strictly increasing sample times [s].
        positions : array_like, shape (T, 3)
            [m].
        quaternions : array_like, shape (T, 4)
            Unit quaternions ``w, x, y, z`` (sign flips along the track are allowed).

        Returns
        -------
        PoseDMP
            ``self``.

        Raises
        ------
        ValidationError
            Wrong shapes, a sample-count mismatch, bad times, non-unit or NaN quaternions.

        Warns
        -----
        TimePrecisionWarning
            Once, as :meth:`OrientationDMP.fit <dmpmanifold.dmp.orientation.OrientationDMP.fit>`:
            the times are stored more coarsely than 1e-3 of their smallest step and not
            uniform to their precision (float32 at 1000 s).
        """
        return self._fit(t, positions, quaternions, stacklevel=3)

    def _fit(self, t: Any, positions: Any, quaternions: Any, *, stacklevel: int) -> "PoseDMP":
        """:meth:`fit`, whose TimePrecisionWarning goes ``stacklevel`` frames up (as for
        :func:`warnings.warn` called here): 3 from ``fit`` or ``fit_transformed``."""
        y = as_float_array(positions, "positions", ndim=2, last_dim=3, max_abs=MAX_COORDINATE)
        q = check_quaternions(quaternions, "quaternions", ndim=2)
        if q.shape[0] != y.shape[0]:
            raise ValidationError(f"quaternions has {q.shape[0]} samples, positions has {y.shape[0]}")
        # orientation first: it validates t as well, and a failure leaves neither part changed
        orientation = OrientationDMP(self.n_basis, self.K, self.D, self.orientation_dmp._tau, self.eps,
                                     self.orientation_dmp.ridge, overlap=self.orientation_dmp.overlap)
        # one warning: the orientation fit always differentiates the times, and the position fit
        # would tell of the same times in the same words. q is checked (and renormalised) once,
        # above: the weights are then OrientationDMP().fit's on the same input, bit for bit
        orientation._fit(t, q, stacklevel=stacklevel + 1, checked=True)
        self.position_dmp._fit(t, y, stacklevel=None)
        self.orientation_dmp = orientation
        return self

    def fit_transformed(
        self, t: Any, positions: Any, quaternions: Any, start_position: Any, goal_position: Any
    ) -> "PoseDMP":
        """Fit to a typical pose trajectory mapped to new landmarks (:func:`transform_pose`).

        The fitted ``start_``/``goal_`` of both parts are then the transformed ones, so
        :meth:`rollout` without arguments runs the adapted motion.
        """
        y, q, _ = transform_pose(positions, quaternions, start_position, goal_position)
        return self._fit(t, y, q, stacklevel=3)

    def rollout(
        self,
        start_position: Any = None,
        start_quaternion: Any = None,
        goal_position: Any = None,
        goal_quaternion: Any = None,
        dt: float = 0.001,
        tau: float | None = None,
        *,
        t_end: float | None = None,
    ) -> PoseRollout:
        """Roll both parts out on one time grid, from rest.

        Parameters
        ----------
        start_position, goal_position : array_like, shape (3,) or (n_batch, 3), optional
            [m]; default the fitted ones.
        start_quaternion, goal_quaternion : array_like, shape (4,) or (n_batch, 4), optional
            Unit quaternions ``w, x, y, z``; default the fitted ones.
        dt : float
            Sample period [s].
        tau : float, optional
            Time constant [s]; default :attr:`tau`.
        t_end : float, optional
            Last sample time [s]; default tau.

        Returns
        -------
        PoseRollout
            Batched (leading n_batch axis) when any input is.
        """
        pos = self.position_dmp.rollout(start_position, goal_position, dt, tau, t_end=t_end)
        tau_used = self.tau if tau is None else tau
        rot: OrientationRollout = self.orientation_dmp.rollout(start_quaternion, goal_quaternion, dt, tau_used, t_end=t_end)
        if pos.t.shape != rot.t.shape or not np.array_equal(pos.t, rot.t):  # pragma: no cover - same time_grid
            raise ValidationError("position and orientation time grids differ")
        p, v, a = pos.position, pos.velocity, pos.acceleration
        o, w, dw = rot.orientation, rot.angular_velocity, rot.angular_acceleration
        if p.ndim == 3 or o.ndim == 3:
            n_p = p.shape[0] if p.ndim == 3 else None
            n_o = o.shape[0] if o.ndim == 3 else None
            if n_p is not None and n_o is not None and n_p != n_o:
                raise ValidationError(
                    f"batch sizes of the positions ({n_p}) and the quaternions ({n_o}) do not match"
                )
            n = n_p if n_p is not None else n_o
            # a single part against a batched one: read-only broadcast views, no copies
            p, v, a = (np.broadcast_to(x, (n,) + x.shape[-2:]) for x in (p, v, a))
            o, w, dw = (np.broadcast_to(x, (n,) + x.shape[-2:]) for x in (o, w, dw))
        return PoseRollout(pos.t, p, v, a, o, w, dw)
