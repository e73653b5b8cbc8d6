"""MJCF of the robot cell: the engine's HP6 cell with joint friction, a contact cup and a free ball.

Built from the ideal engine's MJCF (:func:`dmpmanifold.tasks.throw.engine.mjcf.hp6_mjcf`: the
DH chain, the link inertias and armature, gravity compensation, the 0.3 kg holder as payload,
the ball, floor, mat and camera), changed where the cell differs:

* **Joints**: Coulomb friction (``frictionloss``) and viscous damping per joint
  (``joint_friction_nm``, ``joint_damping_nms``), which the servo has to overcome.
* **Servo gains**: the engine's design scaled to ``servo_frequency_hz``
  (``kp ~ f^2``, ``kv ~ f``).
* **Holder**: the engine's cup never touches the ball (the weld carries it there). Here a ring
  of ``N_RING`` capsules (radius ``RING_CAPSULE_M``) around the cup axis ``m`` (the tool ``z``
  turned by the mounting tilt about the wrist's pitch axis, :mod:`.release`) carries the ball
  by contact. The ring's capsule axes lie on a circle of radius ``(r + c) sin theta`` at
  ``(r + c) cos theta`` below the tool centre along ``m`` (``r`` the nominal ball radius,
  ``c`` the capsule radius, ``theta`` the rim angle), so a nominal ball seated on it has its
  centre at the tool site and the contact normals at ``theta`` from ``m``. A visual dish
  under the ring shows the cup. The ring's geoms have ``priority="2"``: their friction
  (``holder_friction``) and contact damping (from ``holder_restitution``) govern the
  ball-holder contact, the ball's own (soft, sticky) parameters its floor contact.
* **Weld**: kept but inactive (the ball is never latched).

Collision bits: ball ``contype=1, conaffinity=5``, floor 1/1, ring ``contype=4, conaffinity=0``:
the ball touches floor and ring, the ring nothing else.
"""

from __future__ import annotations

import math
import re

import numpy as np

from ....robots.hp6 import HP6
from ....robots.hp6_mjcf import (
    DEFAULT_GAINS,
    SERVO_FREQUENCY_HZ,
    ServoGains,
    fmt_float,
    fmt_vec,
)
from ..engine.mjcf import HOLD_EQUALITY, hp6_mjcf
from .parameters import CellParameters
from .release import cup_axis_tool

__all__ = ["N_RING", "RING_CAPSULE_M", "RING_PREFIX", "cell_gains", "cell_mjcf", "contact_solref", "seat_offset_m"]

N_RING = 12
"""Capsules of the ring (edges of a regular polygon, tangent at their midpoints)."""

RING_CAPSULE_M = 0.004
"""Capsule radius of the ring [m]."""

RING_PREFIX = "cup_ring"
"""Geom names of the ring start with this."""

CONTACT_TIME_CONSTANT_S = 0.004
"""Time constant of the ball-holder contact (MuJoCo ``solref[0]``) [s]: soft, >= 2 engine steps."""


def contact_solref(restitution: float) -> tuple[float, float]:
    """``solref = (time constant, damping ratio)`` of a contact with coefficient of restitution ``e``.

    A linear spring-damper contact rebounds with ``e = exp(-zeta pi / sqrt(1 - zeta^2))``, so
    ``zeta = -ln e / sqrt(pi^2 + ln^2 e)``; ``e = 0`` gives critical damping (1).
    """
    if restitution <= 0:
        return CONTACT_TIME_CONSTANT_S, 1.0
    ln_e = math.log(restitution)
    return CONTACT_TIME_CONSTANT_S, -ln_e / math.sqrt(math.pi**2 + ln_e**2)


def cell_gains(params: CellParameters) -> ServoGains:
    """The engine's servo gains scaled to ``servo_frequency_hz``: ``kp (f/f0)^2``, ``kv (f/f0)``."""
    s = params.servo_frequency_hz / SERVO_FREQUENCY_HZ
    return ServoGains(tuple(k * s * s for k in DEFAULT_GAINS.kp), tuple(k * s for k in DEFAULT_GAINS.kv))


def seat_offset_m(radius_m: float, params: CellParameters) -> float:
    """Where a ball of ``radius_m`` sits on the ring: its centre's offset from the tool site along ``m`` [m].

    ``sqrt((r + c)^2 - rho^2) - (r0 + c) cos theta`` with ``rho = (r0 + c) sin theta`` (0 for the
    nominal ball).
    """
    c, r0, th = RING_CAPSULE_M, params.ball_radius_m, math.radians(params.rim_angle_deg)
    rho = (r0 + c) * math.sin(th)
    return math.sqrt(max((radius_m + c) ** 2 - rho**2, 0.0)) - (r0 + c) * math.cos(th)


def _cup_xml(params: CellParameters, tilt_rad: float, arm: HP6) -> list[str]:
    """The ring and the visual dish, in the holder (flange) frame; the tool site is at ``(0, 0, tool_offset)``."""
    m = cup_axis_tool(tilt_rad, arm)
    u = np.cross(m, [1.0, 0.0, 0.0]) if abs(m[0]) < 0.9 else np.cross(m, [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    w = np.cross(m, u)
    centre = np.array([0.0, 0.0, arm.tool_offset])
    c, r0, th = RING_CAPSULE_M, params.ball_radius_m, math.radians(params.rim_angle_deg)
    rho = (r0 + c) * math.sin(th)
    ring_c = centre - (r0 + c) * math.cos(th) * m
    vert = rho / math.cos(math.pi / N_RING)
    ang = [2 * math.pi * k / N_RING for k in range(N_RING)]
    pts = [ring_c + vert * (math.cos(a) * u + math.sin(a) * w) for a in ang]
    solref = contact_solref(params.holder_restitution)
    attrs = (f'rgba="0.22 0.22 0.24 1" contype="4" conaffinity="0" priority="2" condim="3" mass="0" '
             f'friction="{fmt_float(params.holder_friction)} 0.005 0.0001" solref="{fmt_vec(solref)}" '
             'solimp="0.9 0.95 0.001"')
    out = [f'<geom name="{RING_PREFIX}{k}" type="capsule" fromto="{fmt_vec(pts[k])} {fmt_vec(pts[(k + 1) % N_RING])}" '
           f'size="{fmt_float(c)}" {attrs}/>' for k in range(N_RING)]
    # visual dish below the ring and a stem to the flange (no contact)
    dish_top = ring_c - 0.006 * m
    out.append(f'<geom name="cup_dish" type="cylinder" fromto="{fmt_vec(dish_top - 0.004 * m)} {fmt_vec(dish_top)}" '
               f'size="{fmt_float(vert + c)}" rgba="0.22 0.22 0.24 1" contype="0" conaffinity="0" mass="0"/>')
    out.append(f'<geom name="cup_stem" type="capsule" fromto="0 0 0 {fmt_vec(dish_top - 0.004 * m)}" size="0.012" '
               'rgba="0.22 0.22 0.24 1" contype="0" conaffinity="0" mass="0"/>')
    return out


def cell_mjcf(params: CellParameters, arm: HP6, tilt_rad: float, *, offscreen_size_px: tuple[int, int] = (1280, 960)) -> str:
    """MJCF text of the robot cell (module docstring) for a mounting tilt [rad]."""
    xml = hp6_mjcf(arm, gains=cell_gains(params), offscreen_size_px=offscreen_size_px)
    lines = xml.splitlines()
    out: list[str] = []
    for line in lines:
        if 'name="holder_' in line and "<geom" in line:
            continue  # the engine's collision-free cup
        if '<site name="tool"' in line:
            indent = line[: len(line) - len(line.lstrip())]
            out.extend(indent + g for g in _cup_xml(params, tilt_rad, arm))
        out.append(line)
    xml = "\n".join(out)
    names = ("joint_s", "joint_l", "joint_u", "joint_r", "joint_b", "joint_t")
    for j, name in enumerate(names):
        xml = xml.replace(f'<joint name="{name}" ',
                          f'<joint name="{name}" frictionloss="{fmt_float(params.joint_friction_nm[j])}" '
                          f'damping="{fmt_float(params.joint_damping_nms[j])}" ', 1)
    xml, n_ball = re.subn(r'(<geom name="ball" [^>]*?)contype="1" conaffinity="1"', r'\1contype="1" conaffinity="5"', xml, count=1)
    xml = xml.replace(f'<weld name="{HOLD_EQUALITY}" ', f'<weld name="{HOLD_EQUALITY}" active="false" ', 1)
    if n_ball != 1:  # pragma: no cover - the engine's MJCF changed under us
        raise RuntimeError("cell_mjcf: the engine's ball geom no longer has the expected collision attributes")
    return xml
