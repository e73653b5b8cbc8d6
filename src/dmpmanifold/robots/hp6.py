"""The Yaskawa Motoman HP6 as a robot model: DH table, FK, analytic IK, joint limits and speeds.

A task uses it (the throw, the strike); it knows no task. The tool's orientation along a
motion is the task's choice and is passed in: rotation matrices, or an
:class:`OrientationLaw` ``law(positions, arm) -> rotations`` (the throw's holder law is
:class:`dmpmanifold.tasks.throw.holder.HolderOrientation`; the strike task keeps the flange facing
down, a :class:`FixedOrientation`). This module imports numpy and the package's generic
modules only.

Why our own implementation
--------------------------
roboticstoolbox-python can hold a DH model but ships no HP6, is a heavy dependency
(spatialmath-python and the rest of its stack) for six link transforms, and its IK solvers
work pose by pose. Here every throw is a ~5000-sample Cartesian trajectory and data sets hold
hundreds to thousands of throws, so we need a closed-form inverse kinematics vectorised over
arbitrary batch shapes (about 5 us per sample here, IK + limits + speeds). The HP6 has a spherical
wrist, so Pieper's decoupling gives it in a few array operations; forward kinematics is six
batched 4x4 products. Both are a few hundred lines of numpy.

Model (standard DH, ``A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``, metres, radians)
-------------------------------------------------------------------------------------
Table from P. Corke's Robotics Toolbox for MATLAB model ``mdl_motomanHP6`` (the toolbox the
paper used); all theta offsets are 0::

    joint   d        a       alpha
    1 S     0        0.150   -pi/2
    2 L     0        0.570   -pi
    3 U     0        0.155   -pi/2
    4 R    -0.635    0       +pi/2
    5 B     0        0       -pi/2
    6 T    -0.095    0       +pi

Mastering pose ``q0 = [0, -pi/2, 0, 0, -pi/2, 0]``: upper arm vertical, forearm horizontal
pointing forward, flange facing the floor. Wrist centre (axes R, B, T meet) at
``(a1 + |d4|, 0, a2 + a3) = (0.785, 0, 0.725)`` m in frame 0, flange 0.095 m below it.
The closed-form IK relies on this structure (offsets a1, a2, a3, d4, d6 and these alphas);
:class:`HP6` lets the lengths change, not the structure.

World frame
-----------
Floor at ``z = 0``, ``z`` up, base standing on the floor with the S axis through the world
origin, ``x`` the robot's forward direction, ``y`` to its left. The azimuth of a point,
``beta = atan2(y, x)``, is 0 along ``+x`` and positive counter-clockwise seen from above; it
equals joint S for points served by the front branch. FK at ``q0`` confirms that the DH frame
0 already has ``x`` forward (the forearm points along ``+x``) and that ``q1 > 0`` turns the arm
to ``+y``, so the base transform is a pure lift: ``T_world_0 = Tz(base_height)``.

``base_height = 0.45`` m is the height of the L axis above the floor (frame 0 lies at that
height, the model does not give it). 450 mm is our reading of the HP6 outline drawing (from
memory, not verified). It puts the L axis at the bottom of the meta box (h = 0.4 m), so the
box spans -0.05 to +0.95 m about the shoulder: the lowest endpoints need no reaching down past
the base and the highest (1.4 m) stay well inside the 1.37 m wrist-centre reach.

Tool
----
The tool point (the "end effector" point whose trajectory the DMP plans) lies
``tool_offset`` along the flange ``z`` axis, with the tool frame parallel to the flange frame;
tool ``z`` is the approach direction. The default, 0.06 m, is the throwing cell's ball holder
(a cup on the flange, the ball centre 0.095 + 0.06 = 0.155 m from the wrist centre); the
strike task's striker is 0.10 m.

Tool orientation (:class:`OrientationLaw`)
------------------------------------------
The IK needs a full tool pose, so every function that solves for a position also takes its
orientation: an array of rotations, or a law evaluated on the (checked) positions and the arm,
chunk by chunk for large batches. :class:`FixedOrientation` is the constant law;
:func:`mastering_flange_rotation` (facing down), :func:`rot_z` and :func:`rot_y` are the
pieces task laws are built from. Why the throw tilts its holder with height (a fixed
orientation cannot serve its box) is in :mod:`dmpmanifold.tasks.throw.holder`.

IK branch
---------
Front (wrist centre on the ``+beta`` side of the S axis), elbow up (elbow above the line
from the L axis to the wrist centre), as in the mastering pose; the arm branch is fixed because
the whole throw workspace lies in front and a branch change would be a jump of the arm. The
wrist "flip" (``(q4, q5, q6)`` or ``(q4 + pi, -q5, q6 + pi)``) and the ``2 pi`` wrap of each
joint (kept inside the joint's range) are chosen nearest a reference ``q_ref`` (default:
``q0``); with the throwing holder law this is the no-flip solution R = T = 0, B > 0. For trajectories the flip is chosen
at the first reachable sample and then followed continuously (also through q5 = 0, which an
in-plane bend crosses harmlessly), and angles are unwrapped along time.

Where the arm struggles
-----------------------
Near the base at mid height (ball radius below 0.4 m at heights 0.35-0.8 m) the wrist centre
comes close to the L axis and the elbow folds shut (``|a2 - l3| = 0.084`` m is the inner limit
of the wrist-centre reach): IK fails, L hits its backward stop, or L needs several times its
speed limit to pass. Typical throws should start and wind up outside that region; (0.45, 0,
0.30) m is a good start (elbow ``|sin psi|`` 0.26, every joint > 50 deg from its limits).
Speed: with the default constants and the throwing holder law, carrying the ball at 2 m/s through the box endpoints (in
the direction from that start) needs up to 1.9 x the U speed limit and 1.7 x L, i.e. the arm
can pass the endpoints at about 1.05 m/s in every case; check real throws with
:func:`check_trajectory`.

Joint limits (:func:`to_controller`)
------------------------------------
Controller ("pendant") angles are ``q_c = s * (q - q0)`` with ``s = +1`` for every joint: 0 at
the mastering pose, L positive tilting the upper arm forward, U positive raising the forearm,
B positive bending the flange from facing down towards facing forward (check:
``q5 = -pi/2 -> B = 0``, straight wrist ``q5 = 0 -> B = +90 deg``). With this sign the B range
+225/-45 deg is +-135 deg about the straight wrist, the symmetric range a real wrist has; the
other sign would bend the flange back through the forearm, so we trust this one. Ranges and
speeds (spec sheet from memory, NOT verified): S +-170, L +155/-90, U +250/-175, R +-180,
B +225/-45, T +-360 deg; 170, 170, 175, 340, 340, 520 deg/s. The throw workspace uses L and U
far from their stops, so a wrong L or U sign would not change any verdict here (tested).
Self-collision and collision with the floor are not modelled.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol

import numpy as np

from .._limits import MAX_PHYSICAL_MAGNITUDE
from .._validation import PlausibleRange, as_float_array, plausible_float, real_float
from ..errors import ValidationError

__all__ = [
    "HP6",
    "PLAUSIBLE_SPEED_RATIO",
    "check_speed_ratio",
    "DEFAULT_HP6",
    "check_arm",
    "JOINT_NAMES",
    "IKSolution",
    "JointTrajectory",
    "PointReach",
    "ReachabilityReport",
    "forward_kinematics",
    "link_frames",
    "inverse_kinematics",
    "OrientationLaw",
    "FixedOrientation",
    "mastering_flange_rotation",
    "rot_y",
    "rot_z",
    "MAX_MAGNITUDE",
    "to_controller",
    "from_controller",
    "joint_limit_margin",
    "joint_trajectory",
    "check_trajectory",
    "reach_check",
]

JOINT_NAMES: tuple[str, ...] = ("S", "L", "U", "R", "B", "T")

MAX_MAGNITUDE: float = MAX_PHYSICAL_MAGNITUDE
"""Largest |position| [m] or |time| [s] the kinematics accept (``_limits.MAX_PHYSICAL_MAGNITUDE``)."""

_TWO_PI = 2.0 * np.pi
# Unchecked, a tool offset typed in mm (100 for the 0.10 m striker) was accepted and every IK
# sample then failed as out of reach, far from the cause.
PLAUSIBLE_TOOL_OFFSET_M = PlausibleRange(
    # 0: the tool point on the flange itself (a bare flange); below, it would lie inside the wrist
    0.0,
    # half a metre is a third of the 1.37 m wrist-centre reach: a pole, not a tool of a 6 kg-payload
    # arm (this package's are the 0.06 m ball holder and the 0.10 m striker)
    0.5,
    "m", hint="mm")
"""The range ``HP6.tool_offset`` is accepted in [m]; a value outside is a slip (mm for m)."""

# Unchecked beyond finite (> 0 for a2 and the base), a DH table typed in mm (a2 = 570) built an
# arm 1000 times the HP6's, whose every plan then failed as out of reach, far from the cause.
# The largest industrial arms reach ~3.2 m with links under 2 m (the HP6's: 0.095-0.635 m, its
# base 0.45 m): a link or a pedestal beyond 3 m is a slip.
PLAUSIBLE_LINK_M = PlausibleRange(-3.0, 3.0, "m", hint="mm")
"""The range the signed DH lengths ``a1, a3, d4, d6`` are accepted in [m]."""
PLAUSIBLE_POSITIVE_LINK_M = PlausibleRange(0.0, 3.0, "m", low_open=True, hint="mm")
"""The range ``a2`` and ``base_height`` are accepted in [m]."""

# Unchecked beyond > 0, a task's max_speed_ratio=90 (percent) ran the HP6 at 90 times its rated
# speeds, and up to 1000 (the throw's old cap) let a tampered member file loosen the per-plan
# joint-speed check a thousandfold.
PLAUSIBLE_SPEED_RATIO = PlausibleRange(0.0, 2.0, low_open=True, hint="%")
"""Accepted ``max_speed_ratio`` of a task's plans: a fraction of the HP6's rated joint speeds
(``HP6.speed_limits_deg_s``); twice them is beyond any drive."""


def check_speed_ratio(value: Any, name: str = "max_speed_ratio") -> float:
    """``value`` as a float in :data:`PLAUSIBLE_SPEED_RATIO`, else a ValidationError saying why."""
    x = real_float(value, name)  # not a number: refused as such, without the range
    try:
        return plausible_float(x, name, PLAUSIBLE_SPEED_RATIO)
    except ValidationError as exc:
        raise ValidationError(f"{exc} (a fraction of the HP6's rated joint speeds, 1 the full speed; twice them is "
                              "beyond any drive)") from None


# Below this |sin q5| the split between q4 and q6 is numerically meaningless: keep q4 at the
# reference and give the whole rotation to q6.
_WRIST_SINGULAR = 1e-9
# A wrist centre this close to the S axis leaves q1 undefined: keep it at the reference.
_SHOULDER_SINGULAR = 1e-12
# Round-off allowance on the cosine of the elbow angle at the edge of the reach.
_REACH_TOL = 1e-12


@dataclass(frozen=True)
class HP6:
    """Constants of the Motoman HP6 model: DH lengths, base, tool, joint limits and speeds.

    All lengths in metres, limits in degrees in the controller convention (see the module
    docstring), speeds in deg/s. Derived arrays in SI radians are properties.

    Attributes
    ----------
    a1, a2, a3 : float
        DH link lengths of joints S, L, U [m]; a1, a3 in :data:`PLAUSIBLE_LINK_M` ([-3, 3] m),
        a2 in :data:`PLAUSIBLE_POSITIVE_LINK_M` ((0, 3] m).
    d4, d6 : float
        DH offsets of joints R and T [m] (negative in Corke's table), in [-3, 3] m.
    base_height : float
        Height of the L axis (DH frame 0) above the floor [m], in (0, 3] m.
    tool_offset : float
        Distance of the tool point from the flange along the flange z axis [m], in
        :data:`PLAUSIBLE_TOOL_OFFSET_M` ([0, 0.5] m); default the throwing cell's ball holder
        (the ball centre 0.06 m out), a task with another tool sets its own (the strike
        task's striker: 0.10 m).
    lower_limits_deg, upper_limits_deg : tuple of 6 float
        Joint ranges in the controller convention [deg]; every joint's within 4 pi (12.6 deg,
        ranges typed in radians) is refused.
    speed_limits_deg_s : tuple of 6 float
        Maximum joint speeds [deg/s].
    joint_signs : tuple of 6 int
        ``s`` in ``q_controller = s * (q_dh - q0)``; +1 or -1.

    The tool's orientation is not part of the robot: the task passes an
    :class:`OrientationLaw` (or rotation matrices) to the IK and the checks.
    """

    a1: float = 0.150
    a2: float = 0.570
    a3: float = 0.155
    d4: float = -0.635
    d6: float = -0.095
    base_height: float = 0.45
    tool_offset: float = 0.06
    lower_limits_deg: tuple[float, ...] = (-170.0, -90.0, -175.0, -180.0, -45.0, -360.0)
    upper_limits_deg: tuple[float, ...] = (170.0, 155.0, 250.0, 180.0, 225.0, 360.0)
    speed_limits_deg_s: tuple[float, ...] = (170.0, 170.0, 175.0, 340.0, 340.0, 520.0)
    joint_signs: tuple[int, ...] = (1, 1, 1, 1, 1, 1)
    q_mastering: tuple[float, ...] = field(
        default=(0.0, -np.pi / 2, 0.0, 0.0, -np.pi / 2, 0.0), init=False
    )

    def __post_init__(self) -> None:
        for name in ("a2", "base_height"):
            plausible_float(getattr(self, name), name, PLAUSIBLE_POSITIVE_LINK_M)
        for name in ("a1", "a3", "d4", "d6"):
            plausible_float(getattr(self, name), name, PLAUSIBLE_LINK_M)
        plausible_float(self.tool_offset, "tool_offset", PLAUSIBLE_TOOL_OFFSET_M)
        lo = np.asarray(self.lower_limits_deg, dtype=float)
        hi = np.asarray(self.upper_limits_deg, dtype=float)
        sp = np.asarray(self.speed_limits_deg_s, dtype=float)
        for name, arr in (("lower_limits_deg", lo), ("upper_limits_deg", hi), ("speed_limits_deg_s", sp)):
            if arr.shape != (6,) or not np.all(np.isfinite(arr)):
                raise ValidationError(f"{name} must hold 6 finite numbers, got {arr.tolist()}")
        if not np.all(lo < hi):
            raise ValidationError("lower_limits_deg must be below upper_limits_deg for every joint")
        if np.all(hi - lo <= 2.0 * _TWO_PI + 1e-9):
            # every joint within 12.6 deg is an arm that can hardly move: ranges typed in radians
            # (a joint turns at most +-2 pi, the HP6's T axis) read so, and every plan then
            # failed its joint-limit check far from the cause
            raise ValidationError(
                f"lower_limits_deg {lo.tolist()} and upper_limits_deg {hi.tolist()} give every joint a range of at "
                f"most {2.0 * _TWO_PI:.3g} deg; are they in radians? In degrees they would be "
                f"{np.round(np.degrees(lo), 1).tolist()} .. {np.round(np.degrees(hi), 1).tolist()}")
        if not np.all(sp > 0):
            raise ValidationError("speed_limits_deg_s must be > 0 for every joint")
        if len(self.joint_signs) != 6 or any(s not in (1, -1) for s in self.joint_signs):
            raise ValidationError(f"joint_signs must be six values of +1 or -1, got {self.joint_signs!r}")

    @property
    def dh_table(self) -> np.ndarray:
        """Standard DH table, one row per joint: ``(theta_offset, d, a, alpha)``, shape (6, 4)."""
        return np.array(
            [
                [0.0, 0.0, self.a1, -np.pi / 2],
                [0.0, 0.0, self.a2, -np.pi],
                [0.0, 0.0, self.a3, -np.pi / 2],
                [0.0, self.d4, 0.0, np.pi / 2],
                [0.0, 0.0, 0.0, -np.pi / 2],
                [0.0, self.d6, 0.0, np.pi],
            ]
        )

    @property
    def q0(self) -> np.ndarray:
        """Mastering pose in DH angles [rad], shape (6,)."""
        return np.array(self.q_mastering)

    @property
    def signs(self) -> np.ndarray:
        """Joint signs ``s`` of the controller convention, shape (6,)."""
        return np.array(self.joint_signs, dtype=float)

    @property
    def lower_limits(self) -> np.ndarray:
        """Lower joint limits, controller convention [rad], shape (6,)."""
        return np.radians(np.asarray(self.lower_limits_deg, dtype=float))

    @property
    def upper_limits(self) -> np.ndarray:
        """Upper joint limits, controller convention [rad], shape (6,)."""
        return np.radians(np.asarray(self.upper_limits_deg, dtype=float))

    @property
    def dh_lower_limits(self) -> np.ndarray:
        """Lower joint limits expressed as DH angles [rad], shape (6,)."""
        return np.where(self.signs > 0, self.q0 + self.lower_limits, self.q0 - self.upper_limits)

    @property
    def dh_upper_limits(self) -> np.ndarray:
        """Upper joint limits expressed as DH angles [rad], shape (6,)."""
        return np.where(self.signs > 0, self.q0 + self.upper_limits, self.q0 - self.lower_limits)

    @property
    def speed_limits(self) -> np.ndarray:
        """Joint speed limits [rad/s], shape (6,)."""
        return np.radians(np.asarray(self.speed_limits_deg_s, dtype=float))

    @property
    def wrist_to_ball(self) -> float:
        """Distance from the wrist centre to the tool point (the ball centre) along the approach [m]."""
        return -self.d6 + self.tool_offset


DEFAULT_HP6 = HP6()
"""The model used when a function is given no ``arm``."""


# ----------------------------------------------------------------------------- helpers


def check_arm(arm: HP6 | None) -> HP6:
    """``arm``, or :data:`DEFAULT_HP6` for None; anything but an :class:`HP6` is refused by name."""
    if arm is None:
        return DEFAULT_HP6
    if not isinstance(arm, HP6):
        raise ValidationError(f"arm must be an HP6 instance, got {type(arm).__name__}")
    return arm


def _dh_matrices(theta: np.ndarray, d: float, a: float, alpha: float) -> np.ndarray:
    """Standard DH link transforms for a batch of joint angles: (...,) -> (..., 4, 4)."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    out = np.zeros(theta.shape + (4, 4))
    out[..., 0, 0] = ct
    out[..., 0, 1] = -st * ca
    out[..., 0, 2] = st * sa
    out[..., 0, 3] = a * ct
    out[..., 1, 0] = st
    out[..., 1, 1] = ct * ca
    out[..., 1, 2] = -ct * sa
    out[..., 1, 3] = a * st
    out[..., 2, 1] = sa
    out[..., 2, 2] = ca
    out[..., 2, 3] = d
    out[..., 3, 3] = 1.0
    return out


def rot_z(angle: np.ndarray) -> np.ndarray:
    """Rotations about the world z axis by ``angle`` [rad], (...) -> (..., 3, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(np.shape(angle) + (3, 3))
    out[..., 0, 0] = c
    out[..., 0, 1] = -s
    out[..., 1, 0] = s
    out[..., 1, 1] = c
    out[..., 2, 2] = 1.0
    return out


def rot_y(angle: np.ndarray) -> np.ndarray:
    """Rotations about the world y axis by ``angle`` [rad], (...) -> (..., 3, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(np.shape(angle) + (3, 3))
    out[..., 0, 0] = c
    out[..., 0, 2] = s
    out[..., 1, 1] = 1.0
    out[..., 2, 0] = -s
    out[..., 2, 2] = c
    return out


def _wrap_into_range(q: np.ndarray, ref: np.ndarray, arm: HP6) -> np.ndarray:
    """Per joint, the 2 pi shift of ``q`` inside the joint range that is nearest ``ref``.

    q and q + 2 pi are the same pose but not the same place relative to the hard stops, so
    a shift outside the range is used only when no shift is inside (then the one nearest the
    range; the pose is reported as beyond a limit). q, ref (..., 6) -> (..., 6).
    """
    lo, hi = arm.dh_lower_limits, arm.dh_upper_limits
    k_ref = np.round((ref - q) / _TWO_PI)
    k_min = np.ceil((lo - q) / _TWO_PI)  # smallest shift at or above the lower limit
    k_max = np.floor((hi - q) / _TWO_PI)  # largest shift at or below the upper limit
    # |q + 2 pi k - ref| is convex in k, so clipping k_ref to [k_min, k_max] is the optimum.
    k_in = np.clip(k_ref, k_min, np.maximum(k_min, k_max))
    below = lo - (q + _TWO_PI * k_max)  # how far the highest shift under the range falls short
    above = (q + _TWO_PI * k_min) - hi
    k_out = np.where(below < above, k_max, k_min)
    return q + _TWO_PI * np.where(k_min <= k_max, k_in, k_out)


def _check_q(q: Any, name: str = "q") -> np.ndarray:
    return as_float_array(q, name, last_dim=6)


def _check_rotation(rotation: Any, name: str = "rotation") -> np.ndarray:
    rot = as_float_array(rotation, name)
    if rot.ndim < 2 or rot.shape[-2:] != (3, 3):
        raise ValidationError(f"{name} must have shape (..., 3, 3), got {rot.shape}")
    # Catch swapped arguments and unnormalised matrices: IK silently returns garbage otherwise.
    gram = np.swapaxes(rot, -1, -2) @ rot  # (..., 3, 3)
    err = np.max(np.abs(gram - np.eye(3)), axis=(-2, -1)) if rot.size else np.zeros(rot.shape[:-2])
    if np.any(err > 1e-6) or np.any(np.linalg.det(rot) <= 0):
        raise ValidationError(f"{name} must hold proper rotation matrices (orthonormal, det +1)")
    return rot


def _broadcast(name_a: str, shape_a: tuple, name_b: str, shape_b: tuple) -> tuple:
    try:
        return np.broadcast_shapes(shape_a, shape_b)
    except ValueError:
        raise ValidationError(
            f"{name_a} (batch shape {shape_a}) and {name_b} (batch shape {shape_b}) do not broadcast"
        ) from None


# ----------------------------------------------------------------------------- FK


def link_frames(q: Any, *, arm: HP6 | None = None) -> np.ndarray:
    """World poses of DH frames 0..6 and the tool for a batch of joint vectors.

    Parameters
    ----------
    q : array_like, shape (..., 6)
        DH joint angles [rad].
    arm : HP6, optional
        Robot model (default :data:`DEFAULT_HP6`).

    Returns
    -------
    numpy.ndarray, shape (..., 8, 4, 4)
        Index 0 is DH frame 0 (on the S axis at the L-axis height), 1..6 the link frames
        (6 = flange), 7 the tool (ball centre).
    """
    arm = check_arm(arm)
    q = _check_q(q)
    batch = q.shape[:-1]
    frames = np.empty(batch + (8, 4, 4))
    base = np.eye(4)
    base[2, 3] = arm.base_height
    frames[..., 0, :, :] = base
    dh = arm.dh_table
    for i in range(6):  # six joints, each step batched over all poses
        frames[..., i + 1, :, :] = frames[..., i, :, :] @ _dh_matrices(q[..., i] + dh[i, 0], *dh[i, 1:])
    tool = np.eye(4)
    tool[2, 3] = arm.tool_offset
    frames[..., 7, :, :] = frames[..., 6, :, :] @ tool
    return frames


def forward_kinematics(q: Any, *, arm: HP6 | None = None, frame: str = "tool") -> np.ndarray:
    """World pose of the tool (ball centre), the flange or the wrist centre.

    Parameters
    ----------
    q : array_like, shape (..., 6)
        DH joint angles [rad].
    arm : HP6, optional
        Robot model (default :data:`DEFAULT_HP6`).
    frame : {"tool", "flange", "wrist"}
        Which frame to return. "wrist" is DH frame 5 (its origin is the wrist centre).

    Returns
    -------
    numpy.ndarray, shape (..., 4, 4)
        Homogeneous transforms in the world frame (floor at z = 0, x forward).
    """
    index = {"wrist": 5, "flange": 6, "tool": 7}.get(frame)
    if index is None:
        raise ValidationError(f"frame must be 'tool', 'flange' or 'wrist', got {frame!r}")
    return link_frames(q, arm=arm)[..., index, :, :]


# ----------------------------------------------------------------------------- orientation


class OrientationLaw(Protocol):
    """The tool orientation a task wants at each tool position (the robot has none of its own).

    Any callable ``law(positions, arm) -> rotations`` qualifies: ``positions`` (..., 3) are
    tool-point positions in the world frame [m] (already checked, float64), ``arm`` the
    :class:`HP6` being solved (a law may depend on its geometry, e.g. on
    :func:`mastering_flange_rotation`), and the result (..., 3, 3) holds proper rotation
    matrices (tool frame in the world frame), one per position. Laws are called on chunks of a
    batch, so they must act sample by sample.
    """

    def __call__(self, positions: np.ndarray, arm: "HP6") -> np.ndarray:  # pragma: no cover - protocol
        ...


@dataclass(frozen=True, eq=False)
class FixedOrientation:
    """The same tool orientation at every position: an :class:`OrientationLaw`.

    Parameters
    ----------
    rotation : array_like, shape (3, 3)
        Tool frame in the world frame (a proper rotation).
    """

    rotation: np.ndarray

    def __post_init__(self) -> None:
        rot = _check_rotation(self.rotation, "rotation")
        if rot.shape != (3, 3):
            raise ValidationError(f"rotation must have shape (3, 3), got {rot.shape}")
        object.__setattr__(self, "rotation", rot)

    def __call__(self, positions: np.ndarray, arm: "HP6") -> np.ndarray:
        """``rotation`` broadcast to the positions' batch shape, (..., 3, 3) (read-only view)."""
        return np.broadcast_to(self.rotation, np.shape(positions)[:-1] + (3, 3))


def mastering_flange_rotation(arm: HP6 | None = None) -> np.ndarray:
    """Flange (and tool) orientation at the mastering pose: facing straight down, shape (3, 3).

    The natural reference for orientation laws: a pitch of it about the world y axis is what
    joints L, U and B produce with R = T = 0, a yaw about z is joint S.
    """
    arm = check_arm(arm)
    return forward_kinematics(arm.q0, arm=arm)[:3, :3]


def _orientation(orientation: Any, p: np.ndarray, arm: HP6, name: str = "orientation") -> np.ndarray:
    """Rotations for positions ``p`` (..., 3): evaluate a law, or check an array, (..., 3, 3)."""
    if orientation is None:
        raise ValidationError(
            f"{name} is required: tool rotations (..., 3, 3) or an orientation law "
            "law(positions, arm) -> rotations (the HP6 has no orientation of its own)"
        )
    if callable(orientation):
        rot = _check_rotation(orientation(p, arm), f"{name} (the law's result)")
        if rot.shape != p.shape[:-1] + (3, 3):
            raise ValidationError(
                f"{name}: the law returned shape {rot.shape} for positions of shape {p.shape}; "
                f"expected {p.shape[:-1] + (3, 3)}"
            )
        return rot
    return _check_rotation(orientation, name)


# ----------------------------------------------------------------------------- IK


class IKSolution(NamedTuple):
    """Result of :func:`inverse_kinematics`: unpack as ``q, ok = inverse_kinematics(...)``."""

    q: np.ndarray
    """DH joint angles [rad], shape (..., 6); NaN where ``ok`` is False."""
    ok: np.ndarray
    """Whether the pose is reachable (geometry only; limits are checked elsewhere), shape (...)."""


def _ik_candidates(
    p: np.ndarray, rot: np.ndarray, ref: np.ndarray, arm: HP6
) -> tuple[np.ndarray, np.ndarray]:
    """Both wrist-flip solutions of the front/elbow-up arm branch, wrapped into range near ``ref``.

    p (..., 3), rot (..., 3, 3), ref (..., 6), broadcast to one batch shape.
    Returns q (2, ..., 6) (index 0: q5 >= 0, index 1: q5 <= 0) and ok (...).
    """
    a1, a2, a3, d4 = arm.a1, arm.a2, arm.a3, arm.d4
    approach = rot[..., :, 2]  # (..., 3)
    wc = p - arm.wrist_to_ball * approach  # (..., 3) wrist centre, world
    wx, wy, wz = wc[..., 0], wc[..., 1], wc[..., 2] - arm.base_height

    # S: the wrist centre lies in the arm's vertical plane (no lateral offsets in the model).
    rho = np.hypot(wx, wy)
    q1 = np.where(rho > _SHOULDER_SINGULAR, np.arctan2(wy, wx), ref[..., 0])

    # L, U in frame 1 (x1 radial outward from the L axis, y1 pointing down). The forearm from
    # the U axis to the wrist centre is a3 along x3 plus |d4| perpendicular to it: one rigid
    # link of length l3 at a fixed angle gamma from x3.
    u = np.cos(q1) * wx + np.sin(q1) * wy - a1
    v = -wz
    l3 = np.hypot(a3, d4)
    gamma = np.arctan2(-d4, a3)
    cos_psi = (u * u + v * v - a2 * a2 - l3 * l3) / (2.0 * a2 * l3)
    ok = np.abs(cos_psi) <= 1.0 + _REACH_TOL
    psi = np.arccos(np.clip(cos_psi, -1.0, 1.0))  # elbow-up: psi in [0, pi]
    q3 = gamma - psi
    q2 = np.arctan2(v, u) - np.arctan2(l3 * np.sin(psi), a2 + l3 * np.cos(psi))

    # Wrist: R_3^6 = Rz(q4) Ry(-q5) Rz(q6) Rx(pi) for this table (Rx(pi/2) Rz(q5) Rx(-pi/2)
    # is a rotation about -y); so M = R_3^6 Rx(pi) is a z-y-z Euler product.
    dh = arm.dh_table
    r03 = np.eye(3)
    for i, qi in enumerate((q1, q2, q3)):
        r03 = r03 @ _dh_matrices(qi, *dh[i, 1:])[..., :3, :3]  # (..., 3, 3)
    m = np.swapaxes(r03, -1, -2) @ rot * np.array([1.0, -1.0, -1.0])  # (..., 3, 3)
    sin5 = np.hypot(m[..., 0, 2], m[..., 1, 2])
    singular = sin5 < _WRIST_SINGULAR
    qs = []
    for sigma in (1.0, -1.0):
        q5 = np.arctan2(sigma * sin5, m[..., 2, 2])
        q4 = np.where(singular, ref[..., 3], np.arctan2(-sigma * m[..., 1, 2], -sigma * m[..., 0, 2]))
        # q6 from the residual Rz(q6) = Ry(q5) Rz(-q4) M: exact even near the singularity,
        # where q4 from the atan2 above is noise.
        n = rot_y(q5) @ rot_z(-q4) @ m  # (..., 3, 3)
        q6 = np.arctan2(n[..., 1, 0], n[..., 0, 0])
        qs.append(np.stack([q1, q2, q3, q4, q5, q6], axis=-1))
    q = _wrap_into_range(np.stack(qs), ref, arm)  # (2, ..., 6)
    return q, ok


def _flip_cost(q: np.ndarray, ref: np.ndarray, arm: HP6) -> np.ndarray:
    """Preference among wrist flips: within the wrist limits first, then nearest ``ref``."""
    margin = joint_limit_margin(q, arm=arm)[..., 3:]  # (..., 3)
    beyond = np.sum(np.clip(-margin, 0.0, None), axis=-1)
    return 1e3 * beyond + np.sum((q[..., 3:] - ref[..., 3:]) ** 2, axis=-1)


def _prepare_pose(position: Any, rotation: Any, q_ref: Any, arm: HP6):
    p = as_float_array(position, "position", last_dim=3, max_abs=MAX_MAGNITUDE)
    rot = _orientation(rotation, p, arm, "rotation")
    batch = _broadcast("position", p.shape[:-1], "rotation", rot.shape[:-2])
    if q_ref is None:
        ref = arm.q0
    else:
        ref = _check_q(q_ref, "q_ref")
        batch = _broadcast("position/rotation", batch, "q_ref", ref.shape[:-1])
    p = np.broadcast_to(p, batch + (3,))
    rot = np.broadcast_to(rot, batch + (3, 3))
    ref = np.broadcast_to(ref, batch + (6,))
    return p, rot, ref


def inverse_kinematics(
    position: Any, rotation: Any, q_ref: Any = None, *, arm: HP6 | None = None
) -> IKSolution:
    """Analytic IK of the tool pose: front, elbow-up arm; wrist flip and wraps nearest ``q_ref``.

    Parameters
    ----------
    position : array_like, shape (..., 3)
        Ball-centre positions in the world frame [m].
    rotation : array_like, shape (..., 3, 3), or OrientationLaw
        Tool orientations in the world frame (broadcast against ``position``), or a law
        giving them for the positions.
    q_ref : array_like, shape (..., 6), optional
        Reference joint vector [rad] (default: the mastering pose). Each joint is shifted
        by the multiple of 2 pi that keeps it inside its range and nearest its reference;
        of the two wrist flips, the one within the wrist limits and nearest in (q4, q5, q6)
        is returned.
    arm : HP6, optional
        Robot model.

    Returns
    -------
    IKSolution
        ``q`` (..., 6) DH angles [rad] (NaN where unreachable) and ``ok`` (...) bool.
        Joint limits are not applied here (see :func:`joint_limit_margin`).
    """
    arm = check_arm(arm)
    p, rot, ref = _prepare_pose(position, rotation, q_ref, arm)
    cands, ok = _ik_candidates(p, rot, ref, arm)
    pick = _flip_cost(cands[1], ref, arm) < _flip_cost(cands[0], ref, arm)  # (...)
    q = np.where(pick[..., None], cands[1], cands[0])
    q = np.where(ok[..., None], q, np.nan)
    return IKSolution(q, ok)


# ----------------------------------------------------------------------------- limits


def to_controller(q: Any, *, arm: HP6 | None = None) -> np.ndarray:
    """DH angles -> controller (pendant) angles ``s * (q - q0)`` [rad], shape (..., 6)."""
    arm = check_arm(arm)
    return arm.signs * (_check_q(q) - arm.q0)


def from_controller(q_controller: Any, *, arm: HP6 | None = None) -> np.ndarray:
    """Controller angles -> DH angles ``q0 + s * q_c`` [rad], shape (..., 6)."""
    arm = check_arm(arm)
    return arm.q0 + arm.signs * _check_q(q_controller, "q_controller")


def joint_limit_margin(q: Any, *, arm: HP6 | None = None) -> np.ndarray:
    """Distance of each joint to its nearer limit [rad]; negative when beyond it.

    Parameters
    ----------
    q : array_like, shape (..., 6)
        DH joint angles [rad]; NaN allowed (gives NaN).
    arm : HP6, optional
        Robot model.

    Returns
    -------
    numpy.ndarray, shape (..., 6)
    """
    arm = check_arm(arm)
    qc = arm.signs * (as_float_array(q, "q", last_dim=6, allow_nonfinite=True) - arm.q0)
    return np.minimum(qc - arm.lower_limits, arm.upper_limits - qc)


# ----------------------------------------------------------------------------- points


@dataclass(frozen=True)
class PointReach:
    """Result of :func:`reach_check` for a batch of points (shapes ``(...)`` = the points' batch).

    Attributes
    ----------
    ok : numpy.ndarray of bool, shape (...)
        Reachable and every joint within its limits (by at least the requested margin).
    ik_ok : numpy.ndarray of bool, shape (...)
        Geometrically reachable.
    q : numpy.ndarray, shape (..., 6)
        DH joint angles [rad] (NaN where unreachable).
    limit_margin : numpy.ndarray, shape (..., 6)
        Per-joint distance to the nearer limit [rad], negative beyond it.
    wrist_sin : numpy.ndarray, shape (...)
        ``|sin q5|``: 0 at the wrist singularity, 1 farthest from it.
    elbow_sin : numpy.ndarray, shape (...)
        ``|sin psi|`` of the elbow angle between upper arm and forearm: 0 when the arm is
        fully stretched or folded (elbow singularity).
    """

    ok: np.ndarray
    ik_ok: np.ndarray
    q: np.ndarray
    limit_margin: np.ndarray
    wrist_sin: np.ndarray
    elbow_sin: np.ndarray


def reach_check(
    points: Any,
    orientation: Any,
    *,
    arm: HP6 | None = None,
    min_limit_margin: float = 0.0,
) -> PointReach:
    """Can the arm hold the tool at these points in the given orientation, within its limits?

    Parameters
    ----------
    points : array_like, shape (..., 3) or (3,)
        Ball-centre positions in the world frame [m].
    orientation : array_like, shape (..., 3, 3), or OrientationLaw
        Tool orientations, or the law giving them for the points (the throw's:
        :data:`dmpmanifold.tasks.throw.holder.HOLDER_ORIENTATION`).
    arm : HP6, optional
        Robot model.
    min_limit_margin : float
        Required distance to every joint limit [rad].

    Returns
    -------
    PointReach
    """
    arm = check_arm(arm)
    p = as_float_array(points, "points", last_dim=3, max_abs=MAX_MAGNITUDE)
    rot = _orientation(orientation, p, arm)
    q, ik_ok = inverse_kinematics(p, rot, arm=arm)
    margin = joint_limit_margin(q, arm=arm)
    with np.errstate(invalid="ignore"):
        ok = ik_ok & np.all(margin >= min_limit_margin, axis=-1)
    return PointReach(
        ok=ok,
        ik_ok=ik_ok,
        q=q,
        limit_margin=margin,
        wrist_sin=np.abs(np.sin(q[..., 4])),
        elbow_sin=_elbow_sin(q, arm),
    )


def _elbow_sin(q: np.ndarray, arm: HP6) -> np.ndarray:
    # psi = gamma - q3 is the angle between the upper arm and the L-to-wrist forearm link.
    return np.abs(np.sin(np.arctan2(-arm.d4, arm.a3) - q[..., 2]))


# ----------------------------------------------------------------------------- trajectories


@dataclass(frozen=True)
class JointTrajectory:
    """Joint-space version of a Cartesian trajectory (batch shape ``B`` = () or (n_batch,)).

    Attributes
    ----------
    times : numpy.ndarray, shape (n_steps,)
        Sample times [s].
    q : numpy.ndarray, shape (*B, n_steps, 6)
        DH joint angles [rad], continuous in time (unwrapped); NaN where IK failed.
    qdot : numpy.ndarray, shape (*B, n_steps, 6)
        Joint velocities [rad/s] by ``np.gradient`` over ``times``.
    ik_ok : numpy.ndarray of bool, shape (*B, n_steps)
        Per-sample IK success.
    """

    times: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    ik_ok: np.ndarray


def _check_times_positions(times: Any, positions: Any) -> tuple[np.ndarray, np.ndarray]:
    t = as_float_array(times, "times", ndim=1, min_len=2, max_abs=MAX_MAGNITUDE)
    if np.any(np.diff(t) <= 0):
        raise ValidationError("times must be strictly increasing")
    p = as_float_array(positions, "positions", ndim=(2, 3), last_dim=3, max_abs=MAX_MAGNITUDE)
    if p.shape[-2] != t.shape[0]:
        raise ValidationError(
            f"positions must have n_steps = len(times) = {t.shape[0]} samples, got shape {p.shape}"
        )
    return t, p


def _fill_gaps(q: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Replace invalid samples by the previous valid one (leading ones by the first valid).

    q (..., n, 6), valid (..., n). Keeps np.unwrap from spreading NaN along the time axis.
    """
    n = valid.shape[-1]
    idx = np.where(valid, np.arange(n), -1)
    idx = np.maximum.accumulate(idx, axis=-1)
    first = np.argmax(valid, axis=-1)[..., None]
    idx = np.where(idx < 0, first, idx)  # (..., n)
    return np.take_along_axis(q, idx[..., None], axis=-2)


def _wrist_step(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Squared wrist-joint change between samples, each angle taken modulo 2 pi."""
    d = a[..., 3:] - b[..., 3:]
    d = (d + np.pi) % _TWO_PI - np.pi
    return np.sum(d * d, axis=-1)


def _continuous_families(c: np.ndarray) -> np.ndarray:
    """Relabel the two wrist flips sample by sample so that each label moves continuously.

    The IK labels solutions by the sign of q5, so a wrist that bends through straight
    (q5 = 0, harmless for the in-plane bends of a throw) would switch label and jump R and T
    by pi. Between consecutive samples we swap the labels when the crossed pairing is the
    closer one; the running parity of the swaps (a cumulative sum, no loop over samples)
    gives the relabelling. c (2, ..., n, 6) -> (2, ..., n, 6).
    """
    now, before = c[..., 1:, :], c[..., :-1, :]  # (2, ..., n - 1, 6)
    same = _wrist_step(now[0], before[0]) + _wrist_step(now[1], before[1])
    cross = _wrist_step(now[0], before[1]) + _wrist_step(now[1], before[0])
    swap = cross < same  # (..., n - 1)
    parity = np.cumsum(swap, axis=-1) % 2 == 1
    parity = np.concatenate([np.zeros(parity.shape[:-1] + (1,), bool), parity], axis=-1)[..., None]
    return np.stack([np.where(parity, c[1], c[0]), np.where(parity, c[0], c[1])])


def joint_trajectory(
    times: Any,
    positions: Any,
    orientation: Any,
    *,
    q_ref: Any = None,
    arm: HP6 | None = None,
) -> JointTrajectory:
    """Joint angles and velocities along a Cartesian tool trajectory (or a batch of them).

    Parameters
    ----------
    times : array_like, shape (n_steps,)
        Strictly increasing sample times [s], shared by the batch.
    positions : array_like, shape (n_steps, 3) or (n_batch, n_steps, 3)
        Ball-centre positions in the world frame [m].
    orientation : array_like, shape (..., n_steps, 3, 3), or OrientationLaw
        Tool orientations, or the law giving them for the positions.
    q_ref : array_like, shape (6,) or (n_batch, 6), optional
        Reference for the wrist flip and the 2 pi wraps of the first reachable sample
        (default: the mastering pose). From there the solution is followed continuously: the
        wrist flip label is carried across q5 = 0 and the angles are unwrapped in time.
    arm : HP6, optional
        Robot model.

    Returns
    -------
    JointTrajectory
    """
    arm = check_arm(arm)
    t, p = _check_times_positions(times, positions)
    rot = _orientation(orientation, p, arm)
    lead = p.shape[:-1]  # (*B, n_steps)
    if rot.shape[:-2] != lead:
        try:
            rot = np.broadcast_to(rot, lead + (3, 3))
        except ValueError:
            raise ValidationError(f"orientation must have shape {lead + (3, 3)}, got {rot.shape}") from None
    if q_ref is None:
        ref = np.broadcast_to(arm.q0, lead[:-1] + (6,))
    else:
        ref = _check_q(q_ref, "q_ref")
        if ref.shape not in ((6,), lead[:-1] + (6,)):
            raise ValidationError(f"q_ref must have shape (6,) or {lead[:-1] + (6,)}, got {ref.shape}")
        ref = np.broadcast_to(ref, lead[:-1] + (6,))
    ref_t = np.broadcast_to(ref[..., None, :], lead + (6,))

    cands, ok = _ik_candidates(p, rot, ref_t, arm)  # (2, *B, n, 6), (*B, n)
    fam = _continuous_families(np.stack([_fill_gaps(c, ok) for c in cands]))  # (2, *B, n, 6)
    # One family per trajectory, chosen at its first reachable sample like a single pose.
    first = np.argmax(ok, axis=-1)[..., None, None]  # (*B, 1, 1)
    c0 = np.take_along_axis(fam[0], first, axis=-2)[..., 0, :]
    c1 = np.take_along_axis(fam[1], first, axis=-2)[..., 0, :]
    pick = _flip_cost(c1, ref, arm) < _flip_cost(c0, ref, arm)  # (*B,)
    q = np.where(pick[..., None, None], fam[1], fam[0])  # (*B, n, 6)
    q = np.unwrap(q, axis=-2)
    q = np.where(ok[..., None], q, np.nan)
    qdot = np.gradient(q, t, axis=-2)
    return JointTrajectory(times=t, q=q, qdot=qdot, ik_ok=ok)


@dataclass(frozen=True)
class ReachabilityReport:
    """Verdict on trajectories (batch shape ``B`` = () for one trajectory, (n_batch,) for many).

    Attributes
    ----------
    ok : bool or numpy.ndarray of bool, shape B
        Every sample reachable, within limits (by the requested margin) and speeds.
    ik_ok : bool or numpy.ndarray of bool, shape B
        Every sample geometrically reachable.
    n_ik_failed : int or numpy.ndarray of int, shape B
        Number of unreachable samples.
    limit_margin : numpy.ndarray, shape (*B, 6)
        Per joint, the minimum over time of the distance to the nearer limit [rad]; negative
        = violated. NaN if no sample is reachable.
    speed_ratio : numpy.ndarray, shape (*B, 6)
        Per joint, max over time of ``|qdot| / speed limit``; > 1 = too fast.
    worst_joint : int or numpy.ndarray of int, shape B
        Index (0 = S ... 5 = T) of the joint nearest to (or furthest beyond) a position or
        speed limit, measured as ``max(1 - margin / half_range, speed_ratio)``.
    worst_time : float or numpy.ndarray, shape B
        Time of that worst sample [s] (``times[0]`` if no sample is reachable).
    wrist_sin_min : float or numpy.ndarray, shape B
        Minimum over time of ``|sin q5|`` (distance from the wrist singularity).
    elbow_sin_min : float or numpy.ndarray, shape B
        Minimum over time of ``|sin psi|`` (distance from the stretched/folded elbow).
    reason : str or tuple of str
        "ok" or a human-readable account of every failure.
    trajectory : JointTrajectory or None
        The joint trajectory that was checked (None with ``keep_trajectory=False``).
    """

    ok: Any
    ik_ok: Any
    n_ik_failed: Any
    limit_margin: np.ndarray
    speed_ratio: np.ndarray
    worst_joint: Any
    worst_time: Any
    wrist_sin_min: Any
    elbow_sin_min: Any
    reason: Any
    trajectory: JointTrajectory | None


def check_trajectory(
    times: Any,
    positions: Any,
    orientation: Any,
    *,
    q_ref: Any = None,
    arm: HP6 | None = None,
    min_limit_margin: float = 0.0,
    max_speed_ratio: float = 1.0,
    keep_trajectory: bool = True,
    chunk_samples: int = 200_000,
) -> ReachabilityReport:
    """Check that the arm can execute Cartesian tool trajectories: reach, joint limits, speeds.

    Parameters
    ----------
    times : array_like, shape (n_steps,)
        Strictly increasing sample times [s].
    positions : array_like, shape (n_steps, 3) or (n_batch, n_steps, 3)
        Ball-centre positions in the world frame [m].
    orientation : array_like, shape of ``positions`` + (3, 3), or OrientationLaw
        Tool orientations, or the law giving them for the positions (evaluated chunk by
        chunk, so a batch of any size needs no (n_batch, n_steps, 3, 3) array).
    q_ref : array_like, shape (6,) or (n_batch, 6), optional
        See :func:`joint_trajectory`.
    arm : HP6, optional
        Robot model.
    min_limit_margin : float
        Required distance to every position limit [rad].
    max_speed_ratio : float
        Allowed ``|qdot| / limit`` (e.g. 0.8 to keep 20 % reserve).
    keep_trajectory : bool
        Keep the joint trajectory in the report (False saves memory for large batches).
    chunk_samples : int
        Trajectories are processed in groups of about this many samples, which bounds the
        working memory (a few hundred bytes per sample) for batches of any size.

    Returns
    -------
    ReachabilityReport
    """
    arm = check_arm(arm)
    t, p = _check_times_positions(times, positions)
    single = p.ndim == 2
    p = p[None] if single else p  # (n_batch, n_steps, 3)
    law = orientation if callable(orientation) else None
    rot = None
    if law is None:
        rot = _orientation(orientation, p, arm)
        rot = rot[None] if single and rot.ndim == 3 else rot
        if rot.shape != p.shape + (3,):
            want = p.shape[1:] if single else p.shape
            raise ValidationError(f"orientation must have shape {want + (3,)}, got {np.shape(orientation)}")
    ref = arm.q0 if q_ref is None else _check_q(q_ref, "q_ref")
    if ref.shape not in ((6,), (p.shape[0], 6)):
        raise ValidationError(f"q_ref must have shape (6,) or ({p.shape[0]}, 6), got {ref.shape}")
    ref = np.broadcast_to(ref, (p.shape[0], 6))
    min_limit_margin = float(min_limit_margin)
    max_speed_ratio = float(max_speed_ratio)
    if not np.isfinite(min_limit_margin):
        raise ValidationError(f"min_limit_margin must be finite, got {min_limit_margin!r}")
    if not max_speed_ratio > 0:
        raise ValidationError(f"max_speed_ratio must be > 0, got {max_speed_ratio!r}")

    per_chunk = max(1, int(chunk_samples) // t.shape[0])
    parts, trajs = [], []
    for lo in range(0, p.shape[0], per_chunk):  # groups of trajectories, not samples
        hi = lo + per_chunk
        traj = joint_trajectory(t, p[lo:hi], law if rot is None else rot[lo:hi], q_ref=ref[lo:hi], arm=arm)
        parts.append(_trajectory_stats(traj, p[lo:hi], arm, min_limit_margin, max_speed_ratio))
        if keep_trajectory:
            trajs.append(traj)
    stats = {k: np.concatenate([part[k] for part in parts]) for k in parts[0]}
    traj = None
    if keep_trajectory:
        traj = JointTrajectory(
            times=t,
            q=np.concatenate([tr.q for tr in trajs]),
            qdot=np.concatenate([tr.qdot for tr in trajs]),
            ik_ok=np.concatenate([tr.ik_ok for tr in trajs]),
        )
    if single:
        # one trajectory in, scalars out (per-joint arrays stay arrays)
        scalars = {k: (v[0] if v.ndim > 1 or v.dtype == object else v[0].item()) for k, v in stats.items()}
        if traj is not None:
            traj = JointTrajectory(times=t, q=traj.q[0], qdot=traj.qdot[0], ik_ok=traj.ik_ok[0])
        return ReachabilityReport(**scalars, trajectory=traj)
    stats["reason"] = tuple(stats["reason"].tolist())
    return ReachabilityReport(**stats, trajectory=traj)


def _trajectory_stats(
    traj: JointTrajectory, p: np.ndarray, arm: HP6, min_margin: float, max_ratio: float
) -> dict[str, np.ndarray]:
    """Per-trajectory summary of a batch (n_batch, n_steps, ...) joint trajectory."""
    t, q, qdot, ok_t = traj.times, traj.q, traj.qdot, traj.ik_ok
    valid = ok_t[..., None]  # (n_batch, n_steps, 1)
    margin_t = joint_limit_margin(q, arm=arm)  # (n_batch, n_steps, 6)
    ratio_t = np.abs(qdot) / arm.speed_limits  # (n_batch, n_steps, 6)
    any_valid = np.any(ok_t, axis=-1)  # (n_batch,)
    # qdot is NaN next to an IK failure (np.gradient spreads it): those samples cannot judge speed
    finite_ratio = valid & np.isfinite(ratio_t)
    margin = np.where(any_valid[:, None], np.min(np.where(valid, margin_t, np.inf), axis=-2), np.nan)
    ratio = np.where(any_valid[:, None], np.max(np.where(finite_ratio, ratio_t, 0.0), axis=-2), np.nan)

    # One scale for "how close to a limit" across position and speed: 1 = at the limit.
    half_range = 0.5 * (arm.upper_limits - arm.lower_limits)
    usage = np.maximum(1.0 - margin_t / half_range, ratio_t)  # (n_batch, n_steps, 6)
    usage = np.where(valid & np.isfinite(usage), usage, -np.inf)
    worst = np.argmax(usage.reshape(usage.shape[0], -1), axis=-1)  # (n_batch,)
    worst_step, worst_joint = np.divmod(worst, 6)

    wrist_sin = np.min(np.where(ok_t, np.abs(np.sin(q[..., 4])), np.inf), axis=-1)
    elbow_sin = np.min(np.where(ok_t, _elbow_sin(q, arm), np.inf), axis=-1)

    ik_ok = np.all(ok_t, axis=-1)
    with np.errstate(invalid="ignore"):
        within = np.all(margin >= min_margin, axis=-1) & np.all(ratio <= max_ratio, axis=-1)
    reasons = _reasons(
        t, ok_t, margin, ratio, margin_t, ratio_t, positions=p, min_margin=min_margin, max_ratio=max_ratio
    )
    return {
        "ok": ik_ok & within,
        "ik_ok": ik_ok,
        "n_ik_failed": np.sum(~ok_t, axis=-1),
        "limit_margin": margin,
        "speed_ratio": ratio,
        "worst_joint": worst_joint,
        "worst_time": t[worst_step],
        "wrist_sin_min": np.where(any_valid, wrist_sin, np.nan),
        "elbow_sin_min": np.where(any_valid, elbow_sin, np.nan),
        "reason": np.array(reasons, dtype=object),
    }


def _reasons(
    t: np.ndarray,
    ok_t: np.ndarray,
    margin: np.ndarray,
    ratio: np.ndarray,
    margin_t: np.ndarray,
    ratio_t: np.ndarray,
    *,
    positions: np.ndarray,
    min_margin: float,
    max_ratio: float,
) -> list[str]:
    """One message per trajectory; the loop runs over trajectories, not samples."""
    out = []
    for b in range(ok_t.shape[0]):
        parts = []
        bad = ~ok_t[b]
        if bad.any():
            i = int(np.argmax(bad))
            x, y, z = positions[b, i]
            parts.append(
                f"IK failed at {int(bad.sum())} of {bad.size} samples "
                f"(first at t={t[i]:.3f} s, position ({x:.3f}, {y:.3f}, {z:.3f}) m)"
            )
        if ok_t[b].any():
            for j in range(6):
                if margin[b, j] < min_margin:
                    i = int(np.nanargmin(np.where(ok_t[b], margin_t[b, :, j], np.inf)))
                    what = "beyond its limit by" if margin[b, j] < 0 else "within the required margin, at"
                    amount = -margin[b, j] if margin[b, j] < 0 else margin[b, j]
                    parts.append(
                        f"joint {JOINT_NAMES[j]} {what} {np.degrees(amount):.1f} deg at t={t[i]:.3f} s"
                    )
                if ratio[b, j] > max_ratio:
                    i = int(np.nanargmax(np.where(ok_t[b], ratio_t[b, :, j], -np.inf)))
                    parts.append(
                        f"joint {JOINT_NAMES[j]} speed {ratio[b, j]:.2f} x its limit at t={t[i]:.3f} s"
                    )
        out.append("; ".join(parts) if parts else "ok")
    return out
