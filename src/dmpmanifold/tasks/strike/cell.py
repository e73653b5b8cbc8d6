"""The strike's MuJoCo cell: the HP6 with a striker strikes a puck on a table; where does it rest?

An engine version of the strike like the throw's (:mod:`dmpmanifold.tasks.throw.engine`): the
generic HP6 model (:mod:`dmpmanifold.robots.hp6_mjcf`: DH chain, link inertias, gravity
compensation, 12 Hz PD servos with velocity feed-forward) with a striker on its flange, a
table, and a puck free on it. :class:`MujocoStrikeCell` is an
:class:`~dmpmanifold.core.executor.Executor`, so
``execute_table(StrikeTask(), meta, MujocoStrikeCell())`` is a strike data set from the engine.

One strike (:meth:`MujocoStrikeCell.strike`)
--------------------------------------------
1. **Plan.** The task's DMP motion of ``(tau_s, psi_rad)`` (:meth:`StrikeTask.rollout`, 2 ms
   samples, what the adapter plans), through the HP6's analytic IK with the task's
   orientation law (flange facing down, :attr:`StrikeTask.orientation`) and checked like
   :meth:`StrikeTask.check_motion` does (reach, joint limits, joint speeds): a motion the
   arm cannot follow has no outcome (NaN).
2. **Servo.** The joint trajectory is interpolated linearly (``q`` and ``qdot``) at every
   step's start and fed to the position and velocity actuators; the arm starts at rest on
   the plan's first sample and holds its last one after ``tau``. Steps are
   ``timestep_s`` = 1 ms (servo, slide), and ``impact_timestep_s`` = 1e-5 s from when the
   striker is about to touch the puck (gap below ``min(4 mm, 2 x closing speed x 1 ms +
   0.5 mm)``) until 2 ms after the contact ends: the contact begins at whatever overlap a
   step lands on, which scatters MuJoCo's restitution by +-1.3 % at 2e-4 s steps and by
   +-0.05 % at 1e-5 s (measured over 12 random approach phases). A strike takes ~2000 steps,
   ~0.1 s of wall time.
3. **Impact.** The first step at which the striker-puck pair has a contact is the impact;
   the striker's measured and planned tool positions and velocities are recorded then
   (tracking error), with the arm's effective mass along the line of centres
   ``M = 1 / (u^T J M_q^-1 J^T u)`` (tool-site Jacobian ``J``, arm block of the joint-space
   inertia ``M_q``). When the contact ends the puck's position and velocity are recorded (the
   start of its free slide). Later contacts are counted (``n_contacts``), not refused.
4. **Slide and rest.** The puck slides on the table; it is at rest when its horizontal
   speed has stayed below ``rest_speed_mps`` for ``rest_hold_s``. Its centre then gives
   ``(d_m, phi_rad)`` from the base axis (:func:`~dmpmanifold.tasks.strike.physics.task_parameters`).
   A puck that leaves the table top, tips over, is never hit or does not come to rest
   within ``max_time_s`` has no outcome (NaN).

The cell (:func:`strike_cell_mjcf`)
-----------------------------------
* **Striker**: on the flange (body ``striker``, frame = DH frame 6, ``z`` down), a vertical
  rod to the tool point ``STRIKER_LENGTH_M`` = 0.10 m below the flange (the point the DMP
  plans, at the puck's mid-height) and a 40 mm disc (radius ``STRIKER_RADIUS_M``) ending
  2.7 mm above the table: visual geoms. The *contact* geom is a sphere of the striker's
  radius centred on the tool point (hidden, geom group 3): MuJoCo's sphere-cylinder
  collision is analytic (depth and normal to 1e-16 against the geometry, checked), and
  its normal runs horizontally through the puck's axis at its centre height, as for the
  analytic model's vertical cylinder (no tipping moment). The sphere reaches 7.3 mm below the table top, harmless: it has no contact pair
  with the table. 0.2 kg of striker is added to the flange (gravity compensated).
* **Table**: the top is a plane at ``TABLE_HEIGHT_M`` (a plane collides as an infinite
  surface; a puck whose centre leaves the table's rectangle ``TABLE_X_RANGE_M`` x
  ``TABLE_Y_RANGE_M`` is flagged off the table, as the analytic model does), with a visual
  box of the ITTF table below it; the floor at ``z = 0`` has no contacts.
* **Puck**: a free solid cylinder, radius ``PUCK_RADIUS_M``, thickness ``PUCK_THICKNESS_M``,
  mass ``PUCK_MASS_KG`` (MuJoCo's uniform-cylinder inertia), resting on the table at the
  task's puck start.
* **Contacts** are explicit ``<pair>`` elements (every geom has ``contype = conaffinity =
  0``), so only striker-puck and puck-table contacts exist and each has its own parameters:

  - **puck-table**: ``condim 3``, sliding friction ``mu_k`` of the task's
    :class:`~dmpmanifold.tasks.strike.physics.StrikeParams`, elliptic friction cone
    (``cone="elliptic"``), ``solref = (0.004 s, 1)`` (stiff, critically damped: the puck
    sinks 2 micrometres under its weight), ``solimp = (0.99, 0.99, 0.001)`` (constant
    impedance);
  - **striker-puck**: ``condim 1`` (frictionless, as the analytic model's impact: no
    tangential impulse, no spin), ``solref = (timeconst 0.005 s, dampratio zeta)``,
    ``solimp = (0.99, 0.99, 0.001)``. MuJoCo has no coefficient of restitution: with a
    constant impedance its contact is a linear spring-damper in acceleration space, whose
    rebound depends on ``zeta`` only (not on the speed or the masses), but not by the
    textbook ``e = exp(-zeta pi / sqrt(1 - zeta^2))`` (the contact force cannot pull, the
    solver's implicit step and impedance shift it). So ``zeta`` is *calibrated*
    (:func:`impact_dampratio`): a bisection on a one-body model (the puck floating into a
    fixed striker at the same timestep and contact parameters) until the measured
    ``e = -v_after / v_before`` equals the task's restitution to 1e-4.

What MuJoCo does differently from the analytic model (:mod:`.physics`)
----------------------------------------------------------------------
* **Soft contacts.** The impact lasts ~4.5 ms (the striker keeps pushing the puck while they
  overlap by up to ~2 mm), not an instant; the puck starts its slide a few millimetres on.
* **A finite striker mass.** The arm is not infinitely heavy: at the contact its effective
  mass along the line of centres is 1.65-1.77 kg (the light wrist: B's 0.05 kg m^2 of
  armature at 0.195 m from the tool point), and the servo (12 Hz) cannot stiffen it within
  4.5 ms. The puck leaves at 1.40 x the tool speed, not ``1 + e = 1.5`` (between the free
  mass's ``(1 + e) M/(M + m) = 1.37`` and the rigid arm's 1.5: the servo pushes through the
  contact). The servo also runs 0.2-1.5 % fast at the contact (a PD with velocity
  feed-forward lags while accelerating and catches up at the peak speed). Net: the rest
  distance is 1.1-5.9 % short of :meth:`StrikeTask.forward`
  (``benchmarks/check_strike_cell.py``).
* **Second contacts.** The slower puck is caught by the striker's follow-through at the slow
  end of the box (tau = 1.1 s, every psi), which the analytic feasibility check (13 mm
  margin for an ideal 1.5 x puck) does not foresee.
* **Friction** is Coulomb's only up to MuJoCo's regularisation: while the puck slides the
  elliptic cone is saturated and the force is ``mu_k N``; near rest the friction acts as a
  stiff damper instead of a hard stop. From the puck's state when the contact ends, the
  engine's slide is Coulomb's ``v^2 / (2 mu_k g)`` to 0.56 % (1.4 mm of rest point): the
  puck rocks by up to 3 deg on the impact and is carried on 3-4 contact points. With ``condim 3`` torsional and rolling friction are
  off (a non-spinning puck does not need them; the analytic model has neither). A
  pyramidal cone (MuJoCo's default) would approximate the friction disc by 4 edges and make
  the deceleration depend on the sliding direction by up to a few per cent; not used.
* **The puck is a body**: it could tip or rotate, and the table supports it at a few contact
  points, not along its whole face; the striker could hit it twice (counted, not refused:
  the engine gives an outcome where the analytic model would be wrong).
* **No air drag** (``density = 0``), as the analytic model.

Seed
----
The cell is deterministic. ``seed`` drives its only random draw: the puck's placement error
``puck_placement_sd_m`` (default 0, none), one normal draw per strike from
``numpy.random.default_rng([seed, i])``; the same seed gives the same numbers.

MuJoCo is imported when a cell first simulates: ``import dmpmanifold.tasks.strike`` does not
load it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from ..._validation import PlausibleRange, plausible_float, positive_float, real_float
from ...core.executor import Executor, meta_matrix
from ...core.task import Task
from ...data.designs import check_seed
from ...errors import ValidationError
from ...robots.hp6 import HP6, check_trajectory
from ...robots.hp6_mjcf import (
    MJCF_JOINT_NAMES,
    TOOL_SITE,
    FlangeTool,
    MjcfScene,
    ServoGains,
    check_timestep_s,
    fmt_float,
    fmt_vec,
    hp6_cell_mjcf,
    tool_sites_xml,
)
from .constants import (
    PUCK_THICKNESS_M,
    STRIKER_RADIUS_M,
    TABLE_HEIGHT_M,
    TABLE_LENGTH_M,
    TABLE_NEAR_EDGE_X_M,
    TABLE_WIDTH_M,
)
from .physics import StrikeParams, task_parameters
from .task import StrikeTask

__all__ = [
    "DEFAULT_TIMESTEP_S",
    "IMPACT_TIMECONST_S",
    "MujocoStrikeCell",
    "StrikeRun",
    "impact_dampratio",
    "measure_restitution",
    "strike_cell_mjcf",
]

# Names the cell looks up in the compiled model.
STRIKER_BODY = "striker"
STRIKER_GEOM = "striker_contact"
PUCK_BODY = "puck"
PUCK_GEOM = "puck"
PUCK_JOINT = "puck_free"
TABLE_GEOM = "table_top"

# Its old upper bound was 1 m: a spread typed in mm (0.9 for 0.9 mm) ran, the puck placed
# anywhere on (or off) the table.
PLAUSIBLE_PUCK_PLACEMENT_SD_M = PlausibleRange(
    # 0: the puck exactly at its start (the default, no draw)
    0.0,
    # 0.1 m is ~twice the striker-puck contact distance (0.058 m for the default puck): most
    # strikes would miss; and the near table edge is only 5 such SDs from the puck's start
    0.1,
    "m", hint="mm")
"""The range ``MujocoStrikeCell(puck_placement_sd_m=...)`` is accepted in [m]; outside is a slip."""

DEFAULT_TIMESTEP_S: float = 1e-3
"""Integration step outside the impact [s] (servo, slide, rest), as the throw's cell."""

IMPACT_TIMESTEP_S: float = 1e-5
"""Integration step around the impact [s]: ~450 steps per impact (it lasts ~4.5 ms). The
contact starts at whatever overlap the step lands on; at 1e-5 s that scatters MuJoCo's
restitution by +-0.05 % (+-1.3 % at 2e-4 s, measured on 12 random approach phases)."""

IMPACT_GAP_M: float = 0.004
"""Switch to :data:`IMPACT_TIMESTEP_S` when the striker is this close to the puck [m]: at
1.5 m/s a 1 ms step moves it 1.5 mm, so no coarse step lands in contact."""

IMPACT_TIMECONST_S: float = 0.005
"""Striker-puck contact time constant [s] (``solref[0]``): the impact lasts ~4.5 ms, the
bodies overlap by up to ~2 mm at 1.5 m/s."""

TABLE_SOLREF: tuple[float, float] = (0.004, 1.0)
"""Puck-table contact: time constant [s], damping ratio (stiff, critically damped)."""

CONSTANT_SOLIMP: tuple[float, float, float] = (0.99, 0.99, 0.001)
"""Impedance of both contact pairs: constant 0.99, so the contact is linear (speed-independent ``e``)."""

STRIKER_MASS_KG: float = 0.2
"""Mass of the striker on the flange [kg] (ours: a 40 mm aluminium rod and disc)."""

_STRIKER_RGBA = "0.22 0.22 0.24 1"
_PUCK_RGBA = "0.05 0.05 0.05 1"
_TABLE_RGBA = "0.10 0.30 0.55 1"


# ----------------------------------------------------------------------------- the MJCF


def _striker_tool(arm: HP6) -> FlangeTool:
    """The striker in the flange frame (z down at the task's orientation): rod, disc, contact sphere."""
    tip = arm.tool_offset  # the tool point: the disc's centre at the puck's mid-height
    r = STRIKER_RADIUS_M
    disc_bottom = tip + PUCK_THICKNESS_M / 2 - 0.0027  # 2.7 mm above the table top
    vis = f'rgba="{_STRIKER_RGBA}" contype="0" conaffinity="0" mass="0"'
    xml = (
        f'<geom name="striker_rod" type="cylinder" fromto="0 0 0 0 0 {fmt_float(tip - 0.01)}" size="0.01" {vis}/>',
        (f'<geom name="striker_disc" type="cylinder" fromto="0 0 {fmt_float(tip - 0.01)} 0 0 {fmt_float(disc_bottom)}" '
         f'size="{fmt_float(r)}" {vis}/>'),
        # the contact geom, hidden (group 3): a sphere of the striker's radius at the tool point
        (f'<geom name="{STRIKER_GEOM}" type="sphere" pos="0 0 {fmt_float(tip)}" size="{fmt_float(r)}" '
         'rgba="1 0 0 0.3" group="3" contype="0" conaffinity="0" mass="0"/>'),
        *tool_sites_xml(tip),
    )
    segments = (((0.0, 0.0, 0.0), (0.0, 0.0, tip), 0.015, STRIKER_MASS_KG),)
    return FlangeTool(name=STRIKER_BODY, inertial_segments=segments, xml=xml)


def strike_cell_mjcf(
    params: StrikeParams | None = None,
    puck_start_m: Any = None,
    arm: HP6 | None = None,
    *,
    impact_dampratio_value: float = 0.2,
    gains: ServoGains | None = None,
    timestep_s: float = DEFAULT_TIMESTEP_S,
    table_height_m: float = TABLE_HEIGHT_M,
) -> str:
    """MJCF text of the strike cell (module docstring): HP6 + striker, table, puck.

    Parameters
    ----------
    params : StrikeParams, optional
        Puck mass and radius, ``mu_k``, gravity, table extent (default :class:`StrikeParams`).
    puck_start_m : array_like, shape (2,), optional
        The puck's centre before the strike [m] (default the task's ``PUCK_START_M``).
    arm : HP6, optional
        Robot model with the striker as tool (default ``HP6(tool_offset=STRIKER_LENGTH_M)``).
    impact_dampratio_value : float
        ``solref[1]`` of the striker-puck pair (:func:`impact_dampratio` of the restitution).
    gains : ServoGains, optional
        Servo gains (default the arm model's 12 Hz gains).
    timestep_s : float
        Integration step [s]; the contact time constants must be >= 2 of them (MuJoCo would
        silently clamp them otherwise).
    table_height_m : float
        Height of the table top [m].

    Returns
    -------
    str
    """
    from .constants import PUCK_START_M
    from .task import STRIKER_LENGTH_M

    p = params or StrikeParams()
    if not isinstance(p, StrikeParams):
        raise ValidationError(f"params must be a StrikeParams, got {type(p).__name__}")
    arm = arm or HP6(tool_offset=STRIKER_LENGTH_M)
    puck = np.asarray(PUCK_START_M if puck_start_m is None else puck_start_m, dtype=float).reshape(2)
    if not np.all(np.isfinite(puck)):
        raise ValidationError("puck_start_m must be finite")
    dt = check_timestep_s(timestep_s)  # ms typed as s is named as such
    zeta = positive_float(impact_dampratio_value, "impact_dampratio_value", maximum=10.0)
    h = positive_float(table_height_m, "table_height_m", maximum=10.0)
    for tc, what in ((IMPACT_TIMECONST_S, "impact"), (TABLE_SOLREF[0], "table")):
        if tc < 2.0 * dt:
            raise ValidationError(f"timestep_s must be <= {tc / 2:g} s (half the {what} contact time constant)")
    (x0, x1), (y0, y1) = p.table_x_m or (TABLE_NEAR_EDGE_X_M, TABLE_NEAR_EDGE_X_M + TABLE_LENGTH_M), \
        p.table_y_m or (-TABLE_WIDTH_M / 2, TABLE_WIDTH_M / 2)
    cx, cy, hx, hy = 0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (x1 - x0), 0.5 * (y1 - y0)
    half_t = 0.5 * PUCK_THICKNESS_M
    rp = p.puck_radius_m
    no = 'contype="0" conaffinity="0"'
    world = (
        (f'<geom name="{TABLE_GEOM}" type="plane" pos="{fmt_vec((cx, cy, h))}" size="{fmt_vec((hx, hy, 0.05))}" '
         f'rgba="{_TABLE_RGBA}" {no}/>'),
        (f'<geom name="table_body" type="box" pos="{fmt_vec((cx, cy, h / 2 - 0.0005))}" '
         f'size="{fmt_vec((hx, hy, h / 2 - 0.0005))}" rgba="0.2 0.2 0.22 1" {no}/>'),
        '<light name="sun" pos="1.5 -1 4" dir="-0.2 0.15 -1" directional="true" diffuse="0.5 0.5 0.5"/>',
    )
    puck_xml = (
        f'    <body name="{PUCK_BODY}" pos="{fmt_vec((puck[0], puck[1], h + half_t))}">\n'
        f'      <freejoint name="{PUCK_JOINT}"/>\n'
        f'      <geom name="{PUCK_GEOM}" type="cylinder" size="{fmt_vec((rp, half_t))}" mass="{fmt_float(p.puck_mass_kg)}" '
        f'rgba="{_PUCK_RGBA}" {no}/>\n'
        "    </body>\n"
    )
    imp = fmt_vec(CONSTANT_SOLIMP)
    contact = (
        f'    <pair name="puck_table" geom1="{PUCK_GEOM}" geom2="{TABLE_GEOM}" condim="3" '
        f'friction="{fmt_vec((p.mu_k, p.mu_k, 0.0, 0.0, 0.0))}" solref="{fmt_vec(TABLE_SOLREF)}" solimp="{imp}"/>\n'
        f'    <pair name="striker_puck" geom1="{STRIKER_GEOM}" geom2="{PUCK_GEOM}" condim="1" '
        f'solref="{fmt_vec((IMPACT_TIMECONST_S, zeta))}" solimp="{imp}"/>\n'
    )
    floor = (f'<geom name="floor" type="plane" size="4 4 0.1" rgba="0.37 0.39 0.39 1" {no}/>',)
    scene = MjcfScene(
        model_name="hp6_strike_cell",
        option_attrs=' cone="elliptic" density="0" viscosity="0"',
        floor_xml=floor,
        world_xml=world,
        bodies_xml=puck_xml,
        contact_xml=contact,
    )
    return hp6_cell_mjcf(arm, tool=_striker_tool(arm), scene=scene, gains=gains, timestep_s=dt,
                         gravity_mps2=p.gravity_mps2)


# ----------------------------------------------------------------------------- restitution


def _import_mujoco() -> Any:
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - mujoco is a dependency of the engine extra
        raise ValidationError("the strike cell needs MuJoCo: pip install mujoco") from exc
    return mujoco


def _impact_probe_xml(dampratio: float, timestep_s: float, puck_radius_m: float, puck_mass_kg: float) -> str:
    # The calibration set-up: no gravity, the puck floating at mid-height towards a fixed
    # striker sphere, the same pair parameters and timestep as the cell.
    half_t = 0.5 * PUCK_THICKNESS_M
    gap = 0.002
    x = STRIKER_RADIUS_M + puck_radius_m + gap
    return f"""<mujoco model="impact_probe">
  <option timestep="{fmt_float(timestep_s)}" integrator="implicitfast" gravity="0 0 0" cone="elliptic"/>
  <worldbody>
    <geom name="{STRIKER_GEOM}" type="sphere" size="{fmt_float(STRIKER_RADIUS_M)}" contype="0" conaffinity="0"/>
    <body name="{PUCK_BODY}" pos="{fmt_float(x)} 0 0">
      <freejoint name="{PUCK_JOINT}"/>
      <geom name="{PUCK_GEOM}" type="cylinder" size="{fmt_vec((puck_radius_m, half_t))}" mass="{fmt_float(puck_mass_kg)}" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
  <contact>
    <pair geom1="{STRIKER_GEOM}" geom2="{PUCK_GEOM}" condim="1" solref="{fmt_vec((IMPACT_TIMECONST_S, dampratio))}" solimp="{fmt_vec(CONSTANT_SOLIMP)}"/>
  </contact>
</mujoco>
"""


def measure_restitution(dampratio: float, *, speed_mps: float = 1.0, timestep_s: float = IMPACT_TIMESTEP_S,
                        puck_radius_m: float | None = None, puck_mass_kg: float | None = None) -> float:
    """MuJoCo's coefficient of restitution of the striker-puck pair at a damping ratio.

    ``e = -v_after / v_before`` of the puck (floating, no gravity) bouncing off a fixed
    striker sphere with the cell's pair parameters (``solref = (IMPACT_TIMECONST_S,
    dampratio)``, constant impedance) and timestep, measured once the contact has ended.
    """
    mujoco = _import_mujoco()
    p = StrikeParams()
    rp = p.puck_radius_m if puck_radius_m is None else positive_float(puck_radius_m, "puck_radius_m")
    mp = p.puck_mass_kg if puck_mass_kg is None else positive_float(puck_mass_kg, "puck_mass_kg")
    v0 = positive_float(speed_mps, "speed_mps", maximum=100.0)
    model = mujoco.MjModel.from_xml_string(_impact_probe_xml(positive_float(dampratio, "dampratio", maximum=10.0),
                                                             positive_float(timestep_s, "timestep_s", maximum=0.01), rp, mp))
    data = mujoco.MjData(model)
    data.qvel[0] = -v0
    touched = False
    for _ in range(int(1.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
        if data.ncon:
            touched = True
        elif touched:
            return float(data.qvel[0] / v0)
    raise ValidationError("the impact probe did not separate")  # pragma: no cover - 1 s is ample


@lru_cache(maxsize=32)
def impact_dampratio(restitution: float, timestep_s: float = IMPACT_TIMESTEP_S,
                     puck_radius_m: float | None = None, puck_mass_kg: float | None = None) -> float:
    """The striker-puck ``solref`` damping ratio whose MuJoCo restitution is ``restitution``.

    Bisection on :func:`measure_restitution` (``e`` falls monotonically with the damping
    ratio) over ``[1e-4, 3]`` to ``|e - restitution| < 1e-4``.

    Raises
    ------
    ValidationError
        ``restitution`` outside what the contact can give at this timestep.
    """
    e = real_float(restitution, "restitution", minimum=0.0, maximum=1.0)
    lo, hi = 1e-4, 3.0
    e_lo, e_hi = (measure_restitution(z, timestep_s=timestep_s, puck_radius_m=puck_radius_m, puck_mass_kg=puck_mass_kg)
                  for z in (lo, hi))
    if not e_hi <= e <= e_lo:
        raise ValidationError(f"restitution {e:g} is outside what the MuJoCo contact gives at timestep_s={timestep_s:g} s "
                              f"([{e_hi:.3f}, {e_lo:.3f}])")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        e_mid = measure_restitution(mid, timestep_s=timestep_s, puck_radius_m=puck_radius_m, puck_mass_kg=puck_mass_kg)
        if abs(e_mid - e) < 1e-4:
            return mid
        lo, hi = (mid, hi) if e_mid > e else (lo, mid)
    return 0.5 * (lo + hi)  # pragma: no cover - converges in ~20 steps


# ----------------------------------------------------------------------------- the engine


@dataclass(frozen=True)
class StrikeRun:
    """One engine strike (:meth:`MujocoStrikeCell.strike`); NaN fields where it did not get that far.

    Attributes
    ----------
    ok : bool
        The strike has an outcome (``d_m``, ``phi_rad`` finite).
    reason : str
        "ok", or why there is no outcome.
    d_m, phi_rad : float
        The rest point's distance and bearing from the base axis [m], [rad].
    rest_point_m : ndarray, shape (2,)
        Where the puck's centre rests [m].
    contact_time_s : float
        First striker-puck contact [s] (motion time, 0 = start of the plan).
    tool_speed_mps, planned_tool_speed_mps : float
        Horizontal tool speed at the contact, measured (the servo's) and planned [m/s].
    tool_velocity_mps : ndarray, shape (3,)
        The measured tool velocity then [m/s].
    tracking_error_m : float
        ``|p_tool - p_plan|`` at the contact [m].
    puck_speed_mps : float
        The puck's horizontal speed when the first contact ends [m/s].
    separation_point_m, separation_velocity_mps : ndarray, shape (2,)
        The puck's centre [m] and horizontal velocity [m/s] then: the start of its free slide.
    effective_mass_kg : float
        The arm's effective mass along the line of centres at the contact [kg].
    n_contacts : int
        Separate striker-puck contact episodes (1: one hit).
    rest_time_s : float
        When the puck came to rest [s].
    max_tilt_deg : float
        Largest tilt of the puck's axis from the vertical during the run [deg].
    steps : int
        MuJoCo steps taken.
    wall_time_s : float
        Wall-clock time of the run [s].
    """

    ok: bool
    reason: str
    d_m: float = math.nan
    phi_rad: float = math.nan
    rest_point_m: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    contact_time_s: float = math.nan
    tool_speed_mps: float = math.nan
    planned_tool_speed_mps: float = math.nan
    tool_velocity_mps: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    tracking_error_m: float = math.nan
    puck_speed_mps: float = math.nan
    separation_point_m: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    separation_velocity_mps: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    effective_mass_kg: float = math.nan
    n_contacts: int = 0
    rest_time_s: float = math.nan
    max_tilt_deg: float = math.nan
    steps: int = 0
    wall_time_s: float = math.nan


def joint_space_inertia(mujoco: Any, model: Any, data: Any) -> np.ndarray:
    """The (nv, nv) joint-space inertia matrix of ``data``'s state (armature included).

    Older MuJoCo releases take ``mj_fullM(model, dst, data.qM)``; newer ones (4.2 here), whose
    ``MjData`` holds no ``qM``, take ``mj_fullM(model, data, dst)``: this calls the one the
    installed MuJoCo has.
    """
    full = np.zeros((model.nv, model.nv))
    if hasattr(data, "qM"):
        mujoco.mj_fullM(model, full, data.qM)
    else:
        mujoco.mj_fullM(model, data, full)
    return full


class _StrikeEngine:
    """A compiled strike cell for one (arm, physics, puck start): the MuJoCo model and its indices."""

    def __init__(self, task: StrikeTask, gains: ServoGains | None, timestep_s: float, impact_timestep_s: float) -> None:
        mujoco = self._mj = _import_mujoco()
        p = task.params
        self.dampratio = impact_dampratio(p.restitution, impact_timestep_s, p.puck_radius_m, p.puck_mass_kg)
        self.xml = strike_cell_mjcf(p, task.puck_m, task.arm, impact_dampratio_value=self.dampratio, gains=gains,
                                    timestep_s=timestep_s)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self.dt, self.dt_fine = timestep_s, impact_timestep_s
        m, obj = self.model, mujoco.mjtObj
        jids = [mujoco.mj_name2id(m, obj.mjOBJ_JOINT, n) for n in MJCF_JOINT_NAMES]
        if [int(m.jnt_qposadr[j]) for j in jids] != list(range(6)) or [int(m.jnt_dofadr[j]) for j in jids] != list(range(6)):
            raise ValidationError("the arm joints must be the first six qpos/qvel entries of the model")  # pragma: no cover
        pj = mujoco.mj_name2id(m, obj.mjOBJ_JOINT, PUCK_JOINT)
        self.pq, self.pd = int(m.jnt_qposadr[pj]), int(m.jnt_dofadr[pj])  # puck: pos (3) quat (4); lin (3) ang (3)
        self.tool = mujoco.mj_name2id(m, obj.mjOBJ_SITE, TOOL_SITE)
        self.pair = mujoco.mj_name2id(m, obj.mjOBJ_PAIR, "striker_puck")
        self.striker_geom = mujoco.mj_name2id(m, obj.mjOBJ_GEOM, STRIKER_GEOM)
        self.puck_geom = mujoco.mj_name2id(m, obj.mjOBJ_GEOM, PUCK_GEOM)
        self.puck_z0 = float(m.body(PUCK_BODY).pos[2])
        self.contact_distance_m = p.puck_radius_m + STRIKER_RADIUS_M
        self.table = (p.table_x_m, p.table_y_m) if p.has_table else None

    def _touching(self) -> bool:
        d = self.data
        if d.ncon == 0:
            return False
        g = d.contact.geom  # (ncon, 2)
        return bool(np.any(((g[:, 0] == self.striker_geom) & (g[:, 1] == self.puck_geom))
                           | ((g[:, 0] == self.puck_geom) & (g[:, 1] == self.striker_geom))))

    def _effective_mass(self, u: np.ndarray) -> float:
        """``1 / (u^T J M^-1 J^T u)`` for the tool site, arm dofs only (the puck is another tree)."""
        mujoco, m, d = self._mj, self.model, self.data
        jac = np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jac, None, self.tool)
        full = joint_space_inertia(mujoco, m, d)
        ja = jac[:, :6]  # (3, 6)
        lam_inv = ja @ np.linalg.solve(full[:6, :6], ja.T)  # (3, 3)
        return float(1.0 / (u @ lam_inv @ u))

    def run(self, t_plan: np.ndarray, q: np.ndarray, qdot: np.ndarray, pos_plan: np.ndarray, vel_plan: np.ndarray,
            puck_xy: np.ndarray, *, rest_speed_mps: float, rest_hold_s: float, max_time_s: float,
            max_tilt_deg: float) -> StrikeRun:
        """Servo the arm along ``q (T, 6), qdot (T, 6)`` sampled at ``t_plan (T,)``, the puck starting at ``puck_xy``."""
        mujoco, m, d = self._mj, self.model, self.data
        wall0 = time.perf_counter()
        mujoco.mj_resetData(m, d)
        d.qpos[:6] = q[0]
        d.qpos[self.pq:self.pq + 3] = (puck_xy[0], puck_xy[1], self.puck_z0)
        d.qpos[self.pq + 3:self.pq + 7] = (1.0, 0.0, 0.0, 0.0)
        d.ctrl[:6], d.ctrl[6:] = q[0], 0.0
        mujoco.mj_forward(m, d)
        t_end = float(t_plan[-1])
        period = float(t_plan[1] - t_plan[0])  # the plan's samples are uniform (a DMP roll-out)
        n_plan = len(t_plan)
        cos_tilt_min = math.cos(math.radians(max_tilt_deg))
        info: dict[str, Any] = {"n_contacts": 0}
        touching = False
        fine_until = -1.0
        rest_since = math.nan
        t, steps, min_cos = 0.0, 0, 1.0
        puck_body, gap_prev = self._puck_body, math.inf
        result_reason = ""
        while True:
            # controls at the start of the step: the plan interpolated linearly, the last pose held after it
            if t >= t_end:
                d.ctrl[:6], d.ctrl[6:] = q[-1], 0.0
            else:
                x = t / period
                k = min(int(x), n_plan - 2)
                f = x - k
                d.ctrl[:6] = q[k] + f * (q[k + 1] - q[k])
                d.ctrl[6:] = qdot[k] + f * (qdot[k + 1] - qdot[k])
            gap = float(np.hypot(*(d.xpos[puck_body][:2] - d.site_xpos[self.tool][:2]))) - self.contact_distance_m
            # closing speed from the last step; fine steps only while a contact may begin within
            # two coarse steps, so a striker trailing a slow puck does not force fine steps for long
            closing = max(0.0, (gap_prev - gap) / m.opt.timestep) if steps else 0.0
            gap_prev = gap
            fine = touching or t < fine_until or gap < min(IMPACT_GAP_M, 2.0 * closing * self.dt + 5e-4)
            m.opt.timestep = self.dt_fine if fine else self.dt
            mujoco.mj_step(m, d)
            steps += 1
            t = float(d.time)
            now = self._touching()
            if now and not touching:
                info["n_contacts"] += 1
                if info["n_contacts"] == 1:
                    mujoco.mj_forward(m, d)
                    tool_p = d.site_xpos[self.tool].copy()
                    jac = np.zeros((3, m.nv))
                    mujoco.mj_jacSite(m, d, jac, None, self.tool)
                    tool_v = jac[:, :6] @ d.qvel[:6]  # (3,)
                    pp = np.array([np.interp(t, t_plan, pos_plan[:, j]) for j in range(3)])
                    vp = np.array([np.interp(t, t_plan, vel_plan[:, j]) for j in range(3)])
                    u = np.append(d.xpos[puck_body][:2] - tool_p[:2], 0.0)
                    u /= np.linalg.norm(u)
                    info.update(contact_time_s=t, tool_speed_mps=float(np.hypot(*tool_v[:2])), tool_velocity_mps=tool_v,
                                planned_tool_speed_mps=float(np.hypot(*vp[:2])),
                                tracking_error_m=float(np.linalg.norm(tool_p - pp)),
                                effective_mass_kg=self._effective_mass(u))
            if touching and not now:
                fine_until = t + 0.002  # a little more fine stepping while the puck leaves
                if info["n_contacts"] == 1:
                    v_sep = d.qvel[self.pd:self.pd + 2].copy()
                    info.update(puck_speed_mps=float(np.hypot(*v_sep)), separation_velocity_mps=v_sep,
                                separation_point_m=d.qpos[self.pq:self.pq + 2].copy())
            touching = now
            quat = d.qpos[self.pq + 3:self.pq + 7]
            cos_tilt = 1.0 - 2.0 * (quat[1] ** 2 + quat[2] ** 2)  # z axis of the puck . world z
            min_cos = min(min_cos, cos_tilt)
            xy = d.qpos[self.pq:self.pq + 2]
            if not np.all(np.isfinite(d.qpos)):
                result_reason = "the simulation diverged"
                break
            if cos_tilt < cos_tilt_min:
                result_reason = f"the puck tipped over (axis {math.degrees(math.acos(max(-1.0, cos_tilt))):.0f} deg from vertical)"
                break
            if self.table is not None:
                (x0, x1), (y0, y1) = self.table
                if not (x0 <= xy[0] <= x1 and y0 <= xy[1] <= y1):
                    result_reason = "the puck left the table"
                    break
            if info["n_contacts"] and not touching:
                if float(np.hypot(*d.qvel[self.pd:self.pd + 2])) < rest_speed_mps:
                    rest_since = t if math.isnan(rest_since) else rest_since
                    if t - rest_since >= rest_hold_s and t > t_end:
                        break
                else:
                    rest_since = math.nan
            if t >= max_time_s:
                result_reason = ("the striker never touched the puck" if not info["n_contacts"]
                                 else f"the puck did not come to rest within {max_time_s:g} s")
                break
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, min_cos))))
        common = dict(steps=steps, wall_time_s=time.perf_counter() - wall0, max_tilt_deg=tilt, **info)
        if result_reason:
            return StrikeRun(False, result_reason, **common)
        rest = d.qpos[self.pq:self.pq + 2].copy()
        dist, phi = task_parameters(rest[None, :])
        return StrikeRun(True, "ok", d_m=float(dist[0]), phi_rad=float(phi[0]), rest_point_m=rest,
                         rest_time_s=float(rest_since), **common)

    @property
    def _puck_body(self) -> int:
        return int(self.model.body(PUCK_BODY).id)


class MujocoStrikeCell(Executor):
    """The strike in MuJoCo (module docstring) as an :class:`~dmpmanifold.core.executor.Executor`.

    Parameters
    ----------
    gains : ServoGains, optional
        Servo gains (default the arm model's 12 Hz gains).
    timestep_s : float
        Integration step outside the impact [s].
    impact_timestep_s : float
        Integration step around the impact [s].
    rest_speed_mps, rest_hold_s : float
        The puck rests once its horizontal speed has stayed below ``rest_speed_mps`` for
        ``rest_hold_s`` (and the arm's motion is over).
    max_time_s : float
        Give up (no outcome) after this much motion time [s].
    max_tilt_deg : float
        A puck whose axis tilts further from the vertical has tipped over (no outcome).
    puck_placement_sd_m : float
        Standard deviation of the puck's placement error per axis [m] (default 0: none), in
        :data:`PLAUSIBLE_PUCK_PLACEMENT_SD_M` ([0, 0.1] m).

    Examples
    --------
    >>> from dmpmanifold.core.executor import execute_table
    >>> table = execute_table(StrikeTask(), [[0.8, 10.0]], MujocoStrikeCell())  # doctest: +SKIP
    """

    name = "mujoco_strike_cell"

    def __init__(self, *, gains: ServoGains | None = None, timestep_s: float = DEFAULT_TIMESTEP_S,
                 impact_timestep_s: float = IMPACT_TIMESTEP_S, rest_speed_mps: float = 1e-3, rest_hold_s: float = 0.02,
                 max_time_s: float = 4.0, max_tilt_deg: float = 30.0, puck_placement_sd_m: float = 0.0) -> None:
        if gains is not None and not isinstance(gains, ServoGains):
            raise ValidationError(f"gains must be a ServoGains, got {type(gains).__name__}")
        self.gains = gains
        self.timestep_s = positive_float(check_timestep_s(timestep_s), "timestep_s", maximum=TABLE_SOLREF[0] / 2)
        self.impact_timestep_s = positive_float(impact_timestep_s, "impact_timestep_s", maximum=self.timestep_s)
        self.rest_speed_mps = positive_float(rest_speed_mps, "rest_speed_mps", maximum=1.0)
        self.rest_hold_s = real_float(rest_hold_s, "rest_hold_s", minimum=0.0, maximum=10.0)
        self.max_time_s = positive_float(max_time_s, "max_time_s", maximum=600.0)
        self.max_tilt_deg = positive_float(max_tilt_deg, "max_tilt_deg", maximum=90.0)
        self.puck_placement_sd_m = plausible_float(puck_placement_sd_m, "puck_placement_sd_m",
                                                   PLAUSIBLE_PUCK_PLACEMENT_SD_M)
        self._engines: dict[tuple, _StrikeEngine] = {}

    def engine(self, task: StrikeTask) -> _StrikeEngine:
        """The compiled cell for ``task``'s arm, physics and puck start (built once, then reused)."""
        key = (task.arm, task.params, task.puck_m.tobytes())
        eng = self._engines.get(key)
        if eng is None:
            eng = self._engines[key] = _StrikeEngine(task, self.gains, self.timestep_s, self.impact_timestep_s)
        return eng

    def strike(self, task: StrikeTask, meta_si: Any, *, rng: np.random.Generator | None = None) -> StrikeRun:
        """One strike of meta parameters ``(tau_s, psi_rad)`` (SI) on ``task`` (module docstring)."""
        if not isinstance(task, StrikeTask):
            raise ValidationError(f"task must be a StrikeTask, got {type(task).__name__}")
        row = meta_matrix(task, meta_si)
        if row.shape[0] != 1:
            raise ValidationError(f"strike takes one row of meta parameters, got {row.shape[0]}")
        wall0 = time.perf_counter()
        motion = task.rollout(row[0])
        rep = check_trajectory(motion.t, motion.position, task.orientation, arm=task.arm,
                               max_speed_ratio=task.max_speed_ratio, keep_trajectory=True)
        if not rep.ok:
            return StrikeRun(False, f"HP6: {rep.reason}", wall_time_s=time.perf_counter() - wall0)
        traj = rep.trajectory
        puck = task.puck_m.copy()
        if self.puck_placement_sd_m > 0:
            puck = puck + (rng or np.random.default_rng(0)).normal(0.0, self.puck_placement_sd_m, size=2)
        eng = self.engine(task)
        max_time = max(self.max_time_s, float(motion.t[-1]) + 0.1)
        return eng.run(traj.times, traj.q, traj.qdot, motion.position, motion.velocity, puck,
                       rest_speed_mps=self.rest_speed_mps, rest_hold_s=self.rest_hold_s, max_time_s=max_time,
                       max_tilt_deg=self.max_tilt_deg)

    def runs(self, task: Task, meta_si: Any, *, seed: int = 0) -> list[StrikeRun]:
        """:meth:`strike` of every row of ``meta_si`` ((n, 2), SI); row ``i`` draws from ``default_rng([seed, i])``.

        ``seed`` is a non-negative integer (a float, a bool or a string raises ``ValidationError``).
        """
        if not isinstance(task, StrikeTask):
            raise ValidationError(f"task must be a StrikeTask, got {type(task).__name__}")
        meta = meta_matrix(task, meta_si)  # refuses NaN / infinity and wrong shapes
        # int() made 1.5, True and "1" the seed 1, and abs() made -1 the seed 1: other seeds, the same strikes
        seed = check_seed(seed)
        return [self.strike(task, row, rng=np.random.default_rng([seed, i])) for i, row in enumerate(meta)]

    def execute(self, task: Task, meta_si: np.ndarray, *, seed: int = 0) -> np.ndarray:
        """``(d_m, phi_rad)`` (SI) of each row of ``meta_si`` ((n, 2), SI): (n, 2), NaN rows without an outcome."""
        return self.execute_with_reasons(task, meta_si, seed=seed)[0]

    def execute_with_reasons(self, task: Task, meta_si: np.ndarray, *,
                             seed: int = 0) -> tuple[np.ndarray, list[str]]:
        """:meth:`execute` and each strike's :attr:`StrikeRun.reason` (``""`` where it has an outcome)."""
        runs = self.runs(task, meta_si, seed=seed)
        out = np.array([[r.d_m, r.phi_rad] for r in runs], dtype=np.float64).reshape(len(runs), 2)  # (n, 2)
        return out, ["" if r.ok else r.reason for r in runs]

    def reason_class(self, reason: str) -> str:
        """A strike's reason as its class (``"the puck tipped over"``), without the run's numbers
        (the tilt, the HP6's joint and time); another reason as :meth:`Executor.reason_class`."""
        text = str(reason)
        for key, cls in _REASON_CLASSES:
            if text.startswith(key):
                return cls
        return super().reason_class(text)


# (how a StrikeRun.reason starts, its class), first match wins: the reasons MujocoStrikeCell.strike
# and _StrikeEngine.run give
_REASON_CLASSES: tuple[tuple[str, str], ...] = (
    ("HP6: ", "the arm cannot follow the strike"),
    ("the simulation diverged", "the simulation diverged"),
    ("the puck tipped over", "the puck tipped over"),
    ("the puck left the table", "the puck left the table"),
    ("the striker never touched the puck", "the striker never touched the puck"),
    ("the puck did not come to rest", "the puck did not come to rest"),
)
