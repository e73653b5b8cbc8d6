"""A value is labelled in the unit it is in: SI values under SI names (``heading_rad``), table
values under the table's (``heading_deg``).

The NaN refusal of meta rows used to label SI values with the table's names, so a user read
``heading_deg=0.5`` for a heading of 0.5 rad (28.6 deg).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from dmpmanifold.core.executor import execute_table
from dmpmanifold.core.spaces import UNITS, ParameterSpace
from dmpmanifold.core.task import Task, Typical
from dmpmanifold.errors import ValidationError


class _Heading(Task):
    """A planar reach: meta (reach, heading) in metres and degrees, task the distance."""

    name = "toy-heading"
    meta_space = ParameterSpace({"reach_m": [0.1, 1.0], "heading_deg": [-90.0, 90.0]})
    task_space = ParameterSpace({"d_m": [0.1, 1.0]})
    typical = Typical(np.linspace(0.0, 1.0, 11), np.column_stack([np.linspace(0, 1, 11), np.zeros(11)]), ("x_m", "y_m"))

    def landmarks(self, meta_si):
        reach, heading = meta_si
        return self.typical.start, np.array([reach * np.cos(heading), reach * np.sin(heading)])

    def forward(self, meta_si):
        return np.array([float(meta_si[0])])


def test_si_names_replace_only_a_suffix_that_is_not_si():
    space = ParameterSpace({"R_m": [0, 1], "beta_deg": [-5, 5], "phi_rad": [0, 1], "t_s": [0, 1],
                            "v_mps": [0, 1], "k_nd": [0, 1], "deg_deg": [0, 1]})
    assert space.si_names == ("R_m", "beta_rad", "phi_rad", "t_s", "v_mps", "k_nd", "deg_rad")
    # every unit whose factor is not 1 has an SI suffix, so no SI value keeps a non-SI name
    assert all(u.si_suffix for u in UNITS.values() if u.to_si_factor != 1.0)


def test_nonfinite_si_row_is_labelled_with_si_names():
    meta_si = np.array([[0.5, 0.2], [0.5, np.nan]])
    with pytest.raises(ValidationError, match=r"^task 'toy-heading': meta_si row 1 holds NaN or infinity "
                                              r"\(reach_m=0\.5, heading_rad=nan\)"):
        _Heading().outcomes(meta_si)


def test_nonfinite_table_row_is_labelled_with_the_tables_names():
    # a guard: execute_table checks the table before converting it, and must keep its names
    table = pd.DataFrame({"reach_m": [0.5, np.inf], "heading_deg": [10.0, 20.0]})
    with pytest.raises(ValidationError, match=r"^task 'toy-heading': meta row 1 holds NaN or infinity "
                                              r"\(reach_m=inf, heading_deg=20\.0\)"):
        execute_table(_Heading(), table)


@pytest.mark.parametrize("bad, what", [([[True, 10.0]], "a bool"), ([["0.5", 10.0]], "strings"), ([[1 + 2j, 1.0]], "complex")])
def test_to_si_and_contains_refuse_what_is_not_a_real_number(bad, what):
    """np.asarray(values, float) made True 1.0 and "0.5" 0.5 in ParameterSpace.to_si / contains /
    from_si and in each Parameter's to_si / from_si / contains."""
    space = ParameterSpace({"d_m": (0.5, 2.0), "phi_deg": (-30.0, 30.0)})
    for convert in (space.to_si, space.contains, space.from_si, space.parameters[1].to_si,
                    space.parameters[1].contains, space.parameters[1].from_si):
        with pytest.raises(ValidationError, match=what):
            convert(bad)
    # real numbers as before: lists, ints, NaN (a missing outcome), and float arrays as given
    np.testing.assert_array_equal(space.to_si([1.0, 10]), [[1.0, np.deg2rad(10.0)]])
    np.testing.assert_array_equal(space.contains([[1.0, 10.0], [3.0, 0.0], [np.nan, 0.0]]), [True, False, False])
    assert space.parameters[1].to_si(10) == np.deg2rad(10.0)
    np.testing.assert_array_equal(space.from_si([[1.0, np.deg2rad(10.0)], [np.nan, 0]]), [[1.0, 10.0], [np.nan, 0.0]])
