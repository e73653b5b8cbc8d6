"""A user's own task from files, through the command line: the shipped example end to end from
a temporary working folder with relative paths, and every class of wrong task file -> one line,
exit 2."""

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import example_work_folder
from dmpmanifold.cli import main
from dmpmanifold.core import FileTask, TaskMap

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "reach2d"
TASK_TOML = (EXAMPLE / "task.toml").read_text()


@pytest.fixture
def work(tmp_path, monkeypatch):
    return example_work_folder(EXAMPLE, tmp_path, monkeypatch)


def _json(capsys):
    return json.loads(capsys.readouterr().out)


def test_example_is_what_the_brief_asks(work):
    assert 'landmarks = "goal"' in TASK_TOML and "phi_deg = [10.0, 45.0]" in TASK_TOML
    measured = pd.read_csv("measured.csv")
    assert list(measured.columns) == ["goal_x_m", "goal_y_m", "d_m", "phi_deg"] and 60 <= len(measured) <= 150
    typ = pd.read_csv("typical.csv")
    assert list(typ.columns) == ["t_s", "x_m", "y_m"] and typ["t_s"].iloc[-1] == pytest.approx(2.0)
    v = np.gradient(typ[["x_m", "y_m"]].to_numpy(), typ["t_s"].to_numpy(), axis=0)
    assert np.abs(v[0]).max() < 1e-2 and np.abs(v[-1]).max() < 1e-2  # at rest at both ends


def test_task_file_end_to_end(work, capsys):
    assert main(["analyze", "--task", "task.toml", "--data", "measured.csv", "--out", "an"]) == 0
    summary = json.loads((work / "an" / "summary.json").read_text())
    assert summary["columns"] == ["goal_x_m", "goal_y_m", "d_m", "phi_deg"]
    assert {"fig4_explained_variance.png", "fig5_loadings.png", "fig6_embeddings.png"} <= {p.name for p in (work / "an").iterdir()}
    capsys.readouterr()

    assert main(["fit", "--task", "task.toml", "--data", "measured.csv", "--method", "kernel", "--out", "model"]) == 0
    capsys.readouterr()
    # the model needs no task file at run time
    (work / "task.toml").unlink()
    (work / "typical.csv").unlink()

    measured = pd.read_csv("measured.csv")
    row = measured.iloc[len(measured) // 2]
    assert main(["adapt", "--model", "model", "--target", f"d_m={row.d_m}", "--target", f"phi_deg={row.phi_deg}",
                 "--json", "--trajectory", "out/t.csv"]) == 0
    plan = _json(capsys)
    # the measured row's task parameters give (nearly) its meta parameters: noise is 3 mm / 0.3 deg
    assert plan["meta"]["goal_x_m"] == pytest.approx(row.goal_x_m, abs=0.02)
    assert plan["meta"]["goal_y_m"] == pytest.approx(row.goal_y_m, abs=0.02)
    motion = pd.read_csv("out/t.csv")
    assert list(motion.columns) == ["t_s", "x_m", "y_m", "vx_mps", "vy_mps", "ax_mps2", "ay_mps2"]
    assert len(motion) == 201 and motion["t_s"].iloc[-1] == pytest.approx(2.0)
    last = motion[["x_m", "y_m"]].iloc[-1].to_numpy()
    np.testing.assert_allclose(last, [plan["meta"]["goal_x_m"], plan["meta"]["goal_y_m"]], atol=1e-4)
    np.testing.assert_allclose(motion[["x_m", "y_m"]].iloc[0], [0.2, 0.1], atol=1e-12)
    assert plan["goal"] == {"x_m": plan["meta"]["goal_x_m"], "y_m": plan["meta"]["goal_y_m"]}
    # velocities are the derivative of the positions
    dx = np.gradient(motion["x_m"].to_numpy(), motion["t_s"].to_numpy())
    np.testing.assert_allclose(dx[5:-5], motion["vx_mps"].to_numpy()[5:-5], atol=2e-3)

    # outside the learned support: exit 2, the reason and the nearest supported target
    assert main(["adapt", "--model", "model", "--target", "d_m=1.78", "--target", "phi_deg=20", "--json"]) == 2
    captured = capsys.readouterr()
    refused = json.loads(captured.out)
    assert refused["refused"] and "d_m" in refused["reason"]
    nearest = refused["nearest_supported"]
    # a measured target, in the fewest digits (from 6) that still plan when typed back
    assert (np.isclose(measured.d_m, nearest["d_m"], rtol=5e-6, atol=0)
            & np.isclose(measured.phi_deg, nearest["phi_deg"], rtol=5e-6, atol=0)).any()
    assert len(captured.err.strip().splitlines()) == 1

    assert main(["evaluate", "--model", "model", "--data", "test.csv", "--json"]) == 0
    rep = _json(capsys)
    test = pd.read_csv("test.csv")
    pred = TaskMap.load("model").predict(test)
    for j, name in enumerate(("goal_x_m", "goal_y_m")):
        e = rep["meta_errors"][name]
        assert e["kind"] == "length" and e["unit"] == "m"
        assert e["mae"] == pytest.approx(float(np.mean(np.abs(pred[:, j] - test[name]))))
        assert e["mean_relative_error"] == pytest.approx(float(np.mean(np.abs(pred[:, j] - test[name]) / test[name])))
        assert e["mae"] < 0.01
    assert "task_errors" not in rep  # a file task has no forward model


@pytest.mark.parametrize("argv_tail, match", [
    (["--target", "d_m=1.3"], "missing parameter(s) ['phi_deg']"),
    (["--target", "d_m=1.3", "--target", "phi_deg=20", "--target", "z_m=1"], "unknown parameter(s) ['z_m']"),
    (["--target", "d_m=abc", "--target", "phi_deg=20"], "'abc' is not a number"),
    (["--target", "d_m=nan", "--target", "phi_deg=20"], "d_m must be finite"),
    (["--target", "d_m1.3"], "expected NAME=VALUE"),
    (["--r-m", "1.0", "--target", "d_m=1.3"], "--r-m applies to throw models only"),
    # it said "a task model takes --target NAME=VALUE" to a user who gave the targets that way
    (["--target", "d_m=1.3", "--target", "phi_deg=20", "--plot", "p.png"],
     "--plot applies to throw models only (the HP6's throw); a task model writes its motion with --trajectory FILE.csv"),
    (["--target", "d_m=1.3", "--target", "phi_deg=20", "--joint-trajectory", "j.json"],
     "--joint-trajectory applies to throw models only (the HP6's throw)"),
    ([], "give the target with --target"),
])
def test_adapt_bad_targets(work, capsys, argv_tail, match):
    assert main(["fit", "--task", "task.toml", "--data", "measured.csv", "--out", "model"]) == 0
    capsys.readouterr()
    assert main(["adapt", "--model", "model", *argv_tail]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and match in err, err


def _edit(text, old, new):
    assert old in text
    return text.replace(old, new)


BAD_TASKS = [
    (lambda t: _edit(t, 'landmarks = "goal"', 'landmarks = "polar"'), "unknown landmark rule 'polar'"),
    (lambda t: _edit(t, "d_m = [0.9, 1.8]", "dist = [0.9, 1.8]"), "'dist' has no unit suffix"),
    (lambda t: _edit(t, "goal_y_m = [0.3, 0.7]", "goal_y_m = [0.7, 0.3]"), "low < high"),
    (lambda t: _edit(t, '"typical.csv"', '"nowhere.csv"'),
     "typical = 'nowhere.csv' does not exist (nowhere.csv; paths in a task file are relative to the task file)"),
    (lambda t: _edit(t, "goal_y_m = [0.3, 0.7]", "goal_z_m = [0.3, 0.7]"), "goal_z_m names axis 'z_m'"),
    (lambda t: _edit(t, "phi_deg = [10.0, 45.0]\n", ""), "column(s) ['phi_deg'] are in neither"),
    (lambda t: _edit(t, "d_m = [0.9, 1.8]", "d_m = [0.9, 1.8]\nh_m = [0, 1]"), "missing column(s) ['h_m']"),
    (lambda t: "typo = 1\n" + t, "unknown key(s) ['typo']"),
    (lambda t: _edit(t, "[meta]", "[meta\n"), "is not valid TOML"),
]


@pytest.mark.parametrize("edit, match", BAD_TASKS)
@pytest.mark.parametrize("command", ["fit", "analyze"])
def test_wrong_task_file_is_one_line_exit_2(work, capsys, edit, match, command):
    (work / "task.toml").write_text(edit(TASK_TOML))
    out = ["--out", "model"] if command == "fit" else ["--out", "an"]
    assert main([command, "--task", "task.toml", "--data", "measured.csv", *out]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and match in err, err
    assert not (work / "model").exists() and not (work / "an").exists()


@pytest.mark.parametrize("written, shown", [(".", "sub"), ("..", "sub/.."), ("traj", "sub/traj")])
def test_a_typical_that_is_a_folder_is_named_as_written(work, capsys, written, shown):
    # typical = "." of sub/task.toml read "typical trajectory sub does not exist": sub exists,
    # it is the folder, and its name looked like a garbled message
    (work / "sub" / "traj").mkdir(parents=True)
    (work / "sub" / "task.toml").write_text(_edit(TASK_TOML, '"typical.csv"', f'"{written}"'))
    assert main(["fit", "--task", "sub/task.toml", "--data", "measured.csv", "--out", "model"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"dmpmanifold fit: error: task file sub/task.toml: typical = '{written}' is a folder, not a CSV "
                   f"file ({shown}; paths in a task file are relative to the task file)"), err
    assert not (work / "model").exists()


def test_read_typical_csv_says_a_folder_is_a_folder(tmp_path):
    from dmpmanifold.errors import ValidationError
    from dmpmanifold.core import read_typical_csv

    with pytest.raises(ValidationError) as exc:
        read_typical_csv(tmp_path)
    assert str(exc.value) == f"typical trajectory {tmp_path} is a folder, not a CSV file"
    with pytest.raises(ValidationError) as exc:
        read_typical_csv(tmp_path / "none.csv")
    assert str(exc.value) == f"typical trajectory {tmp_path / 'none.csv'} does not exist"


@pytest.mark.parametrize("header, shown, where", [
    ("t_s,x_m,x_m", "x_m", "2 and 3"),  # pandas would make the second x_m.1
    ("t_s,x_m, x_m", "x_m", "2 and 3"),  # the same name once spaces are stripped, as the reader strips them
    ("t_s,t_s,x_m", "t_s", "1 and 2"),
])
def test_a_typical_header_naming_a_column_twice_is_refused_as_written(work, capsys, header, shown, where):
    (work / "typical.csv").write_text(f"{header}\n0,0,0\n1,1,1\n")
    assert main(["fit", "--task", "task.toml", "--data", "measured.csv", "--out", "model"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"dmpmanifold fit: error: task file task.toml: typical trajectory typical.csv: column {shown} "
                   f"appears 2 times in the header (positions {where}); name each column once"), err


@pytest.mark.parametrize("command", ["fit", "analyze"])
def test_measured_data_naming_a_column_twice_is_refused_as_written(work, capsys, command):
    # the error named ['d_m.1'], a column pandas made up: the file says d_m twice
    df = pd.read_csv("measured.csv")
    df.insert(4, "d_m", df["d_m"], allow_duplicates=True)
    df.to_csv("measured.csv", index=False)
    assert "d_m.1" not in Path("measured.csv").read_text()
    out = ["--out", "model"] if command == "fit" else ["--out", "an"]
    assert main([command, "--task", "task.toml", "--data", "measured.csv", *out]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"dmpmanifold {command}: error: measured.csv: column d_m appears 2 times in the header "
                   "(positions 3 and 5); name each column once"), err
    assert not (work / "model").exists() and not (work / "an").exists()


@pytest.mark.parametrize("typical, match", [
    ("x_m,y_m\n0,0\n1,1\n", "no time column 't_s'"),
    ("t_s,x_m,y_m\n0,0,0\n1,1,1\n0.5,2,2\n", "must increase strictly; it does not at data row 3 (the 3rd after the header)"),
    ("t_s,x,y_m\n0,0,0\n1,1,1\n", "'x' has no unit suffix"),
    ("t_s,x_m,y_m\n0,0,0\n1,,1\n", "column x_m has a missing or non-numeric value at data row 2 (the 2nd after the header)"),
    ("t_s\n0\n1\n", "no axis columns"),
    ("t_s,x_m,y_m\n0,1,1\n1,1,1\n", "must end away from where it starts"),
])
def test_wrong_typical_csv_is_one_line_exit_2(work, capsys, typical, match):
    (work / "typical.csv").write_text(typical)
    assert main(["fit", "--task", "task.toml", "--data", "measured.csv", "--out", "model"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and match in err, err


@pytest.mark.parametrize("change, match", [
    (lambda df: df.assign(phi_deg=df.phi_deg.where(df.index != 3, np.nan)), "phi_deg has a missing"),
    (lambda df: df.assign(d_m=df.d_m.where(df.index != 4, 2.5)), "d_m = 2.5 at data row 5 (the 5th after the header) is outside its bounds [0.9, 1.8]"),
    (lambda df: df.drop(columns="goal_y_m"), "missing column(s) ['goal_y_m']"),
    (lambda df: df.head(4), "too few"),
])
def test_wrong_measured_data_is_one_line_exit_2(work, capsys, change, match):
    change(pd.read_csv("measured.csv")).to_csv("measured.csv", index=False)
    assert main(["fit", "--task", "task.toml", "--data", "measured.csv", "--out", "model"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and match in err, err


def test_task_record_round_trip_and_cylindrical_file(work):
    task = FileTask.from_toml("task.toml")
    rec, arrays = task.to_record()
    again = FileTask.from_record(json.loads(json.dumps(rec, sort_keys=True)), arrays)  # as model files store it
    assert again.meta_space == task.meta_space and again.task_space == task.task_space
    np.testing.assert_array_equal(again.typical.positions, task.typical.positions)
    # a 3-D typical and the throw-like cylindrical rule, with degrees converted at the rule
    t = np.linspace(0, 1, 51)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    pd.DataFrame({"t_s": t, "x_m": 0.4 + 0.2 * s, "y_m": 0 * s, "z_m": 0.2 + 0.6 * s}).to_csv("t3.csv", index=False)
    Path("cyl.toml").write_text(
        'name = "cyl"\ntypical = "t3.csv"\n'
        'landmarks = {rule = "cylindrical", radius = "R_m", azimuth = "beta_deg", height = "h_m"}\n'
        "[meta]\nR_m = [0.5, 0.7]\nbeta_deg = [-45, 45]\nh_m = [0.4, 1.4]\n[task]\nr_m = [0.5, 2]\nalpha_deg = [-30, 30]\n")
    cyl = FileTask.from_toml("cyl.toml")
    start, goal = cyl.landmarks(cyl.meta_space.to_si([0.6, 30.0, 1.0])[0])
    np.testing.assert_allclose(start, [0.4, 0.0, 0.2])
    np.testing.assert_allclose(goal, [0.6 * np.cos(np.pi / 6), 0.6 * np.sin(np.pi / 6), 1.0])


def test_throw_and_task_models_are_told_apart(work, capsys):
    import dmpmanifold as dm

    train, meta = dm.simulate_dataset("factorial", "ballistic", q=3)
    dm.write_table(train, "throws.csv", meta)
    assert main(["fit", "--method", "linear", "--data", "throws.csv", "--out", "throw_model"]) == 0
    assert main(["fit", "--task", "task.toml", "--data", "measured.csv", "--out", "model"]) == 0
    capsys.readouterr()
    for argv, match in (
        (["adapt", "--model", "throw_model", "--target", "d_m=1.3", "--target", "phi_deg=20"], "is not a task model"),
        (["adapt", "--model", "model", "--r-m", "1.0", "--alpha-deg", "3"], "model"),
        (["adapt", "--model", "throw_model", "--alpha-deg", "3"], "required for a throw model: --r-m"),
        (["evaluate", "--model", "model", "--data", "test.csv", "--flight", "ballistic"], "throw models only"),
    ):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and match in err, err
    # the throw path is as before: --r-m/--alpha-deg plan a throw
    assert main(["adapt", "--model", "throw_model", "--r-m", "1.0", "--alpha-deg", "3", "--h-m", "0.9", "--refine", "3", "--json"]) == 0
    assert set(_json(capsys)["meta"]) >= {"R_m", "beta_deg", "h_m"}


def test_python_example_of_the_docs_runs():
    import re

    text = (Path(__file__).resolve().parent.parent / "docs" / "your_own_task.md").read_text()
    code = re.findall(r"```python\n(.*?)```", text, re.S)[0]
    table = ("rng = np.random.default_rng(0); M = np.column_stack([rng.uniform(0.6, 1.2, 60), rng.uniform(0, 0.6, 60)])\n"
             "O = np.array([Flick().forward(m) for m in M])\n"
             "import pandas as pd\n"
             "table = pd.DataFrame({'goal_x_m': M[:, 0], 'goal_y_m': M[:, 1], 'd_m': O[:, 0], 'phi_deg': np.rad2deg(O[:, 1])})\n")
    code = code.replace("model = TaskMap(Flick()).fit(table)", table + "model = TaskMap(Flick()).fit(table)")
    code = code.replace('register_task("flick", Flick)', 'register_task("flick", Flick, replace=True)')
    ns: dict = {}
    exec(compile(code, "your_own_task.md", "exec"), ns)
    plan = ns["plan"]
    assert plan.predicted["d_m"] == pytest.approx(1.4, rel=1e-6) and plan.feasible is True


def test_three_dimensional_cylindrical_task_plans(work):
    t = np.linspace(0, 1, 51)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    pd.DataFrame({"t_s": t, "x_m": 0.4 + 0.2 * s, "y_m": 0.05 * np.sin(np.pi * t), "z_m": 0.2 + 0.6 * s}).to_csv("t3.csv", index=False)
    Path("cyl.toml").write_text(
        'name = "cyl"\ntypical = "t3.csv"\n'
        'landmarks = {rule = "cylindrical", radius = "R_m", azimuth = "beta_deg", height = "h_m"}\n'
        "[meta]\nR_m = [0.5, 0.7]\nbeta_deg = [-45, 45]\nh_m = [0.4, 1.4]\n[task]\nr_m = [0.5, 3]\nalpha_deg = [-60, 60]\n")
    rng = np.random.default_rng(3)
    R, beta, h = rng.uniform(0.5, 0.7, 80), rng.uniform(-45, 45, 80), rng.uniform(0.4, 1.4, 80)
    pd.DataFrame({"R_m": R, "beta_deg": beta, "h_m": h, "r_m": R * (1 + h), "alpha_deg": 1.2 * beta}).to_csv("cyl.csv", index=False)
    assert main(["fit", "--task", "cyl.toml", "--data", "cyl.csv", "--out", "cyl_model"]) == 0
    from dmpmanifold.core import TaskAdapter

    plan = TaskAdapter(TaskMap.load("cyl_model")).plan(r_m=1.2, alpha_deg=12.0)
    assert plan.motion.position.shape == (51, 3)
    g = plan.motion.position[-1]
    assert np.hypot(g[0], g[1]) == pytest.approx(plan.meta["R_m"], abs=1e-4)
    assert np.rad2deg(np.arctan2(g[1], g[0])) == pytest.approx(plan.meta["beta_deg"], abs=0.02)
    assert plan.meta["beta_deg"] == pytest.approx(10.0, abs=0.5)


def test_edited_embedded_task_is_a_model_file_error(work, capsys):
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from model_files import rewrite_bundle

    assert main(["fit", "--task", "task.toml", "--data", "measured.csv", "--out", "model"]) == 0
    rewrite_bundle(work / "model", edit_meta=lambda m: m["task"].update(landmarks={"rule": "polar"}))
    capsys.readouterr()
    assert main(["adapt", "--model", "model", "--target", "d_m=1.3", "--target", "phi_deg=20"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "embedded task is malformed" in err and "polar" in err, err
    (work / "model" / "arrays.npz").write_bytes(b"broken")
    assert main(["evaluate", "--model", "model", "--data", "test.csv"]) == 2
    assert "model" in capsys.readouterr().err


def test_make_measured_reproduces_the_committed_files(tmp_path):
    import runpy

    shutil.copy(EXAMPLE / "make_measured.py", tmp_path / "make_measured.py")
    runpy.run_path(str(tmp_path / "make_measured.py"), run_name="__main__")
    for name in ("typical.csv", "measured.csv", "test.csv"):
        assert (tmp_path / name).read_text() == (EXAMPLE / name).read_text(), name
