"""The strike task as a plug-in of the generic core: the HP6 strikes a puck so it slides to a target.

Meta parameters (what the DMP is adapted by), task parameters (the requirement)::

    meta  tau_s    [0.5, 1.1] s     the strike's duration = the DMP's time constant tau
          psi_deg  [-30, 30] deg    the strike direction about the puck (from +x, anticlockwise)
    task  d_m      distance of the puck's rest point from the base axis
          phi_deg  its bearing from +x

The task box is computed from the forward model over the meta box (:func:`task_box`), not
written down.

Typical strike (:func:`typical_strike`)
---------------------------------------
A straight horizontal stroke of ``L = 0.40`` m along +x at the puck's mid-height (table top
plus half the puck's thickness, z = 0.7727 m), through the striker's contact point
``c = p0 - (r_puck + r_striker) e_x`` with ``c`` at its middle, in ``tau_typ = 1`` s with
minimum-jerk timing::

    x(t) = c_x - L/2 + L s(t / tau_typ),    s(u) = 10 u^3 - 15 u^4 + 6 u^5,

at rest at both ends (``s' = s'' = 0`` at u = 0, 1) and fastest at ``u = 1/2``, i.e. at ``c``,
with ``v_typ = 1.875 L / tau_typ = 0.75`` m/s.

Landmarks (:meth:`StrikeTask.landmarks`)
----------------------------------------
The typical start and goal rotated about the vertical through the puck's centre ``p0`` by
``psi``, and ``tau = tau_s``. The TDMP's similarity transform of a rotation of both landmarks
about ``p0`` is that rotation, so the whole motion is the typical DMP motion rotated about
``p0`` and stretched in time: the contact stays at the same phase for every (tau, psi).

Forward model (:meth:`StrikeTask.forward`)
------------------------------------------
The tool velocity at the contact instant of the typical DMP roll-out (``v_c``, found once by
the first crossing of ``|p_xy - p0| = r_puck + r_striker``), rotated by ``psi`` and scaled by
``tau_typ / tau`` (a DMP sees time only as ``t / tau``), through
:func:`~dmpmanifold.tasks.strike.physics.strike_outcome` (impact with restitution, Coulomb
slide), then ``(d, phi)`` of the rest point from the base axis.

Feasibility (:meth:`StrikeTask.feasible`)
-----------------------------------------
1. **The HP6 follows the motion**: analytic IK at every sample
   (:func:`dmpmanifold.robots.hp6.check_trajectory`), within the joint limits and speeds, with a
   **fixed tool orientation: the flange facing straight down as at the mastering pose** (the
   striker a vertical rod of 0.10 m below the flange, its tip's centre -- the point the DMP
   plans -- at the puck's mid-height). A vertical striker is what the physics assumes (a
   vertical face, the vertical impulse taken by the table); the fixed orientation keeps the
   wrist bent far from its singularity over the whole box (``|sin q5| >= 0.949``, measured).
   It is the task's orientation law (:attr:`StrikeTask.orientation`, a
   :class:`~dmpmanifold.robots.hp6.FixedOrientation`), passed to the robot model.
2. **The striker reaches the puck** (the contact distance is crossed).
3. **One contact only**: after the impact the puck (speed ``v = (1 + e) V``, decelerating at
   ``mu_k g``) must stay ahead of the decelerating striker until the motion ends; a slow strike
   whose puck stops within the 0.20 m follow-through would be hit again (the analytic model
   would then be wrong). This bounds tau from above; it is why the default box stops at
   ``tau = 1.1`` s instead of the planned 1.5 s (``benchmarks/check_strike_box.py`` prints
   the margins).

The HP6 model is :mod:`dmpmanifold.robots.hp6`; nothing here imports the throwing package.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..._validation import PlausibleRange, as_float_array, plausible_float, positive_float, positive_int, real_float
from ...core.spaces import ParameterSpace
from ...core.task import Landmarks, Task, Typical, meta_rows
from ...dmp import TDMP
from ...dmp.rollout import Rollout
from ...errors import ValidationError
from ...robots.hp6 import HP6, FixedOrientation, check_speed_ratio, check_trajectory, mastering_flange_rotation, rot_z
from .constants import PUCK_START_M, PUCK_THICKNESS_M, STRIKER_RADIUS_M, TABLE_HEIGHT_M
from .physics import StrikeParams, strike_outcome, task_parameters

__all__ = [
    "StrikeTask",
    "typical_strike",
    "contact_state",
    "task_box",
    "TASK_BOX_MARGIN_ND",
    "STROKE_LENGTH_M",
    "TAU_TYPICAL_S",
    "DEFAULT_TAU_RANGE_S",
    "DEFAULT_PSI_RANGE_DEG",
    "STRIKER_LENGTH_M",
]

STROKE_LENGTH_M: float = 0.40
"""Length of the typical stroke [m]; the contact point is at its middle (docs/strike_task.md)."""

TAU_TYPICAL_S: float = 1.0
"""Duration of the typical strike [s]: the DMP's typical time constant."""

TYPICAL_SAMPLES: int = 501
"""Samples of the typical strike (2 ms apart over 1 s; also the adapter's default period)."""

DEFAULT_TAU_RANGE_S: tuple[float, float] = (0.5, 1.1)
"""Meta box of tau [s]. The plan's 0.5-1.5 s is narrowed at the slow end: from tau ~ 1.136 s the
puck stops within the stroke's 0.20 m follow-through and the striker would hit it again
(feasibility check 3, ``benchmarks/check_strike_box.py``). The fast end, 0.5 s (1.5 m/s at
the contact), is within the HP6's joint speeds (L peaks at ~90 % of its limit)."""

DEFAULT_PSI_RANGE_DEG: tuple[float, float] = (-30.0, 30.0)
"""Meta box of the strike direction psi [deg] (docs/strike_task.md)."""

STRIKER_LENGTH_M: float = 0.10
"""Distance from the flange to the striker tip's centre along the flange axis [m] (ours): the
flange stays 0.10 m above the puck's mid-height, 0.11 m above the table top."""

# Unchecked beyond > 0, tau_range_s=(500, 1100) (ms) built a task whose whole box slid the puck
# under a micrometre (d_m [0.8, 0.800001]); a value outside is a unit slip, and the message says
# which (max_speed_ratio: robots.hp6.check_speed_ratio).
PLAUSIBLE_TAU_S = PlausibleRange(0.01, 30.0, "s", hint="ms")
"""Accepted bounds of ``tau_range_s``: a strike of 10 ms to 30 s."""


#: fine sample period [s] for locating the contact on the typical roll-out (the velocity is
#: at its peak there, flat to second order, so linear interpolation is exact to ~1e-9 m/s)
_CONTACT_DT_S = 1e-4
#: grid per meta axis for the task box (odd, so psi = 0 of a symmetric box is on it)
_BOX_GRID = 41

TASK_BOX_MARGIN_ND: float = 0.05
"""How far the task box reaches past the forward model's outcomes, as a fraction of each span
(both sides). The box is the range a data table is checked against, and other executors than
the forward model reach other places: at 0.5 % the MuJoCo cell's own slow strikes (1.1 % short
of the forward model, d_m 0.9794 m against the box's 0.9863 m) were refused by ``fit``,
``analyze`` and ``evaluate --task strike``. 5 % (d 42 mm, phi 1.7 deg) holds the cell's
documented differences (d -5.9 .. -1.1 %, phi within 0.74 deg) with room; the map's support is
still the hull of its data."""


def typical_strike(contact_point_m: Any = None, height_m: float | None = None, length_m: float = STROKE_LENGTH_M,
                   tau_typ_s: float = TAU_TYPICAL_S, n_samples: int = TYPICAL_SAMPLES) -> Typical:
    """The typical strike: a straight minimum-jerk stroke along +x, fastest at the contact point.

    ``x(t) = c_x - L/2 + L s(t / tau)``, ``s(u) = 10 u^3 - 15 u^4 + 6 u^5``; y and z constant.
    ``s'(1/2) = 15/8`` is the peak of ``s'``, so the peak speed ``1.875 L / tau`` is at ``c``.

    Parameters
    ----------
    contact_point_m : array_like, shape (2,), optional
        Where the striker's centre touches the puck [m]; default
        ``PUCK_START_M - (r_puck + r_striker) e_x``.
    height_m : float, optional
        Height of the stroke above the floor [m]; default the puck's mid-height on the table.
    length_m : float
        Stroke length ``L`` [m], > 0.
    tau_typ_s : float
        Duration [s], > 0.
    n_samples : int
        Samples, >= 3.

    Returns
    -------
    Typical
        Axes ``x_m, y_m, z_m``; positions (n_samples, 3).
    """
    params = StrikeParams()
    if contact_point_m is None:
        c = np.array(PUCK_START_M) - (params.puck_radius_m + STRIKER_RADIUS_M) * np.array([1.0, 0.0])
    else:
        c = as_float_array(contact_point_m, "contact_point_m", ndim=1, last_dim=2, max_abs=1e3)
    z = TABLE_HEIGHT_M + PUCK_THICKNESS_M / 2 if height_m is None else real_float(height_m, "height_m", minimum=0.0, maximum=1e3)
    L = positive_float(length_m, "length_m", maximum=1e3)
    tau = positive_float(tau_typ_s, "tau_typ_s", maximum=1e3)
    n = positive_int(n_samples, "n_samples", minimum=3, maximum=1_000_000)
    t = np.linspace(0.0, tau, n)  # (n,)
    u = t / tau
    s = 10 * u**3 - 15 * u**4 + 6 * u**5  # (n,)
    pos = np.column_stack([c[0] - L / 2 + L * s, np.full(n, c[1]), np.full(n, z)])  # (n, 3)
    return Typical(t, pos, ("x_m", "y_m", "z_m"))


def contact_state(t: np.ndarray, position: np.ndarray, velocity: np.ndarray, puck_m: np.ndarray,
                  contact_distance_m: float) -> tuple[float, np.ndarray, np.ndarray] | None:
    """The first instant the striker's centre comes within ``contact_distance_m`` of the puck.

    Linear interpolation between the two samples around the crossing of
    ``|p_xy(t) - p0| = r_puck + r_striker``.

    Parameters
    ----------
    t : ndarray, shape (T,)
    position, velocity : ndarray, shape (T, 3)
    puck_m : ndarray, shape (2,)
    contact_distance_m : float

    Returns
    -------
    (t_c [s], position (3,), velocity (3,)) or None when the striker never reaches the puck.
    """
    gap = np.hypot(position[:, 0] - puck_m[0], position[:, 1] - puck_m[1]) - contact_distance_m  # (T,)
    inside = np.flatnonzero(gap <= 0)
    if inside.size == 0 or inside[0] == 0:
        return None  # never reaches the puck, or starts touching it (no approach)
    i = int(inside[0])
    w = gap[i - 1] / (gap[i - 1] - gap[i])  # in (0, 1]
    return (float(t[i - 1] + w * (t[i] - t[i - 1])), position[i - 1] + w * (position[i] - position[i - 1]),
            velocity[i - 1] + w * (velocity[i] - velocity[i - 1]))


class StrikeTask(Task):
    """The HP6 strikes a puck so that it slides to a target (module docstring).

    Parameters
    ----------
    params : StrikeParams, optional
        Puck, table and striker physics (default :class:`StrikeParams`).
    puck_start_m : array_like, shape (2,)
        The puck's centre before the strike [m], base frame.
    tau_range_s, psi_range_deg : (float, float)
        The meta box [s], [deg]: tau within [0.01, 30] s, psi inside (-90, 90) deg.
    arm : HP6, optional
        Robot model for :meth:`feasible`; default the package's HP6 with the striker as tool
        (``tool_offset = STRIKER_LENGTH_M``).
    max_speed_ratio : float
        Allowed ``|qdot| / limit`` in :meth:`feasible` (1: the full speed), in (0, 2].

    Attributes
    ----------
    contact_time_typ_s : float
        Contact instant of the typical DMP roll-out [s].
    contact_velocity_typ_mps : ndarray, shape (3,)
        Tool velocity then [m/s] (along +x, ~0.75 m/s).
    tool_rotation : ndarray, shape (3, 3)
        The striker's fixed orientation: the flange facing straight down.
    orientation : FixedOrientation
        The task's orientation law for the robot model (``tool_rotation`` everywhere).
    """

    name = "strike"

    def __init__(self, params: StrikeParams | None = None, puck_start_m: Any = PUCK_START_M,
                 tau_range_s: tuple[float, float] = DEFAULT_TAU_RANGE_S,
                 psi_range_deg: tuple[float, float] = DEFAULT_PSI_RANGE_DEG,
                 arm: HP6 | None = None, max_speed_ratio: float = 1.0) -> None:
        if params is not None and not isinstance(params, StrikeParams):
            raise ValidationError(f"params must be a StrikeParams, got {type(params).__name__}")
        self.params = params or StrikeParams()
        self.puck_m = as_float_array(puck_start_m, "puck_start_m", ndim=1, last_dim=2, max_abs=1e3).copy()
        if arm is not None and not isinstance(arm, HP6):
            raise ValidationError(f"arm must be an HP6, got {type(arm).__name__}")
        self.arm = arm or HP6(tool_offset=STRIKER_LENGTH_M)
        self.max_speed_ratio = check_speed_ratio(max_speed_ratio)
        self.meta_space = ParameterSpace({"tau_s": tau_range_s, "psi_deg": psi_range_deg})
        plausible_float(self.meta_space["tau_s"].low, "tau_range_s[0]", PLAUSIBLE_TAU_S)
        plausible_float(self.meta_space["tau_s"].high, "tau_range_s[1]", PLAUSIBLE_TAU_S)
        if not (-90.0 < self.meta_space["psi_deg"].low and self.meta_space["psi_deg"].high < 90.0):
            raise ValidationError(f"psi_range_deg must lie inside (-90, 90) deg (a strike away from the base), got {psi_range_deg!r}")
        self.contact_distance_m = self.params.puck_radius_m + STRIKER_RADIUS_M
        contact = self.puck_m - self.contact_distance_m * np.array([1.0, 0.0])
        self.typical = typical_strike(contact)
        self.tau_typ_s = self.typical.duration
        # the same TDMP the adapter builds from (typical, dmp_params): the forward model reads
        # the contact velocity off the DMP's roll-out, not off the ideal minimum-jerk curve
        self._tdmp = TDMP(self.typical.times, self.typical.positions, **dict(self.dmp_params))
        roll = self._tdmp.rollout(self.typical.start, self.typical.goal, dt=_CONTACT_DT_S)
        state = contact_state(roll.t, roll.position, roll.velocity, self.puck_m, self.contact_distance_m)
        if state is None:  # pragma: no cover - the typical stroke passes through the contact by construction
            raise ValidationError("the typical strike does not reach the puck")
        self.contact_time_typ_s, _, v_c = state
        self.contact_velocity_typ_mps = np.asarray(v_c, dtype=np.float64)
        # the task's orientation law: the flange facing straight down, as at the mastering pose
        self.tool_rotation = mastering_flange_rotation(self.arm)  # (3, 3)
        self.orientation = FixedOrientation(self.tool_rotation)
        self.task_space = ParameterSpace(task_box(self))

    # ------------------------------------------------------------------ the Task interface
    def _check_meta(self, meta_si: Any) -> np.ndarray:
        # NaN and infinity in the core's words (the task, the row, its values), as Task.outcomes
        # and the executors' meta_matrix refuse them, not as "meta_si contains 1 NaN ..."
        m2 = meta_rows(self, meta_si)  # (n, 2)
        if np.any(m2[:, 0] <= 0):
            raise ValidationError(f"meta_si: tau_s must be > 0 s, got {m2[:, 0].min():g}")
        return m2

    def landmarks(self, meta_si: np.ndarray) -> Landmarks:
        """Typical start and goal rotated by ``psi`` about the puck's vertical, and ``tau``.

        ``x' = p0 + Rz(psi) (x - p0)`` for ``x`` the typical start and goal (``p0`` at any
        height: the rotation is about a vertical axis).
        """
        tau, psi = self._check_meta(meta_si)[0]
        R = rot_z(np.array(psi))  # (3, 3)
        p0 = np.array([self.puck_m[0], self.puck_m[1], 0.0])
        start = p0 + R @ (self.typical.start - p0)
        goal = p0 + R @ (self.typical.goal - p0)
        return Landmarks(start, goal, float(tau))

    def contact_velocity(self, meta_si: Any) -> np.ndarray:
        """Tool velocity at the contact [m/s], (n, 3): ``Rz(psi) v_c tau_typ / tau``."""
        m = self._check_meta(meta_si)
        return (rot_z(m[:, 1]) @ self.contact_velocity_typ_mps) * (self.tau_typ_s / m[:, 0])[:, None]  # (n, 3)

    def outcomes(self, meta_si: Any) -> np.ndarray:
        """Task parameters ``(d_m, phi_rad)`` (SI), (n, 2), of a batch of meta parameters (n, 2) SI.

        NaN rows for pucks that leave the table.
        """
        res = strike_outcome(self.puck_m[None, :], self.contact_velocity(meta_si), self.params)
        d, phi = task_parameters(res.rest_point_m)
        return np.column_stack([d, phi])

    def forward(self, meta_si: np.ndarray) -> np.ndarray:
        """``(d_m, phi_rad)`` of one strike ``(tau_s, psi_rad)`` (module docstring)."""
        return self.outcomes(meta_si)[0]

    def feasible(self, motion: Any) -> tuple[bool, str]:
        """HP6 reach, joint limits and speeds; the striker reaches the puck; one contact only.

        Parameters
        ----------
        motion : Rollout
            One motion (not a batch): t (T,), position / velocity (T, 3) [m, m/s].
        """
        ok, reason, _ = self.check_motion(motion)
        return ok, reason

    def check_motion(self, motion: Any) -> tuple[bool, str, dict[str, Any]]:
        """:meth:`feasible` with its margins: ``(ok, reason, margins)``.

        ``margins``: ``speed_ratio`` (6,) and ``limit_margin_deg`` (6,) per joint,
        ``wrist_sin_min``, ``elbow_sin_min``, ``contact_speed_mps``, ``clearance_m`` (the gap
        puck - striker along the strike at the end of the motion; see :meth:`_clearance`).
        """
        if not isinstance(motion, Rollout) or motion.is_batch or motion.position.shape[-1] != 3:
            raise ValidationError("motion must be one 3-D Rollout (t, position (T, 3), velocity (T, 3))")
        t, pos, vel = motion.t, motion.position, motion.velocity
        rep = check_trajectory(t, pos, self.orientation, arm=self.arm, max_speed_ratio=self.max_speed_ratio, keep_trajectory=False)
        margins: dict[str, Any] = {
            "speed_ratio": np.asarray(rep.speed_ratio, float), "limit_margin_deg": np.degrees(rep.limit_margin),
            "wrist_sin_min": float(rep.wrist_sin_min), "elbow_sin_min": float(rep.elbow_sin_min),
            "contact_speed_mps": math.nan, "clearance_m": math.nan,
        }
        reasons = [] if rep.ok else [f"HP6: {rep.reason}"]
        state = contact_state(t, pos, vel, self.puck_m, self.contact_distance_m)
        if state is None:
            reasons.append("the striker never reaches the puck")
        else:
            t_c, p_c, v_c = state
            speed = float(np.hypot(v_c[0], v_c[1]))
            margins["contact_speed_mps"] = speed
            apart, margins["clearance_m"] = self._clearance(t, pos, t_c, p_c, v_c)
            if not apart:
                reasons.append(f"the striker hits the puck a second time (gap {margins['clearance_m']:.4f} m at the end): "
                               "the puck stops within the follow-through; strike faster (smaller tau)")
        return not reasons, "; ".join(reasons), margins

    def _clearance(self, t: np.ndarray, pos: np.ndarray, t_c: float, p_c: np.ndarray, v_c: np.ndarray
                   ) -> tuple[bool, float]:
        """Whether the puck stays ahead of the striker after the impact, and the gap at the end [m].

        Along the strike direction ``u``, from the contact: ``s_puck = v t' - mu_k g t'^2 / 2``
        (held at ``d = v^2 / (2 mu_k g)`` once stopped), ``t' = t - t_c``,
        ``v = (1 + e) M/(M + m) |V_xy|``; ``s_striker = (p_xy(t) - p_c,xy) . u``. Both are 0 at
        the contact and the puck leaves faster (``v >= V``), so the gap opens; a second hit is
        a sample after the contact where ``s_striker >= s_puck``. The margin reported is the gap
        at the last sample (striker at its goal, the puck at rest or still sliding): the gap
        that closes first as tau grows (the follow-through is fixed, the slide shrinks as
        ``1 / tau^2``).
        """
        speed = float(np.hypot(v_c[0], v_c[1]))
        u = np.asarray(v_c[:2], float) / speed  # (2,)
        v_p, a = self.params.speed_gain * speed, self.params.deceleration_mps2
        after = t > t_c
        if not after.any():
            return True, math.inf
        dt = np.minimum(t[after] - t_c, v_p / a)  # (k,): time the puck has been sliding, until it stops
        gap = v_p * dt - 0.5 * a * dt**2 - (pos[after, :2] - p_c[:2]) @ u  # (k,)
        return bool(np.all(gap > 0)), float(gap[-1])

    def rollout(self, meta_si: Any, dt: float | None = None) -> Rollout:
        """The DMP motion of meta parameters ``(tau_s, psi_rad)`` (SI), as the adapter rolls it out."""
        marks = self.landmarks(meta_si)
        period = float(np.mean(np.diff(self.typical.times))) if dt is None else positive_float(dt, "dt", maximum=1.0)
        return self._tdmp.rollout(marks.start, marks.goal, dt=period, tau=marks.tau_s)


def task_box(task: StrikeTask) -> dict[str, tuple[float, float]]:
    """The task box ``{d_m, phi_deg: (low, high)}``: the forward model over a grid of the meta box.

    A 41 x 41 grid of ``(tau, psi)`` (box corners and edges included); d and |phi| are
    monotone in tau and |psi| (``d^2 = |p0|^2 + D^2 + 2 |p0| D cos psi`` for the slide ``D``
    of a puck at ``p0`` on the x axis), so their extremes lie on the grid. Each range is widened
    by :data:`TASK_BOX_MARGIN_ND` (5 %) of its span on both sides, so that the outcomes of
    another executor (the MuJoCo cell's, a robot's) stay inside.
    Cached per (meta box, puck, physics): building a task costs one grid evaluation (~1 ms).

    Raises
    ------
    ValidationError
        A strike of the grid leaves the table (narrow the meta box).
    """
    ms = task.meta_space
    key = (ms.low.tobytes(), ms.high.tobytes(), task.puck_m.tobytes(), task.params,
           task.contact_velocity_typ_mps.tobytes(), task.tau_typ_s)
    return dict(_task_box(key, task))


# (meta box, puck, physics, contact velocity) -> task box; a few entries (tasks are few)
_BOX_CACHE: dict[tuple, tuple] = {}


def _task_box(key: tuple, task: StrikeTask) -> tuple:
    hit = _BOX_CACHE.get(key)
    if hit is not None:
        return hit
    ms = task.meta_space
    tau, psi = np.meshgrid(np.linspace(ms.low[0], ms.high[0], _BOX_GRID),
                           np.linspace(ms.low[1], ms.high[1], _BOX_GRID), indexing="ij")
    grid = ms.to_si(np.column_stack([tau.ravel(), psi.ravel()]))  # (41^2, 2) SI
    out = task.outcomes(grid)  # (41^2, 2)
    if not np.all(np.isfinite(out)):
        i = int(np.flatnonzero(~np.all(np.isfinite(out), axis=1))[0])
        raise ValidationError(f"the strike tau_s={grid[i, 0]:g} s, psi_deg={np.rad2deg(grid[i, 1]):g} sends the puck off "
                              "the table: narrow tau_range_s / psi_range_deg")
    d, phi = out[:, 0], np.rad2deg(out[:, 1])
    box = []
    for name, v in (("d_m", d), ("phi_deg", phi)):
        pad = TASK_BOX_MARGIN_ND * (v.max() - v.min())
        box.append((name, (float(v.min() - pad), float(v.max() + pad))))
    result = tuple(box)
    if len(_BOX_CACHE) >= 8:
        _BOX_CACHE.clear()
    _BOX_CACHE[key] = result
    return result
