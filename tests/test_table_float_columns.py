"""``read_table`` gives a data set's quantities as float64 from CSV and Parquet alike: a CSV
column of whole numbers (``--q 25 5``: psi_deg -30, -15, 0, 15, 30) was parsed as int64 where the
Parquet file of the same table kept float64."""

import numpy as np
import pandas as pd
import pytest

from dmpmanifold.cli import main
from dmpmanifold.data.tables import read_table, write_table
from dmpmanifold.tasks.strike import StrikeTask, simulate_strike_dataset


def test_a_strike_data_set_reads_back_the_same_from_csv_and_parquet(tmp_path, capsys):
    pytest.importorskip("pyarrow")
    base = ["dataset", "--task", "strike", "--design", "factorial", "--q", "25", "5"]
    for name in ("s.csv", "s.parquet"):
        assert main([*base, "--out", str(tmp_path / name)]) == 0, capsys.readouterr().err
    csv, csv_meta = read_table(tmp_path / "s.csv")
    pq, pq_meta = read_table(tmp_path / "s.parquet")
    task = StrikeTask()
    for col in (*task.meta_space.names, *task.task_space.names):
        assert csv[col].dtype == np.float64, (col, csv[col].dtype)
        assert pq[col].dtype == np.float64, (col, pq[col].dtype)
    pd.testing.assert_frame_equal(csv, pq, check_exact=True)
    pd.testing.assert_frame_equal(csv, simulate_strike_dataset("factorial", q=(25, 5)), check_exact=True)
    assert csv_meta == pq_meta
    assert sorted(set(csv["psi_deg"])) == [-30.0, -15.0, 0.0, 15.0, 30.0]
    assert len(csv[csv.psi_deg == -30]) == 25


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_integer_quantities_are_floats_and_columns_without_a_unit_are_left(tmp_path, suffix):
    pytest.importorskip("pyarrow")
    df = pd.DataFrame({"goal_x_m": [1, 2, 3], "hits_nd": [0, 4, 2], "speed_mps": [1.5, 2.0, 2.5],
                       "run": [7, 8, 9], "member": ["a", "b", "c"]})
    path = write_table(df, tmp_path / f"t{suffix}")
    got, _ = read_table(path, required=("goal_x_m", "hits_nd"))
    assert got["goal_x_m"].dtype == np.float64 and got["goal_x_m"].tolist() == [1.0, 2.0, 3.0]
    assert got["hits_nd"].dtype == np.float64 and got["hits_nd"].tolist() == [0.0, 4.0, 2.0]
    assert got["speed_mps"].dtype == np.float64
    # not a quantity by its name: read as written
    assert got["run"].dtype == np.int64 and got["run"].tolist() == [7, 8, 9]
    assert got["member"].tolist() == ["a", "b", "c"]


def test_booleans_in_a_unit_column_are_still_refused(tmp_path):
    from dmpmanifold.errors import ValidationError

    path = write_table(pd.DataFrame({"x_m": [True, False]}), tmp_path / "b.csv")
    with pytest.raises(ValidationError, match="booleans"):
        read_table(path, required=("x_m",))


def test_the_tables_unit_suffixes_are_the_spaces_units():
    # data.tables spells the suffixes itself (core imports it): a unit added to core.spaces
    # must be added there too, or its integer columns would read back as integers from a CSV
    from dmpmanifold.core.spaces import UNITS
    from dmpmanifold.data.tables import UNIT_SUFFIXES

    assert set(UNIT_SUFFIXES) == set(UNITS)
