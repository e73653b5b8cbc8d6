"""Data-set files: a '#' in a text cell or a column name survives write_table -> read_table
(the CSV reader takes '#' for a comment)."""

import pandas as pd
import pytest

from dmpmanifold.data.tables import read_table, write_table


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_a_hash_in_a_text_cell_keeps_the_rest_of_the_row(tmp_path, suffix):
    # the CSV read 'x # y' as 'x ' and the row's later columns as missing (NaN)
    df = pd.DataFrame({"a_m": [1.5, 2.5], "note": ["x # y", "z"], "b_m": [0.1, 0.2]})
    write_table(df, tmp_path / ("t" + suffix))
    got, _ = read_table(tmp_path / ("t" + suffix), ["a_m", "b_m"])
    assert got["note"].tolist() == ["x # y", "z"]
    assert got["b_m"].tolist() == [0.1, 0.2]


def test_a_hash_in_a_column_name_keeps_the_column(tmp_path):
    df = pd.DataFrame({"a_m": [1.5], "run #_nd": [3.0]})
    write_table(df, tmp_path / "t.csv")
    got, _ = read_table(tmp_path / "t.csv", ["a_m", "run #_nd"])
    assert list(got.columns) == ["a_m", "run #_nd"] and got["run #_nd"].tolist() == [3.0]
