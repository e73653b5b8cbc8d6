"""How a long control period bends an online DMP's motion, and where CoarseStepWarning starts.

``OnlineDMP.step(dt)`` samples the forcing term at the ends of each step: the exact
integrator holds it cubically in between (stable for any dt), semi-implicit Euler holds the
acceleration (unstable beyond a period set by K, D and tau, where it warns). This prints, for
the 5 s / 1 kHz arc demo of the other DMP benchmarks (K = 150, D = 24.9) with 10, 30 and 50
basis functions, the largest position deviation of each integrator's online roll-out from
``DMP.rollout`` at 1 kHz (at the online samples), against ``dt``, and whether the step warned.

Run: ``python benchmarks/check_online_coarse_step.py`` (a few seconds).
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from dmpmanifold.dmp import DMP, minimum_jerk_arc
from dmpmanifold.dmp.online import OnlineDMP
from dmpmanifold.errors import CoarseStepWarning

K, D, TAU = 150.0, 24.9, 5.0
PERIODS_S = (0.001, 0.01, 0.05, 0.1, 0.2, 0.5, 1.0)


def deviation_m(dmp: DMP, dt: float, integrator: str) -> tuple[float, bool]:
    """Largest |x_online - x_rollout| [m] over the online samples, and whether it warned."""
    reference = dmp.rollout(dt=0.001)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", CoarseStepWarning)
        online = OnlineDMP(dmp, integrator=integrator).run(dt, until=TAU)
    k = np.rint(online.t / 0.001).astype(int)  # the 1 kHz sample at each online time
    inside = k < reference.t.shape[0]
    err = np.max(np.linalg.norm(online.position[inside] - reference.position[k[inside]], axis=1))
    return float(err), any(issubclass(w.category, CoarseStepWarning) for w in caught)


def main() -> None:
    # a typo or --help must not start a run of minutes: arguments are parsed, and refused
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    t, y = minimum_jerk_arc(duration=TAU, dt=0.001)
    print(f"arc demo, 5 s at 1 kHz, K = {K:g}, D = {D:g}, tau = {TAU:g} s; deviation from DMP.rollout at 1 kHz")
    for n_basis in (10, 30, 50):
        dmp = DMP(3, n_basis, K, D, tau=TAU).fit(t, y)
        print(f"\n{n_basis} basis functions:")
        print(f"  {'dt [s]':>7s} {'exact [m]':>10s} {'warned':>6s} {'euler [m]':>10s} {'warned':>6s}")
        for dt in PERIODS_S:
            exact, exact_warned = deviation_m(dmp, dt, "exact")
            euler, euler_warned = deviation_m(dmp, dt, "euler")
            print(f"  {dt:7.3f} {exact:10.2e} {'yes' if exact_warned else 'no':>6s} "
                  f"{euler:10.2e} {'yes' if euler_warned else 'no':>6s}")


if __name__ == "__main__":
    main()
