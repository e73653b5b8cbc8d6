"""Engine throws: time per throw, and ballistic vs drag vs engine landings (run: python benchmarks/bench_engine.py).

For a few endpoints of the meta box, the landing radius of the kinematic models (ballistic,
drag: ``simulate_throws``) and of the MuJoCo engine (``simulate_engine_throws``), and the
engine-minus-drag difference split into what causes it:

* ``release``: drag flight from the engine's release state minus drag flight from the planned
  one, i.e. what the servo's tracking error does to the landing;
* ``flight``: engine minus drag flight from the same (engine) release state, i.e. the flight
  model: MuJoCo's 1 ms semi-implicit Euler step (the ball flies ~g dt t / 2 low and lands
  ~0.6 ms early) and its extra Stokes/Magnus terms;
* ``air``: drag minus ballistic (the air itself).

Also: tool tracking error, how far the ball moved from first contact to rest, and the largest
deceleration of the holder after the release compared with g (below g, a ball merely sitting
in an open cup would not leave it by itself: the release has to be actuated). Timings are
medians of wall-clock runs on a shared 2-core machine: noisy.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

os.environ.setdefault("MUJOCO_GL", "egl")  # before anything imports mujoco

import numpy as np  # noqa: E402

from dmpmanifold import simulate_throws  # noqa: E402
from dmpmanifold.tasks.throw.engine import simulate_engine_throw, simulate_engine_throws  # noqa: E402
from dmpmanifold.tasks.throw.constants import GRAVITY_MPS2  # noqa: E402
from dmpmanifold.tasks.throw.flight import drag_landing  # noqa: E402
from dmpmanifold.tasks.throw.throw import default_task  # noqa: E402

ENDPOINTS = [  # (R [m], beta [deg], h [m])
    (0.6, 0.0, 0.9),
    (0.5, 0.0, 0.4),
    (0.7, 0.0, 1.4),
    (0.5, -10.0, 1.4),
    (0.7, 10.0, 0.4),
    (0.6, 45.0, 0.9),
    (0.6, -45.0, 1.4),
]


def holder_deceleration_after_release(task, R: float, beta: float, h: float) -> float:
    """Largest deceleration of the planned holder along its release velocity after the release [m/s^2]."""
    roll = task.motion(R, beta, h)
    rel = task.release(R, beta, h)
    after = roll.t >= rel.time_s[0]
    v0 = rel.velocity_mps[0] / np.linalg.norm(rel.velocity_mps[0])
    return float(np.max(-(roll.acceleration[0, after] @ v0)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="timed repeats of the central throw")
    parser.add_argument("--n-jobs", type=int, default=1)
    args = parser.parse_args()

    import mujoco

    print(f"python {platform.python_version()}, mujoco {mujoco.__version__}, {os.cpu_count()} cores (shared: noisy timings)")
    task = default_task()
    task.tdmp  # build the TDMP outside the timings

    # ------------------------------------------------------------------ time per throw
    t0 = time.perf_counter()
    simulate_engine_throw(0.6, 0.0, 0.9)
    first = time.perf_counter() - t0
    walls, engine_only = [], []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        res = simulate_engine_throw(0.6, 0.0, 0.9)
        walls.append(time.perf_counter() - t0)
        engine_only.append(res.compute_time_s)
    print(
        f"one engine throw (R 0.6 m, beta 0, h 0.9 m): {np.median(walls) * 1e3:.0f} ms wall incl. planning, "
        f"{np.median(engine_only) * 1e3:.0f} ms in MuJoCo; first call {first * 1e3:.0f} ms (compiles the model)"
    )
    t0 = time.perf_counter()
    simulate_engine_throw(0.6, 0.0, 0.9, render=True)
    t_render = time.perf_counter() - t0
    t0 = time.perf_counter()
    simulate_engine_throw(0.6, 0.0, 0.9, render=True)
    print(f"with an 800x600 render: first {t_render * 1e3:.0f} ms (opens the GL context), then {(time.perf_counter() - t0) * 1e3:.0f} ms")

    # ------------------------------------------------------------------ landings
    R = np.array([e[0] for e in ENDPOINTS])
    beta = np.radians([e[1] for e in ENDPOINTS])
    h = np.array([e[2] for e in ENDPOINTS])
    ball = simulate_throws(R, beta, h, flight="ballistic", task=task)
    drag = simulate_throws(R, beta, h, flight="drag", task=task)
    t0 = time.perf_counter()
    eng = simulate_engine_throws(R, beta, h, task=task, n_jobs=args.n_jobs, on_unreachable="nan")
    t_batch = time.perf_counter() - t0
    print(f"{len(R)} engine throws, n_jobs={args.n_jobs}: {t_batch:.2f} s\n")

    print(
        "   R    beta     h | release | r ballistic   r drag  r engine | engine-drag = release + flight [mm] |"
        " air [mm] | track  slide [mm] | holder decel / g"
    )
    for i in range(len(R)):
        head = f"{R[i]:4.2f} {np.degrees(beta[i]):+6.1f} {h[i]:5.2f} | {np.linalg.norm(drag.release_velocity[i]):4.2f} m/s |"
        if not eng.ok[i]:
            print(f"{head} engine: not executable ({eng.reason[i][:70]})")
            continue
        res = eng.results[i]
        from_engine = drag_landing(res.release_position_m[None], res.release_velocity_mps[None])
        r_from_engine = float(np.hypot(*from_engine.position_m[0, :2]))
        d_total = (eng.r[i] - drag.r[i]) * 1e3
        d_release = (r_from_engine - drag.r[i]) * 1e3
        d_flight = (eng.r[i] - r_from_engine) * 1e3
        d_air = (drag.r[i] - ball.r[i]) * 1e3
        decel = holder_deceleration_after_release(task, R[i], beta[i], h[i]) / GRAVITY_MPS2
        print(
            f"{head} {ball.r[i]:9.4f} {drag.r[i]:9.4f} {eng.r[i]:9.4f} | {d_total:+7.2f} = {d_release:+6.2f} + {d_flight:+6.2f}"
            f"        | {d_air:+7.2f}  | {res.tracking_error_max_m * 1e3:5.2f}  {res.slide_m * 1e3:5.2f}     | {decel:5.2f}"
        )
    print(
        "\nr in metres. 'release': effect of the servo's tracking error on the release state; 'flight': MuJoCo's"
        "\nflight (1 ms semi-implicit Euler: lands ~0.6 ms early) vs RK4; 'air': drag vs vacuum. 'track': largest"
        "\ntool tracking error; 'slide': first contact to rest. Holder decel < 1 g: a ball only resting in an open"
        "\ncup would ride on with it, so the peak-speed release must be actuated (as the engine models it)."
    )


if __name__ == "__main__":
    main()
