"""A library of typical trajectories for one task, and the run-time choice of a member.

The paper (Section 3): "the task requirement space can be divided into several instances of
such typical trajectories". A :class:`TaskLibrary` holds named *members*; each member is a
fitted :class:`~dmpmanifold.core.task_map.TaskMap` of its own :class:`~dmpmanifold.core.task.Task`
(its own typical motion, meta box and learned map). The members share the task parameters
(same names, same order, same units), so one target can be asked of any of them; together
they cover more of the task space than any one typical trajectory can.

:class:`LibraryAdapter` plans a target with the member whose learned support (range and
convex hull of its training targets, :class:`~dmpmanifold.core.support.TrainingSupport`, as
:class:`~dmpmanifold.core.adapter.TaskAdapter` refuses outside of) holds it, and reports
which member it used and why (:class:`LibraryPlan`). A target no member supports is refused
with :class:`~dmpmanifold.errors.OutOfManifoldError` naming the nearest supported target over
all members (and that member, ``.member``). A member that refuses the target all the same --
its motion infeasible, or (a task with an outcome tolerance, the throw) its plan's predicted
outcome missing the target -- hands it to the next candidate; when every candidate refuses, so
does the library.

Files (no pickle)::

    library/
      library.json        {"format": "dmpmanifold", "kind": "TaskLibrary", "format_version": 1,
                           "package_version": ..., "task_parameters": [...],
                           "members": [{"name", "folder", "model_sha256"}, ...], "sha256": ...}
      members/<name>/     each member's TaskMap bundle (model.json + arrays.npz)

``sha256`` covers the index itself (canonical JSON without the field), ``model_sha256`` each
member's ``model.json`` (whose own checksum covers its arrays), so an edited index, a member
folder swapped for another model, or a truncated member is a
:class:`~dmpmanifold.errors.ModelFileError`. The folder is written beside the target and
swapped in whole, so the path holds the old or the new library at every moment.

Nothing here knows a task: the throw's members live in ``dmpmanifold.tasks.throw.members``.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Literal, Mapping

import numpy as np
import pandas as pd
from scipy.spatial import Delaunay, QhullError

from ..errors import ModelFileError, OutOfManifoldError, RefusedTargetError, UnreachableError, ValidationError
from .._validation import check_bool
from ..persistence import (
    MAX_MODEL_JSON_BYTES,
    MODEL_JSON,
    _fsync_path,
    _replace,
    atomic_write_text,
    make_parents,
    make_temp_folder,
    remove_created,
)
from .adapter import TaskAdapter, TaskPlan, check_refine, suggested_values, target_values
from .support import TrainingSupport
from .task import Task
from .task_map import TaskMap

__all__ = ["TaskLibrary", "LibraryAdapter", "LibraryPlan", "KIND", "INDEX_JSON", "MEMBER_COLUMN", "RULES",
           "FORWARD_REFINE", "is_task_library"]

KIND = "TaskLibrary"
INDEX_JSON = "library.json"
MEMBERS_FOLDER = "members"
MEMBER_COLUMN = "member"
"""Column of a data table that names the member a row was simulated/measured with."""
RULES: tuple[str, ...] = ("margin", "error")
FORWARD_REFINE = 1
"""Gauss-Newton steps :meth:`LibraryAdapter.plan` takes by default when every member's task has
a forward model (:attr:`LibraryAdapter.default_refine`): a map is least accurate at the edge of
its data, and a plan whose outcome misses a task's tolerance is refused (the throw's library:
unrefined, ~30 % of its supported targets; with one step ~8 %, docs/throw_library.md)."""
_FORMAT_VERSION = 1
#: a member name is also a folder name: letters, digits, '_' and '-', at most 64 characters
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,63}")
#: margins closer than this count as equal (then the library's order decides)
_TIE = 1e-9
#: a target is *surrounded* by a member's data when the Delaunay cell of the training targets
#: holding it has no edge longer than this many times the 90th percentile of the cells'
#: longest edges (standardised coordinates): a cell bridging a gap of the data is not data
SURROUND_FACTOR = 2.0


def _check_name(name: Any) -> str:
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ValidationError(f"member name must be 1-64 letters, digits, '_' or '-' (starting with a letter or "
                              f"digit), got {name!r}")
    return name


def _check_tasks(tasks: Mapping[str, Task], what: str) -> dict[str, Task]:
    """``{name: task}`` in order, all sharing the first member's task parameters."""
    if not isinstance(tasks, Mapping) or not tasks:
        raise ValidationError(f"{what} must be a non-empty mapping member name -> {what.split()[0]}")
    out: dict[str, Task] = {}
    first: tuple[str, ...] | None = None
    for name, task in tasks.items():
        _check_name(name)
        if not isinstance(task, Task):
            raise ValidationError(f"member {name!r}: expected a Task, got {type(task).__name__}")
        names = task.task_space.names
        if first is None:
            first = names
        elif names != first:
            raise ValidationError(f"member {name!r}: task parameters {list(names)} differ from the first member's "
                                  f"{list(first)}; the members of a library share them (same names, same order)")
        out[name] = task
    return out


def is_task_library(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a folder holding a :class:`TaskLibrary` index.

    False for anything that is not a library: no such folder, a single model folder (one
    with ``model.json``), a folder with neither ``library.json`` nor ``members/``.

    Raises
    ------
    ModelFileError
        The folder looks like a library (``library.json`` is there, or ``members/`` without a
        ``model.json``) but its index is missing, empty, not JSON or not a library index: the
        message names that problem, not a missing ``model.json`` as a single model's loader
        would (:func:`_read_index`).
    """
    root = Path(path)
    try:
        if not root.is_dir():
            return False
        index = root / INDEX_JSON
        has_index = index.exists() or index.is_symlink()
        if (root / MODEL_JSON).exists() or (root / MODEL_JSON).is_symlink():
            # a single model's folder: a stray library.json does not make it a library
            try:
                _read_index(root)
            except (ModelFileError, OSError):
                return False
            return True
        if not has_index and not (root / MEMBERS_FOLDER).is_dir():
            return False
    except OSError:
        return False
    _read_index(root)  # a damaged index of what looks like a library: raise naming the problem
    return True


def _read_index(root: Path) -> dict[str, Any]:
    """The parsed ``library.json`` of ``root`` (a folder): a dmpmanifold TaskLibrary index, or a
    ModelFileError naming what is wrong with it (missing, a link, too large, empty, not JSON,
    another kind of file). The fields and the checksum are :meth:`TaskLibrary.load`'s."""
    index = root / INDEX_JSON
    if index.is_symlink():
        raise ModelFileError(f"{index} is a symbolic link; a library index must be a file in the folder")
    if not index.is_file():
        if (root / MEMBERS_FOLDER).is_dir():
            raise ModelFileError(f"{root} looks like a library ({MEMBERS_FOLDER}/ is there) but {INDEX_JSON} "
                                 "is missing")
        raise ModelFileError(f"{root}: not a task library (no {INDEX_JSON})")
    size = index.stat().st_size
    if size > MAX_MODEL_JSON_BYTES:
        raise ModelFileError(f"{index}: larger than a library index ({MAX_MODEL_JSON_BYTES} bytes)")
    if size == 0:
        raise ModelFileError(f"{index} is empty; the file is truncated or edited")
    try:
        record = json.loads(index.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError, RecursionError) as exc:
        raise ModelFileError(f"{index} is not valid JSON ({exc}); the file is truncated or edited") from None
    if not isinstance(record, dict) or record.get("format") != "dmpmanifold" or record.get("kind") != KIND:
        raise ModelFileError(f"{index}: not a dmpmanifold task library index")
    return record


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _canonical(record: Mapping[str, Any]) -> str:
    return json.dumps(record, sort_keys=True, separators=(",", ":"), allow_nan=False)


class TaskLibrary:
    """Named members, each a :class:`TaskMap` of its own task; the members share the task parameters.

    Parameters
    ----------
    tasks : mapping of str to Task
        ``{member name: task}``; the order is the library's order (it breaks ties at run time).
        Names are folder names (letters, digits, ``_``, ``-``; at most 64 characters).
    estimator : str, estimator or mapping of str to either, default="kernel"
        Each member's map estimator (:class:`TaskMap`'s ``estimator``), or one per member
        ``{member name: estimator}`` (every member named).
    random_state : int or mapping of str to int, default=0
        Each member map's seed, or one per member (as ``estimator``).

    Attributes
    ----------
    maps_ : dict of str to TaskMap
        The fitted member maps, in the library's order.

    Examples
    --------
    >>> lib = TaskLibrary({"left": left_task, "right": right_task}).fit({"left": t_l, "right": t_r})
    >>> LibraryAdapter(lib).plan(x_m=0.3).member
    'right'
    """

    def __init__(self, tasks: Mapping[str, Task], estimator: Any = "kernel", random_state: int = 0) -> None:
        self.tasks = _check_tasks(tasks, "tasks")
        self.estimator = estimator
        self.random_state = random_state

    # ------------------------------------------------------------------ building
    @classmethod
    def from_maps(cls, maps: Mapping[str, TaskMap]) -> "TaskLibrary":
        """A library of already fitted maps ``{member name: TaskMap}`` (kept as given, not copied)."""
        if not isinstance(maps, Mapping) or not maps:
            raise ValidationError("maps must be a non-empty mapping member name -> fitted TaskMap")
        for name, m in maps.items():
            if not isinstance(m, TaskMap) or not hasattr(m, "estimator_"):
                got = "an unfitted TaskMap" if isinstance(m, TaskMap) else type(m).__name__
                raise ValidationError(f"member {name!r}: expected a fitted TaskMap, got {got}")
        # each member's own settings: a library loaded from disk (or built from maps of several
        # estimators) refits every member as it was fitted, not with the default kernel map
        obj = cls({name: m.task for name, m in maps.items()}, estimator={name: m.estimator for name, m in maps.items()},
                  random_state={name: m.random_state for name, m in maps.items()})
        obj.maps_ = dict(maps)
        return obj

    def _member_setting(self, setting: str, name: str) -> Any:
        """``estimator`` or ``random_state`` of member ``name``: the one value, or its entry of a mapping."""
        value = getattr(self, setting)
        if not isinstance(value, Mapping):
            return value
        if set(value) != set(self.tasks):
            raise ValidationError(f"{setting} as a mapping must name exactly the members {list(self.tasks)}; "
                                  f"missing {[n for n in self.tasks if n not in value]}, "
                                  f"unknown {sorted(set(value) - set(self.tasks))}")
        return value[name]

    def fit(self, tables: "Mapping[str, pd.DataFrame] | pd.DataFrame",
            info: Mapping[str, Any] | None = None) -> "TaskLibrary":
        """Fit every member's map on its own table.

        Parameters
        ----------
        tables : mapping of str to DataFrame, or DataFrame
            ``{member name: table}`` (each as :meth:`TaskMap.fit` takes it), or one table with
            a :data:`MEMBER_COLUMN` column naming each row's member (the rows of each member
            are its table; the column itself is dropped).
        info : mapping, optional
            Recorded in every member map's ``info_`` (with ``member`` added).

        Raises
        ------
        ValidationError
            A member without a table, a table for an unknown member, or a member's table
            that :meth:`TaskMap.fit` refuses (the message names the member).
        """
        if isinstance(tables, pd.DataFrame):
            if MEMBER_COLUMN not in tables.columns:
                raise ValidationError(f"a single table needs a {MEMBER_COLUMN!r} column naming each row's member; "
                                      f"found {[str(c) for c in tables.columns]}")
            col = tables[MEMBER_COLUMN]
            unknown = sorted({str(v) for v in col.unique()} - set(self.tasks))
            if unknown:
                raise ValidationError(f"column {MEMBER_COLUMN!r} names unknown member(s) {unknown}; "
                                      f"members: {list(self.tasks)}")
            tables = {name: tables[col == name].drop(columns=[MEMBER_COLUMN]).reset_index(drop=True)
                      for name in self.tasks}
        if not isinstance(tables, Mapping):
            raise ValidationError(f"tables must be a mapping member name -> DataFrame or one DataFrame, "
                                  f"got {type(tables).__name__}")
        missing = [n for n in self.tasks if n not in tables]
        extra = sorted(set(tables) - set(self.tasks))
        if missing or extra:
            raise ValidationError(f"tables must hold exactly the members {list(self.tasks)}; "
                                  f"missing {missing}, unknown {extra}")
        maps: dict[str, TaskMap] = {}
        for name, task in self.tasks.items():
            table = tables[name]
            if not isinstance(table, pd.DataFrame):
                raise ValidationError(f"member {name!r}: table must be a DataFrame, got {type(table).__name__}")
            tm = TaskMap(task, self._member_setting("estimator", name), self._member_setting("random_state", name))
            tm.fit(table, info={**dict(info or {}), "member": name}, source=f"member {name!r}")
            maps[name] = tm
        self.maps_ = maps
        return self

    # ------------------------------------------------------------------ access
    def _check_fitted(self) -> None:
        if not hasattr(self, "maps_"):
            raise ValidationError("this TaskLibrary is not fitted; call fit first")

    @property
    def names(self) -> tuple[str, ...]:
        """Member names in the library's order."""
        return tuple(self.tasks)

    @property
    def task_names(self) -> tuple[str, ...]:
        """The task parameters the members share."""
        return next(iter(self.tasks.values())).task_space.names

    def __len__(self) -> int:
        return len(self.tasks)

    def __iter__(self) -> Iterator[str]:
        return iter(self.tasks)

    def __contains__(self, name: object) -> bool:
        return name in self.tasks

    def __getitem__(self, name: str) -> TaskMap:
        """The fitted map of member ``name``."""
        self._check_fitted()
        if name not in self.maps_:
            raise ValidationError(f"unknown member {name!r}; members: {list(self.tasks)}")
        return self.maps_[name]

    def support_box(self) -> dict[str, tuple[float, float]]:
        """``{task parameter: (low, high)}``: the range of all members' training targets together."""
        self._check_fitted()
        X = np.vstack([m.train_inputs_ for m in self.maps_.values()])  # (n_all, k)
        return {n: (float(lo), float(hi)) for n, lo, hi in zip(self.task_names, X.min(axis=0), X.max(axis=0))}

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike, *, force: bool = False) -> Path:
        """Write the library folder (module docstring): each member's bundle and the index.

        An existing library folder (:func:`is_task_library`) or an empty folder is replaced
        whole; anything else is refused unless ``force``.

        Raises
        ------
        ValidationError
            Not fitted; ``path`` holds something that is not a library; a member's task
            cannot be recorded (:meth:`Task.to_record`).
        """
        self._check_fitted()
        force = check_bool(force, "force")  # "no" would be truthy and replace a folder
        target = Path(path)
        if str(path) in ("", ".", ".."):
            raise ValidationError(f"library path {str(path)!r} is the working folder; give a new folder name")
        if (target.exists() or target.is_symlink()) and not force:
            empty = target.is_dir() and not target.is_symlink() and not os.listdir(target)
            if not (empty or (target.is_dir() and not target.is_symlink() and is_task_library(target))):
                raise ValidationError(f"{target} exists and is not a dmpmanifold task library; refusing to replace "
                                      "it: choose another path or remove it yourself")
        # a member whose task cannot be recorded fails here, before anything is written
        for name, m in self.maps_.items():
            try:
                m.task.to_record()
            except ValidationError as exc:
                raise ValidationError(f"member {name!r}: {exc}") from None
        made = make_parents(target.parent)
        tmp = None
        try:
            tmp = make_temp_folder(target)
            members = []
            for name, m in self.maps_.items():
                folder = f"{MEMBERS_FOLDER}/{name}"
                m.save(tmp / MEMBERS_FOLDER / name)
                digest = _sha256((tmp / folder / MODEL_JSON).read_bytes())
                members.append({"name": name, "folder": folder, "model_sha256": digest})
            body = {"format": "dmpmanifold", "kind": KIND, "format_version": _FORMAT_VERSION,
                    "package_version": _package_version(), "task_parameters": list(self.task_names),
                    "members": members}
            record = {**body, "sha256": _sha256(_canonical(body).encode("utf-8"))}
            atomic_write_text(tmp / INDEX_JSON, json.dumps(record, indent=2, allow_nan=False) + "\n")
            _fsync_path(tmp, directory=True)
            _replace(tmp, target)
        except BaseException:
            if tmp is not None:
                shutil.rmtree(tmp, ignore_errors=True)
            remove_created(made)
            raise
        return target

    @classmethod
    def load(cls, path: str | os.PathLike) -> "TaskLibrary":
        """Load a folder written by :meth:`save`; anything else is a ModelFileError naming the problem."""
        root = Path(path)
        index = root / INDEX_JSON
        if not root.is_dir():
            raise ModelFileError(f"{root}: not a task library folder (no such folder)")
        record = _read_index(root)
        if record.get("format_version") != _FORMAT_VERSION:
            raise ModelFileError(f"{index}: format_version {record.get('format_version')!r} is not {_FORMAT_VERSION}")
        body = {k: v for k, v in record.items() if k != "sha256"}
        try:
            digest = _sha256(_canonical(body).encode("utf-8"))
        except ValueError as exc:  # NaN written into the index
            raise ModelFileError(f"{index}: malformed ({exc})") from None
        if record.get("sha256") != digest:
            raise ModelFileError(f"{index}: checksum mismatch (the index was edited or damaged)")
        members = record.get("members")
        names = record.get("task_parameters")
        if not isinstance(members, list) or not members or not isinstance(names, list):
            raise ModelFileError(f"{index}: fields 'members' and 'task_parameters' must be non-empty lists")
        maps: dict[str, TaskMap] = {}
        for entry in members:
            if not isinstance(entry, dict) or set(entry) != {"name", "folder", "model_sha256"}:
                raise ModelFileError(f"{index}: a member entry must hold name, folder, model_sha256; got {entry!r}")
            name = entry["name"]
            if not isinstance(name, str) or not _NAME.fullmatch(name) or name in maps:
                raise ModelFileError(f"{index}: bad or repeated member name {name!r}")
            # the folder is fixed by the name: an index cannot point outside the library
            if entry["folder"] != f"{MEMBERS_FOLDER}/{name}":
                raise ModelFileError(f"{index}: member {name!r} must live in {MEMBERS_FOLDER}/{name}, "
                                     f"not {entry['folder']!r}")
            folder = root / MEMBERS_FOLDER / name
            mj = folder / MODEL_JSON
            if folder.is_symlink() or mj.is_symlink() or not mj.is_file():
                raise ModelFileError(f"{root}: member {name!r} has no model in {MEMBERS_FOLDER}/{name}")
            if mj.stat().st_size > MAX_MODEL_JSON_BYTES or _sha256(mj.read_bytes()) != entry["model_sha256"]:
                raise ModelFileError(f"{root}: member {name!r}'s model is not the one the index records "
                                     "(replaced, edited or damaged)")
            try:
                tm = TaskMap.load(folder)
            except ValidationError as exc:
                raise ModelFileError(f"{root}: member {name!r}: {exc}") from None
            if list(tm.task.task_space.names) != names:
                raise ModelFileError(f"{root}: member {name!r} has task parameters {list(tm.task.task_space.names)}, "
                                     f"the index {names}")
            maps[name] = tm
        return cls.from_maps(maps)


def _package_version() -> str:
    from .. import __version__

    return __version__


# ---------------------------------------------------------------------------------------------
# run time
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class LibraryPlan:
    """A plan of a library: the member used, why, and that member's :class:`TaskPlan`.

    Attributes
    ----------
    member : str
        The member that planned the motion.
    why : dict
        The choice, with the rule's numbers: ``rule`` (``"margin"`` or ``"error"``),
        ``candidates`` (``{member: {"margin": m, "error": e or None, "surrounded": bool}}`` of every member whose
        support holds the target, in the order tried), ``score`` (the chosen member's number
        under the rule), ``skipped`` (``{member: reason}`` of candidates tried first that
        refused the target: the task's feasibility check refused the motion, or the plan's
        predicted outcome missed the task's outcome tolerance).
    plan : TaskPlan
    """

    member: str
    why: dict[str, Any]
    plan: TaskPlan = field(repr=False)

    # the member's plan, read through
    @property
    def target(self) -> dict[str, float]:
        return self.plan.target

    @property
    def meta(self) -> dict[str, float]:
        return self.plan.meta

    @property
    def motion(self):
        return self.plan.motion

    @property
    def predicted(self) -> dict[str, float] | None:
        return self.plan.predicted

    def to_dict(self) -> dict[str, Any]:
        """The member's :meth:`TaskPlan.to_dict` with ``member`` and ``why`` beside ``meta``."""
        d = self.plan.to_dict()
        return {"member": self.member, "why": json.loads(json.dumps(self.why)), **d}


class _MemberSupport:
    """A member's support and the cells of its training targets (standardised coordinates)."""

    def __init__(self, adapter: TaskAdapter) -> None:
        self.support = s = adapter.support
        z = (s.inputs - s.low) / s.scale  # (n_train, k) in [0, 1]

        # the data's own cells: the hull also holds targets in concave gaps of a non-convex
        # landing region, where the member's map extrapolates (the lob's short radii at wide
        # azimuths); a cell whose longest edge is far above the typical one spans such a gap
        self.cells, self.cell_ok = None, None
        if z.shape[1] >= 2 and len(z) > z.shape[1]:
            try:
                tri = Delaunay(z)
            except QhullError:
                tri = None
            if tri is not None and len(tri.simplices):
                pts = z[tri.simplices]  # (n_cells, k + 1, k)
                edges = np.linalg.norm(pts[:, :, None, :] - pts[:, None, :, :], axis=-1)  # (n_cells, k+1, k+1)
                longest = edges.reshape(len(pts), -1).max(axis=1)  # (n_cells,)
                self.cells = tri
                self.cell_ok = longest <= SURROUND_FACTOR * float(np.percentile(longest, 90))

    def surrounded(self, x: np.ndarray) -> bool:
        """Whether the member's training targets surround ``x`` ((k,), table units) closely.

        True when the Delaunay cell of the training targets holding ``x`` is no longer than
        :data:`SURROUND_FACTOR` times the typical cell (90th percentile of the cells' longest
        edges); True as well for one task parameter or a degenerate triangulation (then the
        range and hull are the whole test).
        """
        if self.cells is None:
            return True
        z = (x - self.support.low) / self.support.scale  # (k,)
        cell = int(self.cells.find_simplex(z[None, :])[0])
        return bool(cell >= 0 and self.cell_ok[cell])


class _SupportStack:
    """Every member's support test and margin at once: one pass over the stacked ranges and facets.

    In each member's standardised coordinates ``z = (x - low) / span`` (its training targets
    span ``[0, 1]`` per task parameter), the member holds ``x`` when ``z`` is in its range
    (with the support's slack) and in its hull (every half-space ``a . z + b <= 1e-9 + slack``,
    as :meth:`TrainingSupport.in_hull`; the range alone when the hull is degenerate). Its
    *margin* is the distance to the support's edge in those units,

        margin = max(0, min(min_i min(z_i, 1 - z_i), -max_f (a_f . z + b_f))),

    the nearest face of the range box or facet of the hull (Qhull's facet normals are unit
    vectors, so ``-(a . z + b)`` is the distance to the facet): 0 on the edge, 0.5 at most.
    All members are evaluated in a few array operations, not a Python loop per member.
    """

    def __init__(self, supports: list[TrainingSupport]) -> None:
        self.low = np.array([s.low for s in supports])  # (n_members, k)
        self.scale = np.array([s.scale for s in supports])  # (n_members, k)
        self.slack = np.array([s.slack for s in supports])  # (n_members,)
        facets = [s.facets for s in supports]
        self.has_hull = np.array([f is not None for f in facets])  # (n_members,)
        hulls = [f for f in facets if f is not None]
        if hulls:
            self.normals = np.concatenate([f[:, :-1] for f in hulls])  # (n_facets, k)
            self.offsets = np.concatenate([f[:, -1] for f in hulls])  # (n_facets,)
            owners = np.flatnonzero(self.has_hull)
            self.owner = np.concatenate([np.full(len(f), i) for i, f in zip(owners, hulls)])  # (n_facets,)
            self.starts = np.cumsum([0] + [len(f) for f in hulls[:-1]])  # first facet of each hull

    def holds_and_margins(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Whether each member's support holds ``x`` ((k,), table units), and its margin (>= 0)."""
        z = (x - self.low) / self.scale  # (n_members, k)
        holds = np.all((z >= -self.slack[:, None]) & (z <= 1 + self.slack[:, None]), axis=1)
        margin = np.min(np.minimum(z, 1.0 - z), axis=1)  # (n_members,)
        if self.has_hull.any():
            values = np.einsum("fk,fk->f", z[self.owner], self.normals) + self.offsets  # (n_facets,)
            worst = np.maximum.reduceat(values, self.starts)  # (n_members with a hull,)
            hull = self.has_hull
            holds[hull] &= worst <= 1e-9 + self.slack[hull]
            margin[hull] = np.minimum(margin[hull], -worst)
        return holds, np.maximum(margin, 0.0)


class LibraryAdapter:
    """Plans targets with the member of a :class:`TaskLibrary` whose support holds them.

    The choice rule
    ---------------
    ``rule="margin"`` (default): among the members whose support (range and convex hull of
    the training targets) holds the target, the one with the largest *normalised margin*:
    the distance from the target to the edge of the member's support measured in units of
    that member's training span per task parameter (:class:`_SupportStack`). Why:

    - it needs nothing but the support, so it works for every task, with or without a
      forward model, and costs one small matrix product per member;
    - a learned map is least accurate at the edge of its data (a kernel map's boundary bias,
      a network's extrapolation): the member that holds the target deepest interpolates it
      best, in the member's own coordinates, which are the coordinates its map was fitted in;
    - it is far from the edge where the member's typical motion is least deformed, so the
      task's feasibility (joint-speed reserve at the box corners) is also best there.

    ``rule="error"`` (tasks with a forward model): the member whose predicted outcome
    ``forward(map(target))`` is closest to the target, the distance scaled per task
    parameter by the span of all members' training targets together (the same scale for
    every member, so the errors compare). It costs one forward-model call per candidate and
    ranks by the map's error where the margin only guesses it; the benchmark
    (``benchmarks/check_throw_library.py``) measures both.

    Either way, members whose training targets *surround* the target
    (:meth:`_MemberSupport.surrounded`: the Delaunay cell of the data holding it is no longer
    than :data:`SURROUND_FACTOR` times a typical cell) come before members whose hull holds it
    only across a gap of the data (a non-convex landing region), whatever their number.

    Either way the rule is deterministic: candidates are ranked by the rule's number, numbers
    within ``1e-9`` count as equal and then the library's order decides. If the first
    candidate refuses the target -- the task's feasibility check refuses its motion
    (:class:`~dmpmanifold.errors.UnreachableError`), or its plan's predicted outcome misses
    the target beyond the task's :attr:`~dmpmanifold.core.task.Task.outcome_tolerance`
    (:class:`~dmpmanifold.errors.OutOfManifoldError`; the throw's members: 2 % in r, 1 deg in
    alpha, the single throw's tolerance) -- the next is tried (the refusals are reported in
    ``why["skipped"]``). If all refuse, the library refuses, naming every member's reason: an
    :class:`~dmpmanifold.errors.OutOfManifoldError` when a member missed the outcome (with the
    nearest target such a member plans, ``.nearest``, and that member, ``.member``), else the
    :class:`~dmpmanifold.errors.UnreachableError` of the first.

    Parameters
    ----------
    library : TaskLibrary
        Fitted.
    dt : float, optional
        Sample period of the motions [s]; default each member's typical mean period.
    rule : {"margin", "error"}

    Attributes
    ----------
    adapters : dict of str to TaskAdapter
        One per member.
    default_refine : int
        The Gauss-Newton steps of ``refine=None`` (the default of :meth:`plan`,
        :meth:`supports` and :meth:`nearest`): :data:`FORWARD_REFINE` when every member's
        task has a forward model (which the steps and the outcome tolerance's check need), else 0.
    """

    def __init__(self, library: TaskLibrary, dt: float | None = None,
                 rule: Literal["margin", "error"] = "margin") -> None:
        if not isinstance(library, TaskLibrary) or not hasattr(library, "maps_"):
            raise ValidationError("LibraryAdapter needs a fitted TaskLibrary")
        if rule not in RULES:
            raise ValidationError(f"rule must be one of {', '.join(RULES)}, got {rule!r}")
        if rule == "error":
            lacking = [n for n, m in library.maps_.items() if not m.task.has_forward]
            if lacking:
                raise ValidationError(f"rule='error' needs a forward model, which member(s) {lacking} lack")
        self.library = library
        self.rule = rule
        self.adapters = {name: TaskAdapter(m, dt=dt) for name, m in library.maps_.items()}
        self.default_refine = FORWARD_REFINE if all(a.task.has_forward for a in self.adapters.values()) else 0
        self._supports = {name: _MemberSupport(a) for name, a in self.adapters.items()}
        self._names = tuple(self._supports)
        self._stack = _SupportStack([s.support for s in self._supports.values()])
        self.space = next(iter(library.maps_.values())).task.task_space  # names shared by every member
        box = library.support_box()
        # one scale for every member: the span of all training targets per task parameter
        span = np.array([hi - lo for lo, hi in box.values()])
        self._common_scale = np.where(span > 0, span, 1.0)  # (k,) table units
        # a query is compared with the members' proposals no farther out than one span beyond
        # all their targets: (1e308 - p)**2 overflows, and every distance would tie at inf
        self._near_low = np.array([lo for lo, _ in box.values()]) - self._common_scale  # (k,)
        self._near_high = np.array([hi for _, hi in box.values()]) + self._common_scale  # (k,)

    # ------------------------------------------------------------------ checks
    def _target(self, target: Mapping[str, Any] | None, named: Mapping[str, Any]) -> np.ndarray:
        return target_values(self.space, target, named)

    def _predicted_error(self, name: str, x: np.ndarray) -> float:
        """``|forward(map(x)) - x|`` scaled by the library's span per task parameter (table units)."""
        a = self.adapters[name]
        ms, ts = a.task.meta_space, a.task.task_space
        meta_si = ms.to_si(a.task_map.predict_row(x)[None, :])[0]
        y = ts.from_si(a._forward_si(meta_si)[None, :])[0]
        return float(np.linalg.norm((y - x) / self._common_scale))

    def candidates(self, target: Mapping[str, Any] | None = None, /, **named: Any) -> dict[str, dict[str, Any]]:
        """``{member: {"margin", "error"}}`` of the members whose support holds the target, best first.

        ``error`` is None under ``rule="margin"`` (it is not computed: it costs a forward call).
        """
        return self._ranked(self._target(target, named))

    def _ranked(self, x: np.ndarray) -> dict[str, dict[str, Any]]:
        holds, margins = self._stack.holds_and_margins(x)  # (n_members,) each
        found = []
        for i in np.flatnonzero(holds):
            name = self._names[i]
            err = self._predicted_error(name, x) if self.rule == "error" else None
            found.append((name, int(i), float(margins[i]), err, self._supports[name].surrounded(x)))
        # members whose data surround the target first (a hull bridging a gap of the data
        # holds targets the member barely reaches), then by the rule's number
        if self.rule == "error":
            found.sort(key=lambda c: (not c[4], round(c[3] / _TIE), c[1]))
        else:
            found.sort(key=lambda c: (not c[4], -round(c[2] / _TIE), c[1]))
        return {name: {"margin": m, "error": e, "surrounded": s} for name, _, m, e, s in found}

    def _refine_steps(self, refine: int | None) -> int:
        """``refine`` checked (:func:`~dmpmanifold.core.adapter.check_refine`); None is
        :attr:`default_refine`."""
        return self.default_refine if refine is None else check_refine(refine)

    def nearest(self, x: np.ndarray, refine: int | None = None) -> tuple[str, dict[str, float]]:
        """The member and its training target nearest to ``x`` ((k,), table units) over all members.

        Each member proposes its nearest training target (as its own adapter would: for a task
        with an outcome tolerance, the nearest whose plan with ``refine`` steps meets it;
        None: :attr:`default_refine`, as :meth:`plan`); the proposals are compared in the
        library's common scale, ties going to the library's order, and one that plans beats
        any that does not. The winner is returned in the fewest digits that still plan it
        (:meth:`TaskAdapter._suggestion <dmpmanifold.core.adapter.TaskAdapter._suggestion>`),
        as a refusal prints it.

        Raises
        ------
        ValidationError
            ``x`` not one target of real, finite numbers, one per task parameter
            (:meth:`ParameterSpace.rows`); a bad ``refine``.
        """
        # checked as supports() checks its rows: a bare array here took True as 1.0 and gave
        # NumPy's broadcasting error for a wrong length
        X = self.space.rows(x, "x")  # (1, k)
        if X.shape[0] != 1:
            raise ValidationError(f"x must be one target ({', '.join(self.space.names)}), got shape {np.shape(x)}")
        x = X[0]
        refine = self._refine_steps(refine)
        best, best_key, best_name = None, (True, np.inf), ""
        xc = np.clip(x, self._near_low, self._near_high)  # (k,): finite distances for any finite x
        for name in self._supports:
            p, meets = self.adapters[name]._nearest_candidate(x, refine)  # (k,), bool
            d = float(np.sum(((p - xc) / self._common_scale) ** 2))
            key = (not meets, d)
            if key[0] < best_key[0] or (key[0] == best_key[0] and d < best_key[1] - _TIE):
                best, best_key, best_name = p, key, name
        # in the digits the refusal prints, that plan when typed back (TaskAdapter._suggestion)
        return best_name, self.adapters[best_name]._suggestion(best, refine, not best_key[0])

    def supports(self, X: np.ndarray, refine: int | None = None) -> np.ndarray:
        """(n,) bool: whether some member both holds each target ((n, k), table units) in its
        support and plans it with ``refine`` steps within its task's outcome tolerance (None:
        :attr:`default_refine`, as :meth:`plan`).

        What :meth:`plan` accepts, short of the feasibility check (which a task whose box was
        verified ahead of time skips inside it, :attr:`Task.box_verified`): vectorised per
        member (:meth:`TaskAdapter.outcomes_within_tolerance`, equal to the plans to round-off),
        for maps of many targets such as the app's floor shading.

        Raises
        ------
        ValidationError
            A bad ``refine``; ``X`` not real, finite numbers with one column per task
            parameter (:meth:`ParameterSpace.rows`: booleans and strings are
            refused, not cast).
        """
        refine = self._refine_steps(refine)
        # checked as plan() checks one target: np.asarray(X, float) cast True to 1.0
        X = self.space.rows(X)  # (n, k)
        out = np.zeros(len(X), dtype=bool)
        for name, sup in self._supports.items():
            held = sup.support.in_range(X) & sup.support.in_hull(X) & ~out  # (n,): not yet supported
            if held.any():
                out[held] = self.adapters[name].outcomes_within_tolerance(X[held], refine)
        return out

    # ------------------------------------------------------------------ planning
    def plan(self, target: Mapping[str, Any] | None = None, /, *, refine: int | None = None,
             allow_miss: bool = False, **named: Any) -> LibraryPlan:
        """Plan a target with the member chosen by the rule (class docstring).

        Parameters
        ----------
        target : mapping, optional
            ``{task parameter: value}`` in table units.
        refine : int or None, default=None
            Gauss-Newton steps through the member's forward model (:meth:`TaskAdapter.plan`),
            0 .. 50. None: :attr:`default_refine`, one step when every member's task has a
            forward model (a plan that misses the task's outcome tolerance is refused, and the
            step closes most of a map's misses at the edge of its data), else 0 -- what
            ``dmpmanifold adapt`` and the app plan a library with.
        allow_miss : bool, default=False
            Passed to each member's :meth:`TaskAdapter.plan`: the first candidate's plan is
            returned flagged (``plan.flags``) even if its predicted outcome misses the task's
            tolerance -- the choice as it was before the check, for evaluations of the maps.
        **named
            Task parameters by keyword (merged with ``target``).

        Returns
        -------
        LibraryPlan
            ``.member``, ``.why`` and the member's ``.plan``.

        Raises
        ------
        ValidationError
            Unknown, missing or non-finite target parameters; a bad ``refine``.
        OutOfManifoldError
            No member's support holds the target: ``.nearest`` is the nearest supported target
            over all members, ``.member`` the member it belongs to. Or every candidate refuses
            it and one of them because its plan's predicted outcome misses the target beyond
            the task's tolerance: ``.nearest`` is the nearest target such a member plans.
        UnreachableError
            Every candidate's motion is refused by the task's feasibility check.
        """
        x = self._target(target, named)
        refine = self._refine_steps(refine)  # before any member plans, or a refusal names a nearest with it
        ranked = self._ranked(x)
        if not ranked:
            member, nearest = self.nearest(x, refine)
            near = suggested_values(nearest)
            reason = "no member's learned support (range and convex hull of its training targets) holds the target"
            exc = OutOfManifoldError(f"target outside the library's support: {reason}; nearest supported target: "
                                     f"{near} (member {member!r})", target=self.space.as_dict(x), nearest=nearest,
                                     reason=reason)
            exc.member = member  # type: ignore[attr-defined]
            raise exc
        skipped: dict[str, str] = {}
        refusals: list[tuple[str, RefusedTargetError]] = []
        for name, score in ranked.items():
            try:
                plan = self.adapters[name].plan(self.space.as_dict(x), refine=refine, allow_miss=allow_miss)
            except (UnreachableError, OutOfManifoldError) as exc:
                # the member refuses what its support holds (an infeasible motion, a predicted
                # outcome off the target): the next candidate may plan it
                refusals.append((name, exc))
                skipped[name] = exc.reason or str(exc)
                continue
            why = {"rule": self.rule, "score": score["error" if self.rule == "error" else "margin"],
                   "candidates": ranked, "skipped": skipped}
            return LibraryPlan(name, why, plan)
        raise self._every_member_refuses(x, refusals)

    def _every_member_refuses(self, x: np.ndarray, refusals: list[tuple[str, RefusedTargetError]]
                              ) -> RefusedTargetError:
        """The library's refusal when every candidate refused ``x``, naming each member's reason.

        Only infeasible motions: the first :class:`UnreachableError`, as before. A member that
        missed the outcome makes it an :class:`OutOfManifoldError` (the maps do not support the
        target) whose ``.nearest`` is the nearest, in the library's common scale, of those
        members' suggestions (each a training target the member plans within the tolerance;
        a member that found none only if no member did), ``.member`` its member.
        """
        first = refusals[0][1]
        words = "; ".join(f"{n}: {e.reason or e}" for n, e in refusals)
        missed = [(n, e) for n, e in refusals if isinstance(e, OutOfManifoldError)]
        # a suggestion that plans beats a nearer one that does not
        planned = [(n, e) for n, e in missed if getattr(e, "nearest_meets", True)]
        missed = planned or missed
        if not missed:
            return UnreachableError(f"every member whose support holds the target refuses its motion: {words}",
                                    target=first.target, nearest={}, reason=first.reason)
        xc = np.clip(x, self._near_low, self._near_high)
        dist = [float(np.sum(((self.space.values_from_mapping(e.nearest) - xc) / self._common_scale) ** 2))
                for _, e in missed]
        member, best = missed[int(np.argmin(dist))]
        near = suggested_values(best.nearest)  # a member's suggestion, exactly as it plans
        if len(refusals) == 1:
            reason = f"the only member whose support holds the target, {member!r}, refuses it: {best.reason}"
        else:
            reason = f"every member whose support holds the target refuses it: {words}"
        exc = OutOfManifoldError(f"target not supported: {reason}; nearest supported target: {near} "
                                 f"(member {member!r})", target=first.target, nearest=dict(best.nearest), reason=reason)
        exc.member = member  # type: ignore[attr-defined]
        return exc
