"""Throughput of the forward model: uniform data sets of 1000 and 100,000 throws per flight model.

Run: python benchmarks/bench_throws.py   (goal: 1000 throws <= 0.1 s, 100,000 <= 5 s; drag excluded)
"""

from __future__ import annotations

import time


from dmpmanifold.tasks.throw.designs import uniform
from dmpmanifold.tasks.throw.simulate import simulate_throws
from dmpmanifold.tasks.throw.throw import default_task


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    t0 = time.perf_counter()
    task = default_task()
    _ = task.R_max_m  # builds the TDMP, its typical rollout and release: once per process
    print(f"task set-up (TDMP fit, typical rollout, R_max): {time.perf_counter() - t0:.2f} s, once per process")
    for n, repeats in ((1000, 20), (100_000, 3)):
        R, beta, h = uniform(n, seed=0)
        for flight in ("ballistic", "attenuated", "drag"):
            if flight == "drag" and n > 1000:
                continue
            dt = best_of(lambda: simulate_throws(R, beta, h, flight=flight, task=task), repeats if flight != "drag" else 1)
            goal = {1000: 0.1, 100_000: 5.0}[n]
            verdict = "" if flight == "drag" else (" (goal <= %g s: %s)" % (goal, "met" if dt <= goal else "MISSED"))
            print(f"{flight:<11} {n:>7} throws: {dt * 1e3:9.2f} ms  = {n / dt:12,.0f} throws/s{verdict}")


if __name__ == "__main__":
    main()
