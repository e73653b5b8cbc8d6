"""Data-set files: write_table -> read_table gives back the table and its metadata record.

Properties over random tables (CSV and Parquet): every float value exactly (whole numbers,
huge and tiny magnitudes, subnormals), text columns as written (a '#' in a cell or a name
included: the CSV reader takes '#' for a comment), and the metadata record equal to the one
written. Both formats keep every bit and the float64 dtype: the CSV writes each float as its
shortest repr that reads back exactly (-0.0 as "-0.0", a whole 3.0 as "3.0"). Text cells that
pandas reads as missing by default ("", "NA", "nan", ...) come back as written.
"""

import json

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dmpmanifold.data.tables import read_table, write_table

# a fixed order of examples: the same run on every machine
_SETTINGS = dict(max_examples=40, deadline=None, derandomize=True, database=None,
                 suppress_health_check=[HealthCheck.function_scoped_fixture])

_floats = st.one_of(
    st.floats(-50.0, 50.0, allow_nan=False),
    st.sampled_from([-0.0, 0.0, 1.0, -2.0, 3.0, 1e-300, -5e-324, 2.2250738585072014e-308, 0.1, 1 / 3]),
    st.integers(-50, 50).map(float),
)
_names = st.from_regex(r"[a-z][a-z0-9]{0,5}_(m|deg|s|nd)", fullmatch=True)
# text without what reads as a number ("1", "inf"): a CSV keeps no type, so that is a number
_text = st.text(st.characters(codec="utf-8", exclude_categories=("Cs", "Cc")), min_size=1, max_size=6).filter(
    lambda s: s.strip() == s and not _is_number(s))
# what pandas reads as missing by default, and an empty cell
_missing_words = st.sampled_from(["", "NA", "nan", "NaN", "N/A", "null", "None", "<NA>", "-nan", "#N/A"])
_meta_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=6),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner, max_size=3),
    max_leaves=8,
)


def _is_number(s):
    try:
        float(s)
    except ValueError:
        return False
    return True


@st.composite
def _tables(draw):
    names = draw(st.lists(_names, min_size=1, max_size=4, unique=True))
    n = draw(st.integers(1, 6))
    df = pd.DataFrame({name: draw(st.lists(_floats, min_size=n, max_size=n)) for name in names}, dtype=np.float64)
    if draw(st.booleans()):
        # at least one real text cell: a column of empty cells only is a column of nothing
        notes = draw(st.lists(_text | _missing_words | st.sampled_from(["a # b", "#", "x#"]), min_size=n, max_size=n))
        if not any(notes):
            notes[0] = "x"
        df["note"] = notes
    return df


def _same_floats(a, b):
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and a.view(np.int64).tolist() == b.view(np.int64).tolist()


@settings(**_SETTINGS)
@given(df=_tables(), meta=st.dictionaries(st.text(max_size=5), _meta_values, max_size=4),
       suffix=st.sampled_from([".csv", ".parquet"]))
def test_write_then_read_gives_the_table_and_its_metadata(tmp_path, df, meta, suffix):
    path = tmp_path / ("t" + suffix)
    write_table(df, path, meta)
    got, got_meta = read_table(path, [c for c in df.columns if c != "note"])
    assert list(got.columns) == list(df.columns)
    assert got_meta == json.loads(json.dumps(meta))
    for col in df.columns:
        if col == "note":
            assert got[col].tolist() == df[col].tolist()
        else:
            assert got[col].dtype == np.float64, col
            assert _same_floats(got[col], df[col]), (col, got[col].tolist(), df[col].tolist())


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
