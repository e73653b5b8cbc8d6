"""Run-time adaptation (paper Section 3.1): landing target -> meta -> shape parameters -> motion.

``Adapter.plan(r, alpha, h)``:

1. checks the target: finite, inside the range and the convex hull of the map's training
   targets (else :class:`~dmpmanifold.errors.OutOfManifoldError`, with the nearest supported
   target);
2. asks the learned map for the meta parameters (the endpoint R, beta, h) and checks they lie
   in the meta box the arm was verified over (else OutOfManifoldError: the map extrapolates);
3. optionally refines (R, beta) by Newton steps through the fast forward model, so that the
   plan lands on the target to the simulator's precision;
4. gets the shape parameters by the TDMP refit of the typical throw (``W' = S W``, which the
   regression on the transformed trajectory equals exactly — tests check it) and the motion
   (``x0 + S (x_typ(t) - x0)``, the DMP rollout of those weights, by linearity);
5. predicts where the ball lands with the adapter's flight model and refuses plans whose
   predicted landing misses the target by more than a tolerance (the map is unsupported there);
6. for endpoints outside the verified box (``allow_extrapolation=True``), or when asked,
   checks the arm can follow the motion (else :class:`~dmpmanifold.errors.UnreachableError`).

The joint trajectory is computed on first access (analytic IK over every sample, milliseconds).
"""

from __future__ import annotations

import math
import operator
import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from ...._validation import ModelFields, check_bool, positive_float, positive_int
from ....dmp.operator import check_rollout_size
from ....dmp.rollout import Rollout
from ....errors import ModelFileError, OutOfManifoldError, RefusedTargetError, UnreachableError, ValidationError
from ..map import TaskMetaMap
from ....persistence import load_bundle, save_bundle
from ....robots import hp6
from ..constants import DEFAULT_LANDING_TOL, LANDING_HEIGHT_M, MAX_TASK_MAGNITUDE
from ..flight import (ATTENUATED_FLIGHTS, CELL_FLIGHT, ENGINE_FLIGHT, FLIGHT_MODELS, check_flight, eq6_defined, land,
                      land_one, release_velocity)
from ..holder import HOLDER_ORIENTATION
from ..throw import ThrowConfig, ThrowingTask, check_task, default_task, endpoint_position
from ....core.spaces import target_slip_hint
from ....core.support import TrainingSupport, range_texts

FORMAT_VERSION = 1
# DEFAULT_LANDING_TOL (imported above, and importable from here as before): the landing
# tolerance a plan must meet; also the widest accepted (a looser one would let the adapter
# vouch for throws its map does not support). It lives in ..constants because the throw's core
# task declares the same one to the generic adapter (ThrowTask.outcome_tolerance).
#: most Newton steps of ``refine`` (3 reach the simulator's precision in the tests).
MAX_REFINE_STEPS: int = 20
#: how far beyond the training range ``allow_extrapolation`` may plan, as a fraction of each
#: input's training span; farther targets are refused in every mode, raised or (plan_many's
#: on_refusal="flag") flagged without asking the map (its answer there is meaningless and its
#: arithmetic may overflow).
MAX_EXTRAPOLATION: float = 10.0
# margin by which the scalar path of plan() must pass each check (standardised units for the
# hull, m and rad otherwise): far above the two paths' round-off difference (~1e-15), far
# below any tolerance; a target within it of a bound is decided by plan_many
_EDGE: float = 1e-12
#: ``refine``'s central-difference step in R [m] and beta [rad]
_REFINE_STEP: float = 1e-5


def _geometry(config: ThrowConfig) -> dict[str, Any]:
    d = config.to_dict()
    d.pop("box")
    return d


# the design of the typical throw the arm check covers (benchmarks/check_arm_box.py)
_VERIFIED_GEOMETRY = _geometry(ThrowConfig())


def _solve_or_nan(J: np.ndarray, b: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.solve(J, b)
    except np.linalg.LinAlgError:
        return np.full_like(b, np.nan)


def check_landing_tol(landing_tol: Any, name: str = "landing_tol") -> dict[str, float]:
    """The landing tolerance with defaults filled in; each part in (0, its default].

    Raises
    ------
    ValidationError
        Unknown keys, non-numbers, or a tolerance wider than :data:`DEFAULT_LANDING_TOL`.
    """
    if landing_tol is None:
        return dict(DEFAULT_LANDING_TOL)
    if not isinstance(landing_tol, dict):
        raise ValidationError(f"{name} must be a dict with keys {sorted(DEFAULT_LANDING_TOL)}, got {landing_tol!r}")
    unknown = sorted(set(landing_tol) - set(DEFAULT_LANDING_TOL), key=str)
    if unknown:
        raise ValidationError(f"{name} has unknown key(s) {unknown}; known: {sorted(DEFAULT_LANDING_TOL)}")
    out = dict(DEFAULT_LANDING_TOL)
    for key, value in landing_tol.items():
        out[key] = positive_float(value, f"{name}.{key}", maximum=DEFAULT_LANDING_TOL[key])
    return out


@dataclass
class Plan:
    """A planned throw for one landing target (SI units, radians).

    Attributes
    ----------
    target : dict
        ``r_m``, ``alpha_rad`` (and ``h_m`` if given).
    R_m, beta_rad, h_m : float
        Meta parameters: the endpoint of the throw.
    weights : ndarray, shape (3, n_basis)
        Shape parameters of the DMP (TDMP refit).
    trajectory : Rollout
        Cartesian motion of the ball holder: ``t`` (n_steps,), ``position``, ``velocity``,
        ``acceleration`` (n_steps, 3).
    release_time_s : float
    release_position_m, release_velocity_mps : ndarray, shape (3,)
    predicted_r_m, predicted_alpha_rad : float
        Where the forward model says the ball lands.
    predicted_landing_m : ndarray, shape (3,)
    flight : str
        Flight model of the prediction.
    extrapolated : bool
        True if a check was waived by ``allow_extrapolation``; ``reasons`` says which.
    refine_iterations : int
        Newton steps taken (0 unless refinement was asked for).
    """

    target: dict[str, float]
    R_m: float
    beta_rad: float
    h_m: float
    weights: np.ndarray
    trajectory: Rollout
    release_time_s: float
    release_position_m: np.ndarray
    release_velocity_mps: np.ndarray
    predicted_r_m: float
    predicted_alpha_rad: float
    predicted_landing_m: np.ndarray
    flight: str
    extrapolated: bool = False
    reasons: list[str] = field(default_factory=list)
    refine_iterations: int = 0
    _arm: Any = None

    @cached_property
    def joint_trajectory(self):
        """Joint angles/velocities of the HP6 along :attr:`trajectory` (computed on first use)."""
        return hp6.joint_trajectory(self.trajectory.t, self.trajectory.position, HOLDER_ORIENTATION, arm=self._arm)

    def meta(self) -> dict[str, float]:
        return {"R_m": self.R_m, "beta_deg": float(np.rad2deg(self.beta_rad)), "h_m": self.h_m}

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary (no trajectories)."""
        return {
            "target": {"r_m": self.target["r_m"], "alpha_deg": float(np.rad2deg(self.target["alpha_rad"])),
                       **({"h_m": self.target["h_m"]} if "h_m" in self.target else {})},
            "meta": self.meta(),
            "release": {"time_s": self.release_time_s, "position_m": self.release_position_m.tolist(),
                        "velocity_mps": self.release_velocity_mps.tolist()},
            "predicted_landing": {"r_m": self.predicted_r_m, "alpha_deg": float(np.rad2deg(self.predicted_alpha_rad)),
                                  "position_m": self.predicted_landing_m.tolist(), "flight": self.flight},
            "extrapolated": self.extrapolated,
            "reasons": list(self.reasons),
            "refine_iterations": self.refine_iterations,
            "n_basis": int(self.weights.shape[1]),
            "duration_s": float(self.trajectory.t[-1]),
        }


@dataclass
class PlanBatch:
    """Plans for many targets (arrays over targets); trajectories on demand.

    Attributes
    ----------
    R_m, beta_rad, h_m : ndarray, shape (n,)
    weights : ndarray, shape (n, 3, n_basis)
    transforms : ndarray, shape (n, 3, 3)
    release_time_s : ndarray, shape (n,)
    release_position_m, release_velocity_mps, predicted_landing_m : ndarray, shape (n, 3)
    predicted_r_m, predicted_alpha_rad : ndarray, shape (n,)
    refused : ndarray of bool, shape (n,)
        Targets a single ``plan`` would refuse (only with ``on_refusal="flag"``).
    outside_box : ndarray of bool, shape (n,)
        Plans whose endpoint lies outside the meta box the arm was verified over.
    reasons : list of str
        Per target, why it is refused or flagged ("" if fine).
    """

    R_m: np.ndarray
    beta_rad: np.ndarray
    h_m: np.ndarray
    weights: np.ndarray
    transforms: np.ndarray
    release_time_s: np.ndarray
    release_position_m: np.ndarray
    release_velocity_mps: np.ndarray
    predicted_r_m: np.ndarray
    predicted_alpha_rad: np.ndarray
    predicted_landing_m: np.ndarray
    refused: np.ndarray
    outside_box: np.ndarray
    reasons: list[str]
    _adapter: "Adapter | None" = None

    def __len__(self) -> int:
        return int(self.R_m.shape[0])

    def trajectories(self, index: Any = slice(None)) -> Rollout:
        """Cartesian motions of the selected plans.

        ``index`` selects plans as a NumPy index along the batch: a slice, a list of
        positions or a boolean mask gives arrays of shape (n_sel, n_steps, 3); an integer
        gives that one plan's motion, arrays of shape (n_steps, 3) (as ``Plan.trajectory``).
        """
        if isinstance(index, (int, np.integer)) and not isinstance(index, (bool, np.bool_)):
            return self._adapter._motions(self.transforms[index][None])[0]
        return self._adapter._motions(self.transforms[index])



def _box_text(value: float, low: float, high: float, decimals: int) -> str:
    """An endpoint component for a refusal, ``decimals`` after the point, or with the digits
    that show it outside ``[low, high]`` when that text would read inside (a GP's plan 3.5e-9 m
    below R 0.5 read "R 0.5000 m ... lies outside the meta-parameter box")."""
    text = f"{value:.{decimals}f}"
    if low <= value <= high or not low <= float(text) <= high:
        return text
    return range_texts(value, low, high)[0]


class Adapter:
    """Plans throws for landing targets from a learned task->meta map.

    Parameters
    ----------
    model : TaskMetaMap
        The learned map (it carries its training targets, which define the support).
    task : ThrowingTask, optional
        Typical throw and fixed meta parameters (default task if omitted).
    flight : str, optional
        Flight model for the predicted landing; default: the flight of the map's training
        data (``"drag"`` for engine data), else ``"ballistic"``.
    landing_tol : dict, optional
        A plan whose predicted landing misses the target by more than ``r_rel`` (relative)
        or ``alpha_deg`` is refused as unsupported. Default 2 % / 1 deg, which is also the
        widest accepted: a tighter tolerance is fine, a looser one is refused.

    Raises
    ------
    ValidationError
        ``model`` is not a fitted :class:`TaskMetaMap` whose inputs are the landing target
        and whose inputs and outputs give the endpoint; ``task``, ``flight`` or
        ``landing_tol`` is malformed.

    Notes
    -----
    The arm was verified over the meta box for the shipped typical throw only
    (``benchmarks/check_arm_box.py``); a task with another typical throw gets every plan's
    motion checked (``check_arm`` defaults to True for it). A task's box cannot be wider
    than :data:`~dmpmanifold.tasks.throw.columns.META_BOX` (:class:`ThrowConfig` refuses it).
    """

    def __init__(self, model: TaskMetaMap, task: ThrowingTask | None = None, flight: str | None = None,
                 landing_tol: dict[str, float] | None = None):
        if not isinstance(model, TaskMetaMap):
            raise ValidationError(
                f"model must be a TaskMetaMap (TaskMetaMap(...).fit(table) or TaskMetaMap.load(path)), "
                f"got {type(model).__name__}"
            )
        task = check_task(task)
        if flight is not None and not isinstance(flight, str):
            raise ValidationError(f"flight must be a flight model name such as 'ballistic', got {flight!r}")
        self.model = model
        self.task = task
        info = model.training_info if isinstance(model.training_info, dict) else {}
        data_meta = info.get("data_metadata")
        info_flight = (data_meta.get("flight") if isinstance(data_meta, dict) else None) or info.get("flight")
        if flight is None:
            known = (*FLIGHT_MODELS, ENGINE_FLIGHT, CELL_FLIGHT)
            if info_flight is not None and info_flight not in known:
                # such a name (a typo, another tool's, an edited file) was taken for "none
                # recorded": the map then planned with the ballistic check, saying nothing
                raise ValidationError(
                    f"the map's training data name the flight model {info_flight!r}, which is not one of "
                    f"{', '.join(known)}; refit on data naming a known one, or pass flight=")
            # a map learned from a simulated cell's throws (the ideal engine, the cell that errs)
            # predicts with air drag, the fast model closest to their physics
            physical = info_flight in (ENGINE_FLIGHT, CELL_FLIGHT)
            flight = info_flight if info_flight in FLIGHT_MODELS else ("drag" if physical else "ballistic")
        self.flight = check_flight(flight)
        self.landing_tol = check_landing_tol(landing_tol)
        # the arm check over the box covers the shipped typical throw only: any other design
        # gets its motion checked on every plan
        self._verified = _geometry(self.task.config) == _VERIFIED_GEOMETRY
        self._alpha_tol_rad = float(np.deg2rad(self.landing_tol["alpha_deg"]))
        targets = {"r_m", "alpha_deg", "h_m"}
        if not set(model.inputs) <= targets or not {"r_m", "alpha_deg"} <= set(model.inputs):
            raise ValidationError(
                f"the map's inputs must be the landing target r_m, alpha_deg (and h_m), got {list(model.inputs)}")
        missing = {"R_m", "beta_deg", "h_m"} - set(model.inputs + model.outputs)
        if missing:
            raise ValidationError(f"the map must give the endpoint: {sorted(missing)} neither input nor output")
        if model.training_inputs is None:
            raise ValidationError("the map carries no training inputs; fit it with TaskMetaMap.fit before adapting")
        self.support = TrainingSupport(model.training_inputs, model.inputs)
        self._accepted: np.ndarray | bool | None = None  # see _accepted_training
        # the support's range test, z in [-slack, 1 + slack], as bounds on the inputs
        self._range_lo = self.support.low - self.support.slack * self.support.scale
        self._range_hi = self.support.high + self.support.slack * self.support.scale
        tdmp = self.task.tdmp
        self._W = tdmp.typical_weights  # (3, n_basis)
        self._start = self.task.start_m  # (3,)
        self._typ = tdmp.typical_rollout(dt=self.task.config.dt_s)
        # position (about the start), velocity and acceleration of the typical rollout stacked
        # and transposed, with a last row that adds the start to the positions only:
        # [S | x0] @ this is the whole motion in one product and one allocation. A coordinate
        # the typical motion never leaves (y of the shipped throw: it swings in the x-z plane)
        # is a row of exact zeros, dropped with its column of S: the product is memory-bound
        # and every row read costs (measured, K 4 -> 3: ~15 % faster); 0 * s adds nothing.
        n_steps = self._typ.t.shape[0]
        stack = np.concatenate([self._typ.position - tdmp.typical_start, self._typ.velocity, self._typ.acceleration]).T
        self._moving = tuple(int(i) for i in np.flatnonzero(np.any(stack != 0.0, axis=1)))  # coordinates kept
        ones = np.zeros((1, 3 * n_steps))
        ones[0, :n_steps] = 1.0
        self._typ_stack_T = np.ascontiguousarray(np.vstack([stack[list(self._moving)], ones]))  # (K, 3 * n_steps)
        self._start_floats = tuple(self._start.tolist())
        # [S | x0] (3, K) picked from the 12 floats S (row by row) + x0 in one C call
        self._pick_S_x0 = operator.itemgetter(*(k for i in range(3) for k in [3 * i + j for j in self._moving] + [9 + i]))
        self._range_bounds = tuple(zip(self._range_lo.tolist(), self._range_hi.tolist()))
        self._R_max = self.task.R_max_m
        box = self.task.config.box
        self._box = np.array([box["R_m"], np.deg2rad(box["beta_deg"]), box["h_m"]])  # (3, 2)
        # the box test's bounds, widened by 1e-9 against round-off, as Python floats: a single
        # plan compares scalars instead of paying a dozen ufunc calls on length-1 arrays
        self._box_bounds = tuple(float(b) for b in (self._box + np.array([-1e-9, 1e-9])).ravel())

    # -------------------------------------------------------------- forward model
    def _land(self, R: np.ndarray, beta: np.ndarray, h: np.ndarray, S: np.ndarray | None = None):
        """Release states, ball velocities and landings ((n, 3) each) of endpoints; NaN where a
        throw has no landing, each throw on its own (a refine step may wander anywhere):
        released under the floor, an endpoint Eq. 6's velocity profile does not take (NaN,
        |beta| >= 90 deg, its factor overflowing), a release speed beyond the supported
        magnitude, or a drag flight still in the air after 10 s."""
        if S is None:
            S = self.task.transforms_to(endpoint_position(R, beta, h))
        rel = self.task.release_from_transforms(S)
        profiled = None  # the vacuum and drag flights take every release velocity as it is
        if self.flight in ATTENUATED_FLIGHTS:  # what attenuation_factor takes (it checks |R| too)
            profiled = eq6_defined(R, beta, self._R_max) & (np.abs(R) <= MAX_TASK_MAGNITUDE)
        if profiled is None or profiled.all():  # the common case: no masking
            v = release_velocity(self.flight, rel.velocity_mps, R, beta, self._R_max)
        else:
            v = np.full_like(rel.velocity_mps, np.nan)
            v[profiled] = release_velocity(self.flight, rel.velocity_mps[profiled], R[profiled], beta[profiled],
                                           self._R_max)
        flies = (rel.position_m[:, 2] >= LANDING_HEIGHT_M) & np.all(np.abs(v) <= MAX_TASK_MAGNITUDE, axis=1)
        if flies.all():
            return rel, v, land(self.flight, rel.position_m, v, checked=True, in_air="nan").position_m
        q = np.full_like(v, np.nan)
        if flies.any():
            q[flies] = land(self.flight, rel.position_m[flies], v[flies], checked=True, in_air="nan").position_m
        return rel, v, q

    def _refine(self, r: np.ndarray, a: np.ndarray, R: np.ndarray, beta: np.ndarray, h: np.ndarray, steps: int):
        """Newton steps on (R, beta) per target, Jacobian by central differences (vectorised).

        A target whose step cannot be taken (a difference point without a landing, a singular
        Jacobian) keeps its last endpoint: its plan is then checked like any other."""
        e = _REFINE_STEP  # in R [m] and beta [rad] alike
        for _ in range(steps):
            Rs = np.concatenate([R, R + e, R - e, R, R])
            bs = np.concatenate([beta, beta, beta, beta + e, beta - e])
            hs = np.tile(h, 5)
            _, _, q = self._land(Rs, bs, hs)
            rr, aa = np.hypot(q[:, 0], q[:, 1]).reshape(5, -1), np.arctan2(q[:, 1], q[:, 0]).reshape(5, -1)
            J = np.empty((len(R), 2, 2))
            J[:, 0, 0] = (rr[1] - rr[2]) / (2 * e)
            J[:, 1, 0] = (aa[1] - aa[2]) / (2 * e)
            J[:, 0, 1] = (rr[3] - rr[4]) / (2 * e)
            J[:, 1, 1] = (aa[3] - aa[4]) / (2 * e)
            res = np.stack([r - rr[0], a - aa[0]], axis=1)  # (n, 2)
            try:
                step = np.linalg.solve(J, res[:, :, None])[:, :, 0]
            except np.linalg.LinAlgError:  # a singular (or NaN) Jacobian: that target's step is NaN
                step = np.array([_solve_or_nan(Jk, rk) for Jk, rk in zip(J, res)])
            step[~np.isfinite(step).all(axis=1)] = 0.0  # ... and it stays where it is
            R, beta = R + step[:, 0], beta + step[:, 1]
        return R, beta

    # -------------------------------------------------------------- planning
    def _checks(self, X: np.ndarray, in_range: np.ndarray, R: np.ndarray, beta: np.ndarray, h: np.ndarray,
                r: np.ndarray, a: np.ndarray, r_hat: np.ndarray, a_hat: np.ndarray,
                below_floor: np.ndarray) -> tuple[list[str], np.ndarray]:
        """Per target, the reasons a plan is not supported ('' if none), and whether its endpoint
        lies in the meta box; ``r_hat, a_hat`` are the predicted landings (NaN: none),
        ``below_floor`` whether the release lies under the landing plane."""
        in_hull = self.support.in_hull(X)
        R0, R1, b0, b1, h0, h1 = self._box_bounds
        in_box = (R >= R0) & (R <= R1) & (beta >= b0) & (beta <= b1) & (h >= h0) & (h <= h1)
        no_flight = np.isnan(r_hat)
        # written as "not within" so that NaN (no flight) compares False without a warning
        miss = ~no_flight & ~((np.abs(r_hat - r) <= self.landing_tol["r_rel"] * r)
                              & (np.abs(a_hat - a) <= self._alpha_tol_rad))
        ok = in_range & in_hull & in_box & ~no_flight & ~miss
        reasons = [""] * len(X)
        for i in np.flatnonzero(~ok):  # words only for the refused
            why = []
            if not in_range[i]:
                why.append(self._range_reason(X[i]))
            elif not in_hull[i]:
                why.append("outside the convex hull of the training targets")
            if not in_box[i]:
                why.append(f"the map's endpoint (R {_box_text(R[i], R0, R1, 4)} m, beta "
                           f"{_box_text(np.rad2deg(beta[i]), np.rad2deg(b0), np.rad2deg(b1), 3)} deg, h "
                           f"{_box_text(h[i], h0, h1, 4)} m) lies outside the meta-parameter box")
            if no_flight[i]:
                why.append("the planned release point lies below the floor" if below_floor[i] else
                           "the planned throw does not land (a release speed beyond what the flight models take, "
                           "or still in the air after 10 s)")
            if miss[i]:
                why.append(f"the planned throw is predicted to land at r {r_hat[i]:.4f} m, alpha "
                           f"{np.rad2deg(a_hat[i]):.3f} deg, beyond the tolerance "
                           f"({100 * self.landing_tol['r_rel']:g} %, {self.landing_tol['alpha_deg']:g} deg)")
            reasons[i] = "; ".join(why)
        return reasons, in_box

    @staticmethod
    def _endpoint_words(R: np.ndarray, beta: np.ndarray, h: np.ndarray, i: int) -> str:
        return f"R {R[i]:.3g} m, h {h[i]:.3g} m, beta {np.rad2deg(beta[i]):.3g} deg"

    def _range_reason(self, x: np.ndarray, far: bool = False) -> str:
        """Why ``x`` is outside the training range; ``far``: beyond the extrapolation limit too."""
        sup = self.support
        bad, hints = [], []
        for j, n in enumerate(sup.names):
            if not (sup.low[j] - 1e-9 <= x[j] <= sup.high[j] + 1e-9):
                # 4 digits, more where the value would read like its bound (r_m 0.6163 outside
                # [0.6163, ...]); each bound reads back inside the range, so typed back it is not refused
                v, lo, hi = range_texts(x[j], sup.low[j], sup.high[j], digits=4)
                bad.append(f"{n} {v} outside [{lo}, {hi}]")
                # a value in another unit (mm for m; degrees for plan()'s alpha_rad) said as such
                hints.append(target_slip_hint(n, x[j], sup.low[j], sup.high[j], radians_asked=True))
        limit = f" (beyond the extrapolation limit of {MAX_EXTRAPOLATION:g} training spans)" if far else ""
        return "outside the training range: " + "; ".join(bad) + limit + "".join(hints)

    def _nearest(self, X: np.ndarray) -> dict[str, float]:
        """The nearest training target this adapter accepts (same height preferred).

        A training target on the edge of the data can itself be refused (the map's endpoint
        a little outside the meta box, or a landing beyond the tolerance), so the suggestion
        is drawn from the training targets that plan; all of them if none does.
        """
        ok = self._accepted_training()
        among = ok if ok is not None and ok.any() else None
        nearest = self.support.nearest(X[:1], keep=("h_m",), among=among)[0]
        return {n: float(v) for n, v in zip(self.model.inputs, nearest)}

    def _accepted_training(self) -> np.ndarray | None:
        """(n_train,) bool: which training targets :meth:`plan_many` accepts; computed once.

        None when the map's inputs do not name both r_m and alpha_deg (a target cannot be
        rebuilt from them) or while it is being computed (a refusal raised inside that
        computation falls back to every training target instead of recursing).
        """
        cached = self._accepted
        if cached is not None:
            return None if cached is False else cached
        cols = dict(zip(self.model.inputs, self.support.inputs.T))
        if "r_m" not in cols or "alpha_deg" not in cols:
            return None
        self._accepted = False  # re-entrancy guard, see the docstring
        try:
            batch = self.plan_many(cols["r_m"], np.deg2rad(cols["alpha_deg"]), cols.get("h_m"), on_refusal="flag")
        except RefusedTargetError:
            return None
        self._accepted = ~np.asarray(batch.refused, dtype=bool)
        return self._accepted

    def _motions(self, S: np.ndarray) -> Rollout:
        """TDMP motions for transforms S (n, 3, 3): ``x0 + S (x_typ - x0_typ)``, S v_typ, S a_typ."""
        n_steps = self._typ.t.shape[0]
        if S.shape[0] > 1:  # one plan's motion is small; a batch may not be
            check_rollout_size(3 * S.shape[0], n_steps)
        K = len(self._moving) + 1
        S_x0 = np.empty((S.shape[0], 3, K))  # (n, 3, K) = [S (moving columns) | x0]
        S_x0[:, :, :-1] = S[:, :, self._moving]
        S_x0[:, :, -1] = self._start
        out = np.matmul(S_x0, self._typ_stack_T).transpose(0, 2, 1)  # (n, 3 * n_steps, 3), a view
        return Rollout(self._typ.t, out[:, :n_steps], out[:, n_steps : 2 * n_steps], out[:, 2 * n_steps :])

    def plan_many(self, r_m: Any, alpha_rad: Any, h_m: Any = None, *, allow_extrapolation: bool = False,
                  refine: int = 0, on_refusal: str = "raise") -> PlanBatch:
        """Plan a batch of targets (vectorised); see :meth:`plan`.

        Parameters
        ----------
        on_refusal : {"raise", "flag"}
            ``"raise"``: any refused target raises (naming it); ``"flag"``: return every plan
            and mark the refused ones in :attr:`PlanBatch.refused` with their reasons. A
            target the map answers with an impossible endpoint (R or h not positive, |beta|
            >= 90 deg) is flagged too, with NaN for everything thrown (transform, weights,
            release, landing) beside the map's answer. A target beyond the extrapolation
            limit (:data:`MAX_EXTRAPOLATION`) raises with ``"raise"`` whatever
            ``allow_extrapolation`` says, and is flagged with ``"flag"``: the map is not asked
            there (its arithmetic cannot be trusted and may overflow), so its plan is NaN
            throughout, the map's answer included.
        """
        if on_refusal not in ("raise", "flag"):
            raise ValidationError(f"on_refusal must be 'raise' or 'flag', got {on_refusal!r}")
        if allow_extrapolation is not False and allow_extrapolation is not True:
            allow_extrapolation = check_bool(allow_extrapolation, "allow_extrapolation")
        if type(refine) is not int or not 0 <= refine <= MAX_REFINE_STEPS:
            refine = positive_int(refine, "refine", minimum=0, maximum=MAX_REFINE_STEPS)
        X, r, a, h_in = self.model.target_inputs(r_m, alpha_rad, h_m)
        # the range check comes before any arithmetic of the map: a target far outside it
        # (r 1e308) would overflow there and be reported as something else
        # (bounds in table units, so no division: nothing can overflow on the common path)
        in_range = np.all((X >= self._range_lo) & (X <= self._range_hi), axis=1)
        far = np.zeros(len(X), dtype=bool)
        if not in_range.all():
            with np.errstate(over="ignore"):  # r 1e300 over a narrow span: inf, refused as far
                z = self.support._z(X)
            far = ~np.all((z >= -MAX_EXTRAPOLATION) & (z <= 1 + MAX_EXTRAPOLATION), axis=1)
            if on_refusal == "raise" and (far.any() or not allow_extrapolation):
                i = int(np.argmax(far)) if far.any() else int(np.argmax(~in_range))
                reason = self._range_reason(X[i], far[i])
                raise OutOfManifoldError(
                    f"target {i} (r {r[i]:.4g} m, alpha {np.rad2deg(a[i]):.4g} deg"
                    + (f", h {h_in[i]:.4g} m" if h_in is not None else "")
                    + f") refused: {reason}; nearest supported target: {self._nearest(X[i : i + 1])}",
                    target=self._target_dict(r, a, h_in, i), nearest=self._nearest(X[i : i + 1]), reason=reason)
        X_map = X
        if far.any():  # flagged: the map is not asked there; the range's middle stands in (shapes)
            X_map = np.where(far[:, None], 0.5 * (self._range_lo + self._range_hi), X)
        y, _ = self.model.predict_array(X_map, flags=False)
        R, beta, h = self.model.endpoint_of(X_map, y)
        if far.any():
            R, beta, h = (np.where(far, np.nan, q) for q in (R, beta, h))
        if refine:
            with np.errstate(all="ignore"):  # a step that leaves the flight gives NaN, refused below
                R, beta = self._refine(r, a, R, beta, h, refine)
        # NaN fails every comparison; isfinite(R + h) also catches an infinite R or h
        meta_ok = np.isfinite(R + h) & (R > 0) & (h > 0) & (np.abs(beta) < np.pi / 2)
        R_t, beta_t, h_t = R, beta, h  # the endpoints thrown: the map's, NaN where it is impossible
        if not meta_ok.all():
            i = int(np.argmax(~meta_ok))
            if on_refusal == "raise":
                raise OutOfManifoldError(
                    f"the map answers target {i} with an impossible endpoint ({self._endpoint_words(R, beta, h, i)})",
                    target=self._target_dict(r, a, h_in, i), nearest=self._nearest(X[i : i + 1]),
                    reason="impossible endpoint")
            # flagged: nothing is thrown there (its plan is all NaN), the map's answer is reported
            R_t, beta_t, h_t = (np.where(meta_ok, q, np.nan) for q in (R, beta, h))
        S = self.task.transforms_to(endpoint_position(R_t, beta_t, h_t))  # (n, 3, 3)
        rel, v, q = self._land(R_t, beta_t, h_t, S)
        r_hat, a_hat = np.hypot(q[:, 0], q[:, 1]), np.arctan2(q[:, 1], q[:, 0])
        reasons, in_box = self._checks(X_map, in_range, R, beta, h, r, a, r_hat, a_hat,
                                       rel.position_m[:, 2] < LANDING_HEIGHT_M)
        for i in np.flatnonzero(~meta_ok):
            reasons[i] = (self._range_reason(X[i], True) if far[i] else
                          f"the map answers an impossible endpoint ({self._endpoint_words(R, beta, h, i)})")
        refused = np.array([bool(w) for w in reasons])
        if refused.any() and not allow_extrapolation and on_refusal == "raise":
            i = int(np.argmax(refused))
            raise OutOfManifoldError(
                f"target {i} (r {r[i]:.4g} m, alpha {np.rad2deg(a[i]):.4g} deg"
                + (f", h {h_in[i]:.4g} m" if h_in is not None else "")
                + f") refused: {reasons[i]}; nearest supported target: {self._nearest(X[i : i + 1])}"
                + (f" ({int(refused.sum())} of {len(r)} targets refused)" if len(r) > 1 else ""),
                target=self._target_dict(r, a, h_in, i), nearest=self._nearest(X[i : i + 1]), reason=reasons[i])
        W = np.matmul(S, self._W)  # (n, 3, n_basis): the TDMP refit, exactly
        return PlanBatch(
            R_m=R, beta_rad=beta, h_m=h, weights=W, transforms=S, release_time_s=rel.time_s,
            release_position_m=rel.position_m, release_velocity_mps=v,
            predicted_r_m=r_hat, predicted_alpha_rad=a_hat,
            predicted_landing_m=q, refused=refused, outside_box=~in_box, reasons=reasons, _adapter=self,
        )

    @staticmethod
    def _target_dict(r, a, h, i) -> dict[str, float]:
        d = {"r_m": float(r[i]), "alpha_deg": float(np.rad2deg(a[i]))}
        if h is not None:
            d["h_m"] = float(h[i])
        return d

    def plan(self, r_m: float, alpha_rad: float, h_m: float | None = None, *, allow_extrapolation: bool = False,
             refine: int = 0, check_arm: bool | None = None) -> Plan:
        """Plan one throw to land at radius ``r_m`` [m], azimuth ``alpha_rad`` [rad].

        Parameters
        ----------
        h_m : float, optional
            Endpoint height [m]: required when the map takes it as input (kernel map).
        allow_extrapolation : bool
            Return a flagged plan instead of raising OutOfManifoldError.
        refine : int
            Newton steps through the forward model (0 = the map's answer as is).
        check_arm : bool, optional
            Check reach, joint and speed limits along the motion. Default: only for endpoints
            outside the meta box (inside, the typical throw is verified for the whole box),
            and always for a task whose typical throw is not the shipped one.

        Raises
        ------
        OutOfManifoldError, UnreachableError, ValidationError

        Notes
        -----
        A plain target (numbers) that every check accepts with room to spare is planned on
        Python floats (:meth:`_plan_scalar`, refinement included); any other (arrays, a
        refusal, a check within round-off of its bound) goes through :meth:`plan_many`, which
        decides and words the refusals. Both give the same plan to round-off (tests compare).
        """
        # a flag that waives a check is refused unless it is a bool: "no" is truthy
        if allow_extrapolation is not False and allow_extrapolation is not True:
            allow_extrapolation = check_bool(allow_extrapolation, "allow_extrapolation")
        if check_arm is not None and check_arm is not False and check_arm is not True:
            check_arm = check_bool(check_arm, "check_arm", allow_none=True)
        plan = None
        if type(refine) is int and 0 <= refine <= MAX_REFINE_STEPS:
            plan = self._plan_scalar(r_m, alpha_rad, h_m, refine)
        if plan is None:
            return self._plan_batched(r_m, alpha_rad, h_m, allow_extrapolation=allow_extrapolation, refine=refine,
                                      check_arm=check_arm)
        # the scalar path accepts endpoints inside the meta box only: the arm check is the
        # caller's wish or the unverified typical throw's
        if check_arm or (check_arm is None and not self._verified):
            self._check_arm(plan)
        return plan

    def _landing_floats(self, R: float, beta: float, h: float) -> tuple[float, float] | None:
        """Predicted landing ``(r, alpha)`` of one endpoint on floats (:meth:`_land`'s arithmetic);
        None for an endpoint :meth:`_land` would not land (left to the batched path, which
        decides and words it)."""
        _, p, v_holder = self.task.release_one(self.task.transform_one(R, beta, h))
        if not p[2] >= LANDING_HEIGHT_M:
            return None
        try:
            _, q = land_one(self.flight, p, v_holder, R, beta, self._R_max)
        except ValidationError:  # outside Eq. 6's domain, a wild speed, still in the air after 10 s
            return None
        return math.hypot(q[0], q[1]), math.atan2(q[1], q[0])

    def _refine_floats(self, r: float, a: float, R: float, beta: float, h: float,
                       steps: int) -> tuple[float, float] | None:
        """:meth:`_refine` for one target on floats (the same Newton steps and differences; the
        2 x 2 step by Cramer's rule); None where a step leaves what :meth:`_landing_floats`
        lands or the Jacobian is singular."""
        e = _REFINE_STEP
        for _ in range(steps):
            pts = [self._landing_floats(Rk, bk, h) for Rk, bk in
                   ((R, beta), (R + e, beta), (R - e, beta), (R, beta + e), (R, beta - e))]
            if None in pts:
                return None
            (r0, a0), (r1, a1), (r2, a2), (r3, a3), (r4, a4) = pts
            j00, j10 = (r1 - r2) / (2 * e), (a1 - a2) / (2 * e)
            j01, j11 = (r3 - r4) / (2 * e), (a3 - a4) / (2 * e)
            dr, da = r - r0, a - a0
            det = j00 * j11 - j01 * j10
            if not (math.isfinite(det) and det != 0.0):
                return None
            R, beta = R + (j11 * dr - j01 * da) / det, beta + (j00 * da - j10 * dr) / det
        return R, beta

    def _plan_scalar(self, r_m: Any, alpha_rad: Any, h_m: Any, refine: int = 0) -> Plan | None:
        """:meth:`plan` for one target in scalar arithmetic, or None to leave it to plan_many.

        Each check of plan_many on the same numbers, in the same order; every test but the
        range's (whose inputs are bit for bit plan_many's) must pass by more than
        ``_EDGE``, so that a round-off difference between the two paths cannot accept what
        plan_many would refuse.
        """
        x = self.model.target_row(r_m, alpha_rad, h_m)  # (n_in,) floats, table units
        if x is None:  # not plain numbers, or a bad one: plan_many's checks name it
            return None
        for v, (lo, hi) in zip(x, self._range_bounds):
            if not lo <= v <= hi:
                return None
        if not self.support.hull_excess(x) < -_EDGE:
            return None
        R, beta, h = self.model.endpoint_one(x)
        if refine:
            refined = self._refine_floats(float(r_m), float(alpha_rad), R, beta, h, refine)
            if refined is None:
                return None
            R, beta = refined
        R0, R1, b0, b1, h0, h1 = self._box_bounds
        # inside the box (NaN fails) implies the endpoint plan_many's impossibility test wants
        if not (R0 + _EDGE < R < R1 - _EDGE and b0 + _EDGE < beta < b1 - _EDGE and h0 + _EDGE < h < h1 - _EDGE):
            return None
        S = self.task.transform_one(R, beta, h)  # (9,) floats, row by row
        t_rel, p, v_holder = self.task.release_one(S)
        if not p[2] > LANDING_HEIGHT_M + _EDGE:
            return None
        v, q = land_one(self.flight, p, v_holder, R, beta, self._R_max)
        r, a = float(r_m), float(alpha_rad)
        r_hat, a_hat = math.hypot(q[0], q[1]), math.atan2(q[1], q[0])
        if not (abs(r_hat - r) < self.landing_tol["r_rel"] * r - _EDGE and abs(a_hat - a) < self._alpha_tol_rad - _EDGE):
            return None
        motion = self._motion_one(np.array(self._pick_S_x0(S + self._start_floats)).reshape(3, -1))
        states = np.array([p, v, q])  # (3, 3): release position, ball velocity, landing
        target = {"r_m": r, "alpha_rad": a}
        if h_m is not None:
            target["h_m"] = float(h_m)
        return Plan(
            target=target, R_m=R, beta_rad=beta, h_m=h, weights=np.array(S).reshape(3, 3) @ self._W,
            trajectory=motion, release_time_s=t_rel, release_position_m=states[0], release_velocity_mps=states[1],
            predicted_r_m=r_hat, predicted_alpha_rad=a_hat, predicted_landing_m=states[2], flight=self.flight,
            refine_iterations=refine,
        )

    def _motion_one(self, S_x0: np.ndarray) -> Rollout:
        """One plan's motion from ``[S | x0]`` (3, K): the product of :meth:`_motions`, unbatched."""
        n_steps = self._typ.t.shape[0]
        out = np.matmul(S_x0, self._typ_stack_T).T  # (3 * n_steps, 3), a view
        return Rollout(self._typ.t, out[:n_steps], out[n_steps : 2 * n_steps], out[2 * n_steps :])

    def _check_arm(self, plan: Plan) -> None:
        """Refuse a plan whose motion the arm cannot follow (reach, joint and speed limits)."""
        motion, target = plan.trajectory, plan.target
        report = hp6.check_trajectory(motion.t, motion.position, HOLDER_ORIENTATION)
        if not bool(report.ok):
            h = target.get("h_m")
            X, r, a, h_in = self.model.target_inputs(target["r_m"], target["alpha_rad"], h)
            nearest = self._nearest(X)
            raise UnreachableError(
                f"the arm cannot execute the throw for target (r {target['r_m']:.4g} m, alpha "
                f"{np.rad2deg(target['alpha_rad']):.4g} deg" + ("" if h is None else f", h {h:.4g} m")
                + f"): {report.reason}; nearest supported target: {nearest}",
                target=self._target_dict(r, a, h_in, 0), nearest=nearest, reason=str(report.reason))

    def _plan_batched(self, r_m: Any, alpha_rad: Any, h_m: Any = None, *, allow_extrapolation: bool = False,
                      refine: int = 0, check_arm: bool | None = None) -> Plan:
        """:meth:`plan` through :meth:`plan_many` (the reference the scalar path is tested against)."""
        batch = self.plan_many(r_m, alpha_rad, h_m, allow_extrapolation=allow_extrapolation, refine=refine)
        if len(batch) != 1:
            raise ValidationError("plan takes one target; use plan_many for several")
        motion = self._motions(batch.transforms)[0]
        reasons = [batch.reasons[0]] if batch.reasons[0] else []
        # the checked target as plan_many read it (the same floats as np.atleast_1d(r_m)[0])
        target = {"r_m": float(np.ravel(r_m)[0]), "alpha_rad": float(np.ravel(alpha_rad)[0])}
        if h_m is not None:
            target["h_m"] = float(np.ravel(h_m)[0])
        plan = Plan(
            target=target, R_m=float(batch.R_m[0]), beta_rad=float(batch.beta_rad[0]), h_m=float(batch.h_m[0]),
            weights=batch.weights[0], trajectory=motion, release_time_s=float(batch.release_time_s[0]),
            release_position_m=batch.release_position_m[0], release_velocity_mps=batch.release_velocity_mps[0],
            predicted_r_m=float(batch.predicted_r_m[0]), predicted_alpha_rad=float(batch.predicted_alpha_rad[0]),
            predicted_landing_m=batch.predicted_landing_m[0], flight=self.flight,
            extrapolated=bool(reasons), reasons=reasons, refine_iterations=int(refine),
        )
        if check_arm or (check_arm is None and (bool(batch.outside_box[0]) or not self._verified)):
            self._check_arm(plan)
        return plan

    # -------------------------------------------------------------- files
    def save(self, path: str | os.PathLike) -> Path:
        """Save map, task settings and adapter settings as one versioned bundle (no pickle)."""
        map_meta, map_arrays = self.model._parts()
        meta = {"map": map_meta, "task": self.task.config.to_dict(), "flight": self.flight, "landing_tol": self.landing_tol}
        return save_bundle(path, "Adapter", FORMAT_VERSION, meta, {f"map/{k}": v for k, v in map_arrays.items()})

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Adapter":
        """Load an adapter bundle, or build an adapter around a map folder written by ``fit``.

        Every field is checked against what :meth:`save` writes: the map's (see
        :meth:`TaskMetaMap._from_parts`), the task configuration (by :class:`ThrowConfig`:
        types, sizes, a box inside the verified one), the flight model and a landing
        tolerance no wider than :data:`DEFAULT_LANDING_TOL`.

        Raises
        ------
        ModelFileError
            Naming the file and the first field that is missing or malformed.
        """
        meta, arrays, kind = load_bundle(path, ("Adapter", "TaskMetaMap"), FORMAT_VERSION)
        if kind == "TaskMetaMap":
            return cls._checked(path, TaskMetaMap._from_parts(meta, arrays, path))
        f = ModelFields(meta, path)
        model = TaskMetaMap._from_parts(
            f.get("map"), {k[4:]: v for k, v in arrays.items() if k.startswith("map/")}, path, prefix="map.")
        t = f.sub("task")
        cfg = {name: t.get(name) for name in ThrowConfig.__dataclass_fields__}
        try:
            config = ThrowConfig(**cfg)
        except ValidationError as exc:
            raise ModelFileError(f"{path}: field task.{exc}") from None
        flight = f.choice("flight", FLIGHT_MODELS)
        tol = f.get("landing_tol")
        try:
            tol = check_landing_tol(tol, "landing_tol")
        except ValidationError as exc:
            raise ModelFileError(f"{path}: field {exc}") from None
        task = default_task() if config == ThrowConfig() else ThrowingTask(config)
        return cls._checked(path, model, task, flight, tol)

    @classmethod
    def _checked(cls, path: Any, *args: Any) -> "Adapter":
        try:
            return cls(*args)
        except ValidationError as exc:
            raise ModelFileError(f"{path}: the map cannot drive an adapter ({exc})") from None
