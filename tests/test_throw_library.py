"""The throw's library (tasks/throw/members.py): the arm, the paper's corners, closed-loop landings.

What is asserted (measured with q = 7 here; benchmarks/check_throw_library.py prints the same):
today's single throw map closes interior targets within 1.32 % / 0.46 deg unrefined (the
tolerance); with the library's default refine (LIBRARY_REFINE = 1 Gauss-Newton step) every
required target -- alpha +-60 deg r 1.2 m and the paper's four corners -- lands within it
(measured 1.13 % / 0.08 deg at worst), and so do the interior targets; unrefined the corners'
maps land within 2.5 % / 0.2 deg, and plan() refuses the two near corners there (2.27 %, beyond
the throw's outcome tolerance of 2 %, on both candidate members) (docs/throw_library.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from dmpmanifold.core.library import LibraryAdapter, TaskLibrary
from dmpmanifold.core.task import get_task
from dmpmanifold.errors import OutOfManifoldError
from dmpmanifold.tasks.throw.members import LIBRARY_REFINE, MEMBERS, ThrowMember, member_arm_check, throw_library

CORNERS = [(0.5, 72.0), (0.5, -72.0), (1.8, 72.0), (1.8, -72.0)]
REQUIRED = [(1.2, 60.0), (1.2, -60.0)] + CORNERS
TOL_R_PCT, TOL_ALPHA_DEG = 1.32, 0.46  # today's single throw map on its interior targets, unrefined


@pytest.fixture(scope="module")
def adapter() -> LibraryAdapter:
    return LibraryAdapter(throw_library("ballistic", q=7))


def _landing_error(ad: LibraryAdapter, r: float, alpha: float, refine: int = 0,
                   allow_miss: bool = False) -> tuple[str, float, float]:
    p = ad.plan(r_m=r, alpha_deg=alpha, refine=refine, allow_miss=allow_miss)
    y = ad.library[p.member].task.forward(p.plan.meta_si)
    return p.member, 100 * (y[0] - r) / r, float(np.rad2deg(y[1]) - alpha)


@pytest.mark.parametrize("member", list(MEMBERS))
def test_every_member_passes_the_hp6_box_check(member):
    rep = member_arm_check(ThrowMember(member), q=3)  # the 27 corners, edge centres and centre of its box
    assert rep["all_ok"], rep["reasons"]
    assert rep["fastest"]["speed_ratio"] <= 0.96


def test_the_union_covers_the_paper_corners_and_60_deg(adapter):
    for r, a in CORNERS + [(1.2, 60.0), (1.2, -60.0)]:
        assert adapter.candidates(r_m=r, alpha_deg=a), (r, a)
    rr, aa = np.meshgrid(np.linspace(0.5, 1.8, 14), np.linspace(-72, 72, 25), indexing="ij")
    held = [bool(adapter._ranked(np.array([r, a]))) for r, a in zip(rr.ravel(), aa.ravel())]
    assert np.mean(held) == 1.0


def test_rethrown_landings_at_the_required_targets(adapter):
    for r, a in REQUIRED:
        member, er, ea = _landing_error(adapter, r, a, refine=LIBRARY_REFINE)
        assert abs(er) < TOL_R_PCT and abs(ea) < TOL_ALPHA_DEG, (r, a, member, er, ea)
        assert member.startswith("near" if r < 1.0 else "far"), (r, a, member)
        # unrefined: the edge of each member's data, within 2.5 % / 0.2 deg (the map's error,
        # so the plan is scored even where it misses the outcome tolerance)
        _, er0, ea0 = _landing_error(adapter, r, a, allow_miss=True)
        assert abs(er0) < 2.5 and abs(ea0) < 0.2, (r, a, er0, ea0)
        if r < 1.0:  # the near corners miss 2 % unrefined, on every member that holds them: refused
            with pytest.raises(OutOfManifoldError, match="beyond the task's tolerance") as info:
                adapter.plan(r_m=r, alpha_deg=a, refine=0)
            assert "r_m predicted" in str(info.value) and "tolerance 2 %" in str(info.value)
            assert info.value.member.startswith("near")
            assert not adapter.plan(info.value.nearest, refine=0).plan.flagged  # the suggestion plans, unrefined too
        else:
            assert not adapter.plan(r_m=r, alpha_deg=a, refine=0).plan.flagged
        # the library's default (every member has a forward model): one refine step, and the
        # target plans, the near corners too
        p = adapter.plan(r_m=r, alpha_deg=a)
        assert p.plan.refine_steps == LIBRARY_REFINE and not p.plan.flagged and p.member == member, (r, a)
    # the lob aimed at the near corner holds it on its centre line
    assert adapter.plan(r_m=0.5, alpha_deg=72.0, refine=LIBRARY_REFINE).member == "near_l72"


def test_rethrown_landings_at_interior_targets(adapter):
    for r, a in [(1.0, 0.0), (0.8, 30.0), (1.5, -40.0), (0.6, 10.0), (1.4, 45.0), (0.7, -55.0), (1.65, 20.0),
                 (0.9, -15.0)]:
        member, er, ea = _landing_error(adapter, r, a, refine=LIBRARY_REFINE)
        assert abs(er) < TOL_R_PCT and abs(ea) < TOL_ALPHA_DEG, (r, a, member, er, ea)
        assert adapter.candidates(r_m=r, alpha_deg=a)[member]["surrounded"]


def test_a_throw_library_saves_and_loads(tmp_path):
    lib = throw_library("ballistic", q=4, members=("near_l36", "far_c0"))
    back = TaskLibrary.load(lib.save(tmp_path / "throws"))
    assert back.names == ("near_l36", "far_c0")
    assert isinstance(back["far_c0"].task, ThrowMember) and back["far_c0"].task.aim_deg == 0.0
    # (refine: the q = 4 maps miss this target by 3.7-7.2 % unrefined, which plan() refuses)
    a = LibraryAdapter(lib).plan(r_m=1.0, alpha_deg=5.0, refine=LIBRARY_REFINE)
    b = LibraryAdapter(back).plan(r_m=1.0, alpha_deg=5.0, refine=LIBRARY_REFINE)
    assert a.member == b.member
    np.testing.assert_array_equal(a.plan.meta_si, b.plan.meta_si)
    refusals = []
    for ad in (LibraryAdapter(lib), LibraryAdapter(back)):  # a refusal is the same too
        with pytest.raises(OutOfManifoldError) as info:
            ad.plan(r_m=1.0, alpha_deg=5.0, refine=0)
        refusals.append((str(info.value), info.value.nearest, info.value.member))
    assert refusals[0] == refusals[1]
    assert get_task("throw_member", member="far_l57").task_space.low[1] > 30.0


def test_the_study_scores_every_supported_target_its_plan_misses_or_not():
    """The study measures the maps: a plan whose predicted landing misses the outcome tolerance
    (which plan() refuses at run time) is scored, and only targets outside a member's support
    are counted as refused -- the numbers of the study before the check."""
    from dmpmanifold.core.adapter import TaskAdapter
    from dmpmanifold.tasks.throw.members import simulate_member_dataset
    from dmpmanifold.tasks.throw.study.steps import derived_seed, unit_library

    n = 20
    res = unit_library({}, q_train=4, n_test=n, refine=0)
    lib = throw_library("ballistic", q=4)
    missed = 0
    for name, rec in res["members"].items():
        adapter = TaskAdapter(lib[name])
        test = simulate_member_dataset(lib[name].task, "uniform", n=n, seed=derived_seed(0, "library", name) % 2**31)
        X = test[["r_m", "alpha_deg"]].to_numpy()
        inside = adapter.support.in_range(X) & adapter.support.in_hull(X)
        assert rec["n_refused"] == int((~inside).sum()) and rec["n_scored"] == int(inside.sum()), name
        missed += int((~adapter.outcomes_within_tolerance(X[inside])).sum())
    assert missed > 0  # the coarse maps miss 2 % / 1 deg on some supported test targets, all scored
    assert max(rec["r_max_frac"] for rec in res["members"].values()) > 0.02
