"""Engine throws: the planned throw executed by the simulated HP6, the ball flown and landed in MuJoCo.

What one throw does
-------------------
1. **Plan** as everywhere else: ``task.motion(R, beta, h)`` (the TDMP motion of the ball
   centre, 5 s at 1 kHz), joint angles and velocities by the analytic IK
   (:func:`~dmpmanifold.robots.hp6.check_trajectory`, which also reports limits and speeds). A
   motion the IK cannot follow raises :class:`~dmpmanifold.errors.UnreachableError`; one that
   exceeds a speed limit is executed (MuJoCo does not cap joint speeds) and reported.
2. **Servo**: every engine step (1 ms, ``implicitfast``) the position actuators get the planned
   angle and the velocity actuators the planned joint velocity of that instant, held over the
   step (a zero-order hold, as a servo controller does). The arm's lag behind the plan is part
   of the simulated reality and is reported (Cartesian error of the tool, joint errors).
3. **Release** (``release="peak_speed"``, the default, option (a) of the design): at the
   *planned* peak-speed time of :meth:`~dmpmanifold.tasks.throw.throw.ThrowingTask.release` (the step
   is split so the release happens at that instant, not on the 1 ms grid) the ball, carried
   so far by the stiff weld ``hold``, is put exactly at the tool site with the holder's
   *simulated* velocity (``mj_objectVelocity`` of the tool site: linear and angular), and the
   weld is switched off. The cradle never collides with the ball (collision bits), so from
   then on the ball flies under gravity and MuJoCo's ellipsoid drag only, while the arm keeps
   following its plan and then holds its final pose. ``release="engine_peak_speed"`` releases
   at the peak of the *simulated* tool speed instead (found by a first arm-only pass; the
   ball's 0.09 kg hardly changes the arm's motion).

   Why no purely physical release (a ball resting in an open cup, leaving it as the cup
   decelerates): after the peak the planned holder decelerates by at most 0.04-0.5 g along
   its velocity (bench_engine prints it per throw), so a ball merely sitting in a cup would
   ride on with it and never be thrown; low in the swing the cup's opening is even
   horizontal. The paper's release at peak speed therefore has to be *actuated* (a latch or
   gripper opening at that instant), which is what option (a) models.
4. **Landing**: the first contact is where the ball's centre comes down to one radius above the
   floor (the flight step that crosses it is contact-free, so the crossing is found on the
   step's cubic Hermite interpolant: sub-millimetre, same definition as
   :mod:`dmpmanifold.tasks.throw.flight`). The simulation goes on until the ball rests (speed below
   1 mm/s for 20 ms) or ``settle_s`` after landing; the rest point is what a camera sees.
5. Optional **render** of the overhead camera after the ball has settled (BGR image plus the
   exact pinhole model of the camera, :class:`dmpmanifold.tasks.throw.vision.PinholeCamera`).

Differences to the kinematic models (measured in test_engine / bench_engine)
----------------------------------------------------------------------------
Against ``simulate_throws(..., flight="drag")`` the engine differs by (i) the release state:
the servo lags the plan (tool error <= 1 mm over the default throws, release speed a few mm/s
off), (ii) the integrator: MuJoCo's 1 ms semi-implicit Euler flies the ball ``g dt t / 2``
low (~2 mm after 0.45 s), so it lands ~0.6 ms early, ``|v_xy| x 0.6 ms`` short (RK4 in the
drag model is exact), and (iii) drag: the same quadratic law plus MuJoCo's Stokes term
(1.5 % of the drag at 1 m/s) and Magnus lift from the holder's spin (negligible). Over
bench_engine's endpoints the landing radii differ by 0.0-1.9 mm (<= 0.5 %), nearly all from
(i); ballistic vs drag differ by <= 0.6 mm.

As an executor
--------------
This module is the engine; :class:`~dmpmanifold.tasks.throw.executors.MujocoThrowCell` is the
executor that wraps :func:`simulate_engine_throws` for the code that needs throws (data sets,
``simulate_throws(..., flight="mujoco")``, :func:`~dmpmanifold.core.executor.execute_table`).
The engine depends only on the throw's task model and its result record
(:class:`~dmpmanifold.tasks.throw.results.ThrowResult`), never on the code that uses it.

Cost: ~0.09-0.15 s of MuJoCo per throw (5 s of motion + ~0.7 s of flight and settling at
1 ms; ~20 us per step; benchmarks/bench_engine.py: 86 ms in MuJoCo, 100 ms with the planning, 2026-12-25), +0.13 s for an 800 x 600 render (CPU OpenGL).
"""

from __future__ import annotations

import math
import os
import sys
import time
import weakref
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Literal, Sequence

import numpy as np

from ...._interrupt import raise_if_interrupted
from ...._distributed import cluster_threads, task_chunks
from ...._validation import PlausibleRange, as_float_array, check_bool, nonnegative_float, plausible_float, positive_float
from ....data.designs import check_seed
from ....errors import DmpManifoldError, UnreachableError, ValidationError
from ....robots.hp6 import DEFAULT_HP6, HP6, JointTrajectory, check_arm, check_trajectory, forward_kinematics, joint_limit_margin
from ....robots.hp6_mjcf import TIMESTEP_RANGE_S, check_timestep_s
from ..constants import BALL_RADIUS_M
from ..flight import ENGINE_FLIGHT
from ..holder import HOLDER_ORIENTATION
from ..vision.camera import OVERHEAD_SIZE_PX, RenderingUnavailableError, camera_from_mujoco, check_render_size
from ..results import ThrowResult
from ..throw import ThrowingTask, check_meta, check_task, peak_speed_state
from .mjcf import (
    BALL_BODY,
    BALL_CONTACT,
    BALL_GEOM,
    BALL_JOINT,
    CAMERA_NAME,
    HOLD_EQUALITY,
    MJCF_JOINT_NAMES,
    TOOL_SITE,
    BallContact,
    ServoGains,
    check_contact,
    check_gains,
    hp6_mjcf,
)

__all__ = [
    "EngineBatchResult",
    "EngineError",
    "EngineResult",
    "EngineThrow",
    "EngineTrajectory",
    "MAX_FLIGHT_RANGE_S",
    "RELEASE_JITTER_RANGE_S",
    "RELEASE_MODES",
    "SETTLE_RANGE_S",
    "TIMESTEP_RANGE_S",
    "check_max_flight_s",
    "check_release_jitter_s",
    "check_settle_s",
    "check_timestep_s",
    "simulate_engine_throw",
    "simulate_engine_throws",
]

RELEASE_MODES: tuple[str, ...] = ("peak_speed", "engine_peak_speed")
"""``peak_speed``: at the planned peak-speed time (default); ``engine_peak_speed``: at the
peak of the simulated tool speed."""

DEFAULT_TIMESTEP_S: float = 0.001
"""The engine step of :func:`simulate_engine_throw` and :func:`simulate_engine_throws` [s]."""

# The plausible ranges of the throw settings: a value outside is a unit slip (ms typed as s)
# or a mistake. Unchecked, settle_s=1000 or release_jitter_s=5 ran. The step's range is the
# cell's (robots.hp6_mjcf.TIMESTEP_RANGE_S, check_timestep_s), re-exported here.
SETTLE_RANGE_S = PlausibleRange(0.0, 60.0, "s", low_open=True, hint="ms")
"""Longest time after the first contact [s]: the clay ball rests within about a second."""
MAX_FLIGHT_RANGE_S = PlausibleRange(0.0, 60.0, "s", low_open=True, hint="ms")
"""Longest flight [s]: the arm's throws fly about a second (a 60 s flight rises 4.4 km)."""
RELEASE_JITTER_RANGE_S = PlausibleRange(0.0, 0.1, "s", hint="ms")
"""Standard deviation of the release instant's error [s]: a controller's is milliseconds, and
100 ms is a tenth of the whole motion."""


def check_settle_s(settle_s: Any) -> float:
    """``settle_s`` as a float > 0 in :data:`SETTLE_RANGE_S`, or a ValidationError naming it."""
    return plausible_float(positive_float(settle_s, "settle_s"), "settle_s", SETTLE_RANGE_S)


def check_max_flight_s(max_flight_s: Any) -> float:
    """``max_flight_s`` as a float > 0 in :data:`MAX_FLIGHT_RANGE_S`, or a ValidationError naming it."""
    return plausible_float(positive_float(max_flight_s, "max_flight_s"), "max_flight_s", MAX_FLIGHT_RANGE_S)


def check_release_jitter_s(release_jitter_s: Any) -> float:
    """``release_jitter_s`` as a float >= 0 in :data:`RELEASE_JITTER_RANGE_S`, or a ValidationError naming it."""
    return plausible_float(nonnegative_float(release_jitter_s, "release_jitter_s"), "release_jitter_s",
                           RELEASE_JITTER_RANGE_S)

_REST_SPEED_MPS = 1e-3  # "at rest": linear speed and surface speed of the spin below this
_REST_HOLD_S = 0.02  # ... for this long
_ENGINE_PEAK_WINDOW_S = 0.3  # the simulated peak is searched this far either side of the planned one


class EngineError(DmpManifoldError, RuntimeError):
    """The engine simulation failed (diverged, or the ball never landed)."""


def check_image_size(image_size_px: Any) -> tuple[int, int]:
    """``image_size_px`` as (width, height), two integers MuJoCo can render, or a ValidationError naming it.

    ``int()`` took 640.7 as 640 and "640" as 640, and three sizes failed in an unpacking. The
    size must also be one the renderer and the pipeline can use
    (:func:`~dmpmanifold.tasks.throw.vision.camera.check_render_size`): a 20000 x 20 image
    failed only in MuJoCo's renderer, reported as the OpenGL backend's failure.
    """
    if isinstance(image_size_px, (str, bytes)) or not hasattr(image_size_px, "__len__") or len(image_size_px) != 2:
        raise ValidationError(f"image_size_px must be (width, height) in pixels, got {image_size_px!r}")
    return check_render_size(image_size_px[0], image_size_px[1], "image_size_px")


def _import_mujoco() -> Any:
    # MuJoCo fixes its OpenGL backend at first import: choose the head-less EGL unless the
    # user (or another module) chose one already.
    if "mujoco" not in sys.modules:
        os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    return mujoco


@dataclass(frozen=True, eq=False)
class EngineTrajectory:
    """What the simulated arm did over the planned motion (``record=True``).

    Attributes
    ----------
    times : ndarray, shape (n,)
        Engine grid [s] (0 to tau).
    q, qdot : ndarray, shape (n, 6)
        Actual DH joint angles [rad] and velocities [rad/s].
    q_planned : ndarray, shape (n, 6)
        Planned joint angles on the same grid [rad].
    tool_position, tool_planned : ndarray, shape (n, 3)
        Actual and planned ball-centre (tool) positions [m].
    """

    times: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    q_planned: np.ndarray
    tool_position: np.ndarray
    tool_planned: np.ndarray


@dataclass(frozen=True, eq=False)
class EngineResult:
    """One engine throw (SI units, radians; positions in the world frame, floor at z = 0).

    Attributes
    ----------
    R_m, beta_rad, h_m : float
        Meta parameters (endpoint).
    release : str
        Release mode used.
    release_time_s : float
        Release instant from the start of the motion [s].
    release_position_m, release_velocity_mps, release_angular_velocity_radps : ndarray, shape (3,)
        Ball state at release = the simulated holder's tool-site state.
    planned_release_position_m, planned_release_velocity_mps : ndarray, shape (3,)
        The kinematic model's release state (``task.release``), for comparison.
    landing_position_m : ndarray, shape (3,)
        Ball centre at first contact (z = ball radius) [m].
    landing_velocity_mps : ndarray, shape (3,)
        Ball velocity at first contact [m/s].
    landing_time_s, flight_time_s : float
        First contact from the start of the motion, and from the release [s].
    r_m, alpha_rad : float
        Task parameters of the first contact: ``hypot(x, y)``, ``atan2(y, x)``.
    rest_position_m : ndarray, shape (3,)
        Ball centre once at rest (or ``settle_s`` after landing) [m].
    rest_r_m, rest_alpha_rad : float
        Task parameters of the rest point (what the camera measures).
    slide_m : float
        Horizontal distance from first contact to rest [m].
    rebound_m : float
        Highest rise of the ball's centre above the landing height after first contact [m].
    settled : bool
        The ball came to rest within ``settle_s``.
    settle_time_s : float
        Time from first contact to rest (or to the end of the simulation) [s].
    tracking_error_max_m, tracking_error_rms_m, tracking_error_at_release_m : float
        Distance of the simulated tool from the planned one over the motion [m].
    joint_error_max_rad : ndarray, shape (6,)
        Largest ``|q - q_planned|`` per joint over the motion [rad].
    joint_limit_margin_rad : ndarray, shape (6,)
        Smallest distance of the simulated joints to their limits [rad] (<= 0: limit hit).
    joint_limit_hit : bool
        Some joint reached a limit during the simulation.
    speed_ratio : ndarray, shape (6,)
        Largest simulated ``|qdot|`` / speed limit per joint.
    torque_max_nm : ndarray, shape (6,)
        Largest actuator torque per joint [N m] (on top of the ideal gravity compensation).
    weld_offset_m : float
        Ball-to-tool distance just before the release (how tight the weld held the ball) [m].
    planned_ok : bool
        The planned motion passed :func:`~dmpmanifold.robots.hp6.check_trajectory`.
    planned_reason : str
        Its verdict ("ok" or what failed).
    final_configuration : ndarray, shape (6,)
        DH joint angles of the simulated arm at the end of the simulation [rad].
    compute_time_s : float
        Wall time of the engine simulation of this throw (planning excluded, rendering
        included) [s].
    image_bgr : ndarray, shape (H, W, 3), uint8, or None
        Overhead camera image after the ball settled (``render=True``).
    camera : dmpmanifold.tasks.throw.vision.PinholeCamera or None
        Exact pinhole model of that image (intrinsics from ``fovy``, pose of the camera).
    trajectory : EngineTrajectory or None
        Recorded arm motion (``record=True``).
    """

    R_m: float
    beta_rad: float
    h_m: float
    release: str
    release_time_s: float
    release_position_m: np.ndarray
    release_velocity_mps: np.ndarray
    release_angular_velocity_radps: np.ndarray
    planned_release_position_m: np.ndarray
    planned_release_velocity_mps: np.ndarray
    landing_position_m: np.ndarray
    landing_velocity_mps: np.ndarray
    landing_time_s: float
    flight_time_s: float
    r_m: float
    alpha_rad: float
    rest_position_m: np.ndarray
    rest_r_m: float
    rest_alpha_rad: float
    slide_m: float
    rebound_m: float
    settled: bool
    settle_time_s: float
    tracking_error_max_m: float
    tracking_error_rms_m: float
    tracking_error_at_release_m: float
    joint_error_max_rad: np.ndarray
    joint_limit_margin_rad: np.ndarray
    joint_limit_hit: bool
    speed_ratio: np.ndarray
    torque_max_nm: np.ndarray
    weld_offset_m: float
    planned_ok: bool
    planned_reason: str
    final_configuration: np.ndarray
    compute_time_s: float
    image_bgr: np.ndarray | None = None
    camera: Any = None
    trajectory: EngineTrajectory | None = None

    @property
    def camera_matrix(self) -> np.ndarray | None:
        """Intrinsics ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` [px] of :attr:`image_bgr`, or None."""
        return None if self.camera is None else self.camera.camera_matrix


def _hermite(y0: np.ndarray, m0: np.ndarray, y1: np.ndarray, m1: np.ndarray, s: float) -> np.ndarray:
    """Cubic Hermite interpolant on [0, 1]; slopes already multiplied by the interval."""
    s2, s3 = s * s, s * s * s
    return (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * m1


def _crossing(z0: float, m0: float, z1: float, m1: float) -> float:
    """Root in [0, 1] of the Hermite cubic with z0 > 0 >= z1 (bisection-safeguarded Newton)."""
    lo, hi = 0.0, 1.0
    s = z0 / (z0 - z1) if z0 > z1 else 1.0
    for _ in range(30):
        f = float(_hermite(np.array(z0), np.array(m0), np.array(z1), np.array(m1), s))
        if f > 0:
            lo = s
        else:
            hi = s
        s2 = s * s
        df = (6 * s2 - 6 * s) * z0 + (3 * s2 - 4 * s + 1) * m0 + (-6 * s2 + 6 * s) * z1 + (3 * s2 - 2 * s) * m1
        step = s - f / df if df != 0 else 0.5 * (lo + hi)
        s = step if lo < step < hi else 0.5 * (lo + hi)
        if hi - lo < 1e-12:
            break
    return s


class EngineThrow:
    """A compiled throwing cell that executes joint trajectories; build once, run many throws.

    Parameters
    ----------
    arm : HP6, optional
        Robot model (default :data:`~dmpmanifold.robots.hp6.DEFAULT_HP6`).
    gains : ServoGains, optional
        Servo gains (default :data:`~dmpmanifold.tasks.throw.engine.mjcf.DEFAULT_GAINS`).
    timestep_s : float
        Engine step [s], in :data:`TIMESTEP_RANGE_S` (1e-5 .. 0.01 s).
    contact : BallContact
        Ball contact parameters.
    image_size_px : (int, int)
        (width, height) of rendered images.

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
    xml : str
        The MJCF it was compiled from.
    """

    def __init__(
        self,
        arm: HP6 | None = None,
        *,
        gains: ServoGains | None = None,
        timestep_s: float = 0.001,
        contact: BallContact = BALL_CONTACT,
        image_size_px: tuple[int, int] = OVERHEAD_SIZE_PX,
    ) -> None:
        w, h = check_image_size(image_size_px)  # before MuJoCo: a size it cannot render failed in its renderer
        timestep_s = check_timestep_s(timestep_s)
        mujoco = self._mj = _import_mujoco()
        self.arm = arm or DEFAULT_HP6
        self.image_size_px = (w, h)
        self.xml = hp6_mjcf(
            self.arm, gains=gains, timestep_s=timestep_s, contact=contact,
            offscreen_size_px=(max(w, 1280), max(h, 960)),
        )
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        m, obj = self.model, mujoco.mjtObj
        jids = [mujoco.mj_name2id(m, obj.mjOBJ_JOINT, n) for n in MJCF_JOINT_NAMES]
        self._arm_qadr = np.array([m.jnt_qposadr[j] for j in jids])  # (6,)
        self._arm_dadr = np.array([m.jnt_dofadr[j] for j in jids])  # (6,)
        if not (np.array_equal(self._arm_qadr, np.arange(6)) and np.array_equal(self._arm_dadr, np.arange(6))):
            raise EngineError("the arm joints must be the first six qpos/qvel entries of the model")
        bj = mujoco.mj_name2id(m, obj.mjOBJ_JOINT, BALL_JOINT)
        self._bq = int(m.jnt_qposadr[bj])  # ball: pos (3), quat (4)
        self._bd = int(m.jnt_dofadr[bj])  # ball: linear (3, world), angular (3, body frame)
        self._tool = mujoco.mj_name2id(m, obj.mjOBJ_SITE, TOOL_SITE)
        self._ball_geom = mujoco.mj_name2id(m, obj.mjOBJ_GEOM, BALL_GEOM)
        self._ball_body = mujoco.mj_name2id(m, obj.mjOBJ_BODY, BALL_BODY)
        self._hold = mujoco.mj_name2id(m, obj.mjOBJ_EQUALITY, HOLD_EQUALITY)
        self._renderer: Any = None

    # ------------------------------------------------------------------ helpers

    def close(self) -> None:
        """Free the off-screen renderer (if one was made)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> "EngineThrow":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _tool_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Tool-site position (3,), rotation (3, 3), linear and angular velocity (3,) of the current state."""
        mujoco, m, d = self._mj, self.model, self.data
        mujoco.mj_forward(m, d)  # after mj_step the derived quantities lag the state by a step
        v6 = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, self._tool, v6, 0)  # (rot, lin), world axes
        return d.site_xpos[self._tool].copy(), d.site_xmat[self._tool].reshape(3, 3).copy(), v6[3:].copy(), v6[:3].copy()

    def _grid(self, times: np.ndarray, q: np.ndarray, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Planned joint trajectory resampled on the engine's step grid (linear interpolation)."""
        dt = float(self.model.opt.timestep)
        n = int(round((times[-1] - times[0]) / dt))
        grid = times[0] + dt * np.arange(n + 1)  # (n + 1,)
        if grid.shape == times.shape and np.allclose(grid, times, atol=1e-9 * dt):
            return times, q, qdot
        qi = np.stack([np.interp(grid, times, q[:, j]) for j in range(6)], axis=1)
        vi = np.stack([np.interp(grid, times, qdot[:, j]) for j in range(6)], axis=1)
        return grid, qi, vi

    def _reset(self, q_start: np.ndarray, t_start: float = 0.0) -> None:
        mujoco, m, d = self._mj, self.model, self.data
        mujoco.mj_resetData(m, d)
        d.time = t_start  # engine time = plan time
        d.qpos[:6] = q_start
        mujoco.mj_kinematics(m, d)
        # The ball starts in its cup, oriented like the tool: the weld starts satisfied.
        d.qpos[self._bq : self._bq + 3] = d.site_xpos[self._tool]
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, d.site_xmat[self._tool])
        d.qpos[self._bq + 3 : self._bq + 7] = quat
        d.eq_active[self._hold] = 1
        d.ctrl[:6] = q_start
        d.ctrl[6:] = 0.0
        mujoco.mj_forward(m, d)

    def _check_sane(self) -> None:
        d = self.data
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            raise EngineError(f"the simulation diverged at t = {d.time:.4f} s")
        bad = int(self._mj.mjtWarning.mjWARN_BADQACC)
        if d.warning[bad].number > 0:
            # MjWarningStat holds the count and the last DOF (lastinfo), no time: reading a .time
            # raised AttributeError in place of this message; d.time is no help either, MuJoCo's
            # reset set it back to 0
            raise EngineError(f"MuJoCo reported a bad acceleration at DOF {int(d.warning[bad].lastinfo)} and reset "
                              "the simulation: it is unstable (a parameter far from the model's, e.g. a heavy "
                              "ball, large servo noise or stiff servo gains)")

    # ------------------------------------------------------------------ arm-only pass

    def peak_tool_speed_time(self, times: Any, q: Any, qdot: Any, *, after_s: float, window_s: float = _ENGINE_PEAK_WINDOW_S) -> float:
        """Time of the simulated tool's peak speed in ``[after_s - window_s, after_s + window_s]`` [s].

        Runs the arm (ball welded in its cup) through the motion and locates the peak of the
        tool speed from the sampled positions (parabolic refinement, as the kinematic model).
        """
        t, qd, vd = self._grid(*self._check_joint_inputs(times, q, qdot))
        self._reset(qd[0], t[0])
        mujoco, m, d = self._mj, self.model, self.data
        k_end = min(len(t) - 1, int(math.ceil((after_s + window_s - t[0]) / m.opt.timestep)) + 2)
        qs = np.empty((k_end + 1, 6))
        qs[0] = d.qpos[:6]
        ctrl = np.concatenate([qd, vd], axis=1)  # (n, 12)
        for k in range(k_end):
            d.ctrl[:] = ctrl[k]
            mujoco.mj_step(m, d)
            qs[k + 1] = d.qpos[:6]
        self._check_sane()
        p = forward_kinematics(qs, arm=self.arm)[:, :3, 3]  # (k_end + 1, 3)
        tt = t[: k_end + 1]
        v = np.gradient(p, tt, axis=0)
        a = np.gradient(v, tt, axis=0)
        sel = tt >= after_s - window_s
        t_peak, _, _ = peak_speed_state(tt[sel], p[sel], v[sel], a[sel])
        return t_peak

    # ------------------------------------------------------------------ the throw

    @staticmethod
    def _check_joint_inputs(times: Any, q: Any, qdot: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = as_float_array(times, "times", ndim=1, min_len=2)
        if np.any(np.diff(t) <= 0):
            raise ValidationError("times must be strictly increasing")
        qq = as_float_array(q, "q", ndim=2, last_dim=6)
        vv = as_float_array(qdot, "qdot", ndim=2, last_dim=6)
        if qq.shape[0] != t.shape[0] or vv.shape != qq.shape:
            raise ValidationError(f"q and qdot must have shape ({t.shape[0]}, 6), got {qq.shape} and {vv.shape}")
        return t, qq, vv

    def run(
        self,
        times: Any,
        q: Any,
        qdot: Any,
        release_time_s: float,
        *,
        settle_s: float = 1.0,
        max_flight_s: float = 3.0,
        render: bool = False,
        record: bool = False,
    ) -> dict[str, Any]:
        """Execute a joint trajectory, release the ball at ``release_time_s``, land it.

        Parameters
        ----------
        times : array_like, shape (n,)
            Sample times of the plan [s] (the engine grid starts at ``times[0]``).
        q, qdot : array_like, shape (n, 6)
            Planned DH joint angles [rad] and velocities [rad/s] (finite: IK must have succeeded).
        release_time_s : float
            Release instant [s], inside ``[times[0], times[-1]]``.
        settle_s : float
            Longest simulated time after the first contact [s], in :data:`SETTLE_RANGE_S`.
        max_flight_s : float
            Longest flight before :class:`EngineError` [s], in :data:`MAX_FLIGHT_RANGE_S`.
        render, record : bool
            Render the overhead camera after settling; keep the arm's trajectory.

        Returns
        -------
        dict
            The engine part of :class:`EngineResult` (release, landing, rest, tracking, ...),
            including ``final_configuration`` (6,), the arm's DH angles at the end.
        """
        mujoco, m, d = self._mj, self.model, self.data
        wall0 = time.perf_counter()
        t, qd, vd = self._grid(*self._check_joint_inputs(times, q, qdot))
        t_rel = float(release_time_s)
        if not t[0] <= t_rel <= t[-1]:
            raise ValidationError(f"release_time_s = {t_rel} s must lie within the motion [{t[0]}, {t[-1]}] s")
        settle_s = check_settle_s(settle_s)
        max_flight_s = check_max_flight_s(max_flight_s)
        dt = float(m.opt.timestep)
        n = len(t) - 1  # motion steps
        ctrl = np.concatenate([qd, vd], axis=1)  # (n + 1, 12): angle targets, velocity feed-forward
        self._reset(qd[0], t[0])

        q_hist = np.empty((n + 1, 6))
        v_hist = np.empty((n + 1, 6))
        q_hist[0], v_hist[0] = d.qpos[:6], d.qvel[:6]
        torque_max = np.zeros(6)
        k_rel = min(int(math.floor((t_rel - t[0]) / dt)), n)
        frac = (t_rel - t[0]) / dt - k_rel  # where the release falls inside step k_rel, [0, 1)

        def record_step(k: int) -> None:
            q_hist[k], v_hist[k] = d.qpos[:6], d.qvel[:6]
            np.maximum(torque_max, np.abs(d.qfrc_actuator[:6]), out=torque_max)

        # Phase 1: the arm carries the ball up to the release instant.
        for k in range(k_rel):
            d.ctrl[:] = ctrl[k]
            mujoco.mj_step(m, d)
            record_step(k + 1)
        d.ctrl[:] = ctrl[k_rel]
        if frac > 1e-9:
            # split step k_rel so that the ball leaves at the release instant itself
            m.opt.timestep = frac * dt
            mujoco.mj_step(m, d)
            m.opt.timestep = dt
        rel = self._release_ball()

        # Phase 2: the ball flies and lands while the arm finishes its motion and holds.
        ctrl_hold = np.concatenate([qd[-1], np.zeros(6)])  # after the motion: hold the final pose

        def ctrl_at(k: int) -> np.ndarray:
            return ctrl[k] if k <= n else ctrl_hold

        first_dt = (1.0 - frac) * dt if frac > 1e-9 else dt
        fl = self._fly(k_rel, ctrl_at, first_dt, n, record_step, settle_s=settle_s, max_flight_s=max_flight_s,
                       t_release=rel["time"])
        self._check_sane()
        image = camera = None
        if render:
            image, camera = self.render()

        # Tracking over the planned motion, on the engine grid.
        arm = self.arm
        tool_actual = forward_kinematics(q_hist, arm=arm)[:, :3, 3]  # (n + 1, 3)
        tool_plan = forward_kinematics(qd, arm=arm)[:, :3, 3]
        err = np.linalg.norm(tool_actual - tool_plan, axis=1)  # (n + 1,)
        margin = np.nanmin(joint_limit_margin(np.vstack([q_hist, d.qpos[None, :6]]), arm=arm), axis=0)
        return dict(
            release_time_s=rel["time"],
            release_position_m=rel["position"],
            release_velocity_mps=rel["velocity"],
            release_angular_velocity_radps=rel["angular"],
            weld_offset_m=rel["weld"],
            **fl,
            tracking_error_max_m=float(err.max()),
            tracking_error_rms_m=float(np.sqrt(np.mean(err**2))),
            tracking_error_at_release_m=float(np.interp(t_rel, t, err)),
            joint_error_max_rad=np.abs(q_hist - qd).max(axis=0),
            joint_limit_margin_rad=margin,
            joint_limit_hit=bool(np.any(margin <= 1e-9)),
            speed_ratio=np.abs(v_hist).max(axis=0) / arm.speed_limits,
            torque_max_nm=torque_max.copy(),
            image_bgr=image,
            camera=camera,
            trajectory=EngineTrajectory(t, q_hist, v_hist, qd, tool_actual, tool_plan) if record else None,
            final_configuration=d.qpos[:6].copy(),
            compute_time_s=time.perf_counter() - wall0,
        )

    def _release_ball(self) -> dict[str, Any]:
        """Free the ball with the holder's simulated state (position, velocity, spin); weld off."""
        mujoco, d, bq, bd = self._mj, self.data, self._bq, self._bd
        p, r, v, w = self._tool_state()
        weld = float(np.linalg.norm(d.qpos[bq : bq + 3] - p))
        d.qpos[bq : bq + 3] = p
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, r.ravel())
        d.qpos[bq + 3 : bq + 7] = quat
        d.qvel[bd : bd + 3] = v
        d.qvel[bd + 3 : bd + 6] = r.T @ w  # free-joint angular velocity is in the body frame
        d.eq_active[self._hold] = 0
        return dict(time=float(d.time), position=p, velocity=v, angular=w, weld=weld)

    def _fly(
        self,
        k: int,
        ctrl_at: Any,
        first_dt: float,
        n: int,
        record_step: Any,
        *,
        settle_s: float,
        max_flight_s: float,
        t_release: float,
        ball_radius_m: float = BALL_RADIUS_M,
    ) -> dict[str, Any]:
        """Step from grid index ``k`` (first step ``first_dt`` long) until the ball lands and rests.

        ``ctrl_at(k)`` gives the actuator controls of step k; ``record_step(k)`` is called for
        grid points ``k <= n`` (the planned motion). ``ball_radius_m`` is the nominal radius the
        landing height is taken at (the robot cell's ball may differ from the engine's).
        Returns the landing and rest quantities.
        """
        mujoco, m, d = self._mj, self.model, self.data
        bq, bd, rb = self._bq, self._bd, float(ball_radius_m)
        dt = float(m.opt.timestep)
        t_land = math.nan
        land_p = land_v = None
        rest_since = math.nan
        rebound = 0.0
        settled = False
        max_steps = k + n + int(math.ceil((max_flight_s + settle_s) / dt)) + 2
        step_dt = first_dt
        while k < max_steps:
            d.ctrl[:] = ctrl_at(k)
            p0, v0, t0 = d.qpos[bq : bq + 3].copy(), d.qvel[bd : bd + 3].copy(), d.time
            if step_dt != dt:
                m.opt.timestep = step_dt
                mujoco.mj_step(m, d)
                m.opt.timestep = dt
                step_dt = dt
            else:
                mujoco.mj_step(m, d)
            k += 1
            if k <= n:
                record_step(k)
            z = d.qpos[bq + 2]
            if land_p is None:
                if z <= rb:
                    # the crossing step started without contact, so it is free flight: the
                    # first contact is the root of the step's Hermite interpolant
                    h = d.time - t0
                    p1, v1 = d.qpos[bq : bq + 3].copy(), d.qvel[bd : bd + 3].copy()
                    s = _crossing(p0[2] - rb, v0[2] * h, p1[2] - rb, v1[2] * h)
                    land_p = _hermite(p0, v0 * h, p1, v1 * h, s)
                    land_p[2] = rb
                    land_v = v0 + s * (v1 - v0)
                    t_land = t0 + s * h
                elif d.time - t_release > max_flight_s:
                    raise EngineError(f"the ball did not land within max_flight_s = {max_flight_s} s of the release")
                continue
            rebound = max(rebound, z - rb)
            vel = d.qvel[bd : bd + 6]
            speed = math.sqrt(float(vel[0] ** 2 + vel[1] ** 2 + vel[2] ** 2))
            spin = rb * math.sqrt(float(vel[3] ** 2 + vel[4] ** 2 + vel[5] ** 2))
            if speed < _REST_SPEED_MPS and spin < _REST_SPEED_MPS:
                if math.isnan(rest_since):
                    rest_since = d.time
                if d.time - rest_since >= _REST_HOLD_S and k >= n:
                    settled = True
                    break
            else:
                rest_since = math.nan
            if d.time - t_land >= settle_s and k >= n:
                break
        if land_p is None:
            raise EngineError("the simulation ended before the ball landed")
        rest = d.qpos[bq : bq + 3].copy()
        return dict(
            landing_position_m=land_p,
            landing_velocity_mps=land_v,
            landing_time_s=float(t_land),
            flight_time_s=float(t_land - t_release),
            rest_position_m=rest,
            slide_m=float(np.hypot(*(rest[:2] - land_p[:2]))),
            rebound_m=float(rebound),
            settled=settled,
            settle_time_s=float((rest_since if settled else d.time) - t_land),
        )

    def fly(
        self,
        position_m: Any,
        velocity_mps: Any,
        angular_velocity_radps: Any = (0.0, 0.0, 0.0),
        *,
        q_arm: Any = None,
        settle_s: float = 1.0,
        max_flight_s: float = 3.0,
    ) -> dict[str, Any]:
        """Fly a free ball from a given state to rest, the arm parked (flight and contact only).

        Parameters
        ----------
        position_m, velocity_mps, angular_velocity_radps : array_like, shape (3,)
            Initial ball centre [m], velocity [m/s] and spin (world axes) [rad/s].
        q_arm : array_like, shape (6,), optional
            Where the arm is parked (default: the mastering pose; the arm never touches the ball).
        settle_s, max_flight_s : float
            As in :meth:`run`.

        Returns
        -------
        dict
            Landing and rest quantities (``landing_position_m``, ``flight_time_s``,
            ``rest_position_m``, ``slide_m``, ``rebound_m``, ``settled``, ...).
        """
        mujoco, m, d = self._mj, self.model, self.data
        p = as_float_array(position_m, "position_m", ndim=1, last_dim=3)
        v = as_float_array(velocity_mps, "velocity_mps", ndim=1, last_dim=3)
        w = as_float_array(angular_velocity_radps, "angular_velocity_radps", ndim=1, last_dim=3)
        if p[2] <= BALL_RADIUS_M:
            raise ValidationError(f"position_m must be above the landing height {BALL_RADIUS_M} m, got z = {p[2]}")
        qa = self.arm.q0 if q_arm is None else as_float_array(q_arm, "q_arm", ndim=1, last_dim=6)
        self._reset(qa)
        d.eq_active[self._hold] = 0
        d.qpos[self._bq : self._bq + 7] = np.concatenate([p, [1.0, 0.0, 0.0, 0.0]])
        d.qvel[self._bd : self._bd + 6] = np.concatenate([v, w])  # identity orientation: body = world axes
        mujoco.mj_forward(m, d)
        hold = np.concatenate([qa, np.zeros(6)])
        out = self._fly(0, lambda k: hold, float(m.opt.timestep), 0, lambda k: None,
                        settle_s=check_settle_s(settle_s), max_flight_s=check_max_flight_s(max_flight_s),
                        t_release=0.0)
        self._check_sane()
        return out

    def render(self) -> tuple[np.ndarray, Any]:
        """Overhead camera image of the current state (BGR uint8, (H, W, 3)) and its pinhole model.

        Raises
        ------
        dmpmanifold.tasks.throw.vision.RenderingUnavailableError
            No off-screen OpenGL context (set ``MUJOCO_GL=egl`` or ``osmesa`` before MuJoCo
            is first imported).
        """
        mujoco, m, d = self._mj, self.model, self.data
        w, h = self.image_size_px
        if self._renderer is None:
            try:
                self._renderer = mujoco.Renderer(m, height=h, width=w)
            except Exception as exc:  # EGL/OSMesa missing, or a non-head-less backend
                raise RenderingUnavailableError(
                    f"MuJoCo off-screen rendering failed with MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}: "
                    f"{type(exc).__name__}: {exc}"
                ) from exc
            # freed with this engine, or at exit while the GL library is still there: an engine a
            # command never closed left it to Renderer.__del__ at interpreter shutdown, which in
            # MuJoCo 3.2.3-3.3.0 printed "Exception ignored ... eglGetCurrentContext" tracebacks
            weakref.finalize(self, self._renderer.close)
        mujoco.mj_forward(m, d)
        self._renderer.update_scene(d, camera=CAMERA_NAME)
        rgb = self._renderer.render()
        camera = camera_from_mujoco(m, d, CAMERA_NAME, w, h)
        return np.ascontiguousarray(rgb[..., ::-1]), camera


# ----------------------------------------------------------------------------- planning


@dataclass(frozen=True)
class _Plan:
    """The planned throw: joint trajectory, release, and the arm check."""

    R: float
    beta: float
    h: float
    times: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    release_time: float
    release_position: np.ndarray
    release_velocity: np.ndarray
    ok: bool
    ik_ok: bool
    reason: str


def _plan(task: ThrowingTask, R: np.ndarray, beta: np.ndarray, h: np.ndarray, arm: HP6) -> list[_Plan]:
    """Plan a batch (1-D arrays of meta parameters, already checked)."""
    roll = task.motion(R, beta, h, enforce_box=False)
    rep = check_trajectory(roll.t, roll.position, HOLDER_ORIENTATION, arm=arm)
    rel = task.release(R, beta, h, enforce_box=False)
    traj: JointTrajectory = rep.trajectory
    return [
        _Plan(
            float(R[i]), float(beta[i]), float(h[i]), roll.t, traj.q[i], traj.qdot[i],
            float(rel.time_s[i]), rel.position_m[i], rel.velocity_mps[i],
            bool(rep.ok[i]), bool(rep.ik_ok[i]), str(rep.reason[i]),
        )
        for i in range(len(R))
    ]


@lru_cache(maxsize=4)
def _engine(arm: HP6, gains: ServoGains | None, timestep_s: float, contact: BallContact, image_size_px: tuple[int, int]) -> EngineThrow:
    # One compiled model per process and configuration: joblib workers build it once each.
    return EngineThrow(arm, gains=gains, timestep_s=timestep_s, contact=contact, image_size_px=image_size_px)


def _execute(plan: _Plan, engine: EngineThrow, *, release: str, release_jitter_s: float, rng: np.random.Generator,
             settle_s: float, render: bool, record: bool) -> EngineResult:
    if not plan.ik_ok:
        raise UnreachableError(
            f"the arm cannot follow the throw to R = {plan.R:.3f} m, beta = {math.degrees(plan.beta):.2f} deg, "
            f"h = {plan.h:.3f} m: {plan.reason}",
            target={"R_m": plan.R, "beta_deg": math.degrees(plan.beta), "h_m": plan.h},
            reason=plan.reason,
        )
    t_rel = plan.release_time
    if release == "engine_peak_speed":
        t_rel = engine.peak_tool_speed_time(plan.times, plan.q, plan.qdot, after_s=plan.release_time)
    if release_jitter_s > 0:
        t_rel += float(rng.normal(0.0, release_jitter_s))
    t_rel = float(np.clip(t_rel, plan.times[0], plan.times[-1]))
    raw = engine.run(plan.times, plan.q, plan.qdot, t_rel, settle_s=settle_s, render=render, record=record)
    land, rest = raw["landing_position_m"], raw["rest_position_m"]
    return EngineResult(
        R_m=plan.R, beta_rad=plan.beta, h_m=plan.h, release=release,
        planned_release_position_m=plan.release_position, planned_release_velocity_mps=plan.release_velocity,
        r_m=float(np.hypot(land[0], land[1])), alpha_rad=float(np.arctan2(land[1], land[0])),
        rest_r_m=float(np.hypot(rest[0], rest[1])), rest_alpha_rad=float(np.arctan2(rest[1], rest[0])),
        planned_ok=plan.ok, planned_reason=plan.reason, **raw,
    )


def _check_release(release: Any) -> str:
    if release not in RELEASE_MODES:
        raise ValidationError(f"release must be one of {', '.join(RELEASE_MODES)}; got {release!r}")
    return release


ON_UNREACHABLE: tuple[str, ...] = ("raise", "nan")
"""What a batch does with a throw the IK cannot follow: raise, or return it as NaN."""


def check_on_unreachable(on_unreachable: Any) -> str:
    """``on_unreachable`` as given (``"raise"`` or ``"nan"``), or a ValidationError naming it.

    The one check of the option for the engine's and the cell's batches and their executors
    (four copies of it before).
    """
    if on_unreachable not in ON_UNREACHABLE:
        raise ValidationError(f"on_unreachable must be 'raise' or 'nan', got {on_unreachable!r}")
    return on_unreachable


def check_n_jobs(n_jobs: Any) -> int:
    """``n_jobs`` as an int, non-zero (< 0: one worker per CPU), or a ValidationError naming it.

    The one check of the option for the engine's and the cell's batches and their executors.
    Its type test is :func:`~dmpmanifold._validation.positive_int`'s, the engine's integer
    check: a bool (True would run as 1 worker), a float (1.5, even 2.0) or a string is no
    worker count. ``n_jobs`` is only ever compared and used as ``int(n_jobs)``, so an integer
    gives the same throws as before.
    """
    if isinstance(n_jobs, (bool, np.bool_)) or not isinstance(n_jobs, (int, np.integer)) or n_jobs == 0:
        raise ValidationError(f"n_jobs must be a non-zero integer, got {n_jobs!r}")
    return int(n_jobs)


def simulate_engine_throw(
    R: float,
    beta: float,
    h: float,
    task: ThrowingTask | None = None,
    *,
    release: Literal["peak_speed", "engine_peak_speed"] = "peak_speed",
    arm: HP6 | None = None,
    gains: ServoGains | None = None,
    timestep_s: float = DEFAULT_TIMESTEP_S,
    contact: BallContact = BALL_CONTACT,
    settle_s: float = 1.0,
    render: bool = False,
    image_size_px: tuple[int, int] = OVERHEAD_SIZE_PX,
    record: bool = False,
    release_jitter_s: float = 0.0,
    seed: int | None = 0,
    enforce_box: bool = True,
) -> EngineResult:
    """Execute one throw in the engine: plan, servo the arm, release, fly, land, settle.

    Parameters
    ----------
    R, beta, h : float
        Endpoint radius [m], azimuth [rad] and height [m] (the meta parameters).
    task : ThrowingTask, optional
        The task (typical throw, TDMP); default :func:`~dmpmanifold.tasks.throw.throw.default_task`.
    release : {"peak_speed", "engine_peak_speed"}
        Release instant: the planned peak-speed time (default) or the simulated one.
    arm : HP6, optional
        Robot model for the IK and the MJCF (default :data:`~dmpmanifold.robots.hp6.DEFAULT_HP6`).
    gains : ServoGains, optional
        Servo gains (default: 12 Hz critically damped, see :mod:`.mjcf`).
    timestep_s : float
        Engine step [s], in :data:`TIMESTEP_RANGE_S` (1e-5 .. 0.01 s).
    contact : BallContact
        Ball contact parameters.
    settle_s : float
        Longest simulated time after the first contact [s], in :data:`SETTLE_RANGE_S` (0 .. 60 s).
    render : bool
        Render the overhead camera after the ball settled (needs an off-screen GL context).
    image_size_px : (int, int)
        (width, height) of the rendered image.
    record : bool
        Keep the arm's simulated trajectory in the result.
    release_jitter_s : float
        Standard deviation of a random error of the release instant [s] (0: none), in
        :data:`RELEASE_JITTER_RANGE_S` (0 .. 0.1 s).
    seed : int, optional
        Seed of that random error, a non-negative integer (None: 0).
    enforce_box : bool
        Refuse meta parameters outside the task's box.

    Returns
    -------
    EngineResult

    Raises
    ------
    ValidationError
        A malformed argument, named, before the engine is built: ``timestep_s`` or
        ``settle_s`` not a finite number > 0, ``release_jitter_s`` not one >= 0, one of
        them outside its plausible range (:data:`TIMESTEP_RANGE_S`, :data:`SETTLE_RANGE_S`,
        :data:`RELEASE_JITTER_RANGE_S`; a value in ms is named as such),
        ``image_size_px`` not two integers >= 1, a negative or non-integer ``seed``,
        ``render``, ``record`` or ``enforce_box`` not a bool, ``release`` not a release mode,
        ``gains`` not a ServoGains or None, ``contact`` not a BallContact or its ``solref``
        time constant below two steps, ``task`` not a ThrowingTask or None, bad meta parameters.
    UnreachableError
        The IK cannot follow the planned motion.
    EngineError
        The simulation diverged or the ball did not land.
    """
    opts = check_engine_options(release=release, timestep_s=timestep_s, settle_s=settle_s, image_size_px=image_size_px,
                                release_jitter_s=release_jitter_s, seed=0 if seed is None else seed, render=render,
                                gains=gains, contact=contact)
    record = bool(check_bool(record, "record"))
    enforce_box = bool(check_bool(enforce_box, "enforce_box"))
    task = check_task(task)
    R_, b_, h_ = check_meta(R, beta, h, task.config.box if enforce_box else None)
    if R_.size != 1:
        raise ValidationError("simulate_engine_throw takes one throw; use simulate_engine_throws for a batch")
    engine = _engine(check_arm(arm), opts["gains"], opts["timestep_s"], opts["contact"], opts["image_size_px"])
    plan = _plan(task, R_, b_, h_, engine.arm)[0]
    return _execute(plan, engine, release=opts["release"], release_jitter_s=opts["release_jitter_s"],
                    rng=np.random.default_rng([opts["seed"], 0]), settle_s=opts["settle_s"], render=opts["render"],
                    record=record)


_OPTION_CHECKS: dict[str, Any] = {
    "n_jobs": check_n_jobs,
    "release": _check_release,
    "on_unreachable": check_on_unreachable,
    "timestep_s": check_timestep_s,
    "settle_s": check_settle_s,
    "image_size_px": check_image_size,
    "release_jitter_s": check_release_jitter_s,
    "seed": check_seed,
    "render": lambda v: bool(check_bool(v, "render")),
    "gains": check_gains,
    "contact": check_contact,  # its time constant against timestep_s: check_engine_options
}


def check_engine_options(**options: Any) -> dict[str, Any]:
    """The engine options given, each checked by name, in the order given; the checked values.

    The options: ``n_jobs``, ``release``, ``on_unreachable``, ``timestep_s``, ``settle_s``,
    ``image_size_px``, ``release_jitter_s``, ``seed``, ``render``, ``gains``, ``contact``. This
    is the one check of each of them for the engine's batch and single throw, the cell's batch
    (``n_jobs``, ``on_unreachable``, ``seed``) and the executors of both
    (:class:`~..executors.MujocoThrowCell`, :class:`~..executors.RobotCellExecutor`).

    Unchecked, they were cast (``int(seed)`` took 1.5 and True as stream 1, ``float()`` took
    "0.001" and True as steps) or failed only once workers, engine and plan were up (a
    negative seed in NumPy's words, "expected non-negative integer"; ``gains`` and ``contact``
    when the engine model was built). Only the options given are checked, so an executor that
    leaves some to the engine's defaults checks the rest with these words when it is made.

    Parameters
    ----------
    **options
        The options to check, by name. With ``contact`` or ``timestep_s``, the contact's
        ``solref`` time constant is also checked against the step (the engine's defaults,
        :data:`~.mjcf.BALL_CONTACT` and :data:`DEFAULT_TIMESTEP_S`, for the one not given).

    Returns
    -------
    dict
        The checked values under the names given (``n_jobs`` as an int, ``seed`` as an int,
        ``timestep_s`` as a float, ...).

    Raises
    ------
    ValidationError
        A malformed option, named.
    TypeError
        An option this function does not know (a caller's slip).
    """
    unknown = sorted(set(options) - set(_OPTION_CHECKS))
    if unknown:  # a caller's slip, not a user's: the user-facing functions name their keywords
        raise TypeError(f"check_engine_options got unknown option(s) {unknown}")
    checked = {name: _OPTION_CHECKS[name](value) for name, value in options.items()}
    if "contact" in checked or "timestep_s" in checked:
        # the one pair that depends on each other (MuJoCo clamps a time constant below 2 steps);
        # the one not given is the engine's default, as it will be when the engine is built
        check_contact(checked.get("contact", BALL_CONTACT), checked.get("timestep_s", DEFAULT_TIMESTEP_S))
    return checked


# ----------------------------------------------------------------------------- batches


@dataclass(frozen=True, eq=False)
class EngineBatchResult:
    """Engine throws of a batch (``n`` throws; failed ones hold NaN and ``ok = False``).

    Attributes
    ----------
    R, beta, h : ndarray, shape (n,)
        Meta parameters [m, rad, m].
    ok : ndarray of bool, shape (n,)
        The throw was simulated (False: unreachable, with ``on_unreachable="nan"``).
    reason : tuple of str
        "ok", or why the throw was not simulated / what the arm check found.
    r, alpha : ndarray, shape (n,)
        Task parameters of the first contact [m, rad].
    rest_r, rest_alpha : ndarray, shape (n,)
        Task parameters of the rest point [m, rad].
    release_time : ndarray, shape (n,)
    release_position, release_velocity : ndarray, shape (n, 3)
    landing_position, rest_position : ndarray, shape (n, 3)
    flight_time : ndarray, shape (n,)
    tracking_error_max : ndarray, shape (n,)
        Largest Cartesian tool tracking error [m].
    joint_limit_hit : ndarray of bool, shape (n,)
    results : tuple of (EngineResult or None)
        The full per-throw results.
    """

    R: np.ndarray
    beta: np.ndarray
    h: np.ndarray
    ok: np.ndarray
    reason: tuple[str, ...]
    r: np.ndarray
    alpha: np.ndarray
    rest_r: np.ndarray
    rest_alpha: np.ndarray
    release_time: np.ndarray
    release_position: np.ndarray
    release_velocity: np.ndarray
    landing_position: np.ndarray
    rest_position: np.ndarray
    flight_time: np.ndarray
    tracking_error_max: np.ndarray
    joint_limit_hit: np.ndarray
    results: tuple[EngineResult | None, ...]

    def __len__(self) -> int:
        return int(self.R.shape[0])

    def to_throw_result(self) -> ThrowResult:
        """The batch as a :class:`~dmpmanifold.tasks.throw.results.ThrowResult` with ``flight="mujoco"``.

        Landing = first contact (the same definition as the kinematic flight models); a throw
        that was not simulated (``ok = False``) is NaN there too.
        """
        return ThrowResult(
            R=self.R, beta=self.beta, h=self.h, r=self.r, alpha=self.alpha,
            release_time=self.release_time, release_position=self.release_position,
            release_velocity=self.release_velocity, landing_position=self.landing_position,
            flight_time=self.flight_time, flight=ENGINE_FLIGHT,
        )


ENGINE_TASK_THROWS: int = 32
"""Most throws in one cluster task: ~3 s of MuJoCo at ~0.10 s a throw (seconds, not milliseconds)."""


def _run_chunk(
    task: ThrowingTask, R: np.ndarray, beta: np.ndarray, h: np.ndarray, index: np.ndarray, options: dict[str, Any]
) -> list[EngineResult | str]:
    """Worker: plan and execute a chunk of throws with one engine (built once per process).

    BLAS runs on one thread here: its rounding depends on its thread count (the plans differ in
    the last bits between 1 and 2 threads), and worker processes (loky, Dask) run on one, so a
    throw gives the same bytes in this process, in a local worker and on a cluster.
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return _run_chunk_1thread(task, R, beta, h, index, options)


def _run_chunk_1thread(
    task: ThrowingTask, R: np.ndarray, beta: np.ndarray, h: np.ndarray, index: np.ndarray, options: dict[str, Any]
) -> list[EngineResult | str]:
    engine = _engine(options["arm"], options["gains"], options["timestep_s"], options["contact"], options["image_size_px"])
    out: list[EngineResult | str] = []
    # one throw planned at a time: a plan of a batch differs from the plans of its throws in the last
    # bits (1e-13 rad), so planning throw by throw keeps every result independent of the chunking
    # (local jobs, cluster tasks); it is also faster (11-17 ms a throw against 29-36 ms in batches of 25)
    for lo in range(0, len(R), options["plan_chunk"]):
        sl = slice(lo, lo + options["plan_chunk"])
        for i, plan in zip(index[sl], _plan(task, R[sl], beta[sl], h[sl], engine.arm)):
            rng = np.random.default_rng([options["seed"], int(i)])  # independent of the chunking
            try:
                out.append(
                    _execute(plan, engine, release=options["release"], release_jitter_s=options["release_jitter_s"],
                             rng=rng, settle_s=options["settle_s"], render=options["render"], record=False)
                )
            except UnreachableError as exc:
                if options["on_unreachable"] == "raise":
                    raise
                out.append(str(exc))
            raise_if_interrupted()  # a Ctrl-C swallowed in a MuJoCo or torch __del__ stops here
    return out


def simulate_engine_throws(
    R: Any,
    beta: Any,
    h: Any,
    task: ThrowingTask | None = None,
    *,
    n_jobs: int = 1,
    release: Literal["peak_speed", "engine_peak_speed"] = "peak_speed",
    arm: HP6 | None = None,
    gains: ServoGains | None = None,
    timestep_s: float = DEFAULT_TIMESTEP_S,
    contact: BallContact = BALL_CONTACT,
    settle_s: float = 1.0,
    render: bool = False,
    image_size_px: tuple[int, int] = OVERHEAD_SIZE_PX,
    release_jitter_s: float = 0.0,
    seed: int = 0,
    enforce_box: bool = True,
    on_unreachable: Literal["raise", "nan"] = "raise",
) -> EngineBatchResult:
    """Engine throws for a batch of meta parameters, optionally in parallel (joblib).

    Parameters
    ----------
    R, beta, h : array_like, shape (n,)
        Endpoint radius [m], azimuth [rad] and height [m].
    task : ThrowingTask, optional
        The task; default :func:`~dmpmanifold.tasks.throw.throw.default_task`.
    n_jobs : int
        Worker processes (joblib ``loky``); each builds the MuJoCo model once and runs a
        contiguous share of the throws. 1 runs in this process. Inside
        :func:`dmpmanifold._distributed.use_scheduler` (``--scheduler``) the throws go to the
        Dask cluster instead, in tasks of at most :data:`ENGINE_TASK_THROWS`, and ``n_jobs``
        is not used; the results are the same bytes either way.
    release, arm, gains, timestep_s, contact, settle_s, render, image_size_px, release_jitter_s, enforce_box
        As in :func:`simulate_engine_throw` (the random release error of throw ``i`` is drawn
        from ``default_rng([seed, i])``, so results do not depend on ``n_jobs``).
    seed : int
        Seed of the release-time errors, a non-negative integer.
    on_unreachable : {"raise", "nan"}
        An unreachable throw raises :class:`~dmpmanifold.errors.UnreachableError`, or is
        returned as NaN with ``ok = False`` and the reason.

    Returns
    -------
    EngineBatchResult

    Raises
    ------
    ValidationError
        A malformed argument, named, before any throw: as in :func:`simulate_engine_throw`
        (``timestep_s``, ``settle_s``, ``release_jitter_s``, ``image_size_px``, ``seed``,
        ``render``, ``enforce_box``, ``release``, ``gains``, ``contact``, ``task``),
        ``n_jobs``, ``on_unreachable``.
    """
    # once, before any throw (as simulate_cell_throws): each throw's engine.run checks settle_s
    # only once workers, engine and plan are up, and the engine build gains and contact
    options = check_engine_options(release=release, on_unreachable=on_unreachable, n_jobs=n_jobs,
                                   timestep_s=timestep_s, settle_s=settle_s, image_size_px=image_size_px,
                                   release_jitter_s=release_jitter_s, seed=seed, render=render,
                                   gains=gains, contact=contact)
    n_jobs = options.pop("n_jobs")  # the workers' options are the throws' only
    enforce_box = bool(check_bool(enforce_box, "enforce_box"))  # False waives the box check: no 0 or "" may
    task = check_task(task)
    R_, b_, h_ = check_meta(R, beta, h, task.config.box if enforce_box else None)
    n = R_.size
    options.update(arm=check_arm(arm), plan_chunk=1)
    index = np.arange(n)
    cluster = cluster_threads()  # inside use_scheduler(): the Dask cluster's worker threads
    if cluster and n > 1:
        from joblib import Parallel, delayed

        # joblib's active backend is Dask: tasks of <= ENGINE_TASK_THROWS throws (seconds each,
        # not milliseconds), ``task`` scattered to the workers once by joblib's Dask backend
        parts = [np.asarray(c) for c in task_chunks(n, cluster, ENGINE_TASK_THROWS)]
        chunks = Parallel(n_jobs=-1)(delayed(_run_chunk)(task, R_[p], b_[p], h_[p], p, options) for p in parts)
        flat = [x for chunk in chunks for x in chunk]
    elif n_jobs == 1 or n <= 1:
        flat = _run_chunk(task, R_, b_, h_, index, options)
    else:
        from joblib import Parallel, cpu_count, delayed

        workers = min(n, cpu_count() if n_jobs < 0 else int(n_jobs))
        parts = np.array_split(index, workers)
        chunks = Parallel(n_jobs=workers, backend="loky")(
            delayed(_run_chunk)(task, R_[p], b_[p], h_[p], p, options) for p in parts if len(p)
        )
        flat = [x for chunk in chunks for x in chunk]
    return _collect(R_, b_, h_, flat)


def _collect(R: np.ndarray, beta: np.ndarray, h: np.ndarray, flat: Sequence[EngineResult | str]) -> EngineBatchResult:
    n = len(flat)
    nan3 = np.full(3, np.nan)
    ok = np.array([isinstance(x, EngineResult) for x in flat], dtype=bool)

    def col(attr: str, default: Any = np.nan) -> np.ndarray:
        return np.array([getattr(x, attr) if isinstance(x, EngineResult) else default for x in flat])

    return EngineBatchResult(
        R=R, beta=beta, h=h, ok=ok,
        reason=tuple(x.planned_reason if isinstance(x, EngineResult) else x for x in flat),
        r=col("r_m"), alpha=col("alpha_rad"), rest_r=col("rest_r_m"), rest_alpha=col("rest_alpha_rad"),
        release_time=col("release_time_s"),
        release_position=col("release_position_m", nan3).reshape(n, 3),
        release_velocity=col("release_velocity_mps", nan3).reshape(n, 3),
        landing_position=col("landing_position_m", nan3).reshape(n, 3),
        rest_position=col("rest_position_m", nan3).reshape(n, 3),
        flight_time=col("flight_time_s"),
        tracking_error_max=col("tracking_error_max_m"),
        joint_limit_hit=col("joint_limit_hit", False).astype(bool),
        results=tuple(x if isinstance(x, EngineResult) else None for x in flat),
    )
