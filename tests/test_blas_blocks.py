"""The blocked product behind large roll-outs: the same values as one matmul, any thread count."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from threadpoolctl import threadpool_info, threadpool_limits

import dmpmanifold._blas as blas
import dmpmanifold.dmp.operator as operator_module
from dmpmanifold.dmp import DMP, minimum_jerk_arc
from dmpmanifold.dmp.dmp import least_squares_solver


@pytest.fixture
def small_blocks(monkeypatch):
    # block outputs of a few hundred KB in rows of a few KB, so tests exercise the blocked path
    monkeypatch.setattr(blas, "MIN_BLOCKED_BYTES", 1)
    monkeypatch.setattr(blas, "BLOCK_BYTES", 8 << 10)


@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 400), k=st.integers(1, 12), m=st.integers(1, 3000),
       dtype=st.sampled_from([np.float32, np.float64]), seed=st.integers(0, 2**31 - 1))
def test_equals_one_matmul_to_round_off(n, k, m, dtype, seed):
    old = blas.MIN_BLOCKED_BYTES, blas.BLOCK_BYTES
    blas.MIN_BLOCKED_BYTES, blas.BLOCK_BYTES = 1, 8 << 10
    try:
        rng = np.random.default_rng(seed)
        A = rng.standard_normal((n, k)).astype(dtype)
        B = rng.standard_normal((k, m)).astype(dtype)
        out = np.full((n, m), np.nan, dtype)
        blas.matmul_rows_into(A, B, out)
    finally:
        blas.MIN_BLOCKED_BYTES, blas.BLOCK_BYTES = old
    ref = A.astype(np.float64) @ B.astype(np.float64)
    bound = 4 * k * np.finfo(dtype).eps * (np.abs(A).astype(np.float64) @ np.abs(B).astype(np.float64))
    assert np.all(np.abs(out - ref) <= bound)  # every value written (NaN fails), each a k-term sum


def test_same_values_whatever_the_number_of_threads(small_blocks, monkeypatch):
    rng = np.random.default_rng(3)
    A, B = rng.standard_normal((1000, 7)), rng.standard_normal((7, 500))
    results = []
    for threads in (1, 2, 3):
        monkeypatch.setattr(blas, "blas_threads", lambda threads=threads: threads)
        out = np.empty((1000, 500))
        blas.matmul_rows_into(A, B, out)
        results.append(out)
    assert np.array_equal(results[0], results[1]) and np.array_equal(results[0], results[2])


def test_blas_thread_count_restored_after_an_error(small_blocks):
    before = blas.blas_threads()
    A, B = np.ones((1000, 3)), np.ones((3, 500))
    with pytest.raises(ValueError):  # an output one column short: raised in a worker, re-raised here
        blas.matmul_rows_into(A, B, np.empty((1000, 499)))
    assert blas.blas_threads() == before


def test_large_float32_rollout_equals_the_unblocked_one(monkeypatch):
    t, y = minimum_jerk_arc(duration=2.0, dt=0.001)
    dmp = DMP(3, n_basis=20).fit(t, y)
    goals = y[-1] + np.random.default_rng(0).uniform(-0.3, 0.3, (1500, 3))  # 36 MB of float32
    blocked = dmp.rollout(goal=goals, fields=("position",), dtype=np.float32).position
    monkeypatch.setattr(blas, "MIN_BLOCKED_BYTES", 1 << 62)
    one_call = dmp.rollout(goal=goals, fields=("position",), dtype=np.float32).position
    scale = float(np.abs(one_call).max())
    assert np.abs(blocked.astype(np.float64) - one_call).max() <= 2 * np.finfo(np.float32).eps * scale


def test_fit_solver_is_the_same_whatever_the_blas_thread_count():
    design = np.random.default_rng(4).standard_normal((5001, 30))
    with threadpool_limits(limits=2, user_api="blas"):
        two = least_squares_solver(design)
        assert blas.blas_threads() <= 2  # restored after the solver's own single thread
    with threadpool_limits(limits=1, user_api="blas"):
        one = least_squares_solver(design)
    assert np.array_equal(one, two)


def test_describe_blas_names_the_library_and_a_forced_kernel(monkeypatch):
    # benchmarks print this line: a product's speed depends on the kernel, and an
    # OPENBLAS_CORETYPE in the environment replaces the one OpenBLAS detects
    blas_libs = [i for i in threadpool_info() if i.get("user_api") == "blas"]
    for name in blas.OPENBLAS_OVERRIDES:
        monkeypatch.delenv(name, raising=False)
    line = blas.describe_blas()
    assert line.startswith("BLAS: ") and "set in this environment" not in line
    for info in blas_libs:
        assert f"{info['internal_api']} {info['version']}" in line
        if info.get("architecture"):
            assert f"kernel {info['architecture']}" in line
    monkeypatch.setenv("OPENBLAS_CORETYPE", "Haswell")
    forced = blas.describe_blas()
    assert "OPENBLAS_CORETYPE=Haswell" in forced and "env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE" in forced


#: where a NumPy wheel keeps its OpenBLAS (the folder beside the package)
_NUMPY_LIB = str(Path(np.__file__).resolve().parent.parent / "numpy.libs" / "libscipy_openblas64_-0.so")


class _Controller:
    """threadpoolctl's controller as few_row_gemm_is_fast reads it: info() only."""

    def __init__(self, *libs: dict):
        self.libs = list(libs)

    def info(self) -> list[dict]:
        return self.libs


@pytest.fixture
def fresh_choice():
    blas.few_row_gemm_is_fast.cache_clear()
    yield
    blas.few_row_gemm_is_fast.cache_clear()  # the real machine's answer again for later tests


@pytest.mark.parametrize("libs, fast", [
    ([{"user_api": "blas", "internal_api": "openblas", "architecture": "SkylakeX"}], True),
    ([{"user_api": "blas", "internal_api": "openblas", "architecture": "SapphireRapids"},
      {"user_api": "openmp", "internal_api": "openmp"}], True),
    ([{"user_api": "blas", "internal_api": "openblas", "architecture": "Haswell"}], False),
    # two OpenBLAS builds loaded, neither found in NumPy's folder: both must be fast
    ([{"user_api": "blas", "internal_api": "openblas", "architecture": "SkylakeX"},
      {"user_api": "blas", "internal_api": "openblas", "architecture": "Haswell"}], False),
    # NumPy's own decides; another package's older OpenBLAS (OpenCV's 0.3.15) does not
    ([{"user_api": "blas", "internal_api": "openblas", "architecture": "SkylakeX", "filepath": _NUMPY_LIB},
      {"user_api": "blas", "internal_api": "openblas", "architecture": "Haswell", "filepath": "/elsewhere/libopenblas.so"}],
     True),
    ([{"user_api": "blas", "internal_api": "openblas", "architecture": "Haswell", "filepath": _NUMPY_LIB},
      {"user_api": "blas", "internal_api": "openblas", "architecture": "SkylakeX", "filepath": "/elsewhere/libopenblas.so"}],
     False),
    ([{"user_api": "blas", "internal_api": "mkl", "architecture": None}], False),
    ([], False),
])
def test_a_few_row_gemm_is_chosen_for_openblas_avx512_kernels_only(monkeypatch, fresh_choice, libs, fast):
    monkeypatch.setattr(blas, "_blas", lambda: _Controller(*libs))
    assert blas.few_row_gemm_is_fast() is fast


@pytest.mark.parametrize("n_dims", [1, 3])
def test_fit_and_rollout_agree_through_either_product(monkeypatch, n_dims):
    # the matrix-vector products and the GEMM sum in other orders: the same motion to round-off
    t, y = minimum_jerk_arc(duration=2.0, dt=0.002)
    y = y[:, :n_dims]
    out = {}
    for fast in (False, True):
        monkeypatch.setattr(operator_module, "few_row_gemm_is_fast", lambda fast=fast: fast)
        assert operator_module.use_matvec(n_dims) is (not fast)
        d = DMP(n_dims, 30).fit(t, y)
        out[fast] = (d.weights_, d.rollout(dt=0.002), d.rollout(goal=y[-1] + 0.1, dt=0.002))
    (w0, a0, b0), (w1, a1, b1) = out[False], out[True]
    np.testing.assert_allclose(w1, w0, rtol=1e-10, atol=1e-9 * np.abs(w0).max())
    for r0, r1 in ((a0, a1), (b0, b1)):
        for f in ("position", "velocity", "acceleration"):
            ref = getattr(r0, f)
            np.testing.assert_allclose(getattr(r1, f), ref, rtol=0, atol=1e-12 * max(np.abs(ref).max(), 1.0))
