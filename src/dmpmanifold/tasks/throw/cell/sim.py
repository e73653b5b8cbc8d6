"""Robot-cell throws: plan -> controller -> servos -> the ball leaves its cup by contact -> flight -> camera.

One throw
---------
1. **Plan** as the ideal engine (:mod:`dmpmanifold.tasks.throw.engine.sim`): the TDMP motion,
   the analytic IK under the holder law; an unreachable motion raises
   :class:`~dmpmanifold.errors.UnreachableError` (or is NaN in a batch).
2. **Variation** of this throw (:mod:`.variation`): ball mass and radius, holder friction; the
   compiled model is changed in place for the throw and restored after it.
3. **Controller** (:mod:`.controller`): link sampling, interpolation, smoothing, limits, noise,
   delay -> the servo reference on the 1 ms grid.
4. **Servo and contact** (:mod:`.model`): MuJoCo steps the arm (joint friction, inertias,
   payload) under its PD servos; the ball starts seated on the cup's ring, carried by contact
   only. The **release** is the end of the last ball-cup contact before the ball has left the
   cup for good (its centre more than ``r + 20 mm`` from the cup's seat); its time and the
   ball's velocity at that step are the release time and velocity.
5. **Flight and landing**: as in the engine (drag, sticky floor), first contact on the step's
   Hermite interpolant, then until the ball rests.
6. **Camera** (``camera=True``): the overhead camera renders the resting ball, the vision
   pipeline (:func:`~dmpmanifold.tasks.throw.vision.detect.detect_ball`, the homography from the
   mat's fiducials, parallax for the nominal ball radius) reads the landing. That reading is
   the cell's landing ``(r, alpha)``, as in the paper; without the camera it is the true rest point.

Cost (``benchmarks/check_robot_cell.py --section cost``): ~2x the ideal engine per throw without
the camera (the ball-cup contact makes MuJoCo's steps ~4x slower while the ball is in the cup),
~4x with it (render and detection).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from ...._validation import check_bool, positive_float, positive_int
from ....data.designs import check_seed
from ....errors import UnreachableError, ValidationError
from ....robots.hp6 import (
    DEFAULT_HP6,
    HP6,
    check_arm,
    check_trajectory,
    forward_kinematics,
)
from ..engine.mjcf import (
    BALL_BODY,
    BALL_GEOM,
    BALL_JOINT,
    CAMERA_NAME,
    HOLD_EQUALITY,
    MJCF_JOINT_NAMES,
    TOOL_SITE,
)
from ..engine.sim import (
    EngineError,
    EngineThrow,
    _import_mujoco,
    check_engine_options,
    check_image_size,
    check_max_flight_s,
    check_settle_s,
)
from ..flight import CELL_FLIGHT
from ..holder import HOLDER_ORIENTATION
from ..results import ThrowResult
from ..throw import ThrowingTask, check_meta, check_task, default_task
from ..vision.camera import OVERHEAD_SIZE_PX, RenderingUnavailableError
from .controller import controller_reference
from .model import RING_PREFIX, cell_mjcf, seat_offset_m
from .parameters import DEFAULT_PARAMETERS, CellParameters
from .release import cup_axis_tool, mount_tilt_for, quasi_static_release_time
from .variation import ThrowVariation, draw_variation, throw_rng

__all__ = ["DEFAULT_MOUNT_TILT_DEG", "CellBatchResult", "CellResult", "CellThrow", "calibrated_mount_tilt_deg", "simulate_cell_throw", "simulate_cell_throws"]


_GONE_M = 0.02  # the ball has left the cup for good once its centre is this far beyond one radius from the seat
_MAX_HOLD_S = 1.5  # after the reference ends, the ball must have left within this time


@dataclass(frozen=True, eq=False)
class CellResult:
    """One throw of the robot cell (SI, radians; world frame, floor at z = 0).

    Attributes
    ----------
    R_m, beta_rad, h_m : float
        Meta parameters.
    variation : ThrowVariation
        This throw's ball and holder.
    release_time_s : float
        End of the last ball-cup contact [s] (from the start of the motion).
    planned_release_time_s : float
        The plan's peak-speed instant [s].
    quasi_static_release_time_s : float
        When the plan's cup would tip the ball out in the quasi-static picture (:mod:`.release`) [s].
    release_position_m, release_velocity_mps : ndarray, shape (3,)
        The ball's state at the release.
    holder_velocity_mps : ndarray, shape (3,)
        The cup's (tool site's) velocity at the release.
    planned_release_position_m, planned_release_velocity_mps : ndarray, shape (3,)
        The plan's release state (peak speed).
    landing_position_m : ndarray, shape (3,)
        First contact (centre one nominal radius above the floor) [m].
    flight_time_s : float
    rest_position_m : ndarray, shape (3,)
    r_true_m, alpha_true_rad : float
        Task parameters of the true rest point.
    r_m, alpha_rad : float
        The cell's landing: the camera's reading of the rest point (``camera=True``) or the true rest point.
    camera_read : bool
        Whether ``r_m, alpha_rad`` come from the camera.
    tracking_error_max_m, tracking_error_at_release_m : float
        Tool distance from the planned tool over the motion, largest and at the release [m]
        (the controller's delay and smoothing included).
    limited_fraction : float
        Fraction of the controller's samples at which a joint limit acted.
    compute_time_s : float
        Wall time (controller, simulation, camera) [s].
    """

    R_m: float
    beta_rad: float
    h_m: float
    variation: ThrowVariation
    release_time_s: float
    planned_release_time_s: float
    quasi_static_release_time_s: float
    release_position_m: np.ndarray
    release_velocity_mps: np.ndarray
    holder_velocity_mps: np.ndarray
    planned_release_position_m: np.ndarray
    planned_release_velocity_mps: np.ndarray
    landing_position_m: np.ndarray
    flight_time_s: float
    rest_position_m: np.ndarray
    r_true_m: float
    alpha_true_rad: float
    r_m: float
    alpha_rad: float
    camera_read: bool
    tracking_error_max_m: float
    tracking_error_at_release_m: float
    limited_fraction: float
    compute_time_s: float

    @property
    def release_delay_s(self) -> float:
        """Release time minus the planned peak-speed instant [s] (> 0: the ball left late)."""
        return self.release_time_s - self.planned_release_time_s

    @property
    def speed_ratio(self) -> float:
        """Release speed over the planned release speed [-]."""
        return float(np.linalg.norm(self.release_velocity_mps) / np.linalg.norm(self.planned_release_velocity_mps))


def check_cell_params(params: Any) -> CellParameters:
    """``params`` if it is :class:`~.parameters.CellParameters`, else a ValidationError naming it."""
    if not isinstance(params, CellParameters):
        raise ValidationError(f"params must be CellParameters, got {type(params).__name__}")
    return params


class CellThrow(EngineThrow):
    """A compiled robot cell (module docstring); build once, throw many.

    Parameters
    ----------
    params : CellParameters
    arm : HP6, optional
    task : ThrowingTask, optional
        Sets the mounting tilt when ``params.mount_tilt_deg`` is None (:func:`~.release.mount_tilt_for`).
    image_size_px : (int, int)
        (width, height) of the rendered image, two integers MuJoCo can render
        (:func:`~dmpmanifold.tasks.throw.vision.camera.check_render_size`: sides 16 .. 16384 px, within 8:1).

    Raises
    ------
    ValidationError
        ``params`` not :class:`~.parameters.CellParameters`, ``task`` not a ThrowingTask or
        None, ``image_size_px`` not two integers >= 1 or not a size MuJoCo can render,
        before MuJoCo is loaded.
    """

    def __init__(self, params: CellParameters = DEFAULT_PARAMETERS, arm: HP6 | None = None, *,
                 task: ThrowingTask | None = None, image_size_px: tuple[int, int] = OVERHEAD_SIZE_PX) -> None:
        check_cell_params(params)
        w, h = check_image_size(image_size_px)
        task = check_task(task)
        mujoco = self._mj = _import_mujoco()
        self.params = params
        self.arm = check_arm(arm)
        theta = math.radians(params.rim_angle_deg)
        self.mount_tilt_rad = (math.radians(params.mount_tilt_deg) if params.mount_tilt_deg is not None
                               else mount_tilt_for(task, theta, self.arm))
        self.image_size_px = (w, h)
        self.xml = cell_mjcf(params, self.arm, self.mount_tilt_rad, offscreen_size_px=(max(w, 1280), max(h, 960)))
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        m, obj = self.model, mujoco.mjtObj
        jids = [mujoco.mj_name2id(m, obj.mjOBJ_JOINT, n) for n in MJCF_JOINT_NAMES]
        if [int(m.jnt_qposadr[j]) for j in jids] != list(range(6)):
            raise EngineError("the arm joints must be the first six qpos entries of the model")
        bj = mujoco.mj_name2id(m, obj.mjOBJ_JOINT, BALL_JOINT)
        self._bq, self._bd = int(m.jnt_qposadr[bj]), int(m.jnt_dofadr[bj])
        self._tool = mujoco.mj_name2id(m, obj.mjOBJ_SITE, TOOL_SITE)
        self._ball_geom = mujoco.mj_name2id(m, obj.mjOBJ_GEOM, BALL_GEOM)
        self._ball_body = mujoco.mj_name2id(m, obj.mjOBJ_BODY, BALL_BODY)
        self._hold = mujoco.mj_name2id(m, obj.mjOBJ_EQUALITY, HOLD_EQUALITY)
        ring = [i for i in range(m.ngeom) if (mujoco.mj_id2name(m, obj.mjOBJ_GEOM, i) or "").startswith(RING_PREFIX)]
        self._ring = np.array(ring)
        self._ring_lo, self._ring_hi = min(ring), max(ring)
        self._cup_axis_tool = cup_axis_tool(self.mount_tilt_rad, self.arm)  # (3,)
        self._nominal = (m.geom_size[self._ball_geom].copy(), float(m.body_mass[self._ball_body]),
                         m.body_inertia[self._ball_body].copy(), float(m.geom_rbound[self._ball_geom]),
                         m.geom_friction[self._ring].copy())
        self._renderer: Any = None
        self._calibration: Any = None

    # ------------------------------------------------------------------ per-throw model changes

    def _apply(self, var: ThrowVariation) -> None:
        m = self.model
        r, mass = var.ball_radius_m, var.ball_mass_kg
        m.geom_size[self._ball_geom, 0] = r
        m.geom_rbound[self._ball_geom] = r
        m.body_mass[self._ball_body] = mass
        m.body_inertia[self._ball_body] = 0.4 * mass * r * r  # solid sphere
        m.geom_friction[self._ring, 0] = var.holder_friction

    def _restore(self) -> None:
        m = self.model
        size, mass, inertia, rbound, fric = self._nominal
        m.geom_size[self._ball_geom] = size
        m.geom_rbound[self._ball_geom] = rbound
        m.body_mass[self._ball_body] = mass
        m.body_inertia[self._ball_body] = inertia
        m.geom_friction[self._ring] = fric

    def _touching(self) -> bool:
        d = self.data
        n = d.ncon
        if n == 0:
            return False
        g = d.contact.geom[:n]  # (n, 2)
        return bool(np.any((g >= self._ring_lo) & (g <= self._ring_hi)))

    def calibration(self) -> Any:
        """The camera's homography from the mat's fiducials (ideal marks), built on first use."""
        if self._calibration is None:
            from ..vision.calibration import Calibration
            from ..vision.camera import camera_from_mujoco
            from ..vision.synthetic import mat_marker_pixels

            mujoco = self._mj
            mujoco.mj_forward(self.model, self.data)
            cam = camera_from_mujoco(self.model, self.data, CAMERA_NAME, *self.image_size_px)
            px, fl = mat_marker_pixels(cam)
            self._calibration = Calibration.from_points(px, fl, camera_matrix=cam.camera_matrix)
        return self._calibration

    # ------------------------------------------------------------------ the throw

    def throw(self, times: np.ndarray, q: np.ndarray, variation: ThrowVariation, rng: np.random.Generator | None, *,
              settle_s: float = 1.0, max_flight_s: float = 3.0, camera: bool = True,
              keep_camera_miss: bool = False) -> dict[str, Any]:
        """Execute a planned joint trajectory (times (n,), q (n, 6)); the engine part of :class:`CellResult`.

        A ball the camera does not find raises the detector's error, unless ``keep_camera_miss``:
        then the throw's record is returned with NaN camera reading and ``camera_miss`` (the
        error, ``"NoBallError: ..."``; None when the camera found the ball), since the ball
        was released, flew and rests, and only its reading is missing.
        """
        # checked here as EngineThrow.run checks them: unchecked, settle_s=nan ran the throw and
        # failed in the flight's int() ("cannot convert float NaN to integer"), camera="no" was truthy
        settle_s = check_settle_s(settle_s)
        max_flight_s = check_max_flight_s(max_flight_s)
        camera = bool(check_bool(camera, "camera"))
        mujoco, m, d = self._mj, self.model, self.data
        wall0 = time.perf_counter()
        ref = controller_reference(times, q, self.params, self.arm, rng)
        n = len(ref.times) - 1
        ctrl = np.concatenate([ref.q, ref.qdot], axis=1)  # (n + 1, 12)
        ctrl_hold = np.concatenate([ref.q[-1], np.zeros(6)])
        self._apply(variation)
        try:
            # start: arm at the reference's first pose, ball seated on the ring at rest
            mujoco.mj_resetData(m, d)
            d.time = float(ref.times[0])
            d.qpos[:6] = ref.q[0]
            d.eq_active[self._hold] = 0
            mujoco.mj_kinematics(m, d)
            axis_w = d.site_xmat[self._tool].reshape(3, 3) @ self._cup_axis_tool
            bq, bd = self._bq, self._bd
            d.qpos[bq : bq + 3] = d.site_xpos[self._tool] + seat_offset_m(variation.ball_radius_m, self.params) * axis_w
            d.qpos[bq + 3 : bq + 7] = (1.0, 0.0, 0.0, 0.0)
            d.ctrl[:] = ctrl[0]
            mujoco.mj_forward(m, d)
            q_hist = np.empty((n + 1, 6))
            q_hist[0] = d.qpos[:6]

            def record_step(k: int) -> None:
                q_hist[k] = d.qpos[:6]

            def ctrl_at(k: int) -> np.ndarray:
                return ctrl[k] if k <= n else ctrl_hold

            touched = False
            cand: dict[str, Any] | None = None
            k = 0
            r_ball = variation.ball_radius_m
            k_max = n + int(_MAX_HOLD_S / m.opt.timestep)
            while True:
                d.ctrl[:] = ctrl_at(k)
                mujoco.mj_step(m, d)
                k += 1
                if k <= n:
                    record_step(k)
                if self._touching():
                    if k >= k_max:
                        # checked here too: the limit below is skipped while the ball touches the
                        # cup, so a ball that stayed seated (a slow or late arm) looped for ever
                        raise EngineError(f"the ball did not leave the cup: still in it {_MAX_HOLD_S:g} s after the "
                                          f"controller's reference ended (t = {d.time:.3f} s)")
                    touched, cand = True, None
                    continue
                if touched and cand is None:
                    # contact just ended: the release state, unless the ball falls back into the cup
                    _, _, v_tool, _ = self._tool_state()
                    cand = dict(time=float(d.time), position=d.qpos[bq : bq + 3].copy(),
                                velocity=d.qvel[bd : bd + 3].copy(), holder=v_tool, k=k)
                seat = d.site_xpos[self._tool]
                if cand is not None and np.linalg.norm(d.qpos[bq : bq + 3] - seat) > r_ball + _GONE_M:
                    break
                if d.qpos[bq + 2] < 0.5 * r_ball or k >= k_max:
                    raise EngineError("the ball did not leave the cup" if touched else "the ball never sat in the cup")
            self._check_sane()
            # the ball is free: the engine's flight, landing and rest (the arm finishes its motion)
            # landing height at the cell's nominal radius, not the engine's 26 mm: a larger ball
            # rested above that height and "did not land", a smaller one landed before touching
            fl = self._fly(k, ctrl_at, float(m.opt.timestep), n, record_step, settle_s=settle_s,
                           max_flight_s=max_flight_s, t_release=cand["time"], ball_radius_m=self.params.ball_radius_m)
            self._check_sane()
            rest = fl["rest_position_m"]
            r_cam = a_cam = math.nan
            camera_miss: str | None = None
            if camera:
                from ..vision.detect import DetectionError, detect_ball

                image, _ = self.render()
                try:
                    uv = detect_ball(image).pixel
                except DetectionError as exc:
                    if not keep_camera_miss:
                        raise
                    camera_miss = f"{type(exc).__name__}: {exc}"
                else:
                    r_cam, a_cam = self.calibration().landing_from_pixel(uv, ball_radius_m=self.params.ball_radius_m)
        finally:
            self._restore()
        tool_actual = forward_kinematics(q_hist, arm=self.arm)[:, :3, 3]  # (n + 1, 3)
        q_plan = np.stack([np.interp(ref.times, times, q[:, j]) for j in range(6)], axis=1)
        tool_plan = forward_kinematics(q_plan, arm=self.arm)[:, :3, 3]
        err = np.linalg.norm(tool_actual - tool_plan, axis=1)
        return dict(
            release_time_s=cand["time"], release_position_m=cand["position"], release_velocity_mps=cand["velocity"],
            holder_velocity_mps=cand["holder"],
            landing_position_m=fl["landing_position_m"], flight_time_s=fl["landing_time_s"] - cand["time"],
            rest_position_m=rest, r_true_m=float(np.hypot(rest[0], rest[1])), alpha_true_rad=float(np.arctan2(rest[1], rest[0])),
            r_cam=r_cam, a_cam=a_cam, camera_miss=camera_miss,
            tracking_error_max_m=float(err.max()),
            tracking_error_at_release_m=float(np.interp(cand["time"], ref.times, err)),
            limited_fraction=ref.limited_fraction, compute_time_s=time.perf_counter() - wall0,
        )


# ----------------------------------------------------------------------------- planning and batches


@dataclass(frozen=True)
class _Plan:
    R: float
    beta: float
    h: float
    times: np.ndarray
    q: np.ndarray
    ik_ok: bool
    reason: str
    release_time: float
    release_position: np.ndarray
    release_velocity: np.ndarray
    quasi_static: float


def _plan(task: ThrowingTask, R: np.ndarray, beta: np.ndarray, h: np.ndarray, arm: HP6, tilt: float,
          rim: float) -> list[_Plan]:
    roll = task.motion(R, beta, h, enforce_box=False)
    rep = check_trajectory(roll.t, roll.position, HOLDER_ORIENTATION, arm=arm)
    rel = task.release(R, beta, h, enforce_box=False)
    out = []
    for i in range(len(R)):
        qs = quasi_static_release_time(roll.t, roll.position[i], roll.acceleration[i], tilt, rim, arm)
        out.append(_Plan(float(R[i]), float(beta[i]), float(h[i]), roll.t, rep.trajectory.q[i], bool(rep.ik_ok[i]),
                         str(rep.reason[i]), float(rel.time_s[i]), rel.position_m[i], rel.velocity_mps[i], qs))
    return out


def calibrated_mount_tilt_deg(params: CellParameters, arm: HP6 | None = None, *, tolerance_s: float = 0.002) -> float:
    """The mounting tilt [deg] at which the cell's typical throw releases at the planned peak-speed instant.

    The paper's procedure (Section 4.1: the holder set so the ball leaves at the maximal
    velocity), done on the cell as an operator would with trial throws: the typical throw (the
    box centre), every throw-to-throw variation off, the tilt adjusted by the secant method
    until the contact release is within ``tolerance_s`` of the planned peak-speed instant. It
    starts from the quasi-static tilt (:func:`~.release.mount_tilt_for`), where the ball only
    starts to tip at the peak and leaves later. A larger tilt releases earlier. Nothing of
    Table I enters. Cached per parameter set (~4-10 trial throws).

    Raises
    ------
    ValidationError
        ``params`` not CellParameters, ``arm`` not an HP6 or None, ``tolerance_s`` not a
        finite number > 0, before any trial throw.
    """
    # checked here, not in the cached function: that runs only on a cache miss (an unhashable
    # params failed in lru_cache's words, a bad tolerance_s was used after the trial throws)
    check_cell_params(params)
    return _calibrated_mount_tilt_deg(params, check_arm(arm), positive_float(tolerance_s, "tolerance_s"))


@lru_cache(maxsize=32)
def _calibrated_mount_tilt_deg(params: CellParameters, arm: HP6, tolerance_s: float) -> float:
    """:func:`calibrated_mount_tilt_deg` of checked arguments, cached."""
    task = default_task()
    quiet = params.without_variation()
    box = task.config.box
    mid = [0.5 * (box[k][0] + box[k][1]) for k in ("R_m", "beta_deg", "h_m")]

    def delay(tilt_deg: float) -> float:
        res = simulate_cell_throw(mid[0], math.radians(mid[1]), mid[2], task, params=quiet.with_(mount_tilt_deg=tilt_deg),
                                  camera=False, arm=arm)
        return res.release_delay_s

    # delay(tilt) falls with the tilt (a cup tilted further tips the ball out earlier): bracket
    # the root from the quasi-static tilt, then regula falsi, bisecting where the release jumps
    # (a ball that rolls out on a later wobble of the arm); the best tilt found is kept
    x0 = math.degrees(mount_tilt_for(task, math.radians(params.rim_angle_deg), arm))
    seen = {x0: delay(x0)}
    step = 2.0 if seen[x0] > 0 else -2.0
    x1 = x0
    for _ in range(12):
        x1 = x1 + step
        seen[x1] = delay(x1)
        if (seen[x1] > 0) != (seen[x0] > 0):
            break
        x0 = x1
    else:
        raise EngineError("could not set the holder so the typical throw releases at its peak speed: no tilt within "
                          f"{abs(12 * step):.0f} deg of the quasi-static one brackets it")
    lo, hi = (x0, x1) if seen[x0] > 0 else (x1, x0)  # delay(lo) > 0 > delay(hi)
    for k in range(14):
        f_lo, f_hi = seen[lo], seen[hi]
        x = lo + f_lo * (hi - lo) / (f_lo - f_hi) if k % 2 == 0 else 0.5 * (lo + hi)
        seen[x] = f = delay(x)
        if abs(f) <= tolerance_s:
            break
        lo, hi = (x, hi) if f > 0 else (lo, x)
    return float(min(seen, key=lambda t: abs(seen[t])))


DEFAULT_MOUNT_TILT_DEG: float = 142.40748057481323
""":func:`calibrated_mount_tilt_deg` of the default parameters on the default arm [deg], stored so a
new process need not repeat the ~10 trial throws (test_robot_cell checks it is reproduced)."""


def _resolved(params: CellParameters, arm: HP6) -> CellParameters:
    """``params`` with the mounting tilt set (calibrated when it is None)."""
    if params.mount_tilt_deg is not None:
        return params
    if params.without_variation() == DEFAULT_PARAMETERS.without_variation() and arm == DEFAULT_HP6:
        return params.with_(mount_tilt_deg=DEFAULT_MOUNT_TILT_DEG)  # the variation does not enter the calibration
    return params.with_(mount_tilt_deg=calibrated_mount_tilt_deg(params, arm))


@lru_cache(maxsize=4)
def _cell(params: CellParameters, arm: HP6, image_size_px: tuple[int, int]) -> CellThrow:
    # one compiled cell per process and parameter set (joblib workers build it once each)
    return CellThrow(params, arm, image_size_px=image_size_px)


def _execute(plan: _Plan, cell: CellThrow, rng: np.random.Generator, *, camera: bool, settle_s: float,
             keep_camera_miss: bool = False) -> CellResult | tuple[str, CellResult]:
    """The throw of ``plan``: its :class:`CellResult`, or with ``keep_camera_miss`` and a ball the camera
    did not find, ``(reason, result)`` whose camera reading is NaN (its release and rest are known)."""
    if not plan.ik_ok:
        raise UnreachableError(
            f"the arm cannot follow the throw to R = {plan.R:.3f} m, beta = {math.degrees(plan.beta):.2f} deg, "
            f"h = {plan.h:.3f} m: {plan.reason}",
            target={"R_m": plan.R, "beta_deg": math.degrees(plan.beta), "h_m": plan.h}, reason=plan.reason)
    var = draw_variation(cell.params, rng)
    raw = cell.throw(plan.times, plan.q, var, rng, camera=camera, settle_s=settle_s, keep_camera_miss=keep_camera_miss)
    r_cam, a_cam, miss = raw.pop("r_cam"), raw.pop("a_cam"), raw.pop("camera_miss")
    res = CellResult(
        R_m=plan.R, beta_rad=plan.beta, h_m=plan.h, variation=var, planned_release_time_s=plan.release_time,
        quasi_static_release_time_s=plan.quasi_static, planned_release_position_m=plan.release_position,
        planned_release_velocity_mps=plan.release_velocity,
        r_m=r_cam if camera else raw["r_true_m"], alpha_rad=a_cam if camera else raw["alpha_true_rad"],
        camera_read=bool(camera) and miss is None, **raw,
    )
    return res if miss is None else (miss, res)


def simulate_cell_throw(R: float, beta: float, h: float, task: ThrowingTask | None = None, *,
                        params: CellParameters = DEFAULT_PARAMETERS, seed: int = 0, index: int = 0,
                        camera: bool = True, arm: HP6 | None = None, settle_s: float = 1.0) -> CellResult:
    """One throw of the robot cell to endpoint (R [m], beta [rad], h [m]); draws from ``default_rng([seed, index])``.

    Parameters are those of :func:`simulate_cell_throws` (one throw: scalars), and ``index``
    (an integer >= 0), the throw's place in a batch seeded ``seed``.

    Raises
    ------
    ValidationError
        A malformed argument, named, before the throw (``settle_s``, ``camera``, ``seed``,
        ``index``, ``params``, ``task``, meta parameters).
    UnreachableError
        The IK cannot follow the planned motion.
    EngineError
        The simulation diverged, or the ball did not leave the cup or did not land.
    """
    seed = check_seed(seed)
    index = positive_int(index, "index", minimum=0)
    camera, settle_s = _check_throw_options(params, camera, settle_s)
    task = check_task(task)
    R_, b_, h_ = check_meta(R, beta, h, task.config.box)
    if R_.size != 1:
        raise ValidationError("simulate_cell_throw takes one throw; use simulate_cell_throws for a batch")
    arm = check_arm(arm)
    cell = _cell(_resolved(params, arm), arm, OVERHEAD_SIZE_PX)
    plan = _plan(task, R_, b_, h_, cell.arm, cell.mount_tilt_rad, math.radians(params.rim_angle_deg))[0]
    return _execute(plan, cell, throw_rng(seed, index), camera=camera, settle_s=settle_s)


def _check_throw_options(params: Any, camera: Any, settle_s: Any) -> tuple[bool, float]:
    """``camera`` and ``settle_s`` checked (and ``params``' type), before a trial throw or a plan.

    ``settle_s`` reaches the engine's step count only after the holder's calibration and the
    plan: unchecked, NaN ran ~1 s and failed in ``int()`` ("cannot convert float NaN to
    integer"), and -1 was taken as no settling at all; 1000 (ms typed as s) ran. ``camera="no"``
    would be truthy.
    """
    check_cell_params(params)
    return bool(check_bool(camera, "camera")), check_settle_s(settle_s)


@dataclass(frozen=True, eq=False)
class CellBatchResult:
    """Cell throws of a batch (failed ones NaN, ``ok = False``, with the reason).

    Attributes
    ----------
    R, beta, h : ndarray, shape (n,)
    ok : ndarray of bool, shape (n,)
    reason : tuple of str
        "ok", or why the throw has no outcome (``"NoBallError: no ball found: ..."``).
    results : tuple of (CellResult or None)
        None where the throw failed.
    released : tuple of (CellResult or None)
        Where the throw failed only in the camera (the ball was released and rests, the camera
        did not find it): its record, camera reading NaN; else None. Empty: none kept.
    """

    R: np.ndarray
    beta: np.ndarray
    h: np.ndarray
    ok: np.ndarray
    reason: tuple[str, ...]
    results: tuple[CellResult | None, ...]
    released: tuple[CellResult | None, ...] = ()

    def __len__(self) -> int:
        return int(self.R.shape[0])

    def column(self, attr: str, width: int | None = None) -> np.ndarray:
        """One attribute of every throw, NaN where a throw failed: shape (n,) or (n, width)."""
        nan = np.nan if width is None else np.full(width, np.nan)
        return np.array([getattr(x, attr) if x is not None else nan for x in self.results], dtype=float)

    def to_throw_result(self) -> ThrowResult:
        """The batch as a :class:`~dmpmanifold.tasks.throw.results.ThrowResult` (``flight="cell"``).

        ``r, alpha`` are the cell's landing (the camera's reading, or the true rest point);
        ``landing_position`` is the rest point the reading refers to.
        """
        r, alpha = self.column("r_m"), self.column("alpha_rad")
        land = np.column_stack([r * np.cos(alpha), r * np.sin(alpha), np.full(len(r), np.nan)])
        land[:, 2] = np.where(np.isfinite(r), self.column("rest_position_m", 3)[:, 2], np.nan)
        # a ball the camera missed was still released: its release state is the cell's, its
        # landing (the camera's reading) and flight time stay NaN as for any throw without one
        rel = self._released_or_ok()
        return ThrowResult(
            R=self.R, beta=self.beta, h=self.h, r=r, alpha=alpha,
            release_time=rel.column("release_time_s"), release_position=rel.column("release_position_m", 3),
            release_velocity=rel.column("release_velocity_mps", 3), landing_position=land,
            flight_time=self.column("flight_time_s"), flight=CELL_FLIGHT,
            reason=tuple("" if ok else why for ok, why in zip(self.ok, self.reason)),
        )

    def _released_or_ok(self) -> CellBatchResult:
        """This batch with the camera-missed throws' records in ``results`` (for their release state)."""
        if not any(x is not None for x in self.released):
            return self
        merged = tuple(x if x is not None else y for x, y in zip(self.results, self.released))
        return CellBatchResult(R=self.R, beta=self.beta, h=self.h, ok=self.ok, reason=self.reason, results=merged)


def _run_chunk(task: ThrowingTask, R: np.ndarray, beta: np.ndarray, h: np.ndarray, index: np.ndarray,
               options: dict[str, Any]) -> list[CellResult | str | tuple[str, CellResult]]:
    # BLAS on one thread and one throw planned at a time (as the engine): a batch's plan differs
    # from its throws' plans in the last bits, so this keeps every throw independent of n_jobs
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return _run_chunk_1thread(task, R, beta, h, index, options)


def _run_chunk_1thread(task: ThrowingTask, R: np.ndarray, beta: np.ndarray, h: np.ndarray, index: np.ndarray,
                       options: dict[str, Any]) -> list[CellResult | str | tuple[str, CellResult]]:
    cell = _cell(options["params"], options["arm"], OVERHEAD_SIZE_PX)
    rim = math.radians(options["params"].rim_angle_deg)
    out: list[CellResult | str | tuple[str, CellResult]] = []
    for lo in range(len(R)):
        sl = slice(lo, lo + 1)
        for i, plan in zip(index[sl], _plan(task, R[sl], beta[sl], h[sl], cell.arm, cell.mount_tilt_rad, rim)):
            try:
                out.append(_execute(plan, cell, throw_rng(options["seed"], int(i)), camera=options["camera"],
                                    settle_s=options["settle_s"], keep_camera_miss=True))
            except UnreachableError as exc:
                if options["on_unreachable"] == "raise":
                    raise
                out.append(str(exc))
            except (EngineError, RenderingUnavailableError) as exc:
                if options["on_unreachable"] == "raise" and isinstance(exc, RenderingUnavailableError):
                    raise
                out.append(f"{type(exc).__name__}: {exc}")
            except Exception as exc:
                if type(exc).__name__ not in ("NoBallError", "MultipleBallsError", "DetectionError"):
                    raise
                out.append(f"{type(exc).__name__}: {exc}")
    return out


def simulate_cell_throws(R: Any, beta: Any, h: Any, task: ThrowingTask | None = None, *,
                         params: CellParameters = DEFAULT_PARAMETERS, n_jobs: int = 1, seed: int = 0,
                         camera: bool = True, arm: HP6 | None = None, settle_s: float = 1.0,
                         enforce_box: bool = True, on_unreachable: str = "raise") -> CellBatchResult:
    """Robot-cell throws for a batch (joblib workers; throw ``i`` draws from ``default_rng([seed, i])``).

    Parameters
    ----------
    R, beta, h : array_like, shape (n,)
        Endpoint radius [m], azimuth [rad], height [m].
    task : ThrowingTask, optional
    params : CellParameters
    n_jobs : int
        Worker processes (results do not depend on it).
    seed : int
        Seed of the throws' variation and servo noise.
    camera : bool
        Read the landing with the camera (else the true rest point).
    arm : HP6, optional
        The arm (default: :data:`~dmpmanifold.robots.hp6.DEFAULT_HP6`).
    settle_s : float
        Time the ball may take to come to rest after landing [s], > 0 and in the engine's
        :data:`~..engine.sim.SETTLE_RANGE_S` (0 .. 60 s; as in the engine).
    enforce_box : bool
        Refuse endpoints outside the task's box (default).
    on_unreachable : {"raise", "nan"}
        An unreachable throw raises, or is NaN with its reason. A throw whose ball did not
        leave the cup, did not land or was not found by the camera is always NaN with its reason.

    Returns
    -------
    CellBatchResult

    Raises
    ------
    ValidationError
        A malformed argument, named, before any throw: ``on_unreachable`` not "raise" or
        "nan", ``n_jobs`` not a non-zero integer, a negative or non-integer ``seed``,
        ``settle_s`` not a finite number > 0 or outside its plausible range, ``camera`` or ``enforce_box`` not a bool,
        ``params`` not :class:`~.parameters.CellParameters`, ``task`` not a ThrowingTask or
        None, bad meta parameters.
    UnreachableError
        With ``on_unreachable="raise"``: the IK cannot follow a planned motion.
    """
    # the engine's checks of the options the two batches share (one check each, the same words);
    # a negative seed would fail only at the first throw, in NumPy's words
    shared = check_engine_options(on_unreachable=on_unreachable, n_jobs=n_jobs, seed=seed)
    on_unreachable, n_jobs, seed = shared["on_unreachable"], shared["n_jobs"], shared["seed"]
    camera, settle_s = _check_throw_options(params, camera, settle_s)
    enforce_box = bool(check_bool(enforce_box, "enforce_box"))  # it waives the box check: "no" must not
    task = check_task(task)
    R_, b_, h_ = check_meta(R, beta, h, task.config.box if enforce_box else None)
    n = R_.size
    arm = check_arm(arm)
    options = dict(params=_resolved(params, arm), arm=arm, seed=seed, camera=camera, settle_s=settle_s,
                   on_unreachable=on_unreachable)
    index = np.arange(n)
    if n_jobs == 1 or n <= 1:
        flat = _run_chunk(task, R_, b_, h_, index, options)
    else:
        from joblib import Parallel, cpu_count, delayed

        workers = min(n, cpu_count() if n_jobs < 0 else int(n_jobs))
        parts = [p for p in np.array_split(index, workers) if len(p)]
        chunks = Parallel(n_jobs=workers, backend="loky")(delayed(_run_chunk)(task, R_[p], b_[p], h_[p], p, options)
                                                          for p in parts)
        flat = [x for chunk in chunks for x in chunk]
    return _collect(R_, b_, h_, flat)


def _collect(R: np.ndarray, beta: np.ndarray, h: np.ndarray,
             flat: Sequence[CellResult | str | tuple[str, CellResult]]) -> CellBatchResult:
    ok = np.array([isinstance(x, CellResult) for x in flat], dtype=bool)
    return CellBatchResult(R=R, beta=beta, h=h, ok=ok,
                           reason=tuple("ok" if isinstance(x, CellResult) else x[0] if isinstance(x, tuple) else x
                                        for x in flat),
                           results=tuple(x if isinstance(x, CellResult) else None for x in flat),
                           released=tuple(x[1] if isinstance(x, tuple) else None for x in flat))

