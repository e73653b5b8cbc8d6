"""``execute_table`` keeps the design's own values in the meta columns: an executor's data set
is filtered and joined on the design as the forward model's is (degrees went through radians
and came back 1 ulp off: psi_deg -29.999999999999996 for -30)."""

import numpy as np
import pandas as pd
import pytest

from dmpmanifold.core.executor import ForwardExecutor, execute_table
from dmpmanifold.tasks.strike import StrikeTask, simulate_strike_dataset, strike_design


@pytest.fixture(scope="module")
def task():
    return StrikeTask()


def test_the_meta_columns_are_the_designs_numbers(task):
    design = strike_design(task, "factorial", q=(25, 5))  # psi_deg -30, -15, 0, 15, 30
    df = execute_table(task, design, ForwardExecutor())
    np.testing.assert_array_equal(df[["tau_s", "psi_deg"]].to_numpy(), design)
    assert (df.psi_deg == -30).sum() == 25 and (df.psi_deg == 15).sum() == 25
    # and the same meta columns as the forward model's own simulator, bit for bit
    forward = simulate_strike_dataset("factorial", q=(25, 5))
    pd.testing.assert_frame_equal(df[["tau_s", "psi_deg"]], forward[["tau_s", "psi_deg"]], check_exact=True)
    pd.testing.assert_frame_equal(df, forward, check_exact=False, rtol=0, atol=1e-12)


def test_a_design_given_as_a_frame_joins_back_on_its_values(task):
    design = pd.DataFrame({"tau_s": [0.5, 0.8, 1.1], "psi_deg": [-30, 10, 30]})  # integers, as typed
    df = execute_table(task, design)
    assert df["psi_deg"].dtype == np.float64
    assert df["psi_deg"].tolist() == [-30.0, 10.0, 30.0]
    joined = design.merge(df, on=["tau_s", "psi_deg"])
    assert len(joined) == 3


def test_the_cells_table_holds_the_design_too(task):
    from dmpmanifold.tasks.strike import MujocoStrikeCell

    pytest.importorskip("mujoco")
    got = simulate_strike_dataset("factorial", q=2, executor=MujocoStrikeCell())  # 4 strikes
    want = strike_design(task, "factorial", q=2)
    np.testing.assert_array_equal(got[["tau_s", "psi_deg"]].to_numpy(), want)
    assert sorted(set(got.psi_deg)) == [-30.0, 30.0]
