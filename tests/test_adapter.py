"""Run-time adaptation: closed loop, refusals, refinement, bundles, exports, command line."""

import json

import warnings

import numpy as np
import pytest
import yaml

from dmpmanifold.tasks.throw.adaptation.adapter import Adapter
from dmpmanifold.tasks.throw.adaptation.export import plan_joint_message
from dmpmanifold.tasks.throw.engine.robot import ROS_JOINT_NAMES
from dmpmanifold.cli import main
from dmpmanifold.core.support import range_texts
from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.errors import ModelFileError, OutOfManifoldError, RefusedTargetError, UnreachableError, ValidationError
from dmpmanifold.tasks.throw.map import TaskMetaMap
from dmpmanifold.tasks.throw.simulate import simulate_throws


@pytest.fixture(scope="module")
def adapter():
    train, meta = simulate_dataset("factorial", "ballistic", q=5)
    model = TaskMetaMap("kernel").fit(train, info={"data_metadata": meta})
    return Adapter(model)


def _landing(R, beta_deg, h):
    res = simulate_throws([R], [np.deg2rad(beta_deg)], [h])
    return float(res.r[0]), float(res.alpha[0]), h


# a target the map learned: where the throw to (R 0.62 m, beta 8 deg, h 0.9 m) lands
T0 = _landing(0.62, 8.0, 0.9)
T1 = _landing(0.55, -20.0, 0.8)
# reachable-looking radius at this height but needing R beyond 0.7 m
FAR = (_landing(0.7, 10.0, 0.9)[0] * 1.08, np.deg2rad(10.0), 0.9)


@pytest.fixture(scope="module")
def targets():
    test, _ = simulate_dataset("uniform", "ballistic", n=60, seed=7)
    inner = test[(test.R_m.between(0.52, 0.68)) & (test.beta_deg.abs() < 40) & test.h_m.between(0.45, 1.35)]
    return inner.r_m.to_numpy(), np.deg2rad(inner.alpha_deg.to_numpy()), inner.h_m.to_numpy()


def test_closed_loop_lands_near_the_targets(adapter, targets):
    r, a, h = targets
    batch = adapter.plan_many(r, a, h)
    again = simulate_throws(batch.R_m, batch.beta_rad, batch.h_m, flight="ballistic")
    assert np.mean(np.abs(again.r - r) / r) < 0.005
    assert np.rad2deg(np.mean(np.abs(again.alpha - a))) < 0.4
    # the plan's own prediction is that re-simulation
    np.testing.assert_allclose(batch.predicted_r_m, again.r, rtol=1e-12)


def test_refinement_lands_on_the_target_to_simulator_precision(adapter, targets):
    r, a, h = targets
    batch = adapter.plan_many(r, a, h, refine=3)
    again = simulate_throws(batch.R_m, batch.beta_rad, batch.h_m, flight="ballistic")
    assert np.max(np.abs(again.r - r) / r) < 1e-7
    assert np.max(np.abs(again.alpha - a)) < 1e-7
    # deterministic
    np.testing.assert_array_equal(adapter.plan_many(r, a, h, refine=3).R_m, batch.R_m)


def test_refinement_that_wanders_off_the_flight_refuses_that_target_only():
    """Attenuated + drag: a Newton step far beyond R_max (Eq. 6's factor explodes) gives a throw
    that never lands. That target keeps its last endpoint and is checked like any other; the
    batch plans, each refusal with its own reason (it used to raise for the whole batch)."""
    train, meta = simulate_dataset("factorial", "attenuated_drag", q=5)
    test, _ = simulate_dataset("uniform", "attenuated_drag", n=60, seed=1)
    ad = Adapter(TaskMetaMap("kernel").fit(train, info={"data_metadata": meta}))
    r, a, h = test.r_m.to_numpy(), np.deg2rad(test.alpha_deg.to_numpy()), test.h_m.to_numpy()
    plain = ad.plan_many(r, a, h, on_refusal="flag")
    refined = ad.plan_many(r, a, h, on_refusal="flag", refine=3)
    assert refined.refused.sum() < plain.refused.sum()  # refinement still helps the others
    assert all(refined.reasons[i] for i in np.flatnonzero(refined.refused))
    ok = ~refined.refused
    again = simulate_throws(refined.R_m[ok], refined.beta_rad[ok], refined.h_m[ok], flight="attenuated_drag")
    err = np.abs(again.r - r[ok]) / r[ok]
    assert np.max(err) < ad.landing_tol["r_rel"] and np.median(err) < 1e-9  # Eq. 6 is steep: most converge


def test_endpoints_without_a_landing_get_nan_each_not_an_error():
    """What a refine step may reach: |beta| >= 90 deg, NaN, R so far out that Eq. 6 overflows or
    that the ball outruns the drag integrator. Each is its own NaN row; the sane one lands."""
    train, meta = simulate_dataset("factorial", "attenuated_drag", q=3)
    ad = Adapter(TaskMetaMap("kernel").fit(train, info={"data_metadata": meta}))
    R = np.array([0.6, 0.6, np.nan, 20.0, 1.0])
    beta = np.array([0.0, 1.6, 0.0, 0.0, 0.0])
    h = np.full(5, 0.9)
    rel, v, q = ad._land(R, beta, h)
    assert np.isfinite(q[0]).all()
    assert np.isnan(q[1:]).all()
    reasons, _ = ad._checks(np.zeros((5, 3)), np.ones(5, bool), R, beta, h, np.ones(5), np.zeros(5),
                            np.hypot(q[:, 0], q[:, 1]), np.arctan2(q[:, 1], q[:, 0]),
                            rel.position_m[:, 2] < 0.026)
    assert "does not land" in reasons[4]


def test_flagged_batch_marks_an_impossible_endpoint_instead_of_raising(adapter):
    """An extrapolated target whose map answer is no throw at all (beta 170 deg): with
    on_refusal="flag" it is flagged (NaN thrown, the map's answer kept) among planned ones;
    with "raise" the batch still raises naming the first."""
    X = adapter.support.inputs
    lo, span = X.min(axis=0), np.ptp(X, axis=0)
    T = lo + np.array([[0.5, 0.5, 0.5], [0.5, 5.0, 0.5], [0.3, 0.6, 0.4]]) * span  # alpha 238 deg: beta 170
    r, a, h = T[:, 0], np.deg2rad(T[:, 1]), T[:, 2]
    batch = adapter.plan_many(r, a, h, on_refusal="flag", allow_extrapolation=True)
    assert batch.refused.tolist() == [False, True, False]
    assert batch.reasons[1].startswith("the map answers an impossible endpoint")
    assert np.isnan(batch.weights[1]).all() and np.isnan(batch.predicted_landing_m[1]).all()
    assert np.isfinite(batch.R_m[1]) and not (abs(batch.beta_rad[1]) < np.pi / 2 and batch.h_m[1] > 0 and batch.R_m[1] > 0)
    for k in (0, 2):  # the others are the plans of a batch without it
        alone = adapter.plan_many(r[k : k + 1], a[k : k + 1], h[k : k + 1], on_refusal="flag", allow_extrapolation=True)
        np.testing.assert_allclose(batch.weights[k], alone.weights[0], rtol=1e-12, atol=1e-15)
    with pytest.raises(OutOfManifoldError, match="target 1 with an impossible endpoint"):
        adapter.plan_many(r, a, h, allow_extrapolation=True)


@pytest.mark.parametrize("refine", [0, 2])
@pytest.mark.parametrize("column, far_value", [(0, 1e308), (1, -1e5)], ids=["r 1e308 m", "alpha -1e5 deg"])
def test_flagged_batch_flags_a_target_beyond_the_extrapolation_limit(adapter, refine, column, far_value):
    """One wild value (a sensor glitch) in a flagged batch refuses that target, not the batch:
    nothing is computed from it (the map is not asked: NaN throughout, no warning), the other
    plans are those of the batch without it; "raise" still raises naming it."""
    X = adapter.support.inputs
    lo, span = X.min(axis=0), np.ptp(X, axis=0)
    T = lo + np.array([[0.5, 0.5, 0.5], [0.5, 0.5, 0.5], [0.3, 0.6, 0.4]]) * span
    T[1, column] = far_value  # far beyond 10 training spans
    r, a, h = T[:, 0], np.deg2rad(T[:, 1]), T[:, 2]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow or invalid-value warning from the far row
        batch = adapter.plan_many(r, a, h, on_refusal="flag", refine=refine)
    assert batch.refused.tolist() == [False, True, False]
    assert batch.reasons[1].startswith(f"outside the training range: {('r_m', 'alpha_deg')[column]}")
    assert "beyond the extrapolation limit of 10 training spans" in batch.reasons[1]
    for field in (batch.R_m, batch.beta_rad, batch.h_m, batch.weights, batch.transforms, batch.release_velocity_mps,
                  batch.predicted_landing_m):
        assert np.isnan(field[1]).all()
    alone = adapter.plan_many(r[[0, 2]], a[[0, 2]], h[[0, 2]], on_refusal="flag", refine=refine)
    np.testing.assert_allclose(batch.weights[[0, 2]], alone.weights, rtol=1e-12, atol=1e-15)
    assert not batch.refused[[0, 2]].any()
    for extrapolate in (False, True):
        with pytest.raises(OutOfManifoldError, match="target 1 .*beyond the extrapolation limit"):
            adapter.plan_many(r, a, h, allow_extrapolation=extrapolate)


def test_plan_holds_the_tdmp_motion_and_shape_parameters(adapter):
    plan = adapter.plan(*T0)
    task = adapter.task
    goal = task.endpoint(plan.R_m, plan.beta_rad, plan.h_m)[0]
    np.testing.assert_allclose(plan.weights, task.tdmp.fit_weights(task.start_m, goal), rtol=1e-9, atol=1e-9)
    full = task.tdmp.rollout(task.start_m, goal)
    np.testing.assert_allclose(plan.trajectory.position, full.position, atol=1e-9)
    np.testing.assert_allclose(plan.trajectory.acceleration, full.acceleration, atol=1e-7)
    assert plan.trajectory.position.shape == (5001, 3)
    np.testing.assert_allclose(plan.trajectory.position[-1], goal, atol=2e-3)
    jt = plan.joint_trajectory
    assert jt.q.shape == (5001, 6) and bool(np.all(jt.ik_ok))


def test_plan_many_equals_a_loop_of_plans(adapter, targets):
    r, a, h = (x[:5] for x in targets)
    batch = adapter.plan_many(r, a, h)
    for i in range(5):
        p = adapter.plan(r[i], a[i], h[i])
        assert p.R_m == pytest.approx(batch.R_m[i], abs=1e-12)
        np.testing.assert_allclose(p.trajectory.position, batch.trajectories([i]).position[0], atol=1e-12)


@pytest.mark.parametrize("target", [(3.0, 0.0, 0.9), (0.9, np.deg2rad(85), 0.9), (0.9, 0.0, 2.5)])
def test_targets_outside_the_learned_region_are_refused_with_the_nearest(adapter, target):
    with pytest.raises(OutOfManifoldError) as info:
        adapter.plan(*target)
    err = info.value
    assert err.reason and set(err.nearest) == {"r_m", "alpha_deg", "h_m"}
    assert err.target["r_m"] == pytest.approx(target[0])


def test_a_target_just_outside_the_range_reads_apart_from_the_bound(adapter):
    """The reason shows the value and the bound it broke with the digits that tell them apart
    (4 significant digits once printed both as 0.6163); a clear miss keeps the short form."""
    sup = adapter.support
    lo, span = float(sup.low[0]), float(sup.high[0] - sup.low[0])
    r = lo - 2 * sup.slack * span  # outside the range test, but equal to the bound in 4 digits
    assert f"{r:.4g}" == f"{lo:.4g}"
    alpha, h = np.deg2rad(float(sup.low[1] + sup.high[1]) / 2), float(sup.low[2] + sup.high[2]) / 2
    with pytest.raises(OutOfManifoldError) as info:
        adapter.plan(r, alpha, h)
    reason = info.value.reason
    shown = reason.split("r_m ", 1)[1].split(";")[0]
    value, bounds = shown.split(" outside ")
    low_text, high_text = bounds.strip("[]").split(", ")
    assert value != low_text  # the bug: "r_m 0.6163 outside [0.6163, 1.601]"
    # 4 digits: the bound 0.616303... reads 0.6163 to nearest, below itself, so it is printed
    # rounded up (a bound read back lies inside the range) and the value reads below it
    assert (value, low_text) == ("0.6163", "0.6164")
    assert float(value) == pytest.approx(r, rel=1e-3) and float(low_text) == pytest.approx(lo, rel=1e-3)
    assert float(value) < float(low_text) and lo <= float(low_text) <= float(high_text) <= float(sup.high[0])
    with pytest.raises(OutOfManifoldError) as info:
        adapter.plan(3.0, alpha, h)
    _, lo_t, hi_t = range_texts(3.0, lo, float(sup.high[0]), digits=4)
    assert lo_t == "0.6164" and float(hi_t) <= float(sup.high[0])
    assert f"r_m 3 outside [{lo_t}, {hi_t}]" in info.value.reason  # far off: 4 digits, as before


def test_the_nearest_supported_target_of_a_refusal_plans(adapter):
    """A refusal's suggestion is a target the adapter accepts (a training target on the edge of
    the data can itself be refused: its endpoint a little outside the box, or a miss)."""
    rng = np.random.default_rng(0)
    refused = 0
    for r, a in zip(rng.uniform(0.4, 1.9, 60), rng.uniform(-40, 40, 60)):
        try:
            adapter.plan(r, np.deg2rad(a), 0.9)
        except RefusedTargetError as exc:
            refused += 1
            n = exc.nearest
            adapter.plan(n["r_m"], np.deg2rad(n["alpha_deg"]), n["h_m"])  # must not raise
            assert n["h_m"] == pytest.approx(0.9)  # the user's height kept: training targets share it
    assert refused > 20
    # some training targets are refused themselves, so the suggestion really is filtered
    assert 0 < int(adapter._accepted_training().sum()) < len(adapter.support.inputs)


def test_unreachable_landing_inside_the_hull_is_refused(adapter):
    # a landing radius the data covers at other heights, but at h = 0.9 m it needs R beyond 0.7 m
    with pytest.raises(OutOfManifoldError, match="outside the meta-parameter box"):
        adapter.plan(*FAR)


def test_allow_extrapolation_returns_a_flagged_plan(adapter):
    plan = adapter.plan(*FAR, allow_extrapolation=True)
    assert plan.extrapolated and plan.reasons and plan.R_m > 0.7


def test_arm_check_refuses_a_motion_the_arm_cannot_follow(adapter):
    with pytest.raises(UnreachableError, match="arm cannot execute") as err:
        adapter.plan(3.0, 0.0, 1.4, allow_extrapolation=True)
    # the refusal carries what the README says: the target (its height too) and a supported
    # target that plans
    assert err.value.target == pytest.approx({"r_m": 3.0, "alpha_deg": 0.0, "h_m": 1.4})
    assert set(err.value.nearest) == {"r_m", "alpha_deg", "h_m"}
    near = err.value.nearest
    assert not adapter.plan(near["r_m"], np.deg2rad(near["alpha_deg"]), near["h_m"]).extrapolated


@pytest.mark.parametrize("flag", ["no", "False", 0, 1, None, np.array([True])])
def test_a_flag_that_waives_a_check_must_be_a_bool(adapter, flag):
    # "no" is truthy: read from a config file as a string it would switch the refusal off
    with pytest.raises(ValidationError, match="allow_extrapolation must be True or False"):
        adapter.plan(*FAR, allow_extrapolation=flag)
    with pytest.raises(ValidationError, match="allow_extrapolation must be True or False"):
        adapter.plan_many([FAR[0]], [FAR[1]], [FAR[2]], allow_extrapolation=flag)
    if flag is not None:
        with pytest.raises(ValidationError, match="check_arm must be True, False or None"):
            adapter.plan(*FAR, allow_extrapolation=True, check_arm=flag)
    assert adapter.plan(*FAR, allow_extrapolation=np.bool_(True)).extrapolated


def test_an_empty_batch_is_refused_by_name(adapter):
    for on_refusal in ("raise", "flag"):
        with pytest.raises(ValidationError, match="no targets: r_m is empty"):
            adapter.plan_many([], [], [], on_refusal=on_refusal)


def test_one_plan_of_a_batch_by_integer_index(adapter, targets):
    batch = adapter.plan_many(*(t[:2] for t in targets))
    for i in (1, np.int64(0), -1):
        one = batch.trajectories(i)
        assert one.position.shape == (batch.trajectories().n_steps, 3)
        np.testing.assert_array_equal(one.position, batch.trajectories([int(i)]).position[0])
        np.testing.assert_array_equal(one.acceleration, batch.trajectories().acceleration[int(i)])


@pytest.mark.parametrize("bad", [(np.nan, 0.1, 0.9), (0.9, np.inf, 0.9), (0.9, 0.1, np.nan)])
def test_nan_is_refused(adapter, bad):
    with pytest.raises(ValueError):
        adapter.plan(*bad)


def test_kernel_map_needs_h(adapter):
    with pytest.raises(ValueError, match="h_m"):
        adapter.plan(0.9, 0.1)


def test_bundle_round_trip_plans_the_same(adapter, tmp_path):
    path = adapter.save(tmp_path / "adapter")
    back = Adapter.load(path)
    a, b = adapter.plan(*T1), back.plan(*T1)
    assert a.R_m == b.R_m and a.beta_rad == b.beta_rad
    np.testing.assert_array_equal(a.trajectory.position, b.trajectory.position)
    (path / "model.json").write_text((path / "model.json").read_text().replace('"ballistic"', '"drag"'))
    with pytest.raises(ModelFileError, match="checksum"):
        Adapter.load(path)


def test_joint_trajectory_message(adapter):
    msg = plan_joint_message(adapter.plan(*T1), stride=10)
    assert msg["joint_names"] == list(ROS_JOINT_NAMES)
    assert len(msg["points"]) == 501
    last = msg["points"][-1]["time_from_start"]
    assert last == {"sec": 5, "nanosec": 0}
    assert all(len(p["positions"]) == 6 and len(p["velocities"]) == 6 for p in msg["points"])


def test_cli_adapt_writes_outputs_and_refuses_cleanly(adapter, tmp_path, capsys):
    model = adapter.model.save(tmp_path / "map")
    csv, js, yml, png = (tmp_path / n for n in ("t.csv", "j.json", "j.yaml", "t.png"))
    r, a, h = T0
    args = ["--r-m", str(r), "--alpha-deg", str(np.rad2deg(a)), "--h-m", str(h)]
    assert main(["adapt", "--model", str(model), *args, "--json",
                 "--trajectory", str(csv), "--joint-trajectory", str(js), "--plot", str(png)]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["predicted_landing"]["r_m"] == pytest.approx(r, rel=0.01)
    header = csv.read_text().splitlines()[0]
    assert header.startswith("t_s,x_m,y_m,z_m")
    assert len(json.loads(js.read_text())["points"]) == 5001
    assert png.stat().st_size > 10_000
    assert main(["adapt", "--model", str(model), *args, "--joint-trajectory", str(yml), "--stride", "50"]) == 0
    assert yaml.safe_load(yml.read_text())["joint_names"] == list(ROS_JOINT_NAMES)
    capsys.readouterr()
    out2 = tmp_path / "refused.csv"
    assert main(["adapt", "--model", str(model), "--r-m", "3.0", "--alpha-deg", "0", "--h-m", "0.9",
                 "--trajectory", str(out2)]) == 2
    assert "refused" in capsys.readouterr().err
    assert not out2.exists()


def test_one_target_is_judged_as_in_a_batch(adapter, targets):
    # plan() takes a scalar path through the checks: same flags and words as the batch's
    r, a, h = (x[:4] for x in targets)
    r = np.append(r, [FAR[0], 3.0])
    a = np.append(a, [FAR[1], 0.0])
    h = np.append(h, [FAR[2], 0.9])
    batch = adapter.plan_many(r, a, h, on_refusal="flag")
    assert batch.refused[-2:].all() and not batch.refused[:4].any()
    for i in range(len(r)):
        one = adapter.plan_many(r[i], a[i], h[i], on_refusal="flag")
        assert bool(one.refused[0]) == bool(batch.refused[i])
        assert bool(one.outside_box[0]) == bool(batch.outside_box[i])
        assert one.reasons[0] == batch.reasons[i]
        np.testing.assert_allclose(one.predicted_landing_m[0], batch.predicted_landing_m[i], atol=1e-12)
