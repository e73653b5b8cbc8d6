"""The spread of the throws over the meta box, per flight model, beside the paper's ranges."""

from __future__ import annotations

import numpy as np

from ..data.designs import factorial
from .flight import FLIGHT_MODELS

# Paper Section 4.2 (NOTES.md): release speed [m/s], landing radius [m], |landing angle| [deg].
PAPER_RANGES: dict[str, dict[str, tuple[float, float]]] = {
    "ballistic": {"speed_mps": (0.2, 0.5), "r_m": (0.5, 1.8), "alpha_deg": (-72.0, 72.0)},
    "attenuated": {"speed_mps": (0.3, 1.2), "r_m": (0.5, 8.0), "alpha_deg": (-79.0, 79.0)},
}


def task_ranges(q: int = 11, flights: tuple[str, ...] = FLIGHT_MODELS, task=None) -> dict[str, dict[str, list[float]]]:
    """Min/max of release speed, landing radius and angle over a ``q^3`` factorial of the box."""
    from .simulate import simulate_throws

    R, beta, h = factorial(q, None if task is None else task.config.box)
    out: dict[str, dict[str, list[float]]] = {}
    for flight in flights:
        res = simulate_throws(R, beta, h, flight=flight, task=task)
        speed = np.linalg.norm(res.release_velocity, axis=1)
        alpha = np.rad2deg(res.alpha)
        out[flight] = {
            "speed_mps": [float(speed.min()), float(speed.max())],
            "r_m": [float(res.r.min()), float(res.r.max())],
            "alpha_deg": [float(alpha.min()), float(alpha.max())],
            "release_height_m": [float(res.release_position[:, 2].min()), float(res.release_position[:, 2].max())],
        }
    return out
