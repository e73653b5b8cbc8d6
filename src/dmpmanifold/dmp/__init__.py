"""Motion core: DMP (paper Eq. 1-2), its exact linear roll-out operator, and the tight DMP.

Modules:

* :mod:`~dmpmanifold.dmp.basis` -- phase and basis functions (pure);
* :mod:`~dmpmanifold.dmp.operator` -- the precomputed linear roll-out operator (pure, cached);
* :mod:`~dmpmanifold.dmp.dmp` -- :class:`DMP` (configuration, fit, roll-out, save/load);
* :mod:`~dmpmanifold.dmp.tdmp` -- :class:`TDMP` (typical trajectory, landmark transforms, refit);
* :mod:`~dmpmanifold.dmp.rollout` -- :class:`Rollout` (the result);
* :mod:`~dmpmanifold.dmp.demos` -- synthetic demonstrations;
* :mod:`~dmpmanifold.dmp.quaternion` -- unit-quaternion maps (pure);
* :mod:`~dmpmanifold.dmp.orientation` -- :class:`OrientationDMP` (Ude et al. 2014 on quaternions);
* :mod:`~dmpmanifold.dmp.pose` -- :class:`PoseDMP` (position + orientation, one phase);
* :mod:`~dmpmanifold.dmp.online` -- :class:`OnlineDMP` (one control cycle at a time, a goal that
  moves, coupling terms);
* :mod:`~dmpmanifold.dmp.coupling` -- coupling terms: obstacle avoidance (Hoffmann 2009, Park 2008).
"""

from __future__ import annotations

from .coupling import point_obstacle_avoidance, sphere_avoidance, sphere_clearance
from .demos import minimum_jerk_arc
from .dmp import DMP
from .online import OnlineDMP, OnlineState, online_step
from .operator import RolloutOperator, rollout_operator
from .orientation import OrientationDMP, OrientationRollout
from .pose import PoseDMP, PoseRollout
from .rollout import Rollout
from .tdmp import TDMP

__all__ = [
    "DMP",
    "TDMP",
    "Rollout",
    "RolloutOperator",
    "rollout_operator",
    "minimum_jerk_arc",
    "OrientationDMP",
    "OrientationRollout",
    "PoseDMP",
    "PoseRollout",
    "OnlineDMP",
    "OnlineState",
    "online_step",
    "sphere_avoidance",
    "point_obstacle_avoidance",
    "sphere_clearance",
]
