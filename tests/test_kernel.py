"""KernelEstimator (Eq. 3, 4, 9) and the error measures (Eq. 7, 8)."""

from __future__ import annotations

import json
import time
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
    for q in range(2, 6):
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


def test_predict_one_matches_and_is_fast():
    X = uniform(1000, seed=0)
    y = smooth(X)
    t0 = time.perf_counter()
    est = KernelEstimator(n_kernels=7).fit(X, y)  # 343 kernels per output
    fit_s = time.perf_counter() - t0
    assert fit_s < 5.0, fit_s  # ~0.2-0.3 s measured on 2 shared cores
    for x in X_TEST[:20]:
        np.testing.assert_allclose(est.predict_one(x), est.predict(x[None])[0], rtol=1e-12, atol=1e-14)
    x = X_TEST[0]
    times = []
    for _ in range(300):
        t0 = time.perf_counter()
        est.predict_one(x)
        times.append(time.perf_counter() - t0)
    assert np.median(times) < 5e-4, np.median(times)  # ~15 us measured; loose for loaded CI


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
