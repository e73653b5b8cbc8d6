"""A tall, short-inner product written once into a large output: row blocks in cache, one BLAS thread each.

OpenBLAS's GEMM for ``out = A @ B`` with ``A`` (n, k), k of a few, first zeroes ``out`` (beta = 0)
and then reads and writes it again: three passes over an output that can be hundreds of MB,
at 2.4 GB/s measured on a 600 MB float32 output (AMD EPYC, OpenBLAS 0.3.31, two threads).
Computed in blocks of rows that fit the L2 cache, those passes happen in cache and memory sees
one write. Each block is too small for BLAS threading to pay (16-row blocks with two BLAS
threads ran 10x slower than one big call), so the blocks run with one BLAS thread each, split
over as many Python threads as the BLAS was allowed (NumPy releases the GIL in matmul):
0.139 s against 0.24-0.28 s for one call on the same warm 600 MB output (2 cores). Every
value is the same product of the same row and column as one big call: the split is over
rows only.
"""

from __future__ import annotations

import functools
import os
import threading
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import ThreadpoolController

#: outputs smaller than this go to one np.matmul (blocking pays for outputs far beyond cache)
MIN_BLOCKED_BYTES: int = 32 << 20
#: bytes of output per block (about one core's L2 cache)
BLOCK_BYTES: int = 512 << 10

_controller: ThreadpoolController | None = None
_controller_lock = threading.Lock()


def _blas() -> ThreadpoolController:
    global _controller
    with _controller_lock:  # the controller scans the loaded libraries once
        if _controller is None:
            _controller = ThreadpoolController()
        return _controller


def blas_threads() -> int:
    """The number of threads the BLAS may use now (1 when no BLAS is found)."""
    counts = [lib.num_threads for lib in _blas().lib_controllers if lib.user_api == "blas"]
    return max(counts, default=1)


def single_thread() -> Any:
    """A context in which the BLAS runs on one thread.

    For factorisations whose last bits would otherwise depend on the thread count (LAPACK's
    SVD splits its inner products across threads: a DMP's fit solver differed at round-off
    between 1 and 2 OpenBLAS threads on an AMD EPYC), so that the same inputs give the same
    numbers in a study worker pinned to one thread and in a user's process.
    """
    return _blas().limit(limits=1, user_api="blas")


def matmul_rows_into(A: np.ndarray, B: np.ndarray, out: np.ndarray) -> None:
    """``out[...] = A @ B`` for a tall ``A`` (n, k) and a wide ``B`` (k, m), written block of rows by block.

    Parameters
    ----------
    A : ndarray, shape (n, k)
    B : ndarray, shape (k, m)
    out : ndarray, shape (n, m), C-contiguous, of A's and B's dtype
    """
    n = A.shape[0]
    rows = max(1, BLOCK_BYTES // max(out.shape[1] * out.itemsize, 1))
    if out.nbytes < MIN_BLOCKED_BYTES or n < 4 * rows:
        np.matmul(A, B, out=out)
        return
    workers = blas_threads()
    # contiguous shares of whole blocks, one per worker thread
    starts = np.linspace(0, n // rows, workers + 1).astype(int) * rows
    starts[-1] = n
    errors: list[BaseException] = []

    def work(lo: int, hi: int) -> None:
        try:
            for i in range(lo, hi, rows):
                j = min(i + rows, hi)
                np.matmul(A[i:j], B, out=out[i:j])
        except BaseException as exc:  # re-raised in the caller's thread
            errors.append(exc)

    with _blas().limit(limits=1, user_api="blas"):
        threads = [threading.Thread(target=work, args=(int(lo), int(hi)))
                   for lo, hi in zip(starts[1:-1], starts[2:])]
        for t in threads:
            t.start()
        work(int(starts[0]), int(starts[1]))
        for t in threads:
            t.join()
    if errors:
        raise errors[0]


#: environment variables with which OpenBLAS takes a kernel or cache size other than the one
#: it detects for the processor (some machines set them as a workaround for older OpenBLAS
#: builds; they change the speed of every product, not its values' meaning)
OPENBLAS_OVERRIDES: tuple[str, ...] = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")


def describe_blas() -> str:
    """One line naming the BLAS libraries loaded (NumPy's marked): library, version, kernel,
    threads, and the environment variables that override OpenBLAS's choice.

    For benchmarks, whose products' speed depends on the kernel: OpenBLAS picks one for the
    processor (``SkylakeX`` on an AVX-512 machine) unless ``OPENBLAS_CORETYPE`` forces another.
    Measured on an AMD EPYC with AVX-512 (OpenBLAS 0.3.31, 2026-12-25): a plan's
    (3, 3) @ (3, 15003) motion product took 25.9-27.2 us with the ``Haswell`` kernel that such
    an override forced and 10.0-13.1 us with the detected ``SkylakeX`` one
    (``benchmarks/bench_adapter.py --limit-only``, both ways).
    """
    parts = []
    infos = ThreadpoolController().info()  # afresh: a library loaded since the first scan counts too
    numpy_own = _numpy_blas(infos)
    for info in infos:
        if info.get("user_api") != "blas":
            continue
        kernel = info.get("architecture")
        parts.append(f"{info.get('internal_api')} {info.get('version')}" + (" (NumPy's)" if info in numpy_own else "")
                     + (f", kernel {kernel}" if kernel else "") + f", {info.get('num_threads')} thread(s)")
    line = "BLAS: " + ("; ".join(parts) if parts else "none found by threadpoolctl")
    forced = [f"{name}={os.environ[name]}" for name in OPENBLAS_OVERRIDES if name in os.environ]
    if forced:
        line += (f" [set in this environment: {', '.join(forced)}: OpenBLAS runs that kernel, not the one it "
                 f"detects; unset both for this command (env -u {' -u '.join(OPENBLAS_OVERRIDES)} ...) to "
                 f"measure what a machine without them runs]")
    return line


#: OpenBLAS kernels whose GEMM runs a product of a few rows near memory speed (AVX-512 micro-
#: kernels); the others (Haswell's AVX2 among them) run such a product in slow edge kernels
AVX512_KERNELS: frozenset[str] = frozenset({"SkylakeX", "Cooperlake", "SapphireRapids"})


@functools.cache
def few_row_gemm_is_fast() -> bool:
    """Whether NumPy's BLAS runs a GEMM of a few rows faster than one matrix-vector product per row.

    True only for NumPy's OpenBLAS on an AVX-512 kernel (:data:`AVX512_KERNELS`).
    ``benchmarks/bench_dmp.py`` prints both ways; on an AMD EPYC with AVX-512 (OpenBLAS
    0.3.31, 2026-12-25), a single 3-D roll-out's (3, 32) @ (32, 5001) for position, velocity
    and acceleration took 85 us as one GEMM per quantity against 192 us as matrix-vector
    products with the SkylakeX kernel OpenBLAS detects, and 331 us against 252 us with the
    Haswell kernel an ``OPENBLAS_CORETYPE`` forced; the fit's (30, 5001) @ (5001, 3) 37 against
    57 us, and 168 against 73 us. Any other BLAS (MKL, Accelerate) keeps the matrix-vector
    products. Decided once per process (the kernel is fixed when OpenBLAS loads), so the same
    inputs take the same path, and give the same bits, throughout a run; two machines with
    other kernels differ at round-off, as their GEMMs already do.
    """
    libs = _numpy_blas(_blas().info())
    return bool(libs) and all(lib.get("internal_api") == "openblas" and lib.get("architecture") in AVX512_KERNELS
                              for lib in libs)


def _numpy_blas(infos: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The BLAS libraries of ``infos`` (threadpoolctl's) that NumPy's products run on.

    Another package may load a BLAS of its own (an older OpenBLAS that knows other kernels):
    NumPy's is the one in its wheel's folder (``numpy.libs``, ``numpy/.dylibs``); where none
    lies there (a conda NumPy on the environment's BLAS), every BLAS loaded counts.
    """
    blas_libs = [i for i in infos if i.get("user_api") == "blas"]
    root = Path(np.__file__).resolve().parent
    folders = (root, root.parent / "numpy.libs")
    own = [i for i in blas_libs if any(_is_under(i.get("filepath"), f) for f in folders)]
    return own or blas_libs


def _is_under(path: str | None, folder: Path) -> bool:
    try:
        return path is not None and Path(path).resolve().is_relative_to(folder)
    except OSError:
        return False
