"""A plan on the meta box's edge to round-off is not a plan outside it: the count of clipped
plans (``evaluate``'s ``n_plans_outside_box``, ``bench_maps.py``'s "clipped") counted k-NN
means of edge endpoints that came out an ulp beyond the bound, so it changed with the BLAS."""

from __future__ import annotations

import numpy as np
import pytest

from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.tasks.throw.evaluation import pointwise_errors, task_errors
from dmpmanifold.tasks.throw.map import TaskMetaMap


@pytest.fixture(scope="module")
def fitted():
    train, _ = simulate_dataset("factorial", "ballistic", q=3)
    return TaskMetaMap("knn").fit(train), train


def test_an_endpoint_an_ulp_beyond_the_box_is_not_counted_as_clipped(fitted, monkeypatch):
    model, train = fitted
    rows = train.iloc[:5].reset_index(drop=True)
    R = np.array([np.nextafter(0.7, 1.0), 0.7 + 1e-6, 0.6, np.nextafter(0.5, 0.0), 0.6])
    beta_deg = np.array([0.0, 0.0, np.nextafter(45.0, 90.0), 0.0, -45.0 - 1e-6])
    h = np.array([0.9, 0.9, 0.9, np.nextafter(1.4, 2.0), 0.9])
    inside = np.ones(5, bool)
    monkeypatch.setattr(model, "predict_meta", lambda r, a, h_in=None: (R, np.deg2rad(beta_deg), h, inside))
    pts = pointwise_errors(model, rows, "ballistic")
    # an ulp beyond R 0.7, beta 45 deg (after the degree conversion), R 0.5 and h 1.4: on the edge;
    # a micrometre or a microdegree beyond: outside
    assert pts["outside_box"].tolist() == [False, True, False, False, True]
    assert task_errors(model, rows, "ballistic")["n_plans_outside_box"] == 2
