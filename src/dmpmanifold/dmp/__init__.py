"""Motion core: DMP (paper Eq. 1-2), its exact linear roll-out operator, and the tight DMP.

Modules:

* :mod:`~dmpmanifold.dmp.basis` -- phase and basis functions (pure);
* :mod:`~dmpmanifold.dmp.operator` -- the precomputed linear roll-out operator (pure, cached);
* :mod:`~dmpmanifold.dmp.dmp` -- :class:`DMP` (configuration, fit, roll-out, save/load);
* :mod:`~dmpmanifold.dmp.tdmp` -- :class:`TDMP` (typical trajectory, landmark transforms, refit);
* :mod:`~dmpmanifold.dmp.rollout` -- :class:`Rollout` (the result);
* :mod:`~dmpmanifold.dmp.demos` -- synthetic demonstrations.
"""

from __future__ import annotations

from .demos import minimum_jerk_arc
from .dmp import DMP
from .operator import RolloutOperator, rollout_operator
from .rollout import Rollout
from .tdmp import TDMP

__all__ = ["DMP", "TDMP", "Rollout", "RolloutOperator", "rollout_operator", "minimum_jerk_arc"]
