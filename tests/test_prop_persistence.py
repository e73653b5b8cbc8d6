"""Model bundles: save -> load bit for bit, and a damaged file refused, never loaded wrong.

Properties over random arrays (any shape up to 3-D, float64/float32/int/bool/complex, NaN,
infinities, -0.0, subnormals) under unicode names, and metadata with huge and tiny floats
and unicode keys: the load equals the save bit for bit. A file truncated or with one bit
flipped anywhere is refused with ModelFileError (no other exception type), or -- a flip that
changes nothing the loader reads (JSON layout, the package version) -- loads the very same
record. (tests/test_persistence.py holds the round trip of 1-D float arrays without NaN.)
"""

import json
import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import array_shapes, arrays

from dmpmanifold import persistence as P
from dmpmanifold.errors import ModelFileError

KIND, VERSION = "PropTest", 3
# a fixed order of examples: the same run on every machine
_SETTINGS = dict(max_examples=40, deadline=None, derandomize=True, database=None,
                 suppress_health_check=[HealthCheck.function_scoped_fixture])

_special = [math.nan, -math.nan, math.inf, -math.inf, -0.0, 5e-324, -2.2250738585072014e-308, 1.7976931348623157e308]
_float64 = st.floats(width=64) | st.sampled_from(_special)
_dtypes = st.sampled_from([np.float64, np.float32, np.int64, np.int8, np.uint16, np.bool_, np.complex128])


@st.composite
def _array(draw):
    dtype = np.dtype(draw(_dtypes))
    shape = draw(array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=4))
    if dtype.kind == "f":
        elements = st.floats(width=dtype.itemsize * 8)
        return draw(arrays(dtype, shape, elements=elements | st.sampled_from([math.nan, -0.0, math.inf])))
    if dtype.kind == "c":
        return draw(arrays(dtype, shape, elements=st.complex_numbers(allow_nan=True, allow_infinity=True)))
    return draw(arrays(dtype, shape))


_names = st.text(st.characters(codec="utf-8", exclude_categories=("Cs", "Cc")), min_size=1, max_size=6).filter(
    lambda s: "/" not in s and "\\" not in s)
_meta_leaf = (st.none() | st.booleans() | st.integers(-10**20, 10**20) | st.text(max_size=6)
              | st.floats(allow_nan=False, allow_infinity=False)
              | st.sampled_from([-0.0, 5e-324, 1.7976931348623157e308, -1e-310]))
_meta = st.dictionaries(_names, st.recursive(
    _meta_leaf, lambda inner: st.lists(inner, max_size=3) | st.dictionaries(_names, inner, max_size=3), max_leaves=10),
    max_size=5)


def _bits(a):
    """The array's dtype, shape and bytes: equal for a bit-for-bit copy (NaN payloads and -0.0 included)."""
    a = np.asarray(a)
    return a.dtype.str, a.shape, np.ascontiguousarray(a).tobytes()


def _same_json(a, b):
    """Equal JSON values, floats by their bits (-0.0 is not 0.0)."""
    if isinstance(a, float) or isinstance(b, float):
        return type(a) is type(b) and math.copysign(1.0, a) == math.copysign(1.0, b) and a == b
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same_json(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(map(_same_json, a, b))
    return type(a) is type(b) and a == b


@settings(**_SETTINGS)
@given(meta=_meta, arrays=st.dictionaries(_names | st.sampled_from(["file", "allow_pickle", "arr_0"]), _array(),
                                          max_size=4))
def test_save_then_load_is_bit_for_bit(tmp_path_factory, meta, arrays):
    path = tmp_path_factory.mktemp("rt") / "m"
    P.save_bundle(path, KIND, VERSION, meta, arrays)
    got_meta, got_arrays, kind = P.load_bundle(path, KIND, VERSION)
    assert kind == KIND
    assert _same_json(got_meta, json.loads(json.dumps(meta))) and _same_json(got_meta, meta)
    assert got_arrays.keys() == arrays.keys()
    for k, v in arrays.items():
        assert _bits(got_arrays[k]) == _bits(v), k


@st.composite
def _damage(draw):
    which = draw(st.sampled_from([P.MODEL_JSON, P.ARRAYS_NPZ]))
    how = draw(st.sampled_from(["flip", "truncate"]))
    return which, how, draw(st.floats(0.0, 1.0, exclude_max=True)), draw(st.integers(0, 7))


@settings(**_SETTINGS)
@given(damage=_damage(), meta=_meta, arrays=st.dictionaries(_names, _array(), min_size=1, max_size=3))
def test_a_damaged_bundle_is_refused_or_loads_the_same(tmp_path_factory, damage, meta, arrays):
    which, how, where, bit = damage
    path = tmp_path_factory.mktemp("dmg") / "m"
    P.save_bundle(path, KIND, VERSION, meta, arrays)
    f = path / which
    data = bytearray(f.read_bytes())
    i = int(where * len(data))
    if how == "flip":
        data[i] ^= 1 << bit
    else:
        del data[i:]
    f.write_bytes(bytes(data))
    try:
        got_meta, got_arrays, kind = P.load_bundle(path, KIND, VERSION)
    except ModelFileError:
        return
    # nothing refused it: then it must be the record saved, bit for bit
    assert kind == KIND and _same_json(got_meta, meta)
    assert got_arrays.keys() == arrays.keys()
    for k, v in arrays.items():
        assert _bits(got_arrays[k]) == _bits(v), k


def test_arrays_named_like_numpy_savez_arguments_are_saved(tmp_path):
    # np.savez(buf, **arrays) took "file" for its own argument: TypeError, multiple values for 'file'
    arrays = {"file": np.arange(3.0), "allow_pickle": np.array([True]), "args": np.zeros((2, 2), np.int8)}
    P.save_bundle(tmp_path / "m", KIND, VERSION, {}, arrays)
    _, got, _ = P.load_bundle(tmp_path / "m", KIND, VERSION)
    assert got.keys() == arrays.keys()
    for k, v in arrays.items():
        assert _bits(got[k]) == _bits(v)
