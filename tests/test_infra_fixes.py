"""Infrastructure mends: durable atomic writes, the Dask worker fingerprint, the LICENSE, the
file task's single DMP build, the CSV header reading shared by the two readers."""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

import numpy as np
import pytest

from dmpmanifold import persistence as P

# ----------------------------------------------------------------------------- fsync


@pytest.fixture()
def disk_log(monkeypatch):
    """Record every fsync (of a file or a folder, and the file's bytes then) and every rename, in order."""
    log: list[tuple] = []
    real_fsync, real_replace, real_rename = os.fsync, os.replace, os.rename

    def fsync(fd):
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            log.append(("fsync-dir", os.readlink(f"/proc/self/fd/{fd}")))
        else:
            log.append(("fsync-file", Path(os.readlink(f"/proc/self/fd/{fd}")).read_bytes()))
        return real_fsync(fd)

    def replace(src, dst, *a, **k):
        log.append(("replace", str(dst)))
        return real_replace(src, dst, *a, **k)

    def rename(src, dst, *a, **k):
        log.append(("rename", str(dst)))
        return real_rename(src, dst, *a, **k)

    monkeypatch.setattr(P.os, "fsync", fsync)
    monkeypatch.setattr(P.os, "replace", replace)
    monkeypatch.setattr(P.os, "rename", rename)
    return log


@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="names a descriptor's folder through /proc")
@pytest.mark.parametrize("existing", [False, True], ids=["new", "replacing"])
def test_atomic_write_flushes_the_file_before_the_rename_and_the_folder_after(tmp_path, disk_log, existing):
    target = tmp_path / "out.csv"
    if existing:
        target.write_bytes(b"old")
    P.atomic_write_bytes(target, b"new content")
    assert disk_log == [("fsync-file", b"new content"), ("replace", str(target)), ("fsync-dir", str(tmp_path))]
    assert target.read_bytes() == b"new content"


@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="names a descriptor's folder through /proc")
def test_a_saved_model_folder_is_flushed_and_so_is_its_parent_after_the_swap(tmp_path, disk_log):
    target = tmp_path / "m"
    P.save_bundle(target, "Test", 1, {"v": 1.0}, {"a": np.arange(3.0)})
    kinds = [k for k, _ in disk_log]
    assert kinds.count("fsync-file") == 2
    swap = kinds.index("rename")
    assert all(k == "fsync-file" or k == "fsync-dir" for k in kinds[:swap])
    assert disk_log[swap + 1:] == [("fsync-dir", str(tmp_path))]


@pytest.mark.parametrize("code", [errno.EINVAL, errno.ENOTSUP])
def test_a_file_system_that_cannot_flush_a_folder_still_gets_the_file(tmp_path, monkeypatch, code):
    real = os.fsync

    def fsync(fd):
        if stat.S_ISDIR(os.fstat(fd).st_mode):
            raise OSError(code, os.strerror(code))
        return real(fd)

    monkeypatch.setattr(P.os, "fsync", fsync)
    assert P.atomic_write_text(tmp_path / "a.txt", "x").read_text() == "x"
    assert P.save_bundle(tmp_path / "m", "Test", 1, {}, {"a": np.zeros(2)}).is_dir()


def test_a_file_that_cannot_be_flushed_leaves_the_old_one_and_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "t.txt"
    target.write_text("old")

    def fsync(fd):
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(P.os, "fsync", fsync)
    with pytest.raises(OSError, match=r"Input/output error.*t\.txt"):
        P.atomic_write_text(target, "new")
    assert target.read_text() == "old" and os.listdir(tmp_path) == ["t.txt"]


# ----------------------------------------------------------------------------- worker fingerprint


def _versions_but(monkeypatch, name, version):
    """``importlib.metadata.version`` with ``name`` at ``version`` (None: not installed)."""
    from importlib import metadata

    real = metadata.version

    def fake(dist):
        if dist == name:
            if version is None:
                raise metadata.PackageNotFoundError(dist)
            return version
        return real(dist)

    monkeypatch.setattr(metadata, "version", fake)


@pytest.mark.parametrize("name", ["numpy", "scipy", "mujoco", "torch", "scikit-learn", "pandas"])
@pytest.mark.parametrize("version", ["0.0.1", None], ids=["other", "absent"])
def test_the_fingerprint_follows_the_versions_of_the_numeric_libraries(monkeypatch, name, version):
    from dmpmanifold import _fingerprint

    here = _fingerprint.package_fingerprint()
    _versions_but(monkeypatch, name, version)
    other = _fingerprint.package_fingerprint()
    assert len(other) == 64 and other != here
    assert _fingerprint.library_versions()[name] == (version or "absent")
    monkeypatch.undo()
    assert _fingerprint.package_fingerprint() == here


def test_a_worker_beside_another_numpy_refuses_the_clients_plugin(monkeypatch):
    pytest.importorskip("distributed")
    from types import SimpleNamespace

    from dmpmanifold import _dask_preload, _fingerprint

    _versions_but(monkeypatch, "numpy", "0.0.1")
    client_fingerprint = _fingerprint.package_fingerprint()  # a client with the same files, another NumPy
    monkeypatch.undo()
    plugin = _dask_preload.PreloadModules(modules=(), fingerprint=client_fingerprint)
    with pytest.raises(RuntimeError, match=_dask_preload.OTHER_CODE):
        plugin.setup(SimpleNamespace())
    _dask_preload.PreloadModules(modules=(), fingerprint=_fingerprint.package_fingerprint()).setup(SimpleNamespace())


def test_the_refusal_names_this_sides_library_versions(monkeypatch):
    distributed = pytest.importorskip("distributed")
    import re

    from dmpmanifold import _distributed, _fingerprint
    from dmpmanifold._distributed import SchedulerError, use_scheduler

    versions = _fingerprint.library_versions()
    monkeypatch.setattr(_distributed, "package_fingerprint", lambda: "0" * 64)  # the client's side only
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0") as c:
        with pytest.raises(SchedulerError) as err:
            with use_scheduler(c.scheduler_address, timeout_s=10):
                raise AssertionError("the run started")
    text = str(err.value)
    assert "runs other dmpmanifold code than this process" in text
    listed = ", ".join(f"{n} {v}" for n, v in versions.items())
    assert re.search(r"install the same version on every worker, beside the same numpy, scipy, mujoco, torch, "
                     r"scikit-learn, pandas as here \(" + re.escape(listed) + r"\)$", text), text


# ----------------------------------------------------------------------------- file task loading

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize("example", ["reach2d", "pour3d"])
def test_loading_a_task_file_builds_the_dmp_once(monkeypatch, example):
    # the only build is the check that the adapter's DMP can be fitted to the typical trajectory
    from dmpmanifold.core.file_task import load_task
    from dmpmanifold.dmp import dmp, tdmp

    builds = {"TDMP": 0, "DMP fit": 0}
    real_init, real_fit = tdmp.TDMP.__init__, dmp.DMP._fit

    def init(self, *a, **k):
        builds["TDMP"] += 1
        return real_init(self, *a, **k)

    def fit(self, *a, **k):
        builds["DMP fit"] += 1
        return real_fit(self, *a, **k)

    monkeypatch.setattr(tdmp.TDMP, "__init__", init)
    monkeypatch.setattr(dmp.DMP, "_fit", fit)
    load_task(EXAMPLES / example / "task.toml")
    assert builds == {"TDMP": 1, "DMP fit": 1}


# ----------------------------------------------------------------------------- CSV headers


@pytest.mark.parametrize("header, row, wording", [
    ("t_s,x_m,x_m", "1,3,4", "column x_m appears 2 times in the header (positions 2 and 3); name each column once"),
    ("t_s,x_m,", "1,3,5", "column 3 has values but no name in the header; name it (with its unit, as the other columns)"),
])
def test_both_csv_readers_refuse_a_header_flaw_in_the_same_words(tmp_path, header, row, wording):
    # a data set and a typical trajectory are the user's two kinds of CSV: the same flaw in
    # either gets the same sentence, led by what the file is
    from dmpmanifold.core import file_task
    from dmpmanifold.data import tables
    from dmpmanifold.errors import ValidationError

    f = tmp_path / "t.csv"
    f.write_text(f"{header}\n0,1,2\n{row}\n")
    with pytest.raises(ValidationError) as data_error:
        tables.read_table(f, ["x_m"])
    with pytest.raises(ValidationError) as typical_error:
        file_task.read_typical_csv(f)
    assert str(data_error.value) == f"{f}: {wording}"
    assert str(typical_error.value) == f"typical trajectory {f}: {wording}"


def test_both_csv_readers_drop_a_trailing_comma_column(tmp_path):
    from dmpmanifold.core import file_task
    from dmpmanifold.data import tables

    f = tmp_path / "t.csv"
    f.write_text("t_s,x_m,\n0,1,\n1,3,\n")
    data, _ = tables.read_table(f, ["x_m"])
    assert list(data.columns) == ["t_s", "x_m"]
    typical = file_task.read_typical_csv(f)
    assert typical.axes == ("x_m",) and typical.positions[:, 0].tolist() == [1.0, 3.0]


@pytest.mark.parametrize("strip, refused", [(False, False), (True, True)])
def test_the_header_helper_compares_stripped_names_only_when_asked(tmp_path, strip, refused):
    from dmpmanifold.data.tables import read_csv_as_written
    from dmpmanifold.errors import ValidationError

    f = tmp_path / "t.csv"
    f.write_text("t_s,x_m, x_m,\n0,1,2,\n1,3,4,\n")
    if refused:
        with pytest.raises(ValidationError, match=r"^src: column x_m appears 2 times in the header \(positions 2 and 3\)"):
            read_csv_as_written(f, "src", strip_names=strip)
    else:
        df = read_csv_as_written(f, "src", strip_names=strip)
        assert list(df.columns) == ["t_s", "x_m", " x_m"]  # the trailing comma's empty column dropped
