"""select_map: the default map chosen by the cross-validated re-thrown task error (issue 11)."""

from __future__ import annotations

import numpy as np
import pytest

from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.errors import ValidationError
from dmpmanifold.tasks.throw.evaluation import pointwise_errors
from dmpmanifold.estimators.kernel import KernelEstimator
from dmpmanifold.tasks.throw.selection import default_candidates, select_map, task_cv_errors


@pytest.fixture(scope="module")
def ballistic():
    return simulate_dataset("factorial", "ballistic", q=4)[0]  # 64 throws


def test_task_cv_errors_are_out_of_fold_rethrows(ballistic):
    """Equal to fitting per fold and re-throwing the held-out targets with pointwise_errors."""
    from sklearn.model_selection import KFold

    folds = list(KFold(4, shuffle=True, random_state=0).split(ballistic))
    r, a = task_cv_errors(lambda: KernelEstimator(), ballistic, "ballistic", ("r_m", "alpha_deg", "h_m"),
                          ("R_m", "beta_deg"), folds)
    assert 0 < r < 0.02 and 0 < a < 1.0
    # the same number by hand: fit per fold, pointwise_errors on the held-out throws
    from dmpmanifold.tasks.throw.map import TaskMetaMap

    r_se, a_ae = [], []
    for tr, va in folds:
        m = TaskMetaMap(KernelEstimator(), ("r_m", "alpha_deg", "h_m"), ("R_m", "beta_deg")).fit(ballistic.iloc[tr])
        p = pointwise_errors(m, ballistic.iloc[va], "ballistic")
        r_se.append(p["r_se"])
        a_ae.append(p["alpha_ae_deg"])
    assert r == pytest.approx(np.concatenate(r_se).mean(), rel=1e-9)
    assert a == pytest.approx(np.concatenate(a_ae).mean(), rel=1e-9)


def test_select_map_keeps_the_least_score_and_is_seeded(ballistic):
    model, rep = select_map(ballistic, "ballistic", n_folds=4)
    assert rep["fold_kind"] == "levels" and rep["folds"] == 4
    scores = [c["score"] for c in rep["candidates"]]
    assert rep["candidates"][0]["score"] == pytest.approx(2.0)
    assert rep["chosen"] == rep["candidates"][int(np.argmin(scores))]["label"]
    assert model.training_info["selection"]["chosen"] == rep["chosen"]
    # ballistic radii do not saturate: the unwarped kernel map wins
    assert rep["chosen"] == "kernel, radius warp 0"
    again, rep2 = select_map(ballistic, "ballistic", n_folds=4)
    assert rep2 == rep
    X = ballistic[["r_m", "alpha_deg", "h_m"]].to_numpy()[:7]
    np.testing.assert_array_equal(model.estimator.predict(X), again.estimator.predict(X))


def test_select_map_prefers_the_better_candidate(ballistic):
    bad = ("bad", lambda: KernelEstimator(sigma=30.0))  # over-smooth
    good = ("good", lambda: KernelEstimator())
    _, rep = select_map(ballistic, "ballistic", [bad, good], n_folds=4)
    assert rep["chosen"] == "good"
    assert rep["candidates"][1]["r_msae"] < rep["candidates"][0]["r_msae"]


def test_default_candidates_warp_the_radius_only():
    cands = default_candidates(("R_m", "beta_deg"))
    warps = [make().get_params()["output_warp"] for _, make in cands]
    assert warps[0] == [0.0, 0.0] and all(w[1] == 0.0 for w in warps) and [w[0] for w in warps] == [0.0, 1.0, 2.0, 3.0]


@pytest.mark.parametrize(("kwargs", "match"), [({"flight": "vacuum"}, "flight"), ({"n_folds": 1}, "n_folds"),
                                               ({"candidates": []}, "candidate")])
def test_select_map_bad_arguments(ballistic, kwargs, match):
    args = {"flight": "ballistic", **kwargs}
    with pytest.raises(ValidationError, match=match):
        select_map(ballistic, **args)
    with pytest.raises(ValidationError, match="too few"):
        select_map(ballistic.iloc[:6], "ballistic")


def test_level_folds_hold_out_each_interior_level(ballistic):
    from dmpmanifold.tasks.throw.selection import level_folds

    folds = level_folds(ballistic, ("R_m", "beta_deg"))
    assert len(folds) == 4  # q = 4: two interior levels of R, two of beta
    for tr, va in folds:
        held = ballistic.iloc[va]
        assert held["R_m"].nunique() == 1 or held["beta_deg"].nunique() == 1
        assert len(tr) + len(va) == len(ballistic) and len(va) == 16
    # random (non-lattice) outputs: no level folds, KFold instead
    uniform = simulate_dataset("uniform", "ballistic", n=40, seed=0)[0]
    assert level_folds(uniform, ("R_m", "beta_deg")) == []
    _, rep = select_map(uniform, "ballistic", default_candidates()[:2], n_folds=4)
    assert rep["fold_kind"] == "kfold" and rep["folds"] == 4
