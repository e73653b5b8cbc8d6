"""A generic MuJoCo model (MJCF) of the HP6: the DH chain, link inertias, servos; tool and scene passed in.

It knows no task. A task's cell fixes its tool to the flange (:class:`FlangeTool`: the throw's
ball holder, the strike's striker) and adds its scene (:class:`MjcfScene`: the throw's ball,
mat and camera; the strike's table and puck); :func:`hp6_cell_mjcf` assembles the document.
The text is generated, never parsed, so a cell's MJCF is reproducible to the byte. MuJoCo is
not imported here: this module writes text.

Kinematic chain from the DH table
---------------------------------
Standard DH: ``T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` and joint ``i`` turns
about ``z_{i-1}``. Body ``link{i}`` (the link that joint ``i`` moves) therefore sits at DH
frame ``i-1`` and carries its hinge at the body origin about local ``z``; the *fixed* rest of
row ``i``, ``Rz(offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``, is the pose of ``link{i+1}`` in
``link{i}``: position ``Rz(offset_i) (a_i, 0, d_i)``, orientation ``Rz(offset_i) Rx(alpha_i)``.
So MuJoCo's ``qpos`` of the six hinges *is* the DH joint vector of :mod:`dmpmanifold.robots.hp6`
(the theta offsets, all 0 for the HP6, are folded into the child poses), ``link1`` stands at
``T_world_0 = Tz(base_height)``, and the flange (DH frame 6) is the tool body fixed to
``link6`` at row 6's transform. :func:`tool_sites_xml` puts the sites ``flange`` and ``tool``
(``tool_offset`` along the flange ``z``) in it; ``mj_kinematics`` then reproduces
:func:`~dmpmanifold.robots.hp6.forward_kinematics` to round-off (tested to 1e-9 m).

Masses and inertias (approximations)
------------------------------------
The HP6 weighs about 130 kg (spec sheet, from memory; not verified). We put 40 kg in the fixed
pedestal (it does not move, so it does not matter to the dynamics) and split the rest over the
moving links roughly by their size: S turret 35 kg, L upper arm 25 kg, U elbow housing 15 kg,
R forearm 10 kg, B wrist 4 kg, T flange 1.5 kg; the tool adds its own. Each link is one or two
solid cylinders along its capsules (``LINK_SEGMENTS``); its ``<inertial>`` (mass, centre of
mass, full inertia tensor) is computed from those cylinders with the parallel-axis theorem, so
it is explicit in the MJCF rather than left to MuJoCo. Gearbox/rotor inertia reflected to the
joints is modelled by ``armature`` (``ARMATURE``; guessed orders of magnitude, not data). The
real controller compensates gravity; we model that with ``gravcomp="1"`` on every arm body and
the tool.

Servo (``ServoGains``)
----------------------
Per joint a ``<position>`` actuator (stiffness ``kp``, ``ctrl`` = planned angle, control range
= the joint range) and a ``<velocity>`` actuator (damping ``kv``, ``ctrl`` = planned joint
velocity): together the torque ``kp (q_des - q) + kv (qdot_des - qdot)``, a PD servo with
velocity feed-forward on top of the gravity compensation. Actuators ``0..5`` are the position
servos S..T, ``6..11`` the velocity ones. The default gains put each joint's closed loop at
about 12 Hz, critically damped, for the joint-space inertia at a typical throw pose (with the
ball holder and ball): ``kp = I w^2``, ``kv = 2 I w`` with ``w = 2 pi 12 rad/s`` (``I`` from
``mj_fullM``, armature included, rounded; test_engine checks the implied frequencies).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validation import PlausibleRange, as_float_array, plausible_float, positive_float
from ..errors import ValidationError
from .hp6 import DEFAULT_HP6, HP6, check_arm

__all__ = [
    "ARMATURE",
    "ARM_RGBA",
    "BASE_MASS_KG",
    "DEFAULT_GAINS",
    "FLANGE_SITE",
    "FlangeTool",
    "LINK_MASSES_KG",
    "LINK_SEGMENTS",
    "MJCF_JOINT_NAMES",
    "MjcfScene",
    "SERVO_FREQUENCY_HZ",
    "STANDARD_GRAVITY_MPS2",
    "ServoGains",
    "TIMESTEP_RANGE_S",
    "TOOL_SITE",
    "arm_chain_xml",
    "check_gains",
    "check_timestep_s",
    "fmt_float",
    "fmt_vec",
    "hp6_cell_mjcf",
    "inertial_xml",
    "link_inertial",
    "pedestal_xml",
    "rotation_to_quat",
    "tool_sites_xml",
]

TIMESTEP_RANGE_S = PlausibleRange(1e-5, 0.01, "s", hint="ms")
"""MuJoCo step of a cell [s]: a contact needs two steps per time constant (the throw's ball
5 ms, its holder 2 ms; the strike's table 4 ms), so a step above 10 ms leaves none, and below
10 us a motion of a few seconds is 100 000s of steps. A value outside is a unit slip (ms typed
as s) or a mistake: ``timestep_s=1`` was refused in a contact's words ("contact.solref time
constant must be >= 2 timestep_s = 2 s")."""


def check_timestep_s(timestep_s: Any, name: str = "timestep_s") -> float:
    """``timestep_s`` as a float > 0 in :data:`TIMESTEP_RANGE_S`, or a ValidationError naming it
    (with what it is in s if it reads as ms)."""
    return plausible_float(positive_float(timestep_s, name), name, TIMESTEP_RANGE_S)


# Names a simulator looks up in the compiled model.
MJCF_JOINT_NAMES: tuple[str, ...] = ("joint_s", "joint_l", "joint_u", "joint_r", "joint_b", "joint_t")
TOOL_SITE = "tool"
FLANGE_SITE = "flange"

STANDARD_GRAVITY_MPS2: float = 9.80665
"""Standard gravity [m/s^2] (the cells pass their task's value)."""

BASE_MASS_KG: float = 40.0
"""Fixed pedestal (not simulated: it does not move)."""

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

ARM_RGBA = "0.58 0.66 0.80 1"
"""Colour of the arm's geoms (light blue-grey: far from the throw's detector's red band)."""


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
    def from_bandwidth(cls, inertia: Sequence[float], frequency_hz: float, damping_ratio: float = 1.0) -> ServoGains:
        """``kp = I w^2``, ``kv = 2 zeta I w`` for joint inertias ``I`` [kg m^2] and ``w = 2 pi f``."""
        i = as_float_array(inertia, "inertia", ndim=1, last_dim=6)
        w = 2.0 * math.pi * positive_float(frequency_hz, "frequency_hz")
        z = positive_float(damping_ratio, "damping_ratio")
        return cls(tuple(i * w * w), tuple(2.0 * z * i * w))


def check_gains(gains: Any) -> ServoGains | None:
    """``gains`` as given (a :class:`ServoGains`, or None for :data:`DEFAULT_GAINS`), or a
    ValidationError naming it.

    The one check of the option, for the MJCF builders here and the throw's engine (which
    checks it before any throw): a list failed in the engine cache as "unhashable type" after
    the workers had started, and a falsy value (0, ``""``) was taken for the default gains.
    """
    if gains is not None and not isinstance(gains, ServoGains):
        raise ValidationError(f"gains must be a ServoGains, got {type(gains).__name__}")
    return gains


# Joint-space inertia diag(M) (armature included) of the throwing cell at a mid-swing pose of
# the throws (ball at (0.55, 0, 0.7) m, throwing orientation), rounded [kg m^2]. Over the swing
# S ranges 3.5-6.4 and L 10-21 kg m^2 (L grows as the arm stretches), U/R/B/T hardly change.
_SERVO_INERTIA = (3.5, 11.6, 4.8, 0.080, 0.064, 0.021)
SERVO_FREQUENCY_HZ: float = 12.0
"""Closed-loop natural frequency the default gains are designed for [Hz]."""

DEFAULT_GAINS = ServoGains.from_bandwidth(_SERVO_INERTIA, SERVO_FREQUENCY_HZ, 1.0)
"""Critically damped PD at 12 Hz per joint (see the module docstring)."""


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

    ``I = sum_k [I_k + m_k (|d_k|^2 E - d_k d_k^T)]`` with ``d_k`` from the centre of mass to
    cylinder ``k``'s centre (parallel-axis theorem).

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


def fmt_float(x: float) -> str:
    """A number as the MJCF writes it: 12 significant digits.

    The FK test compares to 1e-9 m, so the MJCF must not round more.
    """
    return f"{x:.12g}"


def fmt_vec(v: Sequence[float]) -> str:
    """Numbers separated by spaces, each as :func:`fmt_float`."""
    return " ".join(fmt_float(float(x)) for x in v)


_f, _vec = fmt_float, fmt_vec


def inertial_xml(segments: Sequence[tuple], arm: HP6 | None = None) -> str:
    """``<inertial>`` of solid cylinders (``(p0, p1, radius, mass)``, see :func:`link_inertial`)."""
    mass, com, i = link_inertial(segments, arm)
    full = (i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2])
    return f'<inertial pos="{_vec(com)}" mass="{_f(mass)}" fullinertia="{_vec(full)}"/>'


def tool_sites_xml(tool_offset_m: float) -> list[str]:
    """The ``flange`` site (DH frame 6) and the ``tool`` site ``tool_offset_m`` along its ``z``.

    Lines for :attr:`FlangeTool.xml`: a cell's simulator reads the tool point off ``tool``.
    """
    return [
        f'<site name="{FLANGE_SITE}" pos="0 0 0" size="0.005" rgba="0 0 1 0"/>',
        f'<site name="{TOOL_SITE}" pos="0 0 {_f(tool_offset_m)}" size="0.005" rgba="0 1 0 0"/>',
    ]


def pedestal_xml(arm: HP6 | None = None) -> str:
    """The fixed pedestal under the S turret (visual only: it does not move)."""
    arm = arm or DEFAULT_HP6
    top = _f(max(arm.base_height - 0.2, 0.01))
    return f'<geom name="pedestal" type="cylinder" fromto="0 0 0 0 0 {top}" size="0.13" rgba="{ARM_RGBA}" contype="0" conaffinity="0"/>'


@dataclass(frozen=True)
class FlangeTool:
    """What a cell fixes to the flange: a body at DH frame 6 (``z`` = flange normal).

    Attributes
    ----------
    name : str
        Body name.
    inertial_segments : tuple of (p0, p1, radius, mass)
        Solid cylinders of the tool in the flange frame [m, kg] (:func:`link_inertial`); empty
        for a massless tool (no ``<inertial>``: the body then needs no mass, it is welded).
    xml : tuple of str
        Its geoms and sites, one element per line, in the flange frame; include
        :func:`tool_sites_xml` for the ``flange`` and ``tool`` sites.
    """

    name: str = "tool_body"
    inertial_segments: tuple = ()
    xml: tuple[str, ...] = ()


@dataclass(frozen=True)
class MjcfScene:
    """What a cell adds around the arm; every field is MJCF text written verbatim.

    Attributes
    ----------
    model_name : str
        ``<mujoco model=...>``.
    option_attrs : str
        Extra attributes of ``<option>`` after ``timestep``, ``integrator`` and ``gravity``
        (start it with white space).
    visual_xml : str
        A ``<visual>`` block (indented two spaces, ending in a newline), or "".
    floor_xml : tuple of str
        World elements before the pedestal (the floor), one per line.
    world_xml : tuple of str
        World elements after the pedestal (tables, lights, cameras), one per line.
    bodies_xml : str
        Bodies after the arm (free objects), indented four spaces, ending in a newline.
    equality_xml : str
        Contents of ``<equality>`` (indented four spaces, ending in a newline), or "".
    contact_xml : str
        Contents of ``<contact>`` (explicit pairs, excludes), or "".
    """

    model_name: str = "hp6"
    option_attrs: str = ""
    visual_xml: str = ""
    floor_xml: tuple[str, ...] = ()
    world_xml: tuple[str, ...] = ()
    bodies_xml: str = ""
    equality_xml: str = ""
    contact_xml: str = ""


def _link_geoms(name: str, arm: HP6) -> list[str]:
    out = []
    for k, (p0, p1, r, _m) in enumerate(LINK_SEGMENTS[name]):
        a, b = _resolve(p0, arm), _resolve(p1, arm)
        if np.linalg.norm(b - a) < 1e-6:
            continue
        out.append(
            f'<geom name="{name}_g{k}" type="capsule" fromto="{_vec(a)} {_vec(b)}" size="{_f(r)}" '
            f'rgba="{ARM_RGBA}" contype="0" conaffinity="0" mass="0"/>'
        )
    return out


def arm_chain_xml(arm: HP6 | None = None, gains: ServoGains | None = None, tool: FlangeTool | None = None) -> tuple[str, str]:
    """Nested bodies ``link1..link6`` + the tool body, and the actuator block (module docstring).

    Parameters
    ----------
    arm : HP6, optional
        DH lengths, base height, joint limits (default :data:`~dmpmanifold.robots.hp6.DEFAULT_HP6`).
    gains : ServoGains, optional
        Default :data:`DEFAULT_GAINS`.
    tool : FlangeTool, optional
        Default: a massless body with the ``flange`` and ``tool`` sites.

    Returns
    -------
    bodies, actuators : str
        The body tree (indented for a ``<worldbody>`` child) and the twelve actuators.
    """
    arm = arm or DEFAULT_HP6
    # None, not any falsy value, means the default gains (0 or "" was taken for them)
    gains = DEFAULT_GAINS if check_gains(gains) is None else gains
    tool = tool or FlangeTool(xml=tuple(tool_sites_xml(arm.tool_offset)))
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
        opening.append(f"{pad}  {inertial_xml(LINK_SEGMENTS[name], arm)}")
        opening.extend(f"{pad}  {g}" for g in _link_geoms(name, arm))
        closing.insert(0, f"{pad}</body>")
    pad = indent * 8
    body = [f'{pad}<body name="{tool.name}" pos="{_vec(child_pos[5])}" quat="{_vec(child_quat[5])}" gravcomp="1">']
    if tool.inertial_segments:
        body.append(f"{pad}  {inertial_xml(tool.inertial_segments, arm)}")
    body.extend(f"{pad}  {g}" for g in tool.xml)
    body.append(f"{pad}</body>")
    bodies = "\n".join(opening + body + closing)

    acts = []
    for i, jn in enumerate(MJCF_JOINT_NAMES):
        acts.append(
            f'    <position name="pos_{jn[-1]}" joint="{jn}" kp="{_f(gains.kp[i])}" ctrllimited="true" '
            f'ctrlrange="{_f(lo[i])} {_f(hi[i])}"/>'
        )
    for i, jn in enumerate(MJCF_JOINT_NAMES):
        acts.append(f'    <velocity name="vel_{jn[-1]}" joint="{jn}" kv="{_f(gains.kv[i])}"/>')
    return bodies, "\n".join(acts)


def hp6_cell_mjcf(
    arm: HP6 | None = None,
    *,
    tool: FlangeTool | None = None,
    scene: MjcfScene | None = None,
    gains: ServoGains | None = None,
    timestep_s: float = 0.001,
    gravity_mps2: float = STANDARD_GRAVITY_MPS2,
) -> str:
    """MJCF text of a cell: the scene's floor, the pedestal, the scene's world, the arm + tool, the scene's bodies.

    Layout (``implicitfast`` integrator, radians)::

        <mujoco model=scene.model_name>
          <compiler/> <option timestep gravity + scene.option_attrs/> scene.visual_xml
          <worldbody> floor_xml, pedestal, world_xml, link1..link6 + tool, bodies_xml </worldbody>
          <equality> (if any) <contact> (if any) <actuator> 6 position + 6 velocity </actuator>

    Parameters
    ----------
    arm : HP6, optional
        Robot model (default :data:`~dmpmanifold.robots.hp6.DEFAULT_HP6`).
    tool : FlangeTool, optional
        What is fixed to the flange (default: only the ``flange`` and ``tool`` sites).
    scene : MjcfScene, optional
        The cell around the arm (default: nothing, not even a floor).
    gains : ServoGains, optional
        Servo gains (default :data:`DEFAULT_GAINS`).
    timestep_s : float
        Integration step [s], > 0.
    gravity_mps2 : float
        Magnitude of gravity along ``-z`` [m/s^2], > 0.

    Returns
    -------
    str
        The MJCF document; ``mujoco.MjModel.from_xml_string`` compiles it.
    """
    arm = check_arm(arm)
    if tool is not None and not isinstance(tool, FlangeTool):
        raise ValidationError(f"tool must be a FlangeTool, got {type(tool).__name__}")
    if scene is not None and not isinstance(scene, MjcfScene):
        raise ValidationError(f"scene must be an MjcfScene, got {type(scene).__name__}")
    check_gains(gains)
    scene = scene or MjcfScene()
    dt = check_timestep_s(timestep_s)
    g = positive_float(gravity_mps2, "gravity_mps2")
    bodies, actuators = arm_chain_xml(arm, gains, tool)
    world_xml = "\n    ".join([*scene.floor_xml, pedestal_xml(arm), *scene.world_xml])
    equality = f"  <equality>\n{scene.equality_xml}  </equality>\n" if scene.equality_xml else ""
    contact = f"  <contact>\n{scene.contact_xml}  </contact>\n" if scene.contact_xml else ""
    return f"""<mujoco model="{scene.model_name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_f(dt)}" integrator="implicitfast" gravity="0 0 {_f(-g)}"{scene.option_attrs}/>
{scene.visual_xml}  <worldbody>
    {world_xml}
{bodies}
{scene.bodies_xml}  </worldbody>
{equality}{contact}  <actuator>
{actuators}
  </actuator>
</mujoco>
"""
