"""Throughput of the forward model: uniform data sets of 1000 and 100,000 throws per flight model.

Run: python benchmarks/bench_throws.py   (goal: 1000 throws <= 0.1 s, 100,000 <= 5 s per model;
drag flight >= 100,000 throws/s with the landing within 0.01 mm of a tight solve_ivp)

Also, for the drag flight alone (``drag_landing`` on the data set's release states): throws/s
against the closed-form ballistic landing of the same states (the limit: Eq. 5 is a handful of
array operations per throw), and the landing error against ``solve_ivp(DOP853, rtol=1e-12,
atol=1e-13)`` with an event on the floor, over a sample of throws and the meta box's 8 corners;
and the change against 1 ms steps (``dt_s=1e-3``, the step of the previous fixed-step model).
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np
from scipy.integrate import solve_ivp

from dmpmanifold.tasks.throw.constants import GRAVITY_MPS2, LANDING_HEIGHT_M
from dmpmanifold.tasks.throw.designs import uniform
from dmpmanifold.tasks.throw.flight import (
    DRAG_STEPS_PER_FLIGHT,
    ballistic_landing,
    drag_constant_per_kg,
    drag_landing,
)
from dmpmanifold.tasks.throw.simulate import simulate_throws
from dmpmanifold.tasks.throw.throw import default_task, endpoint_position


def best_and_median(fn, repeats: int) -> tuple[float, float]:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times), float(np.median(times))


def reference_landing(p0: np.ndarray, v0: np.ndarray, k: float) -> np.ndarray:
    """Landing point (3,) by solve_ivp with a terminal event: the accuracy reference."""

    def rhs(_, s):
        v = s[3:]
        a = -k * np.linalg.norm(v) * v
        a[2] -= GRAVITY_MPS2
        return np.concatenate([v, a])

    def hit(_, s):
        return s[2] - LANDING_HEIGHT_M

    hit.terminal, hit.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 10.0), np.concatenate([p0, v0]), method="DOP853", events=hit, rtol=1e-12, atol=1e-13)
    return sol.y_events[0][0][:3]


def release_states(task, R, beta, h):
    S = task.transforms_to(endpoint_position(R, beta, h))
    rel = task.release_from_transforms(S)
    return rel.position_m, rel.velocity_mps


def main() -> None:
    # a typo or --help must not start a run of minutes: arguments are parsed, and refused
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    t0 = time.perf_counter()
    task = default_task()
    _ = task.R_max_m  # builds the TDMP, its typical rollout and release: once per process
    print(f"task set-up (TDMP fit, typical rollout, R_max): {time.perf_counter() - t0:.2f} s, once per process")
    print("2 shared cores: best and median of repeats shown")
    for n, repeats in ((1000, 20), (100_000, 3)):
        R, beta, h = uniform(n, seed=0)
        for flight in ("ballistic", "attenuated", "drag"):
            best, med = best_and_median(
                lambda R=R, beta=beta, h=h, flight=flight: simulate_throws(R, beta, h, flight=flight, task=task), repeats)
            goal = {1000: 0.1, 100_000: 5.0}[n]
            print(f"simulate_throws {flight:<10} {n:>7} throws: {best * 1e3:9.2f} ms best, {med * 1e3:9.2f} ms median "
                  f"= {n / med:12,.0f} throws/s (goal <= {goal:g} s: {'met' if med <= goal else 'MISSED'})")

    # ------------------------------------------------------------------ the drag flight alone
    print("\n== drag flight alone (release states of the uniform design), against the closed-form ballistic")
    for n, repeats in ((1000, 20), (100_000, 5)):
        p, v = release_states(task, *uniform(n, seed=0))
        _, med_b = best_and_median(lambda p=p, v=v: ballistic_landing(p, v), repeats)
        best_d, med_d = best_and_median(lambda p=p, v=v: drag_landing(p, v), repeats)
        print(f"{n:>7} throws: drag {n / med_d:12,.0f} throws/s (best {n / best_d:,.0f}); ballistic {n / med_b:12,.0f}/s; "
              f"drag / ballistic time {med_d / med_b:6.1f}x; goal >= 100,000/s: {'met' if n / med_d >= 1e5 else 'MISSED'}")

    # ------------------------------------------------------------------ accuracy
    k = drag_constant_per_kg()
    box = task.config.box
    corners = np.array(list(itertools.product(box["R_m"], np.deg2rad(box["beta_deg"]), box["h_m"])))  # (8, 3)
    R, beta, h = uniform(192, seed=1)
    R, beta, h = (np.concatenate([c, corners[:, j]]) for j, c in enumerate((R, beta, h)))
    p, v = release_states(task, R, beta, h)
    ours = drag_landing(p, v).position_m
    fine = drag_landing(p, v, dt_s=1e-3).position_m
    t0 = time.perf_counter()
    ref = np.array([reference_landing(p[i], v[i], k) for i in range(len(p))])
    t_ref = time.perf_counter() - t0
    _, t_ours = best_and_median(lambda: drag_landing(p, v), 5)
    err = np.linalg.norm(ours - ref, axis=1)
    err_fine = np.linalg.norm(fine - ref, axis=1)
    print(f"\n== drag landing accuracy, {len(p)} throws (192 uniform + the box's 8 corners) vs solve_ivp "
          "(DOP853, rtol 1e-12, atol 1e-13)")
    print(f"ours (DRAG_STEPS_PER_FLIGHT={DRAG_STEPS_PER_FLIGHT} RK4 steps per flight): max {err.max() * 1e3:.2e} mm, median {np.median(err) * 1e3:.2e} mm, "
          f"corners max {err[-8:].max() * 1e3:.2e} mm (goal <= 0.01 mm: {'met' if err.max() <= 1e-5 else 'MISSED'})")
    print(f"the reference as a peer: solve_ivp one throw at a time {len(p) / t_ref:,.0f} throws/s; ours on the same "
          f"{len(p)} throws in one call {len(p) / t_ours:,.0f} throws/s (median of 5)")
    print(f"1 ms steps (dt_s=1e-3, the previous model's step): max {err_fine.max() * 1e3:.2e} mm; "
          f"ours vs 1 ms steps: max {np.linalg.norm(ours - fine, axis=1).max() * 1e3:.2e} mm")


if __name__ == "__main__":
    main()
