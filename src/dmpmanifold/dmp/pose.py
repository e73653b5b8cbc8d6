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
from .dmp import DMP, MAX_COORDINATE, FitMethod, _tau_in_ms_hint
from .operator import (
    DEFAULT_OVERSAMPLE,
    ROLLOUT_FIELDS,
    check_dt,
    check_rollout_fields,
    prepare_field_outputs,
    time_grid,
)
from .orientation import ORIENTATION_FIELDS, OrientationDMP, OrientationRollout
from .quaternion import check_quaternions, from_matrix, rotate_track
from .rollout import Rollout
from .tdmp import start_to_goal, similarity_transforms

__all__ = ["PoseDMP", "PoseRollout", "POSE_FIELDS", "transform_pose", "landmark_rotation"]

#: the quantities a pose roll-out can return (``fields=``), as :class:`PoseRollout` names them:
#: the position part's, then the orientation part's.
POSE_FIELDS: tuple[str, ...] = ROLLOUT_FIELDS + ORIENTATION_FIELDS
#: components per sample of each of :data:`POSE_FIELDS`.
_FIELD_WIDTHS: tuple[int, ...] = (3, 3, 3, 4, 3, 3)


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

    Any of the six may be None when the roll-out was asked for other ``fields`` only
    (``PoseDMP.rollout(..., fields=("position", "orientation"))``).
    """

    orientation: np.ndarray | None
    angular_velocity: np.ndarray | None
    angular_acceleration: np.ndarray | None

    def _arrays(self) -> tuple[np.ndarray | None, ...]:
        return (self.position, self.velocity, self.acceleration,
                self.orientation, self.angular_velocity, self.angular_acceleration)

    def _first(self) -> np.ndarray:
        for a in self._arrays():
            if a is not None:
                return a
        raise ValueError("a PoseRollout needs at least one of its six quantities")

    def __getitem__(self, index: int | slice) -> "PoseRollout":
        """Select batch member(s), orientation included (see :meth:`Rollout.__getitem__`)."""
        if not self.is_batch:
            raise TypeError("only a batched PoseRollout can be indexed")
        return PoseRollout(self.t, *(None if a is None else a[index] for a in self._arrays()))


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

    def __repr__(self) -> str:
        p = self.position_dmp
        return (
            f"PoseDMP(n_basis={p.n_basis}, K={p.K}, D={p.D}, tau={p._tau}, eps={p.eps:.6g}, "
            f"ridge={p.ridge}, method={p.method!r}, fitted={self.is_fitted})"
        )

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
        fields: Any = None,
        dtype: Any = None,
        out: Any = None,
    ) -> PoseRollout:
        """Roll both parts out on one time grid, from rest.

        ``fields``, ``dtype`` and ``out`` are those of
        :meth:`DMP.rollout <dmpmanifold.dmp.dmp.DMP.rollout>`, over the six quantities of
        :data:`POSE_FIELDS`. A part none of whose quantities is named is not rolled out at
        all: ``fields=("position",)`` skips the orientation's step-by-step integration (the
        bulk of a pose roll-out's cost). Naming some of the orientation's quantities still
        integrates it in full (see :meth:`OrientationDMP.rollout
        <dmpmanifold.dmp.orientation.OrientationDMP.rollout>`). With ``dtype=np.float32`` the
        position part is computed in float32 (its operator rounded: ~1e-7 relative) and the
        orientation part in float64, cast once.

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
        fields : sequence of str, optional
            Subset of ``("position", "velocity", "acceleration", "orientation",
            "angular_velocity", "angular_acceleration")`` to compute; the others are None in
            the result. Default: all six.
        dtype : numpy.float64 or numpy.float32, optional
            Type the roll-out is returned in; default float64 (or that of ``out``).
        out : ndarray or sequence of ndarray, optional
            One array per field (in the order of ``fields``; a bare array when one field is
            asked for): shape of the result (4 components for ``orientation``, 3 for the
            others), ``dtype``, C-contiguous and writeable. Written in place; the result
            holds these very arrays.

        Returns
        -------
        PoseRollout
            Batched (leading n_batch axis) when any input is. Without ``fields``, ``dtype``
            or ``out``, a part whose inputs are all single is a read-only broadcast view of
            its one motion in a batched result; with any of them every array is
            C-contiguous and writeable (that part's motion copied into every member).

        Raises
        ------
        ValidationError
            Bad meta parameters, dt, tau or t_end; batch sizes that differ; unknown
            ``fields``; a ``dtype`` other than float64/float32; an ``out`` of the wrong
            number, shape, dtype or layout (all refused before either part is rolled out).
        """
        if fields is not None or dtype is not None or out is not None:
            return self._rollout_fields(start_position, start_quaternion, goal_position, goal_quaternion,
                                        dt, tau, t_end, fields, dtype, out)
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
                raise ValidationError(_batch_mismatch(n_p, n_o))
            n = n_p if n_p is not None else n_o
            # a single part against a batched one: read-only broadcast views, no copies
            p, v, a = (np.broadcast_to(x, (n,) + x.shape[-2:]) for x in (p, v, a))
            o, w, dw = (np.broadcast_to(x, (n,) + x.shape[-2:]) for x in (o, w, dw))
        return PoseRollout(pos.t, p, v, a, o, w, dw)

    def _rollout_fields(self, start_position: Any, start_quaternion: Any, goal_position: Any, goal_quaternion: Any,
                        dt: Any, tau: Any, t_end: Any, fields: Any, dtype: Any, out: Any) -> PoseRollout:
        """:meth:`rollout` with ``fields``, ``dtype`` or ``out``: every refusal first, then the parts."""
        pd, od = self.position_dmp, self.orientation_dmp
        # checked here for their batch shapes only: the parts get the caller's values, as
        # without the options (a quaternion renormalised twice moves by an ulp)
        x0 = pd._meta_point(start_position, pd.start_, "start")
        gp = pd._meta_point(goal_position, pd.goal_, "goal")
        q0 = od._meta(start_quaternion, od.start_, "start")
        gq = od._meta(goal_quaternion, od.goal_, "goal")
        idx = tuple(range(len(POSE_FIELDS))) if fields is None else check_rollout_fields(fields, POSE_FIELDS)
        tau_used = self.tau if tau is None else check_dt(tau, "tau")
        try:
            n_steps = time_grid(dt, tau_used if t_end is None else t_end).shape[0]
        except ValidationError as exc:
            hint = _tau_in_ms_hint(tau, self.tau)  # as the position part words it
            if hint:
                raise ValidationError(f"{exc}; {hint}") from None
            raise
        try:
            batch_p = np.broadcast_shapes(x0.shape[:-1], gp.shape[:-1])
        except ValueError:
            raise ValidationError(f"batch sizes of start {x0.shape}, goal {gp.shape} and weights "
                                  f"{np.shape(pd.weights_)} do not broadcast") from None  # the part's words
        sizes_o = {a.shape[0] for a in (q0, gq) if a.ndim == 2}
        if len(sizes_o) > 1:
            raise ValidationError(f"batch sizes of start {q0.shape}, goal {gq.shape} and weights "
                                  f"{np.shape(od.weights_)} do not match")
        n_p = batch_p[0] if batch_p else None
        n_o = sizes_o.pop() if sizes_o else None
        if n_p is not None and n_o is not None and n_p != n_o:
            raise ValidationError(_batch_mismatch(n_p, n_o))
        n = n_p if n_p is not None else n_o
        lead = () if n is None else (n,)
        shapes = [lead + (n_steps, _FIELD_WIDTHS[k]) for k in idx]
        arrays, _ = prepare_field_outputs(out, idx, shapes[0], dtype, 0, n_steps, known=POSE_FIELDS, shapes=shapes)
        quantities: list[np.ndarray | None] = [None] * len(POSE_FIELDS)
        t = None
        for part, first, single in ((0, 0, n_p is None), (1, 3, n_o is None)):
            mine = [(k, arr) for k, arr in zip(idx, arrays) if first <= k < first + 3]
            if not mine:
                continue  # none of this part's quantities named: it is not rolled out
            names = tuple(POSE_FIELDS[k] for k, _ in mine)
            # a single part in a batched pose: rolled out once into the first member, then
            # copied into the others (no temporary of the batch's size)
            targets = [arr[0] if single and n is not None else arr for _, arr in mine]
            if part == 0:
                r = pd.rollout(start_position, goal_position, dt, tau, t_end=t_end, fields=names, out=targets)
            else:
                r = od.rollout(start_quaternion, goal_quaternion, dt, tau_used, t_end=t_end, fields=names, out=targets)
            if t is not None and not np.array_equal(t, r.t):  # pragma: no cover - same time_grid
                raise ValidationError("position and orientation time grids differ")
            t = r.t
            for k, arr in mine:
                if single and n is not None:
                    arr[1:] = arr[0]
                quantities[k] = arr
        return PoseRollout(t, *quantities)


def _batch_mismatch(n_p: int, n_o: int) -> str:
    return f"batch sizes of the positions ({n_p}) and the quaternions ({n_o}) do not match"
