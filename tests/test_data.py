"""Data-set designs and validated files."""


import numpy as np
import pandas as pd
import pytest

from dmpmanifold.tasks.throw.designs import factorial, make_design, robot, robot_test, uniform
from dmpmanifold.tasks.throw.columns import PARAMETER_COLUMNS, POSITIVE_COLUMNS
from dmpmanifold.data.tables import read_table, write_table
from dmpmanifold.errors import ValidationError


def test_factorial_spans_the_box_with_q_cubed_tuples():
    R, beta, h = factorial(5)
    assert R.shape == beta.shape == h.shape == (125,)
    assert sorted(set(np.round(R, 12))) == pytest.approx(np.linspace(0.5, 0.7, 5))
    assert np.rad2deg(beta).min() == pytest.approx(-45) and np.rad2deg(beta).max() == pytest.approx(45)
    assert len({(a, b, c) for a, b, c in zip(R, beta, h)}) == 125


def test_uniform_is_reproducible_and_inside_the_box():
    a = uniform(1000, seed=3)
    b = uniform(1000, seed=3)
    c = uniform(1000, seed=4)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])
    R, beta, h = a
    assert R.min() >= 0.5 and R.max() <= 0.7 and h.min() >= 0.4 and h.max() <= 1.4
    assert np.abs(np.rad2deg(beta)).max() <= 45


def test_robot_design_is_the_papers_45_tuples():
    R, beta, h = robot()
    assert len(R) == 45
    assert set(np.round(h, 9)) == {0.4, 0.9, 1.4}
    assert set(np.round(R, 9)) == {0.5, 0.6, 0.7}
    assert set(np.round(np.rad2deg(beta), 9)) == {-10.0, -5.0, 0.0, 5.0, 10.0}
    Rt, bt, ht = robot_test()
    assert len(Rt) == 12 and np.abs(np.rad2deg(bt)).max() <= 10


def test_design_dispatch_names_missing_arguments():
    with pytest.raises(ValidationError, match="needs q"):
        make_design("factorial")
    with pytest.raises(ValidationError, match="seed"):
        make_design("uniform", n=10)
    with pytest.raises(ValidationError, match="design must be one of"):
        make_design("latin")


@pytest.mark.parametrize("design, kwargs, unused", [
    ("robot", {"seed": 3}, "seed"), ("uniform", {"q": 5, "n": 3, "seed": 1}, "q"),
    ("factorial", {"q": 2, "seed": 7}, "seed"), ("robot_test", {"n": 4}, "n"),
])
def test_an_argument_the_design_does_not_use_is_refused(design, kwargs, unused):
    # ignored, it would be recorded in the data file's metadata as if it had drawn the data
    with pytest.raises(ValidationError, match=f"design '{design}' does not use {unused}"):
        make_design(design, **kwargs)


def test_the_robot_test_set_records_the_seed_it_was_drawn_with():
    from dmpmanifold.tasks.throw.dataset import simulate_dataset

    df, meta = simulate_dataset("robot_test", "ballistic")
    again, meta12 = simulate_dataset("robot_test", "ballistic", seed=12)
    assert meta["seed"] == meta12["seed"] == 12 and df.equals(again)


def _table(n=5):
    rng = np.random.default_rng(0)
    return pd.DataFrame({
        "R_m": rng.uniform(0.5, 0.7, n), "beta_deg": rng.uniform(-45, 45, n), "h_m": rng.uniform(0.4, 1.4, n),
        "r_m": rng.uniform(0.6, 1.5, n), "alpha_deg": rng.uniform(-60, 60, n),
    })


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_round_trip_keeps_values_and_metadata(tmp_path, suffix):
    df = _table()
    path = write_table(df, tmp_path / f"d{suffix}", {"flight": "ballistic", "seed": 1})
    back, meta = read_table(path, PARAMETER_COLUMNS, POSITIVE_COLUMNS)
    pd.testing.assert_frame_equal(back, df)
    assert meta == {"flight": "ballistic", "seed": 1}


def test_missing_column_and_wrong_unit_are_named(tmp_path):
    df = _table().rename(columns={"beta_deg": "beta_rad"})
    path = write_table(df, tmp_path / "d.csv")
    with pytest.raises(ValidationError, match="beta_deg expected but found beta_rad"):
        read_table(path, PARAMETER_COLUMNS, POSITIVE_COLUMNS)


def test_nan_is_refused_with_its_row(tmp_path):
    df = _table()
    df.loc[3, "r_m"] = np.nan
    path = write_table(df, tmp_path / "d.csv")
    with pytest.raises(ValidationError, match=r"r_m .* at data row 4 \(the 4th after the header\)"):
        read_table(path, PARAMETER_COLUMNS, POSITIVE_COLUMNS)


def test_millimetres_in_a_metre_column_are_refused(tmp_path):
    df = _table()
    df["R_m"] *= 1000
    path = write_table(df, tmp_path / "d.csv")
    with pytest.raises(ValidationError, match="R_m .* another unit"):
        read_table(path, PARAMETER_COLUMNS, POSITIVE_COLUMNS)


def test_a_users_plain_csv_without_metadata_is_accepted(tmp_path):
    path = tmp_path / "measured.csv"
    _table().to_csv(path, index=False)
    df, meta = read_table(path, PARAMETER_COLUMNS, POSITIVE_COLUMNS)
    assert len(df) == 5 and meta == {}


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_a_header_naming_a_column_twice_is_refused_as_written(tmp_path, suffix):
    # pandas renames the second d_m of a CSV d_m.1 and the later error named that; pyarrow's
    # reader failed on a Parquet file in a multi-line message of its own
    df = _table()
    df.insert(len(df.columns), "R_m", df["R_m"], allow_duplicates=True)
    path = tmp_path / f"d{suffix}"
    if suffix == ".csv":
        df.to_csv(path, index=False)
    else:
        import pyarrow as pa
        import pyarrow.parquet as pq

        pq.write_table(pa.Table.from_arrays([pa.array(df.iloc[:, i]) for i in range(df.shape[1])],
                                            names=list(df.columns)), path)
    with pytest.raises(ValidationError) as exc:
        read_table(path, PARAMETER_COLUMNS, POSITIVE_COLUMNS)
    assert str(exc.value) == (f"{path}: column R_m appears 2 times in the header (positions 1 and "
                              f"{df.shape[1]}); name each column once")


def test_a_column_pandas_would_name_like_a_renamed_one_is_kept(tmp_path):
    # d_m.1 written by the user (beside d_m) is a name of its own, not a repeated d_m
    path = tmp_path / "d.csv"
    _table().assign(**{"R_m.1": 1.0}).to_csv(path, index=False)
    df, _ = read_table(path, PARAMETER_COLUMNS, POSITIVE_COLUMNS)
    assert "R_m.1" in df.columns and len(df) == 5


def test_corrupt_parquet_is_a_clear_error(tmp_path):
    path = tmp_path / "d.parquet"
    path.write_bytes(b"PAR1 this is not parquet")
    with pytest.raises(ValidationError, match="cannot be read"):
        read_table(path, PARAMETER_COLUMNS, POSITIVE_COLUMNS)


def test_write_refuses_unknown_extension(tmp_path):
    with pytest.raises(ValidationError, match=".csv or .parquet"):
        write_table(_table(), tmp_path / "d.xlsx")
    assert not list(tmp_path.iterdir())
