"""Throw-to-throw variation of the cell: the ball, the holder's friction, the servo noise; seeded.

Throw ``i`` of a batch with seed ``s`` draws from ``numpy.random.default_rng([s, i])`` (so the
draws do not depend on how the batch is split over workers): first its
:class:`ThrowVariation` (ball mass uniform within ``m0 (1 +- ball_mass_tolerance)``, radius
uniform within ``r0 +- ball_radius_tolerance_m``, holder friction normal with SD
``holder_friction_sd`` around ``holder_friction``, clipped to >= 0.05), then, from the same
generator, the servo noise of :func:`~.controller.controller_reference`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .parameters import CellParameters

__all__ = ["ThrowVariation", "draw_variation", "throw_rng"]


@dataclass(frozen=True)
class ThrowVariation:
    """What differs in one throw (SI).

    Attributes
    ----------
    ball_mass_kg, ball_radius_m : float
    holder_friction : float
    """

    ball_mass_kg: float
    ball_radius_m: float
    holder_friction: float


def throw_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of throw ``index`` in a batch seeded ``seed``."""
    return np.random.default_rng([int(seed), int(index)])


def draw_variation(params: CellParameters, rng: np.random.Generator) -> ThrowVariation:
    """Draw one throw's variation (module docstring); three draws, always, so the stream stays aligned."""
    u_m, u_r = rng.uniform(-1.0, 1.0, 2)
    z_f = rng.standard_normal()
    return ThrowVariation(
        ball_mass_kg=params.ball_mass_kg * (1.0 + params.ball_mass_tolerance * u_m),
        ball_radius_m=params.ball_radius_m + params.ball_radius_tolerance_m * u_r,
        holder_friction=max(params.holder_friction + params.holder_friction_sd * z_f, 0.05),
    )
