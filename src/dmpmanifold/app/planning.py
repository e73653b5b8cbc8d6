"""The planner behind ``dmpmanifold app`` as plain functions: a loaded model and a target in,
a plan record (or a refusal record) out, with the data the page draws.

Nothing here imports a web framework: the page (:mod:`.page`) only lays out what these
functions return, and the tests call them directly.

Three kinds of model, told apart as ``dmpmanifold adapt`` tells them apart (and planned with
the same calls, so the numbers and the files are the command's):

- ``"throw"``: a map folder from ``dmpmanifold fit`` (a :class:`~dmpmanifold.tasks.throw.map.TaskMetaMap`)
  or an adapter bundle, planned by :meth:`Adapter.plan <dmpmanifold.tasks.throw.adaptation.adapter.Adapter.plan>`
  with ``refine=0`` (``adapt``'s default);
- ``"library"``: a library folder (:func:`~dmpmanifold.core.library.is_task_library`) fitted on
  member-column data, planned by :class:`~dmpmanifold.core.library.LibraryAdapter` with its
  default refine, as ``adapt`` (1 when every member has a forward model, else 0); the plan names
  the member used and why;
- ``"task"``: a generic :class:`~dmpmanifold.core.task_map.TaskMap` (``fit --task``), planned
  by :class:`~dmpmanifold.core.adapter.TaskAdapter` with ``refine=0``.

Throw plans (single map or library member) also carry what the page draws of the throw: the
HP6's joint trajectory with the holder law (controller convention, against the arm's limits),
stick-figure poses of the arm, the ball's flight from the release to the floor, and the
floor grid of supported targets.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Mapping, Sequence

import numpy as np

from ..core.adapter import TaskAdapter
from ..core.library import LibraryAdapter, LibraryPlan, TaskLibrary, is_task_library
from ..core.motion_io import write_motion_csv
from ..core.support import TrainingSupport
from ..core.task_map import TaskMap
from ..errors import RefusedTargetError, ValidationError
from ..persistence import MAX_MODEL_JSON_BYTES, MODEL_JSON
from ..robots import hp6
from ..tasks.throw.adaptation.adapter import Adapter, Plan
from ..tasks.throw.adaptation.export import (
    motion_joint_message,
    plan_joint_message,
    write_joint_trajectory,
    write_trajectory_csv,
)
from ..tasks.throw.constants import GRAVITY_MPS2
from ..tasks.throw.flight import drag_constant_per_kg, land
from ..tasks.throw.holder import HOLDER_ORIENTATION
from ..tasks.throw.mat import MatLayout
from ..tasks.throw.members import ThrowMember

__all__ = [
    "Kind", "LoadedModel", "PlanRecord", "Refusal", "SupportGrid", "FLOOR_VIEW_M", "GRID_SPACING_M",
    "load_model", "load_models", "model_names", "default_models", "plan_target", "plan_downloads",
    "support_grid", "mat_marks", "flight_path", "DOWNLOAD_NAMES", "model_from_adapter", "model_from_library",
    "model_from_task_map",
]

Kind = Literal["throw", "library", "task"]

#: the floor the top view shows [m]: x from behind the base to past the mat, y both sides;
#: wide enough for the library's lobs (r 0.4-1.0 m at up to +-152 deg) and its far throws
#: (r up to 1.87 m at +-83 deg), see docs/throw_library.md
FLOOR_VIEW_M: dict[str, tuple[float, float]] = {"x": (-1.1, 2.4), "y": (-2.0, 2.0)}
#: spacing of the clickable floor grid [m]: a click plans the nearest grid point, so this is
#: the resolution of a click (typed numbers are exact)
GRID_SPACING_M: float = 0.03
#: radii the floor grid covers [m] (the arm cannot throw into its own base)
GRID_RADII_M: tuple[float, float] = (0.25, 2.4)
#: file names of the downloads, as a user would pass them to ``dmpmanifold adapt``
DOWNLOAD_NAMES: dict[str, str] = {"trajectory": "trajectory.csv", "joint_json": "joint_trajectory.json",
                                  "joint_yaml": "joint_trajectory.yaml"}
#: instants of the arm's stick figure in the 3-D view (fractions of the moving part of the motion), plus the release
_POSE_FRACTIONS = np.linspace(0.0, 1.0, 9)
#: samples of the drawn ball flight
_FLIGHT_SAMPLES = 80
_DRAG_FLIGHTS = ("drag", "attenuated_drag")


@dataclass
class LoadedModel:
    """A model ready to plan with, as the page lists it in its task selector.

    Attributes
    ----------
    label : str
        The selector's entry.
    kind : {"throw", "library", "task"}
    source : str
        The model folder, or a sentence saying how the built-in model was made.
    adapter : Adapter or LibraryAdapter or TaskAdapter
    target_names : tuple of str
        Task parameters of a target, table units (``r_m``, ``alpha_deg``, ``h_m`` for a kernel map).
    default_target : dict
        The target the page opens with: one that plans (the centre of the training targets'
        range, else the training target nearest to it that plans, see :func:`_opening_target`);
        the centre, refused, only when none of the targets tried plans.
    refine : int
        Newton steps each plan takes (``dmpmanifold adapt``'s default for this kind).
    on_floor : bool
        The target is a landing point on the floor (throw and throw library): the page shows
        the mat and the 3-D throw.
    """

    label: str
    kind: Kind
    source: str
    adapter: Any
    target_names: tuple[str, ...]
    default_target: dict[str, float]
    refine: int = 0
    on_floor: bool = True

    @property
    def takes_height(self) -> bool:
        """Whether a target includes the endpoint height ``h_m`` (a kernel map's third input)."""
        return "h_m" in self.target_names


@dataclass
class Refusal:
    """A target the model does not support: why, and the nearest target it does.

    Attributes
    ----------
    target : dict
        The target asked for (table units).
    reason : str
        The adapter's reason (the same words ``dmpmanifold adapt`` prints).
    message : str
        The whole error message.
    nearest : dict
        The nearest supported target (table units; empty when the adapter names none, e.g.
        an arm refusal).
    member : str or None
        For a library: the member the nearest target belongs to.
    error : str
        The error class (``OutOfManifoldError``, ``UnreachableError``).
    suggestion : dict or None
        A target near this one that the model plans (what the page's button plans):
        ``nearest`` if it plans, else the nearest supported point of the floor grid that
        plans (on the floor, in metres). The adapter's nearest is its nearest *training*
        target, which on the edge of the data is often refused itself (landing tolerance,
        meta box); None when nothing near plans or the model has no floor.
    """

    target: dict[str, float]
    reason: str
    message: str
    nearest: dict[str, float]
    member: str | None = None
    error: str = "OutOfManifoldError"
    suggestion: dict[str, float] | None = None

    @property
    def suggests_nearest(self) -> bool:
        """Whether :attr:`suggestion` is the adapter's :attr:`nearest` (exactly, or as the
        number boxes show it, :func:`shown_target`), not a grid point found in its stead."""
        if not self.suggestion or not self.nearest or not set(self.suggestion) <= set(self.nearest):
            return False
        near = {k: float(self.nearest[k]) for k in self.suggestion}
        return self.suggestion in (near, shown_target(near))

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe record, keyed as ``dmpmanifold adapt --json`` keys a refusal (plus ``suggestion``)."""
        return {"refused": True, "error": self.error, "reason": self.reason, "target": dict(self.target),
                "nearest_supported": dict(self.nearest), "message": self.message,
                **({"member": self.member} if self.member else {}), "suggestion": self.suggestion}


@dataclass
class PlanRecord:
    """A planned motion with everything the page shows of it (SI unless a name says otherwise).

    Attributes
    ----------
    kind : {"throw", "library", "task"}
    target, meta : dict
        The target and the meta parameters (table units, e.g. ``beta_deg``).
    predicted : dict or None
        The forward model's outcome (``r_m``, ``alpha_deg`` for a throw), None without one.
    summary : dict
        The plan's JSON record, exactly what ``dmpmanifold adapt --json`` prints.
    member, why : str or None, dict or None
        For a library: the member that planned it and the choice's numbers.
    flags : list of str
        Checks the plan waived (a throw plan's ``reasons``, a task or library plan's
        ``TaskPlan.flags``); empty for a plan every check accepted. The page plans as
        ``adapt`` does, waiving nothing, so a plan that misses a check is a :class:`Refusal`
        instead (a library's missed outcome tolerance included).
    note : str
        A task plan's word on its feasibility check (``TaskPlan.reason``, e.g. that the box
        was checked ahead of time).
    t : ndarray, shape (T,)
    position, velocity : ndarray, shape (T, D)
        The motion (SI; D = 3 for a throw).
    axes : tuple of str
        Axis names of the motion (``x_m, y_m, z_m`` for a throw).
    speed : ndarray, shape (T,)
        ``|velocity|`` [m/s for a Cartesian motion].
    release_time_s : float or None
    release_position_m, release_velocity_mps : ndarray, shape (3,), or None
    landing_m : ndarray, shape (3,), or None
        The predicted landing point.
    flight_time_s : float or None
    flight_m : ndarray, shape (N, 3), or None
        The ball's path from the release to the landing.
    joints : dict or None
        ``names``, ``q_deg`` (T, 6) and ``qdot_degps`` (T, 6) in the controller convention,
        ``lower_deg``, ``upper_deg``, ``speed_limit_degps`` (6,), ``ik_ok`` (T,) and
        ``min_margin_deg``, ``max_speed_ratio`` (6,) over the motion.
    arm_poses_m : ndarray, shape (n_poses, 9, 3), or None
        Stick figure of the arm (floor under the base, DH frames 0..6, ball) at the instants
        ``arm_pose_times_s`` (spread over the part of the motion that moves); the last pose is the release.
    arm_pose_times_s : ndarray, shape (n_poses,), or None
    plan : Plan or LibraryPlan or TaskPlan
        The adapter's own plan (the downloads are written from it).
    joint_arm : HP6 or None
        For a plan of the throw's library: the member's arm, whose JointTrajectory
        ``dmpmanifold adapt --joint-trajectory`` writes (``exports_joints`` True).
    """

    kind: Kind
    target: dict[str, float]
    meta: dict[str, float]
    predicted: dict[str, float] | None
    summary: dict[str, Any]
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    axes: tuple[str, ...]
    speed: np.ndarray
    plan: Any = field(repr=False)
    member: str | None = None
    why: dict[str, Any] | None = None
    flags: list[str] = field(default_factory=list)
    note: str = ""
    release_time_s: float | None = None
    release_position_m: np.ndarray | None = None
    release_velocity_mps: np.ndarray | None = None
    landing_m: np.ndarray | None = None
    flight_time_s: float | None = None
    flight_m: np.ndarray | None = None
    joints: dict[str, Any] | None = None
    arm_poses_m: np.ndarray | None = None
    arm_pose_times_s: np.ndarray | None = None
    exports_joints: bool = False
    joint_arm: Any = field(default=None, repr=False)


@dataclass
class SupportGrid:
    """The clickable floor grid and which of its points the model supports.

    Attributes
    ----------
    x_m, y_m : ndarray, shape (n,)
        Grid points on the floor [m].
    r_m, alpha_deg : ndarray, shape (n,)
        The same points as targets.
    supported : ndarray of bool, shape (n,)
        Whether a plan for the point would be accepted (throw: the adapter's own checks,
        range, hull, meta box and landing tolerance; library: some member's support holds it).
    """

    x_m: np.ndarray
    y_m: np.ndarray
    r_m: np.ndarray
    alpha_deg: np.ndarray
    supported: np.ndarray

    @property
    def fraction(self) -> float:
        return float(self.supported.mean()) if len(self.supported) else 0.0


# ---------------------------------------------------------------------------------------- models
def _model_kind(path: Path) -> str:
    """The ``kind`` recorded in a model folder's ``model.json`` ('' if unreadable: the loader says why)."""
    p = path / MODEL_JSON
    try:
        if p.stat().st_size > MAX_MODEL_JSON_BYTES:
            return ""
        record = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError, RecursionError):
        return ""
    return str(record.get("kind", "")) if isinstance(record, dict) else ""


def _centre_target(support: TrainingSupport, names: tuple[str, ...]) -> dict[str, float]:
    """The centre of the training targets' range, or the nearest training target if the centre
    is outside the hull (a non-convex region)."""
    x = 0.5 * (support.low + support.high)  # (k,)
    if not bool(support.in_hull(x[None, :])[0]):
        x = support.nearest(x[None, :])[0]
    return {n: float(v) for n, v in zip(names, x)}


#: most targets :func:`_opening_target` plans before it gives up (a plan takes ~10 ms: this
#: bounds what a model whose data is refused nearly everywhere adds to the start-up)
_MAX_OPENING_TRIES = 25


def _opening_target(model: LoadedModel, first: dict[str, float], inputs: np.ndarray, centre: np.ndarray,
                    scale: np.ndarray) -> dict[str, float]:
    """A target to open the page with that plans.

    ``first`` (the centre of the training targets' range, or the nearest training target to
    it) if it plans, else the training targets (``inputs``, ``(n, k)`` table units) nearest to
    ``centre`` first, distances in units of the range's span ``scale``; at most
    :data:`_MAX_OPENING_TRIES` plans in all. The centre can be refused at a corner of the meta
    box or by the landing tolerance (``fit --inputs r_m,alpha_deg --outputs R_m,beta_deg,h_m``
    on the q = 4 factorial lands its centre 2.1 % long: ``benchmarks/bench_app.py --counts``); the
    page would then open on a refusal. If nothing tried
    plans, ``first``: the page shows its refusal, which is the truth about the model.
    """
    if _plans_quietly(model, first):
        return first
    x0 = np.array([first[n] for n in model.target_names])
    order = np.argsort(np.linalg.norm((inputs - centre) / scale, axis=1), kind="stable")
    tried = 1
    seen: set[tuple[float, ...]] = {tuple(x0.tolist())}
    for i in order:
        key = tuple(inputs[i].tolist())
        if key in seen:  # a design repeats its targets (replicates): planning one again says nothing new
            continue
        if tried >= _MAX_OPENING_TRIES:
            break
        seen.add(key)
        tried += 1
        cand = {n: float(v) for n, v in zip(model.target_names, inputs[i])}
        if _plans_quietly(model, cand):
            return cand
    return first


def _support_scale(support: TrainingSupport) -> np.ndarray:
    return np.where(support.high > support.low, support.high - support.low, 1.0)


def model_from_adapter(adapter: Adapter, label: str, source: str) -> LoadedModel:
    """A :class:`LoadedModel` of a throw :class:`Adapter`."""
    names = tuple(adapter.model.inputs)
    s = adapter.support
    model = LoadedModel(label, "throw", source, adapter, names, _centre_target(s, names), refine=0, on_floor=True)
    model.default_target = _shown_if_plans(model, _opening_target(model, model.default_target, s.inputs,
                                                                  0.5 * (s.low + s.high), _support_scale(s)))
    return model


def model_from_library(library: TaskLibrary, label: str, source: str) -> LoadedModel:
    """A :class:`LoadedModel` of a fitted :class:`TaskLibrary`."""
    adapter = LibraryAdapter(library)
    names = tuple(adapter.space.names)
    # the centre of all members' targets (r 1.13 m, alpha 0 for the throw's library) if a member
    # holds it, else the first member's centre; _opening_target moves off it if it is refused
    box = library.support_box()
    target = {n: 0.5 * (lo + hi) for n, (lo, hi) in box.items()}
    if not adapter.candidates(target):
        first = library[library.names[0]]
        target = _centre_target(TrainingSupport(first.train_inputs_, names), names)
    on_floor = names == ("r_m", "alpha_deg") and all(isinstance(library[n].task, ThrowMember) for n in library.names)
    # the library's default, as ``dmpmanifold adapt`` plans it: one Newton step through the
    # member's forward model when every member has one (docs/throw_library.md)
    model = LoadedModel(label, "library", source, adapter, names, target, refine=adapter.default_refine,
                        on_floor=on_floor)
    inputs = np.concatenate([np.asarray(library[n].train_inputs_, float) for n in library.names])
    lo, hi = np.array([box[n][0] for n in names]), np.array([box[n][1] for n in names])
    model.default_target = _shown_if_plans(model, _opening_target(model, target, inputs, 0.5 * (lo + hi),
                                                                  np.where(hi > lo, hi - lo, 1.0)))
    return model


def model_from_task_map(task_map: TaskMap, label: str, source: str) -> LoadedModel:
    """A :class:`LoadedModel` of a generic :class:`TaskMap` (``fit --task``)."""
    adapter = TaskAdapter(task_map)
    names = tuple(task_map.inputs)
    s = adapter.support
    model = LoadedModel(label, "task", source, adapter, names, _centre_target(s, names), refine=0, on_floor=False)
    model.default_target = _shown_if_plans(model, _opening_target(model, model.default_target, s.inputs,
                                                                  0.5 * (s.low + s.high), _support_scale(s)))
    return model


def load_model(path: str | os.PathLike, label: str | None = None, name: str | None = None) -> LoadedModel:
    """Load a model folder as ``dmpmanifold adapt`` would: a library folder, a generic task
    map, or a throw map folder / adapter bundle.

    ``label`` is the selector's entry (default: ``name``, then what the model is); ``name``
    the folder as the label names it (default its last part; :func:`load_models` passes the
    part of the path that tells several folders apart).

    Raises
    ------
    ValidationError
        The path does not exist or is not a folder.
    ModelFileError
        The folder holds no model, or a malformed one (the loader names the field).
    """
    if not os.fspath(path):  # Path("") is the current folder: its error would name "." (--model "$UNSET")
        raise ValidationError("--model '': an empty path (no model folder named)")
    p = Path(path)
    if not p.exists():
        raise ValidationError(f"--model {path}: no such model folder")
    if not p.is_dir():
        raise ValidationError(f"--model {path}: not a folder (a model is the folder `dmpmanifold fit` writes)")
    name = p.name if name is None else name
    if is_task_library(p):
        library = TaskLibrary.load(p)
        throws = all(isinstance(library[n].task, ThrowMember) for n in library.names)
        what = "typical throws" if throws else "typical motions"
        return model_from_library(library, label or f"{name}: library of {len(library)} {what}", str(p))
    if _model_kind(p) == "TaskMap":
        task_map = TaskMap.load(p)
        return model_from_task_map(task_map, label or f"{name}: task {task_map.task.name}", str(p))
    adapter = Adapter.load(p)
    return model_from_adapter(adapter, label or f"{name}: throw map ({', '.join(adapter.model.inputs)})", str(p))


def model_names(paths: Sequence[str | os.PathLike]) -> list[str]:
    """For each folder, the shortest end of its path that no other folder's path ends with.

    The README fits every model with ``--out model``, so ``--model a/model --model b/model``
    is the usual case: named by their last part alone both would read ``model``. Compared as
    absolute paths (``os.path.abspath``: symbolic links are not followed, the name is the path
    the user typed), so ``model`` beside ``x/model`` reads ``<cwd's name>/model``. The same
    folder given twice keeps one name (:func:`load_models` numbers the second entry).
    """
    parts = [Path(os.path.abspath(os.fspath(p))).parts for p in paths]
    names = []
    for i, own in enumerate(parts):
        others = [q for j, q in enumerate(parts) if j != i and q != own]
        k = 1
        while k < len(own) and any(q[-k:] == own[-k:] for q in others):
            k += 1
        names.append(os.path.join(*own[-k:]))
    return names


def load_models(paths: Sequence[str | os.PathLike]) -> list[LoadedModel]:
    """Load every folder (:func:`load_model`), each labelled by the end of its path that tells
    it apart from the others (:func:`model_names`), so that no two selector entries read alike.
    A label that still repeats (the same folder twice) gets `` (2)``, `` (3)``... The page
    selects by place, not by label, so even then each entry plans with its own model."""
    loaded = [load_model(p, name=n) for p, n in zip(paths, model_names(paths))]
    seen: dict[str, int] = {}
    for m in loaded:
        seen[m.label] = seen.get(m.label, 0) + 1
        if seen[m.label] > 1:
            m.label = f"{m.label} ({seen[m.label]})"
    return loaded


def default_models(seed: int = 0) -> list[LoadedModel]:
    """The built-in models, trained in seconds on the built-in simulation (ballistic flight):

    - the throw's single typical throw: the README's data set (factorial, q = 5, 125 throws) and
      the default kernel map of ``dmpmanifold fit`` (input groups and radius warp chosen by
      validation on the training data);
    - the throw's library of typical throws: each of the nine members' q = 7 factorial and its
      kernel map (:func:`~dmpmanifold.tasks.throw.members.throw_library`).
    """
    from ..tasks.throw.dataset import simulate_dataset
    from ..tasks.throw.members import throw_library
    from ..tasks.throw.selection import analysis_groups, fit_default_map

    table, meta = simulate_dataset("factorial", "ballistic", q=5)
    inputs, outputs = ("r_m", "alpha_deg", "h_m"), ("R_m", "beta_deg")
    try:
        groups = analysis_groups(table, inputs, outputs)
    except ValidationError:
        groups = None  # as `fit` does: every input feeds every output
    info = {"data": "built-in simulation (factorial, q = 5, ballistic)", "data_metadata": meta}
    model, _ = fit_default_map(table, inputs, outputs, flight="ballistic", groups=groups, random_state=seed, info=info)
    single = model_from_adapter(Adapter(model), "throw: one typical throw (kernel map)",
                                "built-in: 125 ballistic throws (factorial q = 5), the default kernel map of `fit`")
    library = throw_library("ballistic", q=7, random_state=seed)
    lib = model_from_library(library, f"throw: library of {len(library)} typical throws",
                             f"built-in: {len(library)} members x 343 ballistic throws (factorial q = 7), kernel maps")
    return [single, lib]


# ---------------------------------------------------------------------------------------- planning
def _plan_throw(adapter: Adapter, target: Mapping[str, float]) -> Plan:
    # the call `dmpmanifold adapt --r-m R --alpha-deg A [--h-m H]` makes (refine 0)
    h = target.get("h_m")
    return adapter.plan(float(target["r_m"]), np.deg2rad(float(target["alpha_deg"])),
                        None if h is None else float(h), refine=0, allow_extrapolation=False)


def _check_target(model: LoadedModel, target: Mapping[str, Any]) -> dict[str, float]:
    # a name the model does not take (h_m for a library, a misspelt name) would be dropped and
    # the plan made without it; adapt refuses it in the same words
    unknown = [n for n in target if n not in model.target_names]
    if unknown:
        raise ValidationError(f"target: unknown parameter(s) {unknown}; expected {', '.join(model.target_names)}")
    missing = [n for n in model.target_names if n not in target or target[n] is None]
    if missing:
        raise ValidationError(f"the target needs {', '.join(missing)}")
    out = {}
    for n in model.target_names:
        if isinstance(target[n], (bool, np.bool_)):  # float(True) is 1.0: a flag is no distance
            raise ValidationError(f"target {n} must be a number, got {target[n]!r}")
        try:
            v = float(target[n])
        except OverflowError:  # an int past float's range (10**400): as float("1e400") would read
            raise ValidationError(f"target {n} must be finite, got an integer of {len(str(abs(target[n])))} "
                                  "digits") from None
        except (TypeError, ValueError):
            raise ValidationError(f"target {n} must be a number, got {target[n]!r}") from None
        if not np.isfinite(v):
            raise ValidationError(f"target {n} must be finite, got {v}")
        out[n] = v
    return out


def plan_target(model: LoadedModel, target: Mapping[str, Any], grid: SupportGrid | None = None
                ) -> PlanRecord | Refusal:
    """Plan ``target`` (task parameters by name, table units) with ``model``.

    ``grid`` (the floor grid at the target's height, :func:`support_grid`) is where a refusal
    looks for its :attr:`Refusal.suggestion`; made when needed if not given.

    Returns
    -------
    PlanRecord
        The plan and the data the page draws of it.
    Refusal
        The model does not support the target: the reason and the nearest supported target.

    Raises
    ------
    ValidationError
        A target parameter is missing, unknown to the model, not a number or not finite.
    """
    x = _check_target(model, target)
    try:
        return _plan(model, x)
    except RefusedTargetError as exc:
        refusal = Refusal(target=x, reason=exc.reason or str(exc), message=str(exc), nearest=dict(exc.nearest),
                          member=getattr(exc, "member", None), error=type(exc).__name__)
    refusal.suggestion = _suggest(model, refusal, grid)
    return refusal


def _adapter_plan(model: LoadedModel, x: dict[str, float]) -> Any:
    """The adapter's own plan of ``x`` (``Plan``, ``LibraryPlan`` or ``TaskPlan``), as ``adapt`` makes it."""
    if model.kind == "throw":
        return _plan_throw(model.adapter, x)
    return model.adapter.plan(x, refine=model.refine)


def _plan(model: LoadedModel, x: dict[str, float]) -> PlanRecord:
    plan = _adapter_plan(model, x)
    if model.kind == "throw":
        return _throw_record(plan, x)
    if model.kind == "library":
        return _library_record(model.adapter, plan, x, model.on_floor)
    return _task_record(plan, x)


def _plans_quietly(model: LoadedModel, x: dict[str, float]) -> bool:
    """Whether the adapter plans ``x`` (its plan only: none of the record's IK and drawings)."""
    try:
        _adapter_plan(model, x)
    except RefusedTargetError:
        return False
    return True


def _plans(model: LoadedModel, x: dict[str, float]) -> bool:
    try:
        _plan(model, x)
    except RefusedTargetError:
        return False
    return True


FLOOR_DECIMALS = {"r_m": 4, "alpha_deg": 3}
"""Decimals of a floor point picked for the user (a click, a suggestion): the number boxes show
as many, so that the target shown is the target planned (0.1 mm, 0.001 deg)."""


def floor_target(r_m: float, alpha_deg: float) -> dict[str, float]:
    """A floor grid point as a target, rounded to :data:`FLOOR_DECIMALS`."""
    return shown_target({"r_m": r_m, "alpha_deg": alpha_deg})


#: decimals of the page's number box of a parameter not in :data:`FLOOR_DECIMALS`, by the end of its name
BOX_DECIMALS_BY_SUFFIX = {"_m": 3, "_deg": 2}


def box_decimals(name: str) -> int | None:
    """Decimals the page's number box of ``name`` shows (None: 4 significant digits, ``%.4g``)."""
    if name in FLOOR_DECIMALS:
        return FLOOR_DECIMALS[name]
    return next((d for suffix, d in BOX_DECIMALS_BY_SUFFIX.items() if name.endswith(suffix)), None)


def shown_target(target: Mapping[str, Any]) -> dict[str, float]:
    """``target`` rounded to the decimals its number boxes show (:func:`box_decimals`; others as given)."""
    return {n: float(v) if box_decimals(n) is None else round(float(v), box_decimals(n)) for n, v in target.items()}


def _shown_if_plans(model: LoadedModel, target: dict[str, float]) -> dict[str, float]:
    """``target`` as the boxes show it if that plans too, else ``target``: the page opens on the
    numbers it shows, so that ``adapt`` given those numbers plans what the page shows."""
    shown = shown_target(target)
    return shown if shown == target or _plans_quietly(model, shown) else target


#: most grid points :func:`_suggest` tries, nearest first
_MAX_SUGGESTION_TRIES = 25


def _suggest(model: LoadedModel, refusal: Refusal, grid: SupportGrid | None) -> dict[str, float] | None:
    """:attr:`Refusal.suggestion`: the adapter's nearest if it plans, else the nearest grid point that does."""
    if refusal.nearest and set(refusal.nearest) >= set(model.target_names):
        near = {n: float(refusal.nearest[n]) for n in model.target_names}
        for cand in (shown_target(near), near):  # as the boxes show it, if that still plans
            if _plans(model, cand):
                return cand
    if not model.on_floor:
        return None
    h = refusal.target.get("h_m")
    grid = grid if grid is not None else support_grid(model, h_m=h)
    idx = np.flatnonzero(grid.supported)
    if not len(idx):
        return None
    a = np.deg2rad(refusal.target["alpha_deg"])
    tx, ty = refusal.target["r_m"] * np.cos(a), refusal.target["r_m"] * np.sin(a)
    order = idx[np.argsort(np.hypot(grid.x_m[idx] - tx, grid.y_m[idx] - ty), kind="stable")]
    for i in order[:_MAX_SUGGESTION_TRIES]:
        cand = floor_target(grid.r_m[i], grid.alpha_deg[i])
        if h is not None:
            cand["h_m"] = h
        if _plans(model, cand):
            return cand
    return None


def flight_path(flight: str, position_m: np.ndarray, velocity_mps: np.ndarray, time_s: float,
                n: int = _FLIGHT_SAMPLES) -> np.ndarray:
    """Ball centre from the release over the flight time, ``(n, 3)`` [m], for drawing.

    Ballistic (and attenuated: the attenuation is already in the release velocity):
    ``p(t) = p0 + v0 t - g t^2 / 2 e_z``. With drag: ``dv/dt = -g e_z - (k/m)|v| v`` (the
    flight model of :func:`~dmpmanifold.tasks.throw.flight.drag_landing`) by RK4 with 20 steps
    between samples; the last sample is the model's landing time.
    """
    t = np.linspace(0.0, float(time_s), n)  # (n,)
    p0, v0 = np.asarray(position_m, float), np.asarray(velocity_mps, float)
    if flight not in _DRAG_FLIGHTS:
        path = p0 + t[:, None] * v0
        path[:, 2] -= 0.5 * GRAVITY_MPS2 * t**2
        return path
    k = drag_constant_per_kg()

    def deriv(s: np.ndarray) -> np.ndarray:
        v = s[3:]
        a = -k * np.linalg.norm(v) * v
        a[2] -= GRAVITY_MPS2
        return np.concatenate([v, a])

    out = np.empty((n, 3))
    s = np.concatenate([p0, v0])
    out[0] = p0
    h = (t[1] - t[0]) / 20 if n > 1 else 0.0
    for i in range(1, n):
        for _ in range(20):
            k1 = deriv(s)
            k2 = deriv(s + 0.5 * h * k1)
            k3 = deriv(s + 0.5 * h * k2)
            k4 = deriv(s + h * k3)
            s = s + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        out[i] = s[:3]
    return out


def _joints(times: np.ndarray, position: np.ndarray, arm: hp6.HP6 | None, release_time_s: float | None
            ) -> tuple[dict[str, Any], np.ndarray, np.ndarray]:
    """Joint record (controller convention, degrees) and the arm's stick-figure poses."""
    arm = hp6.check_arm(arm)
    jt = hp6.joint_trajectory(times, position, HOLDER_ORIENTATION, arm=arm)
    q_c = hp6.to_controller(jt.q, arm=arm)  # (T, 6) rad, NaN where IK failed
    qdot_c = jt.qdot * arm.signs  # (T, 6) rad/s
    lo, hi = np.asarray(arm.lower_limits_deg), np.asarray(arm.upper_limits_deg)
    sp = np.asarray(arm.speed_limits_deg_s)
    q_deg, qdot_deg = np.rad2deg(q_c), np.rad2deg(qdot_c)
    with np.errstate(invalid="ignore"):
        margin = np.nanmin(np.minimum(q_deg - lo, hi - q_deg), axis=0) if jt.ik_ok.any() else np.full(6, np.nan)
        ratio = np.nanmax(np.abs(qdot_deg), axis=0) / sp if jt.ik_ok.any() else np.full(6, np.nan)
    joints = {"names": hp6.JOINT_NAMES, "q_deg": q_deg, "qdot_degps": qdot_deg, "lower_deg": lo, "upper_deg": hi,
              "speed_limit_degps": sp, "ik_ok": jt.ik_ok, "min_margin_deg": margin, "max_speed_ratio": ratio}
    # the instants spread over the part of the motion that moves (a throw rests before and after)
    speed = np.linalg.norm(np.gradient(position, times, axis=0), axis=1)  # (T,)
    moving = np.flatnonzero(speed > 0.02 * speed.max()) if speed.max() > 0 else np.arange(len(times))
    lo, hi = (int(moving[0]), int(moving[-1])) if len(moving) else (0, len(times) - 1)
    idx = list(np.round(lo + _POSE_FRACTIONS * (hi - lo)).astype(int))
    if release_time_s is not None:
        idx.append(int(np.argmin(np.abs(times - release_time_s))))
    idx = [i for i in idx if jt.ik_ok[i]]
    frames = hp6.link_frames(jt.q[idx], arm=arm)[..., :3, 3] if idx else np.empty((0, 8, 3))  # (n_poses, 8, 3)
    floor = np.zeros((len(idx), 1, 3))  # the column under the base stands on the floor
    return joints, np.concatenate([floor, frames], axis=1), times[idx]


def _throw_record(plan: Plan, target: dict[str, float]) -> PlanRecord:
    tr = plan.trajectory
    summary = plan.to_dict()
    land_ = land(plan.flight, plan.release_position_m[None, :], plan.release_velocity_mps[None, :], checked=True)
    t_fly = float(land_.time_s[0])
    joints, poses, pose_t = _joints(tr.t, tr.position, plan._arm, plan.release_time_s)
    return PlanRecord(
        kind="throw", target=target, meta=plan.meta(), summary=summary,
        predicted={"r_m": plan.predicted_r_m, "alpha_deg": float(np.rad2deg(plan.predicted_alpha_rad))},
        t=tr.t, position=tr.position, velocity=tr.velocity, axes=("x_m", "y_m", "z_m"),
        speed=np.linalg.norm(tr.velocity, axis=1), plan=plan, flags=list(plan.reasons),
        release_time_s=plan.release_time_s, release_position_m=plan.release_position_m,
        release_velocity_mps=plan.release_velocity_mps, landing_m=plan.predicted_landing_m,
        flight_time_s=t_fly, flight_m=flight_path(plan.flight, plan.release_position_m, plan.release_velocity_mps, t_fly),
        joints=joints, arm_poses_m=poses, arm_pose_times_s=pose_t)


def _library_record(adapter: LibraryAdapter, lplan: LibraryPlan, target: dict[str, float], on_floor: bool) -> PlanRecord:
    rec = _task_record(lplan.plan, target)
    rec.kind, rec.plan, rec.member, rec.why = "library", lplan, lplan.member, lplan.why
    rec.summary = lplan.to_dict()
    task = adapter.library[lplan.member].task
    if isinstance(task, ThrowMember):  # adapt --joint-trajectory exports the member's motion on its arm
        rec.exports_joints, rec.joint_arm = True, task.arm
    if on_floor and isinstance(task, ThrowMember):
        # the member's own throw of the plan's meta parameters: release and landing, world frame
        try:
            th = task.throw(lplan.plan.meta_si)
        except ValidationError:  # released below the landing plane: a motion without a flight to draw
            return rec
        rel, ld = th["release"], th["landing"]
        rec.release_time_s = rel["time_s"]
        rec.release_position_m, rec.release_velocity_mps = rel["position_m"], rel["velocity_mps"]
        rec.landing_m, rec.flight_time_s = ld["position_m"], ld["flight_time_s"]
        rec.flight_m = flight_path(task.flight, rel["position_m"], rel["velocity_mps"], ld["flight_time_s"])
        rec.joints, rec.arm_poses_m, rec.arm_pose_times_s = _joints(rec.t, rec.position, task.arm, rec.release_time_s)
    return rec


def _task_record(plan: Any, target: dict[str, float]) -> PlanRecord:
    m = plan.motion
    # a waived check (TaskPlan.flags, allow_miss) is shown as a warning, as a throw plan's are
    return PlanRecord(kind="task", target=target, meta=dict(plan.meta), summary=plan.to_dict(),
                      predicted=None if plan.predicted is None else dict(plan.predicted),
                      t=m.t, position=m.position, velocity=m.velocity, axes=tuple(plan.axes),
                      speed=np.linalg.norm(m.velocity, axis=1), plan=plan, flags=list(plan.flags),
                      note=plan.reason or "")


# ---------------------------------------------------------------------------------------- files
def plan_downloads(record: PlanRecord, keys: tuple[str, ...] | None = None, stride: int = 1) -> dict[str, bytes]:
    """The files ``dmpmanifold adapt`` writes for this plan, as bytes by :data:`DOWNLOAD_NAMES` key.

    Written by the same writers ``adapt`` calls (into a temporary folder, then read back), so
    they are the command's files byte for byte: for a throw map the Cartesian trajectory CSV
    (``--trajectory``) and the ROS JointTrajectory as JSON and YAML (``--joint-trajectory``,
    every ``stride``-th sample); for the throw's library the same two (the member's motion on
    its arm); for another library or a task map the motion CSV (``adapt`` writes no joint
    trajectory for those). ``keys`` picks files (default all): the YAML of a 5 s
    throw at 1 kHz takes seconds to write, so the page makes each file when it is asked for.
    """
    want = set(DOWNLOAD_NAMES) if keys is None else set(keys)
    unknown = sorted(want - set(DOWNLOAD_NAMES))
    if unknown:
        raise ValidationError(f"unknown download(s) {unknown}; known: {sorted(DOWNLOAD_NAMES)}")
    out: dict[str, bytes] = {}
    with tempfile.TemporaryDirectory(prefix="dmpmanifold-app-") as tmp:
        folder = Path(tmp)
        if record.kind == "throw":
            plan: Plan = record.plan
            if "trajectory" in want:
                write_trajectory_csv(plan.trajectory, folder / DOWNLOAD_NAMES["trajectory"])
            joint = [k for k in ("joint_json", "joint_yaml") if k in want]
            if joint:
                message = plan_joint_message(plan, stride=stride)
                for key in joint:
                    write_joint_trajectory(message, folder / DOWNLOAD_NAMES[key])
        else:
            plan = record.plan.plan if isinstance(record.plan, LibraryPlan) else record.plan
            if "trajectory" in want:
                write_motion_csv(plan.motion, plan.axes, folder / DOWNLOAD_NAMES["trajectory"])
            joint = [k for k in ("joint_json", "joint_yaml") if k in want] if record.exports_joints else []
            if joint:
                message = motion_joint_message(plan.motion, arm=record.joint_arm, stride=stride)
                for key in joint:
                    write_joint_trajectory(message, folder / DOWNLOAD_NAMES[key])
        for key, name in DOWNLOAD_NAMES.items():
            f = folder / name
            if f.exists():
                out[key] = f.read_bytes()
    return out


# ---------------------------------------------------------------------------------------- the floor
def _floor_grid(spacing_m: float = GRID_SPACING_M) -> tuple[np.ndarray, np.ndarray]:
    (x0, x1), (y0, y1) = FLOOR_VIEW_M["x"], FLOOR_VIEW_M["y"]
    xx, yy = np.meshgrid(np.arange(x0, x1 + 1e-9, spacing_m), np.arange(y0, y1 + 1e-9, spacing_m), indexing="ij")
    x, y = xx.ravel(), yy.ravel()
    r = np.hypot(x, y)
    keep = (r >= GRID_RADII_M[0]) & (r <= GRID_RADII_M[1])
    return np.round(x[keep], 6), np.round(y[keep], 6)


def support_grid(model: LoadedModel, h_m: float | None = None, spacing_m: float = GRID_SPACING_M) -> SupportGrid:
    """The clickable floor grid and the targets ``model`` supports on it.

    Throw map: every grid target is planned at once (``Adapter.plan_many`` with
    ``on_refusal="flag"``, at the endpoint height ``h_m`` for a map that takes it), so the
    shading is exactly what a click would be refused or planned with. Library: a target is
    supported where some member's learned support (range and convex hull of its training
    targets) holds it and that member's plan (at the model's refine) lands within the task's
    outcome tolerance (:meth:`LibraryAdapter.supports
    <dmpmanifold.core.library.LibraryAdapter.supports>`, vectorised per member): what a click's
    :meth:`~dmpmanifold.core.library.LibraryAdapter.plan` accepts. A task model has no floor:
    every point unsupported.
    """
    x, y = _floor_grid(spacing_m)
    r, a_deg = np.hypot(x, y), np.rad2deg(np.arctan2(y, x))
    supported = np.zeros(len(x), dtype=bool)
    if model.kind == "throw":
        adapter: Adapter = model.adapter
        h = None
        if model.takes_height:
            h = np.full(len(x), float(model.default_target["h_m"] if h_m is None else h_m))
        # the support's columns are the map's inputs in the map's order (fit --inputs
        # alpha_deg,r_m,h_m is a map too): each column by its name, not by its place
        columns = {"r_m": r, "alpha_deg": a_deg, "h_m": h}
        X = np.column_stack([columns[n] for n in adapter.model.inputs])  # (n, k) table units
        # outside the range or hull a plan is refused whatever the map says: only the rest is
        # planned (most of the floor grid lies outside; plan_many would flag it all the same)
        inside = adapter.support.in_range(X) & adapter.support.in_hull(X)
        if inside.any():  # a refusal there, an impossible endpoint of the map included, is flagged
            with np.errstate(all="ignore"):
                batch = adapter.plan_many(r[inside], np.deg2rad(a_deg[inside]), None if h is None else h[inside],
                                          on_refusal="flag")
            supported[inside] = ~batch.refused
    elif model.kind == "library" and model.on_floor:
        X = np.column_stack([r, a_deg])  # (n, 2) table units
        # a member's support alone is not what a click gets: a plan missing the throw's outcome
        # tolerance is refused (and the next member tried), so the shading plans too
        supported = model.adapter.supports(X, model.refine)
    return SupportGrid(x, y, r, a_deg, supported)


def mat_marks(layout: MatLayout | None = None, n: int = 121) -> dict[str, Any]:
    """Polylines of the landing mat (the paper's Fig. 3 mat as :class:`MatLayout` prints it) [m].

    Returns
    -------
    dict
        ``outline`` (5, 2); ``arcs``: ``[(radius_m, (k, 2))]`` clipped to the mat; ``rays``:
        ``[(angle_deg, (2, 2))]`` from 0.4 m out to the mat's edge; ``fiducials`` (N, 2).
    """
    lay = layout or MatLayout()
    (x0, x1), (y0, y1) = lay.x_range_m, lay.y_range_m
    outline = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]])
    arcs = []
    for rad in lay.arc_radii_m:
        th = np.linspace(-np.pi / 2, np.pi / 2, n)
        pts = np.column_stack([rad * np.cos(th), rad * np.sin(th)])
        inside = (pts[:, 0] >= x0) & (pts[:, 0] <= x1) & (pts[:, 1] >= y0) & (pts[:, 1] <= y1)
        pts = np.where(inside[:, None], pts, np.nan)  # NaN breaks the line outside the mat
        if inside.any():
            arcs.append((float(rad), pts))
    rays = []
    for ang in lay.ray_angles_rad:
        c, s = np.cos(ang), np.sin(ang)
        # distance along the ray to the mat's edge (the nearest exit of the rectangle)
        ends = [d for d in ((x1 / c) if c > 0 else np.inf, (y1 / s) if s > 0 else np.inf,
                            (y0 / s) if s < 0 else np.inf) if d > 0]
        d = min(ends)
        start = max(0.4, x0 / c if c > 0 else 0.4)
        if d > start:
            rays.append((float(np.rad2deg(ang)), np.array([[start * c, start * s], [d * c, d * s]])))
    return {"outline": outline, "arcs": arcs, "rays": rays, "fiducials": lay.fiducial_array_m()}
