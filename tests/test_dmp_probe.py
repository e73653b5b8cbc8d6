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
