"""A new user's pass over the throw's data and map commands (dataset, fit, evaluate): what
they tripped on, each one a command run in-process from a temporary folder."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from dmpmanifold.cli import main
from dmpmanifold.core.task_map import TaskMap
from dmpmanifold.data.tables import write_table
from dmpmanifold.tasks.throw.members import ThrowMember, library_dataset


@pytest.fixture(scope="module")
def lib_folder(tmp_path_factory):
    """A far_c0 library member fitted on ballistic throws, and test sets of two flights."""
    d = tmp_path_factory.mktemp("throw_qc")
    train, meta = library_dataset(("far_c0",), "ballistic", "factorial", q=4)
    write_table(train, d / "lib.csv", meta)
    for flight in ("ballistic", "attenuated"):
        test, meta = library_dataset(("far_c0",), flight, "uniform", n=40, seed=3)
        write_table(test, d / f"test_{flight}.csv", meta)
    return d


def _evaluate(capsys, *args):
    assert main(["evaluate", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_a_member_map_re_throws_with_the_test_files_flight_or_flight(lib_folder, capsys, monkeypatch):
    monkeypatch.chdir(lib_folder)
    assert main(["fit", "--data", "lib.csv", "--out", "lib_model"]) == 0
    capsys.readouterr()
    member = "lib_model/members/far_c0"
    test, _ = library_dataset(("far_c0",), "attenuated", "uniform", n=40, seed=3)
    own = _evaluate(capsys, "--model", member, "--data", "test_ballistic.csv")
    assert own["flight"] == "ballistic"
    # attenuated targets are re-thrown with attenuated flight, as a throw map's are (the
    # test file's); they were re-thrown ballistic, scoring the map against another world
    rec = _evaluate(capsys, "--model", member, "--data", "test_attenuated.csv")
    assert rec["flight"] == "attenuated" and rec["n"] == 40
    assert own["fitted_flight"] == rec["fitted_flight"] == "ballistic"  # the JSON says what the map was fitted on
    model = TaskMap.load(member)
    X = test[["r_m", "alpha_deg"]].to_numpy()
    P = model.predict(X)
    task = ThrowMember("far_c0", flight="attenuated")
    reached = np.array([task.forward([p[0], np.deg2rad(p[1]), p[2]]) for p in P])
    mae_r = np.mean(np.abs(reached[:, 0] - X[:, 0]))
    assert rec["task_errors"]["r_m"]["mae"] == pytest.approx(mae_r, rel=1e-9)
    # --flight chooses the re-throw (it was refused: "applies to throw models only")
    forced = _evaluate(capsys, "--model", member, "--data", "test_ballistic.csv", "--flight", "attenuated")
    assert forced["flight"] == "attenuated" and forced["meta_errors"] == own["meta_errors"]
    assert forced["task_errors"]["r_m"]["mae"] > 2 * own["task_errors"]["r_m"]["mae"]
    assert main(["evaluate", "--model", member, "--data", "test_attenuated.csv"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.endswith("re-thrown with attenuated flight (the map was fitted on ballistic throws)"), first
    assert main(["evaluate", "--model", member, "--data", "test_ballistic.csv", "--flight", "mujoco"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--flight mujoco is not an analytic flight model" in err, err


def test_fit_task_throw_takes_the_flight_of_its_data(tmp_path, capsys, monkeypatch):
    import dmpmanifold as dm

    monkeypatch.chdir(tmp_path)
    train, meta = dm.simulate_dataset("factorial", "attenuated", q=4)
    write_table(train, "att.csv", meta)
    # the task was built ballistic: its bounds refused the attenuated landings (r 1.89 m)
    assert main(["fit", "--task", "throw", "--data", "att.csv", "--out", "m"]) == 0, capsys.readouterr().err
    model = TaskMap.load("m")
    assert model.task.flight == "attenuated" and model.info_["data_metadata"]["flight"] == "attenuated"
    write_table(train, "cell.csv", {**meta, "flight": "mujoco"})
    capsys.readouterr()
    assert main(["fit", "--task", "throw", "--data", "cell.csv", "--out", "m2"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "cell.csv: flight 'mujoco' of the data is not an analytic model" in err, err


def test_a_member_map_refuses_single_throw_data_by_what_they_are(lib_folder, capsys, monkeypatch):
    import dmpmanifold as dm

    monkeypatch.chdir(lib_folder)
    if not (lib_folder / "lib_model").exists():
        assert main(["fit", "--data", "lib.csv", "--out", "lib_model"]) == 0
    single, meta = dm.simulate_dataset("uniform", "ballistic", n=60, seed=1)
    # rows the member's bounds hold: they were scored as if they were its throws
    single = single[(single["r_m"] > 0.75) & (single["r_m"] < 1.8)].reset_index(drop=True)
    write_table(single, "single.csv", meta)
    capsys.readouterr()
    assert main(["evaluate", "--model", "lib_model/members/far_c0", "--data", "single.csv"]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert captured.out == "" and "\n" not in err, err
    assert ("--data single.csv holds throws of another task (not of library member 'far_c0': no 'member' column)"
            in err), err
    assert "dataset --member far_c0" in err


def test_analyze_of_library_data_says_it_pools_members_and_analyses_one(lib_folder, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    both, meta = library_dataset(("far_c0", "near_l36"), "ballistic", "factorial", q=3)
    write_table(both, "two.csv", meta)
    assert main(["analyze", "--data", "two.csv", "--out", "pooled"]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert last == ("note: two.csv holds the throws of 2 library members (column 'member'), each a typical throw "
                    "of its own: analysed together; --member NAME analyses one (far_c0, near_l36)"), last
    assert main(["analyze", "--data", "two.csv", "--out", "one", "--member", "near_l36", "--json"]) == 0
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert summary["n_samples"] == 27 and "note:" not in captured.err
    own = both[both["member"] == "near_l36"].drop(columns="member")
    write_table(own, "own.csv", meta)
    assert main(["analyze", "--data", "own.csv", "--out", "own", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["pca"]["explained_variance_ratio"] == summary["pca"]["explained_variance_ratio"]
    assert main(["analyze", "--data", "two.csv", "--out", "x", "--member", "far_l57"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--member 'far_l57': two.csv has no rows of it" in err, err


def test_evaluate_names_a_folder_that_is_no_model_as_such(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "analysis").mkdir()
    (tmp_path / "analysis" / "summary.json").write_text("{}")
    (tmp_path / "empty").mkdir()
    (tmp_path / "half").mkdir()
    (tmp_path / "half" / "arrays.npz").write_bytes(b"")
    for folder, says in (("analysis", "--model analysis is not a model folder (it holds summary.json; a model is "
                                      "the folder `dmpmanifold fit` writes, with model.json)"),
                         ("empty", "--model empty is not a model folder (it holds nothing;"),
                         ("half", "half is incomplete: model.json is missing")):
        # the first two were "is incomplete: model.json is missing", as if a model had been damaged
        assert main(["evaluate", "--model", folder, "--data", "test.csv"]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and says in err, err


def test_fit_names_a_model_of_the_other_kind_at_out_as_such(lib_folder, tmp_path, capsys, monkeypatch):
    import dmpmanifold as dm

    monkeypatch.chdir(tmp_path)
    lib, meta = library_dataset(("far_c0",), "ballistic", "factorial", q=3)
    write_table(lib, "lib.csv", meta)
    single, meta = dm.simulate_dataset("factorial", "ballistic", q=3)
    write_table(single, "single.csv", meta)
    assert main(["fit", "--data", "lib.csv", "--out", "lib_model"]) == 0
    assert main(["fit", "--method", "linear", "--data", "single.csv", "--out", "map_model"]) == 0
    capsys.readouterr()
    for argv, says in (
        (["--data", "single.csv", "--out", "lib_model"],
         "--out lib_model is a library model (fit of data with a 'member' column wrote it); a single map does not "
         "replace a library"),  # was: "lib_model exists and is not a dmpmanifold model folder"
        (["--data", "lib.csv", "--out", "map_model"],
         "--out map_model is a single map's model folder; a library (data with a 'member' column) does not "
         "replace it"),  # was: "--out map_model exists and is not a task library"
    ):
        assert main(["fit", "--method", "linear", *argv]) == 2, argv
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and says in err, err
    # each still replaces its own kind
    assert main(["fit", "--data", "lib.csv", "--out", "lib_model"]) == 0
    assert main(["fit", "--method", "linear", "--data", "single.csv", "--out", "map_model"]) == 0


@pytest.mark.parametrize("flag, value, says", [
    ("--beta-deg", "10", "--beta-deg 10 deg is outside the box of member far_l57 [12, 102] deg"),
    ("--R-m", "0.8", "--R-m 0.8 m is outside the box of member far_l57 [0.5, 0.7] m"),
])
def test_simulate_member_box_refusal_names_the_unit(capsys, flag, value, says):
    args = {"--R-m": "0.6", "--beta-deg": "60", "--h-m": "0.9", flag: value}
    # it was "--beta-deg 10 is outside member 'far_l57''s box 12 .. 102": no unit, a doubled quote
    assert main(["simulate", "--member", "far_l57", *[x for kv in args.items() for x in kv]]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"dmpmanifold simulate: error: {says}", err


@pytest.fixture(scope="module")
def single_folder(tmp_path_factory):
    """A single-throw map fitted on ballistic throws, and test sets of two flights."""
    d = tmp_path_factory.mktemp("throw_qc_single")
    run = lambda *a: main(list(a))  # noqa: E731
    assert run("dataset", "--member", "single", "--design", "factorial", "--q", "4", "--out", str(d / "train.csv")) == 0
    for flight in ("ballistic", "attenuated"):
        assert run("dataset", "--member", "single", "--flight", flight, "--design", "uniform", "--n", "20",
                   "--seed", "3", "--out", str(d / f"test_{flight}.csv")) == 0
    assert run("fit", "--data", str(d / "train.csv"), "--out", str(d / "model")) == 0
    return d


def test_a_single_throw_map_says_it_was_fitted_on_another_flight(single_folder, capsys, monkeypatch):
    # a map fitted on ballistic throws scored on attenuated ones (80 % R error) said only
    # "kernel map on 20 test rows", as if the map were bad rather than the world another
    monkeypatch.chdir(single_folder)
    capsys.readouterr()
    assert main(["evaluate", "--model", "model", "--data", "test_attenuated.csv"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first == ("kernel map on 20 test rows, re-thrown with attenuated flight "
                     "(the map was fitted on ballistic throws)"), first
    rec = _evaluate(capsys, "--model", "model", "--data", "test_attenuated.csv")
    assert rec["flight"] == "attenuated" and rec["fitted_flight"] == "ballistic"
    assert rec["task_errors"]["flight"] == "attenuated"
    assert main(["evaluate", "--model", "model", "--data", "test_ballistic.csv", "--flight", "drag"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.endswith(", re-thrown with drag flight (the map was fitted on ballistic throws)"), first
    # its own flight: said, with nothing about another
    assert main(["evaluate", "--model", "model", "--data", "test_ballistic.csv"]) == 0
    assert capsys.readouterr().out.splitlines()[0] == "kernel map on 20 test rows, re-thrown with ballistic flight"
    own = _evaluate(capsys, "--model", "model", "--data", "test_ballistic.csv")
    assert own["flight"] == own["fitted_flight"] == "ballistic"
    # without a re-throw the meta errors still compare against another flight's throws
    assert main(["evaluate", "--model", "model", "--data", "test_attenuated.csv", "--no-rethrow"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first == ("kernel map on 20 test rows (the test data are attenuated throws; "
                     "the map was fitted on ballistic throws)"), first
    meta_only = _evaluate(capsys, "--model", "model", "--data", "test_attenuated.csv", "--no-rethrow")
    assert "flight" not in meta_only and meta_only["fitted_flight"] == "ballistic" and "task_errors" not in meta_only


@pytest.mark.parametrize("extra, flags", [
    (["--flight", "drag"], "--flight only applies"),
    (["--flight", "drag", "--robot-test", "t.csv"], "--flight and --robot-test only apply"),
])
def test_reproduce_names_the_throw_only_flags_of_another_task_grammatically(tmp_path, capsys, monkeypatch, extra, flags):
    # "--flight only apply to the throw's study"
    monkeypatch.chdir(tmp_path)
    assert main(["reproduce", "--task", "strike", "--quick", "--out", "r", *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"dmpmanifold reproduce: error: {flags} to the throw's study, not to --task strike", err
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("member, args", [
    ("single", ["--design", "uniform", "--n", "5"]), ("single", ["--design", "robot_test"]),
    ("far_c0", ["--design", "uniform", "--n", "5"]), ("all", ["--design", "uniform", "--n", "5"]),
], ids=["single-uniform", "single-robot_test", "member-uniform", "all-uniform"])
def test_dataset_names_a_negative_seed_by_its_flag_on_every_path(tmp_path, capsys, monkeypatch, member, args):
    # the single throw said "seed must be a non-negative integer, got -1", the library "--seed"
    monkeypatch.chdir(tmp_path)
    assert main(["dataset", "--member", member, *args, "--seed", "-1", "--out", "x.csv"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "dmpmanifold dataset: error: --seed must be a non-negative integer, got -1", err
    assert not (tmp_path / "x.csv").exists()


def test_dataset_names_a_seed_the_robot_design_does_not_use_by_its_flag(tmp_path, capsys, monkeypatch):
    # "design 'robot' does not use seed": the flag typed is --seed
    monkeypatch.chdir(tmp_path)
    assert main(["dataset", "--member", "single", "--design", "robot", "--seed", "1", "--out", "x.csv"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "dmpmanifold dataset: error: --design robot does not use --seed: it takes nothing (it is fixed)", err


def _out_commands(single_folder, lib_folder):
    train, lib = str(single_folder / "train.csv"), str(lib_folder / "lib.csv")
    return {"reproduce": (["reproduce", "--quick", "--no-progress"], "folder"),
            "reproduce-task": (["reproduce", "--task", "strike", "--quick", "--no-progress"], "folder"),
            "fit": (["fit", "--data", train], "folder"),
            "fit-task": (["fit", "--task", "throw", "--data", train], "folder"),
            "fit-library": (["fit", "--data", lib], "folder"),
            "analyze": (["analyze", "--data", train], "folder"),
            "dataset": (["dataset", "--member", "single", "--design", "factorial", "--q", "2"], "file"),
            "dataset-library": (["dataset", "--design", "factorial", "--q", "2"], "file")}


OUT_COMMANDS = ["reproduce", "reproduce-task", "fit", "fit-task", "fit-library", "analyze", "dataset",
                "dataset-library"]


@pytest.mark.skipif(not (os.path.isdir("/proc/self") and os.path.isdir("/sys/kernel")), reason="Linux's /proc and /sys")
@pytest.mark.parametrize("command", OUT_COMMANDS)
@pytest.mark.parametrize("root", ["/proc", "/sys"])
def test_an_out_where_nothing_can_be_created_is_named_by_its_flag(single_folder, lib_folder, tmp_path, capsys,
                                                                  monkeypatch, command, root):
    # "/proc/x: No such file or directory", "/sys/x: Operation not permitted" (fit and analyze
    # after their work): the permission bits let root write there, the file system does not
    monkeypatch.chdir(tmp_path)
    argv, kind = _out_commands(single_folder, lib_folder)[command]
    for out in (f"{root}/dmpmanifold-x", f"{root}/dmpmanifold-x/y"):
        out += ".csv" if kind == "file" else ""
        capsys.readouterr()
        assert main([*argv, "--out", out]) == 2
        captured = capsys.readouterr()
        assert captured.err.startswith(f"dmpmanifold {argv[0]}: error: --out {out}: "), captured.err
        assert "\n" not in captured.err.strip() and f"folder {root}" in captured.err, captured.err
        assert "candidate input groups" not in captured.out and "analysed" not in captured.err  # before any work


@pytest.mark.parametrize("command", OUT_COMMANDS)
def test_an_empty_out_is_refused_as_empty(single_folder, lib_folder, tmp_path, capsys, monkeypatch, command):
    # it was the working folder: "--out . is not a report folder ... holds other files", fit's
    # "--out  is the training data", dataset's "--out .: must end in .csv"
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine.txt").write_text("a file of the user's\n")
    argv, kind = _out_commands(single_folder, lib_folder)[command]
    assert main([*argv, "--out", ""]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"dmpmanifold {argv[0]}: error: --out is empty; give a {kind} path", err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.txt"]
