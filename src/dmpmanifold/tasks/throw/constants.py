"""Physical constants of the throwing task (sources: docs/constants.md): the ball, the air, gravity."""

from __future__ import annotations

from types import MappingProxyType
from typing import Mapping

from ..._limits import MAX_PHYSICAL_MAGNITUDE

GRAVITY_MPS2: float = 9.80665
"""Standard gravity [m/s^2]."""

BALL_RADIUS_M: float = 0.026
"""Radius of the soft clay-gel ball [m]."""

BALL_MASS_KG: float = 0.090
"""Mass of the ball [kg]."""

AIR_DENSITY_KGPM3: float = 1.204
"""Air density at 20 degC, sea level [kg/m^3]."""

SPHERE_DRAG_COEFFICIENT: float = 0.47
"""Drag coefficient of a smooth sphere; flat for Reynolds numbers 1e3-3e5 (here ~3.5e3 at 1 m/s)."""

LANDING_HEIGHT_M: float = BALL_RADIUS_M
"""The ball has landed when its centre is one radius above the floor (z = 0): it touches the floor.

This is the point an overhead camera sees as the ball's centroid once it sticks, so the
task parameters (r, alpha) are measured there.
"""

ATTENUATION_WIDTH_M: float = 0.020
"""The paper's c_w of Eq. 6: 20 mm (the paper works in millimetres)."""

MAX_TASK_MAGNITUDE: float = MAX_PHYSICAL_MAGNITUDE
"""Largest |position| [m], |speed| [m/s], |time| [s] or meta parameter the task functions accept
(``_limits.MAX_PHYSICAL_MAGNITUDE``)."""

DEFAULT_LANDING_TOL: Mapping[str, float] = MappingProxyType({"r_rel": 0.02, "alpha_deg": 1.0})
"""How far a plan's predicted landing may miss its target: ``r_rel`` of the target radius
(2 %) and ``alpha_deg`` in azimuth (1 deg).

The one constant behind both run-time paths: the single throw's
:class:`~dmpmanifold.tasks.throw.adaptation.adapter.Adapter` (its default ``landing_tol``, also
the widest it accepts) and the throw's core task
(:attr:`~dmpmanifold.tasks.throw.task.ThrowTask.outcome_tolerance`, which the generic adapter and
the library of typical throws check), so the two refuse the same misses. Read-only: a shared
constant edited in place would loosen every adapter at once.
"""
