"""The throwing task: release at peak speed, flight models wired in, data sets, command line."""

import json

import numpy as np
import pytest

from dmpmanifold.cli import main
from dmpmanifold.data.tables import read_table
from dmpmanifold.errors import OutOfRangeError
from dmpmanifold.tasks.throw.flight import attenuation_factor, ballistic_landing
from dmpmanifold.tasks.throw.simulate import simulate_throws
from dmpmanifold.tasks.throw.throw import default_task, typical_throw

META = (np.array([0.5, 0.6, 0.7, 0.55]), np.deg2rad([-45.0, 0.0, 30.0, 10.0]), np.array([0.4, 0.9, 1.4, 1.1]))


@pytest.fixture(scope="module")
def task():
    return default_task()


def test_typical_throw_starts_low_and_close_and_ends_at_the_box_centre(task):
    t = np.linspace(0, 5, 5001)
    p = typical_throw(t)
    # closer to the base axis than every endpoint, and lower than all of them
    assert np.hypot(*p[0, :2]) < 0.55 and p[0, 2] < 0.4
    np.testing.assert_allclose(p[-1], [0.6, 0.0, 0.9], atol=1e-12)
    speed = np.linalg.norm(np.gradient(p, t, axis=0), axis=1)
    k = int(np.argmax(speed))
    # speed rises then falls: one peak, at rest at both ends
    assert 0.3 < t[k] / 5 < 0.8
    assert speed[0] < 1e-6 and speed[-1] < 1e-3
    # rising up to the release, then (after the follow-through back to the endpoint) at rest
    assert np.all(np.diff(speed[: k - 5]) >= -1e-9)
    assert np.all(speed[t > 4.2] < 0.1 * speed[k])


def test_release_is_at_the_peak_speed_of_the_executed_tdmp_motion(task):
    R, beta, h = META
    rel = task.release(R, beta, h)
    motion = task.motion(R, beta, h)  # the real TDMP refit and rollout
    speed = np.linalg.norm(motion.velocity, axis=2)  # (n, n_steps)
    k = np.argmax(speed, axis=1)
    np.testing.assert_allclose(motion.t[k], rel.time_s, atol=1.0e-3)
    # the release state is the motion's state at the release time (between samples)
    for i in range(len(R)):
        p = np.array([np.interp(rel.time_s[i], motion.t, motion.position[i, :, d]) for d in range(3)])
        v = np.array([np.interp(rel.time_s[i], motion.t, motion.velocity[i, :, d]) for d in range(3)])
        np.testing.assert_allclose(rel.position_m[i], p, atol=2e-6)
        np.testing.assert_allclose(rel.velocity_mps[i], v, atol=2e-4)
    # the refined peak lies between samples: at least the sampled maximum, and barely above it
    peak = np.linalg.norm(rel.velocity_mps, axis=1)
    assert np.all(peak >= speed.max(axis=1) - 1e-9) and np.all(peak - speed.max(axis=1) < 1e-5 * peak)


def test_tdmp_motion_ends_at_the_endpoint(task):
    R, beta, h = META
    motion = task.motion(R, beta, h)
    goal = np.stack([R * np.cos(beta), R * np.sin(beta), h], axis=1)
    np.testing.assert_allclose(motion.position[:, -1], goal, atol=2e-3)


def test_ballistic_landing_follows_from_the_release_state():
    res = simulate_throws(*META, flight="ballistic")
    again = ballistic_landing(res.release_position, res.release_velocity)
    np.testing.assert_allclose(res.landing_position, again.position_m, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.r, np.hypot(res.landing_position[:, 0], res.landing_position[:, 1]))
    np.testing.assert_allclose(res.alpha, np.arctan2(res.landing_position[:, 1], res.landing_position[:, 0]))
    assert np.all(res.r > res.R)  # a throw: the ball flies beyond the endpoint


def test_the_release_points_outward_and_up_over_the_box():
    from dmpmanifold.tasks.throw.designs import factorial

    res = simulate_throws(*factorial(5))
    v, p = res.release_velocity, res.release_position
    radial = np.einsum("ni,ni->n", v[:, :2], p[:, :2] / np.linalg.norm(p[:, :2], axis=1, keepdims=True))
    elevation = np.rad2deg(np.arctan2(v[:, 2], np.linalg.norm(v[:, :2], axis=1)))
    assert np.all(radial > 0.1) and np.all((elevation > 10) & (elevation < 70))


def test_attenuated_release_speed_is_ballistic_times_eq6(task):
    bal = simulate_throws(*META, flight="ballistic")
    att = simulate_throws(*META, flight="attenuated")
    factor = attenuation_factor(META[0], META[1], task.R_max_m)
    np.testing.assert_allclose(att.release_velocity, bal.release_velocity * factor[:, None], rtol=1e-14)
    np.testing.assert_array_equal(att.release_position, bal.release_position)


def test_r_max_is_the_fastest_endpoint_radius_of_the_box(task):
    assert task.R_max_m == pytest.approx(0.7)


def test_drag_shortens_the_range_by_well_under_one_percent():
    from dmpmanifold.tasks.throw.designs import factorial

    R, beta, h = factorial(4)
    bal = simulate_throws(R, beta, h, flight="ballistic")
    drag = simulate_throws(R, beta, h, flight="drag")
    travel_bal = np.linalg.norm(bal.landing_position[:, :2] - bal.release_position[:, :2], axis=1)
    travel_drag = np.linalg.norm(drag.landing_position[:, :2] - drag.release_position[:, :2], axis=1)
    change = 1 - travel_drag / travel_bal
    assert np.all(change > 0) and change.max() < 0.01


def test_batch_equals_one_at_a_time():
    res = simulate_throws(*META)
    for i in range(len(META[0])):
        one = simulate_throws(META[0][i : i + 1], META[1][i : i + 1], META[2][i : i + 1])
        np.testing.assert_allclose(one.landing_position[0], res.landing_position[i], rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("bad,name", [((0.8, 0.0, 0.9), "R_m"), ((0.6, np.deg2rad(50), 0.9), "beta_deg"), ((0.6, 0.0, 0.2), "h_m")])
def test_outside_the_box_names_the_parameter_and_range(bad, name):
    with pytest.raises(OutOfRangeError, match=name) as info:
        simulate_throws([bad[0]], [bad[1]], [bad[2]])
    assert info.value.name == name


def test_nan_meta_is_refused():
    with pytest.raises(ValueError, match="R_m"):
        simulate_throws([np.nan], [0.0], [0.9])


def test_cli_simulate_json(capsys):
    assert main(["simulate", "--flight", "ballistic", "--R-m", "0.6", "--beta-deg", "10", "--h-m", "0.9", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert set(rec) >= {"meta", "release", "landing"}
    assert len(rec["release"]["position_m"]) == 3 and len(rec["release"]["velocity_mps"]) == 3
    res = simulate_throws([0.6], [np.deg2rad(10)], [0.9])
    assert rec["landing"]["r_m"] == pytest.approx(res.r[0])
    assert rec["landing"]["alpha_deg"] == pytest.approx(np.rad2deg(res.alpha[0]))


def test_cli_simulate_outside_box_exits_nonzero(capsys):
    assert main(["simulate", "--R-m", "0.9", "--beta-deg", "0", "--h-m", "0.9"]) == 2
    assert "R_m" in capsys.readouterr().err


def test_cli_dataset_writes_a_valid_file(tmp_path, capsys):
    out = tmp_path / "d.csv"
    assert main(["dataset", "--member", "single", "--flight", "attenuated", "--design", "factorial", "--q", "3", "--out", str(out)]) == 0
    df, meta = read_table(out)
    assert len(df) == 27 and meta["flight"] == "attenuated" and meta["design"] == "factorial"
    assert main(["dataset", "--design", "uniform", "--n", "10", "--out", str(tmp_path / "u.parquet")]) == 2
    assert not (tmp_path / "u.parquet").exists()  # seed missing: refused, nothing written


def test_cli_ranges_prints_every_model(capsys):
    assert main(["ranges", "--member", "single", "--q", "3", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert set(rec["ours"]) == {"ballistic", "attenuated", "drag", "attenuated_drag"}
    lo, hi = rec["ours"]["ballistic"]["r_m"]
    assert 0.3 < lo < hi < 2.0


def test_the_arm_can_follow_every_throw_of_the_box(task):
    from dmpmanifold.tasks.throw.designs import factorial
    from dmpmanifold.robots.hp6 import check_trajectory
    from dmpmanifold.tasks.throw.holder import HOLDER_ORIENTATION

    R, beta, h = factorial(3)  # corners, edge and face centres
    motion = task.motion(R, beta, h, dt_s=0.002)
    report = check_trajectory(motion.t, motion.position, HOLDER_ORIENTATION, max_speed_ratio=0.95)
    assert np.all(report.ok), report.reason


def test_mujoco_flight_lands_where_the_drag_model_says(task):
    R, beta, h = np.array([0.6, 0.55]), np.deg2rad([0.0, 20.0]), np.array([0.9, 1.2])
    engine = simulate_throws(R, beta, h, flight="mujoco")
    drag = simulate_throws(R, beta, h, flight="drag")
    assert engine.flight == "mujoco"
    # the servo lag and MuJoCo's 1 ms flight steps explain the difference: millimetres
    np.testing.assert_allclose(engine.r, drag.r, atol=5e-3)
    np.testing.assert_allclose(engine.alpha, drag.alpha, atol=np.deg2rad(0.5))


def test_cli_fit_kernel_chooses_inputs_by_validation_by_default(tmp_path, capsys):
    from dmpmanifold.tasks.throw.map import TaskMetaMap

    data = tmp_path / "train.csv"
    assert main(["dataset", "--member", "single", "--design", "factorial", "--q", "4", "--out", str(data)]) == 0
    assert main(["fit", "--method", "kernel", "--data", str(data), "--out", str(tmp_path / "m")]) == 0
    out = capsys.readouterr().out
    assert "candidate input groups" in out and "default map:" in out
    model = TaskMetaMap.load(tmp_path / "m")
    selection = model.training_info["selection"]
    # the chosen candidate is the one with the least cross-validated score
    scores = {c["label"]: c["score"] for c in selection["candidates"]}
    assert selection["chosen"] == min(scores, key=scores.get)
    eq = model.training_info["equations"]
    assert "r_m" in eq["R_m"] and "alpha_deg" in eq["beta_deg"]
    groups = model.estimator.input_groups_
    # what was fitted is Eq. 9 or a candidate grouping, per output
    for j, o in enumerate(model.outputs):
        assert set(groups[j]) <= set(range(len(model.inputs)))
    # the fixed PCA grouping and the paper's Eq. 9 stay selectable
    assert main(["fit", "--method", "kernel", "--input-groups", "analysis", "--data", str(data), "--out", str(tmp_path / "m1")]) == 0
    m1 = TaskMetaMap.load(tmp_path / "m1")
    assert m1.estimator.input_groups == [[m1.inputs.index(c) for c in eq[o]] for o in m1.outputs]
    assert main(["fit", "--method", "kernel", "--input-groups", "all", "--data", str(data), "--out", str(tmp_path / "m2")]) == 0
    assert TaskMetaMap.load(tmp_path / "m2").estimator.input_groups is None


def test_a_task_box_cannot_be_widened_after_its_check():
    # the box is checked against the verified one when the configuration is made; assigning
    # into it later would skip that check (and the default task is shared by the process)
    import pickle

    from dmpmanifold.tasks.throw.columns import META_BOX
    from dmpmanifold.tasks.throw.throw import ThrowConfig, default_task

    cfg = ThrowConfig()
    for box in (cfg.box, default_task().config.box, META_BOX):
        with pytest.raises(TypeError):
            box["R_m"] = (0.5, 0.9)
    assert default_task().config.box["R_m"] == (0.5, 0.7)
    narrow = ThrowConfig(box={"R_m": (0.55, 0.65), "beta_deg": (-30, 30), "h_m": (0.5, 1.2)})
    assert narrow.box == {"R_m": (0.55, 0.65), "beta_deg": (-30.0, 30.0), "h_m": (0.5, 1.2)}
    # configurations travel to worker processes
    assert pickle.loads(pickle.dumps(narrow)) == narrow and hash(narrow) == hash(pickle.loads(pickle.dumps(narrow)))
