"""The throwing motion: our typical throw, the TDMP motion to an endpoint, the release.

The typical throw (paper Section 4.1: "a typical trajectory suitable for throwing",
programmed by hand there and never given; designed here) is a swing in the vertical plane
through the base axis, from a start low and close to the base (0.457 m out, 0.18 m up) to the
typical endpoint at the centre of the meta-parameter box (R 0.6 m, beta 0, h 0.9 m):

- path: a cubic Bezier curve ``start -> c1 -> c2 -> goal`` that swings far out and up first
  (the ball leaves the holder there, moving outward at 52 deg elevation, 0.84 m from the base
  axis) and then brings the holder back in and up to the endpoint;
- timing: the path parameter follows the normalised integral of ``u^a (1 - u)^b``
  (``u = t / tau``, ``a = 17.77``, ``b = 10.47``): the arm creeps, swings, and slows down to
  the endpoint; the speed peaks at 2.76 s (0.96 m/s; a second, lower hump at 3.1 s is the
  follow-through back to the endpoint). The profile is at rest (zero velocity
  and acceleration) at both ends, as a DMP needs, and smooth enough for 30 basis functions
  (the DMP reproduces it to 0.3 um).

Why this shape: it came from a search (differential evolution then Nelder-Mead over the start,
the control points and the profile; ``tools/design/search_typical_throw.py``) for a wide
landing spread that the arm can follow over the whole box; under that script's objective it
is not the optimum (the README says by how much). Every throw is the typical one under a similarity transform, so speeds
scale with ``|goal - start|``, by up to ~6x between the nearest and the farthest endpoint; the
farthest (R 0.7 m, beta 45 deg, h 1.4 m) must stay inside the HP6's joint-speed limits (U is
the binding joint, at 91 %), and the path must stay >= ~0.45 m from the base axis while low.
Over the box the ball lands 0.62-1.60 m from the base and always beyond the endpoint, at
alpha within +-26 deg: the minimal rotation of the transform keeps the outward swing pointing
ahead whatever the azimuth. The paper's physical mat covered 0.8-1.6 m and +-27 deg.

For an endpoint ``(R, beta, h)`` the TDMP transforms the typical throw by the similarity
transform about the start (rotation taking the typical start->goal vector onto the new one,
scaled by the ratio of lengths) and refits the DMP. Because that rollout equals
``start + S (typical_rollout - start)`` exactly, the speed profile of every throw is the
typical one times the scale of ``S``: all throws release at the same time, and the release
state of any batch is one matrix product away. :meth:`ThrowingTask.motion` rolls out the real
TDMP for the trajectories a robot executes; tests check the two agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Mapping

import numpy as np

from ...dmp.tdmp import TDMP, _similarity_unit_floats, similarity_transforms
from ..._frozen import FrozenMapping
from ..._validation import as_float_array, check_size, distinct_numbers, positive_float, positive_int, real_float
from .columns import META_BOX
from ..._limits import MAX_BASIS_FUNCTIONS, MAX_OPERATOR_ENTRIES
from ...core.spaces import target_slip_hint
from ...errors import OutOfRangeError, ValidationError
from .constants import MAX_TASK_MAGNITUDE

#: the typical throw's design points lie within this distance of the base, per axis [m]
#: (the HP6 reaches ~1.4 m).
MAX_DESIGN_COORDINATE_M: float = 10.0
#: exponents of the timing profile: >= 2 keeps the motion at rest with zero acceleration at
#: both ends (a DMP needs it); above 100 the swing is an impulse no arm follows.
PROFILE_EXPONENT_RANGE: tuple[float, float] = (2.0, 100.0)
#: longest throw motion [s].
MAX_TAU_S: float = 3600.0
_POINTS = ("start_m", "typical_goal_m", "control1_m", "control2_m")


@dataclass(frozen=True)
class ThrowConfig:
    """Fixed meta parameters and the design of the typical throw (all SI).

    Attributes
    ----------
    tau_s, K, D : float
        DMP time constant, stiffness and damping; the paper's 5 s, 150, 24.9.
    n_basis : int
        Basis functions per dimension of the DMP.
    dt_s : float
        Sample period of trajectories (1 kHz).
    start_m : tuple
        Start of every throw: low and close to the base, in front of it.
    typical_goal_m : tuple
        Endpoint of the typical throw: the centre of the meta box (R 0.6 m, beta 0, h 0.9 m).
    control1_m, control2_m : tuple
        Inner Bezier control points of the typical path (in the x-z plane).
    profile_a, profile_b : float
        Exponents of the timing profile ``u^a (1-u)^b``.
    """

    tau_s: float = 5.0
    K: float = 150.0
    D: float = 24.9
    n_basis: int = 30
    dt_s: float = 0.001
    start_m: tuple[float, float, float] = (0.457, 0.0, 0.180)
    typical_goal_m: tuple[float, float, float] = (0.60, 0.0, 0.90)
    control1_m: tuple[float, float, float] = (1.363, 0.0, 0.535)
    control2_m: tuple[float, float, float] = (0.630, 0.0, 1.091)
    profile_a: float = 17.77
    profile_b: float = 10.47
    box: Mapping[str, tuple[float, float]] = META_BOX

    def __post_init__(self) -> None:
        # Checked here so that a configuration read from a file (an adapter bundle) gets the
        # same checks as one built in code: types, ranges, sizes, and a box no wider than
        # the one the arm was verified over (META_BOX).
        put = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731 (frozen)
        tau = positive_float(self.tau_s, "tau_s", maximum=MAX_TAU_S)
        put("tau_s", tau)
        put("K", positive_float(self.K, "K"))
        put("D", positive_float(self.D, "D"))
        n_basis = positive_int(self.n_basis, "n_basis", maximum=MAX_BASIS_FUNCTIONS)
        put("n_basis", n_basis)
        dt = positive_float(self.dt_s, "dt_s", maximum=tau / 2)
        put("dt_s", dt)
        n_samples = int(tau / dt) + 1
        check_size(n_samples * (2 + n_basis), MAX_OPERATOR_ENTRIES,
                   f"dt_s: the typical throw would have {n_samples:,} samples x {2 + n_basis} operator columns "
                   "(MAX_OPERATOR_ENTRIES)")
        for name in _POINTS:
            value = getattr(self, name)
            if not isinstance(value, (list, tuple, np.ndarray)) or len(value) != 3:
                raise ValidationError(f"{name} must be 3 coordinates [m], got {value!r}")
            put(name, tuple(real_float(x, f"{name}[{i}]", minimum=-MAX_DESIGN_COORDINATE_M, maximum=MAX_DESIGN_COORDINATE_M)
                            for i, x in enumerate(value)))
        if self.start_m == self.typical_goal_m:
            raise ValidationError("typical_goal_m must differ from start_m")
        lo, hi = PROFILE_EXPONENT_RANGE
        put("profile_a", real_float(self.profile_a, "profile_a", minimum=lo, maximum=hi))
        put("profile_b", real_float(self.profile_b, "profile_b", minimum=lo, maximum=hi))
        # read-only, like the other fields: assigning into a plain dict here would widen the
        # box after its check (and the default task is shared by the whole process)
        put("box", FrozenMapping(_checked_box(self.box)))

    def to_dict(self) -> dict:
        """JSON-safe record of the configuration."""
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["box"] = {k: list(v) for k, v in dict(self.box).items()}
        for k in ("start_m", "typical_goal_m", "control1_m", "control2_m"):
            d[k] = list(d[k])
        return d


def _checked_box(box: object) -> dict[str, tuple[float, float]]:
    """A meta box as ``{name: (lo, hi)}``, lying inside :data:`META_BOX` (or equal to it)."""
    if not isinstance(box, Mapping) or set(box) != set(META_BOX):
        keys = sorted(box) if isinstance(box, Mapping) else type(box).__name__
        raise ValidationError(f"box must map exactly {sorted(META_BOX)} to (low, high), got {keys}")
    out = {}
    for name, (vlo, vhi) in META_BOX.items():
        pair = box[name]
        if not isinstance(pair, (list, tuple, np.ndarray)) or len(pair) != 2:
            raise ValidationError(f"box.{name} must be (low, high), got {pair!r}")
        lo = real_float(pair[0], f"box.{name}[0]")
        hi = real_float(pair[1], f"box.{name}[1]")
        if not (vlo <= lo < hi <= vhi):
            lo_t, hi_t, vlo_t, vhi_t = distinct_numbers(lo, hi, vlo, vhi)  # :g, or the digits that tell them apart
            raise ValidationError(
                f"box.{name} = [{lo_t}, {hi_t}] must be a non-empty interval inside [{vlo_t}, {vhi_t}], "
                "the box the arm was verified over"
            )
        out[name] = (lo, hi)
    return out


def timing_profile(u: np.ndarray, a: float, b: float) -> np.ndarray:
    """Path fraction ``c(u) = I_u(a + 1, b + 1)``, the regularised incomplete beta function.

    ``dc/du`` is proportional to ``u^a (1 - u)^b``: zero velocity and acceleration at both
    ends for ``a, b >= 2``, a single speed peak at ``u = a / (a + b)``.
    """
    from scipy.special import betainc

    return betainc(a + 1.0, b + 1.0, np.clip(u, 0.0, 1.0))


def typical_throw(times_s: np.ndarray, config: ThrowConfig = ThrowConfig()) -> np.ndarray:
    """Positions of the typical throw at ``times_s``.

    Parameters
    ----------
    times_s : ndarray, shape (n_samples,)
        Times in ``[0, tau]``.

    Returns
    -------
    ndarray, shape (n_samples, 3)
        Cubic Bezier ``B(c) = (1-c)^3 P0 + 3c(1-c)^2 P1 + 3c^2(1-c) P2 + c^3 P3`` at the
        path fraction ``c = timing_profile(t / tau)``.
    """
    t = as_float_array(times_s, "times_s", ndim=1, max_abs=MAX_TASK_MAGNITUDE)
    c = timing_profile(t / config.tau_s, config.profile_a, config.profile_b)[:, None]  # (n, 1)
    p0, p1, p2, p3 = (np.asarray(p, float) for p in (config.start_m, config.control1_m, config.control2_m, config.typical_goal_m))
    return (1 - c) ** 3 * p0 + 3 * c * (1 - c) ** 2 * p1 + 3 * c**2 * (1 - c) * p2 + c**3 * p3


def endpoint_position(R_m: np.ndarray, beta_rad: np.ndarray, h_m: np.ndarray) -> np.ndarray:
    """World position of the endpoint: radius R from the base axis, azimuth beta, height h.

    Returns
    -------
    ndarray, shape (n, 3)
    """
    return np.stack([R_m * np.cos(beta_rad), R_m * np.sin(beta_rad), h_m], axis=-1)


def check_meta(
    R_m: np.ndarray, beta_rad: np.ndarray, h_m: np.ndarray, box: Mapping[str, tuple[float, float]] | None = META_BOX
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate meta parameters (finite, same length, inside ``box`` unless it is None); returns 1-D arrays."""
    R = np.atleast_1d(as_float_array(R_m, "R_m", ndim=(0, 1)))
    beta = np.atleast_1d(as_float_array(beta_rad, "beta_rad", ndim=(0, 1)))
    h = np.atleast_1d(as_float_array(h_m, "h_m", ndim=(0, 1)))
    try:
        R, beta, h = (np.array(x, float) for x in np.broadcast_arrays(R, beta, h))
    except ValueError:
        raise ValidationError(
            f"R_m, beta_rad and h_m must have the same length, got {R.size}, {beta.size}, {h.size}"
        ) from None
    if box is None:
        if np.any(R <= 0) or np.any(h <= 0) or np.any(np.abs(beta) >= np.pi / 2):
            # which value, as the box's refusal says it: "R_m and h_m must be > 0 and |beta| < 90
            # deg" left beta_rad=10 (degrees given for radians) to be found by the user
            for name, shown, unit, bad in (("R_m", R, "m", R <= 0), ("h_m", h, "m", h <= 0),
                                           ("beta_deg", np.rad2deg(beta), "deg", np.abs(beta) >= np.pi / 2)):
                if bad.any():
                    i = int(np.argmax(bad))
                    need = "> 0" if unit == "m" else "within (-90, 90) deg"
                    hint = target_slip_hint(name, shown[i], -90.0, 90.0, radians_asked=True) if unit == "deg" else ""
                    raise OutOfRangeError(f"{name} = {shown[i]:g} {unit} (throw {i}) must be {need}{hint}",
                                          name="R_m/h_m/beta_deg")
        if np.any(R > MAX_TASK_MAGNITUDE) or np.any(h > MAX_TASK_MAGNITUDE):
            raise OutOfRangeError(f"R_m and h_m must be <= {MAX_TASK_MAGNITUDE:g} m even outside the box",
                                  name="R_m/h_m", allowed=(0.0, MAX_TASK_MAGNITUDE))
        return R, beta, h
    tol = 1e-9
    # (name shown, values in the shown unit, unit)
    for name, shown, unit in (("R_m", R, "m"), ("beta_deg", np.rad2deg(beta), "deg"), ("h_m", h, "m")):
        lo, hi = box[name]
        bad = (shown < lo - tol) | (shown > hi + tol)
        if bad.any():
            i = int(np.argmax(bad))
            v, lo_t, hi_t = distinct_numbers(shown[i], lo, hi)  # 6 digits, or the digits that differ
            # the unit that puts the value inside, if one does: beta_rad=10 (degrees), R_m=600 (mm)
            hint = target_slip_hint(name, shown[i], lo, hi, radians_asked=True, inside="inside the box")
            raise OutOfRangeError(
                f"{name} = {v} {unit} (throw {i}) is outside the meta-parameter box [{lo_t}, {hi_t}] {unit}{hint}",
                name=name,
                allowed=(lo, hi),
            )
    return R, beta, h


@dataclass(frozen=True)
class Release:
    """Release of a batch of throws at the end effector's peak speed.

    Attributes
    ----------
    time_s : ndarray, shape (n,)
    position_m : ndarray, shape (n, 3)
    velocity_mps : ndarray, shape (n, 3)
    """

    time_s: np.ndarray
    position_m: np.ndarray
    velocity_mps: np.ndarray


def peak_speed_state(t_s: np.ndarray, position: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Time, position and velocity at the peak of ``|velocity|``, refined between samples.

    The sampled peak is refined by the vertex of the parabola through the squared speeds of
    its neighbours; position and velocity there come from cubic Hermite interpolation
    (position with velocity, velocity with acceleration), so the result does not snap to
    the 1 ms grid.

    Parameters
    ----------
    t_s : ndarray, shape (n_steps,)
    position, velocity, acceleration : ndarray, shape (n_steps, 3)
    """
    speed2 = np.einsum("ij,ij->i", velocity, velocity)  # (n_steps,)
    k = int(np.argmax(speed2))
    if k == 0 or k == len(t_s) - 1:
        return float(t_s[k]), position[k].copy(), velocity[k].copy()
    y0, y1, y2 = speed2[k - 1 : k + 2]
    denom = y0 - 2 * y1 + y2
    delta = 0.5 * (y0 - y2) / denom if denom < 0 else 0.0  # in samples, |delta| <= 0.5
    j = k if delta >= 0 else k - 1  # interval [j, j+1] holding the peak
    h = t_s[j + 1] - t_s[j]
    s = (t_s[k] + delta * (t_s[k + 1] - t_s[k]) - t_s[j]) / h
    def hermite(y_a, m_a, y_b, m_b):
        return (2 * s**3 - 3 * s**2 + 1) * y_a + (s**3 - 2 * s**2 + s) * h * m_a + (-2 * s**3 + 3 * s**2) * y_b + (s**3 - s**2) * h * m_b
    p = hermite(position[j], velocity[j], position[j + 1], velocity[j + 1])
    v = hermite(velocity[j], acceleration[j], velocity[j + 1], acceleration[j + 1])
    return float(t_s[j] + s * h), p, v


class ThrowingTask:
    """The throwing task's forward model up to the release: meta parameters -> motion, release.

    Parameters
    ----------
    config : ThrowConfig
        Fixed meta parameters and the typical-throw design.
    """

    def __init__(self, config: ThrowConfig = ThrowConfig()):
        if not isinstance(config, ThrowConfig):
            raise ValidationError(f"config must be a ThrowConfig, got {type(config).__name__}")
        self.config = config

    @cached_property
    def tdmp(self):
        """The TDMP holding the typical throw (built once)."""
        c = self.config
        times = np.arange(0.0, c.tau_s + 0.5 * c.dt_s, c.dt_s)  # (n_steps,)
        return TDMP(times, typical_throw(times, c), n_basis=c.n_basis, K=c.K, D=c.D, tau=c.tau_s)

    @property
    def start_m(self) -> np.ndarray:
        return np.asarray(self.config.start_m, float)

    @cached_property
    def _typical_release(self) -> tuple[float, np.ndarray, np.ndarray]:
        roll = self.tdmp.typical_rollout(dt=self.config.dt_s)
        return peak_speed_state(roll.t, roll.position, roll.velocity, roll.acceleration)

    @cached_property
    def R_max_m(self) -> float:
        """Endpoint radius of the fastest release over the meta box (Eq. 6's R_max).

        The paper takes it "over all trials"; we take it over a fine grid of the box so that
        it is a property of the task, the same for every data set.
        """
        box = self.config.box
        R, beta, h = np.meshgrid(
            np.linspace(*box["R_m"], 41), np.deg2rad(np.linspace(*box["beta_deg"], 19)), np.linspace(*box["h_m"], 21), indexing="ij"
        )
        rel = self.release(R.ravel(), beta.ravel(), h.ravel())
        speed = np.linalg.norm(rel.velocity_mps, axis=1)
        return float(R.ravel()[np.argmax(speed)])

    def endpoint(self, R_m, beta_rad, h_m, enforce_box: bool = True) -> np.ndarray:
        """Endpoints (n, 3) of throws with meta parameters (R [m], beta [rad], h [m])."""
        R, beta, h = check_meta(R_m, beta_rad, h_m, self.config.box if enforce_box else None)
        return endpoint_position(R, beta, h)

    def transforms(self, R_m, beta_rad, h_m, enforce_box: bool = True) -> np.ndarray:
        """The TDMP landmark transforms ``S`` (n, 3, 3) of the throws."""
        goal = self.endpoint(R_m, beta_rad, h_m, enforce_box)
        return self.transforms_to(goal)

    def transforms_to(self, goal_m: np.ndarray) -> np.ndarray:
        """Similarity transforms ``S`` (n, 3, 3) for checked endpoints ``goal_m`` (n, 3).

        The task's TDMP uses the similarity transform, the one under which every throw
        releases at the typical release time (the release model relies on it).
        """
        return similarity_transforms(self._typical_delta, goal_m - self.start_m)

    @cached_property
    def _typical_delta(self) -> np.ndarray:
        return self.tdmp.typical_goal - self.tdmp.typical_start  # (3,)

    def transform_one(self, R_m: float, beta_rad: float, h_m: float) -> tuple[float, ...]:
        """The TDMP transform ``S`` of one checked endpoint, as 9 floats row by row.

        ``transforms_to(endpoint_position(R, beta, h))[0]`` in scalar arithmetic (the same
        operations; tests compare): the run-time adapter's path for one throw.
        """
        ux, uy, uz, a_norm, sx, sy, sz = self._typical_unit
        return _similarity_unit_floats(ux, uy, uz, a_norm, R_m * math.cos(beta_rad) - sx, R_m * math.sin(beta_rad) - sy,
                                       h_m - sz)

    @cached_property
    def _typical_unit(self) -> tuple:
        """Unit vector and norm of the typical displacement, and the start, as floats."""
        ax, ay, az = self._typical_delta.tolist()
        a_norm = math.sqrt(ax * ax + ay * ay + az * az)  # as _similarity_one_3d_floats computes them
        return (ax / a_norm, ay / a_norm, az / a_norm, a_norm, *self.start_m.tolist())

    def release_one(self, S: tuple[float, ...]) -> tuple[float, tuple[float, float, float], tuple[float, float, float]]:
        """Release time, position and velocity of one throw from its transform ``S`` (9 floats,
        :meth:`transform_one`): :meth:`release_from_transforms` in scalar arithmetic."""
        sx, sy, sz, dx, dy, dz, vx, vy, vz, t_rel = self._typical_floats
        s00, s01, s02, s10, s11, s12, s20, s21, s22 = S
        p = (sx + (s00 * dx + s01 * dy + s02 * dz), sy + (s10 * dx + s11 * dy + s12 * dz),
             sz + (s20 * dx + s21 * dy + s22 * dz))
        v = (s00 * vx + s01 * vy + s02 * vz, s10 * vx + s11 * vy + s12 * vz, s20 * vx + s21 * vy + s22 * vz)
        return t_rel, p, v

    @cached_property
    def _typical_floats(self) -> tuple[float, ...]:
        """Start (3), typical release position about the start (3), velocity (3) and time, as
        floats for :meth:`release_one`."""
        t_rel, p_typ, v_typ = self._typical_release
        return (*self.start_m.tolist(), *(p_typ - self.start_m).tolist(), *v_typ.tolist(), float(t_rel))

    def release(self, R_m, beta_rad, h_m, enforce_box: bool = True) -> Release:
        """Release states at the end effector's peak speed, for a batch, without a rollout.

        Uses ``x(t) = start + S (x_typ(t) - start)`` (exact for the similarity transform), so
        the release time is the typical one and position/velocity are ``S`` applied to the
        typical release state.
        """
        return self.release_from_transforms(self.transforms(R_m, beta_rad, h_m, enforce_box))

    def release_from_transforms(self, S: np.ndarray) -> Release:
        """Release states for TDMP transforms ``S`` (n, 3, 3) already computed."""
        t_rel, p_typ, v_typ = self._typical_release
        p = self.start_m + S @ (p_typ - self.start_m)  # (n, 3)
        v = S @ v_typ  # (n, 3)
        return Release(np.full(S.shape[0], t_rel), p, v)

    def motion(self, R_m, beta_rad, h_m, dt_s: float | None = None, enforce_box: bool = True):
        """The TDMP motion (a :class:`~dmpmanifold.dmp.rollout.Rollout`, batched) to each endpoint."""
        goal = self.endpoint(R_m, beta_rad, h_m, enforce_box)
        return self.tdmp.rollout(np.broadcast_to(self.start_m, goal.shape), goal, dt=dt_s or self.config.dt_s)


@lru_cache(maxsize=1)
def default_task() -> ThrowingTask:
    """The task with the default :class:`ThrowConfig` (built once per process)."""
    return ThrowingTask()


def check_task(task: object) -> ThrowingTask:
    """``task``, or :func:`default_task` for None; anything else a ValidationError naming ``task``.

    ``task or default_task()`` failed deep inside on a non-task ("'str' object has no attribute
    'config'") and took a falsy one (0, "") silently as the default task.
    """
    if task is not None and not isinstance(task, ThrowingTask):
        raise ValidationError(f"task must be a ThrowingTask or None, got {type(task).__name__}")
    return task if task is not None else default_task()
