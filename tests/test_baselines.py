"""The comparison maps: GP, kernel ridge, KNN and the linear extrapolation baseline."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.kernel_ridge import KernelRidge
from sklearn.neighbors import KNeighborsRegressor
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.utils.estimator_checks import check_estimator

from dmpmanifold.errors import ModelFileError
from dmpmanifold.estimators._base import load_estimator
from dmpmanifold.estimators.baselines import (
    GaussianProcessBaseline,
    KernelRidgeBaseline,
    KNNBaseline,
    LinearExtrapolationBaseline,
)
from dmpmanifold.estimators.kernel import KernelEstimator

pytestmark = [
    # noise-free data push the GP's white noise to its lower bound, on purpose
    pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning"),
    pytest.mark.filterwarnings("ignore::sklearn.exceptions.SkipTestWarning"),
]

LO = np.array([0.5, -1.2, 0.4])
HI = np.array([1.8, 1.2, 1.4])


def smooth(X: np.ndarray) -> np.ndarray:
    r, a, h = X.T
    return np.c_[r * (1 + 0.3 * h**2) + 0.1 * np.sin(a), np.sin(a) * (1 + 0.2 * r) + 0.1 * h]


def factorial(q: int) -> np.ndarray:
    axes = [np.linspace(lo, hi, q) for lo, hi in zip(LO, HI)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


X_TRAIN = factorial(5)  # 125 rows
Y_TRAIN = smooth(X_TRAIN)
X_TEST = LO + (HI - LO) * np.random.default_rng(1).random((125, 3))
Y_TEST = smooth(X_TEST)

# test-set MAE bounds per output on the smooth function (measured values in comments)
BOUNDS = {
    "gp": ([1e-3, 3e-3], lambda: GaussianProcessBaseline(n_restarts_optimizer=1)),  # ~8e-5, 6e-4
    "krr": ([1e-3, 3e-3], lambda: KernelRidgeBaseline()),  # ~8e-5, 3e-4
    "knn": ([0.08, 0.12], lambda: KNNBaseline()),  # ~0.040, 0.059
    "taylor": ([0.1, 0.12], lambda: LinearExtrapolationBaseline()),  # ~0.050, 0.055
    "plane": ([0.1, 0.12], lambda: LinearExtrapolationBaseline(method="global")),  # ~0.055, 0.070
}


@pytest.fixture(scope="module")
def fitted() -> dict:
    return {name: make().fit(X_TRAIN, Y_TRAIN) for name, (_, make) in BOUNDS.items()}


@pytest.mark.parametrize(
    "est",
    [
        # small searches: the checks test the API and the code paths, not the tuning
        # (defaults pass too, in ~15-30 s each)
        GaussianProcessBaseline(n_restarts_optimizer=0),
        KernelRidgeBaseline(alphas=(1e-4, 1e-2), gammas=(0.1, 1.0), cv=3),
        KNNBaseline(neighbors_grid=(1, 3, 5), cv=3),
        LinearExtrapolationBaseline(),
        LinearExtrapolationBaseline(method="global"),
    ],
    ids=lambda e: f"{type(e).__name__}-{getattr(e, 'method', '')}",
)
def test_check_estimator_passes(est):
    check_estimator(est)


@pytest.mark.parametrize("name", list(BOUNDS))
def test_fits_smooth_function(fitted, name):
    err = np.abs(fitted[name].predict(X_TEST) - Y_TEST).mean(axis=0)
    assert np.all(err < BOUNDS[name][0]), (name, err)


def test_linearisation_is_local(fitted):
    """The paper's point: a tangent plane is good near its throw only, worse than the kernel map."""
    lin = fitted["taylor"]
    kern = KernelEstimator().fit(X_TRAIN, Y_TRAIN)
    lin_err = np.abs(lin.predict(X_TEST) - Y_TEST).mean(axis=0)
    kern_err = np.abs(kern.predict(X_TEST) - Y_TEST).mean(axis=0)
    assert np.all(lin_err > 2 * kern_err), (lin_err, kern_err)
    # exact at the anchor (the known throw), which is the training row nearest the centroid
    i0 = lin.anchor_index_
    assert i0 == int(np.argmin(np.sum(((X_TRAIN - X_TRAIN.mean(0)) / X_TRAIN.std(0)) ** 2, axis=1)))
    np.testing.assert_allclose(lin.predict(lin.anchor_[None])[0], Y_TRAIN[i0], atol=1e-12)
    # error grows with the distance from the anchor
    dist = np.linalg.norm((X_TEST - lin.anchor_) / (HI - LO), axis=1)
    e = np.abs(lin.predict(X_TEST) - Y_TEST).sum(axis=1)
    near, far = dist < np.quantile(dist, 0.25), dist > np.quantile(dist, 0.75)
    assert e[near].mean() < 0.5 * e[far].mean()


def test_linear_exact_on_affine_map():
    X = np.random.default_rng(3).random((40, 3))
    A = np.array([[1.0, -2.0, 0.5], [0.3, 0.0, 4.0]])
    Y = X @ A.T + [0.1, -0.7]
    for est in (LinearExtrapolationBaseline(anchor=[0.2, 0.9, 0.4], n_neighbors=6), LinearExtrapolationBaseline(method="global")):
        est.fit(X, Y)
        np.testing.assert_allclose(est.coef_, A, atol=1e-10)
        np.testing.assert_allclose(est.predict(X_TEST), X_TEST @ A.T + [0.1, -0.7], atol=1e-10)
    anchored = LinearExtrapolationBaseline(anchor=[0.2, 0.9, 0.4]).fit(X, Y)
    i0 = int(np.argmin(np.sum(((X - X.mean(0)) / X.std(0) - ([0.2, 0.9, 0.4] - X.mean(0)) / X.std(0)) ** 2, axis=1)))
    assert anchored.anchor_index_ == i0


def test_gp_matches_sklearn_mean_and_std(fitted):
    gp = fitted["gp"]
    Z = (X_TRAIN - gp.x_mean_) / gp.x_scale_
    Zq = (X_TEST - gp.x_mean_) / gp.x_scale_
    mean, std = gp.predict(X_TEST, return_std=True)
    for j in range(2):
        ref = GaussianProcessRegressor(gp.kernels_[j], normalize_y=True, optimizer=None).fit(Z, Y_TRAIN[:, j])
        m_ref, s_ref = ref.predict(Zq, return_std=True)
        np.testing.assert_allclose(mean[:, j], m_ref, rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(std[:, j], s_ref, rtol=1e-5, atol=1e-8)
    assert gp.kernels_[0].k1.k2.length_scale.shape == (3,)  # ARD


def test_kernel_ridge_matches_sklearn(fitted):
    krr = fitted["krr"]
    Z = (X_TRAIN - krr.x_mean_) / krr.x_scale_
    for j in range(2):
        ys = (Y_TRAIN[:, j] - krr.y_mean_[j]) / krr.y_std_[j]
        ref = KernelRidge(alpha=krr.alpha_[j], kernel="rbf", gamma=krr.gamma_[j]).fit(Z, ys)
        pred = ref.predict((X_TEST - krr.x_mean_) / krr.x_scale_) * krr.y_std_[j] + krr.y_mean_[j]
        np.testing.assert_allclose(krr.predict(X_TEST)[:, j], pred, rtol=1e-9, atol=1e-12)
        assert krr.alpha_[j] in KernelRidgeBaseline().alphas and krr.gamma_[j] in KernelRidgeBaseline().gammas


def test_knn_matches_scaled_sklearn_and_interpolates():
    knn = KNNBaseline(n_neighbors=4).fit(X_TRAIN, Y_TRAIN)
    ref = Pipeline([("s", StandardScaler()), ("k", KNeighborsRegressor(4, weights="distance"))]).fit(X_TRAIN, Y_TRAIN)
    np.testing.assert_allclose(knn.predict(X_TEST), ref.predict(X_TEST), rtol=1e-12)
    np.testing.assert_allclose(knn.predict(X_TRAIN[:10]), Y_TRAIN[:10])
    assert KNNBaseline().fit(X_TRAIN, Y_TRAIN).n_neighbors_ in (1, 2, 3, 5, 8, 13, 21)


@pytest.mark.parametrize("name", list(BOUNDS))
def test_save_load_round_trip(fitted, name, tmp_path):
    est = fitted[name]
    path = est.save(tmp_path / name)
    back = type(est).load(path)
    np.testing.assert_array_equal(back.predict(X_TEST), est.predict(X_TEST))
    np.testing.assert_array_equal(back.in_support(X_TEST), est.in_support(X_TEST))
    again = load_estimator(path)
    assert type(again) is type(est)
    np.testing.assert_array_equal(again.predict(X_TEST), est.predict(X_TEST))
    if name == "gp":
        np.testing.assert_array_equal(back.predict(X_TEST, return_std=True)[1], est.predict(X_TEST, return_std=True)[1])
    # the folder is refused once edited
    data = (path / "arrays.npz").read_bytes()
    (path / "arrays.npz").write_bytes(data[:-10])
    with pytest.raises(ModelFileError):
        type(est).load(path)


def test_same_seed_same_model():
    a = KernelRidgeBaseline(random_state=3).fit(X_TRAIN, Y_TRAIN)
    b = KernelRidgeBaseline(random_state=3).fit(X_TRAIN, Y_TRAIN)
    np.testing.assert_array_equal(a.predict(X_TEST), b.predict(X_TEST))


def test_single_output_shape_and_support(fitted):
    est = KNNBaseline().fit(X_TRAIN, Y_TRAIN[:, 0])
    assert est.predict(X_TEST).shape == (125,)
    flags = fitted["gp"].in_support(np.array([[1.0, 0.0, 0.9], [2.0, 0.0, 0.9]]))
    assert flags.tolist() == [True, False]


@pytest.mark.parametrize(
    ("est", "match"),
    [
        (GaussianProcessBaseline(n_restarts_optimizer=-1), "n_restarts_optimizer"),
        (GaussianProcessBaseline(length_scale_bounds=(1.0, 0.1)), "length_scale_bounds"),
        (KernelRidgeBaseline(alphas=()), "alphas"),
        (KernelRidgeBaseline(gammas=(-1.0,)), "gammas"),
        (KernelRidgeBaseline(cv=1), "cv"),
        (KNNBaseline(n_neighbors=0), "n_neighbors"),
        (KNNBaseline(n_neighbors="auto"), "n_neighbors"),
        (KNNBaseline(neighbors_grid=(0, 1)), "neighbors_grid"),
        (LinearExtrapolationBaseline(method="quadratic"), "method"),
        (LinearExtrapolationBaseline(anchor=[1.0, 2.0]), "anchor"),
        (LinearExtrapolationBaseline(n_neighbors=1), "n_neighbors"),
    ],
)
def test_bad_hyper_parameters_named(est, match):
    with pytest.raises(ValueError, match=match):
        est.fit(X_TRAIN, Y_TRAIN)
