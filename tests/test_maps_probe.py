"""Probes of the maps as a scikit-learn user meets them: API conventions, model files, analysis."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from dmpmanifold.estimators.methods import estimator_for

# small settings: these tests check behaviour, not tuning
FAST = {
    "dnn": dict(hidden_layers=1, neurons=8, learning_rates=0.01, max_epochs=30),
    "gp": dict(n_restarts_optimizer=0),
    "kernel_ridge": dict(alphas=(1e-4,), gammas=(0.3,), cv=3),
    "knn": dict(neighbors_grid=(3,), cv=3),
    "gmr": dict(max_components=3, reg_covars=(1e-3,)),
}


def _fast(method: str, **params):
    return estimator_for(method, **{**FAST.get(method, {}), **params})


@pytest.mark.parametrize("method", ["dnn", "gp", "kernel_ridge", "knn"])
def test_a_column_of_one_value_is_not_scaled_by_its_round_off(method):
    # 125 rows of h = 1.1 have a std of 2.7e-15 (round-off of the mean), not 0: scaling by
    # it made a query 1e-7 m off that height, inside the support, a far outlier (the network
    # answered ~1e6 for outputs of order 1; the GP moved by a third of the output range)
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.uniform(0.5, 1.5, 125), rng.uniform(-0.5, 0.5, 125), np.full(125, 1.1)])
    Y = np.column_stack([0.5 * X[:, 0], X[:, 1]])
    assert X[:, 2].std() > 0  # the round-off this test is about
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        est = _fast(method).fit(X, Y)
    q = X[:5].copy()
    q[:, 2] += 1e-7
    assert est.in_support(q).all()
    np.testing.assert_allclose(est.predict(q), est.predict(X[:5]), atol=1e-4)
    assert est.x_scale_[2] == 1.0
