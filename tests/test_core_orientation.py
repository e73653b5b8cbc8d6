"""A task whose typical motion carries the tool's orientation: the TDMP transform applies to the pose.

The positions are mapped by the similarity ``S = k R`` as without orientation (the same
numbers); the orientation is turned by the same rotation, ``q'(t) = q_R ⊗ q(t)``, and an
orientation DMP sharing the position's phase is refitted to it. Checked here: the planned end
orientation against ``q_R ⊗ q_typ(end)`` at several azimuths (cylindrical rule, where ``q_R`` is
the turn about z by the glass's azimuth), unit norm, the tool's axis turning with the path, the
goal rule's rotation, every wrong typical file (one line, exit 2), the CLI end to end from a
temporary folder, and the save/load round trip.
"""

from __future__ import annotations

import json
import re
import runpy
import shutil
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import example_work_folder
from dmpmanifold.cli import main
from dmpmanifold.core import FileTask, TaskAdapter, TaskMap, Typical, write_motion_csv
from dmpmanifold.core.task import ORIENTATION_COLUMNS
from dmpmanifold.dmp import OrientationDMP, PoseRollout, Rollout
from dmpmanifold.dmp import quaternion as Q
from dmpmanifold.dmp.pose import landmark_rotation
from dmpmanifold.errors import ModelFileError, ValidationError

sys.path.insert(0, str(Path(__file__).resolve().parent))
from model_files import rewrite_bundle

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "pour3d"
REACH = Path(__file__).resolve().parent.parent / "examples" / "reach2d"
ANGULAR_VELOCITY_COLUMNS = ["wx_radps", "wy_radps", "wz_radps"]

# measured: the end of a 2.5 s roll-out is 0.0101 deg from its goal (s(tau) = 0.01: the DMP has
# not quite settled); the same for the typical and every planned pour (equivariance)
END_TOL_DEG = 0.02
# measured: orientation DMP vs the typical track it was fitted to, max over the motion
FIT_TOL_DEG = 0.1


@pytest.fixture(scope="module")
def pour():
    task = FileTask.from_toml(EXAMPLE / "task.toml")
    model = TaskMap(task).fit(pd.read_csv(EXAMPLE / "measured.csv"))
    adapter = TaskAdapter(model)
    # the typical orientation DMP: what every plan is q_R ⊗ of
    d = adapter.tdmp.dmp
    typ_dmp = OrientationDMP(d.n_basis, d.K, d.D, None, d.eps, d.ridge, overlap=d.overlap)
    typ_dmp.fit(task.typical.times, task.typical.orientation)
    typ_roll = typ_dmp.rollout(dt=adapter.dt, tau=adapter.tdmp.tau)
    return task, model, adapter, typ_dmp, typ_roll


@pytest.fixture
def work(tmp_path, monkeypatch):
    return example_work_folder(EXAMPLE, tmp_path, monkeypatch)


def _deg(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    return np.rad2deg(Q.angular_distance(p, q))


def _rz(angle_rad: float) -> np.ndarray:
    return Q.from_rotation_vector(np.array([0.0, 0.0, angle_rad]))


# ------------------------------------------------------------------------------- the example
def test_example_files_are_what_they_say(work):
    typ = pd.read_csv("typical.csv")
    assert list(typ.columns) == ["t_s", "x_m", "y_m", "z_m", *ORIENTATION_COLUMNS]
    q = typ[list(ORIENTATION_COLUMNS)].to_numpy()
    assert np.abs(np.linalg.norm(q, axis=1) - 1).max() < 1e-8
    # the cup ends tilted 110 deg about +y (its opening towards +x, the way it went)
    assert _deg(q[-1], Q.from_rotation_vector(np.array([0.0, np.deg2rad(110.0), 0.0]))) < 1e-6
    v = np.gradient(typ[["x_m", "y_m", "z_m"]].to_numpy(), typ["t_s"].to_numpy(), axis=0)
    w = Q.angular_velocity(typ["t_s"].to_numpy(), q)
    assert np.abs(v[[0, -1]]).max() < 1e-2 and np.abs(w[[0, -1]]).max() < 1e-2  # at rest at both ends
    assert 'rule = "cylindrical"' in Path("task.toml").read_text()
    assert list(pd.read_csv("measured.csv").columns) == ["R_m", "beta_deg", "r_m", "alpha_deg"]


def test_make_measured_reproduces_the_committed_files(tmp_path):
    shutil.copy(EXAMPLE / "make_measured.py", tmp_path / "make_measured.py")
    runpy.run_path(str(tmp_path / "make_measured.py"), run_name="__main__")
    for name in ("typical.csv", "measured.csv", "test.csv"):
        assert (tmp_path / name).read_text() == (EXAMPLE / name).read_text(), name


# ------------------------------------------------------------------------------- Typical
def _line(n: int = 51) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.linspace(0.0, 1.0, n)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    pos = np.column_stack([0.3 + 0.4 * s, 0.1 * s, 0.2 + 0.3 * s])  # (n, 3)
    q = Q.from_rotation_vector(s[:, None] * np.array([0.3, -0.5, 0.9]))  # (n, 4)
    return t, pos, q


def test_typical_stores_a_renormalised_sign_continuous_read_only_track():
    t, pos, q = _line()
    flipped = q.copy()
    flipped[20:] *= -1.0  # a sensor that reports w >= 0 jumps to -q: the same orientations
    flipped[5] *= 1.0 + 5e-7  # within the tolerance: renormalised
    typ = Typical(t, pos, ("x_m", "y_m", "z_m"), flipped)
    assert typ.has_orientation and not Typical(t, pos, ("x_m", "y_m", "z_m")).has_orientation
    np.testing.assert_allclose(typ.orientation, q, atol=1e-15)
    assert np.abs(np.linalg.norm(typ.orientation, axis=1) - 1).max() < 1e-15
    with pytest.raises(ValueError):
        typ.orientation[0, 0] = 2.0


@pytest.mark.parametrize("change, match", [
    (lambda t, p, q, a: (t, p, q[:-1], a), r"orientation must be \(51, 4\)"),
    (lambda t, p, q, a: (t, p, q[:, :3], a), r"orientation must be \(51, 4\)"),
    (lambda t, p, q, a: (t, p, np.where(np.arange(51)[:, None] == 7, 1.1 * q, q), a), r"sample 7 is not a unit quaternion \(\|q\| = 1\.1"),
    (lambda t, p, q, a: (t, p, np.where(np.arange(51)[:, None] == 3, np.nan, q), a), r"sample 3 is not finite"),
    (lambda t, p, q, a: (t, p[:, :2], q, a[:2]), r"orientation track needs 3-D position axes x, y, z .* got x_m, y_m$"),
    (lambda t, p, q, a: (t, p, q, ("y_m", "x_m", "z_m")), r"needs 3-D position axes"),
    (lambda t, p, q, a: (t, p, q, ("x_deg", "y_m", "z_m")), r"needs 3-D position axes"),
    (lambda t, p, q, a: (t, p, Q.from_rotation_vector(np.linspace(0, 1, 51)[:, None] * np.array([0, 0, 4.0])), a),
     r"more than a half turn .* sample 0"),
])
def test_typical_refuses_a_bad_orientation_naming_it(change, match):
    t, pos, q = _line()
    t2, pos2, q2, axes2 = change(t, pos, q, ("x_m", "y_m", "z_m"))
    with pytest.raises(ValidationError, match=match):
        Typical(t2, pos2, axes2, q2)


# ------------------------------------------------------------------------------- planning
@pytest.mark.parametrize("alpha_deg", [-50.0, -25.0, 0.0, 20.0, 45.0])
def test_end_orientation_is_the_azimuth_turn_of_the_typical_end(pour, alpha_deg):
    task, _, adapter, _, typ_roll = pour
    plan = adapter.plan(r_m=0.5, alpha_deg=alpha_deg)
    assert isinstance(plan.motion, PoseRollout) and plan.has_orientation
    beta = np.deg2rad(plan.meta["beta_deg"])
    q_R = _rz(beta)  # typical azimuth 0, start on the z axis, goal at the start's height
    # the TDMP's similarity is (R / 0.45 m) R_z(beta); its rotation is recovered to round-off
    S = adapter.tdmp.transform_matrices(plan.start, plan.goal)
    np.testing.assert_allclose(S, plan.meta["R_m"] / 0.45 * Q.to_matrix(q_R), atol=1e-12)
    assert _deg(plan.landmark_rotation_q, q_R) < 1e-9
    q_end = Q.multiply(q_R, task.typical.orientation[-1])
    assert _deg(plan.goal_orientation, q_end) < 1e-9  # the orientation DMP's goal
    assert _deg(plan.start_orientation, Q.multiply(q_R, task.typical.orientation[0])) < 1e-9
    # the motion's last sample: within the DMP's settling at t = tau (the typical's own is the same)
    err = float(_deg(plan.motion.orientation[-1], q_end))
    assert err < END_TOL_DEG
    assert err == pytest.approx(float(_deg(typ_roll.orientation[-1], task.typical.orientation[-1])), abs=1e-7)


def test_orientation_is_unit_and_turns_with_the_path(pour):
    task, _, adapter, typ_dmp, typ_roll = pour
    plan = adapter.plan(r_m=0.55, alpha_deg=-40.0)
    m = plan.motion
    assert np.abs(np.linalg.norm(m.orientation, axis=1) - 1.0).max() < 1e-13
    q_R = plan.landmark_rotation_q
    # every sample relates to the typical roll-out by the same rotation (equivariance, round-off) ...
    rel = Q.multiply(m.orientation, Q.conjugate(typ_roll.orientation))  # (T, 4)
    assert _deg(rel, q_R[None, :]).max() < 1e-7
    np.testing.assert_allclose(m.angular_velocity, typ_roll.angular_velocity @ Q.to_matrix(q_R).T, atol=1e-9)
    # ... and to the typical track itself within the orientation DMP's fit error
    track_err = _deg(m.orientation, Q.multiply(q_R, task.typical.orientation))
    own_err = _deg(typ_roll.orientation, task.typical.orientation)
    assert track_err.max() < FIT_TOL_DEG and np.abs(track_err - own_err).max() < 1e-7
    # the refit is the rotated typical weights (the orientation analogue of W' = S W)
    np.testing.assert_allclose(plan.orientation_weights, Q.to_matrix(q_R) @ typ_dmp.weights_, atol=1e-8)  # measured 2e-10
    # the cup's opening (+z of the tool) keeps its angle to the direction of travel at every sample
    typ_pos = adapter.tdmp.typical_rollout(adapter.dt)
    axis = np.einsum("tij,j->ti", Q.to_matrix(m.orientation), [0.0, 0.0, 1.0])
    axis_typ = np.einsum("tij,j->ti", Q.to_matrix(typ_roll.orientation), [0.0, 0.0, 1.0])
    moving = np.linalg.norm(typ_pos.velocity, axis=1) > 1e-3
    cos = np.sum(axis * m.velocity, axis=1) / np.linalg.norm(m.velocity, axis=1).clip(1e-300)
    cos_typ = np.sum(axis_typ * typ_pos.velocity, axis=1) / np.linalg.norm(typ_pos.velocity, axis=1).clip(1e-300)
    assert np.abs(cos - cos_typ)[moving].max() < 1e-9


def test_positions_are_the_numbers_without_orientation(pour):
    task, _, adapter, _, _ = pour
    bare = FileTask(task.name, task.meta_space, task.task_space,
                    Typical(task.typical.times, task.typical.positions, task.typical.axes), task.rule.to_record())
    plain = TaskAdapter(TaskMap(bare).fit(pd.read_csv(EXAMPLE / "measured.csv")))
    a, b = adapter.plan(r_m=0.45, alpha_deg=10.0), plain.plan(r_m=0.45, alpha_deg=10.0)
    assert type(b.motion) is Rollout and not b.has_orientation and b.goal_orientation is None
    for name in ("position", "velocity", "acceleration"):
        assert np.array_equal(getattr(a.motion, name), getattr(b.motion, name)), name
    assert np.array_equal(a.weights, b.weights) and np.array_equal(a.motion.t, b.motion.t)
    assert "goal_orientation" not in b.to_dict() and set(a.to_dict()) - set(b.to_dict()) == {
        "start_orientation", "goal_orientation", "landmark_rotation", "landmark_rotation_deg"}


def test_goal_rule_uses_the_similarity_rotation(tmp_path):
    t, pos, q = _line(101)
    pd.DataFrame({"t_s": t, "x_m": pos[:, 0], "y_m": pos[:, 1], "z_m": pos[:, 2],
                  **{c: q[:, i] for i, c in enumerate(ORIENTATION_COLUMNS)}}).to_csv(tmp_path / "typ.csv", index=False)
    (tmp_path / "task.toml").write_text(
        'name = "reach3d"\ntypical = "typ.csv"\nlandmarks = "goal"\n'
        "[meta]\ngoal_x_m = [0.5, 0.9]\ngoal_y_m = [-0.2, 0.4]\ngoal_z_m = [0.3, 0.7]\n[task]\nu_m = [0, 2]\nv_m = [-1, 1]\n")
    task = FileTask.from_toml(tmp_path / "task.toml")
    rng = np.random.default_rng(7)
    g = rng.uniform([0.5, -0.2, 0.3], [0.9, 0.4, 0.7], (60, 3))
    table = pd.DataFrame({"goal_x_m": g[:, 0], "goal_y_m": g[:, 1], "goal_z_m": g[:, 2],
                          "u_m": g[:, 0] + g[:, 2], "v_m": g[:, 1]})
    adapter = TaskAdapter(TaskMap(task, "linear").fit(table))
    plan = adapter.plan(u_m=1.2, v_m=0.25)
    S = adapter.tdmp.transform_matrices(plan.start, plan.goal)
    q_R = landmark_rotation(S)
    R = Q.to_matrix(q_R)
    a, b = pos[-1] - pos[0], plan.goal - plan.start
    np.testing.assert_allclose(R @ a / np.linalg.norm(a), b / np.linalg.norm(b), atol=1e-12)  # a onto b
    assert _deg(plan.landmark_rotation_q, q_R) < 1e-12 and plan.to_dict()["landmark_rotation_deg"] > 5.0
    assert _deg(plan.goal_orientation, Q.multiply(q_R, task.typical.orientation[-1])) < 1e-9
    assert _deg(plan.motion.orientation[-1], plan.goal_orientation) < END_TOL_DEG


def test_per_axis_transform_cannot_carry_orientation(pour):
    task = pour[0]
    with pytest.raises(ValidationError, match="per_axis.*orientation"):
        FileTask("p", task.meta_space, task.task_space, task.typical, task.rule.to_record(), {"transform": "per_axis"})


def test_motion_csv_columns(pour, tmp_path):
    _, _, adapter, _, _ = pour
    plan = adapter.plan(r_m=0.5, alpha_deg=30.0)
    out = pd.read_csv(write_motion_csv(plan.motion, plan.axes, tmp_path / "m.csv"))
    assert list(out.columns) == ["t_s", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "ax_mps2", "ay_mps2",
                                 "az_mps2", *ORIENTATION_COLUMNS, *ANGULAR_VELOCITY_COLUMNS]
    np.testing.assert_allclose(out[list(ORIENTATION_COLUMNS)].to_numpy(), plan.motion.orientation, atol=1e-9)
    np.testing.assert_allclose(out[ANGULAR_VELOCITY_COLUMNS].to_numpy(), plan.motion.angular_velocity, atol=1e-8)
    reach = TaskAdapter(TaskMap(FileTask.from_toml(REACH / "task.toml")).fit(pd.read_csv(REACH / "measured.csv")))
    p2 = reach.plan(d_m=1.3, phi_deg=25.0)
    assert list(pd.read_csv(write_motion_csv(p2.motion, p2.axes, tmp_path / "r.csv")).columns) == [
        "t_s", "x_m", "y_m", "vx_mps", "vy_mps", "ax_mps2", "ay_mps2"]


# ------------------------------------------------------------------------------- files, CLI
def _typical_edit(edit):
    def apply():
        edit(pd.read_csv("typical.csv")).to_csv("typical.csv", index=False)
    return apply


def _set(df: pd.DataFrame, row: int, column: str, value: float) -> pd.DataFrame:
    df.loc[row, column] = value
    return df


@pytest.mark.parametrize("edit, match", [
    (_typical_edit(lambda df: df.drop(columns="qy_nd")),
     r"needs all four columns qw_nd, qx_nd, qy_nd, qz_nd; missing qy_nd$"),
    (_typical_edit(lambda df: _set(df, 40, "qw_nd", 1.5)),
     r"orientation at sample 40 is not a unit quaternion"),
    (_typical_edit(lambda df: df.drop(columns="z_m")),
     r"orientation track needs 3-D position axes x, y, z \(x_m, y_m, z_m, in this order\), got x_m, y_m$"),
    (lambda: Path("task.toml").write_text(Path("task.toml").read_text() + '[dmp]\ntransform = "per_axis"\n'),
     r"per_axis' cannot carry the typical orientation"),
])
def test_wrong_orientation_file_is_one_line_exit_2(work, capsys, edit, match):
    edit()
    assert main(["fit", "--task", "task.toml", "--data", "measured.csv", "--out", "model"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert re.search(match, err), err
    assert not (work / "model").exists()


def test_cli_end_to_end_writes_the_pose(work, capsys):
    assert main(["fit", "--task", "task.toml", "--data", "measured.csv", "--out", "model"]) == 0
    capsys.readouterr()
    for name in ("task.toml", "typical.csv"):  # the model embeds the task and its orientation track
        (work / name).unlink()
    assert main(["adapt", "--model", "model", "--target", "r_m=0.5", "--target", "alpha_deg=30",
                 "--json", "--trajectory", "out/t.csv"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert set(rec["goal_orientation"]) == set(ORIENTATION_COLUMNS)
    beta = np.deg2rad(rec["meta"]["beta_deg"])
    typ = pd.read_csv(EXAMPLE / "typical.csv")[list(ORIENTATION_COLUMNS)].to_numpy()
    goal_q = np.array([rec["goal_orientation"][c] for c in ORIENTATION_COLUMNS])
    assert _deg(goal_q, Q.multiply(_rz(beta), typ[-1])) < 1e-6
    assert rec["landmark_rotation_deg"] == pytest.approx(rec["meta"]["beta_deg"], abs=1e-9)
    out = pd.read_csv("out/t.csv")
    assert list(out.columns)[-7:] == [*ORIENTATION_COLUMNS, *ANGULAR_VELOCITY_COLUMNS] and len(out) == rec["n_samples"]
    q = out[list(ORIENTATION_COLUMNS)].to_numpy()
    assert np.abs(np.linalg.norm(q, axis=1) - 1).max() < 1e-8 and _deg(q[-1], goal_q) < END_TOL_DEG
    # the written angular velocity is the derivative of the written orientation (finite differences, O(dt^2))
    w_fd = Q.angular_velocity(out["t_s"].to_numpy(), q)
    assert np.abs(w_fd - out[ANGULAR_VELOCITY_COLUMNS].to_numpy())[2:-2].max() < 2e-3  # measured 3.5e-4 rad/s
    assert main(["adapt", "--model", "model", "--target", "r_m=0.5", "--target", "alpha_deg=30"]) == 0
    assert "goal orientation: qw_nd = " in capsys.readouterr().out
    assert main(["evaluate", "--model", "model", "--data", "test.csv", "--json"]) == 0


def test_save_load_keeps_the_orientation(pour, tmp_path):
    task, model, adapter, _, _ = pour
    model.save(tmp_path / "model")
    back = TaskMap.load(tmp_path / "model")
    assert np.array_equal(back.task.typical.orientation, task.typical.orientation)
    a, b = adapter.plan(r_m=0.48, alpha_deg=-12.0), TaskAdapter(back).plan(r_m=0.48, alpha_deg=-12.0)
    assert np.array_equal(a.motion.orientation, b.motion.orientation)
    assert np.array_equal(a.motion.position, b.motion.position)


@pytest.mark.parametrize("edit, match", [
    ({"edit_arrays": lambda arr: arr["task__typical_orientation"].__setitem__((12, 0), 3.0)},
     "orientation at sample 12 is not a unit quaternion"),
    ({"edit_arrays": lambda arr: arr.pop("task__typical_orientation")}, "disagree on whether"),
    ({"edit_meta": lambda m: m["task"].pop("orientation")}, "disagree on whether"),
    ({"edit_meta": lambda m: m["task"].update(axes=["x_m", "y_m", "h_m"])}, "needs 3-D position axes"),
])
def test_bundle_with_a_bad_orientation_is_a_model_file_error(pour, tmp_path, capsys, edit, match):
    model = pour[1]
    model.save(tmp_path / "model")
    rewrite_bundle(tmp_path / "model", **edit)
    with pytest.raises(ModelFileError, match=match):
        TaskMap.load(tmp_path / "model")
    assert main(["adapt", "--model", str(tmp_path / "model"), "--target", "r_m=0.5", "--target", "alpha_deg=0"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "embedded task is malformed" in err, err
