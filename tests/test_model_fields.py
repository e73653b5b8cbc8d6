"""Edited model files: every field of every kind is checked on load.

The checksum of a model folder guards against damage, not intent: a ``model.json`` edited
with its checksum recomputed reaches the loader. Each test here loads a real saved model,
edits one field (or one array) of it, recomputes the SHA-256 the way persistence does, and
loads it again. The outcome must be one of:

* :class:`~dmpmanifold.errors.ModelFileError` (refused: the message names the file), or
* a model that behaves exactly as the original (the edit did not matter, e.g. a float
  written as an int), or
* for a short, explicit list of edits that ``save`` itself could have written (another valid
  configuration), a model equal to the one built directly from that configuration.

Any other exception, or a changed model outside that list, fails the test.
"""

from __future__ import annotations

import copy
import io
import json
import math
import shutil
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest

import dmpmanifold as dm
from dmpmanifold.dmp import DMP, TDMP
from dmpmanifold.errors import ModelFileError, RefusedTargetError, ValidationError
from dmpmanifold.estimators.dnn import DNNEstimator
from dmpmanifold.tasks.throw.map import TaskMetaMap
from dmpmanifold.tasks.throw.adaptation.adapter import DEFAULT_LANDING_TOL
from dmpmanifold.persistence import ARRAYS_NPZ, MODEL_JSON, _canonical, _digest
from dmpmanifold.tasks.throw.throw import ThrowConfig

DELETE = object()
# one value of every JSON type, and numbers at the edges
VALUES: list[Any] = [DELETE, "fast", None, [], {}, True, -1, 0, 1e9, 1e-9, 1e308, math.nan]


# ------------------------------------------------------------------------------------------
# editing a saved folder the way a person with a text editor and sha256sum would
# ------------------------------------------------------------------------------------------
def _read(folder: Path) -> tuple[dict, dict[str, np.ndarray]]:
    record = json.loads((folder / MODEL_JSON).read_text())
    with np.load(folder / ARRAYS_NPZ, allow_pickle=False) as npz:
        arrays = {k: npz[k] for k in npz.files}
    return record, arrays


def _write(folder: Path, record: dict, arrays: dict[str, np.ndarray]) -> None:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    npz = buf.getvalue()
    try:
        record["sha256"] = _digest(_canonical(record["meta"]), npz)
    except ValueError:  # NaN in the record: no canonical form, so no checksum can match
        record["sha256"] = "0" * 64
    (folder / ARRAYS_NPZ).write_bytes(npz)
    (folder / MODEL_JSON).write_text(json.dumps(record))


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path into a JSON tree (records and their members, list elements)."""
    out = []
    if isinstance(node, dict):
        for k, v in node.items():
            out.append(prefix + (k,))
            out += _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out.append(prefix + (i,))
            out += _paths(v, prefix + (i,))
    return out


def _set(meta: dict, path: tuple, value: Any) -> dict:
    meta = copy.deepcopy(meta)
    node = meta
    for k in path[:-1]:
        node = node[k]
    if value is DELETE:
        if isinstance(node, dict):
            del node[path[-1]]
        else:
            node.pop(path[-1])
    else:
        node[path[-1]] = value
    return meta


def _array_edits(arrays: dict[str, np.ndarray]) -> list[tuple[str, str, dict[str, np.ndarray]]]:
    edits = []
    for key, a in arrays.items():
        def put(label: str, value: Any) -> None:
            new = dict(arrays)
            if value is DELETE:
                del new[key]
            else:
                new[key] = value
            edits.append((key, label, new))

        put("missing", DELETE)
        put("empty", np.zeros((0,)))
        put("string", np.full(a.shape, "1.0"))
        put("complex", a.astype(np.complex128) + 1j)
        put("bool", np.ones(a.shape, dtype=bool))
        put("extra element", np.concatenate([a.reshape(-1), [0.0]]))
        put("flattened", a.reshape(-1) if a.ndim > 1 else a.reshape(1, -1))
        if a.dtype.kind == "f" and a.size:
            for label, v in (("NaN", np.nan), ("inf", np.inf), ("huge", 1e300)):
                b = a.copy()
                b.flat[0] = v
                put(label, b)
    return edits


# ------------------------------------------------------------------------------------------
# the real models, saved once
# ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def demo():
    t = np.linspace(0.0, 1.0, 101)
    return t, np.c_[np.sin(2 * t), t**2 + 0.3 * t]


@pytest.fixture(scope="module")
def table():
    train, meta = dm.simulate_dataset("factorial", "ballistic", q=3)
    return train, meta


SMALL_DNN = dict(hidden_layers=(1, 2), neurons=(4,), learning_rates=(0.01,), max_epochs=30, patience=5)


@pytest.fixture(scope="module")
def saved(tmp_path_factory, demo, table):
    """Folders of every kind this suite edits: kind -> (folder, behaviour function)."""
    root = tmp_path_factory.mktemp("models")
    t, y = demo
    train, meta = table
    out: dict[str, tuple[Path, Callable[[Any], Any]]] = {}

    DMP(2, 10).fit(t, y).save(root / "DMP")
    out["DMP"] = (root / "DMP", lambda m: (m.rollout().position, m.rollout([0.0, 0.0], [1.0, 2.0], dt=0.01).position))
    DMP(2, 5).save(root / "DMP_unfitted")
    out["DMP_unfitted"] = (root / "DMP_unfitted", lambda m: (m.rollout([0.0, 0.0], [1.0, 2.0], dt=0.01).position,
                                                              m.is_fitted))
    TDMP(t, y, n_basis=10).save(root / "TDMP")
    out["TDMP"] = (root / "TDMP", lambda m: (m.rollout([0.0, 0.0], [1.0, 2.0], dt=0.01).position,
                                             m.rollout([0.0, 0.0], [-1.0, 0.5], dt=0.01).position))

    X = train[["r_m", "alpha_deg"]].to_numpy()
    Y = train[["R_m", "beta_deg", "h_m"]].to_numpy()
    DNNEstimator(**SMALL_DNN).fit(X, Y).save(root / "DNNEstimator")
    probe = X[:5] + 0.01
    out["DNNEstimator"] = (root / "DNNEstimator", lambda m: (m.predict(probe), m.in_support(probe)))

    model = TaskMetaMap(DNNEstimator(**SMALL_DNN)).fit(train, info={"data_metadata": meta})
    model.save(root / "TaskMetaMap")
    rows = train.iloc[:5]
    out["TaskMetaMap"] = (root / "TaskMetaMap", lambda m: (m.predict_table(rows).to_numpy(), m.inputs, m.outputs,
                                                           m.training_inputs))
    dm.Adapter(model).save(root / "Adapter")
    out["Adapter"] = (root / "Adapter", _adapter_behaviour)
    return out


def _adapter_behaviour(a: dm.Adapter) -> tuple:
    res = []
    for r, alpha in ((1.0, 0.02), (1.2, -0.05), (3.0, 0.0), (0.9, 0.3)):
        try:
            p = a.plan(r, alpha, allow_extrapolation=False)
            res.append((p.R_m, p.beta_rad, p.h_m, p.predicted_r_m, p.predicted_alpha_rad))
        except RefusedTargetError as exc:
            res.append((type(exc).__name__, exc.reason))
    return (res, a.landing_tol, a.flight, a.task.config, a.model.inputs, a.model.outputs)


LOADERS = {
    "DMP": DMP.load, "DMP_unfitted": DMP.load, "TDMP": TDMP.load, "DNNEstimator": DNNEstimator.load,
    "TaskMetaMap": TaskMetaMap.load, "Adapter": dm.Adapter.load,
}


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        if a is None or b is None or np.shape(a) != np.shape(b):
            return False
        a, b = np.asarray(a), np.asarray(b)
        return np.array_equal(a, b, equal_nan=a.dtype.kind == b.dtype.kind == "f")
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


# Edits that write another valid configuration (``save`` could have written the same file):
# they may load to a model that behaves differently.
_CONFIG_FIELDS = {"K", "D", "tau", "eps", "ridge", "demo_duration"}


def _legit(kind: str, meta: dict, path: tuple, value: Any) -> bool:
    if kind in ("DMP", "DMP_unfitted", "TDMP") and path == ("overlap",):
        return isinstance(value, float) and 0 < value < 1
    if kind in ("DMP", "DMP_unfitted", "TDMP") and path[0] in _CONFIG_FIELDS and len(path) == 1:
        return value is None and path[0] == "tau" or (
            isinstance(value, float) and 0 < value < math.inf or (path[0] == "ridge" and value == 0))
    if kind == "TaskMetaMap" and len(path) == 2 and path[0] in ("inputs", "outputs") and isinstance(value, str):
        return True  # a map of other columns (the adapter insists on the target and endpoint)
    if kind == "Adapter" and path[0] == "landing_tol" and len(path) == 2:
        return isinstance(value, (int, float)) and not isinstance(value, bool) and \
            0 < value <= DEFAULT_LANDING_TOL[path[1]]
    if kind == "Adapter" and path[0] == "task":
        try:
            ThrowConfig(**_set(meta, path, value)["task"])
        except (ValidationError, TypeError, KeyError):
            return False
        return True
    return False


def _run_edit(kind: str, folder: Path, work: Path, record: dict, arrays: dict, expected: Any,
              behaviour: Callable, label: tuple, legit: bool = False) -> str:
    """Write the edited copy, load it, classify: 'refused', 'same', 'legit'; raise otherwise."""
    if work.exists():
        shutil.rmtree(work)
    shutil.copytree(folder, work)
    _write(work, record, arrays)
    try:
        loaded = LOADERS[kind](work)
    except ModelFileError as exc:
        if str(work) not in str(exc) or "\n" in str(exc):
            raise AssertionError(f"{label}: the message is not one line naming the file: {exc!r}") from None
        return "refused"
    except Exception as exc:  # the failure being tested for
        raise AssertionError(f"{label}: {type(exc).__name__} instead of ModelFileError: {exc}") from None
    try:
        got = behaviour(loaded)
    except (ValidationError, ValueError) as exc:
        if legit:
            return "legit"
        raise AssertionError(f"{label}: loaded, then failed in use: {type(exc).__name__}: {exc}") from None
    if _same(got, expected):
        return "same"
    if not legit:
        raise AssertionError(f"{label}: loaded a model that behaves differently")
    return "legit"


KINDS = ["DMP", "DMP_unfitted", "TDMP", "DNNEstimator", "TaskMetaMap", "Adapter"]
COUNTS: dict[str, dict[str, int]] = {}


@pytest.mark.parametrize("kind", KINDS)
def test_every_edited_field_is_refused_or_harmless(kind, saved, tmp_path):
    folder, behaviour = saved[kind]
    expected = behaviour(LOADERS[kind](folder))
    record, arrays = _read(folder)
    meta = record["meta"]
    counts = {"tried": 0, "refused": 0, "same": 0, "legit": 0}
    failures: list[str] = []

    def run(*args: Any) -> None:
        counts["tried"] += 1
        try:
            counts[_run_edit(kind, folder, tmp_path / "m", *args)] += 1
        except AssertionError as exc:
            failures.append(str(exc))

    paths = _paths(meta)
    if kind == "Adapter":  # the map inside is the TaskMetaMap case: edit what the bundle adds
        paths = [p for p in paths if p[0] != "map" or len(p) == 1]
    for path in paths:
        for value in VALUES:
            label = (kind, ".".join(str(k) for k in path), "missing" if value is DELETE else value)
            legit = _legit(kind, meta, path, value)
            if legit and kind == "Adapter" and path[0] == "task":
                # another typical-throw design: valid, and building its task takes ~0.3 s;
                # test_a_custom_typical_throw_loads_and_is_arm_checked loads one
                counts["tried"] += 1
                counts["legit"] += 1
                continue
            run(dict(record, meta=_set(meta, path, value)), arrays, expected, behaviour, label, legit)
    for key, how, new_arrays in _array_edits(arrays):
        if kind == "Adapter" and key.startswith("map/"):
            continue
        # a map built around a pre-fitted estimator is saved without its support
        run(record, new_arrays, expected, behaviour, (kind, key, how),
            kind == "TaskMetaMap" and key == "support/inputs" and how == "missing")
    COUNTS[kind] = counts
    print(kind, counts)
    assert not failures, f"{len(failures)} of {counts['tried']} edits:\n" + "\n".join(failures[:80])
    assert counts["refused"] > counts["tried"] // 2  # the edits are mostly nonsense: most must be refused


# ------------------------------------------------------------------------------------------
# the edits named in issue 11: refused, with the field named
# ------------------------------------------------------------------------------------------
NAMED = [
    ("Adapter", ("landing_tol", "r_rel"), 1e9, "landing_tol.r_rel"),
    ("Adapter", ("landing_tol", "alpha_deg"), 5.0, "landing_tol.alpha_deg"),
    ("Adapter", ("task", "box", "R_m"), [0.3, 0.9], "task.box.R_m"),
    ("Adapter", ("task", "box", "beta_deg"), [-60.0, 45.0], "task.box.beta_deg"),
    ("Adapter", ("task", "dt_s"), "fast", "task.dt_s"),
    ("Adapter", ("task", "dt_s"), 1e-9, "task.dt_s"),
    ("Adapter", ("task", "n_basis"), 10**9, "task.n_basis"),
    ("Adapter", ("map", "outputs"), [], "map.outputs"),
    ("Adapter", ("flight", ), "warp", "flight"),
    ("TaskMetaMap", ("outputs",), [], "outputs"),
    ("TaskMetaMap", ("outputs",), ["R_m", "beta_deg"], "outputs"),
    ("TaskMetaMap", ("inputs",), ["r_m"], "inputs"),
    ("TaskMetaMap", ("training_info", "data_metadata"), [1, 2, 3], "data_metadata"),
    ("TaskMetaMap", ("method",), "kernel", "method"),
    ("DNNEstimator", ("n_layers",), 5, "n_layers"),
    ("DNNEstimator", ("best_index",), 7, "best_index"),
    ("DNNEstimator", ("params", "hidden_layers"), [1, 2, 3], "cv_params"),
    ("DMP", ("n_basis",), 10**9, "n_basis"),
    ("DMP", ("tau",), "fast", "tau"),
    ("DMP", ("oversample",), 10**9, "oversample"),
    ("TDMP", ("transform",), "shear", "transform"),
]


@pytest.mark.parametrize("kind, path, value, field", NAMED, ids=[f"{k}:{f}={v!r}" for k, _, v, f in NAMED])
def test_named_edits_are_refused_naming_the_field(kind, path, value, field, saved, tmp_path):
    folder, _ = saved[kind]
    record, arrays = _read(folder)
    work = tmp_path / "m"
    shutil.copytree(folder, work)
    _write(work, dict(record, meta=_set(record["meta"], path, value)), arrays)
    with pytest.raises(ModelFileError, match=field.replace(".", r"\.")):
        LOADERS[kind](work)


def test_a_dnn_with_one_layer_too_many_is_refused(saved, tmp_path):
    folder, _ = saved["DNNEstimator"]
    record, arrays = _read(folder)
    n = record["meta"]["n_layers"]
    arrays = dict(arrays, **{f"coef_{n}": np.zeros((3, 3)), f"intercept_{n}": np.zeros(3)})
    work = tmp_path / "m"
    shutil.copytree(folder, work)
    _write(work, record, arrays)
    with pytest.raises(ModelFileError, match="n_layers"):
        DNNEstimator.load(work)


def test_a_widened_support_is_refused(saved, tmp_path):
    """The hull the adapter plans in comes from the stored training inputs: moving one of
    them beyond the estimator's training range must not widen it."""
    folder, _ = saved["TaskMetaMap"]
    record, arrays = _read(folder)
    support = arrays["support/inputs"].copy()
    support[0, 0] = 5.0  # r 5 m
    work = tmp_path / "m"
    shutil.copytree(folder, work)
    _write(work, record, dict(arrays, **{"support/inputs": support}))
    with pytest.raises(ModelFileError, match="support/inputs"):
        TaskMetaMap.load(work)


def test_a_custom_typical_throw_loads_and_is_arm_checked(saved, tmp_path):
    """Another typical throw is a file save can write; the arm check over the box covers only
    the shipped one, so every plan of such an adapter is checked."""
    folder, _ = saved["Adapter"]
    record, arrays = _read(folder)
    work = tmp_path / "m"
    shutil.copytree(folder, work)
    _write(work, dict(record, meta=_set(record["meta"], ("task", "control1_m", 2), 0.6)), arrays)
    adapter = dm.Adapter.load(work)
    assert adapter.task.config.control1_m[2] == 0.6
    assert not adapter._verified
