"""What the method needs to know about a task, and a registry of tasks by name.

A :class:`Task` gives the meta parameter space (what the DMP is adapted by), the task
parameter space (the requirement at run time), a typical trajectory, and the rule that turns
meta parameters into the DMP's start and goal -- and, for a task whose meta parameters include
the motion's duration, its time constant tau (:class:`Landmarks`). A forward model (meta -> task) and a
feasibility check of a motion are optional; the adapter uses them when present. So is an
outcome tolerance (:class:`OutcomeTolerance`, needs the forward model): the adapter then refuses
a plan whose predicted outcome misses the target by more.

Tasks are found by name: :func:`register_task` in the process, or a third-party package's
entry point in the group ``dmpmanifold.tasks`` (the entry point loads a factory: a ``Task``
subclass or any callable returning a ``Task``)::

    [project.entry-points."dmpmanifold.tasks"]
    pour = "mypkg.pour:PourTask"
"""

from __future__ import annotations

import importlib.metadata
import inspect
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Callable, Mapping

import numpy as np

from .._validation import as_float_array
from ..data.tables import header_hints
from ..dmp.tdmp import TDMP, start_to_goal
from ..errors import ValidationError
from .spaces import ParameterSpace, unit_of

__all__ = ["Typical", "Landmarks", "OutcomeTolerance", "Task", "ENTRY_POINT_GROUP", "ORIENTATION_COLUMNS",
           "register_task", "get_task", "available_tasks", "check_task"]

ENTRY_POINT_GROUP = "dmpmanifold.tasks"

#: the columns of an orientation track in a typical-trajectory or motion CSV: a unit
#: quaternion, scalar first (w, x, y, z), unitless
ORIENTATION_COLUMNS: tuple[str, str, str, str] = ("qw_nd", "qx_nd", "qy_nd", "qz_nd")


@dataclass(frozen=True, eq=False)
class Typical:
    """A typical trajectory: times from 0 [s] and positions in SI, one column per axis.

    Optionally with the tool's orientation along it (a pose trajectory): then the adapter
    turns the orientation with the TDMP's landmark rotation, ``q'(t) = q_R ⊗ q(t)``, and
    refits an orientation DMP to it (:class:`~dmpmanifold.core.adapter.TaskAdapter`).

    Parameters
    ----------
    times : array_like, shape (T,)
        Strictly increasing, finite [s]; shifted to start at 0.
    positions : array_like, shape (T, D)
        SI / radians (an axis ``q_deg`` of a file is stored in radians).
    axes : tuple of str
        One name per column with its unit suffix, as in the file (``x_m``, ``y_m``).
    orientation : array_like, shape (T, 4), optional
        Unit quaternions ``w, x, y, z`` (world frame), one per sample; needs 3-D Cartesian
        positions (axes x, y, z with length units, in that order). Each is accepted within
        ``| |q| - 1 | <= 1e-6`` (:data:`~dmpmanifold.dmp.quaternion.UNIT_NORM_TOL`) and stored
        renormalised and sign-continuous (``q`` and ``-q`` are one orientation; a track that
        flips sign midway is the same track). The track must stay within a half turn of its
        last orientation (an orientation DMP's short-way error is discontinuous beyond it).
    """

    times: np.ndarray
    positions: np.ndarray
    axes: tuple[str, ...] = field(default=())
    orientation: np.ndarray | None = None

    def __post_init__(self) -> None:
        # strings and bools (also one among numbers, [True, 0.5]) are refused, not cast; NaN is
        # left to the message below
        t = as_float_array(self.times, "typical trajectory: times", allow_nonfinite=True)
        y = as_float_array(self.positions, "typical trajectory: positions", allow_nonfinite=True)
        if t.ndim != 1 or t.shape[0] < 2:
            raise ValidationError(f"typical trajectory: times must be a 1-D array of >= 2 samples, got shape {t.shape}")
        if y.ndim != 2 or y.shape[0] != t.shape[0] or y.shape[1] < 1:
            raise ValidationError(f"typical trajectory: positions must be ({t.shape[0]}, D), got shape {y.shape}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
            raise ValidationError("typical trajectory: times and positions must be finite (no NaN)")
        if not np.all(np.diff(t) > 0):
            row = int(np.flatnonzero(~(np.diff(t) > 0))[0]) + 1
            raise ValidationError(f"typical trajectory: time must increase strictly (it does not at sample {row})")
        axes = tuple(self.axes) or tuple(f"x{d}_m" for d in range(y.shape[1]))
        if len(axes) != y.shape[1]:
            raise ValidationError(f"typical trajectory: {len(axes)} axis names for {y.shape[1]} columns")
        for a in axes:
            unit_of(a, "typical trajectory axis")
        start_to_goal(y, "typical trajectory")  # refuses a (nearly) closed one, as TDMP does
        t = t - t[0]
        q = None if self.orientation is None else _check_orientation(self.orientation, t, axes)
        for arr in (t, y) if q is None else (t, y, q):
            arr.setflags(write=False)
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "positions", y)
        object.__setattr__(self, "axes", axes)
        object.__setattr__(self, "orientation", q)

    @property
    def has_orientation(self) -> bool:
        """Whether the trajectory carries an orientation track."""
        return self.orientation is not None

    @property
    def start(self) -> np.ndarray:
        return self.positions[0].copy()

    @property
    def goal(self) -> np.ndarray:
        return self.positions[-1].copy()

    @property
    def n_dims(self) -> int:
        return int(self.positions.shape[1])

    @property
    def duration(self) -> float:
        return float(self.times[-1])


def _check_orientation(value: Any, t: np.ndarray, axes: tuple[str, ...]) -> np.ndarray:
    """The orientation track of a :class:`Typical`, validated; (T, 4) renormalised, sign-continuous.

    Each problem is one message naming it (the sample, the norm, the axes).
    """
    # imported here: ``from dmpmanifold.core.task import register_task`` (how a task package
    # registers itself) must not load the DMP package
    from ..dmp.quaternion import UNIT_NORM_TOL, sign_continuous

    n = t.shape[0]
    # strings and bools (also one among numbers) are refused, not cast; a non-finite sample gets
    # its own message below
    q = as_float_array(value, "typical trajectory: orientation", allow_nonfinite=True)
    if q.shape != (n, 4):
        raise ValidationError(f"typical trajectory: orientation must be ({n}, 4) unit quaternions w, x, y, z "
                              f"(one per sample), got shape {q.shape}")
    # the rotation of a TDMP acts on Cartesian positions only: a joint or 2-D trajectory has none
    bases = [a[: -len(unit_of(a).suffix)] for a in axes]
    if len(axes) != 3 or bases != ["x", "y", "z"] or any(unit_of(a).kind != "length" for a in axes):
        raise ValidationError("typical trajectory: an orientation track needs 3-D position axes x, y, z "
                              f"(x_m, y_m, z_m, in this order), got {', '.join(axes)}")
    finite = np.isfinite(q).all(axis=1)  # (T,)
    if not finite.all():
        k = int(np.flatnonzero(~finite)[0])
        raise ValidationError(f"typical trajectory: orientation at sample {k} is not finite (NaN or infinity)")
    norm = np.linalg.norm(q, axis=1)  # (T,)
    bad = np.abs(norm - 1.0) > UNIT_NORM_TOL
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise ValidationError(f"typical trajectory: orientation at sample {k} is not a unit quaternion "
                              f"(|q| = {norm[k]:.6g}, allowed 1 +- {UNIT_NORM_TOL:.0e}; "
                              f"{int(bad.sum())} sample(s) off)")
    # a sample already unit to round-off is kept as it is: renormalising is then idempotent, so
    # a track saved in a model bundle and loaded back is the same bits (and so are the plans)
    scale = np.where(np.abs(norm - 1.0) > 4.0 * np.finfo(np.float64).eps, norm, 1.0)  # (T,)
    q = sign_continuous(q / scale[:, None])  # (T, 4)
    # past a half turn from the goal the short-way error jumps: no orientation DMP fits that
    far = np.flatnonzero(q @ q[-1] <= 0.0)
    if far.size:
        raise ValidationError(f"typical trajectory: the orientation is more than a half turn (pi rad) from its "
                              f"last orientation at sample {int(far[0])} (t = {t[far[0]]:.4g} s); split the motion")
    return np.ascontiguousarray(q)


@dataclass(frozen=True, eq=False)
class Landmarks:
    """What a task's meta parameters fix of the DMP: start, goal and, optionally, tau.

    A DMP (paper Eq. 1-2) sees time only as ``t / tau``: rolled out with a time constant
    ``tau`` it follows the typical path stretched in time, ``x(t; tau) = x(t tau_typ / tau;
    tau_typ)``, so every velocity scales by ``tau_typ / tau`` and every acceleration by its
    square. The paper lists tau among the meta parameters; a task that varies it returns it
    here and the adapter rolls the motion out over ``[0, tau]``.

    Parameters
    ----------
    start, goal : array_like, shape (D,)
        SI (as the typical trajectory's axes).
    tau_s : float, optional
        The motion's time constant = its duration [s], > 0; None: the typical duration.
    """

    start: np.ndarray
    goal: np.ndarray
    tau_s: float | None = None

    def __post_init__(self) -> None:
        # strings and bools (also one among numbers) are refused, not cast; NaN is left to the
        # TDMP, which refuses it by name (a finiteness check here would cost each plan ~10 us)
        start = as_float_array(self.start, "landmarks: start", allow_nonfinite=True).reshape(-1)
        goal = as_float_array(self.goal, "landmarks: goal", allow_nonfinite=True).reshape(-1)
        if start.shape != goal.shape:
            raise ValidationError(f"landmarks: start {start.shape} and goal {goal.shape} must have the same shape")
        tau = self.tau_s
        if tau is not None:
            if isinstance(tau, (bool, np.bool_)) or not isinstance(tau, (int, float, np.integer, np.floating)) \
                    or not (np.isfinite(float(tau)) and float(tau) > 0):
                raise ValidationError(f"landmarks: tau_s must be a finite number > 0 [s] or None, got {tau!r}")
            tau = float(tau)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "goal", goal)
        object.__setattr__(self, "tau_s", tau)

    @classmethod
    def of(cls, value: "Landmarks | tuple[Any, Any]", task: str = "task") -> "Landmarks":
        """A :class:`Landmarks` from what :meth:`Task.landmarks` returned: itself or ``(start, goal)``."""
        if isinstance(value, Landmarks):
            return value
        if isinstance(value, tuple) and len(value) == 2:
            try:
                return cls(value[0], value[1])
            except ValidationError as exc:  # "landmarks: start (2,) and goal (1,) ..." named no task
                raise ValidationError(f"task {task!r}: {exc}") from None
        raise ValidationError(f"task {task!r}: landmarks() must return Landmarks or (start, goal), "
                              f"got {type(value).__name__}")


def _tolerance_values(value: Any, kind: str) -> MappingProxyType:
    """``{task parameter: tolerance}`` of one kind, each a finite number > 0 (read-only copy)."""
    if not isinstance(value, Mapping):
        raise ValidationError(f"outcome tolerance: {kind} must be a mapping task parameter -> number, "
                              f"got {type(value).__name__}")
    out: dict[str, float] = {}
    for name, v in value.items():
        unit_of(name, "outcome tolerance: task parameter")
        # a bool is an int to Python: True would read as a tolerance of 1
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)) \
                or not (math.isfinite(float(v)) and float(v) > 0):
            raise ValidationError(f"outcome tolerance: {kind}[{name!r}] must be a finite number > 0, got {v!r}")
        out[name] = float(v)
    return MappingProxyType(out)


@dataclass(frozen=True, eq=False)
class OutcomeTolerance:
    """How far a plan's predicted outcome may miss its target, per task parameter.

    A task declares one as :attr:`Task.outcome_tolerance` when its forward model is accurate
    enough to vouch for a plan: the adapter (:meth:`~dmpmanifold.core.adapter.TaskAdapter.plan`)
    then compares the plan's predicted outcome with the target and refuses a plan that misses
    by more (:class:`~dmpmanifold.errors.OutOfManifoldError`): the map is not supported there,
    even inside the range and hull of its training targets. A parameter is missed when

        |predicted - target| > absolute[name]            (table units), or
        |predicted - target| > relative[name] * |target|

    compared as given (no wrap of angles: a task whose outcome angle can cross +-180 deg
    compares the raw difference). Parameters named in neither are not checked.

    Parameters
    ----------
    absolute : mapping of str to float, optional
        ``{task parameter: largest miss}`` in the parameter's table unit (``{"alpha_deg": 1.0}``).
    relative : mapping of str to float, optional
        ``{task parameter: largest miss as a fraction of |target|}`` (``{"r_m": 0.02}``: 2 %).

    Raises
    ------
    ValidationError
        No parameter at all, a parameter in both, a name without a unit suffix, or a
        tolerance that is not a finite number > 0.

    Examples
    --------
    >>> tol = OutcomeTolerance(absolute={"alpha_deg": 1.0}, relative={"r_m": 0.02})
    >>> tol.describe()
    'r_m 2 %, alpha_deg 1 deg'
    """

    absolute: Mapping[str, float] = field(default_factory=dict)
    relative: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        absolute = _tolerance_values(self.absolute, "absolute")
        relative = _tolerance_values(self.relative, "relative")
        both = sorted(set(absolute) & set(relative))
        if both:
            raise ValidationError(f"outcome tolerance: {both} given both as absolute and as relative; give one each")
        if not absolute and not relative:
            raise ValidationError("outcome tolerance: name at least one task parameter (absolute or relative); "
                                  "a task without a tolerance declares outcome_tolerance = None")
        object.__setattr__(self, "absolute", absolute)
        object.__setattr__(self, "relative", relative)

    @property
    def names(self) -> tuple[str, ...]:
        """The task parameters checked."""
        return (*self.absolute, *self.relative)

    def describe(self) -> str:
        """The tolerance in words, ``"r_m 2 %, alpha_deg 1 deg"`` (relative ones as percentages)."""
        parts = [f"{n} {100 * v:g} %" for n, v in self.relative.items()]
        parts += [f"{n} {v:g} {unit_of(n).suffix[1:]}" for n, v in self.absolute.items()]
        return ", ".join(parts)


def refuse_nonfinite_rows(task: Any, meta_si: np.ndarray, name: str = "meta_si", *, si: bool = True) -> None:
    """Refuse a NaN or infinite row of ``meta_si`` ((n, m) float) naming the task, the argument
    ``name``, the row and its values (not left to as_float_array, whose message names neither).

    The values are labelled with the meta space's SI names (``beta_rad``), or with its table
    names (``beta_deg``) when ``si`` is False (a table's values, not yet converted)."""
    if not np.isfinite(meta_si).all():
        i = int(np.flatnonzero(~np.isfinite(meta_si).all(axis=1))[0])
        names = task.meta_space.si_names if si else task.meta_space.names
        values = ", ".join(f"{n}={v!r}" for n, v in zip(names, meta_si[i].tolist()))
        raise ValidationError(f"task {task.name!r}: {name} row {i} holds NaN or infinity ({values}); "
                              "meta parameters must be finite")


def meta_rows(task: Any, meta_si: Any, name: str = "meta_si", *, max_abs: float = 1e6) -> np.ndarray:
    """A task's meta parameters from a caller, (m,) or (n, m) SI, as a checked float array
    (n, m): real numbers (strings and bools refused, not cast), one column per meta
    parameter, NaN and infinity refused in :func:`refuse_nonfinite_rows`' words (the task, the
    row, its values), then ``|value| <= max_abs`` in :func:`as_float_array`'s.

    The check of a task's own batched ``outcomes`` (the throw's, the strike's)."""
    m = np.atleast_2d(as_float_array(meta_si, name, ndim=(1, 2), last_dim=len(task.meta_space),
                                     allow_nonfinite=True))  # (n, m)
    refuse_nonfinite_rows(task, m, name)
    if not (np.abs(m) <= max_abs).all():  # then the size bound, in as_float_array's words
        as_float_array(m, name, max_abs=max_abs)
    return m


def checked_outcomes(task: Any, meta_si: np.ndarray) -> np.ndarray:
    """``task.outcomes(meta_si)`` for the library's own callers, whose ``meta_si`` ((n, m)
    float64 SI) they built from checked values (a refine step's points, an executor's checked
    matrix): the row-by-row :meth:`Task.outcomes` skips its re-check of the input there (a
    refine step calls it on 2 m + 1 rows, several times per plan). A task that overrides
    ``outcomes`` (the throw's and the strike's batched ones, a duck-typed task) is called as
    it is: its checks are its own."""
    if getattr(type(task), "outcomes", None) is Task.outcomes:
        return task._forward_rows(meta_si)
    return task.outcomes(meta_si)


class Task(ABC):
    """A task the method can learn and adapt (subclass it, or write a task file).

    Attributes a subclass sets (or provides as properties)
    -------------------------------------------------------
    name : str
    meta_space : ParameterSpace
        The DMP's meta parameters (outputs of the map).
    task_space : ParameterSpace
        The task parameters (inputs of the map, the run-time target).
    typical : Typical
    dmp_params : dict
        Keyword arguments for :class:`~dmpmanifold.dmp.TDMP` (``n_basis``, ``transform``...).
    outcome_tolerance : OutcomeTolerance or None
        Optional (default None: no check, as before). With a forward model, how far a plan's
        predicted outcome may miss the target before the adapter refuses the plan
        (:class:`OutcomeTolerance`); the throw declares 2 % in r and 1 deg in alpha.
    """

    name: str
    meta_space: ParameterSpace
    task_space: ParameterSpace
    typical: Typical
    # read-only: a class-level default must not be shared mutable state between tasks
    dmp_params: Mapping[str, Any] = MappingProxyType({})
    # None: a task that does not declare one keeps working unchanged (no outcome check)
    outcome_tolerance: OutcomeTolerance | None = None

    @abstractmethod
    def landmarks(self, meta_si: np.ndarray) -> "Landmarks | tuple[np.ndarray, np.ndarray]":
        """The DMP's landmarks in SI for meta parameters ``meta_si`` ((m,), SI).

        Either ``(start (D,), goal (D,))`` (the typical duration is kept) or a
        :class:`Landmarks`, which may also set the time constant ``tau_s``.
        """

    def forward(self, meta_si: np.ndarray) -> np.ndarray | None:
        """The task outcome ((k,), SI) of meta parameters ``meta_si``; None: no forward model."""
        return None

    def outcomes(self, meta_si: np.ndarray) -> np.ndarray:
        """The outcomes ((n, k), SI) of a batch of meta parameters ((n, m), SI); NaN rows where
        :meth:`forward` has none. Row by row here; a task with a batched forward model (the
        throw, the strike) overrides it, and data sets and studies call this one.

        Raises
        ------
        ValidationError
            ``meta_si`` is not real numbers (strings, bools), not of shape (n, m), or a row
            holds NaN or infinity (named: a user's forward model would get it and answer
            garbage or fail in its own words).
        """
        meta_si = as_float_array(meta_si, "meta_si", ndim=2, last_dim=len(self.meta_space),
                                 allow_nonfinite=True)  # (n, m) SI
        # ~3 us a call, which the library's own refine steps skip (checked_outcomes)
        refuse_nonfinite_rows(self, meta_si)
        return self._forward_rows(meta_si)

    def _forward_rows(self, meta_si: np.ndarray) -> np.ndarray:
        """:meth:`outcomes` of a checked (n, m) float64 SI array, without the checks (one loop
        for the public method and the library's own callers, :func:`checked_outcomes`)."""
        k = len(self.task_space)
        out = np.full((meta_si.shape[0], k), np.nan)  # (n, k) SI
        for i, row in enumerate(meta_si):
            reached = self.forward(row)
            if reached is not None:
                # a forward model of the wrong length failed in numpy's words ("cannot reshape
                # array of size 1 into shape (2,)"), naming neither the task nor forward()
                # ... and np.asarray(reached, float) cast booleans ([True, False] as 1, 0) and
                # numeric strings: as_float_array refuses them, as everywhere in the library
                if type(reached) is np.ndarray and reached.dtype == np.float64:
                    y = reached.reshape(-1)  # (k,) if well formed
                else:
                    try:
                        y = as_float_array(reached, "forward()", allow_nonfinite=True).reshape(-1)
                    except ValidationError:
                        y = None
                if y is None or y.shape != (k,):
                    raise ValidationError(f"task {self.name!r}: forward() returned {reached!r} for meta_si row {i}, "
                                          f"expected {k} numbers ({', '.join(self.task_space.si_names)}) or None")
                out[i] = y
        return out

    @property
    def has_forward(self) -> bool:
        """Whether :meth:`forward` is implemented."""
        return type(self).forward is not Task.forward

    def feasible(self, motion: Any) -> tuple[bool, str]:
        """Whether a planned motion can be executed, and why not.

        The motion is a :class:`~dmpmanifold.dmp.Rollout`, or a
        :class:`~dmpmanifold.dmp.pose.PoseRollout` (with ``orientation`` and
        ``angular_velocity``) when the typical trajectory carries an orientation track.
        """
        return True, ""

    @property
    def has_feasible(self) -> bool:
        return type(self).feasible is not Task.feasible

    @property
    def box_verified(self) -> bool:
        """Whether :meth:`feasible` was checked ahead of time over the whole meta box.

        A task returns True only when a box check backs it (the throw's
        ``benchmarks/check_arm_box.py``, its members' ``member_arm_check``, each run by a
        test): the adapter then skips the per-plan motion check for meta parameters inside
        the box, as the paper's run time does, and still checks any plan that leaves it.
        Default False: every plan is checked.
        """
        return False

    def check_data(self, table: Any, source: str = "data") -> None:
        """Refuse a data table that lacks one of this task's parameters (naming it).

        A table may hold more columns (a simulator's release or rest state); a task that
        wants to refuse those (:class:`~dmpmanifold.core.file_task.FileTask`) overrides this.
        """
        names = (*self.meta_space.names, *self.task_space.names)
        missing = [n for n in names if n not in table.columns]
        if missing:
            # a ';'-separated file or 'r_m ' with a space: said as the throw's and a file task's readers say it
            hints = header_hints(missing, table.columns)
            raise ValidationError(f"{source}: missing column(s) {missing} that the task {self.name!r} declares; "
                                  f"found {[str(c) for c in table.columns]}" + (f" ({'; '.join(hints)})" if hints else ""))

    def options(self) -> dict[str, Any]:
        """The keyword arguments that rebuild this task: ``get_task(self.name, **self.options())``.

        Saved in a model bundle beside the name, so a task built with options (the throw with
        another flight model) comes back as it was fitted, not as its default. Values must be
        JSON scalars (str, int, float, bool). Default: no options.
        """
        return {}

    def to_record(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """How a model bundle refers to this task: by registered name and :meth:`options`.

        A task that can be embedded whole (:class:`~dmpmanifold.core.file_task.FileTask`)
        overrides this.
        """
        options = self.options()
        if not isinstance(options, dict) or not all(
                isinstance(k, str) and isinstance(v, (str, int, float, bool)) for k, v in options.items()):
            raise ValidationError(f"task {self.name!r}: options() must map names to JSON scalars, got {options!r}")
        return {"source": "registered", "name": self.name, "options": dict(options)}, {}


def check_task(task: Task) -> None:
    """Refuse a task whose declared attributes are missing or of the wrong type, naming each.

    A subclass that forgot one (``meta_space``), or set a plain dict or tuple where a
    :class:`ParameterSpace` or :class:`Typical` is needed, failed later, deep in the library,
    as ``AttributeError: 'dict' object has no attribute 'names'``; a ``dmp_params`` key that
    :class:`~dmpmanifold.dmp.TDMP` does not take failed as a TypeError of ``TDMP.__init__``.

    Raises
    ------
    ValidationError
        The first attribute missing or of the wrong type.
    """
    cls = type(task).__name__
    wanted = (("meta_space", ParameterSpace, "a ParameterSpace of the DMP's meta parameters"),
              ("task_space", ParameterSpace, "a ParameterSpace of the task parameters"),
              ("typical", Typical, "a Typical trajectory"))
    name = getattr(task, "name", None)
    if not isinstance(name, str) or not name:
        raise ValidationError(f"task {cls}: name must be a non-empty string (set it in the class), got {name!r}")
    for attr, kind, what in wanted:
        if not hasattr(task, attr):
            raise ValidationError(f"task {name!r}: {attr} is not set; a Task sets {attr} to {what} "
                                  "(in the class or in __init__)")
        value = getattr(task, attr)
        if not isinstance(value, kind):
            raise ValidationError(f"task {name!r}: {attr} must be {what}, got {type(value).__name__}")
    params = task.dmp_params
    if not isinstance(params, Mapping):
        raise ValidationError(f"task {name!r}: dmp_params must be a mapping of TDMP keyword arguments, "
                              f"got {type(params).__name__}")
    known = [p for p in inspect.signature(TDMP).parameters if p not in ("times", "typical_positions")]
    unknown = [k for k in params if k not in known]
    if unknown:
        raise ValidationError(f"task {name!r}: dmp_params has unknown TDMP argument(s) {unknown}; "
                              f"known: {', '.join(known)}")


_FACTORIES: dict[str, Callable[[], Task]] = {}


def register_task(name: str, factory: Callable[[], Task], *, replace: bool = False) -> None:
    """Make ``get_task(name)`` return ``factory()``.

    Raises
    ------
    ValidationError
        ``name`` is taken (pass ``replace=True``) or ``factory`` is not callable.
    """
    if not isinstance(name, str) or not name:
        raise ValidationError(f"task name must be a non-empty string, got {name!r}")
    if not callable(factory):
        raise ValidationError(f"task {name!r}: factory must be callable, got {type(factory).__name__}")
    if name in _FACTORIES and not replace:
        raise ValidationError(f"task {name!r} is already registered (pass replace=True)")
    _FACTORIES[name] = factory


def _entry_points() -> dict[str, Any]:
    return {ep.name: ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}


def available_tasks() -> list[str]:
    """Names of the registered tasks and the entry points of installed packages."""
    return sorted(set(_FACTORIES) | set(_entry_points()))


def get_task(name: str, **kwargs: Any) -> Task:
    """The task registered (or installed as an entry point) under ``name``, built with ``kwargs``.

    Raises
    ------
    ValidationError
        No such task (naming the known ones), or its factory does not return a Task.
    """
    factory = _FACTORIES.get(name)
    if factory is None:
        ep = _entry_points().get(name)
        if ep is None:
            raise ValidationError(f"unknown task {name!r}; known: {', '.join(available_tasks()) or 'none'}")
        try:
            factory = ep.load()
        except Exception as exc:  # a broken third-party package: say which one
            raise ValidationError(f"task {name!r}: entry point {ep.value!r} cannot be loaded ({exc})") from None
    task = factory(**kwargs)
    if not isinstance(task, Task):
        raise ValidationError(f"task {name!r}: its factory returned {type(task).__name__}, not a Task")
    return task
