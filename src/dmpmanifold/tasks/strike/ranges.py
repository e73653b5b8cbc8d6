"""The strike task's meta box, measured: can the HP6 follow every strike, and where do pucks stop?

:func:`strike_box_check` runs the task's feasibility check (HP6 reach, joint limits and
speeds with the fixed striking orientation; the striker reaches the puck; one contact only) on
every strike of a grid of the meta box and reports the margins, as the throw's
``arm_box_check`` does; :func:`tau_limits` finds where the box would stop being feasible;
:func:`strike_ranges` gives the spread of the outcomes. ``benchmarks/check_strike_box.py``
prints them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..._validation import positive_int
from ...errors import ValidationError
from ...robots.hp6 import JOINT_NAMES
from .physics import strike_outcome
from .task import StrikeTask

__all__ = ["JOINT_NAMES", "box_grid", "strike_box_check", "tau_limits", "strike_ranges"]

def box_grid(task: StrikeTask, q: int = 11) -> np.ndarray:
    """A ``q x q`` grid of the meta box (table units, (q^2, 2)): corners and edges included."""
    q = positive_int(q, "q", minimum=2, maximum=201)
    lo, hi = task.meta_space.low, task.meta_space.high
    tau, psi = np.meshgrid(np.linspace(lo[0], hi[0], q), np.linspace(lo[1], hi[1], q), indexing="ij")
    return np.column_stack([tau.ravel(), psi.ravel()])


def strike_box_check(task: StrikeTask | None = None, q: int = 11) -> dict[str, Any]:
    """Whether every strike of a ``q x q`` grid of the meta box passes :meth:`StrikeTask.feasible`.

    Each strike is the DMP motion the adapter would roll out (tau_s long, 2 ms samples),
    checked at every sample.

    Returns
    -------
    dict
        ``q``, ``n``, ``n_ok``, ``all_ok``, ``reasons`` (of failures, at most 5),
        ``min_limit_margin_deg`` and ``max_speed_ratio`` per joint, ``fastest`` (joint, ratio,
        meta), ``wrist_sin_min``, ``elbow_sin_min``, ``min_clearance_m`` (the smallest gap
        puck - striker at the end of a motion, and where), ``contact_speed_mps`` [min, max].
    """
    task = StrikeTask() if task is None else task
    meta = box_grid(task, q)
    ok, reasons, margin, speed, wrist, elbow, gap, vc = [], [], [], [], [], [], [], []
    for row in task.meta_space.to_si(meta):
        good, why, mg = task.check_motion(task.rollout(row))
        ok.append(good)
        if not good:
            reasons.append(why)
        margin.append(mg["limit_margin_deg"])
        speed.append(mg["speed_ratio"])
        wrist.append(mg["wrist_sin_min"])
        elbow.append(mg["elbow_sin_min"])
        gap.append(mg["clearance_m"])
        vc.append(mg["contact_speed_mps"])
    margin_a, speed_a, gap_a = np.array(margin), np.array(speed), np.array(gap)  # (n, 6), (n, 6), (n,)
    j = int(np.argmax(speed_a.max(axis=0)))
    i = int(np.argmax(speed_a[:, j]))
    # the gap hardly depends on psi (psi turns the strike about the vertical), so several
    # strikes tie within round-off: report the tie nearest psi = 0, not whichever round-off picks
    tied = np.flatnonzero(gap_a <= np.nanmin(gap_a) + 1e-7)  # 0.1 um
    k = int(tied[np.argmin(np.abs(meta[tied, 1]))])
    at = lambda r: {"tau_s": float(meta[r, 0]), "psi_deg": float(meta[r, 1])}  # noqa: E731
    return {
        "q": int(q), "n": int(len(meta)), "n_ok": int(np.sum(ok)), "all_ok": bool(np.all(ok)),
        "reasons": reasons[:5],
        "min_limit_margin_deg": {n: float(v) for n, v in zip(JOINT_NAMES, np.nanmin(margin_a, axis=0))},
        "max_speed_ratio": {n: float(v) for n, v in zip(JOINT_NAMES, np.nanmax(speed_a, axis=0))},
        "fastest": {"joint": JOINT_NAMES[j], "speed_ratio": float(speed_a[i, j]), **at(i)},
        "wrist_sin_min": float(np.nanmin(wrist)), "elbow_sin_min": float(np.nanmin(elbow)),
        "min_clearance_m": {"gap_m": float(gap_a[k]), **at(k)},
        "contact_speed_mps": [float(np.nanmin(vc)), float(np.nanmax(vc))],
    }


def _bisect(pred, lo: float, hi: float, tol: float = 1e-3) -> float:
    """The switch point of ``pred`` on [lo, hi] (``pred(lo) != pred(hi)``)."""
    p_lo = pred(lo)
    if pred(hi) == p_lo:
        raise ValidationError(f"no switch on [{lo:g}, {hi:g}]")
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if pred(mid) == p_lo:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def tau_limits(task: StrikeTask | None = None, psi_deg: float = 0.0, tol_s: float = 1e-3) -> dict[str, float]:
    """Where the strike along ``psi_deg`` stops being feasible as tau varies (bisection).

    ``fastest_tau_s``: the smallest tau the HP6 can follow (joint speeds), searched on
    [0.2, 1.0] s; ``slowest_tau_s``: the largest tau without a second contact, on [0.5, 2.0] s.
    """
    task = StrikeTask() if task is None else task
    psi = np.deg2rad(float(psi_deg))

    def margins(tau: float) -> dict[str, Any]:
        return task.check_motion(task.rollout(np.array([tau, psi])))[2]

    fast = _bisect(lambda tau: bool(np.nanmax(margins(tau)["speed_ratio"]) <= task.max_speed_ratio), 0.2, 1.0, tol_s)
    slow = _bisect(lambda tau: bool(margins(tau)["clearance_m"] > 0), 0.5, 2.0, tol_s)
    return {"psi_deg": float(psi_deg), "fastest_tau_s": fast, "slowest_tau_s": slow}


def strike_ranges(task: StrikeTask | None = None, q: int = 41) -> dict[str, Any]:
    """Spread of the strikes of a ``q x q`` grid of the meta box (forward model only).

    Returns
    -------
    dict
        ``[min, max]`` of ``tool_speed_mps``, ``puck_speed_mps``, ``slide_m``, ``slide_time_s``,
        ``d_m``, ``phi_deg``, ``rest_x_m``, ``rest_y_m``; ``n_on_table``, ``n``;
        ``table_margin_m``: the smallest distance of a rest point to a table edge.
    """
    task = StrikeTask() if task is None else task
    meta = box_grid(task, q)
    v = task.contact_velocity(task.meta_space.to_si(meta))  # (n, 3)
    res = strike_outcome(task.puck_m[None, :], v, task.params)
    d_phi = task.outcomes(task.meta_space.to_si(meta))  # (n, 2)
    rest = res.rest_point_m
    span = lambda a: [float(np.nanmin(a)), float(np.nanmax(a))]  # noqa: E731
    out: dict[str, Any] = {
        "q": int(q), "n": int(len(meta)), "n_on_table": int(res.on_table.sum()),
        "tool_speed_mps": span(np.hypot(v[:, 0], v[:, 1])), "puck_speed_mps": span(res.puck_speed_mps),
        "slide_m": span(res.slide_distance_m), "slide_time_s": span(res.slide_time_s),
        "d_m": span(d_phi[:, 0]), "phi_deg": span(np.rad2deg(d_phi[:, 1])),
        "rest_x_m": span(rest[:, 0]), "rest_y_m": span(rest[:, 1]),
    }
    if task.params.has_table:
        (x0, x1), (y0, y1) = task.params.table_x_m, task.params.table_y_m
        edge = np.minimum.reduce([rest[:, 0] - x0, x1 - rest[:, 0], rest[:, 1] - y0, y1 - rest[:, 1]])
        out["table_margin_m"] = float(np.nanmin(edge))
    return out
