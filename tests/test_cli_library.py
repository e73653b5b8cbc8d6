"""The command line on the throw's library: dataset --member -> fit (a library) -> ranges --library -> simulate --member.

Runs the real console script from a temporary folder with relative paths (as a user would).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dmpmanifold.core.library import TaskLibrary, is_task_library
from dmpmanifold.tasks.throw.members import MEMBERS, ThrowMember

SCRIPT = Path(sys.executable).parent / "dmpmanifold"


def _run(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(SCRIPT), *args], cwd=cwd, capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("cli_library")


def test_dataset_fit_ranges_simulate(folder):
    p = _run(folder, "dataset", "--design", "factorial", "--q", "4", "--member", "all", "--out", "lib.csv")
    assert p.returncode == 0, p.stderr
    header = (folder / "lib.csv").read_text().splitlines()[1]
    assert header.split(",")[0] == "member"
    p = _run(folder, "fit", "--data", "lib.csv", "--out", "libmodel")
    assert p.returncode == 0, p.stderr
    assert is_task_library(folder / "libmodel")
    lib = TaskLibrary.load(folder / "libmodel")
    assert lib.names == tuple(MEMBERS) and isinstance(lib["far_c0"].task, ThrowMember)

    p = _run(folder, "ranges", "--q", "5", "--train-q", "5", "--arm-q", "2", "--json")  # the library by default
    assert p.returncode == 0, p.stderr
    rec = json.loads(p.stdout)
    assert set(rec["members"]) == set(MEMBERS) and rec["coverage"]["fraction"] == 1.0
    assert all(m["arm"]["all_ok"] for m in rec["members"].values())

    p = _run(folder, "simulate", "--member", "far_l57", "--R-m", "0.6", "--beta-deg", "60", "--h-m", "0.6", "--json")
    assert p.returncode == 0, p.stderr
    shot = json.loads(p.stdout)
    y = ThrowMember("far_l57").forward([0.6, 60 * 3.141592653589793 / 180, 0.6])
    assert shot["member"] == "far_l57" and abs(shot["landing"]["r_m"] - y[0]) < 1e-9


def test_the_library_is_the_default_and_single_or_one_member_are_selectable(folder):
    p = _run(folder, "dataset", "--design", "factorial", "--q", "2", "--out", "default.csv")
    assert p.returncode == 0, p.stderr
    rows = (folder / "default.csv").read_text().splitlines()
    assert rows[1].startswith("member,") and len(rows) == 2 + 9 * 8  # a 'member' column, 2^3 throws per member
    assert {r.split(",")[0] for r in rows[2:]} == set(MEMBERS)
    p = _run(folder, "dataset", "--design", "uniform", "--n", "30", "--seed", "3", "--member", "far_c0", "--out", "c0.csv")
    assert p.returncode == 0, p.stderr
    assert (folder / "c0.csv").read_text().splitlines()[2].startswith("far_c0,")
    p = _run(folder, "dataset", "--member", "single", "--design", "factorial", "--q", "2", "--out", "single.csv")
    assert p.returncode == 0, p.stderr
    assert "member" not in (folder / "single.csv").read_text().splitlines()[1]
    # the robot designs and the MuJoCo cell exist for the paper's single throw: the default follows
    p = _run(folder, "dataset", "--design", "robot", "--out", "robot.csv")
    assert p.returncode == 0 and "single typical throw" in p.stdout, p.stderr
    assert "member" not in (folder / "robot.csv").read_text().splitlines()[1]


@pytest.mark.parametrize("args", [
    ("dataset", "--design", "factorial", "--q", "3", "--member", "far_x9", "--out", "bad.csv"),
    ("simulate", "--member", "far_x9", "--R-m", "0.6", "--beta-deg", "0", "--h-m", "0.6"),
])
def test_a_bad_member_is_one_line_naming_the_members(folder, args):
    p = _run(folder, *args)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "far_x9" in lines[0] and all(m in lines[0] for m in MEMBERS)
    assert not (folder / "bad.csv").exists()


def test_adapt_plans_with_the_member_that_holds_the_target(folder):
    # after test_dataset_fit_ranges_simulate wrote libmodel (q = 4 per member)
    if not (folder / "libmodel").exists():
        assert _run(folder, "dataset", "--design", "factorial", "--q", "4", "--member", "all", "--out", "lib.csv").returncode == 0
        assert _run(folder, "fit", "--data", "lib.csv", "--out", "libmodel").returncode == 0
    p = _run(folder, "adapt", "--model", "libmodel", "--r-m", "1.2", "--alpha-deg", "60", "--json", "--trajectory", "t.csv")
    assert p.returncode == 0, p.stderr
    rec = json.loads(p.stdout)
    assert rec["member"] == "far_l57" and set(rec["meta"]) == {"R_m", "beta_deg", "h_m"} and rec["why"]["rule"] == "margin"
    # the re-thrown endpoint lands on the target (the library's default refine step)
    beta = rec["meta"]["beta_deg"] * 3.141592653589793 / 180
    r, alpha = ThrowMember("far_l57").forward([rec["meta"]["R_m"], beta, rec["meta"]["h_m"]])
    assert abs(r - 1.2) / 1.2 < 0.0132 and abs(alpha * 180 / 3.141592653589793 - 60) < 0.46
    assert (folder / "t.csv").read_text().startswith("t_s,x_m,y_m,z_m")
    # a target no member holds: exit 2, the nearest supported target and its member
    p = _run(folder, "adapt", "--model", "libmodel", "--r-m", "2.5", "--alpha-deg", "0", "--json")
    assert p.returncode == 2 and json.loads(p.stdout)["nearest_supported"]
    # what a library does not take is one line
    p = _run(folder, "adapt", "--model", "libmodel", "--r-m", "1.2", "--alpha-deg", "0", "--h-m", "0.9")
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "--h-m does not apply to a library" in p.stderr


def test_adapt_writes_the_members_joint_trajectory_on_the_hp6(folder):
    """A library plan's motion exported as the single throw's is: the HP6's joints along it with
    the holder law, in the controller's convention, ending where the arm reaches the endpoint."""
    from dmpmanifold.robots import hp6

    p = _run(folder, "adapt", "--model", "libmodel", "--r-m", "1.2", "--alpha-deg", "60", "--json",
             "--trajectory", "t60.csv", "--joint-trajectory", "j60.json", "--stride", "10")
    assert p.returncode == 0, p.stderr
    rec = json.loads(p.stdout)
    msg = json.loads((folder / "j60.json").read_text())
    points = msg["points"]
    assert len(msg["joint_names"]) == 6 and len(points) == 501  # 5001 samples, every 10th
    # the last point's joints put the ball holder at the motion's last position (the plan's goal)
    rows = (folder / "t60.csv").read_text().splitlines()
    last = np.array([float(v) for v in rows[-1].split(",")[1:4]])
    assert np.allclose(last, [rec["goal"][a] for a in ("x_m", "y_m", "z_m")], atol=1e-9)
    # forward kinematics of the exported joints (controller convention -> DH) reach the goal
    q_dh = hp6.from_controller(np.array(points[-1]["positions"]))
    tool = hp6.forward_kinematics(q_dh)
    position = tool[:3, 3]  # (4, 4) world transform of the tool (ball centre)
    assert np.allclose(position, last, atol=1e-6)


def test_adapt_refuses_joint_trajectory_outputs_that_collide(folder):
    p = _run(folder, "adapt", "--model", "libmodel", "--r-m", "1.2", "--alpha-deg", "60",
             "--trajectory", "same.csv", "--joint-trajectory", "same.csv")
    assert p.returncode == 2 and not (folder / "same.csv").exists()


@pytest.fixture(scope="module")
def small_library(folder) -> Path:
    """A q = 2 library (8 throws per member) and its data: lib2.csv, lib2/."""
    p = _run(folder, "dataset", "--design", "factorial", "--q", "2", "--out", "lib2.csv")
    assert p.returncode == 0, p.stderr
    p = _run(folder, "fit", "--data", "lib2.csv", "--out", "lib2")
    assert p.returncode == 0, p.stderr
    return folder / "lib2"


def test_evaluate_refuses_a_library_naming_a_member_folder_that_works(folder, small_library):
    p = _run(folder, "evaluate", "--model", "lib2", "--data", "lib2.csv")
    assert p.returncode == 2 and p.stdout == ""
    line = p.stderr.strip()
    assert "\n" not in line and "model.json" not in line
    assert line.startswith("dmpmanifold evaluate: error: lib2 is a library model (9 members); evaluate takes one "
                           "map: --model lib2/members/NAME"), line
    assert all(m in line for m in MEMBERS)
    # the suggestion works with the same data: the member's own rows are scored
    p = _run(folder, "evaluate", "--model", "lib2/members/far_c0", "--data", "lib2.csv", "--json")
    assert p.returncode == 0, p.stderr
    rec = json.loads(p.stdout)
    assert rec["member"] == "far_c0" and rec["n"] == 8
    assert rec["meta_errors"]["R_m"]["mae"] < 0.01 and rec["task_errors"]["r_m"]["mae"] < 0.01
    p = _run(folder, "evaluate", "--model", "lib2/members/far_c0", "--data", "lib2.csv")
    assert p.returncode == 0 and p.stdout.startswith("task 'throw_member' map of member 'far_c0' on 8 test rows")
    # data without that member's rows
    p = _run(folder, "dataset", "--member", "far_l57", "--design", "factorial", "--q", "2", "--out", "l57.csv")
    assert p.returncode == 0, p.stderr
    p = _run(folder, "evaluate", "--model", "lib2/members/far_c0", "--data", "l57.csv")
    assert p.returncode == 2 and "has no rows of member 'far_c0'" in p.stderr and p.stderr.count("\n") == 1


_INDEX_DAMAGE = {
    "truncated": (lambda good: good[:300], "L/library.json is not valid JSON"),
    "empty": (lambda good: "", "L/library.json is empty; the file is truncated or edited"),
    "unclosed": (lambda good: '{"format":"dmpmanifold"', "L/library.json is not valid JSON"),
    "missing": (None, "L looks like a library (members/ is there) but library.json is missing"),
    "foreign": (lambda good: '{"format": "dmpmanifold", "kind": "TaskMap"}',
                "L/library.json: not a dmpmanifold task library index"),
}


@pytest.mark.parametrize("damage", list(_INDEX_DAMAGE), ids=list(_INDEX_DAMAGE))
def test_a_damaged_or_missing_library_index_is_named(folder, small_library, tmp_path, damage):
    import shutil

    from dmpmanifold.app.planning import load_model
    from dmpmanifold.errors import ModelFileError

    edit, message = _INDEX_DAMAGE[damage]
    lib = tmp_path / "L"
    shutil.copytree(small_library, lib)
    index = lib / "library.json"
    if edit is None:
        index.unlink()
    else:
        index.write_text(edit(index.read_text()))
    for args in (("adapt", "--model", "L", "--r-m", "1.2", "--alpha-deg", "60"),
                 ("evaluate", "--model", "L", "--data", str(folder / "lib2.csv"))):
        p = _run(tmp_path, *args)
        assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
        assert "model.json" not in p.stderr and message in p.stderr, p.stderr
    with pytest.raises(ModelFileError, match="library") as e:  # what `app --model L` loads with
        load_model(lib)
    assert message in str(e.value).replace(f"{tmp_path}/", "")
    with pytest.raises(ModelFileError):
        TaskLibrary.load(lib)
    # a single model's folder stays one, a folder without library.json or members/ is no library
    assert not is_task_library(small_library / "members" / "far_c0")
    assert not is_task_library(tmp_path / "nothing") and not is_task_library(folder / "lib2.csv")
