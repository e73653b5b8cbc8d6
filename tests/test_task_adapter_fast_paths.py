"""The run-time paths the generic TaskAdapter takes for one plain target, against their
vectorised references: the throw task's and a library member's forward model and landmarks on
Python floats, the support's scalar inside test, the kernel map's scalar prediction and a single
TDMP motion as one product. Each must give the reference's numbers (bit for bit where the
arithmetic is the same, to round-off where it is not) and leave every refusal to the checked
array path, which names the problem."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmpmanifold.core.adapter import TaskAdapter
from dmpmanifold.core.support import TrainingSupport
from dmpmanifold.core.task_map import TaskMap
from dmpmanifold.errors import ValidationError
from dmpmanifold.tasks.throw.flight import FLIGHT_MODELS
from dmpmanifold.tasks.throw.members import ThrowMember, simulate_member_dataset
from dmpmanifold.tasks.throw.task import ThrowTask
from dmpmanifold.tasks.throw.throw import endpoint_position


#: far, low endpoints whose release lies below the landing plane (no outcome): the single
#: throw's, and the far members' (their typical throw releases higher)
LOW = {"task": [[0.69, -0.5, 0.01], [0.7, 0.0, 0.03], [0.72, 0.5, 0.01]],
       "member": [[0.85, 0.0, 0.005], [0.85, 0.2, 0.02], [0.9, -0.2, 0.01]]}


def _meta(rng: np.random.Generator, n: int, aim_rad: float = 0.0, kind: str = "task") -> np.ndarray:
    """(n + 3, 3) throws (R_m, beta_rad, h_m) around the meta box, the last three far and low."""
    around = np.column_stack([rng.uniform(0.3, 0.72, n), rng.uniform(-1.5, 1.5, n), rng.uniform(0.02, 1.6, n)])
    meta = np.vstack([around, LOW[kind]])
    meta[:, 1] += aim_rad
    return meta


@pytest.mark.parametrize("flight", FLIGHT_MODELS)
@pytest.mark.parametrize("kind", ["task", "member"])
def test_forward_of_one_throw_is_its_outcomes_row(flight, kind):
    task = ThrowTask(flight) if kind == "task" else ThrowMember("far_l57", flight=flight)
    meta = _meta(np.random.default_rng(3), 200, getattr(task, "aim_rad", 0.0), kind)
    ref = task.outcomes(meta)  # (200, 2)
    got = np.array([task.forward(m) for m in meta])
    assert np.isnan(ref).any()  # the sample holds throws that never fly: both paths say NaN
    np.testing.assert_array_equal(np.isnan(got), np.isnan(ref))
    np.testing.assert_allclose(got, ref, rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("kind", ["task", "member"])
@pytest.mark.parametrize("bad", [[-0.6, 0.0, 0.9], [0.6, np.nan, 0.9], [0.6, 0.0, np.inf], [0.6, 1.6, 0.9]])
def test_forward_leaves_a_bad_throw_to_the_checked_path(kind, bad):
    task = ThrowTask() if kind == "task" else ThrowMember("far_c0")
    with pytest.raises(ValidationError, match="R_m|beta|h_m|NaN|infinite|finite"):
        task.forward(np.array(bad))


def test_attenuated_forward_far_beyond_R_max_is_refused_by_name():
    # Eq. 6's factor overflows: the scalar path must not return inf or raise OverflowError
    with pytest.raises(ValidationError, match="Eq. 6"):
        ThrowTask("attenuated").forward(np.array([30.0, 0.0, 0.9]))


def test_member_landmarks_on_floats_are_the_array_path_bit_for_bit():
    rng = np.random.default_rng(5)
    for name in ("near_r72", "far_c0", "far_l57"):
        member = ThrowMember(name)
        for m in _meta(rng, 100, member.aim_rad):
            goal = member.landmarks(m).goal
            local = member.to_local(m)
            R, _, h = member._check_meta(local)
            ref = endpoint_position(R[0], local[0, 1] + member.aim_rad, h[0])
            np.testing.assert_array_equal(goal, ref)
            np.testing.assert_array_equal(member.landmarks(m).start, member.typical.start)
        with pytest.raises(ValidationError):  # |local beta| >= 90 deg: the array path refuses it
            member.landmarks(np.array([0.6, member.aim_rad + 1.6, 0.9]))


@pytest.fixture(scope="module")
def support() -> TrainingSupport:
    X = np.random.default_rng(0).uniform([0.5, -40.0, 0.4], [1.8, 40.0, 1.4], size=(60, 3))
    return TrainingSupport(X, ("r_m", "alpha_deg", "h_m"))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-1.0, 2.0), min_size=3, max_size=3))
def test_surely_inside_implies_both_vectorised_tests(support, z):
    x = (support.low + np.array(z) * support.scale).tolist()
    X = np.array([x])
    if support.surely_inside(x):
        assert support.in_range(X)[0] and support.in_hull(X)[0]


def test_surely_inside_accepts_the_interior_and_defers_at_the_boundary(support):
    centre = support.inputs.mean(axis=0).tolist()
    assert support.surely_inside(centre)
    # the last point in_hull accepts on the ray from the centre through a vertex (bisection to
    # round-off): inside by less than the margin, so left to the vectorised test
    c, d = np.array(centre), support.inputs[np.argmax(support.inputs[:, 0])] - np.array(centre)
    lo, hi = 0.0, 2.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if support.in_hull((c + mid * d)[None])[0] else (lo, mid)
    edge = (c + lo * d).tolist()
    assert support.in_hull(np.array([edge]))[0]
    assert not support.surely_inside(edge)
    assert support.surely_inside((c + (lo - 1e-6) * d).tolist())  # a hair further in: decided here


@pytest.fixture(scope="module")
def member_adapter() -> TaskAdapter:
    member = ThrowMember("far_l28p5")
    data = simulate_member_dataset(member, "factorial", q=5)
    return TaskAdapter(TaskMap(member).fit(data))


def test_predict_row_is_predict_to_round_off(member_adapter):
    tm = member_adapter.task_map
    X = tm.train_inputs_ + 0.01  # (n, k) table units, near the training targets
    ref = np.asarray(tm.estimator_.predict(X))
    got = np.array([tm.predict_row(x) for x in X])
    np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-12)


def test_one_rollout_fast_is_the_batch_row_bit_for_bit(member_adapter):
    tdmp = member_adapter.tdmp
    start = tdmp.typical_start
    rng = np.random.default_rng(2)
    for _ in range(10):
        goal = start + rng.normal(size=3) * 0.3
        one = tdmp.rollout_fast(start, goal)
        batch = tdmp.rollout_fast(start[None], goal[None])
        for q in ("position", "velocity", "acceleration"):
            np.testing.assert_array_equal(getattr(one, q), getattr(batch, q)[0])
        np.testing.assert_allclose(one.position, tdmp.rollout(start, goal).position, rtol=0, atol=1e-9)


def test_member_plan_predicts_what_its_forward_model_gives(member_adapter):
    plan = member_adapter.plan(r_m=1.2, alpha_deg=20.0)
    task = member_adapter.task
    y = task.task_space.from_si(task.outcomes(plan.meta_si[None])[0][None])[0]
    np.testing.assert_allclose([plan.predicted["r_m"], plan.predicted["alpha_deg"]], y, rtol=1e-13)
    np.testing.assert_array_equal(plan.goal, task.landmarks(plan.meta_si).goal)
    np.testing.assert_array_equal(plan.weights, task.tdmp.transform_matrices(plan.start, plan.goal)
                                  @ member_adapter.tdmp.typical_weights)
