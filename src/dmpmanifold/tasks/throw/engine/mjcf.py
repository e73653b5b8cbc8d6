"""MJCF of the throwing cell: the HP6 built from its DH table, the ball holder, ball, mat, camera.

Kinematic chain from the DH table
---------------------------------
Standard DH: ``T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` and joint ``i`` turns
about ``z_{i-1}``. Body ``link{i}`` (the link that joint ``i`` moves) therefore sits at DH
frame ``i-1`` and carries its hinge at the body origin about local ``z``; the *fixed* rest of
row ``i``, ``Rz(offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``, is the pose of ``link{i+1}`` in
``link{i}``: position ``Rz(offset_i) (a_i, 0, d_i)``, orientation ``Rz(offset_i) Rx(alpha_i)``.
So MuJoCo's ``qpos`` of the six hinges *is* the DH joint vector of :mod:`dmpmanifold.robots.hp6`
(the theta offsets, all 0 for the HP6, are folded into the child poses), ``link1`` stands at
``T_world_0 = Tz(base_height)``, and the flange (DH frame 6) is the body ``holder`` fixed to
``link6`` at row 6's transform. The tool site ``tool`` (the ball centre in the cup) lies
``tool_offset`` along the flange ``z``. ``mj_kinematics`` reproduces
:func:`~dmpmanifold.robots.hp6.forward_kinematics` to round-off (tested to 1e-9 m).

Masses and inertias (approximations)
------------------------------------
The HP6 weighs about 130 kg (spec sheet, from memory; not verified). We put 40 kg in the fixed
pedestal (it does not move, so it does not matter to the dynamics) and split the rest over the
moving links roughly by their size: S turret 35 kg, L upper arm 25 kg, U elbow housing 15 kg,
R forearm 10 kg, B wrist 4 kg, T flange 1.5 kg, plus 0.3 kg of ball holder (total 130.8 kg).
Each link is one or two solid cylinders along its capsules (see ``LINK_SEGMENTS``); its
``<inertial>`` (mass, centre of mass, full inertia tensor) is computed from those cylinders
with the parallel-axis theorem, so it is explicit in the MJCF rather than left to MuJoCo.
Gearbox/rotor inertia reflected to the joints is modelled by ``armature`` (``ARMATURE``;
guessed orders of magnitude, not data). The real controller compensates gravity; we model that
with ``gravcomp="1"`` on every arm body (the ball is not compensated: its weight loads the arm).

Servo (``ServoGains``)
----------------------
Per joint a ``<position>`` actuator (stiffness ``kp``, ``ctrl`` = planned angle, control range
= the joint range) and a ``<velocity>`` actuator (damping ``kv``, ``ctrl`` = planned joint
velocity): together the torque ``kp (q_des - q) + kv (qdot_des - qdot)``, a PD servo with
velocity feed-forward on top of the gravity compensation. The default gains put each joint's
closed loop at about 12 Hz, critically damped, for the joint-space inertia at a typical throw
pose: ``kp = I w^2``, ``kv = 2 I w`` with ``w = 2 pi 12 rad/s`` (``I`` from ``mj_fullM``,
armature included, rounded; test_engine checks the implied frequencies). That is a stiff but
not ideal servo, so the arm lags the plan by millimetres at throwing speed (measured and
reported by :mod:`.sim`), like a real one.

Ball, air and contacts
----------------------
* Ball: free body, sphere ``r = 0.026`` m, ``m = 0.09`` kg (uniform solid), in the red the
  vision code renders (``task.mat.BALL_BGR``).
* Air: ``<option density=1.204 viscosity=1.8e-5>``. The ball uses MuJoCo's ellipsoid fluid
  model (``fluidshape="ellipsoid"``), whose blunt drag is ``F = C_blunt rho A |v| v`` (no 1/2;
  measured: 0.503 rho A v^2 at ``C_blunt`` = 0.5) plus a Stokes term ``6 pi mu r v``. We set
  ``C_blunt = C_d / 2 = 0.235`` so the quadratic term is exactly ``0.5 rho C_d A v^2`` of
  :mod:`dmpmanifold.tasks.throw.flight`; the Stokes term adds 8.8e-6 N at 1 m/s, 1.5 % of the drag
  (which itself is ~0.1 % of the range): negligible. The default inertia-box model would give
  ``2 rho r_y r_z |v_x| v_x`` per axis on the equivalent inertia box (half-sides 0.775 r):
  1.2 rho r^2 v^2, 63 % more drag than C_d = 0.47 and direction dependent; not used for the ball.
  Magnus lift keeps MuJoCo's default (the ball leaves with the holder's few rad/s of spin: a
  force below 0.05 % of its weight).
* Soft, sticky ball (the paper's clay gel): contact ``solref = (0.005 s, 2.0)`` (time constant
  5 ms, damping ratio 2: over-damped, no bounce), ``solimp = (0.95, 0.99, 0.001)``, condim 6
  with sliding friction 1.5, torsional 0.02 m, rolling 0.02 m (a rolling-resistance torque of
  up to 0.02 m x the normal force, ~0.8 of what sliding friction could give at r = 26 mm), an
  elliptic friction cone with ``impratio = 10`` (less creep). The ball has ``priority="1"``,
  so its parameters govern its contacts. test_engine measures that it comes to rest within a
  few mm of its first contact.
* Collision bits: floor and ball are in group 1 (contype = conaffinity = 1); the holder's cradle
  is in group 2 only, so it never touches the ball (the weld holds the ball until the release,
  after it the ball must fly free of the decelerating cup); every other arm geom is visual only.

Holder
------
A shallow cup on the flange (body ``holder``, frame = DH frame 6, ``z`` = opening direction): a
stem, a base plate under the ball, four struts and an octagonal ring of capsules touching the
ball's lower half. The ball is held by the equality ``<weld name="hold" site1="ball_centre"
site2="tool">`` (stiff: ``solref = (0.002 s, 1)``), switched off at the release by
:mod:`.sim`.

Floor, mat, camera
------------------
A grey floor plane at ``z = 0`` (the only collision surface), the green mat of
:class:`dmpmanifold.tasks.throw.mat.MatLayout` (visual only, 0.4 mm proud) with its white
distance arcs and angle rays and black fiducial squares, in the colours the vision code uses.
The ``overhead`` camera hangs ``camera_height`` (3 m) above the mat centre looking straight
down, ``+x`` (away from the robot) up in the image, ``fovy`` = 40 deg (vertical field of view):
at 3 m that sees 2.18 m x 2.91 m of floor (800 x 600 px: 3.6 mm per pixel).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ...._validation import as_float_array, positive_float, positive_int
from ....errors import ValidationError
from ....robots.hp6 import DEFAULT_HP6, HP6, forward_kinematics
from ..constants import AIR_DENSITY_KGPM3, BALL_MASS_KG, BALL_RADIUS_M, GRAVITY_MPS2, SPHERE_DRAG_COEFFICIENT
from ..mat import BALL_BGR, FIDUCIAL_BGR, LINE_BGR, MAT_BGR, MatLayout
from ..vision.camera import OVERHEAD_FOVY_DEG, OVERHEAD_HEIGHT_M

__all__ = [
    "ARMATURE",
    "AIR_VISCOSITY_PAS",
    "BASE_MASS_KG",
    "BALL_CONTACT",
    "BallContact",
    "CAMERA_NAME",
    "HOLDER_MASS_KG",
    "LINK_MASSES_KG",
    "LINK_SEGMENTS",
    "MJCF_JOINT_NAMES",
    "ServoGains",
    "DEFAULT_GAINS",
    "hp6_mjcf",
    "link_inertial",
    "rotation_to_quat",
]

# Names the simulator looks up in the compiled model.
MJCF_JOINT_NAMES: tuple[str, ...] = ("joint_s", "joint_l", "joint_u", "joint_r", "joint_b", "joint_t")
CAMERA_NAME = "overhead"
TOOL_SITE = "tool"
FLANGE_SITE = "flange"
BALL_BODY = "ball"
BALL_GEOM = "ball"
BALL_SITE = "ball_centre"
BALL_JOINT = "ball_free"
HOLD_EQUALITY = "hold"
FLOOR_GEOM = "floor"

AIR_VISCOSITY_PAS: float = 1.8e-5
"""Dynamic viscosity of air at 20 degC [Pa s]."""

BASE_MASS_KG: float = 40.0
"""Fixed pedestal (not simulated: it does not move)."""

HOLDER_MASS_KG: float = 0.3
"""Ball holder (cup) on the flange."""

# (p0, p1, radius, mass) per cylinder, in the frame of body link{i} (after its hinge rotation),
# lengths in metres. Shapes follow the DH geometry: link i spans from its origin to the next
# joint at (a_i, 0, d_i); the S turret and the B wrist housing are cylinders about the joint axis.
LINK_SEGMENTS: dict[str, tuple[tuple[tuple[float, float, float], tuple[float, float, float], float, float], ...]] = {
    "link1": (((0.0, 0.0, -0.20), (0.0, 0.0, -0.02), 0.12, 25.0), ((0.0, 0.0, 0.0), ("a1", 0.0, 0.0), 0.09, 10.0)),
    "link2": (((0.0, 0.0, 0.0), ("a2", 0.0, 0.0), 0.075, 25.0),),
    "link3": (((0.0, 0.0, 0.0), ("a3", 0.0, 0.0), 0.08, 15.0),),
    "link4": (((0.0, 0.0, 0.0), (0.0, 0.0, "d4"), 0.06, 10.0),),
    "link5": (((0.0, 0.0, -0.05), (0.0, 0.0, 0.05), 0.05, 4.0),),
    "link6": (((0.0, 0.0, 0.0), (0.0, 0.0, "d6"), 0.04, 1.5),),
}
LINK_MASSES_KG: dict[str, float] = {k: sum(s[3] for s in v) for k, v in LINK_SEGMENTS.items()}
"""Moving-link masses [kg]: 35, 25, 15, 10, 4, 1.5 (approximations, see the module docstring)."""

ARMATURE: tuple[float, ...] = (1.0, 1.0, 0.5, 0.05, 0.05, 0.02)
"""Reflected rotor inertia per joint [kg m^2] (orders of magnitude for a 6 kg-payload arm)."""


@dataclass(frozen=True)
class ServoGains:
    """PD servo gains per joint (S, L, U, R, B, T).

    Attributes
    ----------
    kp : tuple of 6 float
        Position stiffness [N m / rad].
    kv : tuple of 6 float
        Velocity gain [N m s / rad] (acts on ``qdot_des - qdot``: velocity feed-forward).
    """

    kp: tuple[float, ...]
    kv: tuple[float, ...]

    def __post_init__(self) -> None:
        for name in ("kp", "kv"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != (6,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
                raise ValidationError(f"{name} must hold 6 finite gains >= 0, got {getattr(self, name)!r}")
            object.__setattr__(self, name, tuple(float(x) for x in arr))

    @classmethod
    def from_bandwidth(cls, inertia: Sequence[float], frequency_hz: float, damping_ratio: float = 1.0) -> "ServoGains":
        """``kp = I w^2``, ``kv = 2 zeta I w`` for joint inertias ``I`` [kg m^2] and ``w = 2 pi f``."""
        i = as_float_array(inertia, "inertia", ndim=1, last_dim=6)
        w = 2.0 * math.pi * positive_float(frequency_hz, "frequency_hz")
        z = positive_float(damping_ratio, "damping_ratio")
        return cls(tuple(i * w * w), tuple(2.0 * z * i * w))


# Joint-space inertia diag(M) (armature included) of this model at a mid-swing pose of the
# throws (ball at (0.55, 0, 0.7) m, throwing orientation), rounded [kg m^2]. Over the swing S
# ranges 3.5-6.4 and L 10-21 kg m^2 (L grows as the arm stretches), U/R/B/T hardly change.
_SERVO_INERTIA = (3.5, 11.6, 4.8, 0.080, 0.064, 0.021)
SERVO_FREQUENCY_HZ: float = 12.0
"""Closed-loop natural frequency the default gains are designed for [Hz]."""

DEFAULT_GAINS = ServoGains.from_bandwidth(_SERVO_INERTIA, SERVO_FREQUENCY_HZ, 1.0)
"""Critically damped PD at 12 Hz per joint (see the module docstring)."""


@dataclass(frozen=True)
class BallContact:
    """Contact parameters of the ball (MuJoCo units: solref (s, -), friction (-, m, m))."""

    solref: tuple[float, float] = (0.005, 2.0)
    solimp: tuple[float, float, float] = (0.95, 0.99, 0.001)
    friction: tuple[float, float, float] = (1.5, 0.02, 0.02)
    condim: int = 6


BALL_CONTACT = BallContact()
"""The soft, sticky clay-gel ball (module docstring)."""


# ----------------------------------------------------------------------------- geometry helpers


def _rot_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_to_quat(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` (MuJoCo order, ``w >= 0``) of a rotation matrix (3, 3)."""
    r = np.asarray(rotation, dtype=float)
    # Build from the largest of the four diagonal combinations: the others lose precision.
    tr = np.trace(r)
    cand = np.array([tr, r[0, 0], r[1, 1], r[2, 2]])
    k = int(np.argmax(cand))
    if k == 0:
        s = 2.0 * math.sqrt(max(1.0 + tr, 0.0))
        q = np.array([0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s])
    elif k == 1:
        s = 2.0 * math.sqrt(max(1.0 + r[0, 0] - r[1, 1] - r[2, 2], 0.0))
        q = np.array([(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s])
    elif k == 2:
        s = 2.0 * math.sqrt(max(1.0 - r[0, 0] + r[1, 1] - r[2, 2], 0.0))
        q = np.array([(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s])
    else:
        s = 2.0 * math.sqrt(max(1.0 - r[0, 0] - r[1, 1] + r[2, 2], 0.0))
        q = np.array([(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s])
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def _resolve(point: tuple, arm: HP6) -> np.ndarray:
    # Segment ends may name a DH length ("a2", "d4") so the links follow a modified arm.
    return np.array([getattr(arm, c) if isinstance(c, str) else float(c) for c in point])


def _cylinder_inertia(p0: np.ndarray, p1: np.ndarray, radius: float, mass: float) -> np.ndarray:
    """Inertia tensor (3, 3) of a solid cylinder about its own centre, axis p0 -> p1."""
    axis = p1 - p0
    length = float(np.linalg.norm(axis))
    u = axis / length
    i_axial = 0.5 * mass * radius**2
    i_perp = mass * (3.0 * radius**2 + length**2) / 12.0
    return i_perp * (np.eye(3) - np.outer(u, u)) + i_axial * np.outer(u, u)


def link_inertial(segments: Sequence[tuple], arm: HP6 | None = None) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass (3,) and inertia tensor (3, 3) about it of a link's cylinders.

    Parameters
    ----------
    segments : sequence of (p0, p1, radius, mass)
        Solid cylinders in the body frame [m, kg] (entries of :data:`LINK_SEGMENTS`).
    arm : HP6, optional
        Supplies DH lengths named in the segment ends.
    """
    arm = arm or DEFAULT_HP6
    ends = [(_resolve(p0, arm), _resolve(p1, arm), float(r), float(m)) for p0, p1, r, m in segments]
    mass = sum(m for *_, m in ends)
    com = sum(m * 0.5 * (a + b) for a, b, _, m in ends) / mass
    inertia = np.zeros((3, 3))
    for a, b, r, m in ends:
        d = 0.5 * (a + b) - com
        inertia += _cylinder_inertia(a, b, r, m) + m * (d @ d * np.eye(3) - np.outer(d, d))
    return mass, com, inertia


# ----------------------------------------------------------------------------- MJCF pieces


def _f(x: float) -> str:
    # 12 significant digits: the FK test compares to 1e-9 m, so the MJCF must not round more.
    return f"{x:.12g}"


def _vec(v: Sequence[float]) -> str:
    return " ".join(_f(float(x)) for x in v)


def _inertial_xml(segments: Sequence[tuple], arm: HP6) -> str:
    mass, com, i = link_inertial(segments, arm)
    full = (i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2])
    return f'<inertial pos="{_vec(com)}" mass="{_f(mass)}" fullinertia="{_vec(full)}"/>'


_ARM_RGBA = "0.58 0.66 0.80 1"  # light blue-grey: far from the detector's red band
_HOLDER_RGBA = "0.22 0.22 0.24 1"


def _link_geoms(name: str, arm: HP6) -> list[str]:
    out = []
    for k, (p0, p1, r, _m) in enumerate(LINK_SEGMENTS[name]):
        a, b = _resolve(p0, arm), _resolve(p1, arm)
        if np.linalg.norm(b - a) < 1e-6:
            continue
        out.append(
            f'<geom name="{name}_g{k}" type="capsule" fromto="{_vec(a)} {_vec(b)}" size="{_f(r)}" '
            f'rgba="{_ARM_RGBA}" contype="0" conaffinity="0" mass="0"/>'
        )
    return out


def _holder_xml(arm: HP6, tool_offset: float) -> list[str]:
    """Geoms of the cup in the flange frame (z = opening direction), and the tool/flange sites."""
    rb = BALL_RADIUS_M
    bottom = tool_offset - rb  # ball's lowest point on the cup axis
    g = []
    attrs = f'rgba="{_HOLDER_RGBA}" contype="2" conaffinity="2" mass="0"'
    stem_top = max(bottom - 0.006, 0.004)
    g.append(f'<geom name="holder_stem" type="cylinder" fromto="0 0 0 0 0 {_f(stem_top)}" size="0.02" {attrs}/>')
    g.append(
        f'<geom name="holder_plate" type="cylinder" fromto="0 0 {_f(stem_top)} 0 0 {_f(bottom)}" '
        f'size="{_f(1.3 * rb)}" {attrs}/>'
    )
    # Octagonal ring touching the ball 14 mm below its centre; its edges are tangent circles.
    ring_z = tool_offset - 0.54 * rb
    cap_r = 0.004
    touch = math.sqrt(rb**2 - (tool_offset - ring_z) ** 2) + cap_r  # edge midpoints' radius
    vert = touch / math.cos(math.pi / 8)
    pts = [(vert * math.cos(k * math.pi / 4 + math.pi / 8), vert * math.sin(k * math.pi / 4 + math.pi / 8)) for k in range(8)]
    for k in range(8):
        (x0, y0), (x1, y1) = pts[k], pts[(k + 1) % 8]
        g.append(
            f'<geom name="holder_ring{k}" type="capsule" fromto="{_vec((x0, y0, ring_z))} {_vec((x1, y1, ring_z))}" '
            f'size="{_f(cap_r)}" {attrs}/>'
        )
    for k in range(0, 8, 2):
        x, y = pts[k]
        g.append(
            f'<geom name="holder_strut{k // 2}" type="capsule" fromto="{_vec((x, y, bottom - 0.003))} '
            f'{_vec((x, y, ring_z))}" size="0.003" {attrs}/>'
        )
    g.append(f'<site name="{FLANGE_SITE}" pos="0 0 0" size="0.005" rgba="0 0 1 0"/>')
    g.append(f'<site name="{TOOL_SITE}" pos="0 0 {_f(tool_offset)}" size="0.005" rgba="0 1 0 0"/>')
    return g


def _chain_xml(arm: HP6, gains: ServoGains) -> tuple[str, str]:
    """Nested bodies link1..link6 + holder, and the actuator block."""
    dh = arm.dh_table  # (6, 4): theta offset, d, a, alpha
    lo, hi = arm.dh_lower_limits, arm.dh_upper_limits
    # Pose of link{i+1} in link{i}: the fixed part of DH row i (0-based), offset folded in.
    child_pos, child_quat = [], []
    for off, d, a, alpha in dh:
        rz = _rot_z(off)
        child_pos.append(rz @ np.array([a, 0.0, d]))
        child_quat.append(rotation_to_quat(rz @ _rot_x(alpha)))

    opening: list[str] = []
    closing: list[str] = []
    indent = "    "
    for i in range(6):
        name = f"link{i + 1}"
        if i == 0:
            pos, quat = np.array([0.0, 0.0, arm.base_height]), np.array([1.0, 0.0, 0.0, 0.0])
        else:
            pos, quat = child_pos[i - 1], child_quat[i - 1]
        pad = indent * (i + 2)
        opening.append(f'{pad}<body name="{name}" pos="{_vec(pos)}" quat="{_vec(quat)}" gravcomp="1">')
        opening.append(
            f'{pad}  <joint name="{MJCF_JOINT_NAMES[i]}" type="hinge" axis="0 0 1" limited="true" '
            f'range="{_f(lo[i])} {_f(hi[i])}" armature="{_f(ARMATURE[i])}"/>'
        )
        opening.append(f"{pad}  {_inertial_xml(LINK_SEGMENTS[name], arm)}")
        opening.extend(f"{pad}  {g}" for g in _link_geoms(name, arm))
        closing.insert(0, f"{pad}</body>")
    pad = indent * 8
    hold_inertial = _inertial_xml(
        [((0.0, 0.0, 0.0), (0.0, 0.0, max(arm.tool_offset - BALL_RADIUS_M, 0.01)), 0.03, HOLDER_MASS_KG)], arm
    )
    holder = [f'{pad}<body name="holder" pos="{_vec(child_pos[5])}" quat="{_vec(child_quat[5])}" gravcomp="1">']
    holder.append(f"{pad}  {hold_inertial}")
    holder.extend(f"{pad}  {g}" for g in _holder_xml(arm, arm.tool_offset))
    holder.append(f"{pad}</body>")
    bodies = "\n".join(opening + holder + closing)

    acts = []
    for i, jn in enumerate(MJCF_JOINT_NAMES):
        acts.append(
            f'    <position name="pos_{jn[-1]}" joint="{jn}" kp="{_f(gains.kp[i])}" ctrllimited="true" '
            f'ctrlrange="{_f(lo[i])} {_f(hi[i])}"/>'
        )
    for i, jn in enumerate(MJCF_JOINT_NAMES):
        acts.append(f'    <velocity name="vel_{jn[-1]}" joint="{jn}" kv="{_f(gains.kv[i])}"/>')
    return bodies, "\n".join(acts)


def _mat_xml() -> list[str]:
    """Visual-only mat geoms (the throwing cell's mat layout and colours, as the vision code draws them)."""

    def rgba(bgr: tuple[float, float, float]) -> str:
        b, g, r = (c / 255.0 for c in bgr)
        return f"{r:.3f} {g:.3f} {b:.3f} 1"

    mat = MatLayout()
    (x0, x1), (y0, y1) = mat.x_range_m, mat.y_range_m
    cx, cy = mat.centre_xy_m
    t = 0.0002  # half-thickness of each printed layer; marks stacked above the mat, never z-fighting
    vis = 'contype="0" conaffinity="0" mass="0"'
    out = [
        f'<geom name="mat" type="box" pos="{_vec((cx, cy, t))}" size="{_vec((0.5 * (x1 - x0), 0.5 * (y1 - y0), t))}" '
        f'rgba="{rgba(MAT_BGR)}" {vis}/>'
    ]

    def inside(p: np.ndarray) -> bool:
        return x0 <= p[0] <= x1 and y0 <= p[1] <= y1

    segments: list[tuple[np.ndarray, np.ndarray]] = []
    for r in mat.arc_radii_m:
        # chords <= 6 cm (sagitta < 0.8 mm at r = 0.6 m); only the parts inside the mat
        n = max(8, int(math.ceil(math.pi * r / 0.06)))
        ang = np.linspace(-math.pi / 2, math.pi / 2, n + 1)
        pts = np.column_stack([r * np.cos(ang), r * np.sin(ang)])
        segments.extend((a, b) for a, b in zip(pts[:-1], pts[1:]) if inside(a) and inside(b))
    for a in mat.ray_angles_rad:
        d = np.array([math.cos(a), math.sin(a)])
        # from 0.4 m out to the mat edge
        s_max = min(
            (x1 / d[0]) if d[0] > 1e-9 else np.inf,
            (y1 / d[1]) if d[1] > 1e-9 else ((y0 / d[1]) if d[1] < -1e-9 else np.inf),
        )
        s_min = max(0.4, (x0 / d[0]) if d[0] > 1e-9 else 0.4)
        if s_max > s_min:
            segments.append((s_min * d, s_max * d))
    hw = 0.5 * mat.line_width_m
    for k, (a, b) in enumerate(segments):
        mid, length = 0.5 * (a + b), float(np.linalg.norm(b - a))
        yaw = math.atan2(b[1] - a[1], b[0] - a[0])
        out.append(
            f'<geom name="mark{k}" type="box" pos="{_vec((mid[0], mid[1], 3 * t))}" '
            f'size="{_vec((0.5 * length + hw, hw, t))}" euler="0 0 {_f(yaw)}" rgba="{rgba(LINE_BGR)}" {vis}/>'
        )
    s = 0.5 * mat.fiducial_size_m
    for k, (fx, fy) in enumerate(mat.fiducial_array_m()):
        out.append(
            f'<geom name="fiducial{k}" type="box" pos="{_vec((fx, fy, 5 * t))}" size="{_vec((s, s, t))}" '
            f'rgba="{rgba(FIDUCIAL_BGR)}" {vis}/>'
        )
    return out


def hp6_mjcf(
    arm: HP6 | None = None,
    *,
    with_camera: bool = True,
    mat: bool = True,
    gains: ServoGains | None = None,
    timestep_s: float = 0.001,
    camera_height_m: float = OVERHEAD_HEIGHT_M,
    camera_fovy_deg: float = OVERHEAD_FOVY_DEG,
    camera_target_xy_m: tuple[float, float] | None = None,
    offscreen_size_px: tuple[int, int] = (1280, 960),
    contact: BallContact = BALL_CONTACT,
) -> str:
    """MJCF text of the throwing cell built from the arm's DH table (see the module docstring).

    Parameters
    ----------
    arm : HP6, optional
        Robot model (DH lengths, base height, tool offset, joint limits); default
        :data:`~dmpmanifold.robots.hp6.DEFAULT_HP6`.
    with_camera : bool
        Add the fixed ``overhead`` camera and lights for rendering.
    mat : bool
        Add the printed mat (visual geoms only; the floor plane is always there).
    gains : ServoGains, optional
        Servo gains (default :data:`DEFAULT_GAINS`).
    timestep_s : float
        Integration step [s] (``implicitfast`` integrator).
    camera_height_m, camera_fovy_deg : float
        Overhead camera height above the floor [m] and vertical field of view [deg].
    camera_target_xy_m : (float, float), optional
        Floor point straight below the camera (default: the mat centre, (1.25, 0) m).
    offscreen_size_px : (int, int)
        Largest (width, height) an off-screen renderer of this model may use.
    contact : BallContact
        The ball's contact parameters.

    Returns
    -------
    str
        The MJCF document; ``mujoco.MjModel.from_xml_string`` compiles it.
    """
    arm = arm or DEFAULT_HP6
    if not isinstance(arm, HP6):
        raise ValidationError(f"arm must be an HP6 instance, got {type(arm).__name__}")
    gains = gains or DEFAULT_GAINS
    dt = positive_float(timestep_s, "timestep_s")
    hz = positive_float(camera_height_m, "camera_height_m")
    fovy = positive_float(camera_fovy_deg, "camera_fovy_deg")
    if fovy >= 180.0:
        raise ValidationError(f"camera_fovy_deg must be < 180, got {fovy}")
    ow, oh = (positive_int(v, "offscreen_size_px") for v in offscreen_size_px)
    if contact.solref[0] < 2.0 * dt:
        # MuJoCo clamps time constants below 2 dt, which would silently stiffen the ball
        raise ValidationError(f"contact.solref time constant must be >= 2 timestep_s = {2 * dt} s")

    bodies, actuators = _chain_xml(arm, gains)
    rb, mb = BALL_RADIUS_M, BALL_MASS_KG
    ball_rgba = " ".join(f"{c / 255.0:.3f}" for c in BALL_BGR[::-1]) + " 1"  # the vision code's red
    # Ball at the tool site of the reference pose (q = 0), oriented like the tool: the weld is
    # then satisfied at qpos0, and a model loaded elsewhere starts with the ball in its cup.
    tool0 = forward_kinematics(np.zeros(6), arm=arm)
    ball_pos, ball_quat = tool0[:3, 3], rotation_to_quat(tool0[:3, :3])
    blunt = 0.5 * SPHERE_DRAG_COEFFICIENT  # MuJoCo's blunt drag has no factor 1/2
    sr, si, fr = contact.solref, contact.solimp, contact.friction
    world: list[str] = [
        f'<geom name="{FLOOR_GEOM}" type="plane" size="6 6 0.1" rgba="0.37 0.39 0.39 1" contype="1" conaffinity="1"/>',
        '<geom name="pedestal" type="cylinder" fromto="0 0 0 0 0 %s" size="0.13" rgba="%s" contype="0" conaffinity="0"/>'
        % (_f(max(arm.base_height - 0.2, 0.01)), _ARM_RGBA),
    ]
    if mat:
        world.extend(_mat_xml())
    if camera_target_xy_m is None:
        cx, cy = MatLayout().centre_xy_m
    else:
        cx, cy = (float(v) for v in as_float_array(camera_target_xy_m, "camera_target_xy_m", ndim=1, last_dim=2))
    if with_camera:
        world.append(
            f'<light name="sun" pos="{_vec((cx + 1.0, cy - 0.6, 4.0))}" dir="-0.25 0.15 -1" directional="true" '
            'diffuse="0.5 0.5 0.5" castshadow="true"/>'
        )
        # xyaxes: image right = -y, image up = +x (far end of the mat at the top of the image)
        world.append(f'<camera name="{CAMERA_NAME}" pos="{_vec((cx, cy, hz))}" xyaxes="0 -1 0 1 0 0" fovy="{_f(fovy)}"/>')
    world_xml = "\n    ".join(world)
    return f"""<mujoco model="hp6_throwing_cell">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_f(dt)}" integrator="implicitfast" gravity="0 0 {_f(-GRAVITY_MPS2)}"
          density="{_f(AIR_DENSITY_KGPM3)}" viscosity="{_f(AIR_VISCOSITY_PAS)}" cone="elliptic" impratio="10"/>
  <visual>
    <global offwidth="{ow}" offheight="{oh}"/>
    <quality offsamples="8" shadowsize="2048"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.35 0.35 0.35" specular="0.05 0.05 0.05"/>
  </visual>
  <worldbody>
    {world_xml}
{bodies}
    <body name="{BALL_BODY}" pos="{_vec(ball_pos)}" quat="{_vec(ball_quat)}">
      <freejoint name="{BALL_JOINT}"/>
      <geom name="{BALL_GEOM}" type="sphere" size="{_f(rb)}" mass="{_f(mb)}" rgba="{ball_rgba}"
            contype="1" conaffinity="1" priority="1" condim="{contact.condim}" friction="{_vec(fr)}"
            solref="{_vec(sr)}" solimp="{_vec(si)}"
            fluidshape="ellipsoid" fluidcoef="{_f(blunt)} 0.25 1.5 1.0 1.0"/>
      <site name="{BALL_SITE}" pos="0 0 0" size="0.004" rgba="1 1 1 0"/>
    </body>
  </worldbody>
  <equality>
    <weld name="{HOLD_EQUALITY}" site1="{BALL_SITE}" site2="{TOOL_SITE}" solref="0.002 1"/>
  </equality>
  <actuator>
{actuators}
  </actuator>
</mujoco>
"""
