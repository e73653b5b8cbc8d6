"""Every parameter of the robot cell, with its source or its assumed range.

:class:`CellParameters` holds the values one cell uses; :data:`PARAMETER_TABLE` says for each
field where the value comes from (``source``: a manual, a datasheet, the paper, the repo's
own documented constants) or that it is an ``assumption`` and over which range it could
plausibly lie (``low`` .. ``high``, the range the sensitivity benchmark sweeps).
:func:`parameter_table_markdown` prints it (docs/robot_cell.md carries that print-out).
:data:`PLAUSIBLE_RANGES` holds the wider range each field is accepted in: a value outside is
refused when the parameters are built, named, with what it would be if it was typed in a
smaller or other unit (ms for s, mm for m, g for kg, degrees for rad, percent for a fraction);
:func:`plausible_ranges_markdown` prints those (docs/robot_cell.md carries that too).

Nothing here is fitted to the paper's Table I. The one derived value, the holder's mounting
tilt, is set by the paper's own procedure (the ball goes at the typical throw's peak speed),
computed from the plan's kinematics (:func:`~.release.mount_tilt_for`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from ...._validation import (
    UNIT_SLIPS,
    PlausibleRange,
    as_float_array,
    nonnegative_float,
    plausible_float,
    positive_float,
    real_float,
)
from ....errors import ValidationError
from ..constants import BALL_MASS_KG, BALL_RADIUS_M

__all__ = [
    "DEFAULT_PARAMETERS",
    "PARAMETER_TABLE",
    "PLAUSIBLE_RANGES",
    "CellParameters",
    "ParameterInfo",
    "assumed_parameters",
    "parameter_table_markdown",
    "plausible_ranges_markdown",
]


_MAX_SERVO_DELAY_S = 1.0
"""Upper bound of ``servo_delay_s`` [s]: the controller's reference extends 1 s (plus its filter) past the plan."""

_RADIUS_TOLERANCE_FRACTION = 0.25
"""``ball_radius_tolerance_m`` stays below this fraction of ``ball_radius_m``."""

# Unchecked, a value in the wrong unit ran: ball_radius_m=26 and servo_noise_rad=1e9 failed
# in the throw as "the ball never sat in the cup", link_period_s=25 and smoothing_s=50 threw
# "ok" with a meaningless motion. The ranges are wide (what a cell of this kind could have,
# not what this one has: PARAMETER_TABLE's sweep ranges lie well inside), so a value outside
# is a slip; each says in which unit it may have been typed.
PLAUSIBLE_RANGES: dict[str, PlausibleRange] = {
    "link_period_s": PlausibleRange(0.001, 0.5, "s", hint="ms"),
    "interpolation_period_s": PlausibleRange(0.001, 0.1, "s", hint="ms"),
    "smoothing_s": PlausibleRange(0.0, 0.5, "s", hint="ms"),
    # a delay >= 1 s cut the delayed motion short (the arm held a pose short of the endpoint, silently)
    "servo_delay_s": PlausibleRange(0.0, _MAX_SERVO_DELAY_S, "s", high_open=True, hint="ms"),
    "accel_time_s": PlausibleRange(0.01, 2.0, "s", hint="ms"),
    "speed_scale": PlausibleRange(1e-4, 2.0, hint="%"),
    "servo_frequency_hz": PlausibleRange(1.0, 100.0, "Hz"),
    "joint_friction_nm": PlausibleRange(0.0, 1000.0, "N m", hint="N mm"),
    "joint_damping_nms": PlausibleRange(0.0, 1000.0, "N m s/rad", hint="N mm s/rad"),
    "rim_angle_deg": PlausibleRange(5.0, 80.0, "deg", hint="rad"),
    "mount_tilt_deg": PlausibleRange(-360.0, 360.0, "deg"),
    "holder_friction": PlausibleRange(0.0, 3.0, hint="%"),
    "holder_restitution": PlausibleRange(0.0, 1.0, high_open=True),
    "ball_mass_kg": PlausibleRange(0.001, 6.0, "kg", hint="g"),
    "ball_radius_m": PlausibleRange(0.005, 0.2, "m", hint="mm"),
    "ball_mass_tolerance": PlausibleRange(0.0, 0.5, high_open=True, hint="%"),
    # its upper bound is a fraction of the ball's radius: here that of the default ball
    "ball_radius_tolerance_m": PlausibleRange(0.0, _RADIUS_TOLERANCE_FRACTION * BALL_RADIUS_M, "m", high_open=True,
                                              hint="mm"),
    "holder_friction_sd": PlausibleRange(0.0, 1.0, hint="%"),
    "servo_noise_rad": PlausibleRange(0.0, math.pi, "rad", hint="deg"),
}
"""The range each :class:`CellParameters` field is accepted in (each joint, for the two
vectors; ``mount_tilt_deg`` None is always accepted; ``ball_radius_tolerance_m`` below a
quarter of ``ball_radius_m``, the entry's bound being that of the default 26 mm ball)."""

_RANGE_REASONS: dict[str, str] = {
    "link_period_s": "host links stream at 1 ms (a fast fieldbus) to a few hundred ms",
    "interpolation_period_s": "a whole number of the engine's 1 ms steps; controllers interpolate at ms",
    "smoothing_s": "a controller's filter is tens of ms; half a second would smear the whole throw",
    "servo_delay_s": "the controller's reference runs only ~1 s past the plan's end",
    "accel_time_s": "an industrial joint reaches its rated speed in tens to hundreds of ms",
    "speed_scale": "a fraction of the rated speeds; twice them is beyond any drive",
    "servo_frequency_hz": "position-loop bandwidths of industrial servos",
    "joint_friction_nm": "each joint; 1 kN m of friction is beyond a 6 kg-payload arm's drives",
    "joint_damping_nms": "each joint; as the friction",
    "rim_angle_deg": "below 5 deg the holder is a flat plate, above 80 deg a tube",
    "mount_tilt_deg": "an angle beyond a full turn is a slip",
    "holder_friction": "dry friction coefficients lie below ~1.5 (sticky rubber up to ~3)",
    "holder_restitution": "1 is a perfectly elastic bounce",
    "ball_mass_kg": "a gram up to the HP6's 6 kg payload",
    "ball_radius_m": "a ball of 1 cm to 40 cm diameter",
    "ball_mass_tolerance": "a fraction of the mass: 0.5 is +- 50 %",
    "ball_radius_tolerance_m": "below a quarter of `ball_radius_m`",
    "holder_friction_sd": "a spread as large as the coefficient itself",
    "servo_noise_rad": "an encoder's step is ~5e-5 rad; half a turn is no servo's noise",
}


@dataclass(frozen=True)
class CellParameters:
    """Parameters of the robot cell (SI units; see :data:`PARAMETER_TABLE` for sources).

    Attributes
    ----------
    link_period_s : float
        Period at which the plan is sampled and sent to the controller over the serial link [s].
    interpolation_period_s : float
        The controller's interpolation period (its reference is updated this often) [s].
    smoothing_s : float
        Length of the controller's moving-average acceleration/deceleration filter [s] (0: none).
    servo_delay_s : float
        Delay from the controller's interpolated reference to the servo amplifiers [s], < 1 s.
    accel_time_s : float
        Time a joint takes to reach its rated speed at its acceleration limit [s]:
        ``a_max = v_max / accel_time_s`` per joint.
    speed_scale : float
        Joint speed limits as a fraction of the datasheet speeds (1: the rated speeds).
    servo_frequency_hz : float
        Closed-loop bandwidth of the joint servos [Hz] (gains scale from the engine's 12 Hz design).
    joint_friction_nm : tuple of 6 float
        Coulomb friction per joint S..T (MuJoCo ``frictionloss``) [N m].
    joint_damping_nms : tuple of 6 float
        Viscous friction per joint [N m s/rad].
    rim_angle_deg : float
        Angle between the cup's axis and the normal at its rim contact [deg]: the ball stays
        while the force the cup must exert lies within this cone.
    mount_tilt_deg : float or None
        Tilt of the cup's axis from the tool axis about the wrist's pitch axis [deg]; None:
        set by the paper's procedure (:func:`~.release.mount_tilt_for`).
    holder_friction : float
        Sliding friction coefficient ball-holder [-].
    holder_restitution : float
        Coefficient of restitution ball-holder [-] (sets the contact's damping ratio).
    ball_mass_kg, ball_radius_m : float
        Nominal ball mass [kg] and radius [m].
    ball_mass_tolerance, ball_radius_tolerance_m : float
        Throw-to-throw variation: uniform within +- this fraction of the mass [-], +- this
        radius [m].
    holder_friction_sd : float
        Throw-to-throw standard deviation of the holder friction [-].
    servo_noise_rad : float
        Standard deviation of white noise on each joint's interpolated reference [rad].

    Raises
    ------
    ValidationError
        A field not a finite real number (a bool, a string), or outside its
        :data:`PLAUSIBLE_RANGES` entry: one line naming it, its value, unit and range and, for
        a value that reads as one in ms, mm, g, degrees/radians or percent, what that is in
        the right unit. Checked when built, so :meth:`with_` checks too.
    """

    link_period_s: float = 0.025
    interpolation_period_s: float = 0.004
    smoothing_s: float = 0.05
    servo_delay_s: float = 0.008
    accel_time_s: float = 0.25
    speed_scale: float = 1.0
    servo_frequency_hz: float = 12.0
    joint_friction_nm: tuple[float, ...] = (20.0, 20.0, 10.0, 2.0, 2.0, 1.0)
    joint_damping_nms: tuple[float, ...] = (10.0, 10.0, 5.0, 0.5, 0.5, 0.2)
    rim_angle_deg: float = 35.0
    mount_tilt_deg: float | None = None
    holder_friction: float = 0.8
    holder_restitution: float = 0.1
    ball_mass_kg: float = BALL_MASS_KG
    ball_radius_m: float = BALL_RADIUS_M
    ball_mass_tolerance: float = 0.05
    ball_radius_tolerance_m: float = 0.0005
    holder_friction_sd: float = 0.1
    servo_noise_rad: float = 2e-5

    def __post_init__(self) -> None:
        # the project's scalar checks: a NumPy real (np.float32(1e-5), a value read from an
        # array) is a number like any other, a bool or a string ("0.1") is not
        for name in ("link_period_s", "interpolation_period_s", "accel_time_s", "speed_scale", "servo_frequency_hz",
                     "rim_angle_deg", "ball_mass_kg", "ball_radius_m"):
            object.__setattr__(self, name, positive_float(getattr(self, name), f"CellParameters.{name}"))
        for name in ("smoothing_s", "servo_delay_s", "holder_friction", "holder_restitution", "ball_mass_tolerance",
                     "ball_radius_tolerance_m", "holder_friction_sd", "servo_noise_rad"):
            object.__setattr__(self, name, nonnegative_float(getattr(self, name), f"CellParameters.{name}"))
        for name in ("joint_friction_nm", "joint_damping_nms"):
            raw = getattr(self, name)
            v = as_float_array(raw, f"CellParameters.{name}", ndim=1)  # refuses strings, bools, NaN
            if v.shape != (6,) or not np.all(v >= 0):
                raise ValidationError(f"CellParameters.{name} must hold 6 finite numbers >= 0 (joints S..T), got {raw!r}")
            object.__setattr__(self, name, tuple(float(x) for x in v))  # a tuple: the parameters stay hashable
        if self.mount_tilt_deg is not None:  # None: set by the paper's procedure
            object.__setattr__(self, "mount_tilt_deg", real_float(self.mount_tilt_deg, "CellParameters.mount_tilt_deg"))
        self._check_plausible()
        if self.interpolation_period_s < 0.001 - 1e-12 or abs(self.interpolation_period_s / 0.001 - round(self.interpolation_period_s / 0.001)) > 1e-6:
            raise ValidationError("CellParameters.interpolation_period_s must be a whole number of 1 ms engine steps, "
                                  f"got {self.interpolation_period_s}")
        if self.link_period_s < self.interpolation_period_s:
            raise ValidationError(f"CellParameters.link_period_s ({self.link_period_s} s) must be >= the interpolation "
                                  f"period ({self.interpolation_period_s} s)")

    def _check_plausible(self) -> None:
        """Each field in :data:`PLAUSIBLE_RANGES`, in field order (the types already checked)."""
        for f in fields(self):
            value, plausible = getattr(self, f.name), PLAUSIBLE_RANGES[f.name]
            if value is None:  # mount_tilt_deg: set by the paper's procedure
                continue
            if f.name == "ball_radius_tolerance_m":  # this bound follows the ball
                plausible = replace(plausible, high=_RADIUS_TOLERANCE_FRACTION * self.ball_radius_m)
            if isinstance(value, tuple):
                for i, x in enumerate(value):
                    plausible_float(x, f"CellParameters.{f.name}[{i}]", plausible)
            else:
                plausible_float(value, f"CellParameters.{f.name}", plausible)

    def with_(self, **changes: Any) -> CellParameters:
        """A copy with some fields changed (checked again)."""
        unknown = sorted(set(changes) - {f.name for f in fields(self)})
        if unknown:
            raise ValidationError(f"unknown cell parameter(s) {unknown}; known: {', '.join(f.name for f in fields(self))}")
        return replace(self, **changes)

    def without_variation(self) -> CellParameters:
        """The same cell with every throw-to-throw variation switched off (a deterministic cell)."""
        return self.with_(ball_mass_tolerance=0.0, ball_radius_tolerance_m=0.0, holder_friction_sd=0.0, servo_noise_rad=0.0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe record."""
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v) for f in fields(self)}


DEFAULT_PARAMETERS = CellParameters()
"""The cell as documented in docs/robot_cell.md."""


@dataclass(frozen=True)
class ParameterInfo:
    """Where one parameter's value comes from.

    Attributes
    ----------
    name, unit : str
    kind : str
        ``"source"`` (documented value) or ``"assumption"``.
    source : str
        The document, or why the assumed value is plausible.
    low, high : float or None
        Plausible range of an assumption (what the sensitivity sweep covers); None for a
        sourced value or a vector parameter that is scaled instead (``scale_low`` .. ``scale_high``).
    """

    name: str
    unit: str
    kind: str
    source: str
    low: float | None = None
    high: float | None = None


PARAMETER_TABLE: tuple[ParameterInfo, ...] = (
    ParameterInfo("link_period_s", "s", "assumption",
                  "paper: motion streamed to the NX100 over MotoCom (serial/Ethernet host link); its command rate is "
                  "not given. Host-link motion commands run at tens of ms", 0.010, 0.080),
    ParameterInfo("interpolation_period_s", "s", "assumption",
                  "industrial controllers interpolate at a few ms; not stated for the NX100 in our sources", 0.001, 0.012),
    ParameterInfo("smoothing_s", "s", "assumption",
                  "acceleration/deceleration filter of the controller's interpolator (moving average); 0 = none",
                  0.0, 0.15),
    ParameterInfo("servo_delay_s", "s", "assumption", "reference-to-amplifier latency of a digital servo", 0.002, 0.020),
    ParameterInfo("accel_time_s", "s", "assumption",
                  "time to rated joint speed; manipulator acceleration limits are not published on the HP6 datasheet",
                  0.10, 0.50),
    ParameterInfo("speed_scale", "-", "source",
                  "joint speed limits = the HP6 spec-sheet speeds of docs/constants.md (S 170, L 170, U 175, R 340, "
                  "B 340, T 520 deg/s; from memory, not verified) x this scale"),
    ParameterInfo("servo_frequency_hz", "Hz", "assumption",
                  "the engine's servo design (robots/hp6_mjcf.py: 12 Hz, critically damped, on the model's inertias)",
                  6.0, 20.0),
    ParameterInfo("joint_friction_nm", "N m", "assumption",
                  "Coulomb friction of harmonic/RV gear joints: a few % of rated torque; swept as a scale 0..2", 0.0, 2.0),
    ParameterInfo("joint_damping_nms", "N m s/rad", "assumption", "viscous joint friction; swept as a scale 0..3", 0.0, 3.0),
    ParameterInfo("rim_angle_deg", "deg", "assumption",
                  "a shallow cup (ball sits on a ring 0.82 r below its centre); the paper gives no holder drawing",
                  25.0, 50.0),
    ParameterInfo("mount_tilt_deg", "deg", "source",
                  "derived by the paper's procedure (4.1: the holder set so the ball leaves at the peak speed), "
                  "on the typical throw's plan"),
    ParameterInfo("holder_friction", "-", "assumption",
                  "rubber-like soft ball on metal/plastic, handbook range of dry friction 0.5-1.2", 0.5, 1.2),
    ParameterInfo("holder_restitution", "-", "assumption",
                  "clay/gel ball: hardly bounces (paper 4.1: it stays where it lands)", 0.02, 0.4),
    ParameterInfo("ball_mass_kg", "kg", "source", "paper 4.1 (90 g; docs/constants.md)"),
    ParameterInfo("ball_radius_m", "m", "source", "paper 4.1 (26 mm; docs/constants.md)"),
    ParameterInfo("ball_mass_tolerance", "-", "assumption", "hand-made clay balls: +- a few % of the mass", 0.0, 0.10),
    ParameterInfo("ball_radius_tolerance_m", "m", "assumption", "hand-made clay balls: +- about a millimetre", 0.0, 0.0015),
    ParameterInfo("holder_friction_sd", "-", "assumption", "surface state from throw to throw (dust, clay residue)", 0.0, 0.2),
    ParameterInfo("servo_noise_rad", "rad", "assumption",
                  "encoder quantisation and servo jitter: order of the 17-bit encoder step (5e-5 rad)", 0.0, 2e-4),
)
"""Source or assumed range of every :class:`CellParameters` field (same order)."""


def assumed_parameters() -> tuple[ParameterInfo, ...]:
    """The assumptions with a range (what the sensitivity table sweeps)."""
    return tuple(p for p in PARAMETER_TABLE if p.kind == "assumption" and p.low is not None)


def parameter_table_markdown(params: CellParameters = DEFAULT_PARAMETERS) -> str:
    """The parameter table as Markdown: name, value, unit, sourced/assumed, range, source or reason."""
    rows = ["| parameter | value | unit | kind | range | source / reason |", "|---|---|---|---|---|---|"]
    for info in PARAMETER_TABLE:
        v = getattr(params, info.name)
        value = "derived" if v is None else (", ".join(f"{x:g}" for x in v) if isinstance(v, tuple) else f"{v:g}")
        rng = "" if info.low is None else (f"x{info.low:g} .. x{info.high:g}" if isinstance(v, tuple) else f"{info.low:g} .. {info.high:g}")
        rows.append(f"| `{info.name}` | {value} | {info.unit} | {info.kind} | {rng} | {info.source} |")
    return "\n".join(rows)


def plausible_ranges_markdown() -> str:
    """:data:`PLAUSIBLE_RANGES` as Markdown: name, accepted range, the unit a value outside may be in, why."""
    rows = ["| parameter | accepted range | a value outside: is it in | why this range |", "|---|---|---|---|"]
    for name, plausible in PLAUSIBLE_RANGES.items():
        text = plausible.text()
        if name == "ball_radius_tolerance_m":
            text = f"[0, {_RADIUS_TOLERANCE_FRACTION:g} `ball_radius_m`) m ({text} for the 26 mm ball)"
        slip = "" if plausible.hint is None else UNIT_SLIPS[plausible.hint][1]
        rows.append(f"| `{name}` | {text} | {slip} | {_RANGE_REASONS[name]} |")
    return "\n".join(rows)


if {f.name for f in fields(CellParameters)} != {p.name for p in PARAMETER_TABLE}:  # pragma: no cover - a coding error
    raise RuntimeError("PARAMETER_TABLE must describe every CellParameters field")
if not {f.name for f in fields(CellParameters)} == set(PLAUSIBLE_RANGES) == set(_RANGE_REASONS):  # pragma: no cover
    raise RuntimeError("PLAUSIBLE_RANGES must give a range (and its reason) for every CellParameters field")
