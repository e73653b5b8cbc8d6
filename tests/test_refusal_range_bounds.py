"""A refusal's printed range bounds lie inside the range, so a bound typed back is not refused
for the range.

The reason "d_m = 3 is outside the learned range [0.990502, 1.83122]" printed the strike's
top, 1.831216..., to nearest in 6 digits: 1.83122 is above it, and a user who typed the
range's end was refused. Each test refuses targets beyond each end of each task parameter's
range (far, and just past it by a few slacks), parses the printed bounds, checks them against
the true range and plans them.
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest

from conftest import Reach1D
from dmpmanifold.core import TaskAdapter, TaskMap
from dmpmanifold.core.executor import execute_table
from dmpmanifold.core.support import range_texts
from dmpmanifold.errors import OutOfManifoldError
from dmpmanifold.tasks.strike import StrikeTask, simulate_strike_dataset
from dmpmanifold.tasks.throw.adaptation.adapter import Adapter
from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.tasks.throw.map import TaskMetaMap

NUMBER = r"[-+]?[0-9.]+(?:e[-+]?[0-9]+)?"




def _offsets(sup, j: int, far: float = 2.0) -> list[float]:
    """Distances past an end of input ``j``'s range: a few slacks (where the nearest digits
    of the bound read outside it), a little, ``far`` spans."""
    span = float(sup.high[j] - sup.low[j])
    return [3 * sup.slack * span, 10 * sup.slack * span, 1e-3 * span, 0.05 * span, far * span]


def _core_adapters():
    out = {}
    for name, data in [("strike factorial", simulate_strike_dataset("factorial", q=8)),
                       ("strike uniform 1", simulate_strike_dataset("uniform", n=60, seed=1)),
                       ("strike uniform 5", simulate_strike_dataset("uniform", n=40, seed=5))]:
        out[name] = TaskAdapter(TaskMap(StrikeTask(), "kernel").fit(data))
    rng = np.random.default_rng(3)
    for k in range(4):
        goals = np.concatenate([[0.2 + 0.1 * rng.random(), 0.9 + 0.1 * rng.random()], rng.uniform(0.2, 1.0, 7)])
        table = execute_table(Reach1D(), pd.DataFrame({"goal_x_m": goals}))
        out[f"reach 1-D {k}"] = TaskAdapter(TaskMap(Reach1D()).fit(table))
    return out


@pytest.fixture(scope="module")
def core_adapters():
    return _core_adapters()


def test_the_printed_learned_range_lies_inside_the_range_and_its_ends_plan(core_adapters):
    checked = 0
    for name, adapter in core_adapters.items():
        sup, names = adapter.support, adapter.task.task_space.names
        middle = (sup.low + sup.high) / 2
        for j, n in enumerate(names):
            lo, hi = float(sup.low[j]), float(sup.high[j])
            for past in _offsets(sup, j):
                for v in (lo - past, hi + past):
                    x = middle.copy()
                    x[j] = v
                    with pytest.raises(OutOfManifoldError) as info:
                        adapter.plan(dict(zip(names, x.tolist())))
                    m = re.search(rf"{n} = ({NUMBER}) is outside the learned range \[({NUMBER}), ({NUMBER})\]",
                                  info.value.reason)
                    assert m, (name, info.value.reason)
                    shown, lo_t, hi_t = m.groups()
                    # the bug: the top 1.831216... printed as 1.83122
                    assert lo <= float(lo_t) <= float(hi_t) <= hi, (name, info.value.reason)
                    assert shown not in (lo_t, hi_t)
                    assert (float(shown) < float(lo_t)) if v < lo else (float(shown) > float(hi_t))
                    for end in (lo_t, hi_t):  # typed back, the range's end is not refused for the range
                        typed = middle.copy()
                        typed[j] = float(end)
                        try:
                            adapter.plan(dict(zip(names, typed.tolist())))
                        except OutOfManifoldError as exc:
                            assert "learned range" not in exc.reason, (name, end, exc.reason)
                    checked += 1
    assert checked == 7 * 2 * 5 + 3 * 2 * 5 * 1  # every refusal parsed: 3 strikes x 2 inputs, 4 reaches x 1


@pytest.fixture(scope="module")
def throw_adapters():
    out = {}
    for name, (design, kw) in {"factorial": ("factorial", {"q": 5}), "uniform": ("uniform", {"n": 80, "seed": 2})}.items():
        train, meta = simulate_dataset(design, "ballistic", **kw)
        out[name] = Adapter(TaskMetaMap("kernel").fit(train, info={"data_metadata": meta}))
    return out


def test_the_printed_training_range_of_a_throw_lies_inside_the_range_and_its_ends_plan(throw_adapters):
    checked = 0
    for name, adapter in throw_adapters.items():
        sup = adapter.support
        middle = (sup.low + sup.high) / 2
        for j, n in enumerate(sup.names):
            lo, hi = float(sup.low[j]), float(sup.high[j])
            for past in _offsets(sup, j, far=0.1):  # r_m and h_m stay positive
                for v in (lo - past, hi + past):
                    x = middle.copy()
                    x[j] = v
                    r, alpha_deg, h = x.tolist()
                    with pytest.raises(OutOfManifoldError) as info:
                        adapter.plan(r, np.deg2rad(alpha_deg), h)
                    m = re.search(rf"{n} ({NUMBER}) outside \[({NUMBER}), ({NUMBER})\]", info.value.reason)
                    assert m, (name, info.value.reason)
                    shown, lo_t, hi_t = m.groups()
                    assert lo <= float(lo_t) <= float(hi_t) <= hi, (name, info.value.reason)
                    assert shown not in (lo_t, hi_t)
                    for end in (lo_t, hi_t):
                        typed = middle.copy()
                        typed[j] = float(end)
                        r, alpha_deg, h = typed.tolist()
                        try:
                            adapter.plan(r, np.deg2rad(alpha_deg), h)
                        except OutOfManifoldError as exc:
                            assert "training range" not in exc.reason, (name, end, exc.reason)
                    checked += 1
    assert checked == 2 * 3 * 5 * 2


@pytest.mark.parametrize("digits", [4, 6])
def test_range_texts_bounds_read_back_inside_for_random_ranges(digits):
    rng = np.random.default_rng(11)
    for _ in range(3000):
        scale = 10.0 ** rng.integers(-6, 7)
        lo = float(rng.normal() * scale)
        hi = lo + float(rng.random() * scale * 10.0 ** rng.integers(-9, 1)) + 5e-16 * abs(lo) + 1e-300
        value = float(hi + rng.random() * (hi - lo)) if rng.random() < 0.5 else float(lo - rng.random() * (hi - lo))
        if not lo < hi or value in (lo, hi):
            continue
        v, lo_t, hi_t = range_texts(value, lo, hi, digits=digits)
        assert lo <= float(lo_t) <= float(hi_t) <= hi, (value, lo, hi, v, lo_t, hi_t)
        assert v not in (lo_t, hi_t)
        assert (float(v) > float(hi_t)) if value > hi else (float(v) < float(lo_t))


def test_the_reported_strike_range_prints_its_top_rounded_down(core_adapters):
    adapter = core_adapters["strike factorial"]
    with pytest.raises(OutOfManifoldError) as info:
        adapter.plan(d_m=3.0, phi_deg=0.0)
    # the top is 1.831216...: 1.83122 (the old text) lies above it
    assert float(adapter.support.high[0]) < 1.83122
    assert "d_m = 3 is outside the learned range [0.990502, 1.83121]" in info.value.reason
