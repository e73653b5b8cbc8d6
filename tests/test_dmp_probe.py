"""Probes of the DMP library API as a Python user calls it (src/dmpmanifold/dmp/).

Each test holds a behaviour a user relies on: bad input refused by name rather than a
traceback from deep inside, caches that stay bounded, and invariants of the roll-outs.
"""

from __future__ import annotations

import numpy as np
import pytest

from dmpmanifold.dmp import DMP, TDMP
from dmpmanifold.errors import ValidationError


# ----------------------------------------------------------------------------- forcing fit, few samples


def test_forcing_fit_of_two_samples_is_refused_by_name():
    # np.gradient(edge_order=2) needs 3 samples: DMP(...).fit(t, y, method="forcing") of a
    # 2-sample demo used to raise numpy's "Shape of array too small to calculate a numerical
    # gradient" ValueError
    t, y = [0.0, 1.0], [[0.0], [1.0]]
    with pytest.raises(ValidationError, match=r"positions has 2 samples: method='forcing'.*at least 3"):
        DMP(1, n_basis=1, method="forcing").fit(t, y)
    with pytest.raises(ValidationError, match=r"positions has 2 samples: method='forcing'.*at least 3"):
        DMP(1, n_basis=1).fit(t, y, [[0.0], [0.0]], method="forcing")  # acceleration still differenced
    with pytest.raises(ValidationError, match=r"typical_positions has 2 samples: method='forcing'.*at least 3"):
        TDMP(t, y, n_basis=1, method="forcing")
    # given both derivatives nothing is differenced: the fit works
    d = DMP(1, n_basis=1, method="forcing").fit(t, y, [[0.0], [0.0]], [[0.0], [0.0]])
    assert np.isfinite(d.weights_).all()
    # and 3 samples are enough, for the DMP and the TDMP
    t3, y3 = [0.0, 0.5, 1.0], [[0.0], [0.5], [1.0]]
    assert np.isfinite(DMP(1, n_basis=1, method="forcing").fit(t3, y3).weights_).all()
    r = TDMP(t3, y3, n_basis=1, method="forcing").rollout([0.0], [2.0], dt=0.01)
    assert r.position[0, 0] == 0.0 and abs(r.position[-1, 0] - 2.0) < 0.1


# ----------------------------------------------------------------------------- TDMP typical roll-out cache


def test_tdmp_memory_stays_bounded_when_every_plan_has_its_own_tau():
    # the core adapter calls tdmp.adapt(start, goal, dt, tau=tau) with the task's tau (the
    # strike's tau_s is a meta parameter in [0.5, 1.1] s): the typical roll-out cached per
    # (dt, tau, t_end) was kept forever, ~0.1 MB a plan at 2 ms over ~1 s (214 MB after 2000)
    import tracemalloc

    from dmpmanifold.dmp.demos import minimum_jerk_arc

    t, y = minimum_jerk_arc(duration=1.0, dt=0.002)
    td = TDMP(t, y, n_basis=15)
    goal = y[-1] + 0.01
    taus = 1.0 + 1e-4 * np.arange(240)  # as many samples each: the cached entries are of one size
    first = td.adapt(y[0], goal, dt=0.002, tau=float(taus[0]))[2].position.copy()
    tracemalloc.start()
    try:
        for tau in taus[1:40]:
            td.adapt(y[0], goal, dt=0.002, tau=float(tau))
        before = tracemalloc.get_traced_memory()[0]
        for tau in taus[40:]:
            td.adapt(y[0], goal, dt=0.002, tau=float(tau))
        grown = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    # 200 more taus: the old cache grew by 26 MB; bounded, by 0.12 MB (measured)
    assert grown < 2e6, f"{grown / 1e6:.3f} MB for 200 plans"
    # an evicted entry is rebuilt to the same numbers
    again = td.adapt(y[0], goal, dt=0.002, tau=float(taus[0]))[2].position
    np.testing.assert_array_equal(again, first)
