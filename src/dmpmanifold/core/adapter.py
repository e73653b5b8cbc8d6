"""Run time for any task: a target (task parameters by name) -> meta parameters -> DMP motion.

``plan`` checks the target against the learned support (the range and the convex hull of the
training targets) and refuses outside it with :class:`~dmpmanifold.errors.OutOfManifoldError`
naming the reason and the nearest supported target; predicts the meta parameters with the map;
optionally refines them by Gauss-Newton steps through the task's forward model; turns them
into landmarks with the task's rule (start, goal and, when the task varies it, the time
constant tau); refits the typical trajectory's DMP for them (TDMP) and rolls it out over
``[0, tau]`` (the same path in time ``t tau_typ / tau``: velocities scale by
``tau_typ / tau``); predicts the outcome with the forward model and checks feasibility when the
task has them (an infeasible motion is an :class:`~dmpmanifold.errors.UnreachableError`).

Outcome tolerance. A task that declares one (:attr:`Task.outcome_tolerance
<dmpmanifold.core.task.Task.outcome_tolerance>`, an
:class:`~dmpmanifold.core.task.OutcomeTolerance`; the throw's is the single-throw adapter's
2 % / 1 deg) has every plan's predicted outcome compared with the target: a plan that misses
by more is refused with :class:`~dmpmanifold.errors.OutOfManifoldError` (the map is not
supported there, even inside the hull of its data), naming each parameter missed, its
predicted value, the target and the tolerance, and the nearest training target whose own plan
meets the tolerance. ``plan(..., allow_miss=True)`` returns such a plan flagged instead
(:attr:`TaskPlan.flags`), for evaluations that must score every target. A task without a
tolerance is planned as before.

Pose. When the typical trajectory carries an orientation track ``q(t)`` (unit quaternions,
:class:`~dmpmanifold.core.task.Typical`), the TDMP's landmark transform applies to the pose:
the positions are mapped by the similarity ``S = k R`` exactly as without orientation (the
same numbers), and the orientation is turned by the same rotation,

    q'(t) = q_R ⊗ q(t),        q_R = the quaternion of R = S / det(S)^(1/3),

so a tool axis ``a`` seen in the world, ``R(q'(t)) a = R R(q(t)) a``, turns with the path.
An :class:`~dmpmanifold.dmp.orientation.OrientationDMP` with the position DMP's K, D, eps,
basis and tau (one phase ``s = exp(-eps t / tau)``) is refitted to ``q'(t)`` and rolled out on
the position's time grid; the plan's motion is then a :class:`~dmpmanifold.dmp.pose.PoseRollout`.
The orientation DMP is equivariant under a constant world rotation (its error
``2 log(g ⊗ q̄)`` and ``omega`` both turn by R), so the refitted weights are ``R W`` and the
roll-out is ``q_R ⊗`` the typical one to round-off (tested) -- the orientation analogue of the
TDMP's ``W' = S W``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial
from typing import Any, Callable, Mapping, NamedTuple

import numpy as np

from .._validation import check_bool, distinct_numbers
from .support import TrainingSupport, range_texts
from ..dmp import TDMP
from ..dmp.orientation import OrientationDMP
from ..dmp.pose import PoseRollout, landmark_rotation
from ..dmp.quaternion import rotate_track
from ..dmp.rollout import Rollout
from ..errors import OutOfManifoldError, OutOfRangeError, UnreachableError, ValidationError
from .spaces import ParameterSpace, target_slip_hint, unit_of
from .task import ORIENTATION_COLUMNS, Landmarks, OutcomeTolerance, checked_outcomes
from .task_map import TaskMap

__all__ = ["TaskAdapter", "TaskPlan", "target_values", "check_refine", "named_values", "suggested_values"]

_MAX_REFINE = 50
#: the step of a refine step's central differences, in meta box widths
_H = 1e-6
#: most training targets, nearest first, whose own plan a refusal tries for one that meets the
#: outcome tolerance before it names the nearest anyway. Each try is a prediction and a forward
#: call (0.05-0.3 ms), remembered per adapter and refine: at the edge of a coarse map's data
#: the first that meets can be the 45th nearest (a lob's corner, unrefined), so the bound is
#: about the data set's size, not a handful
_NEAREST_TRIES = 2000
#: significant digits a refusal's suggestion is rounded to, fewest first: the first whose
#: rounded values plan is named (17 is the training target itself)
_SUGGESTION_DIGITS = range(6, 18)


@dataclass(frozen=True, eq=False)
class TaskPlan:
    """One planned motion.

    Attributes
    ----------
    target : dict
        The requested task parameters (table units).
    meta : dict
        Meta parameters by name (table units, e.g. ``goal_x_m``).
    meta_si : ndarray, shape (m,)
    start, goal : ndarray, shape (D,)
        The landmarks (SI).
    weights : ndarray, shape (D, n_basis)
        The refitted DMP weights.
    motion : Rollout or PoseRollout
        t [s], position, velocity, acceleration (SI), (T, D). A
        :class:`~dmpmanifold.dmp.pose.PoseRollout` when the typical trajectory carries an
        orientation: also ``orientation`` (T, 4) unit quaternions w, x, y, z,
        ``angular_velocity`` [rad/s] and ``angular_acceleration`` [rad/s^2] (T, 3), world frame.
    predicted : dict or None
        The forward model's outcome (table units), None without a forward model.
    refine_steps : int
        Gauss-Newton steps taken.
    feasible : bool or None
        The task's check; None without one.
    reason : str
    axes : tuple of str
        The typical trajectory's axis names.
    tau_s : float
        The motion's time constant = its duration [s] (the typical duration unless the task's
        landmarks set it).
    start_orientation, goal_orientation : ndarray, shape (4,), or None
        The orientation DMP's landmarks ``q_R ⊗ q_typ(0)``, ``q_R ⊗ q_typ(end)`` (w, x, y, z);
        None without an orientation track.
    orientation_weights : ndarray, shape (3, n_basis), or None
        The refitted orientation DMP weights (``R W_typ`` to round-off).
    landmark_rotation_q : ndarray, shape (4,), or None
        ``q_R``, the rotation of the TDMP's similarity transform (w >= 0).
    flags : tuple of str
        Checks waived for this plan, each the refusal it would have been: the predicted outcome
        missing the task's tolerance, with ``plan(..., allow_miss=True)``. Empty otherwise.
    """

    target: dict[str, float]
    meta: dict[str, float]
    meta_si: np.ndarray
    start: np.ndarray
    goal: np.ndarray
    weights: np.ndarray
    motion: Rollout | PoseRollout
    predicted: dict[str, float] | None = None
    refine_steps: int = 0
    feasible: bool | None = None
    reason: str = ""
    axes: tuple[str, ...] = field(default=())
    tau_s: float | None = None
    start_orientation: np.ndarray | None = None
    goal_orientation: np.ndarray | None = None
    orientation_weights: np.ndarray | None = None
    landmark_rotation_q: np.ndarray | None = None
    flags: tuple[str, ...] = ()

    @property
    def flagged(self) -> bool:
        """Whether a check was waived for this plan (:attr:`flags`)."""
        return bool(self.flags)

    @property
    def has_orientation(self) -> bool:
        """Whether the motion is a pose (the typical trajectory carries an orientation track)."""
        return self.goal_orientation is not None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (no sampled arrays beyond the landmarks).

        With an orientation track also ``start_orientation``, ``goal_orientation`` and
        ``landmark_rotation`` as ``{qw_nd: .., qx_nd: .., qy_nd: .., qz_nd: ..}``, and
        ``landmark_rotation_deg`` (its angle); without one the keys are as before. A flagged
        plan (:attr:`flags`) also has ``flags``, the list of waived checks' reasons.
        """
        d = {
            "target": dict(self.target),
            "meta": dict(self.meta),
            "start": {a: float(v) for a, v in zip(self.axes, self.start)},
            "goal": {a: float(v) for a, v in zip(self.axes, self.goal)},
            "predicted": None if self.predicted is None else dict(self.predicted),
            "refine_steps": int(self.refine_steps),
            "feasible": self.feasible,
            "reason": self.reason,
            "n_samples": int(self.motion.n_steps),
            "duration_s": float(self.motion.t[-1]),
            "tau_s": None if self.tau_s is None else float(self.tau_s),
            "weights_shape": list(self.weights.shape),
        }
        if self.has_orientation:
            d["start_orientation"] = _quaternion_record(self.start_orientation)
            d["goal_orientation"] = _quaternion_record(self.goal_orientation)
            d["landmark_rotation"] = _quaternion_record(self.landmark_rotation_q)
            w = min(1.0, abs(float(self.landmark_rotation_q[0])))
            d["landmark_rotation_deg"] = float(np.rad2deg(2.0 * np.arccos(w)))
        if self.flags:  # only then: an unflagged plan's record keeps the keys it always had
            d["flags"] = list(self.flags)
        return d


class _NoOutcome(ValidationError):
    """The task's forward model gave no finite outcome for meta parameters the library built
    (a map's prediction, a refine step's point): for a target the support holds, a refusal of
    the target (:meth:`TaskAdapter.plan`), not a malformed argument."""


def named_values(values: Mapping[str, float]) -> str:
    """``{name: value}`` as ``"name=value, ..."`` (6 significant digits): the targets and meta
    parameters a refusal names (this module's and the library's)."""
    return ", ".join(f"{k}={v:.6g}" for k, v in values.items())


def suggested_values(values: Mapping[str, float]) -> str:
    """``{name: value}`` as ``"name=value, ..."`` with each value's shortest text that reads back
    as the same float: a refusal's nearest supported target, whose values
    (:meth:`TaskAdapter._suggestion`) are rounded to the fewest digits that still plan, so the
    text a user types back is the target that was checked (``:.6g`` of a training target on
    the support's edge read back outside it)."""
    return ", ".join(f"{k}={float(v)!r}" for k, v in values.items())


def _quaternion_record(q: np.ndarray) -> dict[str, float]:
    """``{qw_nd: w, qx_nd: x, qy_nd: y, qz_nd: z}`` of a quaternion (4,), for JSON."""
    return {c: float(v) for c, v in zip(ORIENTATION_COLUMNS, q)}


def _lstsq_steps(J: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``np.linalg.lstsq(J[i], r[i], rcond=None)[0]`` for a stack of Jacobians (n, k, m) and
    residuals (n, k): (n, m).

    lstsq itself for one row (its LAPACK call costs less than the batched SVD's NumPy calls);
    for a stack, which lstsq does not take, the SVD with lstsq's cut-off (singular values at
    most ``eps max(k, m)`` times the largest count as zero). Not the normal equations
    ``J^T (J J^T)^-1 r``: where J is rank-deficient (every task parameter moves with one meta
    parameter only, say), ``J J^T`` is singular only to round-off -- its LU meets no exact
    zero in about half such cases -- and its solve returns a step of any length and direction
    where lstsq returns the minimum-norm one; and ``J J^T`` squares J's condition, which
    lstsq's SVD does not.
    """
    if len(J) == 1:
        return np.linalg.lstsq(J[0], r[0], rcond=None)[0][None, :]
    U, s, Vt = np.linalg.svd(J, full_matrices=False)  # (n, k, p), (n, p), (n, p, m); p = min(k, m)
    cut = np.finfo(np.float64).eps * max(J.shape[1:]) * s[:, :1]  # (n, 1); s is descending
    s_inv = np.divide(1.0, s, out=np.zeros_like(s), where=s > cut)  # (n, p)
    Ur = (np.swapaxes(U, 1, 2) @ r[:, :, None])[:, :, 0]  # (n, p)
    return (np.swapaxes(Vt, 1, 2) @ (s_inv * Ur)[:, :, None])[:, :, 0]


class _RefineBox(NamedTuple):
    """The scales and bounds of an adapter's Gauss-Newton steps (SI), built once per adapter."""

    t_scale: np.ndarray  #: (k,) the task box's widths
    m_scale: np.ndarray  #: (m,) the meta box's widths
    low: np.ndarray  #: (m,) the meta box, each point is clipped to
    high: np.ndarray  #: (m,)
    offsets: np.ndarray  #: (2m + 1, m) a point, then +h and -h along each meta axis, h = 1e-6 box widths


def _refine_box(t_scale: np.ndarray, low: np.ndarray, high: np.ndarray) -> _RefineBox:
    """:class:`_RefineBox` of a task box's widths ``t_scale`` (k,) and a meta box ``[low, high]`` (m,)."""
    m_scale = high - low
    step = np.diag(_H * m_scale)  # (m, m)
    return _RefineBox(t_scale, m_scale, low, high, np.vstack([np.zeros(len(low)), step, -step]))


def _gauss_newton(outcomes: Callable[[np.ndarray], np.ndarray], last: Callable[[np.ndarray], np.ndarray],
                  meta_si: np.ndarray, target_si: np.ndarray, steps: int, box: _RefineBox
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss-Newton steps from meta parameters ``meta_si`` (n, m) towards targets ``target_si``
    (n, k), SI, in coordinates scaled by the boxes (m and rad mix), each point clipped to the
    meta box.

    Each step evaluates every row's point and its ``2 m`` central differences (``h = 1e-6``
    box widths) in one ``outcomes`` call ((p, m) -> (p, k)); the points after the last step
    need their outcomes only, from ``last`` (one row can take the task's one-throw forward
    call). A row stops stepping once it meets its target (scaled error < 1e-12) or an outcome
    is not finite; the steps end when every row has stopped. Returns each row's best point met
    (n, m), the steps it took (n,) and the best point's outcome (n, k): NaN for a row with a
    non-finite outcome anywhere.
    """
    n, n_m = meta_si.shape
    at, best, best_err = meta_si, meta_si, np.full(n, np.inf)
    best_y = np.full(target_si.shape, np.nan)
    taken, lost = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=bool)
    for it in range(steps + 1):
        if it == steps:
            Y = last(at)[:, None, :]  # (n, 1, k)
        else:
            Y = outcomes((at[:, None, :] + box.offsets).reshape(-1, n_m)).reshape(n, 2 * n_m + 1, -1)
        lost |= ~np.isfinite(Y).all(axis=(1, 2))
        r = (target_si - Y[:, 0]) / box.t_scale  # (n, k)
        err = np.linalg.norm(r, axis=1)  # (n,); NaN never improves
        better = err < best_err
        if better.all():  # the first point (unless an outcome is missing), one row's better point
            best, best_err, best_y = at, err, Y[:, 0]
        elif better.any():
            best, best_err = np.where(better[:, None], at, best), np.where(better, err, best_err)
            best_y = np.where(better[:, None], Y[:, 0], best_y)
        if it == steps:
            break
        # derivative in the scaled meta coordinate (the offsets are h box widths)
        J = np.swapaxes((Y[:, 1 : n_m + 1] - Y[:, n_m + 1 :]) / (2 * _H) / box.t_scale, 1, 2)  # (n, k, m)
        go = ~lost & (err >= 1e-12)  # J is finite where the outcomes are
        if go.all():
            step = _lstsq_steps(J, r)  # (n, m) in scaled meta coordinates
        elif go.any():
            step = np.zeros_like(at)
            step[go] = _lstsq_steps(J[go], r[go])
        else:
            break
        at = np.clip(at + step * box.m_scale, box.low, box.high)
        taken += go
    if lost.any():  # (not in place: best_y may be a view of the task's outcomes)
        best_y = np.where(lost[:, None], np.nan, best_y)
    return best, taken, best_y


def feasibility(task: Any, motion: Any) -> tuple[bool, str]:
    """``task.feasible(motion)``, checked to be the pair ``(ok, reason)`` it must return.

    A bare ``True`` / ``False`` (or None) failed in the unpacking, as "cannot unpack
    non-iterable bool object", naming neither the task nor ``feasible()``; and ``ok`` was cast
    with ``bool()``, so ``("no", reason)`` or a non-empty list passed as feasible.

    Raises
    ------
    ValidationError
        The answer is not a pair whose first item is a bool (``numpy.bool_`` too).
    """
    answer = task.feasible(motion)
    if not (isinstance(answer, (tuple, list)) and len(answer) == 2 and isinstance(answer[0], (bool, np.bool_))):
        raise ValidationError(f"task {task.name!r}: feasible() must return a pair (ok, reason), ok a bool and "
                              f"reason a string, got {answer!r}")
    return bool(answer[0]), str(answer[1])


def check_refine(refine: Any) -> int:
    """``refine`` as an int in 0 .. 50 (Gauss-Newton steps of :meth:`TaskAdapter.plan`).

    Raises
    ------
    ValidationError
        Not an integer (a bool is refused: ``True`` would read as one step), or out of range.
    """
    if isinstance(refine, bool) or not isinstance(refine, (int, np.integer)) or not 0 <= refine <= _MAX_REFINE:
        raise ValidationError(f"refine must be an integer in 0 .. {_MAX_REFINE}, got {refine!r}")
    return int(refine)


def target_values(space: ParameterSpace, target: Mapping[str, Any] | None, named: Mapping[str, Any]) -> np.ndarray:
    """A target given as a mapping and/or by keyword -> its values (k,) in ``space``'s order (table units).

    Raises
    ------
    ValidationError
        ``target`` is not a mapping, a parameter is given twice, or unknown, missing or not finite.
    """
    if target is not None and not isinstance(target, Mapping):
        raise ValidationError(f"target must be a mapping name -> value, got {type(target).__name__}")
    both = sorted(set(target or {}) & set(named))
    if both:
        raise ValidationError(f"target parameter(s) {both} given twice")
    return space.values_from_mapping({**(target or {}), **named})


class TaskAdapter:
    """Plans motions from task targets with a fitted :class:`TaskMap`.

    Parameters
    ----------
    task_map : TaskMap
        Fitted.
    dt : float, optional
        Sample period of the motion [s]; default the typical trajectory's mean period.
    """

    def __init__(self, task_map: TaskMap, dt: float | None = None) -> None:
        if not isinstance(task_map, TaskMap) or not hasattr(task_map, "estimator_"):
            raise ValidationError("TaskAdapter needs a fitted TaskMap")
        self.task_map = task_map
        self.task = task_map.task
        typ = self.task.typical
        self.dt = float(np.mean(np.diff(typ.times))) if dt is None else float(dt)
        if not (np.isfinite(self.dt) and 0 < self.dt <= typ.duration):
            raise ValidationError(f"dt must be in (0, {typ.duration:g}] s, got {dt!r}")
        self.tdmp = TDMP(typ.times, typ.positions, **dict(self.task.dmp_params))
        # the typical orientation track, or None: a task without one pays nothing in plan()
        self._typical_q: np.ndarray | None = getattr(typ, "orientation", None)
        if self._typical_q is not None:
            if self.tdmp.transform != "similarity":
                raise ValidationError(f"task {self.task.name!r}: an orientation track needs transform='similarity' "
                                      f"(got {self.tdmp.transform!r}: a per-axis scale has no rotation to turn it by)")
            # fitted once so that a track the orientation DMP cannot take is refused here, not at plan()
            self._new_orientation_dmp().fit(typ.times, self._typical_q)
        self.support = TrainingSupport(task_map.train_inputs_, self.task.task_space.names)
        ms = self.task.meta_space
        self._meta_factors = np.asarray(ms.factors, dtype=np.float64)  # (m,) table units -> SI
        self._meta_low_si, self._meta_high_si = ms.low * self._meta_factors, ms.high * self._meta_factors
        self._tolerance = self._check_tolerance()
        ts = self.task.task_space
        self._refine_box = _refine_box((ts.high - ts.low) * ts.factors, self._meta_low_si, self._meta_high_si)
        # refine -> (n_train,) whether each training target's own plan meets the tolerance
        # (-1: not asked yet); filled only by refusals, for their nearest supported target
        self._meets: dict[int, np.ndarray] = {}

    def _check_tolerance(self) -> tuple[tuple[int, str, float, bool], ...]:
        """The task's outcome tolerance as rows ``(index, name, tolerance, relative)`` in the task
        space's order; ``()`` for a task without one (then plan() checks nothing).

        Raises
        ------
        ValidationError
            ``outcome_tolerance`` is not an :class:`OutcomeTolerance` or None, names a
            parameter the task does not have, or the task has no forward model to predict with.
        """
        tol = getattr(self.task, "outcome_tolerance", None)
        if tol is None:
            return ()
        name = self.task.name
        if not isinstance(tol, OutcomeTolerance):
            raise ValidationError(f"task {name!r}: outcome_tolerance must be an OutcomeTolerance or None, "
                                  f"got {type(tol).__name__}")
        if not self.task.has_forward:
            raise ValidationError(f"task {name!r} declares an outcome tolerance but has no forward model to "
                                  "predict a plan's outcome with")
        names = self.task.task_space.names
        unknown = [n for n in tol.names if n not in names]
        if unknown:
            raise ValidationError(f"task {name!r}: its outcome tolerance names {unknown}, which are not among its "
                                  f"task parameters {list(names)}")
        rows = [(names.index(n), n, v, False) for n, v in tol.absolute.items()]
        rows += [(names.index(n), n, v, True) for n, v in tol.relative.items()]
        return tuple(sorted(rows))

    # ------------------------------------------------------------------ checks
    def _target(self, target: Mapping[str, Any] | None, named: Mapping[str, Any]) -> np.ndarray:
        return target_values(self.task.task_space, target, named)

    def _refuse_outside(self, x: np.ndarray, refine: int = 0) -> None:
        """Refuse ``x`` ((k,), table units) outside the learned support, naming the nearest
        supported target (:meth:`_nearest_supported`: one whose plan with ``refine`` steps
        meets the task's outcome tolerance, printed in digits that plan when typed back)."""
        if self.support.surely_inside(x.tolist()):  # the common case, in scalar arithmetic
            return
        X = x[None, :]
        space = self.task.task_space
        reason = ""
        if not self.support.in_range(X)[0]:
            z = (x - self.support.low) / self.support.scale
            j = int(np.argmax(np.maximum(-z, z - 1)))
            # :g, or the digits that differ; each bound reads back inside the range (typed back, it plans)
            v, lo, hi = range_texts(x[j], self.support.low[j], self.support.high[j])
            reason = (f"{space.names[j]} = {v} is outside the learned range [{lo}, {hi}]"
                      + target_slip_hint(space.names[j], x[j], self.support.low[j], self.support.high[j]))
        elif not self.support.in_hull(X)[0]:
            reason = "the target is outside the convex hull of the training targets"
        if reason:
            # a training target on the edge of the data can miss the outcome tolerance itself:
            # suggest one that plans, as the single throw's Adapter does
            nearest = self._nearest_supported(x, refine)
            target = space.as_dict(x)
            near = suggested_values(nearest)
            raise OutOfManifoldError(f"target outside the learned support: {reason}; nearest supported target: {near}",
                                     target=target, nearest=nearest, reason=reason)

    def _nearest_supported(self, x: np.ndarray, refine: int) -> dict[str, float]:
        """The nearest target to ``x`` ((k,), table units) a refusal suggests
        (:meth:`_nearest_candidate`), in the digits it is printed with (:meth:`_suggestion`)."""
        return self._suggestion(*self._nearest_candidate(x, refine), refine)

    def _nearest_candidate(self, x: np.ndarray, refine: int) -> tuple[np.ndarray, bool]:
        """The training target ((k,), table units) a refusal of ``x`` suggests, and whether its
        plan with ``refine`` steps is known to give an outcome (within the tolerance, for a
        task with one): for a task with a forward model the nearest whose plan does
        (:meth:`_nearest_meeting`; without a tolerance, the nearest with an outcome), else the
        nearest training target."""
        if self.task.has_forward:
            return self._nearest_meeting(x, refine)
        return self.support.nearest(x[None, :])[0], True

    def _suggestion(self, row: np.ndarray, refine: int, meets: bool = True) -> dict[str, float]:
        """A training target ``row`` ((k,), table units) as a refusal names it: rounded to the
        fewest significant digits (6 to 17) whose values plan -- inside the support by half its
        slack, and, when ``meets`` (the row's own plan meets the task's tolerance), a plan with
        ``refine`` steps that meets it too. A training target lies on the support's edge and
        6 digits can land outside (d_m 1.83122 above the range's 1.831216), so the user who
        types back what was printed was refused again; :func:`suggested_values` prints these
        values exactly. The row itself (17 digits) if no rounding plans."""
        margin = 0.5 * self.support.slack
        for digits in _SUGGESTION_DIGITS:
            x = np.array([float(f"{v:.{digits}g}") for v in row.tolist()])
            if not self.support.holds(x.tolist(), margin):
                continue
            if meets and self.task.has_forward and not self._meets_tolerance(x, refine):
                continue
            return self.task.task_space.as_dict(x)
        return self.task.task_space.as_dict(row)

    def _refuse_no_outcome(self, x: np.ndarray, meta_si: np.ndarray, refine: int,
                           exc: ValidationError) -> OutOfManifoldError:
        """The refusal of a target the support holds whose map prediction ``meta_si`` ((m,) SI)
        has no outcome (or, with ``refine`` steps, a step's point from it has none): the task
        refuses it as outside its domain (``exc`` an :class:`OutOfRangeError`, its words
        quoted) or its forward model gives none there."""
        ms = self.task.meta_space
        meta = named_values(ms.as_dict(ms.from_si(meta_si[None, :])[0]))
        where = f"the map's meta parameters for it ({meta})" + (" or a refine step's point from them" if refine else "")
        if isinstance(exc, OutOfRangeError):
            reason = f"the task refuses {where} as outside its domain: {exc}"
        else:
            reason = f"the task's forward model gives no outcome for {where}"
        nearest = self._nearest_supported(x, refine)
        near = suggested_values(nearest)
        return OutOfManifoldError(f"target not supported: {reason}; nearest supported target: {near}",
                                  target=self.task.task_space.as_dict(x), nearest=nearest, reason=reason)

    def _misses(self, x: list[float], y: list[float]) -> list[str]:
        """Each task parameter whose predicted outcome ``y`` misses the target ``x`` beyond the
        tolerance, in words; both in table units, Python floats (one plan: no NumPy call)."""
        out = []
        for j, name, tol, relative in self._tolerance:
            miss = abs(y[j] - x[j])
            limit = tol * abs(x[j]) if relative else tol
            if miss <= limit:  # the outcome is finite (the forward model's is checked)
                continue
            unit = unit_of(name).suffix[1:]
            p, t = distinct_numbers(y[j], x[j])  # :g, or the digits that tell them apart
            off = f"{100 * miss / abs(x[j]):.3g} %" if relative and x[j] != 0 else f"{miss:.3g} {unit}"
            allowed = f"{100 * tol:g} %" if relative else f"{tol:g} {unit}"
            out.append(f"{name} predicted {p} for the target {t} (off by {off}, tolerance {allowed})")
        return out

    def _meets_tolerance(self, x: np.ndarray, refine: int) -> bool:
        """Whether the plan of target ``x`` ((k,), table units) with ``refine`` steps has a
        predicted outcome within the tolerance (plan()'s arithmetic, without the motion)."""
        ts = self.task.task_space
        try:
            meta_si = self.task_map.predict_row(x) * self._meta_factors
            if refine:
                _, _, y_si = self._refine(meta_si, ts.to_si(x[None, :])[0], refine)
            else:
                y_si = self._forward_si(meta_si)
        except ValidationError:  # no outcome there (a throw released under the floor): not supported
            return False
        return not self._misses(x.tolist(), ts.from_si(y_si[None, :])[0].tolist())

    def _nearest_meeting(self, x: np.ndarray, refine: int) -> tuple[np.ndarray, bool]:
        """The training target nearest to ``x`` (standardised distance) whose own plan meets the
        tolerance (a task without one: whose plan has an outcome) -- a suggestion the user can
        plan -- and True; or the nearest training target and False when none of the
        :data:`_NEAREST_TRIES` nearest does. At the edge of the data the nearest training target
        can itself miss."""
        sup = self.support
        d2 = sup.distances2(x[None, :])[0]  # (n_train,), TrainingSupport.nearest's distance
        order = np.argsort(d2, kind="stable")  # ties: the first, as np.argmin
        known = self._meets.setdefault(int(refine), np.full(len(sup.inputs), -1, dtype=np.int8))
        for i in order[:_NEAREST_TRIES]:
            if known[i] < 0:
                known[i] = self._meets_tolerance(sup.inputs[i], refine)
            if known[i]:
                return sup.inputs[i], True
        return sup.inputs[order[0]], False

    # ------------------------------------------------------------------ forward model
    def _forward_si(self, meta_si: np.ndarray) -> np.ndarray:
        out = self.task.forward(np.asarray(meta_si, dtype=np.float64))
        y = np.asarray(out, dtype=np.float64).reshape(-1)
        if y.shape != (len(self.task.task_space),):
            raise ValidationError(f"task {self.task.name!r}: forward model returned {out!r}, "
                                  f"expected {len(self.task.task_space)} finite values")
        if not np.all(np.isfinite(y)):
            raise _NoOutcome(f"task {self.task.name!r}: forward model returned {out!r}, "
                             f"expected {len(self.task.task_space)} finite values")
        return y

    def _forward_many_si(self, meta_si: np.ndarray, allow_missing: bool = False) -> np.ndarray:
        """Outcomes ((n, k), SI) of meta parameters ((n, m) float64 SI, built by the caller from
        checked values) in one :meth:`Task.outcomes` call.

        A refine step's centre and its central differences go through the task's batched
        forward model at once (one call instead of ``2 m + 1``); every row must have an outcome,
        unless ``allow_missing`` (then a row without one stays NaN).
        """
        # the rows come from the map of a checked target (and clipped steps): not re-checked
        out = np.asarray(checked_outcomes(self.task, meta_si), dtype=np.float64)
        k = len(self.task.task_space)
        if out.shape != (len(meta_si), k):
            raise ValidationError(f"task {self.task.name!r}: outcomes returned shape {out.shape}, expected "
                                  f"({len(meta_si)}, {k})")
        if allow_missing:
            return out
        bad = ~np.isfinite(out).all(axis=1)  # (n,)
        if bad.any():
            i = int(np.argmax(bad))
            raise _NoOutcome(f"task {self.task.name!r}: forward model returned {out[i]!r} for meta "
                             f"{meta_si[i]!r}, expected {k} finite values")
        return out

    def _refine(self, meta_si: np.ndarray, target_si: np.ndarray, steps: int) -> tuple[np.ndarray, int, np.ndarray]:
        """:func:`_gauss_newton` for one target ((m,), (k,) SI): the best point met, the steps
        taken and the best point's outcome (SI), so the plan need not call the forward model
        again. A missing outcome raises (:meth:`_forward_many_si`); the last point's outcome is
        the task's one-throw forward call."""
        best, taken, y = _gauss_newton(self._forward_many_si, lambda at: self._forward_si(at[0])[None, :],
                                       meta_si[None, :], target_si[None, :], steps, self._refine_box)
        return best[0], int(taken[0]), y[0]

    def _refine_many(self, meta_si: np.ndarray, target_si: np.ndarray, steps: int) -> np.ndarray:
        """:meth:`_refine` for many rows at once ((n, m), (n, k) SI), the same steps: the outcome
        (n, k) of each row's best point, NaN rows where an outcome is missing."""
        outcomes = partial(self._forward_many_si, allow_missing=True)
        return _gauss_newton(outcomes, outcomes, meta_si, target_si, steps, self._refine_box)[2]

    def outcomes_within_tolerance(self, X: np.ndarray, refine: int = 0) -> np.ndarray:
        """(n,) bool: whether the plan of each target ((n, k), table units) with ``refine``
        Gauss-Newton steps predicts an outcome within the task's outcome tolerance.

        All True for a task without a forward model. For one without a tolerance, whether the
        forward model gives the plan an outcome (plan() refuses one it does not, as it refuses a
        miss). The support is not tested (ask
        :attr:`support`); a target whose outcome the forward model cannot give (NaN: a throw
        released under the floor), which :meth:`plan` refuses, is False. Vectorised: the
        map on all rows at once, each refine step's points and differences in one batched
        :meth:`Task.outcomes` call -- :meth:`plan`'s arithmetic on arrays, equal to it to
        round-off (a target within round-off of the tolerance may be judged either way). For
        maps of many targets, e.g. the app's floor shading.

        Parameters
        ----------
        X : array_like, shape (n, k) or (k,), or DataFrame
            Targets in the task space's order (:meth:`ParameterSpace.rows`); a DataFrame by column name.
        refine : int, default=0
            Gauss-Newton steps, 0 .. 50 (:func:`check_refine`).

        Returns
        -------
        ndarray of bool, shape (n,)

        Raises
        ------
        ValidationError
            ``X`` is not real, finite numbers with one column per task parameter (booleans
            and strings are refused, not cast), or a bad ``refine`` -- checked also for a
            task without a tolerance, so a bad call fails whatever the task.
        """
        # plan()'s checks on arrays: np.asarray(X, float) made True 1.0 and "0.5" 0.5, and a
        # task without a tolerance answered True for any shape
        ts = self.task.task_space
        X = ts.rows(X)  # (n, k)
        refine = check_refine(refine)
        if not self.task.has_forward or len(X) == 0:
            return np.ones(len(X), dtype=bool)
        meta_si = self.task_map.predict(X) * self._meta_factors  # (n, m) SI
        target_si = ts.to_si(X)  # (n, k)
        try:
            with np.errstate(all="ignore"):  # a row without an outcome is NaN: refused below
                Y = ts.from_si(self._refine_many(meta_si, target_si, refine))  # (n, k) table units
        except ValidationError:  # the batch holds a point the task refuses outright: row by row
            return np.array([self._meets_tolerance(x, refine) for x in X], dtype=bool)
        with np.errstate(invalid="ignore"):
            miss = np.abs(Y - X)  # (n, k)
            ok = np.all(np.isfinite(Y), axis=1)
            for j, _, tol, relative in self._tolerance:
                ok &= miss[:, j] <= (tol * np.abs(X[:, j]) if relative else tol)
        return ok

    # ------------------------------------------------------------------ orientation
    def _new_orientation_dmp(self) -> OrientationDMP:
        """An orientation DMP in step with the position DMP: the same K, D, eps, basis and ridge."""
        d = self.tdmp.dmp
        return OrientationDMP(d.n_basis, d.K, d.D, None, d.eps, d.ridge, overlap=d.overlap)

    def _pose(self, motion: Rollout, S: np.ndarray, tau: float) -> tuple[PoseRollout, OrientationDMP, np.ndarray]:
        """Turn the typical orientation with the landmark rotation, refit, roll out on ``motion.t``.

        ``S`` (3, 3) is the landmark transform the positions were mapped by. Returns the pose
        motion, the refitted orientation DMP and ``q_R`` (4,).
        """
        q_R = landmark_rotation(S)  # (4,)
        track = rotate_track(q_R, self._typical_q)  # (T, 4): q'(t) = q_R ⊗ q(t)
        odmp = self._new_orientation_dmp().fit(self.task.typical.times, track)
        rot = odmp.rollout(dt=self.dt, tau=tau)
        if rot.t.shape != motion.t.shape or not np.array_equal(rot.t, motion.t):  # pragma: no cover - one time_grid
            raise ValidationError("position and orientation time grids differ")
        pose = PoseRollout(motion.t, motion.position, motion.velocity, motion.acceleration,
                           rot.orientation, rot.angular_velocity, rot.angular_acceleration)
        return pose, odmp, q_R

    # ------------------------------------------------------------------ planning
    def plan(self, target: Mapping[str, Any] | None = None, /, *, refine: int = 0, allow_miss: bool = False,
             **named: Any) -> TaskPlan:
        """Plan a motion for a target given by name, ``plan(d_m=1.2, phi_deg=20)`` or ``plan({...})``.

        Parameters
        ----------
        target : mapping, optional
            ``{task parameter: value}`` in table units.
        refine : int, default=0
            Gauss-Newton steps through the forward model (tasks with one only), 0 .. 50.
        allow_miss : bool, default=False
            Return a plan whose predicted outcome misses the task's outcome tolerance, flagged
            (:attr:`TaskPlan.flags`), instead of raising: for an evaluation of the map that must
            score every target. The support and feasibility checks apply either way.
        **named
            Task parameters by keyword (merged with ``target``).

        Raises
        ------
        ValidationError
            Unknown, missing or non-finite target parameters; ``refine`` without a forward model.
        OutOfManifoldError
            The target is outside the learned support (``.reason``, ``.nearest``), or the plan's
            predicted outcome misses it beyond the task's :attr:`~dmpmanifold.core.task.Task.outcome_tolerance`
            (``.reason`` names each parameter missed; ``.nearest`` is the nearest training
            target whose plan meets the tolerance; ``.predicted`` the plan's outcome). Or the
            task has no outcome for the map's meta parameters (it refuses them as outside its
            domain, or its forward model gives none): ``.reason`` names them.
        UnreachableError
            The task's feasibility check refuses the motion.
        """
        x = self._target(target, named)
        check_refine(refine)
        if refine and not self.task.has_forward:
            raise ValidationError(f"refine needs a forward model, which task {self.task.name!r} does not have")
        # a flag that waives a check is refused unless it is a bool: "no" is truthy
        if allow_miss is not False and allow_miss is not True:
            allow_miss = check_bool(allow_miss, "allow_miss")
        self._refuse_outside(x, int(refine))
        ms, ts = self.task.meta_space, self.task.task_space
        meta = self.task_map.predict_row(x)  # (m,) table units
        meta_si = meta * self._meta_factors  # (m,) SI
        steps, outcome_si = 0, None
        # the outcome before the motion: a plan refused for missing the target costs no roll-out
        predicted, flags = None, ()
        if self.task.has_forward:
            try:
                if refine:
                    meta_si, steps, outcome_si = self._refine(meta_si, ts.to_si(x[None, :])[0], int(refine))
                y_si = self._forward_si(meta_si) if outcome_si is None else outcome_si
            except (OutOfRangeError, _NoOutcome) as exc:
                # a target the support holds whose map answer (a sparse map's, between its
                # data) the task cannot throw: refused like a miss, so a library tries its next
                # member, rather than an error that blames the caller's input
                raise self._refuse_no_outcome(x, meta_si, int(refine), exc) from None
            y = ts.from_si(y_si[None, :])[0]  # (k,) table units
            predicted = ts.as_dict(y)
            misses = self._misses(x.tolist(), y.tolist()) if self._tolerance else None
            if misses:
                reason = ("the plan's predicted outcome misses the target beyond the task's tolerance: "
                          + " and ".join(misses))
                if not refine:
                    # the map's own residual: Gauss-Newton steps through the forward model close
                    # most such misses (the CLI plans a library with one)
                    reason += " (planned with refine=0: refine steps through the forward model may close the miss)"
                if not allow_miss:
                    row, meets = self._nearest_meeting(x, int(refine))
                    nearest = self._suggestion(row, int(refine), meets)
                    near = suggested_values(nearest)
                    exc = OutOfManifoldError(f"target not supported: {reason}; nearest supported target: {near}",
                                             target=ts.as_dict(x), nearest=nearest, reason=reason)
                    exc.predicted = predicted  # type: ignore[attr-defined]
                    # whether .nearest itself plans (False: none of the training targets tried did)
                    exc.nearest_meets = meets  # type: ignore[attr-defined]
                    raise exc
                flags = (reason,)
        marks = Landmarks.of(self.task.landmarks(meta_si), self.task.name)
        start, goal = marks.start, marks.goal
        tau = self.tdmp.tau if marks.tau_s is None else marks.tau_s
        if not self.dt < tau:
            raise ValidationError(f"task {self.task.name!r}: tau_s = {tau:g} s is not longer than the sample period "
                                  f"dt = {self.dt:g} s")
        # the weights do not depend on tau (the DMP sees t / tau); the roll-out operator is
        # built per distinct tau (1-3 ms at ~500 samples) and memoised by the DMP
        # W' = S W_typ: what the refit gives, to round-off (fit_weights' documented property,
        # tested), for one 3x3 product instead of a regression over the typical samples; the
        # motion start + S (typical roll-out - start): equal to refitting and rolling out (the
        # TDMP is linear; tests compare the two to 1e-9); one S for both and the pose
        try:
            S, weights, motion = self.tdmp.adapt(start, goal, dt=self.dt, tau=tau)  # (D, D), (D, n_basis), Rollout
        except ValidationError as exc:
            # the TDMP's "start must have last dimension 2" or "goal contains NaN" named neither
            # the task nor its landmarks(), which is where a user's mistake lies
            raise ValidationError(f"task {self.task.name!r}: landmarks() gave start {start.tolist()}, goal "
                                  f"{goal.tolist()} for meta {meta_si.tolist()} (SI): {exc}") from None
        pose_fields: tuple[Any, ...] = ()
        if self._typical_q is not None:
            motion, odmp, q_R = self._pose(motion, S, tau)
            pose_fields = (odmp.start_, odmp.goal_, odmp.weights_, q_R)
        feasible, reason = None, ""
        target_d = ts.as_dict(x)
        # in the units the box is declared in: converted to SI, about 1 in 15 values an ulp
        # beyond a degree bound rounds onto the bound's SI value, and such a point was taken
        # for inside the verified box. Refined meta exist in SI only: from_si keeps the SI box
        meta_table = meta if not refine else ms.from_si(meta_si[None, :])[0]
        in_box = bool(ms.contains(meta_table[None, :])[0])
        if self.task.has_feasible and self.task.box_verified and in_box:
            feasible, reason = True, "inside the meta box the task checked ahead of time"
        elif self.task.has_feasible:
            feasible, reason = feasibility(self.task, motion)
            if not feasible:
                raise UnreachableError(f"the planned motion is not feasible: {reason}", target=target_d,
                                       nearest={}, reason=str(reason))
        return TaskPlan(target_d, ms.as_dict(ms.from_si(meta_si)), meta_si, start, goal, weights, motion,
                        predicted, steps, feasible, str(reason), tuple(self.task.typical.axes), float(tau),
                        *pose_fields, flags=flags)
