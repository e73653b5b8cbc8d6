"""The generic task library (core/library.py) on a toy task defined here: two members covering
two overlapping halves of a 2-D task space."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from dmpmanifold.core.adapter import TaskAdapter
from dmpmanifold.core.library import MEMBER_COLUMN, LibraryAdapter, TaskLibrary, is_task_library
from dmpmanifold.core.task import OutcomeTolerance, Task, register_task
from dmpmanifold.core.task_map import TaskMap
from dmpmanifold.errors import ModelFileError, OutOfManifoldError, OutOfRangeError, ValidationError
from toy_tasks import WarpedReach

# the left member covers x in [0, 1.2], the right one [0.8, 2.0]; y in [0, 1] for both
HALVES = {"left": (0.0, 1.2), "right": (0.8, 2.0)}


class HalfTask(WarpedReach):
    """The warped reach over one half of the goals' x range (``side``)."""

    name = "toy_half"

    def __init__(self, side: str = "left") -> None:
        if side not in HALVES:
            raise ValidationError(f"side must be one of {sorted(HALVES)}, got {side!r}")
        self.side = side
        super().__init__(HALVES[side])

    def options(self):
        return {"side": self.side}


register_task("toy_half", HalfTask, replace=True)


def _table(task: HalfTask, n: int = 7) -> pd.DataFrame:
    lo, hi = task.meta_space.low, task.meta_space.high
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n), indexing="ij")
    meta = np.column_stack([gx.ravel(), gy.ravel()])
    out = np.array([task.forward(m) for m in meta])
    return pd.DataFrame({"gx_m": meta[:, 0], "gy_m": meta[:, 1], "x_m": out[:, 0], "y_m": out[:, 1]})


@pytest.fixture(scope="module")
def library() -> TaskLibrary:
    tasks = {side: HalfTask(side) for side in HALVES}
    return TaskLibrary(tasks).fit({side: _table(t) for side, t in tasks.items()})


def test_the_member_whose_support_holds_the_target_is_chosen(library):
    ad = LibraryAdapter(library)
    assert ad.plan(x_m=0.3, y_m=0.5).member == "left"
    assert ad.plan(x_m=1.7, y_m=0.5).member == "right"
    # both hold x = 0.9: the left one holds it deeper (margin 0.25 of its span vs ~0.08)
    p = ad.plan(x_m=0.9, y_m=0.5)
    assert p.member == "left" and list(p.why["candidates"]) == ["left", "right"]
    assert p.why["rule"] == "margin" and p.why["score"] == pytest.approx(p.why["candidates"]["left"]["margin"])
    assert p.why["candidates"]["left"]["margin"] > p.why["candidates"]["right"]["margin"] > 0
    d = p.to_dict()
    assert d["member"] == "left" and "meta" in d and set(d["meta"]) == {"gx_m", "gy_m"}
    json.dumps(d)  # JSON-ready
    # the member's own plan, unchanged (at the library's default: one refine step, the toy has a forward model)
    assert p.plan.refine_steps == 1
    np.testing.assert_array_equal(p.plan.meta_si, TaskMapPlan(library["left"], x_m=0.9, y_m=0.5, refine=1))


def TaskMapPlan(task_map, **target):
    return TaskAdapter(task_map).plan(**target).meta_si


def test_error_rule_is_deterministic_and_closes_the_loop(library):
    ad = LibraryAdapter(library, rule="error")
    a, b = ad.plan(x_m=0.95, y_m=0.4), ad.plan(x_m=0.95, y_m=0.4)
    assert a.member == b.member and a.why == b.why
    errs = [c["error"] for c in a.why["candidates"].values()]
    assert errs == sorted(errs)


def test_refusal_names_the_nearest_supported_target_over_all_members(library):
    ad = LibraryAdapter(library)
    with pytest.raises(OutOfManifoldError) as e:
        ad.plan(x_m=2.6, y_m=0.5)
    assert e.value.member == "right"
    # the right member's training target at the far edge, level with the target (y 0.5)
    assert e.value.nearest == pytest.approx({"x_m": 2.0125, "y_m": 0.6})
    assert "nearest supported target" in str(e.value) and "right" in str(e.value)
    with pytest.raises(OutOfManifoldError) as e:
        ad.plan(x_m=-0.7, y_m=0.5)
    assert e.value.member == "left" and e.value.nearest["x_m"] == pytest.approx(0.0, abs=0.06)
    with pytest.raises(ValidationError, match="unknown parameter"):
        ad.plan(x_m=0.5, y_m=0.5, z_m=1.0)


def test_save_load_round_trip_gives_identical_plans(library, tmp_path):
    path = library.save(tmp_path / "lib")
    assert is_task_library(path)
    back = TaskLibrary.load(path)
    assert back.names == library.names
    a, b = LibraryAdapter(library), LibraryAdapter(back)
    for target in ({"x_m": 0.3, "y_m": 0.2}, {"x_m": 0.9, "y_m": 0.5}, {"x_m": 1.8, "y_m": 0.9}):
        pa, pb = a.plan(**target), b.plan(**target)
        assert pa.member == pb.member and pa.why == pb.why
        np.testing.assert_array_equal(pa.plan.meta_si, pb.plan.meta_si)
        np.testing.assert_array_equal(pa.motion.position, pb.motion.position)
    library.save(path)  # a library folder is replaced


def test_tampered_or_swapped_files_are_refused(library, tmp_path):
    path = library.save(tmp_path / "lib")
    index = path / "library.json"
    good = index.read_text()
    rec = json.loads(good)
    rec["members"] = rec["members"][::-1]
    index.write_text(json.dumps(rec))
    with pytest.raises(ModelFileError, match="checksum"):
        TaskLibrary.load(path)
    rec = json.loads(good)
    rec["members"][0]["folder"] = "../elsewhere"
    index.write_text(json.dumps(rec))
    with pytest.raises(ModelFileError):
        TaskLibrary.load(path)
    index.write_text(good)
    # a member's model swapped for the other member's
    left, right = path / "members" / "left" / "model.json", path / "members" / "right" / "model.json"
    left.write_bytes(right.read_bytes())
    with pytest.raises(ModelFileError, match="not the one the index records"):
        TaskLibrary.load(path)
    index.write_text("{not json")
    with pytest.raises(ModelFileError):
        TaskLibrary.load(path)
    with pytest.raises(ModelFileError):
        TaskLibrary.load(tmp_path / "nothing")


def test_one_table_with_a_member_column_and_bad_inputs(library, tmp_path):
    tasks = {side: HalfTask(side) for side in HALVES}
    table = pd.concat([_table(t).assign(**{MEMBER_COLUMN: s}) for s, t in tasks.items()], ignore_index=True)
    lib = TaskLibrary(tasks).fit(table)
    np.testing.assert_allclose(lib["right"].train_inputs_, library["right"].train_inputs_)
    with pytest.raises(ValidationError, match="unknown member"):
        TaskLibrary(tasks).fit(table.assign(**{MEMBER_COLUMN: "middle"}))
    with pytest.raises(ValidationError, match="missing"):
        TaskLibrary(tasks).fit({"left": _table(tasks["left"])})
    with pytest.raises(ValidationError, match="member name"):
        TaskLibrary({"../x": tasks["left"]})
    with pytest.raises(ValidationError, match="needs a fitted"):
        LibraryAdapter(TaskLibrary(tasks))
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep")
    with pytest.raises(ValidationError, match="refusing to replace"):
        library.save(foreign)
    assert (foreign / "notes.txt").read_text() == "keep"


def test_every_members_support_test_and_margin_at_once_agree_with_each_member(library):
    """The stacked test equals each member's own range-and-hull test; the margin is the distance
    to the nearest face of the range box or hull facet, in the member's standardised units."""
    from scipy.spatial import ConvexHull

    ad = LibraryAdapter(library)
    rng = np.random.default_rng(4)
    X = np.column_stack([rng.uniform(-0.3, 2.4, 400), rng.uniform(-0.2, 1.3, 400)])  # (400, 2), inside and out
    X[:8] = [[0.0, 0.0], [1.2, 1.0], [0.8, 0.5], [2.0125, 0.6], [0.9, 0.5], [1.0, 0.0], [0.5, 1.1], [1.6, 1.15]]
    for x in X:
        holds, margins = ad._stack.holds_and_margins(x)
        for i, name in enumerate(ad._names):
            sup = ad.adapters[name].support
            assert holds[i] == bool(sup.in_range(x[None])[0] and sup.in_hull(x[None])[0]), (name, x)
            z = (x - sup.low) / sup.scale
            hull = ConvexHull((sup.inputs - sup.low) / sup.scale)
            # distance to each facet's line, by its two vertices (not Qhull's equations)
            d_facets = []
            for a, b in hull.points[hull.simplices]:
                n = np.array([b[1] - a[1], a[0] - b[0]]) / np.linalg.norm(b - a)
                centre = hull.points[hull.vertices].mean(axis=0)
                n = n if n @ (centre - a) < 0 else -n  # outward
                d_facets.append(-(n @ (z - a)))
            expected = max(0.0, min(np.min(np.minimum(z, 1 - z)), min(d_facets)))
            assert margins[i] == pytest.approx(expected, abs=1e-12), (name, x)


def test_a_refine_step_evaluates_its_differences_in_one_batched_forward_call(library):
    """The refined plan's meta parameters land on the target (Gauss-Newton through the forward
    model), its prediction is the forward model at them, and each step is one batched call."""
    ad = LibraryAdapter(library)
    task = library["left"].task
    calls = []
    original = type(task).outcomes

    def counting(self, meta_si):
        calls.append(np.asarray(meta_si).shape)
        return original(self, meta_si)

    type(task).outcomes = counting
    try:
        p = ad.plan(x_m=0.4, y_m=0.6, refine=3)
    finally:
        type(task).outcomes = original
    assert p.member == "left"
    steps = p.plan.refine_steps
    assert 1 <= steps <= 3
    # each step: the point and its 2 x 2 central differences in one call; then the last point
    assert calls[:steps] == [(5, 2)] * steps and set(calls[steps:]) <= {(1, 2), (5, 2)}
    y = task.forward(p.plan.meta_si)
    assert p.plan.predicted == {"x_m": pytest.approx(y[0], abs=0), "y_m": pytest.approx(y[1], abs=0)}
    assert y == pytest.approx([0.4, 0.6], abs=1e-10)


# ----------------------------------------------------------------------------- outcome tolerance
class BiasedHalfTask(HalfTask):
    """HalfTask whose forward model lands 0.05 m long in x where the goal's gx < 0.1 or > 0.9:
    fitted on HalfTask's data, its map's plans miss there. No outcome tolerance: a user task as
    it was written before the check existed."""

    name = "toy_half_biased"

    def forward(self, meta_si):
        y = super().forward(meta_si)
        gx = float(np.asarray(meta_si, float)[0])
        return y + np.array([0.05 if (gx < 0.1 or gx > 0.9) else 0.0, 0.0])


class StrictHalfTask(BiasedHalfTask):
    """BiasedHalfTask declaring an outcome tolerance: 0.01 m in x, 5 % in y."""

    name = "toy_half_strict"
    outcome_tolerance = OutcomeTolerance(absolute={"x_m": 0.01}, relative={"y_m": 0.05})


def _fitted(task: HalfTask) -> TaskMap:
    return TaskMap(task).fit(_table(HalfTask(task.side)))  # the unbiased data: the map misses where biased


def test_a_task_without_a_tolerance_plans_a_miss_as_before():
    plan = TaskAdapter(_fitted(BiasedHalfTask("left"))).plan(x_m=0.05, y_m=0.5)
    assert plan.predicted["x_m"] - 0.05 == pytest.approx(0.05, abs=0.02)  # lands ~5 cm long: planned anyway
    assert plan.flags == () and not plan.flagged and "flags" not in plan.to_dict()
    # the same numbers as the task that declares a tolerance planned with the check waived
    strict = TaskAdapter(_fitted(StrictHalfTask("left"))).plan(x_m=0.05, y_m=0.5, allow_miss=True)
    np.testing.assert_array_equal(strict.meta_si, plan.meta_si)
    np.testing.assert_array_equal(strict.motion.position, plan.motion.position)
    assert strict.predicted == plan.predicted


def test_a_declared_tolerance_refuses_a_miss_naming_parameter_prediction_target_and_tolerance():
    ad = TaskAdapter(_fitted(StrictHalfTask("left")))
    with pytest.raises(OutOfManifoldError) as info:
        ad.plan(x_m=0.05, y_m=0.5)
    exc = info.value
    predicted = exc.predicted["x_m"]
    shown = f"{predicted:g}"
    assert str(exc).startswith("target not supported: the plan's predicted outcome misses the target beyond the "
                               f"task's tolerance: x_m predicted {shown} for the target 0.05 (off by ")
    assert f"{abs(predicted - 0.05):.3g} m, tolerance 0.01 m)" in str(exc) and "y_m" not in exc.reason
    assert "nearest supported target: x_m=" in str(exc) and exc.target == {"x_m": 0.05, "y_m": 0.5}
    # unrefined, the refusal names the remedy a forward model offers
    assert "(planned with refine=0: refine steps through the forward model may close the miss)" in exc.reason
    # the nearest training target (gx 0) misses too; the suggestion is the nearest that plans (gx 0.2)
    assert exc.nearest == pytest.approx({"x_m": 0.2 + 0.05 * 0.25, "y_m": 0.5 + 0.05 * 0.2})
    assert not ad.plan(exc.nearest).flagged
    # a target the map plans within the tolerance: no flag, no refusal
    assert not ad.plan(x_m=0.5, y_m=0.5).flagged
    # waived: the same plan, flagged with the refusal's reason
    flagged = ad.plan(x_m=0.05, y_m=0.5, allow_miss=True)
    assert flagged.flagged and flagged.flags == (exc.reason,) and flagged.to_dict()["flags"] == [exc.reason]
    assert flagged.predicted == exc.predicted
    with pytest.raises(ValidationError, match="allow_miss must be True or False"):
        ad.plan(x_m=0.05, y_m=0.5, allow_miss="no")  # truthy, and would waive the check


def test_a_relative_tolerance_is_a_fraction_of_the_target():
    class Tight(HalfTask):
        name = "toy_half_tight"
        outcome_tolerance = OutcomeTolerance(relative={"y_m": 1e-9})  # the map cannot meet this anywhere

    with pytest.raises(OutOfManifoldError, match=r"y_m predicted .* for the target 0.5 \(off by .* %, "
                                                 r"tolerance 1e-07 %\)") as info:
        TaskAdapter(_fitted(Tight("left"))).plan(x_m=0.5, y_m=0.5)
    assert info.value.nearest_meets is False  # no training target meets it: the nearest is named anyway


@pytest.mark.parametrize("kwargs, match", [
    ({}, "name at least one task parameter"),
    ({"absolute": {"x_m": 0.1}, "relative": {"x_m": 0.1}}, "both as absolute and as relative"),
    ({"absolute": {"x_m": 0.0}}, r"absolute\['x_m'\] must be a finite number > 0"),
    ({"relative": {"x_m": -0.1}}, "must be a finite number > 0"),
    ({"absolute": {"x_m": float("nan")}}, "must be a finite number > 0"),
    ({"absolute": {"x_m": True}}, "must be a finite number > 0"),
    ({"absolute": {"x_m": "0.1"}}, "must be a finite number > 0"),
    ({"absolute": {"x": 0.1}}, "no unit suffix"),
    ({"absolute": [("x_m", 0.1)]}, "must be a mapping"),
])
def test_a_malformed_tolerance_is_refused(kwargs, match):
    with pytest.raises(ValidationError, match=match):
        OutcomeTolerance(**kwargs)


def test_a_tolerance_the_adapter_cannot_check_is_refused_when_the_adapter_is_built():
    class Unknown(HalfTask):
        name = "toy_half_unknown"
        outcome_tolerance = OutcomeTolerance(absolute={"z_m": 0.1})

    class NoForward(HalfTask):
        name = "toy_half_noforward"
        forward = Task.forward
        outcome_tolerance = OutcomeTolerance(absolute={"x_m": 0.1})

    class NotATolerance(HalfTask):
        name = "toy_half_dict"
        outcome_tolerance = {"x_m": 0.1}

    for cls, match in ((Unknown, r"names \['z_m'\], which are not among its task parameters"),
                       (NoForward, "declares an outcome tolerance but has no forward model"),
                       (NotATolerance, "outcome_tolerance must be an OutcomeTolerance or None, got dict")):
        task_map = TaskMap(cls("left")).fit(_table(HalfTask("left")))
        with pytest.raises(ValidationError, match=match):
            TaskAdapter(task_map)


@pytest.fixture(scope="module")
def strict_library() -> TaskLibrary:
    """The left member misses where gx < 0.1 or > 0.9 and says so (a tolerance); the right one plans."""
    return TaskLibrary.from_maps({"left": _fitted(StrictHalfTask("left")), "right": _fitted(HalfTask("right"))})


def test_a_library_hands_a_missed_target_to_the_next_candidate(strict_library):
    ad = LibraryAdapter(strict_library)
    p = ad.plan(x_m=0.95, y_m=0.5)  # both hold it, the left one deeper; its plan misses x by ~5 cm
    assert list(p.why["candidates"]) == ["left", "right"] and p.member == "right"
    assert list(p.why["skipped"]) == ["left"] and "x_m predicted" in p.why["skipped"]["left"]
    assert not p.plan.flagged
    np.testing.assert_array_equal(p.plan.meta_si, TaskMapPlan(strict_library["right"], x_m=0.95, y_m=0.5, refine=1))
    # waived: the first candidate's plan, flagged, as the library chose before the check
    waived = ad.plan(x_m=0.95, y_m=0.5, allow_miss=True)
    assert waived.member == "left" and waived.plan.flagged and waived.why["skipped"] == {}
    assert waived.to_dict()["flags"] == list(waived.plan.flags)
    # where the left one plans within its tolerance it is still the choice
    assert ad.plan(x_m=0.5, y_m=0.5).member == "left"


def test_a_library_refuses_a_target_every_candidate_misses_with_a_nearest_that_plans(strict_library):
    ad = LibraryAdapter(strict_library)
    with pytest.raises(OutOfManifoldError) as info:
        ad.plan(x_m=0.05, y_m=0.5)  # only the left member holds it, and its plan misses
    exc = info.value
    assert str(exc).startswith("target not supported: the only member whose support holds the target, 'left', "
                               "refuses it: the plan's predicted outcome misses the target beyond the task's "
                               "tolerance: x_m predicted ")
    assert str(exc).endswith("(member 'left')") and exc.member == "left"
    assert exc.nearest == pytest.approx({"x_m": 0.2125, "y_m": 0.51})
    assert ad.plan(exc.nearest).member == "left"


def test_the_library_names_a_real_nearest_target_for_a_huge_one(library):
    ad = LibraryAdapter(library)
    for x in (1e308, -1e308, 1e200):
        with pytest.raises(OutOfManifoldError) as info:
            ad.plan(x_m=x, y_m=0.5)
        exc = info.value
        # (the squared distances overflowed to inf: no member was nearer, the nearest was NaN)
        assert exc.member == ("right" if x > 0 else "left"), x
        assert all(np.isfinite(v) for v in exc.nearest.values()) and "nan" not in str(exc)


def _planned(adapter, X, refine):
    """(n,) bool: whether ``adapter.plan`` (a task's or a library's) plans each (x_m, y_m) row of
    ``X`` with ``refine`` steps, or refuses it (OutOfManifoldError); any other error fails the test."""
    planned = []
    for x, y in X:
        try:
            adapter.plan(x_m=float(x), y_m=float(y), refine=refine)
            planned.append(True)
        except OutOfManifoldError:
            planned.append(False)
    return np.array(planned)


@pytest.mark.parametrize("refine", [0, 1, 3])
def test_supports_is_what_plan_accepts(strict_library, refine):
    """LibraryAdapter.supports (vectorised per member: the map, the Gauss-Newton steps and the
    forward model on arrays) says for many targets what plan() does with each."""
    ad = LibraryAdapter(strict_library)
    xx, yy = np.meshgrid(np.linspace(-0.1, 2.2, 24), np.linspace(-0.1, 1.2, 14), indexing="ij")
    X = np.column_stack([xx.ravel(), yy.ravel()])
    got = ad.supports(X, refine)
    np.testing.assert_array_equal(got, _planned(ad, X, refine))
    assert got.any() and not got.all()
    # some targets a member's support holds are refused all the same: their plans miss the tolerance
    held = np.array([bool(ad.candidates(x_m=float(x), y_m=float(y))) for x, y in X])
    assert (held & ~got).any()


class WallHalfTask(HalfTask):
    """HalfTask with a wall at gy = 0.8: a goal beyond it stops there, so its outcome depends on
    gx alone -- a refine step's Jacobian has rank 1 (both task parameters move with gx only)."""

    name = "toy_half_wall"
    outcome_tolerance = OutcomeTolerance(absolute={"x_m": 1e-5, "y_m": 5e-4})

    def forward(self, meta_si):
        g = np.asarray(meta_si, float)
        return super().forward(np.array([g[0], min(g[1], 0.8)]))


def test_the_batched_tolerance_check_steps_as_plan_where_the_jacobian_is_rank_deficient():
    """outcomes_within_tolerance (the floor shading's, LibraryAdapter.supports') takes plan()'s
    least-squares step also where the Jacobian is rank-deficient: the minimum-norm one, which
    moves gx onto a target on the wall. (A solve of the normal equations there gave an
    arbitrary step, and the batch refused targets that plan() accepts.)"""
    task = WallHalfTask("left")
    ad = TaskAdapter(TaskMap(task).fit(_table(HalfTask("left"))))
    # targets on the wall, just inside the data's hull: reachable with any gy >= 0.8
    X = np.array([task.forward(np.array([gx, 0.9])) for gx in np.linspace(0.02, 1.18, 40)])
    X[:, 1] -= 1e-6
    meta = ad.task_map.predict(X)  # (n, 2) the map's goals: beyond the wall
    assert np.all(meta[:, 1] > 0.8 + 1e-5)
    planned = [not ad.plan(x_m=x, y_m=y, refine=1).flagged for x, y in X]  # a miss would raise
    assert all(planned)
    one_by_one = [bool(ad.outcomes_within_tolerance(x[None, :], 1)[0]) for x in X]
    assert one_by_one == planned
    np.testing.assert_array_equal(ad.outcomes_within_tolerance(X, 1), planned)
    # unrefined most miss: the step is what plans them
    assert ad.outcomes_within_tolerance(X, 0).mean() < 0.5


def test_lstsq_steps_are_lstsq_row_by_row_rank_deficient_rows_too():
    from dmpmanifold.core.adapter import _lstsq_steps

    rng = np.random.default_rng(3)
    J = rng.normal(size=(60, 2, 3))
    J[:20, :, 1:] = 0.0  # rank 1: both rows move with the first column only
    J[20:30, 1] = 0.3 * J[20:30, 0]  # proportional rows, to round-off
    J[30:35] = 0.0
    r = rng.normal(size=(60, 2))
    want = np.array([np.linalg.lstsq(j, v, rcond=None)[0] for j, v in zip(J, r)])
    np.testing.assert_allclose(_lstsq_steps(J, r), want, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(_lstsq_steps(J[:1], r[:1]), want[:1], rtol=0, atol=0)


def test_a_library_plans_with_one_refine_step_by_default_when_every_member_has_a_forward_model(strict_library):
    """LibraryAdapter's default refine is dmpmanifold adapt's and the app's: one Gauss-Newton
    step when every member's task has a forward model (unrefined, a plan that misses the
    outcome tolerance is refused more often), for plan, supports and nearest alike; else 0."""
    ad = LibraryAdapter(strict_library)
    assert ad.default_refine == 1
    with pytest.raises(OutOfManifoldError, match="planned with refine=0"):
        ad.plan(x_m=0.1, y_m=0.5, refine=0)  # the left member's map misses it unrefined
    p = ad.plan(x_m=0.1, y_m=0.5)
    assert p.member == "left" and p.plan.refine_steps == 1 and not p.plan.flagged
    np.testing.assert_array_equal(p.plan.meta_si, ad.plan(x_m=0.1, y_m=0.5, refine=1).plan.meta_si)
    xx, yy = np.meshgrid(np.linspace(-0.1, 2.2, 24), np.linspace(-0.1, 1.2, 14), indexing="ij")
    X = np.column_stack([xx.ravel(), yy.ravel()])
    np.testing.assert_array_equal(ad.supports(X), ad.supports(X, 1))
    assert (ad.supports(X) & ~ad.supports(X, 0)).any()
    for x in (np.array([-0.5, 0.5]), np.array([0.05, 0.5])):
        assert ad.nearest(x) == ad.nearest(x, 1)
    for bad in (True, -1, 1.0, "1"):
        with pytest.raises(ValidationError, match="refine must be an integer"):
            ad.plan(x_m=0.1, y_m=0.5, refine=bad)

    class Unmodelled(HalfTask):
        name = "toy_half_unmodelled"
        forward = Task.forward

    bare = LibraryAdapter(TaskLibrary.from_maps({"left": TaskMap(Unmodelled("left")).fit(_table(HalfTask("left"))),
                                                 "right": _fitted(HalfTask("right"))}))
    assert bare.default_refine == 0  # one member has no forward model to step through
    q = bare.plan(x_m=0.3, y_m=0.5)
    assert q.member == "left" and q.plan.refine_steps == 0 and q.plan.predicted is None
    with pytest.raises(ValidationError, match="refine needs a forward model"):
        bare.plan(x_m=0.3, y_m=0.5, refine=1)


# ----------------------------------------------------------------------------- a map answer the task cannot throw
class DomainHalfTask(HalfTask):
    """The left HalfTask whose forward model is defined for goals gx <= 0.9 only (a physical
    limit, as the throw's |beta| < 90 deg): beyond it, ``refuses`` says how -- an
    :class:`OutOfRangeError` in the task's words, or no outcome (NaN). Fitted on HalfTask's data
    up to gx = 1.2, its map answers goals past the limit for targets its support holds."""

    name = "toy_half_domain"
    outcome_tolerance = OutcomeTolerance(absolute={"x_m": 0.02, "y_m": 0.02})
    refuses = "raise"

    def forward(self, meta_si):
        g = np.asarray(meta_si, float)
        if g[0] > 0.9:
            if self.refuses == "raise":
                raise OutOfRangeError("gx_m must be <= 0.9 m (the toy's reach)", name="gx_m")
            return np.full(2, np.nan)
        return super().forward(g)


class NaNHalfTask(DomainHalfTask):
    name = "toy_half_nan"
    refuses = "nan"


@pytest.mark.parametrize("cls, reason", [
    (DomainHalfTask, "as outside its domain: gx_m must be <= 0.9 m (the toy's reach)"),
    (NaNHalfTask, "the task's forward model gives no outcome for"),
], ids=["raises", "nan"])
@pytest.mark.parametrize("refine", [0, 1])
def test_a_held_target_whose_map_answer_the_task_cannot_throw_is_refused_not_an_error(cls, reason, refine):
    """A sparse map can answer meta parameters outside the task's domain for a target its
    support holds (a 2-level throw library's near member answered h_m = -0.59 m at r = 1 m,
    60 deg). plan() used to let the task's OutOfRangeError (or the forward model's NaN, as a
    ValidationError) escape: `dmpmanifold adapt` said "error: R_m and h_m must be > 0 and
    |beta| < 90 deg" about the user's r and alpha, and a library did not try its next member.
    Now it is a refusal naming the map's answer, with a nearest target that plans."""
    ad = TaskAdapter(TaskMap(cls("left")).fit(_table(HalfTask("left"))))
    assert ad.task_map.predict(np.array([[0.97, 0.5]]))[0, 0] > 0.9  # held, and the map answers past the limit
    with pytest.raises(OutOfManifoldError) as info:
        ad.plan(x_m=0.97, y_m=0.5, refine=refine)
    exc = info.value
    assert str(exc).startswith("target not supported: ") and reason in exc.reason
    assert "the map's meta parameters for it (gx_m=" in exc.reason and exc.target == {"x_m": 0.97, "y_m": 0.5}
    assert not ad.plan(exc.nearest, refine=refine).flagged  # the suggestion plans
    # what supports() and the floor shading say of it: not supported, as plan() says
    assert not ad.outcomes_within_tolerance(np.array([[0.97, 0.5]]), refine)[0]
    # a library hands it to the member that plans it
    lib = LibraryAdapter(TaskLibrary.from_maps({"left": ad.task_map, "right": _fitted(HalfTask("right"))}))
    p = lib.plan(x_m=0.97, y_m=0.5, refine=refine)
    assert p.member == "right" and list(p.why["skipped"]) == ["left"] and reason in p.why["skipped"]["left"]
    # and a target only this member holds: the library's refusal names it, not an error
    with pytest.raises(OutOfManifoldError, match="the only member whose support holds the target, 'left'"):
        LibraryAdapter(TaskLibrary.from_maps({"left": ad.task_map})).plan(x_m=0.97, y_m=0.5, refine=refine)


@pytest.mark.parametrize("cls", [DomainHalfTask, NaNHalfTask], ids=["raises", "nan"])
def test_evaluation_scores_the_rows_with_an_outcome_and_lists_the_others(cls):
    """evaluate_task_map (`dmpmanifold evaluate`) re-throws each row's predicted meta
    parameters: a row the task cannot throw used to fail the whole evaluation (the throw's
    "R_m and h_m must be > 0 and |beta| < 90 deg"); now it is listed, and the task errors are
    those of the other rows."""
    from dmpmanifold.core.evaluation import evaluate_task_map, parameter_errors

    task = cls("left")
    task_map = TaskMap(task).fit(_table(HalfTask("left")))
    test = _table(HalfTask("left"), n=6)  # goals up to gx = 1.2: the map answers past 0.9 for some rows
    rep = evaluate_task_map(task_map, test)
    X = test[["x_m", "y_m"]].to_numpy()
    P = task_map.predict(X)
    beyond = np.flatnonzero(P[:, 0] > 0.9)
    assert 0 < len(beyond) < len(test) and rep["rows_without_outcome"] == beyond.tolist()
    ok = P[:, 0] <= 0.9
    reached = np.array([HalfTask("left").forward(m) for m in P[ok]])
    assert rep["task_errors"] == parameter_errors(task.task_space, X[ok], reached)
    assert rep["n"] == len(test) and rep["meta_errors"] == parameter_errors(task.meta_space, test[["gx_m", "gy_m"]].to_numpy(), P)
    # a map whose every answer has an outcome lists none
    assert evaluate_task_map(TaskMap(HalfTask("left")).fit(_table(HalfTask("left"))), test)["rows_without_outcome"] == []


class UntoleratedNaNHalfTask(NaNHalfTask):
    """NaNHalfTask with no outcome tolerance: a user task that declares none."""

    name = "toy_half_nan_untolerated"
    outcome_tolerance = None


def test_supports_says_what_plan_accepts_also_for_a_task_without_a_tolerance():
    """outcomes_within_tolerance (supports(), the app's floor shading) answered True for every
    target of a task without a tolerance, without the forward model; plan() refuses a target
    whose map answer has no outcome, so the shading said "plans" where a click was refused."""
    ad = TaskAdapter(TaskMap(UntoleratedNaNHalfTask("left")).fit(_table(HalfTask("left"))))
    xx, yy = np.meshgrid(np.linspace(0.0, 1.3, 14), np.linspace(0.0, 1.1, 12), indexing="ij")
    X = np.column_stack([xx.ravel(), yy.ravel()])
    held = ad.support.in_range(X) & ad.support.in_hull(X)
    for refine in (0, 1):
        got = ad.outcomes_within_tolerance(X, refine) & held
        np.testing.assert_array_equal(got, _planned(ad, X, refine))
        assert (held & ~got).any()  # some held targets have no outcome: refused, and shaded so
    # a task without a forward model: every target, as before
    bare = type("Bare", (HalfTask,), {"name": "toy_half_bare", "forward": Task.forward})
    assert TaskAdapter(TaskMap(bare("left")).fit(_table(HalfTask("left")))).outcomes_within_tolerance(X).all()
