"""The adapter's "outside the meta-parameter box" refusal prints the endpoint with the digits
that show it outside: a GP's plan 3.5e-9 m below R 0.5 read "R 0.5000 m ... lies outside"."""

from __future__ import annotations

import numpy as np
import pytest

from dmpmanifold.errors import OutOfManifoldError
from dmpmanifold.tasks.throw.adaptation.adapter import Adapter
from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.tasks.throw.map import TaskMetaMap


@pytest.fixture(scope="module")
def fitted():
    train, _ = simulate_dataset("factorial", "ballistic", q=3)
    return TaskMetaMap("linear").fit(train), train.iloc[13]


def _refusal(fitted, monkeypatch, R=None, beta_deg=None, h=None):
    model, row = fitted
    answer = model.endpoint_of

    def endpoint_of(X, y):
        R0, beta0, h0 = answer(X, y)
        return (R0 if R is None else np.full_like(R0, R), beta0 if beta_deg is None else np.full_like(beta0, np.deg2rad(beta_deg)),
                h0 if h is None else np.full_like(h0, h))

    monkeypatch.setattr(model, "endpoint_of", endpoint_of)
    with pytest.raises(OutOfManifoldError) as info:
        Adapter(model).plan_many([row.r_m], [np.deg2rad(row.alpha_deg)], [row.h_m])
    return str(info.value)


def test_a_radius_nanometres_below_the_box_reads_outside(fitted, monkeypatch):
    msg = _refusal(fitted, monkeypatch, R=0.5 - 3.5e-9)
    assert "the map's endpoint (R 0.499999996 m, beta " in msg and "lies outside the meta-parameter box" in msg, msg
    assert "R 0.5000 m" not in msg


def test_a_height_and_an_angle_just_beyond_read_outside(fitted, monkeypatch):
    msg = _refusal(fitted, monkeypatch, h=1.4 + 2e-9)
    assert ", h 1.400000002 m) lies outside the meta-parameter box" in msg, msg
    msg = _refusal(fitted, monkeypatch, beta_deg=45 + 3e-7)
    assert ", beta 45.0000003 deg, h " in msg, msg


def test_an_endpoint_clearly_outside_keeps_its_short_form(fitted, monkeypatch):
    msg = _refusal(fitted, monkeypatch, R=0.75)
    assert "the map's endpoint (R 0.7500 m, beta " in msg, msg
