"""Unit quaternions for orientation DMPs: products, log/exp maps, errors, tracks (pure functions).

Conventions
-----------
* A quaternion is an array whose last axis holds ``(w, x, y, z)``, scalar first (as
  pytransform3d and movement_primitives; scipy's ``Rotation`` is scalar *last*).
* Every function broadcasts over leading axes: ``(4,)``, ``(n, 4)``, ``(n_batch, n, 4)``.
* A unit quaternion ``q`` rotates a vector ``p`` by ``q ⊗ (0, p) ⊗ q̄``; ``q`` and ``-q`` are
  the same rotation (the double cover of SO(3)).
* The angular velocity ``omega`` is the world-frame (spatial) one: ``dq/dt = ½ omega ⊗ q``
  (Ude et al. 2014, Eq. 13, with ``eta = tau omega``).

The maps follow Ude, Nemec, Petrič, Morimoto, "Orientation in Cartesian space dynamic
movement primitives", ICRA 2014, Eq. 19-20:

    log(q) = arccos(w) u / |u|        for q = (w, u),  log(1) = 0
    exp(r) = cos|r| + sin|r| r / |r|  for r in R^3,   exp(0) = 1

so that ``2 log(q)`` is the rotation vector (axis times angle) of ``q`` and ``exp(r / 2)``
the quaternion of rotation vector ``r``. :func:`quaternion_error` is Ude's orientation error
``2 log(q_g ⊗ q̄)`` taken on the short way round (the sign of ``q_g ⊗ q̄`` chosen with
``w >= 0``), which makes it the same for ``q_g`` and ``-q_g`` and at most pi long.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import as_float_array
from ..errors import ValidationError

__all__ = [
    "UNIT_NORM_TOL",
    "check_quaternions",
    "normalize",
    "multiply",
    "conjugate",
    "canonical",
    "exp",
    "log",
    "from_rotation_vector",
    "rotation_vector",
    "quaternion_error",
    "angular_distance",
    "sign_continuous",
    "angular_velocity",
    "to_matrix",
    "from_matrix",
    "rotate_track",
]

#: largest accepted deviation ``| |q| - 1 |`` of an input quaternion; inputs within it are
#: renormalised. 1e-6 admits float32 sensor data (~1e-7) and refuses a non-quaternion.
UNIT_NORM_TOL: float = 1e-6


def check_quaternions(value: Any, name: str, *, ndim: int | tuple[int, ...] | None = None,
                      tol: float = UNIT_NORM_TOL) -> np.ndarray:
    """Validate unit quaternions (last axis ``w, x, y, z``) and return them renormalised.

    Parameters
    ----------
    value : array_like, shape (..., 4)
    name : str
        The argument's name, shown in any error.
    ndim : int or tuple of int, optional
        Allowed numbers of dimensions.
    tol : float
        Largest accepted ``| |q| - 1 |``.

    Returns
    -------
    ndarray, shape (..., 4)
        ``q / |q|``.

    Raises
    ------
    ValidationError
        Not real, NaN or infinite, wrong shape, or a norm farther than ``tol`` from 1.
    """
    q = as_float_array(value, name, ndim=ndim, last_dim=4, max_abs=1e3)
    norm = np.linalg.norm(q, axis=-1)  # (...)
    bad = np.abs(norm - 1.0) > tol
    if np.any(bad):
        worst = float(np.max(np.abs(norm - 1.0)))
        raise ValidationError(
            f"{name} must be unit quaternions (w, x, y, z): {int(np.count_nonzero(bad))} have "
            f"| |q| - 1 | up to {worst:.3g}, above the tolerance {tol:.0e}"
        )
    return q / norm[..., None]


def normalize(q: np.ndarray) -> np.ndarray:
    """``q / |q|`` along the last axis (no checks; see :func:`check_quaternions`)."""
    q = np.asarray(q, dtype=np.float64)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product ``p ⊗ q`` (apply ``q`` first, then ``p``), broadcast over leading axes.

    ``(p_w q_w - p_v . q_v,  p_w q_v + q_w p_v + p_v x q_v)``.

    Parameters
    ----------
    p, q : ndarray, shape (..., 4)

    Returns
    -------
    ndarray, shape (..., 4)
    """
    p = np.asarray(p, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack(
        (
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ),
        axis=-1,
    )


def conjugate(q: np.ndarray) -> np.ndarray:
    """``q̄ = (w, -x, -y, -z)``: the inverse of a unit quaternion."""
    q = np.asarray(q, dtype=np.float64)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def canonical(q: np.ndarray) -> np.ndarray:
    """The representative with ``w >= 0`` of ``{q, -q}`` (same rotation, angle <= pi)."""
    q = np.asarray(q, dtype=np.float64)
    return np.where(q[..., :1] < 0.0, -q, q)


def exp(r: np.ndarray) -> np.ndarray:
    """Quaternion exponential of a pure quaternion ``(0, r)`` (Ude 2014, Eq. 20).

    ``exp(r) = (cos|r|, sin|r| r / |r|)``; a unit quaternion of rotation vector ``2 r``.

    Parameters
    ----------
    r : ndarray, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 4)
    """
    r = np.asarray(r, dtype=np.float64)
    n = np.linalg.norm(r, axis=-1, keepdims=True)  # (..., 1)
    # np.sinc(x) = sin(pi x) / (pi x): sin|r| / |r| without a 0/0 at r = 0
    return np.concatenate((np.cos(n), np.sinc(n / np.pi) * r), axis=-1)


def log(q: np.ndarray) -> np.ndarray:
    """Principal logarithm of a unit quaternion (Ude 2014, Eq. 19), the inverse of :func:`exp`.

    ``log(w, u) = atan2(|u|, w) u / |u|`` (= ``arccos(w) u / |u|`` for unit ``q``, computed
    with ``atan2`` to keep full precision near ``w = ±1``); ``|log q| <= pi``. ``log(q)`` and
    ``log(-q)`` differ unless ``w >= 0`` (use :func:`canonical` for the short way).
    ``log(-1)`` is undefined (any axis); 0 is returned.

    Parameters
    ----------
    q : ndarray, shape (..., 4)

    Returns
    -------
    ndarray, shape (..., 3)
    """
    q = np.asarray(q, dtype=np.float64)
    w = q[..., 0]
    v = q[..., 1:]
    n = np.linalg.norm(v, axis=-1)  # (...)
    angle = np.arctan2(n, w)  # half rotation angle, in [0, pi]
    with np.errstate(divide="ignore", invalid="ignore"):
        # n -> 0 with w > 0: atan2(n, w) / n -> 1 / w = 1
        factor = np.where(n > 1e-300, angle / np.where(n > 1e-300, n, 1.0), np.where(w > 0.0, 1.0, 0.0))
    return factor[..., None] * v


def from_rotation_vector(r: np.ndarray) -> np.ndarray:
    """Unit quaternion ``exp(r / 2)`` of the rotation vector ``r`` (axis times angle) [rad]."""
    return exp(0.5 * np.asarray(r, dtype=np.float64))


def rotation_vector(q: np.ndarray) -> np.ndarray:
    """Rotation vector ``2 log(canonical(q))`` of ``q`` (angle in [0, pi]), shape (..., 3)."""
    return 2.0 * log(canonical(q))


def quaternion_error(goal: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Orientation error ``2 log(q_g ⊗ q̄)`` of Ude 2014 (Eq. 16), the short way round.

    The rotation vector that turns ``q`` onto ``goal`` in the world frame, computed from the
    representative of ``q_g ⊗ q̄`` with ``w >= 0``: its length is the angle between the two
    orientations, in [0, pi], and it does not change when ``goal`` or ``q`` changes sign.

    Parameters
    ----------
    goal, q : ndarray, shape (..., 4), broadcast

    Returns
    -------
    ndarray, shape (..., 3) [rad]
    """
    return 2.0 * log(canonical(multiply(goal, conjugate(q))))


def angular_distance(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Angle [rad] of the rotation between orientations ``p`` and ``q``, in [0, pi].

    ``2 atan2(|vec(p ⊗ q̄)|, |w(p ⊗ q̄)|)``, insensitive to the sign of either quaternion.
    """
    d = multiply(p, conjugate(q))
    return 2.0 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0]))


def sign_continuous(q: np.ndarray) -> np.ndarray:
    """Flip signs along a track so consecutive samples lie in the same hemisphere.

    Sample ``k`` is replaced by ``-q_k`` whenever ``q_k . q_{k-1} < 0`` after the earlier
    flips (the first sample keeps its sign): a track that a sensor reports with ``w >= 0``
    (jumping from ``q`` to ``-q`` when ``w`` changes sign) becomes continuous again, and
    finite differences of it are meaningful.

    Parameters
    ----------
    q : ndarray, shape (..., n, 4)

    Returns
    -------
    ndarray, shape (..., n, 4)
    """
    q = np.asarray(q, dtype=np.float64)
    dots = np.sum(q[..., 1:, :] * q[..., :-1, :], axis=-1)  # (..., n - 1)
    step = np.where(dots < 0.0, -1.0, 1.0)
    signs = np.concatenate((np.ones(step.shape[:-1] + (1,)), np.cumprod(step, axis=-1)), axis=-1)  # (..., n)
    return q * signs[..., None]


def angular_velocity(times: np.ndarray, q: np.ndarray) -> np.ndarray:
    """World-frame angular velocity [rad/s] of a sampled orientation track.

    ``omega = vec(2 (dq/dt) ⊗ q̄)`` (from ``dq/dt = ½ omega ⊗ q``), with ``dq/dt`` by
    second-order finite differences (``np.gradient``, ``edge_order=2``; valid for non-uniform
    times) of the sign-continuous track (:func:`sign_continuous` is applied first). Error
    O(dt^2).

    Parameters
    ----------
    times : ndarray, shape (n,)
        Strictly increasing sample times [s] (not checked), n >= 3.
    q : ndarray, shape (..., n, 4)
        Unit quaternions.

    Returns
    -------
    ndarray, shape (..., n, 3)
    """
    qc = sign_continuous(q)
    dq = np.gradient(qc, np.asarray(times, dtype=np.float64), axis=-2, edge_order=2)  # (..., n, 4)
    return 2.0 * multiply(dq, conjugate(qc))[..., 1:]


def to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion, shape (..., 3, 3) (``R p = vec(q ⊗ (0, p) ⊗ q̄)``)."""
    q = np.asarray(q, dtype=np.float64)
    w, x, y, z = np.moveaxis(q, -1, 0)
    R = np.stack(
        (
            1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
        ),
        axis=-1,
    )
    return R.reshape(q.shape[:-1] + (3, 3))


def from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (``w >= 0``) of a rotation matrix, shape (..., 4).

    Shepperd's method: the largest of ``4w^2, 4x^2, 4y^2, 4z^2`` (read off the trace and the
    diagonal) is the pivot, which keeps the division well conditioned for every angle.

    Parameters
    ----------
    R : ndarray, shape (..., 3, 3)
        Rotation matrices (orthogonal, det +1; not checked).
    """
    R = np.asarray(R, dtype=np.float64)
    m = R.reshape(-1, 3, 3)
    tr = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    piv = np.stack((tr, m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]), axis=1)  # (n, 4)
    k = np.argmax(piv, axis=1)
    out = np.empty((m.shape[0], 4))
    for i in range(4):
        sel = k == i
        if not np.any(sel):
            continue
        a = m[sel]
        if i == 0:
            s = 2.0 * np.sqrt(1.0 + tr[sel])  # 4 w
            q = (0.25 * s, (a[:, 2, 1] - a[:, 1, 2]) / s, (a[:, 0, 2] - a[:, 2, 0]) / s, (a[:, 1, 0] - a[:, 0, 1]) / s)
        elif i == 1:
            s = 2.0 * np.sqrt(1.0 + a[:, 0, 0] - a[:, 1, 1] - a[:, 2, 2])  # 4 x
            q = ((a[:, 2, 1] - a[:, 1, 2]) / s, 0.25 * s, (a[:, 0, 1] + a[:, 1, 0]) / s, (a[:, 0, 2] + a[:, 2, 0]) / s)
        elif i == 2:
            s = 2.0 * np.sqrt(1.0 + a[:, 1, 1] - a[:, 0, 0] - a[:, 2, 2])  # 4 y
            q = ((a[:, 0, 2] - a[:, 2, 0]) / s, (a[:, 0, 1] + a[:, 1, 0]) / s, 0.25 * s, (a[:, 1, 2] + a[:, 2, 1]) / s)
        else:
            s = 2.0 * np.sqrt(1.0 + a[:, 2, 2] - a[:, 0, 0] - a[:, 1, 1])  # 4 z
            q = ((a[:, 1, 0] - a[:, 0, 1]) / s, (a[:, 0, 2] + a[:, 2, 0]) / s, (a[:, 1, 2] + a[:, 2, 1]) / s, 0.25 * s)
        out[sel] = np.stack(q, axis=1)
    return canonical(normalize(out)).reshape(R.shape[:-2] + (4,))


def rotate_track(q_rotation: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``q_new(t) = q_R ⊗ q(t)``: an orientation track turned by a world-frame rotation.

    A body axis ``a`` seen in the world, ``R(q(t)) a``, becomes ``R(q_R) R(q(t)) a``: the
    track turns with whatever the rotation ``q_R`` turns (e.g. a TDMP's landmark rotation
    applied to the positions).

    Parameters
    ----------
    q_rotation : ndarray, shape (4,) or (..., 1, 4)
    q : ndarray, shape (..., n, 4)

    Returns
    -------
    ndarray, shape (..., n, 4)
    """
    return multiply(q_rotation, q)
