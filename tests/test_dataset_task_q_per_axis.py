"""``dataset --task NAME --q Q [Q ...]``: one value for every meta axis, or one per axis as the
Python call's ``q=(25, 5)``; the count checked against the task's axes, by the flag."""

import numpy as np
import pandas as pd
import pytest

from dmpmanifold import __version__
from dmpmanifold.cli import main
from dmpmanifold.data.tables import read_table, write_table
from dmpmanifold.tasks.strike import simulate_strike_dataset


def test_values_per_axis_make_the_python_calls_table_byte_for_byte(folder, capsys):
    assert main(["dataset", "--task", "strike", "--design", "factorial", "--q", "25", "5", "--out", "s.csv"]) == 0
    assert capsys.readouterr().out.strip() == "wrote 125 runs of task 'strike' (factorial, q 25 5) to s.csv"
    want = simulate_strike_dataset("factorial", q=(25, 5))  # docs/strike_task.md's Python call
    got, meta = read_table(folder / "s.csv")
    # 5 psi values over (-20, 20) deg are whole numbers: the CSV's text reads back as int64 there
    pd.testing.assert_frame_equal(got, want, check_exact=True, check_dtype=False)
    assert got["tau_s"].nunique() == 25 and got["psi_deg"].nunique() == 5  # in the task's axis order
    assert meta == {"task": "strike", "task_options": {}, "design": "factorial", "q": [25, 5], "n": 125,
                    "seed": None, "package_version": __version__}
    write_table(want, folder / "python.csv", meta)
    assert (folder / "s.csv").read_bytes() == (folder / "python.csv").read_bytes()
    # Parquet too: the same frame, the same record
    assert main(["dataset", "--task", "strike", "--design", "factorial", "--q", "25", "5", "--out", "s.parquet"]) == 0
    got, meta_pq = read_table(folder / "s.parquet")
    pd.testing.assert_frame_equal(got, want, check_exact=True)
    assert meta_pq == meta


def test_one_value_is_every_axis_as_before(folder, capsys):
    assert main(["dataset", "--task", "strike", "--design", "factorial", "--q", "4", "--out", "one.csv"]) == 0
    assert main(["dataset", "--task", "strike", "--design", "factorial", "--q", "4", "4", "--out", "two.csv"]) == 0
    one, meta_one = read_table(folder / "one.csv")
    two, meta_two = read_table(folder / "two.csv")
    np.testing.assert_array_equal(one.to_numpy(), two.to_numpy())
    assert meta_one["q"] == 4 and meta_two["q"] == [4, 4]  # each records what was typed


def _refused(argv, folder, capsys, monkeypatch):
    import dmpmanifold.tasks.strike as strike

    def no_run(*a, **k):
        raise AssertionError("the simulator ran: the check came after the work started")

    monkeypatch.setattr(strike, "simulate_strike_dataset", no_run)
    assert main(["dataset", *argv, "--out", "d.csv"]) == 2
    err = capsys.readouterr().err.strip()
    assert not (folder / "d.csv").exists()
    assert len(err.splitlines()) == 1, err
    return err.removeprefix("dmpmanifold dataset: error: ")


BAD = {
    "three-for-two": (["--task", "strike", "--design", "factorial", "--q", "25", "5", "3"],
                      "--q takes one value for every meta axis or one per axis, 2 for task 'strike' (tau_s, psi_deg); "
                      "got 3 (25 5 3)"),
    "below-two": (["--task", "strike", "--design", "factorial", "--q", "25", "1"],
                  "--q 25 1: values along psi_deg must be in 2 .. 1,000, got 1"),
    "above-the-axis-limit": (["--task", "strike", "--design", "factorial", "--q", "2", "2000"],
                             "--q 2 2000: values along psi_deg must be in 2 .. 1,000, got 2000"),
    "too-many-runs": (["--task", "throw_member", "--design", "factorial", "--q", "1000", "1000", "2"],
                      "--q 1000 1000 2 makes 1000 x 1000 x 2 = 2,000,000 runs of task 'throw_member', above the "
                      "limit of 1,000,000"),
    "the-throw": (["--design", "factorial", "--q", "3", "4"],
                  "--q takes one value for the throw (q^3 throws), got 2 (3 4); one value per meta axis is for "
                  "--task NAME"),
    "uniform": (["--task", "strike", "--design", "uniform", "--n", "5", "--seed", "1", "--q", "2", "3"],
                "--design uniform does not use --q: it takes --n, --seed"),
}


@pytest.mark.parametrize("argv, message", list(BAD.values()), ids=list(BAD))
def test_a_bad_count_or_value_is_refused_by_the_flag_naming_the_axes(folder, capsys, monkeypatch, argv, message):
    assert _refused(argv, folder, capsys, monkeypatch) == message
