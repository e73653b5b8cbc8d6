"""DMP roll-outs: the exact batched linear maps of (start, goal, weights), as properties.

Superposition of any two parameter sets (tests/test_dmp.py has one scalar factor and a
shift), batched weights (with a start or goal broadcast) equal to rolling out one by one
(tests/test_dmp.py batches start and goal only), and time scaling: tau -> k tau with dt -> k dt
samples the same positions, velocities / k and accelerations / k^2.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from dmpmanifold.dmp import DMP
from dmpmanifold.dmp.demos import minimum_jerk_arc

# a fixed order of examples: the same run on every machine
_SETTINGS = dict(max_examples=25, deadline=None, derandomize=True, database=None)
N_BASIS = 20
DT = 0.01
FIELDS = ("position", "velocity", "acceleration")

_coord = st.floats(-2.0, 2.0)
_points = arrays(np.float64, (3,), elements=_coord)


@pytest.fixture(scope="module")
def dmp():
    t, y, _, _ = minimum_jerk_arc(duration=2.0, dt=0.002, return_derivatives=True)
    return DMP(3, n_basis=N_BASIS, K=150.0, D=24.9).fit(t, y)


def _weights(dmp, scale, noise):
    return scale * dmp.weights_ + noise


_noise = arrays(np.float64, (3, N_BASIS), elements=st.floats(-50.0, 50.0))


def _close(a, b, rel=1e-11):
    # the roll-out is exact to round-off of the motion's own scale
    scale = max(1.0, float(np.max(np.abs(b))))
    np.testing.assert_allclose(a, b, rtol=0, atol=rel * scale)


@settings(**_SETTINGS)
@given(s1=_points, g1=_points, s2=_points, g2=_points, a=st.floats(-3, 3), b=st.floats(-3, 3),
       k1=st.floats(-2, 2), k2=st.floats(-2, 2), n1=_noise, n2=_noise)
def test_the_rollout_is_linear_in_start_goal_and_weights(dmp, s1, g1, s2, g2, a, b, k1, k2, n1, n2):
    w1, w2 = _weights(dmp, k1, n1), _weights(dmp, k2, n2)
    r1 = dmp.rollout(s1, g1, dt=DT, weights=w1)
    r2 = dmp.rollout(s2, g2, dt=DT, weights=w2)
    r = dmp.rollout(a * s1 + b * s2, a * g1 + b * g2, dt=DT, weights=a * w1 + b * w2)
    for f in FIELDS:
        _close(getattr(r, f), a * getattr(r1, f) + b * getattr(r2, f))


@settings(**_SETTINGS)
@given(n=st.integers(1, 4), which=st.sampled_from(["all", "one start", "one goal", "one weights"]), data=st.data())
def test_batched_weights_roll_out_as_one_by_one(dmp, n, which, data):
    S = data.draw(arrays(np.float64, (n, 3), elements=_coord))
    G = data.draw(arrays(np.float64, (n, 3), elements=_coord))
    W = dmp.weights_ * data.draw(arrays(np.float64, (n, 1, 1), elements=st.floats(-2, 2))) \
        + data.draw(arrays(np.float64, (n, 3, N_BASIS), elements=st.floats(-50, 50)))
    start = S[0] if which == "one start" else S
    goal = G[0] if which == "one goal" else G
    weights = W[0] if which == "one weights" else W
    batch = dmp.rollout(start, goal, dt=DT, weights=weights)
    assert batch.position.shape == (n, len(batch.t), 3)
    for i in range(n):
        one = dmp.rollout(start if start.ndim == 1 else start[i], goal if goal.ndim == 1 else goal[i], dt=DT,
                          weights=weights if weights.ndim == 2 else weights[i])
        for f in FIELDS:
            _close(getattr(batch, f)[i], getattr(one, f))


@settings(**_SETTINGS)
@given(start=_points, goal=_points, k=st.floats(0.5, 3.0), tau=st.floats(0.5, 2.0))
def test_scaling_tau_scales_time(dmp, start, goal, k, tau):
    a = dmp.rollout(start, goal, dt=DT, tau=tau, t_end=1.5 * tau)
    b = dmp.rollout(start, goal, dt=DT * k, tau=k * tau, t_end=1.5 * k * tau)
    assert a.t.shape == b.t.shape
    np.testing.assert_allclose(b.t, k * a.t, rtol=1e-12, atol=1e-12)
    _close(b.position, a.position)
    _close(k * b.velocity, a.velocity)
    _close(k * k * b.acceleration, a.acceleration, rel=1e-10)
