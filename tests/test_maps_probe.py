"""Probes of the maps as a scikit-learn user meets them: API conventions, model files, analysis."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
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


def test_gmr_on_two_rows_names_the_problem_or_fits():
    # with several reg_covars, 2 rows left folds of 1 row and GaussianMixture's own
    # "Found array with 1 sample(s) ... shape=(1, 5)" surfaced, about an array the user never gave
    from dmpmanifold.errors import ValidationError

    X = np.array([[0.0, 1.0, 2.0], [1.0, 0.0, 3.0]])
    Y = np.array([[0.0, 1.0], [1.0, 2.0]])
    with pytest.raises(ValidationError, match="2 rows are too few to cross-validate 3 reg_covars"):
        estimator_for("gmr").fit(X, Y)
    # one regulariser needs no cross-validation: two rows fit
    est = estimator_for("gmr", reg_covars=(1e-3,)).fit(X, Y)
    assert est.predict(X).shape == (2, 2)
    assert estimator_for("gmr").fit(np.vstack([X, X[:1] + 0.5]), np.vstack([Y, Y[:1]])).predict(X).shape == (2, 2)


@pytest.fixture(scope="module")
def kernel_folder(tmp_path_factory):
    from dmpmanifold.estimators.kernel import KernelEstimator

    rng = np.random.default_rng(0)
    X = rng.uniform(0.1, 1.0, (30, 2))
    est = KernelEstimator(sigma=1.0).fit(X, np.column_stack([X[:, 0] + X[:, 1] ** 2, X[:, 0] * X[:, 1]]))
    return est.save(tmp_path_factory.mktemp("maps") / "kernel")


def _damaged_copy(src, dst, how):
    import os
    import shutil

    shutil.copytree(src, dst)
    j = dst / "model.json"
    if how == "fifo":
        j.unlink()
        os.mkfifo(j)
    elif how == "dev_zero":
        j.unlink()
        j.symlink_to("/dev/zero")
    elif how == "binary":
        j.write_bytes(b"\xff\xfe\x00model")
    return dst


def test_load_estimator_refuses_what_the_class_loader_refuses(kernel_folder, tmp_path):
    # load_estimator peeked at model.json with read_text(): it hung on a FIFO, read /dev/zero
    # until MemoryError and let UnicodeDecodeError out; KernelEstimator.load refused all three
    import os
    import subprocess
    import sys

    from dmpmanifold.errors import ModelFileError
    from dmpmanifold.estimators._base import load_estimator

    fifo = _damaged_copy(kernel_folder, tmp_path / "fifo", "fifo")
    zero = _damaged_copy(kernel_folder, tmp_path / "zero", "dev_zero")
    code = ("import resource, sys\n"
            "resource.setrlimit(resource.RLIMIT_AS, (2**31, 2**31))\n"
            "from dmpmanifold.estimators._base import load_estimator as L\n"
            "for p in sys.argv[1:]:\n"
            "    try:\n        L(p)\n    except Exception as e:\n        print(type(e).__name__, e, flush=True)")
    # a child with a memory cap and a timeout: the old code hangs or eats memory here
    run = subprocess.run([sys.executable, "-c", code, str(zero), str(fifo)], capture_output=True, text=True, timeout=30,
                         env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    lines = run.stdout.splitlines()
    assert len(lines) == 2, (run.stdout, run.stderr[-500:])
    assert lines[0].startswith("ModelFileError") and "symbolic link out of the model folder" in lines[0]
    assert lines[1].startswith("ModelFileError") and "not a regular file" in lines[1]
    binary = _damaged_copy(kernel_folder, tmp_path / "binary", "binary")
    with pytest.raises(ModelFileError, match="does not hold a known map kind"):
        load_estimator(binary)


def test_load_estimator_on_the_model_json_file_names_the_folder(kernel_folder):
    from dmpmanifold.errors import ModelFileError
    from dmpmanifold.estimators._base import load_estimator

    with pytest.raises(ModelFileError, match="is not a dmpmanifold model folder"):
        load_estimator(kernel_folder / "model.json")  # was NotADirectoryError
    from dmpmanifold.estimators.kernel import KernelEstimator

    q = np.array([[0.5, 0.5], [0.2, 0.9]])
    np.testing.assert_array_equal(load_estimator(kernel_folder).predict(q), KernelEstimator.load(kernel_folder).predict(q))


def _analysis_table(n: int = 40) -> pd.DataFrame:
    rng = np.random.default_rng(1)
    a = rng.uniform(0.0, 1.0, n)
    return pd.DataFrame({"a_m": a, "b_m": a ** 2 + 0.1 * rng.uniform(size=n), "c_deg": rng.uniform(-30, 30, n)})


def test_analyze_refuses_boolean_columns_instead_of_casting_them():
    # analyze(DataFrame) analysed a boolean column as 0/1 (by default, too: pandas calls bool
    # numeric), where read_data, fit and every map refuse booleans as numbers
    from dmpmanifold.analysis.manifold import analyze
    from dmpmanifold.errors import ValidationError

    df = _analysis_table().assign(valid=lambda d: d.a_m > 0.5)
    assert analyze(df).columns == ("a_m", "b_m", "c_deg")  # left out, as a text column is
    with pytest.raises(ValidationError, match="column valid holds booleans"):
        analyze(df, columns=["a_m", "b_m", "valid"])


@pytest.mark.parametrize("method, where", [(m, w) for m in ("dnn", "gp", "kernel_ridge", "gmr") for w in "Xy"]
                         + [("linear", "X")])
def test_fit_refuses_columns_whose_spread_overflows(method, where):
    # a column of ~1e200 has an infinite std: the baselines standardised it to all zeros
    # (the input silently dropped: kernel ridge off by 0.4, the linear map all NaN) or
    # predicted NaN for such an output; the network fitted inputs its predict then refused
    from dmpmanifold.errors import ValidationError

    rng = np.random.default_rng(0)
    X = rng.uniform(0.1, 1.0, (30, 3))
    Y = np.column_stack([X[:, 0] + X[:, 1] ** 2, np.sin(X[:, 2])])
    if where == "X":
        X[:, 2] *= 1e200
    else:
        Y[:, 0] *= 1e200
    match = "X holds" if (method, where) == ("dnn", "X") else f"{where}: column . is too large to standardise"
    with pytest.raises(ValidationError, match=match):
        _fast(method).fit(X, Y)


def test_analyze_names_a_column_too_large_to_standardise():
    # a column of ~1e300 overflowed inside the standardisation and came out of PCA as
    # "Input X contains NaN" (the CLI printed that about a file without a NaN)
    from dmpmanifold.analysis.manifold import analyze
    from dmpmanifold.errors import ValidationError

    df = _analysis_table()
    with pytest.raises(ValidationError, match="column a_m has |value| up to .*too large to standardise"):
        analyze(df.assign(a_m=df.a_m * 1e300 + 1e299))
    # up to 1e150 the analysis is the same as in the column's own units
    big = analyze(df.assign(a_m=df.a_m * 1e149))
    np.testing.assert_allclose(big.explained_variance, analyze(df).explained_variance, rtol=1e-9)


def test_network_on_a_device_this_torch_cannot_use_is_refused_up_front(tmp_path):
    # DNNEstimator(device="cuda").fit on a CPU-only torch raised AssertionError ("Torch not
    # compiled with CUDA enabled") from inside training; device="meta" NotImplementedError
    import torch

    from model_files import rewrite_bundle

    from dmpmanifold.errors import ValidationError
    from dmpmanifold.estimators.dnn import DNNEstimator

    rng = np.random.default_rng(0)
    X = rng.uniform(size=(20, 2))
    Y = X ** 2
    with pytest.raises(ValidationError, match="device 'meta' holds no data"):
        DNNEstimator(**FAST["dnn"], device="meta").fit(X, Y)
    if not torch.cuda.is_available():
        with pytest.raises(ValidationError, match="device 'cuda' cannot be used by this torch build"):
            DNNEstimator(**FAST["dnn"], device="cuda").fit(X, Y)
    # a network trained on a GPU predicts in NumPy: its file loads on a machine without one
    est = DNNEstimator(**FAST["dnn"]).fit(X, Y)
    path = est.save(tmp_path / "net")
    rewrite_bundle(path, lambda meta: meta["params"].update(device="cuda"))
    loaded = DNNEstimator.load(path)
    assert loaded.device == "cuda"
    np.testing.assert_array_equal(loaded.predict(X), est.predict(X))


@pytest.mark.parametrize("method, edit, match", [
    ("knn", lambda a: a.update(X_fit=a["X_fit"] * 1e200), "X_fit"),
    ("gmr", lambda a: a.update(means=a["means"] * 1e200), "means"),
    ("gmr", lambda a: a.update(covariances=a["covariances"] * 1e-300), "covariances"),
])
def test_edited_baseline_files_that_predict_nan_are_refused(tmp_path, method, edit, match):
    # an edited file (checksum recomputed) that fit cannot write loaded and predicted NaN
    # for every row: standardised training rows of ~1e200 (squared distances overflow),
    # covariances below the regulariser fit adds to each diagonal (densities underflow)
    from model_files import rewrite_bundle

    from dmpmanifold.errors import ModelFileError
    from dmpmanifold.estimators._base import load_estimator

    rng = np.random.default_rng(0)
    X = rng.uniform(0.1, 1.0, (40, 3))
    est = _fast(method).fit(X, np.column_stack([X[:, 0] + X[:, 1] ** 2, np.sin(X[:, 2])]))
    path = est.save(tmp_path / method)
    np.testing.assert_array_equal(load_estimator(path).predict(X), est.predict(X))
    rewrite_bundle(path, edit_arrays=edit)
    with pytest.raises(ModelFileError, match=match):
        load_estimator(path)


@pytest.mark.parametrize("flag", ["--inputs", "--outputs"])
@pytest.mark.parametrize("value", ["", ",,", " , "])
def test_cli_fit_refuses_an_empty_column_list(tmp_path, capsys, flag, value):
    # fit --inputs "$EMPTY" (or ",,") fitted the default columns without a word
    import dmpmanifold as dm
    from dmpmanifold.cli import main
    from dmpmanifold.data.tables import write_table

    table, meta = dm.simulate_dataset("factorial", "ballistic", q=3)
    write_table(table, tmp_path / "train.csv", meta)
    rc = main(["fit", "--method", "linear", "--data", str(tmp_path / "train.csv"), "--out", str(tmp_path / "m"),
               flag, value])
    err = capsys.readouterr().err
    assert rc == 2 and f"{flag} {value!r} names no column" in err, err
    assert not (tmp_path / "m").exists()


@pytest.mark.parametrize("method", ["kernel", "knn"])
def test_in_support_refuses_a_frame_with_the_columns_in_another_order(method):
    # in_support compared the columns by position: (alpha_deg=30, r_m=1.0), inside the
    # training box, was called outside (and a frame could as well be called inside when it is
    # not), where predict() refuses the same frame
    from dmpmanifold.errors import ValidationError

    rng = np.random.default_rng(0)
    df = pd.DataFrame({"r_m": rng.uniform(0.5, 2.0, 30), "alpha_deg": rng.uniform(-40.0, 40.0, 30)})
    est = _fast(method, **({"sigma": 1.0} if method == "kernel" else {})).fit(
        df, np.column_stack([0.5 * df.r_m, 0.1 * df.alpha_deg]))
    inside = pd.DataFrame({"r_m": [1.0], "alpha_deg": [30.0]})
    assert est.in_support(inside).tolist() == [True]
    with pytest.raises(ValidationError, match="the same names in the same order"):
        est.in_support(inside[["alpha_deg", "r_m"]])
    with pytest.raises(ValueError):
        est.predict_with_flags(inside[["alpha_deg", "r_m"]])
    assert est.in_support(inside.to_numpy()).tolist() == [True]  # plain arrays are positional


@pytest.mark.parametrize("label", [r"$\frac{$", "cost $5 to $6"])
def test_figures_show_a_label_with_dollars_as_text(tmp_path, label):
    # matplotlib read text between two $ as math: analyze --label '$\frac{$' failed with a
    # ParseSyntaxException and wrote no figure; 'cost $5 to $6' lost its dollars to italics
    from dmpmanifold.analysis.manifold import analyze
    from dmpmanifold.analysis.output import save_analysis

    df = _analysis_table().rename(columns={"c_deg": "price$_deg"})
    paths = save_analysis(analyze(df), tmp_path / "an", label=label)
    assert all(p.stat().st_size > 0 for p in paths.values())
    from dmpmanifold.analysis.figures import plot_explained_variance

    fig = plot_explained_variance(analyze(df), label)
    title = fig.axes[0].title
    fig.canvas.draw()
    assert title._preprocess_math(title.get_text()) == (f"Explained variance of the standardised parameters — {label}",
                                                         False)


def test_network_memory_follows_the_epochs_run_not_max_epochs():
    # the validation-curve table was allocated as (members, max_epochs) before training:
    # max_epochs=10**7 with the default grid took 3.8 GB up front, 10**12 raised MemoryError,
    # though early stopping ends such a fit after a few dozen epochs
    from dmpmanifold.estimators.dnn import DNNEstimator

    rng = np.random.default_rng(0)
    X = rng.uniform(size=(20, 2))
    est = DNNEstimator(hidden_layers=1, neurons=4, learning_rates=0.05, max_epochs=10**12, patience=3).fit(X, X ** 2)
    n_run = int(est.cv_results_["n_epochs"].max())
    assert n_run < 10**5 and est.validation_curves_.shape == (1, n_run)
    assert np.isfinite(est.validation_curves_).all() and bool(est.cv_results_["stopped_early"][0])
