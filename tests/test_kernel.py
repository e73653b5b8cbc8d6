"""KernelEstimator (Eq. 3, 4, 9) and the error measures (Eq. 7, 8)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from sklearn.model_selection import GridSearchCV, KFold
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.utils.estimator_checks import check_estimator

from dmpmanifold.errors import ModelFileError, ValidationError
from dmpmanifold.estimators._base import load_estimator
from dmpmanifold.estimators.kernel import KernelEstimator
from dmpmanifold.estimators.metrics import mae, meta_errors, msae
from model_files import rewrite_bundle

# A smooth 3-D -> 2-D stand-in for the inverse throw map: inputs [r, alpha, h] over a box
# like the task space, outputs [R-like, beta-like].
LO = np.array([0.5, -1.2, 0.4])
HI = np.array([1.8, 1.2, 1.4])


def smooth(X: np.ndarray) -> np.ndarray:
    r, a, h = X.T
    return np.c_[r * (1 + 0.3 * h**2) + 0.1 * np.sin(a), np.sin(a) * (1 + 0.2 * r) + 0.1 * h]


def factorial(q: int) -> np.ndarray:
    axes = [np.linspace(lo, hi, q) for lo, hi in zip(LO, HI)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def uniform(n: int, seed: int) -> np.ndarray:
    return LO + (HI - LO) * np.random.default_rng(seed).random((n, 3))


X_TEST = uniform(125, seed=1)  # the paper's test-set size
Y_TEST = smooth(X_TEST)


def test_error(est) -> np.ndarray:
    return np.abs(est.predict(X_TEST) - Y_TEST).mean(axis=0)


test_error.__test__ = False  # a helper, not a test


# ---------------------------------------------------------------------------------------
# scikit-learn conventions
# ---------------------------------------------------------------------------------------
@pytest.mark.filterwarnings("ignore::sklearn.exceptions.SkipTestWarning")  # array-API check only
def test_check_estimator_passes():
    check_estimator(KernelEstimator())  # raises on the first failing check


@pytest.mark.filterwarnings("ignore::sklearn.exceptions.SkipTestWarning")
def test_check_estimator_passes_with_every_selection_on():
    # small grids: the checks exercise the group / warp / output-warp code paths (~5 s);
    # DEFAULT_MAP_PARAMS pass too but take minutes on the checks' 10-feature data
    check_estimator(KernelEstimator(input_groups="auto", warp="validate", output_warp="validate", sigma_grid=(1.0, 2.0),
                                    warp_powers=(0.0,), output_warp_rates=(1.0,), max_sweeps=1))


def test_fit_refuses_an_input_column_with_one_value():
    # each input's kernels are spaced and sized by its training range: 10 copies of one row
    # fitted, then predicted 0.3 at the row, 0.07 half a unit off it and ~0 one unit off
    X = np.tile([[1.0, 20.0, 0.5]], (10, 1))
    Y = np.tile([[0.3, -0.2]], (10, 1))
    with pytest.raises(ValidationError, match=r"^X: input column X\[:, 0\] has the same value 1 in every row: each "
                                              r"input's kernels are spaced and sized by its training range, zero "
                                              r"here, .*; use training data that vary X\[:, 0\]$"):
        KernelEstimator().fit(X, Y)
    # one such column among varying ones is refused too, by its name: it fed every kernel (0.998
    # at its value, 0.237 half a unit off), and a scikit-learn user gets the ValueError
    r = np.linspace(0.5, 1.5, 20)
    df = pd.DataFrame({"r_m": r, "h_m": 0.4})
    with pytest.raises(ValueError, match=r"^X: input column h_m has the same value 0.4 in every row"):
        KernelEstimator(sigma=1.0).fit(df, np.sin(r))
    # a constant column that feeds no output is harmless: the map of the other, to the bit
    ref = KernelEstimator(sigma=1.0).fit(df[["r_m"]], np.sin(r))
    est = KernelEstimator(sigma=1.0, input_groups=[[0]]).fit(df, np.sin(r))
    q = np.linspace(0.4, 1.6, 7)
    np.testing.assert_array_equal(est.predict(pd.DataFrame({"r_m": q, "h_m": 0.4})),
                                  ref.predict(pd.DataFrame({"r_m": q})))


def test_pipeline_and_grid_search():
    X = factorial(4)
    Y = smooth(X)
    pipe = Pipeline([("scale", StandardScaler()), ("kernel", KernelEstimator())]).fit(X, Y)
    assert pipe.score(X_TEST, Y_TEST) > 0.95
    search = GridSearchCV(KernelEstimator(), {"n_kernels": [2, 3]}, cv=KFold(3, shuffle=True, random_state=0))
    search.fit(X, Y)
    assert search.best_params_["n_kernels"] in (2, 3)
    assert search.best_estimator_.score(X_TEST, Y_TEST) > 0.95


def test_hyper_parameters_stored_verbatim():
    groups = [[0, 2], [1, 2]]
    est = KernelEstimator(n_kernels=4, input_groups=groups, sigma=1.5)
    assert est.get_params()["input_groups"] is groups
    assert est.get_params()["sigma"] == 1.5


# ---------------------------------------------------------------------------------------
# the equations
# ---------------------------------------------------------------------------------------
def test_prediction_is_eq3_with_gaussian_eq4():
    """Rebuild every kernel by hand from centers_/sigmas_ (input units) and apply Eq. 3."""
    X = factorial(4)
    est = KernelEstimator(n_kernels=3).fit(X, smooth(X))
    Q = uniform(7, seed=5)
    for j in range(2):
        c, s = est.centers_[j], est.sigmas_[j]  # (3, k), (3,)
        # (n, k, k, k) tensor of kernels, Gaussian in every axis (the square Eq. 4 misses)
        g = [np.exp(-((Q[:, a, None] - c[a][None, :]) ** 2) / (2 * s[a] ** 2)) for a in range(3)]
        gamma = g[0][:, :, None, None] * g[1][:, None, :, None] * g[2][:, None, None, :]
        by_hand = (gamma * est.theta_[j]).sum(axis=(1, 2, 3)) / gamma.sum(axis=(1, 2, 3))
        np.testing.assert_allclose(est.predict(Q)[:, j], by_hand, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(est.centers_[0][0], np.linspace(LO[0], HI[0], 3))


def _design(est: KernelEstimator, X: np.ndarray, j: int) -> np.ndarray:
    c, s = est.centers_[j], est.sigmas_[j]
    g = [np.exp(-((X[:, a, None] - c[a][None, :]) ** 2) / (2 * s[a] ** 2)) for a in range(len(s))]
    A = g[0]
    for b in g[1:]:
        A = (A[:, :, None] * b[:, None, :]).reshape(len(X), -1)
    return A / A.sum(axis=1, keepdims=True)


def test_theta_is_least_squares_primal_and_dual():
    X = uniform(60, seed=2)
    y = smooth(X)
    # K = 27 <= n: plain least squares (ridge = 0) must equal lstsq on the explicit design
    est = KernelEstimator(n_kernels=3, sigma=1.2, ridge=0.0).fit(X, y)
    for j in range(2):
        A = _design(est, X, j)
        ref = np.linalg.lstsq(A, y[:, j], rcond=None)[0]
        np.testing.assert_allclose(est.theta_[j].ravel(), ref, rtol=1e-7, atol=1e-9)
    # K = 125 > n = 60: the dual solve must equal the primal ridge normal equations
    lam = 1e-4
    est = KernelEstimator(n_kernels=5, sigma=1.0, ridge=lam).fit(X, y)
    A = _design(est, X, 0)
    ref = np.linalg.solve(A.T @ A + len(X) * lam * np.eye(A.shape[1]), A.T @ y[:, 0])
    np.testing.assert_allclose(est.theta_[0].ravel(), ref, rtol=1e-6, atol=1e-8)


def test_error_falls_as_factorial_data_grows():
    errs = {q: test_error(KernelEstimator(n_kernels=3).fit(factorial(q), smooth(factorial(q)))) for q in range(2, 7)}
    # 8 -> 27 rows: output 2 stays level (0.0763 -> 0.0765 since sigma >= the lattice spacing
    # is enforced on factorial axes); from 27 rows on every step must gain
    assert np.all(errs[3] < errs[2] * 1.01), errs
    for q in range(3, 6):
        assert np.all(errs[q + 1] < errs[q]), (q, errs)
    assert np.all(errs[6] < [0.005, 0.02])
    # kernels matched to the data (k = q, k^3 = n kernels): a 10x drop from 8 to 216 rows
    matched = {q: test_error(KernelEstimator(n_kernels=q).fit(factorial(q), smooth(factorial(q)))) for q in (2, 6)}
    assert np.all(matched[6] < 0.1 * matched[2]), matched
    assert np.all(matched[6] < [0.005, 0.002])


def test_validated_sigma_beats_bad_fixed_sigma():
    X = factorial(6)
    y = smooth(X)
    good = test_error(KernelEstimator(n_kernels=6).fit(X, y))
    for bad_sigma in (0.2, 10.0):  # in kernel spacings: step-like / over-smooth
        bad = test_error(KernelEstimator(n_kernels=6, sigma=bad_sigma).fit(X, y))
        assert np.all(good < 0.5 * bad), (bad_sigma, good, bad)


def test_search_never_worse_than_its_start_point():
    X = factorial(5)
    y = smooth(X)
    start_only = KernelEstimator(n_kernels=4, sigma_grid=(1.0,)).fit(X, y)
    searched = KernelEstimator(n_kernels=4).fit(X, y)
    np.testing.assert_array_equal(np.concatenate(start_only.sigma_factors_), 1.0)
    assert np.all(searched.validation_mse_ <= start_only.validation_mse_)
    assert searched.validation_mse_.shape == (2,)


def test_fixed_sigma_units():
    X = factorial(3)
    est = KernelEstimator(n_kernels=5, sigma=[1.5, 1.0, 2.0]).fit(X, smooth(X))
    for j in range(2):
        np.testing.assert_array_equal(est.sigma_factors_[j], [1.5, 1.0, 2.0])
        np.testing.assert_allclose(est.sigmas_[j], [1.5, 1.0, 2.0] * (HI - LO) / 4)
    assert np.all(np.isnan(est.validation_mse_))


def test_prediction_bounded_outside_support():
    X = factorial(4)
    est = KernelEstimator().fit(X, smooth(X))
    far = np.array([[10.0, 5.0, -3.0], [-4.0, -9.0, 8.0]])
    pred = est.predict(far)
    for j in range(2):  # Eq. 3 is a convex combination of the weights
        assert est.theta_[j].min() - 1e-12 <= pred[:, j].min() and pred[:, j].max() <= est.theta_[j].max() + 1e-12
    assert np.all(np.isfinite(pred))
    assert not est.in_support(far).any()


# ---------------------------------------------------------------------------------------
# input groups (Eq. 9 with other regression equations)
# ---------------------------------------------------------------------------------------
def test_input_groups_respected():
    X = uniform(300, seed=3)
    y = np.c_[X[:, 0] * X[:, 2], np.sin(2.5 * X[:, 1])]  # output 1 depends on column 1 only
    blind = KernelEstimator(n_kernels=4, input_groups=[[0, 2], [0, 2]]).fit(X, y)
    right = KernelEstimator(n_kernels=4, input_groups=[[0, 2], [1]]).fit(X, y)
    assert blind.theta_[0].shape == (4, 4) and right.theta_[1].shape == (4,)
    assert [t.size for t in right.theta_] == [16, 4]  # k^|group| kernels

    Xt = uniform(200, seed=4)
    yt = np.c_[Xt[:, 0] * Xt[:, 2], np.sin(2.5 * Xt[:, 1])]

    def r2(pred, true):
        return 1 - np.sum((pred - true) ** 2) / np.sum((true - true.mean()) ** 2)

    assert r2(blind.predict(Xt)[:, 1], yt[:, 1]) < 0.1  # cannot see the input it needs
    assert r2(right.predict(Xt)[:, 1], yt[:, 1]) > 0.99
    assert r2(right.predict(Xt)[:, 0], yt[:, 0]) > 0.99
    # an input outside a group has no influence on that output
    Xs = Xt.copy()
    Xs[:, 1] = Xs[::-1, 1]
    np.testing.assert_array_equal(blind.predict(Xs)[:, 0], blind.predict(Xt)[:, 0])


def test_per_output_kernel_counts():
    X = factorial(4)
    est = KernelEstimator(n_kernels=[2, 4]).fit(X, smooth(X))
    assert [t.shape for t in est.theta_] == [(2, 2, 2), (4, 4, 4)]
    np.testing.assert_allclose(est.predict_one(X_TEST[0]), est.predict(X_TEST[:1])[0], rtol=1e-13)


# ---------------------------------------------------------------------------------------
# determinism, shapes, run-time path
# ---------------------------------------------------------------------------------------
def test_same_seed_same_model():
    X = uniform(200, seed=6)
    y = smooth(X)
    a = KernelEstimator(n_kernels=4, random_state=7).fit(X, y)
    b = KernelEstimator(n_kernels=4, random_state=7).fit(X, y)
    for ta, tb in zip(a.theta_, b.theta_):
        np.testing.assert_array_equal(ta, tb)
    np.testing.assert_array_equal(a.predict(X_TEST), b.predict(X_TEST))


def test_output_shapes_follow_y():
    X = factorial(3)
    y = smooth(X)
    assert KernelEstimator().fit(X, y[:, 0]).predict(X_TEST).shape == (125,)
    assert KernelEstimator().fit(X, y[:, :1]).predict(X_TEST).shape == (125, 1)
    assert KernelEstimator().fit(X, y).predict_one(X_TEST[0]).shape == (2,)


def test_predict_one_matches_predict():
    # its speed (and the fit's) is measured in benchmarks/bench_maps_synthetic.py: a time bound
    # here failed under load (the fit took 5.5 s against ~0.3 s quiet, on 2 cores at load 6-9)
    X = uniform(1000, seed=0)
    est = KernelEstimator(n_kernels=7).fit(X, smooth(X))  # 343 kernels per output
    for x in X_TEST[:20]:
        np.testing.assert_allclose(est.predict_one(x), est.predict(x[None])[0], rtol=1e-12, atol=1e-14)


# ---------------------------------------------------------------------------------------
# persistence
# ---------------------------------------------------------------------------------------
@pytest.fixture()
def fitted() -> KernelEstimator:
    X = factorial(4)
    return KernelEstimator(n_kernels=3, input_groups=[[0, 1, 2], [1, 2]], sigma_grid=(0.7, 1.0, 2.0)).fit(X, smooth(X))


def test_save_load_round_trip(fitted, tmp_path):
    path = fitted.save(tmp_path / "map")
    back = KernelEstimator.load(path)
    np.testing.assert_array_equal(back.predict(X_TEST), fitted.predict(X_TEST))
    np.testing.assert_array_equal(back.predict_one(X_TEST[3]), fitted.predict_one(X_TEST[3]))
    assert back.input_groups_ == fitted.input_groups_
    np.testing.assert_array_equal(back.validation_mse_, fitted.validation_mse_)
    np.testing.assert_array_equal(back.in_support(X_TEST), fitted.in_support(X_TEST))
    generic = load_estimator(path)
    assert isinstance(generic, KernelEstimator)
    np.testing.assert_array_equal(generic.predict(X_TEST), fitted.predict(X_TEST))
    # no pickle anywhere in the folder
    with np.load(path / "arrays.npz", allow_pickle=False) as npz:
        assert {"theta_0", "theta_1", "sigma_factor_0", "sigma_factor_1"} <= set(npz.files)


def test_save_load_keeps_feature_names(tmp_path):
    X = pd.DataFrame(factorial(3), columns=["r_m", "alpha_deg", "h_m"])
    est = KernelEstimator().fit(X, smooth(X.to_numpy()))
    back = KernelEstimator.load(est.save(tmp_path / "m"))
    assert list(back.feature_names_in_) == ["r_m", "alpha_deg", "h_m"]
    np.testing.assert_array_equal(back.predict(X), est.predict(X))


def _record(path: Path) -> dict:
    return json.loads((path / "model.json").read_text())


def test_wrong_version_edited_truncated_refused(fitted, tmp_path):
    path = fitted.save(tmp_path / "map")
    rec = _record(path)

    rec_v = dict(rec, format_version=99)
    (path / "model.json").write_text(json.dumps(rec_v))
    with pytest.raises(ModelFileError, match="format_version"):
        KernelEstimator.load(path)

    rec_e = json.loads(json.dumps(rec))
    rec_e["meta"]["n_kernels"] = [4, 4]  # a hand edit, checksum not updated
    (path / "model.json").write_text(json.dumps(rec_e))
    with pytest.raises(ModelFileError, match="checksum"):
        KernelEstimator.load(path)

    (path / "model.json").write_text(json.dumps(rec))  # restore: loads again
    KernelEstimator.load(path)
    data = (path / "arrays.npz").read_bytes()
    (path / "arrays.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(ModelFileError):
        KernelEstimator.load(path)
    (path / "model.json").write_text((path / "model.json").read_text()[:50])
    with pytest.raises(ModelFileError):
        KernelEstimator.load(path)


def test_load_refuses_other_kind_and_unsaveable_params(fitted, tmp_path):
    from dmpmanifold.estimators.baselines import KNNBaseline

    path = fitted.save(tmp_path / "map")
    with pytest.raises(ModelFileError, match="KernelEstimator"):
        KNNBaseline.load(path)
    X = factorial(3)
    est = KernelEstimator(random_state=np.random.RandomState(0)).fit(X, smooth(X))
    with pytest.raises(ValidationError, match="random_state|RandomState"):
        est.save(tmp_path / "rs")
    with pytest.raises(ValueError, match="not fitted"):
        KernelEstimator().save(tmp_path / "unfitted")


def test_in_support_flags(fitted):
    inside = np.array([[1.0, 0.0, 0.9]])
    outside = np.array([[1.0, 0.0, 1.6], [0.4, 0.0, 0.9]])
    assert fitted.in_support(inside).tolist() == [True]
    assert fitted.in_support(outside).tolist() == [False, False]
    pred, flags = fitted.predict_with_flags(np.vstack([inside, outside]))
    assert pred.shape == (3, 2) and flags.tolist() == [True, False, False]


# ---------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("params", "match"),
    [
        ({"n_kernels": 0}, "n_kernels"),
        ({"n_kernels": 2.5}, "n_kernels"),
        ({"n_kernels": [3]}, "n_kernels"),
        ({"input_groups": [[0, 1]]}, "input_groups"),
        ({"input_groups": [[0, 3], [1]]}, r"input_groups\[0\].*column 3"),
        ({"input_groups": [[0, -1], [1]]}, r"input_groups\[0\]"),
        ({"input_groups": [[0, 0], [1]]}, r"input_groups\[0\].*repeats"),
        ({"input_groups": [[], [1]]}, r"input_groups\[0\]"),
        ({"input_groups": [[0.5], [1]]}, r"input_groups\[0\]"),
        ({"sigma": "auto"}, "sigma"),
        ({"sigma": -1.0}, "sigma"),
        ({"sigma": [1.0, 1.0]}, "sigma"),
        ({"sigma_grid": []}, "sigma_grid"),
        ({"validation_fraction": 1.5}, "validation_fraction"),
        ({"max_sweeps": 0}, "max_sweeps"),
        ({"ridge": -1e-3}, "ridge"),
        ({"n_kernels": 200}, "kernels"),
    ],
)
def test_bad_hyper_parameters_named(params, match):
    X = factorial(3)
    with pytest.raises(ValueError, match=match):
        KernelEstimator(**params).fit(X, smooth(X))


def test_bad_data_named():
    X = factorial(3)
    y = smooth(X)
    Xn = X.copy()
    Xn[3, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        KernelEstimator().fit(Xn, y)
    with pytest.raises(ValueError, match="NaN"):
        KernelEstimator().fit(X, np.where(np.arange(len(y))[:, None] == 2, np.nan, y))
    with pytest.raises(ValueError):
        KernelEstimator().fit(X, y[:-1])
    with pytest.raises(ValueError, match="1 sample"):
        KernelEstimator().fit(X[:1], y[:1])
    est = KernelEstimator().fit(X, y)
    with pytest.raises(ValueError, match="features"):
        est.predict(X[:, :2])
    with pytest.raises(ValueError, match="x must have shape"):
        est.predict_one(X[0, :2])
    with pytest.raises(ValueError, match="NaN"):
        est.predict_one(np.array([1.0, np.nan, 1.0]))


# ---------------------------------------------------------------------------------------
# metrics (Eq. 7, 8)
# ---------------------------------------------------------------------------------------
def test_mae_msae_by_hand():
    t = np.array([[1.0, 10.0], [2.0, -20.0], [4.0, 30.0]])
    p = np.array([[1.5, 12.0], [1.0, -20.0], [4.4, 27.0]])
    np.testing.assert_allclose(mae(t, p), [(0.5 + 1.0 + 0.4) / 3, (2 + 0 + 3) / 3])
    assert mae([1.0, 2.0], [2.0, 2.0]) == pytest.approx(0.5)
    np.testing.assert_allclose(msae(t[:, :1], p[:, :1]), [(0.5 / 1 + 1.0 / 2 + 0.4 / 4) / 3])
    with pytest.raises(ValueError, match="y_true must be > 0"):
        msae(t, p)  # the second column has a negative truth
    with pytest.raises(ValueError, match="same shape"):
        mae(t, p[:2])
    with pytest.raises(ValueError, match="NaN"):
        mae([1.0, np.nan], [1.0, 1.0])


def test_meta_errors_by_unit_suffix():
    t = np.array([[0.5, 10.0, 1.0, 0.1], [0.6, -10.0, 2.0, -0.2]])
    p = np.array([[0.55, 11.0, 1.2, 0.1], [0.6, -13.0, 1.6, 0.0]])
    rep = meta_errors(t, p, ["R_m", "beta_deg", "h_m", "alpha_rad"])
    assert rep["beta_deg"] == {"mae": pytest.approx(2.0)}
    assert rep["alpha_rad"] == {"mae": pytest.approx(0.1)}
    assert rep["R_m"]["msae"] == pytest.approx(0.05)
    assert rep["R_m"]["mae"] == pytest.approx(0.025)
    assert rep["h_m"]["msae"] == pytest.approx((0.2 + 0.2) / 2)
    df = pd.DataFrame(t[:, :2], columns=["R_m", "beta_deg"])
    assert set(meta_errors(df, p[:, :2])) == {"R_m", "beta_deg"}
    with pytest.raises(ValueError, match="unit suffix"):
        meta_errors(t[:, :1], p[:, :1], ["speed_mps"])
    with pytest.raises(ValueError, match="one entry per column"):
        meta_errors(t, p, ["R_m"])
    with pytest.raises(ValueError, match="'R_m'.*> 0"):
        meta_errors(-t[:, :1], p[:, :1], ["R_m"])


# ---------------------------------------------------------------------------------------
# model selection by k-fold cross-validation (issue 11)
# ---------------------------------------------------------------------------------------
def test_kfold_score_is_the_pooled_out_of_fold_error():
    """validation_mse_ equals the out-of-fold MAE of the chosen sigmas, recomputed by hand
    (explicit Eq. 3-4 design, ridge normal equations) on scikit-learn's KFold folds."""
    X = uniform(150, seed=8)
    y = smooth(X)
    est = KernelEstimator(n_kernels=3, random_state=4).fit(X, y)
    seed = np.random.RandomState(4).randint(2**31 - 1)
    for j in range(2):
        abs_err = []
        for tr, va in KFold(5, shuffle=True, random_state=seed).split(X):
            abs_err.append(np.abs(_refit_on_full_scale(X, y[:, j], tr, va, est.sigma_factors_[j])))
        np.testing.assert_allclose(est.validation_mse_[j], np.concatenate(abs_err).mean(), rtol=1e-6)


def _refit_on_full_scale(X, y, tr, va, factors):
    """Out-of-fold residuals of Eq. 3 with the kernel grid laid on the full data range."""
    lo, hi = X.min(0), X.max(0)
    U = (X - lo) / (hi - lo)
    c = np.linspace(0, 1, 3)
    g = [np.exp(-((U[:, a, None] - c) ** 2) / (2 * (factors[a] * 0.5) ** 2)) for a in range(3)]
    g = [w / w.sum(1, keepdims=True) for w in g]
    A = (g[0][:, :, None, None] * g[1][:, None, :, None] * g[2][:, None, None, :]).reshape(len(X), -1)
    G = A[tr].T @ A[tr] + len(tr) * 1e-8 * np.eye(27)
    theta = np.linalg.solve(G, A[tr].T @ y[tr])
    return A[va] @ theta - y[va]


def test_kfold_selection_is_seeded_and_differs_from_holdout():
    X = uniform(120, seed=9)
    y = smooth(X)
    a = KernelEstimator(random_state=3).fit(X, y)
    b = KernelEstimator(random_state=3).fit(X, y)
    np.testing.assert_array_equal(a.predict(X_TEST), b.predict(X_TEST))
    assert a.get_params()["sigma_selection"] == "kfold" and a.get_params()["n_folds"] == 5
    hold = KernelEstimator(sigma_selection="holdout", random_state=3).fit(X, y)
    assert not np.allclose(hold.validation_mse_, a.validation_mse_)


def test_auto_groups_find_the_inputs_and_never_lose_to_eq9():
    X = uniform(300, seed=3)
    y = np.c_[X[:, 0] * X[:, 2], np.sin(2.5 * X[:, 1])]  # output 1 depends on column 1 only
    eq9 = KernelEstimator(n_kernels=4).fit(X, y)
    auto = KernelEstimator(n_kernels=4, input_groups="auto", group_candidates=[[[0, 2], [1]]]).fit(X, y)
    assert auto.input_groups_ == [[0, 2], [1]]
    assert np.all(auto.validation_mse_ <= eq9.validation_mse_)
    Xt = uniform(200, seed=4)
    yt = np.c_[Xt[:, 0] * Xt[:, 2], np.sin(2.5 * Xt[:, 1])]
    assert np.all(np.abs(auto.predict(Xt) - yt).mean(0) < np.abs(eq9.predict(Xt) - yt).mean(0))
    # on a map that needs every input, Eq. 9 is kept
    Xs = factorial(5)
    smooth_auto = KernelEstimator(input_groups="auto").fit(Xs, smooth(Xs))
    assert smooth_auto.input_groups_ == [[0, 1, 2], [0, 1, 2]]


def test_warp_chosen_where_the_map_is_steep():
    """y = log(x0) + x1 on x0 in [0.01, 1]: a log-like warp of x0 wins the score and the test."""
    rng = np.random.default_rng(5)
    X = np.c_[10 ** rng.uniform(-2, 0, 200), rng.uniform(-1, 1, 200)]
    y = np.log(X[:, 0]) + X[:, 1]
    plain = KernelEstimator(n_kernels=4).fit(X, y)
    warped = KernelEstimator(n_kernels=4, warp="validate").fit(X, y)
    assert warped.warps_[0][0] <= 0.0 and warped.warps_[0][1] == 1.0  # x1 spans 0: never warped
    Xt = np.c_[10 ** rng.uniform(-2, 0, 300), rng.uniform(-1, 1, 300)]
    yt = np.log(Xt[:, 0]) + Xt[:, 1]
    assert np.abs(warped.predict(Xt) - yt).mean() < 0.3 * np.abs(plain.predict(Xt) - yt).mean()
    # Eq. 3 by hand in the warped coordinate
    lam, lo, hi = warped.warps_[0][0], X[:, 0].min(), X[:, 0].max()
    g = (lambda t: t) if lam == 0 else (lambda t: np.expm1(lam * t) / lam)
    u0 = g(np.log(Xt[:5, 0] / lo)) / g(np.log(hi / lo))
    u1 = (Xt[:5, 1] - X[:, 1].min()) / np.ptp(X[:, 1])
    c, h = np.linspace(0, 1, 4), 1 / 3
    w = [np.exp(-((u[:, None] - c) ** 2) / (2 * (f * h) ** 2)) for u, f in zip((u0, u1), warped.sigma_factors_[0])]
    gam = w[0][:, :, None] * w[1][:, None, :]
    by_hand = (gam * warped.theta_[0]).sum((1, 2)) / gam.sum((1, 2))
    np.testing.assert_allclose(warped.predict(Xt[:5]), by_hand, rtol=1e-10)
    np.testing.assert_allclose(warped.predict_one(Xt[0]), warped.predict(Xt[:1]), rtol=1e-12)


def test_lattice_axis_keeps_sigma_at_least_its_level_spacing():
    X = factorial(5)  # every axis on 5 levels
    est = KernelEstimator(n_kernels=5, warp="validate").fit(X, smooth(X))
    for f, w in zip(est.sigma_factors_, est.warps_):
        assert np.all(f >= 1.0) and np.all(w == 1.0)  # level spacing = kernel spacing here


def test_kernel_count_by_validation():
    X = uniform(400, seed=10)
    y = np.c_[np.sin(6 * X[:, 0]), X[:, 1]]  # a wiggly and a flat output
    est = KernelEstimator(n_kernels="validate", kernel_grid=(2, 7)).fit(X, y)
    assert est.n_kernels_[0] == 7
    assert [t.shape for t in est.theta_][0] == (7, 7, 7)


# ---------------------------------------------------------------------------------------
# numerical robustness (issue 11, item 3)
# ---------------------------------------------------------------------------------------
def test_huge_inputs_give_the_saturated_prediction():
    X = factorial(4)
    est = KernelEstimator(input_groups="auto", warp="validate").fit(X + [0, 2, 0], smooth(X))
    for big in (1e154, 1e200, 1e300, -1e300):
        q = np.array([[big, 0.0, 1.0], [1.0, big, 1.0], [1.0, 0.0, big]])
        pred = est.predict(q)
        assert np.all(np.isfinite(pred)), (big, pred)
        far = np.where(np.abs(q) > 1e100, np.sign(q) * 1e120, q)  # also beyond every kernel tail
        np.testing.assert_array_equal(pred, est.predict(far))
        for row in q:
            assert np.all(np.isfinite(est.predict_one(row)))


@pytest.mark.parametrize(
    ("params", "match"),
    [
        ({"sigma": 1e-200}, "sigma"),
        ({"sigma": 1e200}, "sigma"),
        ({"sigma_grid": (1.0, 1e-200)}, "sigma_grid"),
        ({"sigma": True}, "sigma"),
        ({"sigma_selection": "loo"}, "sigma_selection"),
        ({"n_folds": 1}, "n_folds"),
        ({"n_kernels": "auto"}, "n_kernels"),
        ({"n_kernels": "validate", "kernel_grid": ()}, "kernel_grid"),
        ({"input_groups": "all"}, "input_groups"),
        ({"input_groups": "auto", "group_candidates": [[[0, 9], [1]]]}, r"group_candidates\[0\]\[0\]"),
        ({"warp": "log"}, "warp"),
        ({"warp": "validate", "warp_powers": (5.0,)}, "warp_powers"),
        ({"scoring": "r2"}, "scoring"),
    ],
)
def test_bad_selection_parameters_named(params, match):
    X = factorial(3)
    with pytest.raises(ValidationError, match=match):
        KernelEstimator(**params).fit(X, smooth(X))


def test_overflowing_range_refused():
    X = factorial(3)
    X[0, 0], X[1, 0] = -1e308, 1e308
    with pytest.raises(ValidationError, match="overflows"):
        KernelEstimator().fit(X, smooth(factorial(3)))


# ---------------------------------------------------------------------------------------
# model files edited with a recomputed checksum (issue 11, item 3)
# ---------------------------------------------------------------------------------------


rewrite_bundle.__test__ = False


def _set(key, value):
    def edit(d):
        d[key] = value
    return edit


def _params(key, value):
    def edit(d):
        d["params"][key] = value
    return edit


@pytest.mark.parametrize(
    ("meta_edit", "array_edit", "match"),
    [
        (_set("n_outputs", 0), None, "n_outputs"),
        (_set("n_outputs", "2"), None, "n_outputs"),
        (_set("n_outputs", 2.0), None, "n_outputs"),
        (_set("n_features_in", -1), None, "n_features_in"),
        (_set("n_features_in", True), None, "n_features_in"),
        (_set("y_1d", "no"), None, "y_1d"),
        (_set("y_1d", True), None, "y_1d"),
        (_set("input_groups", []), None, "input_groups"),
        (_set("input_groups", [[0, 1, 2], []]), None, "input_groups"),
        (_set("input_groups", [[0, 1, 2], [1, 7]]), None, "input_groups"),
        (_set("input_groups", [[0, 1, 2], ["1", "2"]]), None, "input_groups"),
        (_set("n_kernels", [3]), None, "n_kernels"),
        (_set("n_kernels", [3, 0]), None, "n_kernels"),
        (_set("n_kernels", [3, "3"]), None, "n_kernels"),
        (_set("n_kernels", [3, 3.0]), None, "n_kernels"),
        (_set("feature_names_in", ["a"]), None, "feature_names_in"),
        (_params("sigma", -1.0), None, "params"),
        (_params("ridge", "none"), None, "params"),
        (_params("n_folds", 0), None, "params"),
        (_params("bogus", 1), None, "bogus"),
        (None, lambda a: a.update(sigma_factor_0=-a["sigma_factor_0"]), "sigma_factor_0"),
        (None, lambda a: a.update(sigma_factor_1=np.full(2, 1e-200)), "sigma_factor_1"),
        (None, lambda a: a.update(sigma_factor_1=np.ones(3)), "sigma_factor_1"),
        (None, lambda a: a.update(theta_0=a["theta_0"][:-1]), "theta_0"),
        (None, lambda a: a.update(theta_1=np.full_like(a["theta_1"], np.nan)), "theta_1"),
        (None, lambda a: a.update(theta_1=a["theta_1"].astype(str)), "theta_1"),
        (None, lambda a: a.update(warp_0=np.array([1.0, 1.0, 9.0])), "warp_0"),
        (None, lambda a: a.update(warp_1=np.ones(3)), "warp_1"),
        (None, lambda a: a.update(input_min=a["input_max"] + 1), "input_min"),
        (None, lambda a: a.update(input_max=np.ones(2)), "input_max"),
        (None, lambda a: a.update(validation_mse=np.ones(3)), "validation_mse"),
        (None, lambda a: a.pop("theta_1"), "theta_1"),
    ],
)
def test_edited_fields_refused_naming_the_field(fitted, tmp_path, meta_edit, array_edit, match):
    path = fitted.save(tmp_path / "map")
    rewrite_bundle(path, meta_edit, array_edit)
    with pytest.raises(ModelFileError, match=match):
        KernelEstimator.load(path)
    with pytest.raises(ModelFileError, match=match):
        load_estimator(path)


def test_unedited_rewrite_still_loads(fitted, tmp_path):
    path = fitted.save(tmp_path / "map")
    rewrite_bundle(path)  # the helper itself changes nothing
    np.testing.assert_array_equal(KernelEstimator.load(path).predict(X_TEST), fitted.predict(X_TEST))


def test_warped_map_round_trip(tmp_path):
    rng = np.random.default_rng(5)
    X = np.c_[10 ** rng.uniform(-2, 0, 120), rng.uniform(-1, 1, 120), rng.uniform(0.5, 1, 120)]
    y = np.c_[np.log(X[:, 0]) + X[:, 1], X[:, 2] ** 2]
    est = KernelEstimator(warp="validate", input_groups="auto").fit(X, y)
    assert any(np.any(w != 1.0) for w in est.warps_)
    back = KernelEstimator.load(est.save(tmp_path / "w"))
    np.testing.assert_array_equal(back.predict(X[:30]), est.predict(X[:30]))
    for a, b in zip(back.warps_, est.warps_):
        np.testing.assert_array_equal(a, b)


# ---------------------------------------------------------------------------------------
# output warp (the radius where it saturates)
# ---------------------------------------------------------------------------------------
def test_output_warp_is_exponential_and_inverted_exactly():
    X = uniform(150, seed=11)
    y = np.c_[np.log1p(3 * X[:, 0]), X[:, 1]]  # a saturating output and a plain one
    est = KernelEstimator(output_warp=[2.0, 0.0]).fit(X, y)
    np.testing.assert_array_equal(est.output_warps_, [2.0, 0.0])
    # the map of output 0 is Eq. 3 on z = exp(2 (y - y_min) / span), unwarped after
    lo, span = y[:, 0].min(), np.ptp(y[:, 0])
    z_map = KernelEstimator(sigma=est.sigma_factors_[0]).fit(X, np.exp(2 * (y[:, 0] - lo) / span))
    np.testing.assert_allclose(est.predict(X_TEST)[:, 0], lo + span * np.log(z_map.predict(X_TEST)) / 2, rtol=1e-9)
    np.testing.assert_allclose(est.predict_one(X_TEST[0]), est.predict(X_TEST[:1])[0], rtol=1e-12)
    with pytest.raises(ValidationError, match="output_warp"):
        KernelEstimator(output_warp=[2.0]).fit(X, y)
    with pytest.raises(ValidationError, match="output_warp"):
        KernelEstimator(output_warp=[20.0, 0.0]).fit(X, y)


def test_output_warp_by_validation_only_where_it_helps():
    rng = np.random.default_rng(12)
    X = rng.uniform(0, 1, (300, 2))
    y = np.c_[np.exp(4 * X[:, 0]) + X[:, 1], X[:, 1]]  # output 0 is exponential in x0
    est = KernelEstimator(output_warp="validate", output_warp_rates=(1.0, -1.0)).fit(X, y)
    plain = KernelEstimator().fit(X, y)
    assert est.output_warps_[1] == 0.0 or est.validation_mse_[1] < plain.validation_mse_[1]
    # never worse; an output left unwarped is scored by the same fit up to the BLAS's summation
    # order (4.3006438094e-05 against 4.3006438092e-05 seen on an AMD EPYC's OpenBLAS kernels)
    assert np.all(est.validation_mse_ <= plain.validation_mse_ * (1 + 1e-9))


def test_constant_output_never_warped():
    X = factorial(3)
    y = np.c_[np.ones(len(X)), X[:, 0]]
    est = KernelEstimator(output_warp="validate").fit(X, y)
    assert est.output_warps_[0] == 0.0
    np.testing.assert_allclose(est.predict(X_TEST)[:, 0], 1.0, rtol=1e-4)  # ridge 1e-8: ~1e-5
