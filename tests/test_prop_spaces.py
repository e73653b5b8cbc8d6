"""Units of a parameter space: a bounds check agrees with the conversion.

A value inside the box in the names' units is inside it in SI (the bounds times the factors,
as to_si maps them), a value inside in SI is inside in the names' units and one outside in
SI outside, and a bound converted to SI and back is the bound exactly. (The round trip of a
value to round-off is tests/test_core.py::test_space_si_round_trip.)
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmpmanifold.core import ParameterSpace, Task, Typical
from dmpmanifold.core.executor import execute_table

# a fixed order of examples: the same run on every machine
_SETTINGS = dict(max_examples=200, deadline=None, derandomize=True, database=None)

# no subnormal degrees: there the conversion keeps too few bits for "within an ulp"
_degrees = st.floats(-360.0, 360.0).map(lambda v: round(v, 12)) | st.integers(-180, 180).map(float) | st.integers(-720, 720).map(lambda k: k / 2)


@st.composite
def _boxes(draw):
    a, b = draw(_degrees), draw(_degrees)
    if a == b:
        b = a + 1.0
    lo, hi = min(a, b), max(a, b)
    return ParameterSpace({"phi_deg": [lo, hi], "d_m": [0.0, 1.0], "w_rad": [-1.0, 1.0]})


def _near(x):
    """x and its neighbours one and two ulps away."""
    return [x, np.nextafter(x, -np.inf), np.nextafter(x, np.inf),
            np.nextafter(np.nextafter(x, -np.inf), -np.inf), np.nextafter(np.nextafter(x, np.inf), np.inf)]


@settings(**_SETTINGS)
@given(space=_boxes(), x=_degrees)
def test_inside_in_one_unit_is_inside_in_the_other(space, x):
    lo_si, hi_si = space.low * space.factors, space.high * space.factors
    p = space["phi_deg"]
    # values in degrees near the bounds and x: inside in degrees -> inside in SI
    rows = np.array([[v, 0.5, 0.0] for v in [*_near(p.low), *_near(p.high), x]])
    inside = space.contains(rows)
    si = space.to_si(rows)
    in_si = np.all((si >= lo_si) & (si <= hi_si), axis=1)
    assert np.all(in_si[inside])
    # values in SI near the SI bounds and x's: inside in SI <-> inside in degrees
    si_rows = np.array([[v, 0.5, 0.0] for v in [*_near(lo_si[0]), *_near(hi_si[0]), x * math.pi / 180]])
    back = space.from_si(si_rows)
    assert (space.contains(back) == np.all((si_rows >= lo_si) & (si_rows <= hi_si), axis=1)).all()
    # and back within an ulp of the plain division
    assert np.all(np.abs(back - si_rows / space.factors) <= np.spacing(np.abs(si_rows / space.factors)))
    # a bound there and back is the bound
    assert space.from_si(space.to_si(np.array([space.low, space.high]))).tolist() == [space.low.tolist(),
                                                                                        space.high.tolist()]
    assert p.from_si(p.to_si(np.array([p.low, p.high]))).tolist() == [p.low, p.high]


@pytest.mark.parametrize("bound", [29.0, -30.0, 15.0, 30.0, -60.0, 120.0])
def test_a_degree_bound_comes_back_from_radians_as_itself(bound):
    # 29 deg came back as 29.000000000000004 (outside [.., 29]), -30 as -29.999999999999996
    for lo, hi in ((bound - 1.0, bound), (bound, bound + 1.0)):
        space = ParameterSpace({"phi_deg": [lo, hi]})
        assert space.from_si(space.to_si(np.array([[bound]]))).tolist() == [[bound]]
        assert space["phi_deg"].from_si(space["phi_deg"].to_si(bound)) == bound


def test_a_design_on_the_degree_bounds_runs_to_a_table_its_space_accepts():
    class EdgeTask(Task):
        name = "degree-edge-test"
        meta_space = ParameterSpace({"phi_deg": [-30.0, 29.0]})
        task_space = ParameterSpace({"d_m": [0.0, 5.0]})
        typical = Typical(np.linspace(0.0, 1.0, 11), np.column_stack([np.linspace(0, 0.6, 11), np.zeros(11)]),
                          ("x_m", "y_m"))

        def landmarks(self, meta_si):
            return self.typical.start, np.array([0.6, meta_si[0]])

        def forward(self, meta_si):
            return np.array([1.0 + meta_si[0]])

    task = EdgeTask()
    df = execute_table(task, np.array([[-30.0], [29.0], [0.0]]))
    assert df["phi_deg"].tolist() == [-30.0, 29.0, 0.0]
    task.meta_space.check(df, "table", bounds=True)  # refused: 29.000000000000004 outside [-30, 29]



class _DesignTask(Task):
    name = "degree-design-test"
    meta_space = ParameterSpace({"phi_deg": [-180.0, 180.0], "d_m": [0.0, 1.0]})
    task_space = ParameterSpace({"y_m": [-5.0, 5.0]})
    typical = Typical(np.linspace(0.0, 1.0, 11), np.column_stack([np.linspace(0, 0.6, 11), np.zeros(11)]),
                      ("x_m", "y_m"))

    def landmarks(self, meta_si):
        return self.typical.start, np.array([0.6, meta_si[0]])

    def forward(self, meta_si):
        return np.array([meta_si[0] + meta_si[1]])


@settings(**_SETTINGS)
@given(rows=st.lists(st.tuples(_degrees.filter(lambda v: -180 <= v <= 180), st.floats(0.0, 1.0)),
                     min_size=1, max_size=5))
def test_execute_table_writes_the_designs_own_values(rows):
    df = execute_table(_DesignTask(), np.array(rows))
    assert df[["phi_deg", "d_m"]].to_numpy().tolist() == [list(r) for r in rows]


def test_execute_table_keeps_15_degrees():
    # the meta columns came back from SI: 15 deg was written as 14.999999999999998
    df = execute_table(_DesignTask(), np.array([[15.0, 0.5], [120.0, 0.5]]))
    assert df["phi_deg"].tolist() == [15.0, 120.0]
