"""MJCF of the throwing cell: the HP6 built from its DH table, the ball holder, ball, mat, camera.

Kinematic chain
---------------
The chain is the DH table of :mod:`dmpmanifold.robots.hp6_mjcf` (``qpos`` of the six hinges
*is* the DH joint vector); the flange (DH frame 6) is the body ``holder`` fixed to ``link6``.
The tool site ``tool`` (the ball centre in the cup) lies ``tool_offset`` along the flange
``z``. ``mj_kinematics`` reproduces :func:`~dmpmanifold.robots.hp6.forward_kinematics` to
round-off (tested to 1e-9 m).

Arm, inertias and servo
-----------------------
The arm is the generic model of :mod:`dmpmanifold.robots.hp6_mjcf` (DH chain, link
inertias, armature, gravity compensation, PD servos with velocity feed-forward); this module
fixes the ball holder to its flange (:class:`~dmpmanifold.robots.hp6_mjcf.FlangeTool`) and
adds the ball, floor, mat and camera (:class:`~dmpmanifold.robots.hp6_mjcf.MjcfScene`). The
holder weighs 0.3 kg (arm + holder 130.8 kg with the 40 kg pedestal); the ball is not
gravity compensated: its weight loads the arm. The default gains (12 Hz, critically damped,
designed at a mid-swing throwing pose with holder and ball) make a stiff but not ideal
servo, so the arm lags the plan by millimetres at throwing speed (measured and reported by
:mod:`.sim`), like a real one. The arm's names (``ServoGains``, ``DEFAULT_GAINS``,
``LINK_SEGMENTS``, ``MJCF_JOINT_NAMES``, ...) stay importable from here.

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
from typing import Any

import numpy as np

from ...._validation import as_float_array, positive_float, positive_int
from ....errors import ValidationError
from ....robots.hp6 import DEFAULT_HP6, HP6, check_arm, forward_kinematics
from ....robots.hp6_mjcf import (
    ARM_RGBA,
    ARMATURE,
    BASE_MASS_KG,
    DEFAULT_GAINS,
    FLANGE_SITE,  # noqa: F401 (re-exported)
    LINK_MASSES_KG,
    LINK_SEGMENTS,
    MJCF_JOINT_NAMES,
    SERVO_FREQUENCY_HZ,  # noqa: F401 (re-exported)
    TOOL_SITE,
    FlangeTool,
    MjcfScene,
    ServoGains,
    _SERVO_INERTIA,  # noqa: F401 (re-exported: older code reads the design inertias from here)
    arm_chain_xml,
    check_gains,
    check_timestep_s,
    fmt_float,
    fmt_vec,
    hp6_cell_mjcf,
    inertial_xml,
    link_inertial,
    rotation_to_quat,
    tool_sites_xml,
)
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
    "check_contact",
    "check_gains",
    "hp6_mjcf",
    "holder_tool",
    "link_inertial",
    "rotation_to_quat",
]

# Names the simulator looks up in the compiled model (the arm's joints, TOOL_SITE and
# FLANGE_SITE come from robots.hp6_mjcf).
CAMERA_NAME = "overhead"
BALL_BODY = "ball"
BALL_GEOM = "ball"
BALL_SITE = "ball_centre"
BALL_JOINT = "ball_free"
HOLD_EQUALITY = "hold"
FLOOR_GEOM = "floor"
HOLDER_BODY = "holder"

AIR_VISCOSITY_PAS: float = 1.8e-5
"""Dynamic viscosity of air at 20 degC [Pa s]."""

HOLDER_MASS_KG: float = 0.3
"""Ball holder (cup) on the flange."""


@dataclass(frozen=True)
class BallContact:
    """Contact parameters of the ball (MuJoCo units: solref (s, -), friction (-, m, m)).

    Checked when made (a ValidationError names the field): ``solref`` a time constant [s] and a
    damping ratio, both > 0 (MuJoCo's standard form; the engine checks the time constant
    against its step); ``solimp`` ``(dmin, dmax, width)`` or with ``midpoint, power``, with
    ``0 < dmin <= dmax < 1``, ``width > 0``, ``0 < midpoint < 1``, ``power >= 1``; ``friction``
    sliding, torsional and rolling coefficients, finite and >= 0; ``condim`` 1, 3, 4 or 6.
    A bad value used to reach MuJoCo's XML parser (NaN, a wrong count, condim 5) or to change
    the contact without a word (a negative damping ratio). The values are kept as tuples of
    floats (a contact is hashable and equal to one made from the same numbers).
    """

    solref: tuple[float, float] = (0.005, 2.0)
    solimp: tuple[float, float, float] = (0.95, 0.99, 0.001)
    friction: tuple[float, float, float] = (1.5, 0.02, 0.02)
    condim: int = 6

    def __post_init__(self) -> None:
        solref = _contact_numbers(self.solref, "solref", (2,))
        if not all(v > 0 for v in solref):
            raise ValidationError(f"BallContact: solref must be a time constant [s] and a damping ratio, both > 0, "
                                  f"got {solref}")
        solimp = _contact_numbers(self.solimp, "solimp", (3, 5))
        dmin, dmax, width = solimp[:3]
        if not (0 < dmin <= dmax < 1 and width > 0) or (len(solimp) == 5 and not (0 < solimp[3] < 1 and solimp[4] >= 1)):
            raise ValidationError("BallContact: solimp must be (dmin, dmax, width[, midpoint, power]) with "
                                  f"0 < dmin <= dmax < 1, width > 0, 0 < midpoint < 1 and power >= 1, got {solimp}")
        friction = _contact_numbers(self.friction, "friction", (3,))
        if not all(v >= 0 for v in friction):
            raise ValidationError(f"BallContact: friction (sliding, torsional, rolling) must be >= 0, got {friction}")
        condim = self.condim
        if isinstance(condim, bool) or not isinstance(condim, (int, np.integer)) or condim not in (1, 3, 4, 6):
            raise ValidationError(f"BallContact: condim must be 1, 3, 4 or 6 (MuJoCo's contact dimensions), got {condim!r}")
        for name, value in (("solref", solref), ("solimp", solimp), ("friction", friction), ("condim", int(condim))):
            object.__setattr__(self, name, value)


def _contact_numbers(value: Any, name: str, sizes: tuple[int, ...]) -> tuple[float, ...]:
    """``value`` as a tuple of finite floats of one of ``sizes`` entries, or a ValidationError."""
    what = " or ".join(map(str, sizes))
    arr = as_float_array(value, f"BallContact.{name}", ndim=1)  # real numbers (no bools or strings), finite
    if len(arr) not in sizes:
        raise ValidationError(f"BallContact: {name} must hold {what} numbers, got {len(arr)}")
    return tuple(float(v) for v in arr)


BALL_CONTACT = BallContact()
"""The soft, sticky clay-gel ball (module docstring)."""


def check_contact(contact: Any, timestep_s: float | None = None) -> BallContact:
    """``contact`` as given (a :class:`BallContact`), or a ValidationError naming it.

    With ``timestep_s`` (a checked engine step [s]) its ``solref`` time constant must also be
    at least two steps: MuJoCo clamps a shorter one, which would silently stiffen the ball.
    :func:`~.sim.check_engine_options` makes this check before any throw, :func:`hp6_mjcf`
    again; a non-BallContact failed only there, as "object has no attribute 'solref'".
    """
    if not isinstance(contact, BallContact):
        raise ValidationError(f"contact must be a BallContact, got {type(contact).__name__}")
    if timestep_s is not None and contact.solref[0] < 2.0 * timestep_s:
        raise ValidationError(f"contact.solref time constant must be >= 2 timestep_s = {2 * timestep_s} s")
    return contact


# ----------------------------------------------------------------------------- MJCF pieces

_f, _vec = fmt_float, fmt_vec
_ARM_RGBA = ARM_RGBA
_HOLDER_RGBA = "0.22 0.22 0.24 1"


def _inertial_xml(segments, arm: HP6) -> str:
    return inertial_xml(segments, arm)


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
    g.extend(tool_sites_xml(tool_offset))
    return g


def holder_tool(arm: HP6 | None = None) -> FlangeTool:
    """The ball holder as the arm's flange tool: 0.3 kg, the cup's geoms, the ``flange`` and ``tool`` sites."""
    arm = arm or DEFAULT_HP6
    segments = (((0.0, 0.0, 0.0), (0.0, 0.0, max(arm.tool_offset - BALL_RADIUS_M, 0.01)), 0.03, HOLDER_MASS_KG),)
    return FlangeTool(name=HOLDER_BODY, inertial_segments=segments, xml=tuple(_holder_xml(arm, arm.tool_offset)))


def _chain_xml(arm: HP6, gains: ServoGains) -> tuple[str, str]:
    """Nested bodies link1..link6 + holder, and the actuator block."""
    return arm_chain_xml(arm, gains, holder_tool(arm))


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

    Raises
    ------
    ValidationError
        A malformed argument, named: ``gains`` not a ServoGains or None (:func:`check_gains`),
        ``contact`` not a BallContact or its time constant below two steps (:func:`check_contact`).
    """
    arm = check_arm(arm)
    # None, not any falsy value, means the default gains (0 or "" was taken for them)
    gains = DEFAULT_GAINS if check_gains(gains) is None else gains
    dt = check_timestep_s(timestep_s)
    hz = positive_float(camera_height_m, "camera_height_m")
    fovy = positive_float(camera_fovy_deg, "camera_fovy_deg")
    if fovy >= 180.0:
        raise ValidationError(f"camera_fovy_deg must be < 180, got {fovy}")
    ow, oh = (positive_int(v, "offscreen_size_px") for v in offscreen_size_px)
    contact = check_contact(contact, dt)

    rb, mb = BALL_RADIUS_M, BALL_MASS_KG
    ball_rgba = " ".join(f"{c / 255.0:.3f}" for c in BALL_BGR[::-1]) + " 1"  # the vision code's red
    # Ball at the tool site of the reference pose (q = 0), oriented like the tool: the weld is
    # then satisfied at qpos0, and a model loaded elsewhere starts with the ball in its cup.
    tool0 = forward_kinematics(np.zeros(6), arm=arm)
    ball_pos, ball_quat = tool0[:3, 3], rotation_to_quat(tool0[:3, :3])
    blunt = 0.5 * SPHERE_DRAG_COEFFICIENT  # MuJoCo's blunt drag has no factor 1/2
    sr, si, fr = contact.solref, contact.solimp, contact.friction
    floor = (f'<geom name="{FLOOR_GEOM}" type="plane" size="6 6 0.1" rgba="0.37 0.39 0.39 1" contype="1" conaffinity="1"/>',)
    world: list[str] = []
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
    option = (f'\n          density="{_f(AIR_DENSITY_KGPM3)}" viscosity="{_f(AIR_VISCOSITY_PAS)}" '
              'cone="elliptic" impratio="10"')
    visual = f"""  <visual>
    <global offwidth="{ow}" offheight="{oh}"/>
    <quality offsamples="8" shadowsize="2048"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.35 0.35 0.35" specular="0.05 0.05 0.05"/>
  </visual>
"""
    ball = f"""    <body name="{BALL_BODY}" pos="{_vec(ball_pos)}" quat="{_vec(ball_quat)}">
      <freejoint name="{BALL_JOINT}"/>
      <geom name="{BALL_GEOM}" type="sphere" size="{_f(rb)}" mass="{_f(mb)}" rgba="{ball_rgba}"
            contype="1" conaffinity="1" priority="1" condim="{contact.condim}" friction="{_vec(fr)}"
            solref="{_vec(sr)}" solimp="{_vec(si)}"
            fluidshape="ellipsoid" fluidcoef="{_f(blunt)} 0.25 1.5 1.0 1.0"/>
      <site name="{BALL_SITE}" pos="0 0 0" size="0.004" rgba="1 1 1 0"/>
    </body>
"""
    weld = f'    <weld name="{HOLD_EQUALITY}" site1="{BALL_SITE}" site2="{TOOL_SITE}" solref="0.002 1"/>\n'
    scene = MjcfScene(model_name="hp6_throwing_cell", option_attrs=option, visual_xml=visual, floor_xml=floor,
                      world_xml=tuple(world), bodies_xml=ball, equality_xml=weld)
    return hp6_cell_mjcf(arm, tool=holder_tool(arm), scene=scene, gains=gains, timestep_s=dt, gravity_mps2=GRAVITY_MPS2)
