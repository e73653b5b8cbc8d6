"""The throw's library of typical throws (paper Section 3): members aimed at azimuths, near and far.

One typical throw cannot reach the paper's region: the similarity transform keeps its outward
swing pointing ahead, so over the meta box (beta +-45 deg) its balls land within +-26 deg, and
its speed profile spans r 0.62-1.60 m. The paper's robot reached r 0.5-1.8 m, alpha +-72 deg
(ballistic). A :class:`~dmpmanifold.core.library.TaskLibrary` of members covers it:

- **aims**: a member's typical throw and meta box are the local ones turned about the base
  (S) axis by its aim ``aim_deg``: the typical path ``Rz(aim) p(t)``, beta in
  ``[aim + lo, aim + hi]`` of the local box. The HP6 is symmetric about its S axis (the
  holder law faces along the point's azimuth; only joint S's own +-170 deg limit is not
  symmetric), the similarity transform commutes with the turn (``S' = Rz S Rz^T``) and so
  does ballistic or drag flight: a member's landings are the local ones with alpha
  ``+ aim``, r unchanged, and its joint speeds the local ones. The arm is checked anyway, on
  the member's own motions (:func:`member_arm_check`).
- **variants** (:data:`VARIANTS`): ``"mid"`` is the shipped typical throw
  (:class:`~dmpmanifold.tasks.throw.throw.ThrowConfig`); ``"near"`` and ``"far"`` are
  typical throws of their own (Bezier path and speed profile), found by the search of
  ``tools/design/search_typical_throw.py`` under other objectives (docs/throw_library.md):
  ``near`` lands as short as the arm allows (a lob), ``far`` as long (a flat, fast throw).

The members (:data:`MEMBERS`) are the variants at the aims of :data:`AIMS_DEG`. Each is a
:class:`ThrowMember` (a :class:`~dmpmanifold.tasks.throw.task.ThrowTask` in the turned
frame), registered as the task ``"throw_member"`` so a saved member rebuilds from its options
(``get_task("throw_member", member="far_l57")``) -- a ``ThrowTask`` with its own
configuration cannot be recorded, a member can. :func:`throw_library` simulates each member's
factorial data and fits its map.

Attenuated flight (Eq. 6) is not rotation-invariant: its speed factor falls with the
endpoint's azimuth ``beta``; a member applies it with the azimuth relative to its aim (the
local beta), i.e. the attenuation measured on the paper's robot is taken to belong to the
throw, not to the room. The library's coverage is measured for ballistic flight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache
from types import MappingProxyType
from typing import Any, Literal, Mapping

import numpy as np
import pandas as pd

from ..._validation import positive_float
from ...core.library import MEMBER_COLUMN, TaskLibrary
from ...core.spaces import ParameterSpace
from ...core.task import Landmarks, Task, Typical, meta_rows
from ...dmp.rollout import Rollout
from ...errors import ValidationError
from ...robots.hp6 import rot_z
from .columns import META_COLUMNS, TASK_COLUMNS
from .task import DEFAULT_FLIGHT, ThrowTask, _sensible_throw, throw_task_design
from .throw import ThrowConfig, check_meta, endpoint_position

__all__ = [
    "MemberSpec",
    "VARIANTS",
    "AIMS_DEG",
    "MEMBERS",
    "LIBRARY_REFINE",
    "ThrowMember",
    "throw_member",
    "member_design",
    "simulate_member_dataset",
    "member_arm_check",
    "throw_library",
    "PAPER_REGION",
    "member_names",
    "library_dataset",
    "library_coverage",
    "member_ranges",
]


VARIANTS: Mapping[str, ThrowConfig] = MappingProxyType({
    # the shipped typical throw (r 0.62-1.60 m, alpha +-26 deg over the box)
    "mid": ThrowConfig(),
    # a lob: starts close to its endpoint and rises almost straight up, released at 2.46 s;
    # the short start->goal vector turns far with beta, so it lands within +-80 deg at
    # r 0.40-1.02 m (0.40-0.83 m at every alpha within +-72 deg)
    "near": ThrowConfig(start_m=(0.471, 0.0, 0.239), control1_m=(1.065, 0.0, 0.609), control2_m=(0.452, 0.0, 1.168),
                        profile_a=24.725, profile_b=23.394),
    # a flat, early throw: the path dips low and out (control 1 at 0.03 m up) and the ball
    # leaves at 0.6 s moving outward; r 0.71-1.87 m, alpha +-26 deg over the box
    "far": ThrowConfig(start_m=(0.600, 0.0, 0.162), control1_m=(1.056, 0.0, 0.027), control2_m=(1.288, 0.0, 0.882),
                       profile_a=2.097, profile_b=15.686),
})
"""The local typical throws (in the x-z plane, aim 0) by variant name; each has the full
meta box (:data:`~dmpmanifold.tasks.throw.columns.META_BOX`), over which the HP6 follows it
(:func:`member_arm_check`). ``near`` and ``far`` come from the search of
``tools/design/search_typical_throw.py`` with other objectives (docs/throw_library.md)."""

NEAR_AIMS_DEG: tuple[float, ...] = (-72.0, -36.0, 36.0, 72.0)
"""Azimuths the lob is turned to [deg]: its short radii reach alpha ~+-40 deg about its aim
over the box, so +-36 cover alpha +-72 deg (and overlap about alpha 0); but its landing
region is not convex, so the paper's near corners (0.5 m, +-72 deg) lie in a gap of the
+-36 members' data (re-thrown 4.2-4.4 % off). The +-72 members hold them on their centre
line (docs/throw_library.md)."""

LIBRARY_REFINE: int = 1
"""Gauss-Newton steps the library's plans take in the study and the benchmark (``adapt`` and
the app take :attr:`LibraryAdapter.default_refine <dmpmanifold.core.library.LibraryAdapter.default_refine>`,
the same one step for members with a forward model): unrefined, the kernel maps land the
paper's corners 1.7-2.3 % off (the edge of each member's data); one step through the member's
forward model brings every required target within today's interior tolerance (1.13 % /
0.08 deg at worst, docs/throw_library.md)."""

AIMS_DEG: tuple[float, ...] = (-57.0, -28.5, 0.0, 28.5, 57.0)
"""Azimuths the far throw is turned to [deg]: it lands over its whole radial band within
~+-20 deg of its aim (the band narrows beyond), so aims 28.5 deg apart overlap by ~11 deg
and +-57 reaches +-77 deg."""


@dataclass(frozen=True)
class MemberSpec:
    """One member: a local typical throw (variant) turned by ``aim_deg`` about the base axis."""

    variant: str
    aim_deg: float


def _member_name(variant: str, aim_deg: float) -> str:
    side = "c" if aim_deg == 0 else ("l" if aim_deg > 0 else "r")
    return f"{variant}_{side}{abs(aim_deg):g}".replace(".", "p")


MEMBERS: Mapping[str, MemberSpec] = MappingProxyType({
    **{_member_name("near", a): MemberSpec("near", a) for a in NEAR_AIMS_DEG},
    **{_member_name("far", a): MemberSpec("far", a) for a in AIMS_DEG},
})
"""The library's members by name (``"far_l28p5"``: the far throw aimed 28.5 deg left, anticlockwise);
the lob turned +-36 and +-72 deg covers the short radii."""


class ThrowMember(ThrowTask):
    """A member of the throw's library: a local throw task turned about the base axis by its aim.

    Meta ``(R_m, beta_deg, h_m)`` and task ``(r_m, alpha_deg)`` parameters are in the world
    frame (beta, alpha from +x, anticlockwise seen from above), so every member answers the
    same targets. Internally ``beta_local = beta - aim`` and ``alpha = alpha_local + aim``.

    Parameters
    ----------
    member : str
        A name of :data:`MEMBERS`.
    flight : str
        Flight model (as :class:`ThrowTask`).
    max_speed_ratio : float
        As :class:`ThrowTask`.

    Attributes
    ----------
    member : str
    spec : MemberSpec
    aim_rad : float
    throwing : ThrowingTask
        The *local* throw (aim 0): its release and landings, turned by the aim, are the member's.
    """

    name = "throw_member"

    def __init__(self, member: str = "near_l36", flight: str = DEFAULT_FLIGHT, max_speed_ratio: float = 1.0) -> None:
        if not isinstance(member, str) or member not in MEMBERS:
            raise ValidationError(f"unknown throw member {member!r}; members: {', '.join(MEMBERS)}")
        spec = MEMBERS[member]
        super().__init__(flight=flight, config=VARIANTS[spec.variant], max_speed_ratio=max_speed_ratio)
        self.member, self.spec = member, spec
        self.aim_deg = float(spec.aim_deg)
        self.aim_rad = float(np.deg2rad(spec.aim_deg))
        self._Rz = rot_z(self.aim_rad)  # (3, 3)
        local_meta, local_task = self.meta_space, self.task_space
        # world boxes: the azimuths shifted by the aim (the other parameters are invariant)
        self.meta_space = ParameterSpace({n: self._shift(n, (local_meta[n].low, local_meta[n].high)) for n in META_COLUMNS})
        self.task_space = ParameterSpace({n: self._shift(n, (local_task[n].low, local_task[n].high)) for n in TASK_COLUMNS})
        self.local_typical = self.typical
        self.typical = Typical(self.typical.times, self.typical.positions @ self._Rz.T, self.typical.axes)

    @property
    def box_verified(self) -> bool:
        """True at full speed: each member's typical throw is followed by the HP6 over its whole
        box ahead of time (:func:`member_arm_check`, run for every member by
        ``tests/test_throw_library.py`` and ``benchmarks/check_throw_library.py``)."""
        return self.arm is None and self.max_speed_ratio == 1.0

    def _shift(self, name: str, bounds: tuple[float, float]) -> tuple[float, float]:
        lo, hi = bounds
        return (lo + self.aim_deg, hi + self.aim_deg) if name in ("beta_deg", "alpha_deg") else (lo, hi)

    @property
    def world_box(self) -> dict[str, tuple[float, float]]:
        """The member's meta box in the world frame ``{R_m, beta_deg, h_m: (lo, hi)}`` (table units)."""
        return {n: (float(self.meta_space[n].low), float(self.meta_space[n].high)) for n in META_COLUMNS}

    # ------------------------------------------------------------------ frames
    def to_local(self, meta_si: Any) -> np.ndarray:
        """World meta ``(R_m, beta_rad, h_m)`` (3,) or (n, 3) -> the local throw's, (n, 3)."""
        m = np.array(meta_rows(self, meta_si))  # a copy: the caller's array is not shifted
        m[:, 1] -= self.aim_rad
        return m

    def landmarks(self, meta_si: np.ndarray) -> Landmarks:
        """Start: the member's typical start; goal ``(R cos beta, R sin beta, h)`` (world beta)."""
        one = _sensible_throw(meta_si, self.aim_rad)  # the run-time case, on floats
        if one is not None:
            R, beta_local, h = one
            beta = beta_local + self.aim_rad
            return Landmarks(self.typical.start, np.array([R * math.cos(beta), R * math.sin(beta), h]))
        m = self.to_local(meta_si)
        R, _, h = self._check_meta(m)  # the local throw must make sense
        beta = m[0, 1] + self.aim_rad
        return Landmarks(self.typical.start, endpoint_position(R[0], beta, h[0]))

    def outcomes(self, meta_si: Any) -> np.ndarray:
        """``(r_m, alpha_rad)`` (n, 2) of world meta (n, 3): the local outcomes turned by the aim."""
        out = ThrowTask.outcomes(self, self.to_local(meta_si))  # (n, 2)
        out[:, 1] += self.aim_rad
        return out

    def forward(self, meta_si: Any) -> np.ndarray:
        """``(r_m, alpha_rad)`` of one world throw: the local throw's outcome turned by the aim,
        in scalar arithmetic as :meth:`ThrowTask.forward` (equal to :meth:`outcomes` to round-off)."""
        one = _sensible_throw(meta_si, self.aim_rad)
        if one is None:
            return self.outcomes(meta_si)[0]
        y = self._forward_one(*one)
        y[1] += self.aim_rad
        return y

    @cached_property
    def tdmp(self):
        """The TDMP of the member's (turned) typical throw, as the core adapter builds it."""
        from ...dmp.tdmp import TDMP

        return TDMP(self.typical.times, self.typical.positions, **dict(self.dmp_params))

    def rollout(self, meta_si: Any, dt: float | None = None) -> Rollout:
        """The DMP motion (world frame) of meta parameters ``(R_m, beta_rad, h_m)`` (SI)."""
        marks = self.landmarks(meta_si)
        period = self.config.dt_s if dt is None else positive_float(dt, "dt", maximum=1.0)
        return self.tdmp.rollout(marks.start, marks.goal, dt=period)

    def motion(self, R_m: Any, beta_rad: Any, h_m: Any, dt_s: float | None = None) -> Rollout:
        """Batched world motions to endpoints ``(R, beta, h)`` (n,) each (SI), inside the world box."""
        lo = {n: b for n, b in self.world_box.items()}
        R, beta_l, h = check_meta(R_m, np.asarray(beta_rad, float) - self.aim_rad, h_m,
                                  box={"R_m": lo["R_m"], "h_m": lo["h_m"],
                                       "beta_deg": tuple(b - self.aim_deg for b in lo["beta_deg"])})
        goal = endpoint_position(R, beta_l + self.aim_rad, h)  # (n, 3)
        return self.tdmp.rollout(np.broadcast_to(self.typical.start, goal.shape), goal, dt=dt_s or self.config.dt_s)

    def throw(self, meta_si: Any) -> dict[str, Any]:
        """One throw of world meta ``(R_m, beta_rad, h_m)`` (3,): its release and landing, world frame.

        The local throw's release (:meth:`ThrowTask.outcomes`' rule) and flight, turned by the
        aim: ``release`` (``time_s``, ``position_m`` (3,), ``velocity_mps`` (3,), ``speed_mps``)
        and ``landing`` (``r_m``, ``alpha_rad``, ``position_m`` (3,), ``flight_time_s``).

        Raises
        ------
        ValidationError
            The ball is released below the landing plane.
        """
        from .constants import LANDING_HEIGHT_M
        from .flight import land, release_velocity

        m = self.to_local(meta_si)  # (1, 3)
        R, beta, h = self._check_meta(m)
        tt = self.throwing
        rel = tt.release_from_transforms(tt.transforms_to(endpoint_position(R, beta, h)))
        v = release_velocity(self.flight, rel.velocity_mps, R, beta, tt.R_max_m)  # (1, 3) local
        if rel.position_m[0, 2] < LANDING_HEIGHT_M:
            raise ValidationError(f"member {self.member!r}: the ball is released below the landing plane")
        landing = land(self.flight, rel.position_m, v, checked=True)
        Rz = self._Rz
        q = Rz @ landing.position_m[0]  # (3,) world
        return {"release": {"time_s": float(rel.time_s[0]), "position_m": Rz @ rel.position_m[0],
                            "velocity_mps": Rz @ v[0], "speed_mps": float(np.linalg.norm(v[0]))},
                "landing": {"r_m": float(np.hypot(q[0], q[1])), "alpha_rad": float(np.arctan2(q[1], q[0])),
                            "position_m": q, "flight_time_s": float(landing.time_s[0])}}

    # ------------------------------------------------------------------ records
    def options(self) -> dict[str, Any]:
        """``{"member", "flight", "max_speed_ratio"}``: ``get_task("throw_member", **options)`` rebuilds it."""
        return {"member": self.member, **super().options()}

    def to_record(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """By registered name ``"throw_member"`` and options (the member's configuration is its name's)."""
        return Task.to_record(self)


def throw_member(member: str = "near_l36", flight: str = DEFAULT_FLIGHT, max_speed_ratio: float = 1.0) -> ThrowMember:
    """The factory registered as ``"throw_member"``: ``ThrowMember(member, flight, max_speed_ratio)``."""
    return ThrowMember(member, flight=flight, max_speed_ratio=max_speed_ratio)



# ------------------------------------------------------------------ data and checks
class _ArmView:
    """What :func:`~dmpmanifold.tasks.throw.ranges.arm_box_check` reads of a task: the box and the motions."""

    def __init__(self, task: ThrowMember) -> None:
        self.config = _BoxOnly(task.world_box, task.config.dt_s)
        self.motion = task.motion


@dataclass(frozen=True)
class _BoxOnly:
    box: Mapping[str, tuple[float, float]]
    dt_s: float


def member_arm_check(task: ThrowMember, q: int = 6) -> dict[str, Any]:
    """The single throw's HP6 check (:func:`~dmpmanifold.tasks.throw.ranges.arm_box_check`) over
    a ``q^3`` factorial of the member's world box, on the member's own (turned) TDMP motions."""
    from .ranges import arm_box_check

    if not isinstance(task, ThrowMember):
        raise ValidationError(f"task must be a ThrowMember, got {type(task).__name__}")
    return arm_box_check(q=q, task=_ArmView(task))


def member_design(task: ThrowMember, design: Literal["factorial", "uniform"] = "factorial", *,
                  q: int | tuple[int, int, int] = 5, n: int | None = None, seed: int = 0) -> np.ndarray:
    """World meta parameters (table units, (n, 3): R_m, beta_deg, h_m) of a design over a member's box.

    As :func:`~dmpmanifold.tasks.throw.task.throw_task_design` (whose uniform draws are taken
    in the local box and turned by the aim, so the same seed gives the same throws as the
    single throw's, turned).
    """
    if not isinstance(task, ThrowMember):
        raise ValidationError(f"task must be a ThrowMember, got {type(task).__name__}")
    if design == "uniform":
        meta = throw_task_design(task, "uniform", q=q, n=n, seed=seed)  # drawn in task.config.box (local)
        meta[:, 1] += task.aim_deg
        return meta
    return throw_task_design(task, design, q=q, n=n, seed=seed)  # the factorial reads the world meta_space


def simulate_member_dataset(task: ThrowMember, design: Literal["factorial", "uniform"] = "factorial", *,
                            q: int | tuple[int, int, int] = 5, n: int | None = None, seed: int = 0,
                            member_column: bool = False) -> pd.DataFrame:
    """Throws of a member over a design: ``R_m, beta_deg, h_m -> r_m, alpha_deg`` (world frame).

    Parameters
    ----------
    member_column : bool
        Add the column :data:`~dmpmanifold.core.library.MEMBER_COLUMN` naming the member (a
        library's single table).

    Raises
    ------
    ValidationError
        As :func:`~dmpmanifold.tasks.throw.task.simulate_throw_task_dataset`.
    """
    meta = member_design(task, design, q=q, n=n, seed=seed)  # (n, 3) table units
    out = task.outcomes(task.meta_space.to_si(meta))  # (n, 2) SI
    if not np.all(np.isfinite(out)):
        i = int(np.flatnonzero(~np.all(np.isfinite(out), axis=1))[0])
        raise ValidationError(f"member {task.member!r}: throw {i} (R_m={meta[i, 0]:g}, beta_deg={meta[i, 1]:g}, "
                              f"h_m={meta[i, 2]:g}) is released below the landing plane")
    landing = task.task_space.from_si(out)  # (n, 2)
    df = pd.DataFrame({"R_m": meta[:, 0], "beta_deg": meta[:, 1], "h_m": meta[:, 2],
                       "r_m": landing[:, 0], "alpha_deg": landing[:, 1]})
    if member_column:
        df.insert(0, MEMBER_COLUMN, task.member)
    return df


@lru_cache(maxsize=8)
def _member_task(member: str, flight: str) -> ThrowMember:
    return ThrowMember(member, flight=flight)


def throw_library(flight: str = DEFAULT_FLIGHT, q: int | tuple[int, int, int] = 7, *,
                  members: tuple[str, ...] | None = None, estimator: Any = "kernel",
                  random_state: int = 0) -> TaskLibrary:
    """The throw's library: each member's factorial data (``q`` per axis) simulated and its map fitted.

    Parameters
    ----------
    flight : str
        Flight model of the data and of the members' forward models.
    q : int or (int, int, int)
        Factorial levels per meta axis (``q^3`` throws per member).
    members : tuple of str, optional
        Names of :data:`MEMBERS` to include (default all, in :data:`MEMBERS`' order).
    estimator, random_state
        As :class:`~dmpmanifold.core.task_map.TaskMap`.

    Returns
    -------
    TaskLibrary
        Fitted.
    """
    names = tuple(MEMBERS) if members is None else tuple(members)
    unknown = [m for m in names if m not in MEMBERS]
    if unknown or not names:
        raise ValidationError(f"unknown throw member(s) {unknown or 'none given'}; members: {', '.join(MEMBERS)}")
    tasks = {m: _member_task(m, flight) for m in names}
    tables = {m: simulate_member_dataset(t, "factorial", q=q) for m, t in tasks.items()}
    return TaskLibrary(tasks, estimator=estimator, random_state=random_state).fit(
        tables, info={"flight": flight, "design": "factorial", "q": q if isinstance(q, int) else list(q)})


# ------------------------------------------------------------------ command-line helpers
PAPER_REGION: Mapping[str, tuple[float, float]] = MappingProxyType({"r_m": (0.5, 1.8), "alpha_deg": (-72.0, 72.0)})
"""The paper's ballistic landing region (Section 4.3): the region the library is to cover."""


def member_names(spec: str | None, *, also: tuple[str, ...] = ("all",), flag: str | None = None) -> tuple[str, ...]:
    """Members named by a ``--member`` value: ``"all"`` (every member, in order) or one name.

    Parameters
    ----------
    spec : str
        ``"all"`` or a name of :data:`MEMBERS`.
    also : tuple of str
        The other values the caller's ``--member`` takes, listed after the members in the
        error (``dataset`` takes ``all`` and ``single``, ``simulate`` only ``single``): the
        message must offer what the command accepts, not what this function does. ``"all"``
        is resolved here only when it is listed.
    flag : str, optional
        The command-line flag the value came from (``"--member"``), named first in the error.

    Raises
    ------
    ValidationError
        An unknown name: one line naming the members and ``also``.
    """
    if spec == "all" and "all" in also:
        return tuple(MEMBERS)
    if not isinstance(spec, str) or spec not in MEMBERS:
        others = f" (or {', '.join(also)})" if also else ""
        where = f"{flag}: " if flag else ""
        raise ValidationError(f"{where}unknown throw member {spec!r}; members: {', '.join(MEMBERS)}{others}")
    return (spec,)


def library_dataset(members: tuple[str, ...], flight: str = DEFAULT_FLIGHT,
                    design: Literal["factorial", "uniform"] = "factorial", *, q: int | tuple[int, int, int] = 7,
                    n: int | None = None, seed: int = 0) -> tuple[pd.DataFrame, dict[str, Any]]:
    """One table of the members' throws with a :data:`~dmpmanifold.core.library.MEMBER_COLUMN` column.

    Each member throws the same design over its own box (a uniform design: the same ``seed``
    for every member, i.e. the same local throws turned by each aim).

    Returns
    -------
    table : DataFrame
        ``member, R_m, beta_deg, h_m, r_m, alpha_deg``, the members one after the other.
    metadata : dict
        ``flight``, ``design``, ``q``/``n``/``seed``, ``task`` (``"throw_member"``), ``members``,
        ``n`` (rows).
    """
    from ... import __version__

    tables = [simulate_member_dataset(_member_task(m, flight), design, q=q, n=n, seed=seed, member_column=True)
              for m in members]
    df = pd.concat(tables, ignore_index=True)
    meta = {"flight": flight, "design": design, "q": q if design == "factorial" else None,
            "n": int(len(df)), "seed": seed if design == "uniform" else None, "package_version": __version__,
            "task": "throw_member", "members": list(members)}
    return df, meta


def library_coverage(library: TaskLibrary, n_r: int = 53, n_alpha: int = 97,
                     region: Mapping[str, tuple[float, float]] = PAPER_REGION) -> dict[str, Any]:
    """Fraction of an ``n_r x n_alpha`` grid over ``region`` (r_m, alpha_deg) that some member supports.

    A member supports a target when its learned support (range and convex hull of its
    training targets) holds it, as :class:`~dmpmanifold.core.library.LibraryAdapter` decides.

    Returns
    -------
    dict
        ``region``, ``grid`` [n_r, n_alpha], ``fraction`` (union), ``per_member``
        ``{name: fraction}``, ``n_missed`` and up to 10 ``missed`` targets ``[r_m, alpha_deg]``.
    """
    from ...core.support import TrainingSupport

    rr, aa = np.meshgrid(np.linspace(*region["r_m"], n_r), np.linspace(*region["alpha_deg"], n_alpha), indexing="ij")
    X = np.column_stack([rr.ravel(), aa.ravel()])  # (n_r n_alpha, 2) table units
    held = {}
    for name in library:
        m = library[name]
        sup = TrainingSupport(m.train_inputs_, tuple(m.task.task_space.names))
        held[name] = sup.in_range(X) & sup.in_hull(X)  # (n,)
    union = np.logical_or.reduce(list(held.values()))
    miss = X[~union]
    return {"region": {k: list(v) for k, v in region.items()}, "grid": [n_r, n_alpha], "fraction": float(union.mean()),
            "per_member": {k: float(v.mean()) for k, v in held.items()}, "n_missed": int(len(miss)),
            "missed": miss[:10].tolist()}


def member_ranges(member: str, flight: str = DEFAULT_FLIGHT, q: int = 11, arm_q: int = 3) -> dict[str, Any]:
    """A member's world box, its landing ranges over a ``q^3`` factorial and its HP6 check (``arm_q^3``)."""
    task = _member_task(member, flight)
    data = simulate_member_dataset(task, "factorial", q=q)
    arm = member_arm_check(task, q=arm_q)
    return {"variant": task.spec.variant, "aim_deg": task.aim_deg, "box": task.world_box,
            "r_m": [float(data.r_m.min()), float(data.r_m.max())],
            "alpha_deg": [float(data.alpha_deg.min()), float(data.alpha_deg.max())],
            "r_minus_R_min_m": float((data.r_m - data.R_m).min()),
            "arm": {"q": arm_q, "n_ok": int(arm["n_ok"]), "n": int(arm["n"]), "all_ok": bool(arm["all_ok"]),
                    "fastest": arm["fastest"], "min_limit_margin_deg": float(min(arm["min_limit_margin_deg"].values()))}}
