"""The throw Adapter: plan() decides and plans as plan_many() for targets at the data's edges.

Targets drawn at, an ulp, 1e-12, 1e-9 and 1e-6 off the training targets' bounds (where the
support and box checks are decided within round-off), and inside: each is refused by plan()
exactly when plan_many() flags it, alone or in a batch of all, and an accepted plan equals
plan_many()'s to round-off. (tests/test_adapter_scalar.py holds the training targets and
hand-picked bounds.)
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dmpmanifold.tasks.throw.adaptation.adapter import Adapter
from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.tasks.throw.map import TaskMetaMap

# a fixed order of examples: the same run on every machine
_SETTINGS = dict(max_examples=30, deadline=None, derandomize=True, database=None,
                 suppress_health_check=[HealthCheck.too_slow])


@pytest.fixture(scope="module")
def adapter():
    train, meta = simulate_dataset("factorial", "ballistic", q=4)
    return Adapter(TaskMetaMap("kernel").fit(train, info={"data_metadata": meta}))


_offsets = st.sampled_from(["ulp", 1e-12, 1e-9, 1e-6, 0.0])


@st.composite
def _coordinate(draw, lo, hi):
    where = draw(st.sampled_from(["low", "high", "inside"]))
    if where == "inside":
        return draw(st.floats(lo, hi))
    edge = lo if where == "low" else hi
    off, sign = draw(_offsets), draw(st.sampled_from([-1.0, 1.0]))
    if off == "ulp":
        return float(np.nextafter(edge, sign * np.inf))
    return edge + sign * off * max(1.0, abs(edge))


@settings(**_SETTINGS)
@given(data=st.data(), n=st.integers(1, 4))
def test_plan_refuses_and_plans_as_plan_many_at_the_edges(adapter, data, n):
    X = adapter.support.inputs  # (n_train, 3): r_m, alpha_deg, h_m
    lo, hi = X.min(axis=0), X.max(axis=0)
    T = np.array([[data.draw(_coordinate(lo[j], hi[j])) for j in range(3)] for _ in range(n)])
    r, a, h = T[:, 0], np.deg2rad(T[:, 1]), T[:, 2]
    batch = adapter.plan_many(r, a, h, on_refusal="flag")
    for i in range(n):
        alone = adapter.plan_many(r[i:i + 1], a[i:i + 1], h[i:i + 1], on_refusal="flag")
        assert bool(alone.refused[0]) == bool(batch.refused[i]), T[i]
        if batch.refused[i]:
            with pytest.raises(ValueError):  # ValidationError or OutOfManifoldError
                adapter.plan(float(r[i]), float(a[i]), float(h[i]))
            continue
        p = adapter.plan(float(r[i]), float(a[i]), float(h[i]))
        assert p.R_m == pytest.approx(batch.R_m[i], rel=1e-12, abs=1e-12)
        assert p.beta_rad == pytest.approx(batch.beta_rad[i], rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(p.weights, batch.weights[i], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(p.predicted_landing_m, batch.predicted_landing_m[i], rtol=1e-12, atol=1e-12)
