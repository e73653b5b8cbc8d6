"""The paper's throw as a plug-in of the generic core: the HP6 throws a ball to a landing point.

Meta parameters (what the DMP is adapted by), task parameters (the requirement)::

    meta  R_m       [0.5, 0.7] m      the throw's endpoint: radius from the base axis,
          beta_deg  [-45, 45] deg     its azimuth (from +x, anticlockwise seen from above),
          h_m       [0.4, 1.4] m      its height (the box of ``columns.META_BOX``)
    task  r_m       where the ball lands: radius from the base axis,
          alpha_deg its azimuth

The task box is measured, not written down: the throw's reachable ranges over a factorial of
the meta box under the task's flight model (:func:`~dmpmanifold.tasks.throw.ranges.task_ranges`,
``q = 11``), each widened by 0.5 % of its span on both sides (:func:`task_box`), as the strike
does with its own.

Typical trajectory
------------------
The throw's typical throw (:func:`~dmpmanifold.tasks.throw.throw.typical_throw`) sampled as
the throw's own TDMP holds it: ``t = 0, dt, ..., tau`` (``dt = 1`` ms, ``tau = 5`` s), with the
same DMP settings (``n_basis = 30``, ``K = 150``, ``D = 24.9``, ``tau = 5`` s; similarity
transform), so the core adapter's TDMP is the throw's.

Landmarks (:meth:`ThrowTask.landmarks`)
---------------------------------------
The core's cylindrical rule (:class:`~dmpmanifold.core.landmarks.CylindricalRule`, the start
fixed): ``start = x0`` (the typical start), ``goal = (R cos beta, R sin beta, h)`` -- the
throw's :func:`~dmpmanifold.tasks.throw.throw.endpoint_position`. The motion keeps the typical
duration (no tau among the meta parameters).

Forward model (:meth:`ThrowTask.forward`)
-----------------------------------------
The throw's fast model, the path of :func:`~dmpmanifold.tasks.throw.simulate.simulate_throws`
for the flight models of :mod:`~dmpmanifold.tasks.throw.flight`: the similarity transform
``S`` of the endpoint, the release at the typical peak-speed instant
(``p = x0 + S (p_typ - x0)``, ``v = S v_typ``), the flight model's velocity profile (Eq. 6 for
the attenuated models), the flight (Eq. 5 in closed form, or RK4 with air drag) to the landing
plane, then ``r = |q_xy|``, ``alpha = atan2(q_y, q_x)`` of the landing point ``q``. The
physics-engine robot (``"mujoco"``) is not a forward model here: it takes ~0.2 s a throw.

Outcome tolerance (:attr:`ThrowTask.outcome_tolerance`)
-------------------------------------------------------
A plan whose predicted landing misses the target by more than 2 % of r or 1 deg of alpha is
refused by the generic adapter (and a library then tries its next member): the single
throw's :class:`~dmpmanifold.tasks.throw.adaptation.adapter.Adapter` tolerance, the same
constant (:data:`~dmpmanifold.tasks.throw.constants.DEFAULT_LANDING_TOL`).

Feasibility (:meth:`ThrowTask.feasible`)
----------------------------------------
The HP6 follows the motion: analytic IK at every sample
(:func:`dmpmanifold.robots.hp6.check_trajectory`) with the throw's holder orientation law
(:data:`~dmpmanifold.tasks.throw.holder.HOLDER_ORIENTATION`), inside the joint limits and
below the joint speeds -- the check the throw's adapter runs on a plan.

Nothing here imports the strike package or the MuJoCo engine.
"""

from __future__ import annotations

import json
import math
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
import pandas as pd

from ..._validation import positive_float, positive_int
from ...core.landmarks import CylindricalRule
from ...core.spaces import ParameterSpace
from ...core.task import Landmarks, OutcomeTolerance, Task, Typical, meta_rows
from ...dmp.rollout import Rollout
from ...data.designs import check_seed
from ...errors import ValidationError
from ...robots.hp6 import HP6, check_speed_ratio, check_trajectory
from .columns import META_COLUMNS, TASK_COLUMNS
from .constants import DEFAULT_LANDING_TOL, LANDING_HEIGHT_M, MAX_TASK_MAGNITUDE
from .designs import MAX_DESIGN_TUPLES, uniform
from .flight import FLIGHT_MODELS, check_flight, land, land_one, release_velocity
from .holder import HOLDER_ORIENTATION
from .ranges import task_ranges
from .throw import ThrowConfig, ThrowingTask, check_meta, default_task, endpoint_position, typical_throw

__all__ = [
    "ThrowTask",
    "THROW_OUTCOME_TOLERANCE",
    "DESIGNS",
    "DEFAULT_FLIGHT",
    "TASK_FLIGHTS",
    "task_box",
    "throw_task_design",
    "simulate_throw_task_dataset",
]



DEFAULT_FLIGHT: str = "ballistic"
"""Flight model of ``ThrowTask()`` (and so of ``get_task("throw")``): the paper's Eq. 5."""

TASK_FLIGHTS: tuple[str, ...] = FLIGHT_MODELS
"""Flight models a :class:`ThrowTask` accepts: the fast ones (no physics engine)."""

DESIGNS: tuple[str, ...] = ("factorial", "uniform")

THROW_OUTCOME_TOLERANCE: OutcomeTolerance = OutcomeTolerance(
    relative={"r_m": DEFAULT_LANDING_TOL["r_rel"]}, absolute={"alpha_deg": DEFAULT_LANDING_TOL["alpha_deg"]})
"""The landing tolerance of a throw plan in the task's parameters (2 % of r_m, 1 deg of alpha_deg):
the single throw's ``Adapter`` default, built from the same constant so the two cannot drift."""

#: values per meta axis of the grid the task box is measured on (odd: beta = 0 is on it)
_BOX_Q = 11
_HALF_PI = math.pi / 2  # np.pi / 2, the bound of _check_meta's azimuth test
#: the task box is the grid's range widened by this fraction of its span on both sides
_BOX_PAD = 0.005


def _sensible_throw(meta_si: Any, aim_rad: float = 0.0) -> tuple[float, float, float] | None:
    """``(R, beta - aim_rad, h)`` as floats of one throw given as a float64 array (3,) that
    :meth:`ThrowTask._check_meta` accepts as it is (R, h in (0, MAX_TASK_MAGNITUDE],
    |beta - aim_rad| < 90 deg; NaN fails); None for anything else, which the array path
    checks and names."""
    if isinstance(meta_si, np.ndarray) and meta_si.dtype == np.float64 and meta_si.shape == (3,):
        R, beta, h = meta_si.tolist()
        beta -= aim_rad  # a member's local azimuth, as ThrowMember.to_local subtracts it
        if 0.0 < R <= MAX_TASK_MAGNITUDE and 0.0 < h <= MAX_TASK_MAGNITUDE and abs(beta) < _HALF_PI:
            return R, beta, h
    return None


class ThrowTask(Task):
    """The paper's throw seen through the generic core (module docstring).

    Parameters
    ----------
    flight : {"ballistic", "attenuated", "drag", "attenuated_drag"}
        Flight model of :meth:`forward` and of the task box.
    config : ThrowConfig, optional
        Typical throw, DMP settings and meta box; default the shipped :class:`ThrowConfig`.
    arm : HP6, optional
        Robot model of :meth:`feasible`; default the package's HP6.
    max_speed_ratio : float
        Allowed ``|qdot| / limit`` in :meth:`feasible` (1: the full speed), in
        :data:`~dmpmanifold.robots.hp6.PLAUSIBLE_SPEED_RATIO` (0, 2].

    Attributes
    ----------
    throwing : ThrowingTask
        The throw's own model (its TDMP, release and box), shared with the throw's adapter.
    config : ThrowConfig
    """

    name = "throw"
    # the generic adapter refuses a plan whose predicted landing misses by more, as the single
    # throw's Adapter does (its landing_tol): a member's map near the edge of its data can
    # answer a target inside its hull with a throw that lands 5 % short
    outcome_tolerance = THROW_OUTCOME_TOLERANCE

    def __init__(self, flight: str = DEFAULT_FLIGHT, config: ThrowConfig | None = None, arm: HP6 | None = None,
                 max_speed_ratio: float = 1.0) -> None:
        if not isinstance(flight, str):
            raise ValidationError(f"flight must be one of {', '.join(TASK_FLIGHTS)}; got {flight!r}")
        self.flight = check_flight(flight, TASK_FLIGHTS)
        if config is not None and not isinstance(config, ThrowConfig):
            raise ValidationError(f"config must be a ThrowConfig, got {type(config).__name__}")
        # the default task is built once per process: its TDMP fit and release are shared
        self.throwing = default_task() if config is None or config == ThrowConfig() else ThrowingTask(config)
        self.config = self.throwing.config
        if arm is not None and not isinstance(arm, HP6):
            raise ValidationError(f"arm must be an HP6, got {type(arm).__name__}")
        self.arm = arm
        self.max_speed_ratio = check_speed_ratio(max_speed_ratio)
        # fixed from here on, and asked on every plan (box_verified): compare the configuration once
        self._shipped = self.config == ThrowConfig() and self.arm is None and self.max_speed_ratio == 1.0
        c = self.config
        self.meta_space = ParameterSpace({name: c.box[name] for name in META_COLUMNS})
        # the same samples as ThrowingTask.tdmp, so the core adapter's TDMP is the throw's
        times = np.arange(0.0, c.tau_s + 0.5 * c.dt_s, c.dt_s)  # (T,)
        self.typical = Typical(times, typical_throw(times, c), ("x_m", "y_m", "z_m"))
        self.dmp_params = MappingProxyType({"n_basis": c.n_basis, "K": c.K, "D": c.D, "tau": c.tau_s})
        self._rule = CylindricalRule(self.meta_space, self.typical.axes, self.typical.start, self.typical.goal,
                                     radius="R_m", azimuth="beta_deg", height="h_m", start="fixed")
        self.task_space = ParameterSpace(task_box(self))

    # ------------------------------------------------------------------ the Task interface
    def _check_meta(self, meta_si: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(R, beta, h)`` (n,) each, SI, of meta parameters (3,) or (n, 3): R, h > 0, |beta| < 90 deg."""
        # the run-time path (an adapter's forward call, a refine step's batch): a float64 array
        # of sensible throws passes with comparisons only; anything else, or a bad value, takes
        # the full checks below, which name the problem
        if (isinstance(meta_si, np.ndarray) and meta_si.dtype == np.float64 and meta_si.ndim in (1, 2)
                and meta_si.shape[-1] == 3 and meta_si.size):
            m = meta_si.reshape(-1, 3)  # (n, 3)
            R, beta, h = m[:, 0], m[:, 1], m[:, 2]
            # also False for NaN
            if ((R > 0) & (R <= MAX_TASK_MAGNITUDE) & (h > 0) & (h <= MAX_TASK_MAGNITUDE)
                    & (np.abs(beta) < np.pi / 2)).all():
                return R.copy(), beta.copy(), h.copy()
        m = meta_rows(self, meta_si)  # (n, 3); NaN named by row, as Task.outcomes
        # the motion model is defined outside the box too (an adapter's refinement, a map's
        # slightly extrapolated answer); only a throw that makes no sense is refused
        return check_meta(m[:, 0], m[:, 1], m[:, 2], box=None)

    def landmarks(self, meta_si: np.ndarray) -> Landmarks:
        """Start fixed at the typical start; goal ``(R cos beta, R sin beta, h)`` (the cylindrical rule)."""
        R, beta, h = self._check_meta(meta_si)
        start, goal = self._rule.landmarks(np.array([R[0], beta[0], h[0]]))
        return Landmarks(start, goal)

    def outcomes(self, meta_si: Any) -> np.ndarray:
        """Task parameters ``(r_m, alpha_rad)`` (SI), (n, 2), of meta parameters ``(R_m, beta_rad, h_m)`` (n, 3).

        ``r = |q_xy|``, ``alpha = atan2(q_y, q_x)`` of the landing point ``q`` under the task's
        flight model (module docstring). NaN rows for throws released below the landing plane.
        """
        R, beta, h = self._check_meta(meta_si)
        tt = self.throwing
        rel = tt.release_from_transforms(tt.transforms_to(endpoint_position(R, beta, h)))
        v = release_velocity(self.flight, rel.velocity_mps, R, beta, tt.R_max_m)  # (n, 3)
        q = np.full_like(v, np.nan)  # (n, 3)
        flies = rel.position_m[:, 2] >= LANDING_HEIGHT_M
        if flies.any():
            q[flies] = land(self.flight, rel.position_m[flies], v[flies], checked=True).position_m
        return np.column_stack([np.hypot(q[:, 0], q[:, 1]), np.arctan2(q[:, 1], q[:, 0])])  # (n, 2)

    def forward(self, meta_si: np.ndarray) -> np.ndarray:
        """``(r_m, alpha_rad)`` of one throw ``(R_m, beta_rad, h_m)`` (:meth:`outcomes`).

        One throw (the core adapter's predicted outcome of every plan) is computed in scalar
        arithmetic, as the throw's own run-time adapter does: the same operations as
        :meth:`outcomes`, equal to its row to round-off (tests compare), without the dozens of
        NumPy calls on length-1 arrays that cost more than the arithmetic.
        """
        one = _sensible_throw(meta_si)
        return self.outcomes(meta_si)[0] if one is None else self._forward_one(*one)

    def _forward_one(self, R: float, beta: float, h: float) -> np.ndarray:
        """:meth:`outcomes` of one sensible throw in Python floats (a throw the flight refuses,
        :func:`~dmpmanifold.tasks.throw.flight.land_one` refuses by the batched check's name)."""
        tt = self.throwing
        _, p, v_holder = tt.release_one(tt.transform_one(R, beta, h))
        _, q = land_one(self.flight, p, v_holder, R, beta, tt.R_max_m)  # NaN: released below the plane
        return np.array([math.hypot(q[0], q[1]), math.atan2(q[1], q[0])])

    def feasible(self, motion: Any) -> tuple[bool, str]:
        """The HP6 follows the motion with the holder law: reach, joint limits, joint speeds.

        Parameters
        ----------
        motion : Rollout
            One motion (not a batch): t (T,), position (T, 3) [m].
        """
        if not isinstance(motion, Rollout) or motion.is_batch or motion.position.shape[-1] != 3:
            raise ValidationError("motion must be one 3-D Rollout (t, position (T, 3), velocity (T, 3))")
        rep = check_trajectory(motion.t, motion.position, HOLDER_ORIENTATION, arm=self.arm,
                               max_speed_ratio=self.max_speed_ratio, keep_trajectory=False)
        return (True, "") if bool(rep.ok) else (False, f"HP6: {rep.reason}")

    def rollout(self, meta_si: Any, dt: float | None = None) -> Rollout:
        """The DMP motion of meta parameters ``(R_m, beta_rad, h_m)`` (SI), as the core adapter rolls it out."""
        marks = self.landmarks(meta_si)
        period = self.config.dt_s if dt is None else positive_float(dt, "dt", maximum=1.0)
        return self.throwing.tdmp.rollout(marks.start, marks.goal, dt=period)

    @property
    def box_verified(self) -> bool:
        """True for the shipped typical throw on the default arm at full speed: every endpoint of
        the box was followed by the HP6 ahead of time (``benchmarks/check_arm_box.py``; a test runs
        the check), so a plan inside the box needs no per-plan motion check."""
        return self._shipped

    def options(self) -> dict[str, Any]:
        """``{"flight": ..., "max_speed_ratio": ...}``: a model bundle rebuilds this task with them."""
        return {"flight": self.flight, "max_speed_ratio": float(self.max_speed_ratio)}

    def to_record(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """By registered name and options: a bundle rebuilds ``ThrowTask(flight=..., max_speed_ratio=...)``.

        Raises
        ------
        ValidationError
            The task has its own configuration or arm: those are not options a bundle can
            record, and the rebuilt task would throw differently than the fitted one.
        """
        changed = [name for name, same in (("config", self.config == ThrowConfig()), ("arm", self.arm is None)) if not same]
        if changed:
            raise ValidationError(f"a ThrowTask with its own {', '.join(changed)} cannot be saved: a model records a "
                                  "registered task by name and options (flight, max_speed_ratio) only")
        return super().to_record()


# (configuration, flight) -> task box; a few entries (tasks are few)
_BOX_CACHE: dict[tuple[str, str], tuple] = {}


def task_box(task: ThrowTask) -> dict[str, tuple[float, float]]:
    """The task box ``{r_m, alpha_deg: (low, high)}`` of a throw task, measured over its meta box.

    The throw's reachable ranges (:func:`~dmpmanifold.tasks.throw.ranges.task_ranges`) over an
    ``11^3`` factorial of the meta box under the task's flight model, each widened by 0.5 % of
    its span on both sides so that round-off and throws between the grid's points stay inside
    (20 000 uniform throws of the shipped box land inside the unpadded grid range under every
    flight model). Cached per (configuration, flight): ~0.2-0.6 s the first time.
    """
    key = (json.dumps(task.config.to_dict(), sort_keys=True), task.flight)
    hit = _BOX_CACHE.get(key)
    if hit is None:
        ranges = task_ranges(_BOX_Q, (task.flight,), task=task.throwing)[task.flight]
        box = []
        for name in TASK_COLUMNS:
            lo, hi = ranges[name]
            pad = _BOX_PAD * (hi - lo)
            box.append((name, (float(lo - pad), float(hi + pad))))
        hit = tuple(box)
        if len(_BOX_CACHE) >= 8:
            _BOX_CACHE.clear()
        _BOX_CACHE[key] = hit
    return dict(hit)


def _levels(q: int | tuple[int, int, int]) -> tuple[int, int, int]:
    if isinstance(q, (tuple, list)):
        if len(q) != 3:
            raise ValidationError(f"q must be an integer or a triple (q_R, q_beta, q_h), got {q!r}")
        return tuple(positive_int(k, f"q[{i}] ({name})", minimum=2, maximum=1000)  # type: ignore[return-value]
                     for i, (k, name) in enumerate(zip(q, META_COLUMNS)))
    k = positive_int(q, "q", minimum=2, maximum=1000)
    return k, k, k


def throw_task_design(task: ThrowTask, design: Literal["factorial", "uniform"] = "factorial", *,
                      q: int | tuple[int, int, int] = 5, n: int | None = None, seed: int = 0) -> np.ndarray:
    """Meta parameters of a design over the task's meta box, in table units (R_m, beta_deg, h_m).

    ``"factorial"``: ``q`` equally spaced values per axis (or ``(q_R, q_beta, q_h)``), box
    edges included, R slowest then beta then h (the order of the throw's own factorial).
    ``"uniform"``: ``n`` rows drawn independently and uniformly in the box by
    ``numpy.random.default_rng(seed)`` -- the draws of the throw's own uniform design
    (:func:`~dmpmanifold.tasks.throw.designs.uniform`), so the same seed gives the same throws.

    Returns
    -------
    ndarray, shape (q_R q_beta q_h, 3) or (n, 3)
    """
    if not isinstance(task, ThrowTask):
        raise ValidationError(f"task must be a ThrowTask, got {type(task).__name__}")
    lo, hi = task.meta_space.low, task.meta_space.high  # (3,) table units
    if design == "factorial":
        levels = _levels(q)
        if int(np.prod(levels)) > MAX_DESIGN_TUPLES:
            raise ValidationError(f"q = {q!r} asks for {int(np.prod(levels)):,} throws, above the limit of "
                                  f"{MAX_DESIGN_TUPLES:,}")
        axes = [np.linspace(lo[j], hi[j], k) for j, k in enumerate(levels)]
        grid = np.meshgrid(*axes, indexing="ij")
        return np.column_stack([g.ravel() for g in grid])  # (q_R q_beta q_h, 3)
    if design == "uniform":
        if n is None:
            raise ValidationError("n is required for design='uniform' (the number of throws)")
        n = positive_int(n, "n", minimum=1, maximum=MAX_DESIGN_TUPLES)
        R, beta, h = uniform(n, check_seed(seed), dict(task.config.box))
        return np.column_stack([R, np.rad2deg(beta), h])  # (n, 3)
    raise ValidationError(f"design must be one of {', '.join(DESIGNS)}, got {design!r}")


def simulate_throw_task_dataset(design: Literal["factorial", "uniform"] = "factorial", *,
                                q: int | tuple[int, int, int] = 5, n: int | None = None, seed: int = 0,
                                task: ThrowTask | None = None) -> pd.DataFrame:
    """Simulate throws over a design: ``R_m, beta_deg, h_m`` -> the landing point's ``r_m, alpha_deg``.

    Each row is one throw through :meth:`ThrowTask.outcomes` (the task's flight model), ready
    for ``TaskMap(ThrowTask(), ...).fit(table)``. The throw's own data sets (with release and
    landing states) are :func:`~dmpmanifold.tasks.throw.dataset.simulate_dataset`'s.

    Parameters
    ----------
    design : {"factorial", "uniform"}
    q : int or (int, int, int)
        Values per axis of the factorial design (``q^3`` throws), or ``(q_R, q_beta, q_h)``.
    n : int
        Throws of the uniform design.
    seed : int
        Seed of the uniform design.
    task : ThrowTask, optional
        Default ``ThrowTask()`` (ballistic).

    Returns
    -------
    DataFrame
        Columns ``R_m, beta_deg, h_m, r_m, alpha_deg``.

    Raises
    ------
    ValidationError
        Bad ``design``, ``q``, ``n`` or ``seed``; a throw released below the landing plane.
    """
    task = ThrowTask() if task is None else task
    meta = throw_task_design(task, design, q=q, n=n, seed=seed)  # (n, 3) table units
    out = task.outcomes(task.meta_space.to_si(meta))  # (n, 2) SI
    if not np.all(np.isfinite(out)):
        i = int(np.flatnonzero(~np.all(np.isfinite(out), axis=1))[0])
        raise ValidationError(f"throw {i} (R_m={meta[i, 0]:g}, beta_deg={meta[i, 1]:g}, h_m={meta[i, 2]:g}) "
                              "is released below the landing plane")
    landing = task.task_space.from_si(out)  # (n, 2): r_m, alpha_deg
    return pd.DataFrame({"R_m": meta[:, 0], "beta_deg": meta[:, 1], "h_m": meta[:, 2],
                         "r_m": landing[:, 0], "alpha_deg": landing[:, 1]})
