"""Bad input to the Python API: one clear error naming the problem, never a silent NaN.

Classes (issue 11, item 3): non-real input that a cast would accept (``"1.0"``, complex,
booleans), NaN/inf, magnitudes whose arithmetic overflows, sizes far beyond the machine,
objects of the wrong type, tables in the wrong unit, and targets far outside the range. Each
case must raise a :class:`~dmpmanifold.errors.DmpManifoldError` that is also a ValueError,
in one line, naming the argument, without any warning on the way (warnings are errors here).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import dmpmanifold as dm
from dmpmanifold.tasks.throw.adaptation.adapter import MAX_REFINE_STEPS, Adapter
from dmpmanifold.dmp import DMP, TDMP
from dmpmanifold.errors import DmpManifoldError, OutOfManifoldError, RefusedTargetError, ValidationError
from dmpmanifold.estimators.dnn import DNNEstimator
from dmpmanifold.tasks.throw.map import TaskMetaMap
from dmpmanifold.robots.hp6 import joint_trajectory
from dmpmanifold.tasks.throw.flight import land
from dmpmanifold.tasks.throw.holder import HOLDER_ORIENTATION
from dmpmanifold.tasks.throw.study import steps as study_steps
from dmpmanifold.tasks.throw.throw import ThrowConfig, ThrowingTask


@pytest.fixture(scope="module")
def demo():
    t = np.linspace(0.0, 1.0, 201)
    return t, np.c_[np.sin(2 * t), t**2 + 0.3 * t, 0.5 * t]


@pytest.fixture(scope="module")
def dmp(demo):
    return DMP(3, 10).fit(*demo)


@pytest.fixture(scope="module")
def tdmp(demo):
    return TDMP(*demo, n_basis=10)


@pytest.fixture(scope="module")
def table():
    train, meta = dm.simulate_dataset("factorial", "ballistic", q=3)
    return train, meta


@pytest.fixture(scope="module")
def adapter(table):
    train, meta = table
    return Adapter(TaskMetaMap("kernel").fit(train, info={"data_metadata": meta}))


@pytest.fixture(scope="module")
def dnn(table):
    train, _ = table
    X, Y = train[["r_m", "alpha_deg"]].to_numpy(), train[["R_m", "beta_deg", "h_m"]].to_numpy()
    return DNNEstimator(hidden_layers=1, neurons=4, learning_rates=0.01, max_epochs=20).fit(X, Y)


def refused(call, match: str, kind: type = ValidationError) -> str:
    """``call()`` raises ``kind`` (a DmpManifoldError and ValueError) whose one-line message
    matches ``match``; no warning may be emitted."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(kind, match=match) as info:
            call()
    exc = info.value
    assert isinstance(exc, DmpManifoldError) and isinstance(exc, ValueError)
    assert "\n" not in str(exc)
    return str(exc)


GOAL = [1.0, 2.0, 0.5]
START = [0.0, 0.0, 0.0]

# (id, call(fixtures) -> None, regex naming the problem); grouped by class of bad input
NON_REAL = [
    ("phase str", lambda f: f["dmp"].phase("1.0"), "t must be real"),
    ("phase complex", lambda f: f["dmp"].phase(1 + 1j), "t must be real"),
    ("phase bool", lambda f: f["dmp"].phase(True), "t must be real"),
    ("forcing str", lambda f: f["dmp"].forcing(["0.5"]), "s must be real"),
    ("rollout goal str", lambda f: f["dmp"].rollout(START, ["1", "2", "3"]), "goal must be real"),
    ("rollout start complex", lambda f: f["dmp"].rollout(np.array(START) + 0j, GOAL), "start must be real"),
    ("rollout weights bool", lambda f: f["dmp"].rollout(START, GOAL, weights=np.ones((3, 10), bool)), "weights must be real"),
    ("rollout dt str", lambda f: f["dmp"].rollout(START, GOAL, dt="0.001"), "dt must be a real"),
    ("rollout tau complex", lambda f: f["dmp"].rollout(START, GOAL, tau=1 + 0j), "tau must be a real"),
    ("DMP K str", lambda f: DMP(3, K="150"), "K must be a real"),
    ("DMP n_basis float", lambda f: DMP(3, n_basis=10.0), "n_basis must be an integer"),
    ("DMP ridge bool", lambda f: DMP(3, ridge=True), "ridge must be a real"),
    ("DMP fit str", lambda f: DMP(1, 3).fit([0, 1, 2, 3], [["0"], ["1"], ["2"], ["3"]]), "positions must be real"),
    ("TDMP times str", lambda f: TDMP(["0", "1", "2"], [[0.0], [1.0], [2.0]], n_basis=2), "times must be real"),
    ("TDMP goal str", lambda f: f["tdmp"].rollout(START, ["1", "2", "3"]), "goal must be real"),
    ("TDMP goal complex", lambda f: f["tdmp"].rollout(np.zeros(3), np.array(GOAL) + 1j), "goal must be real"),
    ("TDMP fast goal bool", lambda f: f["tdmp"].rollout_fast(START, [True, False, True]), "goal must be real"),
    ("TDMP fit_weights object", lambda f: f["tdmp"].fit_weights(START, np.array([1, "a", 2], object)), "goal must be real"),
    ("simulate R str", lambda f: dm.simulate_throws(["0.6"], [0.1], [0.9]), "R_m must be real"),
    ("simulate beta complex", lambda f: dm.simulate_throws([0.6], [0.1 + 0j], [0.9]), "beta_rad must be real"),
    ("plan r str", lambda f: f["adapter"].plan("1.05", 0.05, 0.9), "r_m must be a real"),
    ("plan alpha complex", lambda f: f["adapter"].plan(1.05, 0.05 + 0j, 0.9), "alpha_rad must be a real"),
    ("plan h bool", lambda f: f["adapter"].plan(1.05, 0.05, True), "h_m must be a real"),
    ("predict_meta r list of str", lambda f: f["adapter"].model.predict_meta(["1.0"], [0.0], [0.9]), "r_m must be a real"),
    ("dnn predict str", lambda f: f["dnn"].predict(np.array([["1.0", "0.1"]])), "X must be real"),
    ("ThrowConfig dt str", lambda f: ThrowConfig(dt_s="fast"), "dt_s must be a real"),
    ("ThrowConfig start str", lambda f: ThrowConfig(start_m=("0.4", 0.0, 0.2)), r"start_m\[0\] must be a real"),
    # a bool among numbers: np.asarray makes [True, 0.5] the floats [1.0, 0.5]
    ("DMP fit positions bool among numbers", lambda f: DMP(1, 3).fit([0, 1, 2, 3], [[0.0], [True], [2.0], [3.0]]),
     r"positions must be real numbers, got a bool \(True\) at \[1, 0\]"),
    ("DMP fit times bool among numbers", lambda f: DMP(1, 3).fit([0, True, 2, 3], [[0.0], [1.0], [2.0], [3.0]]),
     r"times must be real numbers, got a bool \(True\) at \[1\]"),
    ("DMP fit velocities bool among numbers", lambda f: DMP(1, 3).fit([0, 1, 2, 3], [[0.0], [1.0], [2.0], [3.0]],
                                                                       [[0.0], [1.0], [1.0], [False]], method="forcing"),
     r"velocities must be real numbers, got a bool \(False\) at \[3, 0\]"),
    ("rollout goal bool among numbers", lambda f: f["dmp"].rollout(START, [1.0, True, 0.5]),
     r"goal must be real numbers, got a bool \(True\) at \[1\]"),
    ("rollout start numpy bool among numbers", lambda f: f["dmp"].rollout((0.0, np.False_, 0.0), GOAL),
     r"start must be real numbers, got a bool \(np.False_\) at \[1\]"),
    ("phase bool among numbers", lambda f: f["dmp"].phase([0.0, True]), "t must be real numbers, got a bool"),
    ("TDMP times bool among numbers", lambda f: TDMP([0, True, 2], [[0.0], [1.0], [2.0]], n_basis=2),
     "times must be real numbers, got a bool"),
    ("TDMP fast goal bool among numbers", lambda f: f["tdmp"].rollout_fast(START, [1.0, True, 0.5]),
     r"goal must be real numbers, got a bool \(True\) at \[1\]"),
    ("TDMP fast goal batch with a bool", lambda f: f["tdmp"].rollout_fast(START, [[1.0, 2.0, 0.5], [1.0, 2.0, False]]),
     r"goal must be real numbers, got a bool \(False\) at \[1, 2\]"),
    ("PoseDMP positions bool among numbers",
     lambda f: dm.PoseDMP(n_basis=3).fit([0, 1, 2, 3], [[0, 0, 0]] * 3 + [[1.0, True, 0]], [[1.0, 0, 0, 0]] * 4),
     r"positions must be real numbers, got a bool \(True\) at \[3, 1\]"),
    ("simulate R bool among numbers", lambda f: dm.simulate_throws([0.6, True], [0.1, 0.1], [0.9, 0.9]),
     "R_m must be real numbers, got a bool"),
    ("predict_meta r bool among numbers", lambda f: f["adapter"].model.predict_meta([1.05, True], [0.0, 0.0], [0.9, 0.9]),
     r"r_m must be real numbers, got a bool \(True\) at \[1\]"),
    ("plan_many h bool among numbers", lambda f: f["adapter"].plan_many([1.05, 1.0], [0.0, 0.0], [0.9, False]),
     "h_m must be real numbers, got a bool"),
    ("kernel predict_one bool among numbers", lambda f: f["adapter"].model.estimator.predict_one([1.0, True, 0.5]),
     "x must be real numbers, got a bool"),
    ("kernel predict_floats bool", lambda f: f["adapter"].model.estimator.predict_floats([True, 0.5, 0.5]),
     "x must be a sequence of 3 real numbers, got a bool"),
    ("kernel predict_floats bool array", lambda f: f["adapter"].model.estimator.predict_floats(np.ones(3, bool)),
     "x must be a sequence of 3 real numbers, got a bool"),
]

NON_FINITE = [
    ("phase nan", lambda f: f["dmp"].phase(np.nan), "t contains 1 NaN"),
    ("phase inf array", lambda f: f["dmp"].phase([0.0, np.inf]), "t contains 1 NaN"),
    ("forcing nan", lambda f: f["dmp"].forcing(np.nan), "s contains 1 NaN"),
    ("rollout goal nan", lambda f: f["dmp"].rollout(START, [np.nan, 0, 0]), "goal contains"),
    ("TDMP start inf", lambda f: f["tdmp"].rollout(np.array([np.inf, 0, 0]), np.array(GOAL)), "start"),
    ("plan r nan", lambda f: f["adapter"].plan(np.nan, 0.05, 0.9), "r_m contains NaN"),
    ("dnn predict inf", lambda f: f["dnn"].predict(np.array([[np.inf, 0.1]])), "X contains NaN"),
]

OVERFLOW = [
    ("TDMP goal 1e300", lambda f: f["tdmp"].rollout(START, [1e300, 0, 0]), "goal has .value. up to 1e.300"),
    ("TDMP fast goal 1e300", lambda f: f["tdmp"].rollout_fast(START, [1e300, 0, 0]), "goal has"),
    ("TDMP goal 1e300 ndarray", lambda f: f["tdmp"].rollout(np.zeros(3), np.array([0.0, 1e300, 0.0])), "goal has"),
    ("TDMP transform matrices", lambda f: f["tdmp"].transform_matrices(START, [-1e200, 0, 0]), "goal has"),
    ("DMP weights 1e300", lambda f: f["dmp"].rollout(START, GOAL, weights=np.full((3, 10), 1e300)), "weights has"),
    ("DMP phase far before 0", lambda f: f["dmp"].phase(-1e6), "overflows"),
    ("DMP forcing s 1e200", lambda f: f["dmp"].forcing(1e200), r"s must lie in \[0"),
    ("DMP K 1e308", lambda f: DMP(3, 10, K=1e308).rollout(START, GOAL), "overflow the roll-out operator"),
    ("DMP tau 1e-300", lambda f: DMP(3, 10).rollout(START, GOAL, dt=1e-303, tau=1e-300), "not finite|overflow"),
    # 1e306 rad has degrees (5.7e307): refused as out of range below; 1e307 rad has none
    ("plan alpha_rad 1e307", lambda f: f["adapter"].plan(1.05, 1e307, 0.9),
     "alpha_rad has .value. 1e.307, at least 3.138e.306: its conversion to degrees overflows"),
    ("simulate R 1e300 outside the box", lambda f: dm.simulate_throws([1e300], [0.0], [0.9], enforce_box=False),
     "R_m and h_m must be <= 1e\\+06 m"),
    ("simulate attenuated R 20 m", lambda f: dm.simulate_throws([20.0], [0.0], [0.9], "attenuated", enforce_box=False),
     "Eq. 6's factor overflows"),
    ("land velocity 1e300", lambda f: land("ballistic", np.array([[0.0, 0.0, 1.0]]), np.array([[1e300, 0.0, 1e300]])),
     "release velocity has"),
    ("joint_trajectory 1e300", lambda f: joint_trajectory(np.linspace(0, 1, 11), np.full((11, 3), 1e300), HOLDER_ORIENTATION),
     "positions has"),
    ("dnn predict 1e300", lambda f: f["dnn"].predict(np.array([[1e300, 0.1]])), r"\|value\| > 1e\+100"),
]

TOO_BIG = [
    ("DMP n_basis 1e9", lambda f: DMP(3, n_basis=10**9), "n_basis must be an integer in 1..10000"),
    ("DMP n_dims 1e9", lambda f: DMP(10**9), "n_dims must be an integer in 1..1000"),
    ("rollout dt 1e-12", lambda f: f["dmp"].rollout(dt=1e-12), "asks for 1e\\+12 samples; the limit is 10,000,000"),
    ("rollout t_end 1e9", lambda f: f["dmp"].rollout(t_end=1e9), "the limit is 10,000,000"),
    ("rollout oversample", lambda f: DMP(3, 10, oversample=10**6), "oversample must be an integer in 1..1000"),
    ("operator entries", lambda f: DMP(3, 5000).rollout(START, GOAL, dt=1e-4), "operator entries"),
    ("batch of 1e6 goals", lambda f: f["tdmp"].rollout_fast(START, np.ones((10**6, 3))), "roll-out values"),
    ("plan_many trajectories", lambda f: f["adapter"]._motions(np.broadcast_to(np.eye(3), (10**4, 3, 3))), "roll-out values"),
    ("ThrowConfig dt 1e-9", lambda f: ThrowConfig(dt_s=1e-9), "MAX_OPERATOR_ENTRIES"),
    ("dnn grid 1e6 layers", lambda f: DNNEstimator(hidden_layers=10**6).fit(np.ones((4, 1)), np.ones(4)), "hidden_layers"),
    ("refine 1e9", lambda f: f["adapter"].plan(1.05, 0.05, 0.9, refine=10**9), f"refine must be an integer in 0..{MAX_REFINE_STEPS}"),
]

WRONG_TYPE = [
    ("Adapter(None)", lambda f: Adapter(None), "model must be a TaskMetaMap.*got NoneType"),
    ("Adapter(estimator)", lambda f: Adapter(f["dnn"]), "model must be a TaskMetaMap.*got DNNEstimator"),
    ("Adapter task str", lambda f: Adapter(f["adapter"].model, task="default"), "task must be a ThrowingTask"),
    ("Adapter flight int", lambda f: Adapter(f["adapter"].model, flight=3), "flight must be"),
    ("Adapter landing_tol wide", lambda f: Adapter(f["adapter"].model, landing_tol={"r_rel": 1e9}), r"landing_tol.r_rel must be"),
    ("Adapter landing_tol key", lambda f: Adapter(f["adapter"].model, landing_tol={"r": 0.01}), "unknown key"),
    ("TaskMetaMap.fit(ndarray)", lambda f: TaskMetaMap("kernel").fit(np.zeros((5, 5))), "table must be a pandas DataFrame"),
    ("TaskMetaMap.fit(dict)", lambda f: TaskMetaMap("kernel").fit({"r_m": [1.0]}), "table must be a pandas DataFrame"),
    ("TaskMetaMap(None)", lambda f: TaskMetaMap(None), "estimator must be a method name"),
    ("TaskMetaMap inputs str", lambda f: TaskMetaMap("kernel", inputs="r_m"), "inputs must be a list of column names"),
    ("TaskMetaMap info list", lambda f: TaskMetaMap("kernel").fit(f["table"][0], info=[1]), "info must be a dict"),
    ("TaskMetaMap data_metadata list", lambda f: TaskMetaMap("kernel").fit(f["table"][0], info={"data_metadata": [1, 2]}),
     "data_metadata"),
    ("predict_table(ndarray)", lambda f: f["adapter"].model.predict_table(np.zeros((2, 3))), "table must be a pandas DataFrame"),
    ("plan refine -1", lambda f: f["adapter"].plan(1.05, 0.05, 0.9, refine=-1), "refine must be an integer in 0"),
    ("plan refine 1.5", lambda f: f["adapter"].plan(1.05, 0.05, 0.9, refine=1.5), "refine must be an integer"),
    ("plan refine True", lambda f: f["adapter"].plan(1.05, 0.05, 0.9, refine=True), "refine must be an integer"),
    ("ThrowingTask(dict)", lambda f: ThrowingTask({"dt_s": 0.001}), "config must be a ThrowConfig"),
    ("simulate task str", lambda f: dm.simulate_throws([0.6], [0.1], [0.9], task="default"), "task must be a ThrowingTask"),
    # one throw.check_task: Adapter and simulate_dataset refused these already with their own copy
    # of it (guards of the shared one); typical_throw_data's 'task or default_task()' failed deep
    # inside ("'str' object has no attribute 'config'")
    ("Adapter task 0", lambda f: Adapter(f["adapter"].model, task=0), "task must be a ThrowingTask or None, got int"),
    ("simulate_dataset task str", lambda f: dm.simulate_dataset("factorial", "ballistic", q=2, task="default"),
     "task must be a ThrowingTask or None, got str"),
    ("simulate_dataset task 0", lambda f: dm.simulate_dataset("factorial", "ballistic", q=2, task=0),
     "task must be a ThrowingTask or None, got int"),
    ("typical_throw_data task str", lambda f: study_steps.typical_throw_data(task="default"),
     "task must be a ThrowingTask or None, got str"),
    ("dnn fit str", lambda f: DNNEstimator().fit(np.array([["1.0"], ["2.0"]]), np.ones(2)), "X must be real"),
    ("ThrowConfig box wider", lambda f: ThrowConfig(box={"R_m": (0.4, 0.7), "beta_deg": (-45, 45), "h_m": (0.4, 1.4)}),
     "box.R_m .* inside"),
    ("ThrowConfig box keys", lambda f: ThrowConfig(box={"R_m": (0.5, 0.7)}), "box must map exactly"),
]


def _mm(table):
    train = table[0].copy()
    train["R_m"] *= 1000.0  # millimetres under a metre name
    return train


UNITS = [
    ("TaskMetaMap.fit millimetres", lambda f: TaskMetaMap("kernel").fit(_mm(f["table"])), "R_m .*implausible in m"),
]

OUT_OF_RANGE = [
    ("plan r 1e308", lambda f: f["adapter"].plan(1e308, 0.05, 0.9), "outside the training range: r_m 1e.308"),
    ("plan extrapolate r 1e308", lambda f: f["adapter"].plan(1e308, 0.05, 0.9, allow_extrapolation=True),
     "beyond the extrapolation limit"),
    ("plan alpha 1e200", lambda f: f["adapter"].plan(1.05, 1e200, 0.9), "outside the training range: alpha_deg"),
    ("plan alpha_rad 1e306", lambda f: f["adapter"].plan(1.05, 1e306, 0.9),
     "outside the training range: alpha_deg 5.73e.307"),
    ("plan h -1e308", lambda f: f["adapter"].plan(1.05, 0.05, -1e308, allow_extrapolation=True), "h_m"),
    ("plan_many r 1e308", lambda f: f["adapter"].plan_many([1.05, 1e308], [0.0, 0.0], [0.9, 0.9], allow_extrapolation=True),
     "target 1 .*beyond the extrapolation limit"),
]

CLASSES = {
    "non-real": NON_REAL, "non-finite": NON_FINITE, "overflow": OVERFLOW, "too big": TOO_BIG,
    "wrong type": WRONG_TYPE, "units": UNITS, "out of range": OUT_OF_RANGE,
}
CASES = [(cls, *case) for cls, cases in CLASSES.items() for case in cases]


@pytest.mark.parametrize("cls, name, call, match", CASES, ids=[f"{c[0]}: {c[1]}" for c in CASES])
def test_bad_input_is_refused_in_one_line(cls, name, call, match, dmp, tdmp, adapter, dnn, table):
    fixtures = {"dmp": dmp, "tdmp": tdmp, "adapter": adapter, "dnn": dnn, "table": table}
    kind = RefusedTargetError if cls == "out of range" else ValidationError
    refused(lambda: call(fixtures), match, kind)


def test_a_far_target_names_the_range_not_an_impossible_endpoint(adapter):
    """r 1e308 used to print RuntimeWarnings and then 'impossible endpoint (R nan m)'."""
    msg = refused(lambda: adapter.plan(1e308, np.deg2rad(3), 0.9), "outside the training range", OutOfManifoldError)
    assert "nan" not in msg.lower() and "impossible" not in msg


# ------------------------------------------------------------------------------------------
# invariants over any float: a finite answer or a clean refusal, never NaN or a warning
# ------------------------------------------------------------------------------------------
any_float = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=60, deadline=None)
@given(x=any_float, y=any_float, z=any_float)
def test_tdmp_rollout_is_finite_or_refused(tdmp, x, y, z):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            r = tdmp.rollout(np.zeros(3), np.array([x, y, z]), dt=0.01)
        except ValidationError:
            return
    assert np.isfinite(r.position).all() and np.isfinite(r.acceleration).all()


@settings(max_examples=60, deadline=None)
@given(r=any_float, a=any_float, h=any_float, extrapolate=st.booleans(), refine=st.sampled_from([0, 3]))
def test_plan_is_finite_or_refused(adapter, r, a, h, extrapolate, refine):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            p = adapter.plan(r, a, h, allow_extrapolation=extrapolate, refine=refine)
        except (ValidationError, RefusedTargetError):
            return
    assert np.isfinite([p.R_m, p.beta_rad, p.h_m]).all()
    assert np.isfinite(p.trajectory.position).all()
    if not extrapolate:
        assert not p.extrapolated


_numbers = st.one_of(st.floats(-1e6, 1e6), st.integers(-10**6, 10**6), st.floats(-1e6, 1e6).map(np.float64),
                    st.integers(-1000, 1000).map(np.int64), st.floats(-1e3, 1e3, width=32).map(np.float32))


@settings(max_examples=80, deadline=None)
@given(rows=st.integers(1, 5), cols=st.integers(2, 4), nested=st.booleans(), as_tuple=st.booleans(), data=st.data())
def test_a_bool_anywhere_among_numbers_is_refused(rows, cols, nested, as_tuple, data):
    # Property: lists (tuples, nested or not) of numbers convert exactly as np.asarray does;
    # the same list with any one entry a bool is refused on every path, naming where
    from dmpmanifold._validation import as_float_array, as_float_array_fast

    values = data.draw(st.lists(_numbers, min_size=rows * cols, max_size=rows * cols))
    box = tuple if as_tuple else list

    def shaped(vals):
        return box(box(vals[i * cols:(i + 1) * cols]) for i in range(rows)) if nested else box(vals)

    good = shaped(values)
    for convert in (as_float_array, as_float_array_fast):
        assert convert(good, "y").tobytes() == np.asarray(good, dtype=np.float64).tobytes()
    k = data.draw(st.integers(0, len(values) - 1))
    flag = data.draw(st.sampled_from([True, False, np.True_, np.False_]))
    bad = shaped(values[:k] + [flag] + values[k + 1:])
    where = f"{k // cols}, {k % cols}" if nested else f"{k}"
    for convert in (as_float_array, as_float_array_fast):
        with pytest.raises(ValidationError, match=rf"^y must be real numbers, got a bool \(.*\) at \[{where}\]"):
            convert(bad, "y")


def test_bool_refusal_leaves_arrays_on_the_dtype_test():
    # float arrays cannot hold a bool and bool arrays are refused by dtype: no walk over
    # them; a bool array inside a list is found all the same
    from dmpmanifold._validation import as_float_array, as_float_array_fast

    x = np.linspace(0.0, 1.0, 7)
    assert as_float_array_fast(x, "y") is x
    np.testing.assert_array_equal(as_float_array([x, x], "y"), np.stack([x, x]))
    refused(lambda: as_float_array(np.ones(3, bool), "y"), r"^y must be real numbers, got booleans")
    refused(lambda: as_float_array([np.ones(2, bool), np.zeros(2)], "y"), r"^y must be real numbers, got a bool .* at \[0, 0\]")
    refused(lambda: as_float_array([np.array(True), 0.5], "y"), r"^y must be real numbers, got a bool .* at \[0\]")
    for ok in ([np.float64(1.0), np.int32(3), 2], (1, 2.5), [[1, 2], [3, 4]], range(3), 7, np.float32(0.5), []):
        np.testing.assert_array_equal(as_float_array(ok, "y"), np.asarray(ok, dtype=np.float64))


@settings(max_examples=40, deadline=None)
@given(t=any_float)
def test_phase_is_finite_or_refused(dmp, t):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            s = dmp.phase(t)
        except ValidationError:
            return
    assert np.isfinite(s) and s >= 0.0  # underflows to 0 long after tau, as exp does


def test_plan_with_a_custom_typical_throw_always_checks_the_arm(adapter, monkeypatch):
    """The arm check over the box covers the shipped typical throw only: any other design is
    checked on every plan, inside the box too."""
    import dmpmanifold.robots.hp6 as arm
    from dmpmanifold.errors import UnreachableError
    from dmpmanifold.tasks.throw.throw import ThrowingTask

    custom = Adapter(adapter.model, task=ThrowingTask(ThrowConfig(control1_m=(1.363, 0.0, 0.6))))
    assert adapter._verified and not custom._verified
    calls = []
    real = arm.check_trajectory
    monkeypatch.setattr(arm, "check_trajectory", lambda *a, **k: calls.append(1) or real(*a, **k))
    adapter.plan(1.0, 0.02, 0.9)
    assert not calls  # the shipped throw inside the box: verified once for all
    try:
        custom.plan(1.0, 0.02, 0.9, allow_extrapolation=True)
    except UnreachableError:
        pass  # raised by the very check this test wants to see run
    assert calls


# ------------------------------------------------------------------ conversions that cast silently
# Typical's tracks, Task.outcomes, the throw executors' meta_si, the cell's release functions and
# the designs' boxes: a bool among numbers, or a string, used to become 1.0 / the number it spells
import pandas as pd  # noqa: E402

from dmpmanifold.core.executor import execute_table, meta_matrix  # noqa: E402
from dmpmanifold.core.landmarks import CylindricalRule, GoalRule  # noqa: E402
from dmpmanifold.core.spaces import ParameterSpace  # noqa: E402
from dmpmanifold.core.task import Landmarks, Typical  # noqa: E402
from dmpmanifold.data.designs import factorial_design, make_meta_design, uniform_design  # noqa: E402

AXES = ("x_m", "y_m", "z_m")


def _goal_space():
    return ParameterSpace({"goal_y_m": [0, 1], "speed_mps": [0, 1]})


def _cyl_space():
    return ParameterSpace({"R_m": [0.1, 2], "beta_rad": [-3.2, 3.2], "h_m": [0, 2]})


def _typical_args():
    t = np.linspace(0.0, 1.0, 5)
    return t, np.column_stack([t, 0.5 * t, 0.2 * t]), ("x_m", "y_m", "z_m"), np.tile([1.0, 0.0, 0.0, 0.0], (5, 1))


def _with(rows, i, j, v):
    out = [list(r) for r in rows]
    out[i][j] = v
    return out


def _toy_task():
    from dmpmanifold.core.spaces import ParameterSpace
    from dmpmanifold.core.task import Task

    class Toy(Task):
        name = "toy-bad-inputs"
        meta_space = ParameterSpace({"goal_x_m": [0.0, 1.0], "goal_y_m": [0.0, 1.0]})
        task_space = ParameterSpace({"d_m": [0.0, 2.0]})
        typical = Typical(np.linspace(0.0, 1.0, 11), np.column_stack([np.linspace(0, 1, 11), np.zeros(11)]), ("x_m", "y_m"))

        def landmarks(self, meta_si):
            return self.typical.start, meta_si

        def forward(self, meta_si):
            return np.array([float(np.hypot(*meta_si))])

    return Toy()


CAST_SILENTLY = [
    ("Typical orientation bool", lambda: (lambda t, p, a, q: Typical(t, p, a, _with(q, 1, 0, True)))(*_typical_args()),
     r"^typical trajectory: orientation must be real numbers, got a bool \(True\) at \[1, 0\]"),
    ("Typical orientation str", lambda: (lambda t, p, a, q: Typical(t, p, a, q.astype(str)))(*_typical_args()),
     r"^typical trajectory: orientation must be real numbers, got strings"),
    ("Typical times bool", lambda: (lambda t, p, a, q: Typical([False, *t[1:]], p, a))(*_typical_args()),
     r"^typical trajectory: times must be real numbers, got a bool \(False\) at \[0\]"),
    ("Typical positions str", lambda: (lambda t, p, a, q: Typical(t, p.astype(str), a))(*_typical_args()),
     r"^typical trajectory: positions must be real numbers, got strings"),
    ("Task.outcomes bool", lambda: _toy_task().outcomes([[True, 0.5]]),
     r"^meta_si must be real numbers, got a bool \(True\) at \[0, 0\]"),
    ("Task.outcomes str", lambda: _toy_task().outcomes([["1.0", "0.5"]]), r"^meta_si must be real numbers, got strings"),
    ("Task.outcomes shape", lambda: _toy_task().outcomes(np.ones((2, 3))), r"^meta_si must have last dimension 2, got shape \(2, 3\)"),
    ("Task.outcomes 1-D", lambda: _toy_task().outcomes(np.ones(2)), r"^meta_si must have 2 dimension\(s\), got shape \(2,\)"),
    ("execute h bool", lambda: dm.executor_for("ballistic").execute(ThrowingTask(), [[0.6, 0.1, True]]),
     r"^meta_si must be real numbers, got a bool \(True\) at \[0, 2\]"),
    ("execute R str", lambda: dm.executor_for("ballistic").execute(ThrowingTask(), [["0.6", 0.1, 0.9]]),
     r"^meta_si must be real numbers, got strings"),
    ("execute beta bool 1-D", lambda: dm.executor_for("ballistic").execute(ThrowingTask(), [0.6, False, 0.9]),
     r"^meta_si must be real numbers, got a bool \(False\) at \[1\]"),
    ("meta_matrix bool", lambda: meta_matrix(_toy_task(), [[0.3, True]]),
     r"^meta_si must be real numbers, got a bool \(True\) at \[0, 1\]: \[\[0.3, True\]\]$"),
    ("meta_matrix str 1-D", lambda: meta_matrix(_toy_task(), ["0.3", "0.4"]), r"^meta_si must be real numbers, got strings"),
    ("execute_table bool", lambda: execute_table(_toy_task(), [[0.3, 0.4], [True, 0.4]]),
     r"^meta must be real numbers, got a bool \(True\) at \[1, 0\]"),
    ("execute_table str", lambda: execute_table(_toy_task(), np.array([["0.3", "0.4"]])), r"^meta must be real numbers, got strings"),
    ("execute_table column bool", lambda: execute_table(_toy_task(), pd.DataFrame({"goal_x_m": [0.3], "goal_y_m": [True]})),
     r"^meta column 'goal_y_m' must be real numbers, got booleans"),
    ("execute_table column str", lambda: execute_table(_toy_task(), pd.DataFrame({"goal_x_m": ["0.3"], "goal_y_m": [0.4]})),
     r"^meta column 'goal_x_m' must be real numbers, got dtype object"),
    ("GoalRule typical_start bool", lambda: GoalRule(_goal_space(), AXES, [0.0, True, 0.0], [1.0, 2.0, 3.0]),
     r"^landmark rule 'goal': typical_start must be real numbers, got a bool \(True\) at \[1\]"),
    ("GoalRule typical_goal str", lambda: GoalRule(_goal_space(), AXES, np.zeros(3), ["1.0", "2.0", "3.0"]),
     r"^landmark rule 'goal': typical_goal must be real numbers, got strings"),
    ("GoalRule typical_goal shape", lambda: GoalRule(_goal_space(), AXES, np.zeros(3), [1.0, 2.0]),
     r"^landmark rule 'goal': typical_goal must have shape \(3,\), one value per typical axis \(x_m, y_m, z_m\), "
     r"got shape \(2,\)$"),
    ("CylindricalRule typical_goal inf", lambda: CylindricalRule(_cyl_space(), AXES, np.zeros(3), [1.0, 2.0, np.inf],
                                                                  radius="R_m", azimuth="beta_rad"),
     r"^landmark rule 'cylindrical': typical_goal contains 1 NaN or infinite value\(s\)$"),
    ("CylindricalRule typical_start bool", lambda: CylindricalRule(_cyl_space(), AXES, [True, 0, 0], [1, 2, 3],
                                                                    radius="R_m", azimuth="beta_rad"),
     r"^landmark rule 'cylindrical': typical_start must be real numbers, got a bool \(True\) at \[0\]"),
    ("Landmarks start bool", lambda: Landmarks([0.0, True, 0.0], [1.0, 2.0, 3.0]),
     r"^landmarks: start must be real numbers, got a bool \(True\) at \[1\]"),
    ("Landmarks goal str", lambda: Landmarks([0.0, 1.0], ["1.0", "2.0"]), r"^landmarks: goal must be real numbers, got strings"),
    ("factorial low bool", lambda: factorial_design([True, 0.0], [2.0, 1.0], 2), r"^low must be real numbers, got a bool \(True\) at \[0\]"),
    ("factorial high str", lambda: factorial_design([0.0, 0.0], ["2.0", 1.0], 2), r"^high must be real numbers, got strings"),
    ("uniform low str", lambda: uniform_design("0.5", 1.0, 3, 0), r"^low must be real numbers, got strings"),
    ("make_meta_design low bool", lambda: make_meta_design([0.0, False], [1.0, 1.0], "uniform", n=2),
     r"^low must be real numbers, got a bool \(False\) at \[1\]"),
]


@pytest.mark.parametrize("call, match", [c[1:] for c in CAST_SILENTLY], ids=[c[0] for c in CAST_SILENTLY])
def test_no_silent_cast(call, match):
    refused(call, match)


def test_release_functions_refuse_casts():
    from dmpmanifold.tasks.throw.cell import release as rel

    n = 50
    t, p = np.linspace(0.0, 1.0, n), np.zeros((n, 3))
    refused(lambda: rel.rotate([True, 0.0, 0.0], 0.3), r"^axis must be real numbers, got a bool \(True\) at \[0\]")
    refused(lambda: rel.rotate([1.0, 0.0, 0.0], "0.3"), r"^angle must be a real number \(finite\), got '0.3'")
    refused(lambda: rel.rotate([0.0, 0.0, 0.0], 0.3), r"^axis must be a finite nonzero 3-vector")
    refused(lambda: rel.rotate([np.nan, 0.0, 1.0], 0.3), r"^axis must be a finite nonzero 3-vector")
    refused(lambda: rel.rotate([1.0, 0.0], 0.3), r"^axis must have last dimension 3")
    refused(lambda: rel.cup_axis_tool(True), r"^mount_tilt_rad must be a real number \(finite\), got True")
    refused(lambda: rel.mount_tilt_for(ThrowingTask(), "0.5"), r"^rim_angle_rad must be a real number \(finite\), got '0.5'")
    refused(lambda: rel.quasi_static_release_time([True, *t[1:]], p, p, 0.3, 0.5),
            r"^times must be real numbers, got a bool \(True\) at \[0\]")
    refused(lambda: rel.quasi_static_release_time(t, p.astype(str), p, 0.3, 0.5), r"^position must be real numbers, got strings")
    refused(lambda: rel.quasi_static_release_time(t, p, p.tolist()[:-1], 0.3, 0.5),
            r"^times \(50,\), position and acceleration \(50, 3\) must match, got position \(50, 3\) and acceleration \(49, 3\)")
    refused(lambda: rel.quasi_static_release_time(t, p, p, "0.3", 0.5), r"^mount_tilt_rad must be a real number")
    refused(lambda: rel.quasi_static_release_time(t, p, p, 0.3, True), r"^rim_angle_rad must be a real number")
    refused(lambda: rel.quasi_static_release_time(t, p, p, 0.3, 0.5, after_s=np.nan), r"^after_s must be a finite number")
    # valid input: the same numbers as before (a list, an int and a float64 array agree)
    r = rel.rotate(np.array([0.0, 1.0, 0.0]), 0.3)
    assert np.array_equal(r, rel.rotate([0, 1, 0], np.float64(0.3)))
    assert rel.cup_axis_tool(0.25).tolist() == rel.cup_axis_tool(np.float64(0.25)).tolist()


def test_task_outcomes_refuses_nonfinite_meta_by_row_and_task():
    """The public Task.outcomes names a NaN/inf row and the task (it used to hand NaN to the
    user's forward(), which answered [[nan]])."""
    toy = _toy_task()
    refused(lambda: toy.outcomes(np.array([[0.3, 0.4], [np.nan, 0.4]])),
            r"^task 'toy-bad-inputs': meta_si row 1 holds NaN or infinity \(goal_x_m=nan, goal_y_m=0.4\); "
            r"meta parameters must be finite$")
    refused(lambda: toy.outcomes([[0.3, 0.4], [0.1, float("inf")]]),
            r"^task 'toy-bad-inputs': meta_si row 1 holds NaN or infinity \(goal_x_m=0.1, goal_y_m=inf\)")


def test_checked_outcomes_is_the_public_path_without_the_recheck():
    """The library's own callers (a refine step, the forward executor) skip the re-check: the
    same numbers as the public call for checked input, and a task's own outcomes is called."""
    from dmpmanifold.core.task import checked_outcomes
    from dmpmanifold.tasks.throw.task import ThrowTask

    toy = _toy_task()
    meta = np.array([[0.3, 0.4], [1.0, 0.0]])
    np.testing.assert_array_equal(checked_outcomes(toy, meta), toy.outcomes(meta))
    throw = ThrowTask()
    m = np.array([[0.6, 0.1, 1.0]])
    np.testing.assert_array_equal(checked_outcomes(throw, m), throw.outcomes(m))


def test_valid_inputs_unchanged_by_the_checks():
    """Lists, ints and float64 arrays give the numbers they gave before the checks."""
    t, p, a, q = _typical_args()
    typ = Typical(t.tolist(), p.tolist(), a, q.tolist())
    assert np.array_equal(typ.times, t) and np.array_equal(typ.positions, p) and np.array_equal(typ.orientation, q)
    toy = _toy_task()
    np.testing.assert_array_equal(toy.outcomes([[0.3, 0.4]]), [[0.5]])
    ex = dm.executor_for("ballistic")
    assert np.array_equal(ex.execute(ThrowingTask(), [[0.6, 0.1, 1]]), ex.execute(ThrowingTask(), np.array([[0.6, 0.1, 1.0]])))
    assert np.array_equal(factorial_design([0, 0], [1, 2], 3), factorial_design(np.zeros(2), np.array([1.0, 2.0]), 3))
    # the generic executor's input: a list of ints, a float64 array and a table give one result
    meta = np.array([[0.3, 0.4], [1.0, 0.0]])
    table = execute_table(toy, meta)
    assert table["d_m"].tolist() == [0.5, 1.0]
    pd.testing.assert_frame_equal(execute_table(toy, [[0.3, 0.4], [1, 0]]), table)
    pd.testing.assert_frame_equal(execute_table(toy, pd.DataFrame(meta, columns=["goal_x_m", "goal_y_m"])), table)
    pd.testing.assert_frame_equal(execute_table(toy, pd.DataFrame({"goal_x_m": [0.3, 1.0], "goal_y_m": [0.4, 0]})), table)
    assert np.array_equal(meta_matrix(toy, [0.3, 0.4]), [[0.3, 0.4]]) and meta_matrix(toy, meta) is meta
    # the landmark rules and Landmarks: ints and lists as float64 arrays
    rule = GoalRule(_goal_space(), AXES, [0, 0, 0], [1, 2, 3])
    s, g = rule.landmarks(np.array([0.5, 0.7]))
    assert s.tolist() == [0.0, 0.0, 0.0] and g.tolist() == [1.0, 0.5, 3.0] and g.dtype == np.float64
    cyl = CylindricalRule(_cyl_space(), AXES, [0.4, 0, 0.2], np.array([0.6, 0.1, 0.9]), radius="R_m", azimuth="beta_rad")
    assert cyl.landmarks(np.array([1.0, 0.0, 0.5]))[1].tolist() == [1.0, 0.0, 0.9]
    marks = Landmarks([0, 1], np.array([[2.0, 3.0]]))  # as before: any shape of D values
    assert marks.start.tolist() == [0.0, 1.0] and marks.goal.tolist() == [2.0, 3.0] and marks.start.dtype == np.float64
