"""What the throws of the meta box do, measured: their spread per flight model beside the
paper's ranges, how far beyond its endpoint each ball lands, and whether the arm can follow
every throw (joint limits and speeds).

These are the measurements behind the README's and the report's sentences about the box;
``dmpmanifold reproduce`` computes them in every run and ``benchmarks/check_arm_box.py``
prints them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .designs import factorial
from ...robots.hp6 import JOINT_NAMES, check_trajectory
from .flight import FLIGHT_MODELS
from .holder import HOLDER_ORIENTATION

# Paper Section 4.2 (docs/constants.md): release speed [m/s], landing radius [m], landing angle [deg].
PAPER_RANGES: dict[str, dict[str, tuple[float, float]]] = {
    "ballistic": {"speed_mps": (0.2, 0.5), "r_m": (0.5, 1.8), "alpha_deg": (-72.0, 72.0)},
    "attenuated": {"speed_mps": (0.3, 1.2), "r_m": (0.5, 8.0), "alpha_deg": (-79.0, 79.0)},
}

def _meta_at(R: np.ndarray, beta: np.ndarray, h: np.ndarray, i: int) -> dict[str, float]:
    return {"R_m": float(R[i]), "beta_deg": float(np.rad2deg(beta[i])), "h_m": float(h[i])}


def task_ranges(q: int = 11, flights: tuple[str, ...] = FLIGHT_MODELS, task=None) -> dict[str, dict[str, Any]]:
    """Spread of the throws over a ``q^3`` factorial of the box, per flight model.

    Returns
    -------
    dict
        Per flight: ``speed_mps``, ``r_m``, ``alpha_deg``, ``release_height_m`` as [min, max];
        ``beyond_endpoint_m``: [min, max] over the grid of ``r - R`` (how far beyond its
        endpoint's radius the ball lands; negative = short of it) and ``closest_landing``: the
        meta parameters where that is smallest; ``q`` and ``n`` of the grid.
    """
    from .simulate import simulate_throws

    R, beta, h = factorial(q, None if task is None else task.config.box)
    out: dict[str, dict[str, Any]] = {}
    for flight in flights:
        res = simulate_throws(R, beta, h, flight=flight, task=task)
        speed = np.linalg.norm(res.release_velocity, axis=1)
        alpha = np.rad2deg(res.alpha)
        beyond = res.r - R
        i = int(np.argmin(beyond))
        out[flight] = {
            "q": int(q),
            "n": int(R.size),
            "speed_mps": [float(speed.min()), float(speed.max())],
            "r_m": [float(res.r.min()), float(res.r.max())],
            "alpha_deg": [float(alpha.min()), float(alpha.max())],
            "release_height_m": [float(res.release_position[:, 2].min()), float(res.release_position[:, 2].max())],
            "beyond_endpoint_m": [float(beyond.min()), float(beyond.max())],
            "closest_landing": _meta_at(R, beta, h, i),
        }
    return out


def arm_box_check(q: int = 6, task=None, arm=None, chunk: int = 24) -> dict[str, Any]:
    """Whether the HP6 can follow every throw of a ``q^3`` factorial grid of the meta box.

    Each throw is the task's TDMP motion (5 s at 1 kHz), checked at every sample by the
    analytic IK (:func:`~dmpmanifold.robots.hp6.check_trajectory`, with the throw's holder
    law :data:`~dmpmanifold.tasks.throw.holder.HOLDER_ORIENTATION`): reachable, inside the joint
    limits, below the joint speeds. A factorial grid holds the box's corners, where the
    similarity transform's scale and so the joint speeds are largest.

    Parameters
    ----------
    q : int
        Values per axis (``q >= 2``; ``q^3`` throws, ~40 ms each).
    task : ThrowingTask, optional
        Default: :func:`~dmpmanifold.tasks.throw.throw.default_task`.
    arm : HP6, optional
        Default: the package's HP6 model.
    chunk : int
        Throws rolled out at once (bounds memory: ~1 MB a throw).

    Returns
    -------
    dict
        ``q``, ``n``, ``n_ok`` (throws within reach, limits and speeds), ``all_ok``,
        ``reasons`` (of the failures, at most 5), ``min_limit_margin_deg`` and
        ``max_speed_ratio`` per joint name (over the grid), ``fastest``: the joint nearest its
        speed limit, its ratio and the meta parameters of that throw.
    """
    from .throw import default_task

    # duck-typed: a library member passes a view of its box and motions (members._ArmView)
    task = default_task() if task is None else task
    R, beta, h = factorial(int(q), task.config.box)
    ok, margin, speed, reasons = [], [], [], []
    for s in range(0, R.size, chunk):
        roll = task.motion(R[s : s + chunk], beta[s : s + chunk], h[s : s + chunk])
        rep = check_trajectory(roll.t, roll.position, HOLDER_ORIENTATION, arm=arm, keep_trajectory=False)
        ok.append(np.atleast_1d(rep.ok))
        margin.append(np.atleast_2d(rep.limit_margin))
        speed.append(np.atleast_2d(rep.speed_ratio))
        reasons += [r for r in np.atleast_1d(rep.reason) if r != "ok"]
    ok_a, margin_a, speed_a = np.concatenate(ok), np.concatenate(margin), np.concatenate(speed)
    j = int(np.argmax(speed_a.max(axis=0)))
    i = int(np.argmax(speed_a[:, j]))
    return {
        "q": int(q),
        "n": int(R.size),
        "n_ok": int(ok_a.sum()),
        "all_ok": bool(ok_a.all()),
        "reasons": reasons[:5],
        "min_limit_margin_deg": {n: float(v) for n, v in zip(JOINT_NAMES, np.rad2deg(np.nanmin(margin_a, axis=0)))},
        "max_speed_ratio": {n: float(v) for n, v in zip(JOINT_NAMES, speed_a.max(axis=0))},
        "fastest": {"joint": JOINT_NAMES[j], "speed_ratio": float(speed_a[i, j]), **_meta_at(R, beta, h, i)},
    }
