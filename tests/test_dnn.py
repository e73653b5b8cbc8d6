"""Tests of DNNEstimator: fit quality, grid search, stacked training, persistence, sklearn API."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
import torch
from sklearn.base import clone
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler

from dmpmanifold.errors import ModelFileError, ValidationError
from dmpmanifold.estimators import dnn
from dmpmanifold.estimators.dnn import DNNEstimator


def smooth_task_meta(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A smooth nonlinear stand-in for the throw data: (r, alpha) -> (R, beta, h)."""
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.6, 1.6, n)
    a = rng.uniform(-0.8, 0.8, n)
    u = r - 0.6
    R = 0.5 + 0.2 * np.sqrt(u) * (1 - 0.15 * a**2)
    beta = a * (1 - 0.12 * u) + 0.05 * np.sin(3 * a) * u
    h = 0.4 + 0.9 * u**2 * np.cos(a) + 0.1 * np.tanh(4 * (r - 1.1))
    return np.column_stack([r, a]), np.column_stack([R, beta, h])


# small settings shared by the quick tests: 2 x 2 x 2 = 8 members, float64 for exact comparisons
SMALL = dict(hidden_layers=(2, 3), neurons=(8, 16), learning_rates=(0.01, 0.002), max_epochs=40, dtype="float64")


@pytest.fixture(scope="module", autouse=True)
def one_torch_thread():
    # tiny tensor operations on two OpenMP threads of a shared machine are 10x slower, not faster
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def data():
    return smooth_task_meta(300, seed=1)


@pytest.fixture(scope="module")
def fitted(data):
    X, Y = data
    return DNNEstimator(**SMALL).fit(X, Y)


# -------------------------------------------------------------------------------------------
# fit quality and selection
# -------------------------------------------------------------------------------------------
def test_fits_smooth_function_within_two_percent_of_range():
    X, Y = smooth_task_meta(500, seed=0)
    Xt, Yt = smooth_task_meta(2000, seed=99)
    est = DNNEstimator(hidden_layers=(2, 3), neurons=32, learning_rates=(0.01, 0.003), max_epochs=300).fit(X, Y)
    mae = np.abs(est.predict(Xt) - Yt).mean(axis=0)  # (3,)
    span = Yt.max(axis=0) - Yt.min(axis=0)
    # the full paper grid reaches < 0.7 % of the range on this function; 2 % leaves room
    assert np.all(mae < 0.02 * span), mae / span


def test_grid_search_keeps_least_validation_member(fitted, data):
    cv = fitted.cv_results_
    n_members = 8
    assert all(len(v) == n_members for v in cv.values())
    best = int(np.argmin(cv["val_mae"]))
    assert fitted.best_index_ == best
    assert cv["rank_val_mae"][best] == 1
    assert fitted.best_val_mae_ == pytest.approx(cv["val_mae"][best])
    assert fitted.best_params_ == cv["params"][best]
    assert fitted.best_params_ == {
        "hidden_layers": int(cv["param_hidden_layers"][best]),
        "neurons": int(cv["param_neurons"][best]),
        "learning_rate": float(cv["param_learning_rate"][best]),
    }
    # the kept weights are those of the best epoch: they reproduce its validation loss
    X, Y = data
    order = dnn._DataOrder(len(X), 0.2, 0)
    val = order.val_idx.numpy()
    per_output = np.abs(fitted.predict(X[val]) - Y[val]).mean(axis=0)  # caller's units
    np.testing.assert_allclose(per_output, [cv[f"val_mae_output_{k}"][best] for k in range(3)], rtol=1e-9)
    scaled = (per_output / fitted.y_scale_) @ fitted.output_weights_
    assert scaled == pytest.approx(fitted.best_val_mae_, rel=1e-9)
    # architecture of the kept network
    assert len(fitted.coefs_) == fitted.best_params_["hidden_layers"] + 1
    assert fitted.coefs_[0].shape == (2, fitted.best_params_["neurons"])
    assert fitted.coefs_[-1].shape == (fitted.best_params_["neurons"], 3)


def test_validation_curves_match_table(fitted):
    curves = fitted.validation_curves_
    cv = fitted.cv_results_
    for i in range(len(curves)):
        run = curves[i][~np.isnan(curves[i])]
        assert len(run) == cv["n_epochs"][i]
        assert np.argmin(run) + 1 == cv["best_epoch"][i]
        assert run.min() == pytest.approx(cv["val_mae"][i])


# -------------------------------------------------------------------------------------------
# stacked training is the same as training alone
# -------------------------------------------------------------------------------------------
def _reference_fit(X, Y, depth, width, lr, epochs, seed=0, batch_size=32, weights=None):
    """The same network trained by plain autograd, nn.Linear and torch.optim.Adam."""
    Xs = (X - X.mean(0)) / X.std(0)
    Ys = (Y - Y.mean(0)) / Y.std(0)
    w = torch.full((Y.shape[1],), 1.0 / Y.shape[1], dtype=torch.float64) if weights is None else weights
    order = dnn._DataOrder(len(X), 0.2, seed)
    mats = dnn._init_member(X.shape[1], Y.shape[1], depth, width, dnn._member_seed(seed, depth, width))
    layers: list[torch.nn.Module] = []
    for k, m in enumerate(mats):
        lin = torch.nn.Linear(m.shape[0] - 1, m.shape[1], dtype=torch.float64)
        with torch.no_grad():
            lin.weight.copy_(m[:-1].T)
            lin.bias.copy_(m[-1])
        layers.append(lin)
        if k < len(mats) - 1:
            layers.append(torch.nn.ReLU())
    net = torch.nn.Sequential(*layers)
    opt = torch.optim.Adam(net.parameters(), lr=lr, foreach=False)
    Xt, Yt = torch.as_tensor(Xs), torch.as_tensor(Ys)
    x_tr, y_tr = Xt[order.train_idx], Yt[order.train_idx]
    x_val, y_val = Xt[order.val_idx], Yt[order.val_idx]
    curve = []
    for _ in range(epochs):
        perm = order.epoch()
        xe, ye = x_tr[perm], y_tr[perm]
        for s in range(0, len(xe), batch_size):
            loss = ((net(xe[s : s + batch_size]) - ye[s : s + batch_size]).abs() * w).sum(1).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        with torch.no_grad():
            curve.append(float(((net(x_val) - y_val).abs().mean(0) * w).sum()))
    return np.array(curve), net


def test_member_in_stack_matches_plain_autograd_training(data):
    X, Y = data
    epochs = 12
    est = DNNEstimator(**{**SMALL, "max_epochs": epochs, "patience": epochs + 1}).fit(X, Y)
    for depth, width, lr in [(3, 16, 0.002), (2, 8, 0.01)]:
        i = est.cv_results_["params"].index({"hidden_layers": depth, "neurons": width, "learning_rate": lr})
        ref_curve, _ = _reference_fit(X, Y, depth, width, lr, epochs)
        np.testing.assert_allclose(est.validation_curves_[i], ref_curve, rtol=1e-9)


def test_grid_member_equals_grid_of_one(data):
    X, Y = data
    epochs = 12
    kw = {**SMALL, "max_epochs": epochs, "patience": epochs + 1}
    grid = DNNEstimator(**kw).fit(X, Y)
    alone = DNNEstimator(**{**kw, "hidden_layers": 3, "neurons": 16, "learning_rates": 0.002}).fit(X, Y)
    i = grid.cv_results_["params"].index(alone.best_params_)
    np.testing.assert_allclose(grid.validation_curves_[i], alone.validation_curves_[0], rtol=1e-10)
    assert grid.cv_results_["best_epoch"][i] == alone.cv_results_["best_epoch"][0]
    if grid.best_index_ == i:
        for a, b in zip(grid.coefs_, alone.coefs_):
            np.testing.assert_allclose(a, b, rtol=1e-9)


def test_mixed_width_stack_pads_exactly():
    """A stack may hold members of different widths; the padding must not change them."""
    n_in, n_out, n = 2, 3, 48
    gen = torch.Generator().manual_seed(0)
    x = torch.cat([torch.randn(n, n_in, generator=gen, dtype=torch.float64), torch.ones(n, 1, dtype=torch.float64)], dim=1)
    y = torch.randn(n, n_out, generator=gen, dtype=torch.float64)
    members = [dnn._Member(0, 2, 5, 0.01, 11), dnn._Member(1, 3, 9, 0.003, 12)]
    inits = [dnn._init_member(n_in, n_out, m.depth, m.width, m.seed) for m in members]
    stack = lambda mems, params, width: dnn._Stack.start(  # noqa: E731
        mems, params, width, n_in, n_out, torch.float64, torch.device("cpu"))
    kw = dict(x_train=x[:32], y_train=y[:32], batches=[(0, 16), (16, 32)], x_val=x[32:], y_val=y[32:],
              out_weights=np.full(n_out, 1 / n_out))
    # both members in one stack 9 wide, each alone at its own width, and the wide one padded to 12
    mixed = dnn._Grid([stack(members, inits, 9)], **kw)
    alone = dnn._Grid([stack([m], [p], m.width) for m, p in zip(members, inits)], **kw)
    padded = dnn._Grid([stack(members[1:], inits[1:], 12)], **kw)
    for epoch in range(15):
        perm = torch.randperm(32, generator=gen)
        for grid in (mixed, alone, padded):
            grid.train_epoch(perm)
    mae_mixed, = mixed.validation_mae()
    mae_alone = alone.validation_mae()
    # equal up to rounding: MKL rounds a batched product of 2 matrices differently from 1
    # (~1e-12 here, in float64), which is not the padding's doing
    for st, mae in zip(alone.stacks, mae_alone):
        row = [m.index for m in mixed.stacks[0].members].index(st.members[0].index)
        np.testing.assert_allclose(mae_mixed[row], mae[0], rtol=1e-9)
        for a, b in zip(mixed.stacks[0].member_snapshot(row), st.member_snapshot(0)):
            np.testing.assert_allclose(a.numpy(), b.numpy(), rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(padded.validation_mae()[0][0], mae_alone[1][0], rtol=1e-9)
    # and the padding is still exactly zero
    st = mixed.stacks[0]
    narrow_row = [m.width for m in st.members].index(5)
    w_hidden = st.W[1][narrow_row]  # (9 + 1, 9)
    assert torch.count_nonzero(w_hidden[5:9]) == 0 and torch.count_nonzero(w_hidden[:, 5:]) == 0
    assert torch.count_nonzero(padded.stacks[0].W[2][0][9:12]) == 0


def test_narrow_stacks_are_padded_to_a_multiple_of_4_and_wide_ones_left_alone():
    assert [dnn._stack_width(w) for w in (1, 4, 5, 9, 10, 12, 13, 15)] == [4, 4, 8, 12, 12, 12, 16, 16]
    assert [dnn._stack_width(w) for w in (16, 20, 32, 64)] == [16, 20, 32, 64]


def test_stack_without_a_member_keeps_the_others_state():
    """Dropping stopped members carries the others' weights, moments and best weights over."""
    n_in, n_out, n = 2, 3, 48
    gen = torch.Generator().manual_seed(1)
    x = torch.cat([torch.randn(n, n_in, generator=gen, dtype=torch.float64), torch.ones(n, 1, dtype=torch.float64)], dim=1)
    y = torch.randn(n, n_out, generator=gen, dtype=torch.float64)
    members = [dnn._Member(i, d, 8, lr, 20 + i) for i, (d, lr) in enumerate([(3, 0.01), (2, 0.003), (3, 0.002), (1, 0.01)])]
    inits = [dnn._init_member(n_in, n_out, m.depth, m.width, m.seed) for m in members]
    kw = dict(x_train=x[:32], y_train=y[:32], batches=[(0, 16), (16, 32)], x_val=x[32:], y_val=y[32:],
              out_weights=np.full(n_out, 1 / n_out))
    start = lambda mems: dnn._Stack.start(  # noqa: E731
        mems, [inits[m.index] for m in mems], 8, n_in, n_out, torch.float64, torch.device("cpu"))
    shrinking = dnn._Grid([start(members)], **kw)
    kept = [members[1], members[2]]
    reference = dnn._Grid([start(kept)], **kw)
    perms = [torch.randperm(32, generator=gen) for _ in range(10)]
    for epoch, perm in enumerate(perms):
        for grid in (shrinking, reference):
            grid.train_epoch(perm)
            grid.stacks[0].keep_best(np.ones(grid.stacks[0].n_members, dtype=bool) if epoch == 4 else
                                     np.zeros(grid.stacks[0].n_members, dtype=bool))
        if epoch == 5:
            # rows are sorted deepest first: the depth-3 member 0 and the depth-1 member 3
            rows = [r for r, m in enumerate(shrinking.stacks[0].members) if m.index in (0, 3)]
            shrinking.drop(0, rows)
    assert [m.index for m in shrinking.stacks[0].members] == [m.index for m in reference.stacks[0].members]
    np.testing.assert_allclose(shrinking.validation_mae()[0], reference.validation_mae()[0], rtol=1e-12)
    a, b = shrinking.stacks[0], reference.stacks[0]
    for r in range(2):
        for u, w in zip(a.member_best(r) + a.member_snapshot(r), b.member_best(r) + b.member_snapshot(r)):
            np.testing.assert_allclose(u.numpy(), w.numpy(), rtol=1e-12, atol=1e-15)
    # the best weights are those of epoch 5 (index 4), not the current ones
    assert not np.allclose(a.member_best(0)[0].numpy(), a.member_snapshot(0)[0].numpy())


def test_keep_best_with_a_mixed_mask_copies_exactly_the_flagged_members():
    """Members improve on different epochs: each keeps the weights of its own last gain, in every
    layer, including the deep layers that only the deeper members of the stack have."""
    n_in, n_out, n = 2, 3, 48
    gen = torch.Generator().manual_seed(2)
    x = torch.cat([torch.randn(n, n_in, generator=gen, dtype=torch.float64), torch.ones(n, 1, dtype=torch.float64)], dim=1)
    y = torch.randn(n, n_out, generator=gen, dtype=torch.float64)
    members = [dnn._Member(i, d, 8, 0.01, 30 + i) for i, d in enumerate([3, 2, 1])]
    inits = [dnn._init_member(n_in, n_out, m.depth, m.width, m.seed) for m in members]
    st = dnn._Stack.start(members, inits, 8, n_in, n_out, torch.float64, torch.device("cpu"))
    grid = dnn._Grid([st], x_train=x[:32], y_train=y[:32], batches=[(0, 16), (16, 32)], x_val=x[32:],
                     y_val=y[32:], out_weights=np.full(n_out, 1 / n_out))
    assert [m.depth for m in st.members] == [3, 2, 1]  # deepest first: layer 2 holds row 0 only
    flags = {2: [True, False, True], 4: [False, True, False]}  # epoch -> improved per row
    expected: dict[int, list[torch.Tensor]] = {}
    for epoch in range(6):
        grid.train_epoch(torch.randperm(32, generator=gen))
        improved = np.array(flags.get(epoch, [False, False, False]))
        st.keep_best(improved)
        for row in np.flatnonzero(improved):
            expected[int(row)] = st.member_snapshot(int(row))
    for row in range(3):
        best, now = st.member_best(row), st.member_snapshot(row)
        assert len(best) == members[row].depth + 1
        for b, e in zip(best, expected[row]):
            torch.testing.assert_close(b, e, rtol=0, atol=0)
        assert not all(torch.equal(b, c) for b, c in zip(best, now))  # trained on since


# -------------------------------------------------------------------------------------------
# early stopping
# -------------------------------------------------------------------------------------------
def test_early_stopping_stops_patience_epochs_after_last_gain():
    rng = np.random.default_rng(3)
    X = rng.uniform(-1, 1, (200, 2))
    Y = np.column_stack([X[:, 0] + 0.5 * X[:, 1], X[:, 0] - X[:, 1]])  # linear: easy
    patience, max_epochs = 5, 400
    est = DNNEstimator(
        hidden_layers=2, neurons=8, learning_rates=(0.01, 0.003), max_epochs=max_epochs, patience=patience
    ).fit(X, Y)
    cv = est.cv_results_
    assert np.all(cv["n_epochs"] < max_epochs) and np.all(cv["stopped_early"])
    np.testing.assert_array_equal(cv["n_epochs"] - cv["best_epoch"], patience)
    for i, curve in enumerate(est.validation_curves_):
        run = curve[: cv["n_epochs"][i]]
        assert np.all(np.isnan(curve[cv["n_epochs"][i] :]))
        # no epoch after the best one beat it
        assert np.all(run[cv["best_epoch"][i] :] >= run[cv["best_epoch"][i] - 1])


def test_tol_requires_a_minimum_gain(data):
    X, Y = data
    kw = {**SMALL, "max_epochs": 200, "hidden_layers": 2, "neurons": 8, "learning_rates": 0.01}
    strict = DNNEstimator(**kw, tol=0.0).fit(X, Y)
    lax = DNNEstimator(**kw, tol=0.01).fit(X, Y)
    assert lax.cv_results_["n_epochs"][0] < strict.cv_results_["n_epochs"][0]


# -------------------------------------------------------------------------------------------
# seeds and loss weights
# -------------------------------------------------------------------------------------------
def test_same_seed_same_model_other_seed_other_model(data, fitted):
    X, Y = data
    again = DNNEstimator(**SMALL).fit(X, Y)
    np.testing.assert_array_equal(again.predict(X), fitted.predict(X))
    np.testing.assert_array_equal(again.cv_results_["val_mae"], fitted.cv_results_["val_mae"])
    other = DNNEstimator(**{**SMALL, "random_state": 1}).fit(X, Y)
    assert not np.allclose(other.predict(X), fitted.predict(X))


def test_thread_count_and_denormal_flag_are_restored(data):
    X, Y = data
    torch.set_num_threads(2)
    try:
        DNNEstimator(hidden_layers=1, neurons=4, learning_rates=0.01, max_epochs=2, n_threads=1).fit(X, Y)
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(1)
    assert not dnn._flush_denormal_is_on()


def test_output_weights_shift_the_error_between_outputs():
    # two unrelated targets; the loss weights decide which one the training serves
    rng = np.random.default_rng(5)
    X = rng.uniform(-1, 1, (400, 2))
    Y = np.column_stack([np.sin(3 * X[:, 0]) * X[:, 1], np.cos(3 * X[:, 1]) * X[:, 0]])
    kw = dict(hidden_layers=1, neurons=6, learning_rates=0.01, max_epochs=100, dtype="float64")
    for seed in range(3):
        first = DNNEstimator(**kw, output_weights=[1.0, 0.01], random_state=seed).fit(X, Y)
        second = DNNEstimator(**kw, output_weights=[0.01, 1.0], random_state=seed).fit(X, Y)
        e1 = [first.cv_results_[f"val_mae_output_{k}"][0] for k in range(2)]
        e2 = [second.cv_results_[f"val_mae_output_{k}"][0] for k in range(2)]
        assert e1[0] < 0.7 * e2[0] and e2[1] < 0.7 * e1[1], (seed, e1, e2)
    np.testing.assert_allclose(first.output_weights_, np.array([1.0, 0.01]) / 1.01)
    # the selection criterion is the weighted mean of the standardised per-output MAEs
    assert first.best_val_mae_ == pytest.approx((np.array(e1) / first.y_scale_) @ first.output_weights_)


# -------------------------------------------------------------------------------------------
# persistence
# -------------------------------------------------------------------------------------------
def test_save_load_round_trip(tmp_path: Path, fitted, data):
    X, _ = data
    path = fitted.save(tmp_path / "dnn")
    loaded = DNNEstimator.load(path)
    np.testing.assert_array_equal(loaded.predict(X), fitted.predict(X))
    assert loaded.get_params() == fitted.get_params()
    assert loaded.best_params_ == fitted.best_params_
    for key, value in fitted.cv_results_.items():
        if key == "params":
            assert loaded.cv_results_[key] == value
        else:
            np.testing.assert_array_equal(loaded.cv_results_[key], value)
    np.testing.assert_array_equal(loaded.validation_curves_, fitted.validation_curves_)
    np.testing.assert_array_equal(loaded.in_support(X), fitted.in_support(X))


def test_round_trip_with_array_weights_and_1d_target(tmp_path: Path, data):
    X, Y = data
    est = DNNEstimator(
        hidden_layers=1, neurons=4, learning_rates=0.01, max_epochs=5, output_weights=np.array([1.0])
    ).fit(X, Y[:, 0])
    loaded = DNNEstimator.load(est.save(tmp_path / "one"))
    assert loaded.predict(X).shape == (len(X),)
    np.testing.assert_array_equal(loaded.predict(X), est.predict(X))


def test_edited_or_foreign_version_file_is_refused(tmp_path: Path, fitted):
    path = fitted.save(tmp_path / "dnn")
    record = json.loads((path / "model.json").read_text())
    # a hand edit of one number inside meta breaks the checksum
    record["meta"]["best_val_mae"] = 0.0
    (path / "model.json").write_text(json.dumps(record))
    with pytest.raises(ModelFileError, match="checksum"):
        DNNEstimator.load(path)

    path = fitted.save(tmp_path / "dnn2")
    raw = bytearray((path / "arrays.npz").read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    (path / "arrays.npz").write_bytes(bytes(raw))
    with pytest.raises(ModelFileError):
        DNNEstimator.load(path)

    path = fitted.save(tmp_path / "dnn3")
    record = json.loads((path / "model.json").read_text())
    record["format_version"] = 99
    (path / "model.json").write_text(json.dumps(record))
    with pytest.raises(ModelFileError, match="format_version"):
        DNNEstimator.load(path)


def test_save_unfitted_is_refused(tmp_path: Path):
    with pytest.raises(ValueError, match="not fitted"):
        DNNEstimator().save(tmp_path / "x")


# -------------------------------------------------------------------------------------------
# input checks
# -------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "bad, name",
    [
        ({"hidden_layers": 0}, "hidden_layers"),
        ({"hidden_layers": (2, 2.5)}, "hidden_layers"),
        ({"neurons": []}, "neurons"),
        ({"neurons": "many"}, "neurons"),
        ({"learning_rates": -0.1}, "learning_rates"),
        ({"learning_rates": (0.01, float("nan"))}, "learning_rates"),
        ({"batch_size": 0}, "batch_size"),
        ({"max_epochs": 1.5}, "max_epochs"),
        ({"patience": 0}, "patience"),
        ({"tol": -1}, "tol"),
        ({"validation_fraction": 1.0}, "validation_fraction"),
        ({"output_weights": [1.0, 2.0]}, "output_weights"),
        ({"output_weights": [1.0, -1.0, 1.0]}, "output_weights"),
        ({"dtype": "float16"}, "dtype"),
        ({"device": "no-such-device"}, "device"),
        ({"n_threads": 0}, "n_threads"),
    ],
)
def test_bad_hyper_parameters_name_themselves(bad, name, data):
    X, Y = data
    with pytest.raises(ValidationError, match=name):
        DNNEstimator(**{**SMALL, **bad}).fit(X, Y)


def test_bad_data_is_refused(data, fitted):
    X, Y = data
    X_nan = X.copy()
    X_nan[3, 1] = np.nan
    with pytest.raises(ValueError, match="X"):
        DNNEstimator(**SMALL).fit(X_nan, Y)
    Y_inf = Y.copy()
    Y_inf[0, 0] = np.inf
    with pytest.raises(ValueError, match="y"):
        DNNEstimator(**SMALL).fit(X, Y_inf)
    with pytest.raises(ValueError):
        DNNEstimator(**SMALL).fit(X[:, 0], Y)  # 1-D X
    with pytest.raises(ValueError, match="inconsistent"):
        DNNEstimator(**SMALL).fit(X, Y[:-1])
    with pytest.raises(ValueError, match="features"):
        fitted.predict(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="NaN"):
        fitted.predict(np.array([[1.0, np.nan]]))
    with pytest.raises(ValueError, match="validation_fraction"):
        DNNEstimator(**{**SMALL, "validation_fraction": 0.6}).fit(X[:2], Y[:2])


# -------------------------------------------------------------------------------------------
# scikit-learn conventions
# -------------------------------------------------------------------------------------------
def test_check_estimator_passes_with_fast_settings():
    from sklearn.utils.estimator_checks import check_estimator

    est = DNNEstimator(hidden_layers=1, neurons=8, learning_rates=0.01, max_epochs=20)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # SkipTestWarning of the array-API check
        results = check_estimator(est, on_fail=None)
    failed = [(r["check_name"], r["exception"]) for r in results if r["status"] == "failed"]
    assert not failed
    assert sum(r["status"] == "passed" for r in results) >= 50


def test_pipeline_clone_and_support(data):
    X, Y = data
    pipe = Pipeline([("scale", StandardScaler()), ("dnn", DNNEstimator(**SMALL))]).fit(X, Y)
    assert pipe.predict(X).shape == Y.shape
    assert pipe.score(X, Y) > 0.9
    est = clone(pipe.named_steps["dnn"])
    assert not hasattr(est, "coefs_") and est.get_params() == DNNEstimator(**SMALL).get_params()
    # the support is the box of what the network saw (here: scaled inputs)
    net = pipe.named_steps["dnn"]
    inside = net.in_support(pipe.named_steps["scale"].transform(X))
    assert inside.all()
    y_pred, flags = net.predict_with_flags(np.array([[0.0, 0.0], [10.0, 0.0]]))
    assert y_pred.shape == (2, 3) and flags.tolist() == [True, False]


def test_one_dimensional_target_gives_one_dimensional_prediction(data):
    X, Y = data
    est = DNNEstimator(**SMALL).fit(X, Y[:, 1])
    assert est.predict(X[:5]).shape == (5,)
    assert est.n_outputs_ == 1


def test_prediction_is_plain_numpy(fitted, data):
    X, _ = data
    h = (X[:4] - fitted.x_mean_) / fitted.x_scale_
    for k, (w, b) in enumerate(zip(fitted.coefs_, fitted.intercepts_)):
        h = h @ w + b
        if k < len(fitted.coefs_) - 1:
            h = np.maximum(h, 0)
    np.testing.assert_allclose(fitted.predict(X[:4]), h * fitted.y_scale_ + fitted.y_mean_, rtol=1e-12)
    assert all(isinstance(w, np.ndarray) and w.dtype == np.float64 for w in fitted.coefs_)
