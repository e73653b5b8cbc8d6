import errno
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from filelock import FileLock

# MuJoCo fixes its GL backend at first import: headless rendering needs EGL chosen first.
os.environ.setdefault("MUJOCO_GL", "egl")

from dmpmanifold import cli, persistence  # noqa: E402 - after MUJOCO_GL is chosen
from dmpmanifold.errors import ValidationError  # noqa: E402


import numpy as np  # noqa: E402

from dmpmanifold.core import ParameterSpace, Task, Typical  # noqa: E402


class Reach1D(Task):
    """One task parameter (a reach's distance) from one meta parameter: the smallest task."""

    name = "reach-1d-test"
    meta_space = ParameterSpace({"goal_x_m": [0.2, 1.0]})
    task_space = ParameterSpace({"d_m": [0.2, 2.5]})
    typical = Typical(np.linspace(0.0, 1.0, 101), np.column_stack([np.linspace(0, 0.6, 101), np.zeros(101)]),
                      ("x_m", "y_m"))

    def landmarks(self, meta_si):
        return self.typical.start, np.array([meta_si[0], 0.0])

    def forward(self, meta_si):
        return np.array([2.0 * meta_si[0] + 0.1 * meta_si[0] ** 2])


@pytest.fixture(autouse=True)
def _no_worker_kill_in_process(monkeypatch):
    """An interrupted command run in-process (``main([...])``) must not do the console
    script's worker kill: it terminates the process's joblib pool and SIGKILLs its other
    children, which in a test worker are the test process's own pool and whatever else a test
    started. tests/test_interrupt.py records the call instead; the real kill is checked in a
    subprocess (tests/test_interrupt.py, tests/test_cli_bad_inputs.py)."""
    monkeypatch.setattr(cli, "_kill_workers", lambda: None)


class _FullFile:
    """A file whose writes fail as on a full disk (ENOSPC); it closes the real descriptor."""

    def __init__(self, fh):
        self._fh = fh

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._fh.close()

    def fileno(self):
        return self._fh.fileno()

    def write(self, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    def flush(self):
        pass


@pytest.fixture
def full_disk(monkeypatch):
    """Every file dmpmanifold writes (through dmpmanifold.persistence) hits ENOSPC."""
    real = persistence.os.fdopen
    monkeypatch.setattr(persistence.os, "fdopen", lambda fd, *a, **k: _FullFile(real(fd, *a, **k)))


@pytest.fixture
def read_only_fs(monkeypatch):
    """Creating any file or folder through dmpmanifold.persistence fails with EROFS (works as root)."""
    def refuse(*a, dir=None, **k):
        raise OSError(errno.EROFS, "Read-only file system", str(dir))

    monkeypatch.setattr(persistence.tempfile, "mkstemp", refuse)
    monkeypatch.setattr(persistence.tempfile, "mkdtemp", refuse)


def dmpmanifold_command() -> list[str]:
    """The installed ``dmpmanifold`` console script of this interpreter (as a user runs it)."""
    exe = Path(sys.executable).with_name("dmpmanifold")
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", "dmpmanifold"]


def load_benchmark(name: str):
    """The module of ``benchmarks/<name>.py``: tests take their independent references from the
    benchmarks that print what the tests bound, so both compute the same thing."""
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def assert_refused(make, message: str) -> None:
    """``make()`` raises a ValidationError whose text is exactly ``message``, on one line."""
    with pytest.raises(ValidationError) as exc:
        make()
    assert str(exc.value) == message
    assert "\n" not in str(exc.value)


def at_a_terminal() -> None:
    """``preexec_fn`` for a command a test interrupts: SIGINT and SIGTERM at their defaults, as
    for a command typed at a terminal. A suite started as a shell script's background job
    inherits SIGINT ignored, and the command rightly keeps an inherited ignore."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _once_per_run(tmp_path_factory, name: str, make) -> Path:
    """``make(folder)`` once for the whole test run; returns the folder.

    Under pytest-xdist each worker process has its own session, so a session fixture would
    be built once per worker: the first worker builds it in the run's shared temporary folder
    (behind a file lock) and the others wait for it and reuse it. Without xdist: a new folder.
    """
    if os.environ.get("PYTEST_XDIST_WORKER") is None:
        folder = tmp_path_factory.mktemp(name)
        make(folder)
        return folder
    shared = tmp_path_factory.getbasetemp().parent  # the same for every worker of this run
    folder, done = shared / name, shared / f"{name}.done"
    with FileLock(str(shared / f"{name}.lock")):
        if not done.exists():
            shutil.rmtree(folder, ignore_errors=True)
            folder.mkdir()
            make(folder)
            done.touch()
    return folder


@pytest.fixture(scope="session")
def quick_report(tmp_path_factory):
    """``dmpmanifold reproduce --quick --out report`` as the README has it: a subprocess in a
    fresh working folder with the relative output folder. Returns the report folder
    (shared by the tests that read a quick report, across xdist workers too; copy it before
    changing it). Runs under umask 022, so everything in it must be readable by others
    (0644 files, 0755 folders)."""
    def make(cwd: Path) -> None:
        proc = subprocess.run(
            dmpmanifold_command() + ["reproduce", "--quick", "--out", "report", "--no-progress"],
            cwd=cwd, capture_output=True, text=True, timeout=1200, preexec_fn=lambda: os.umask(0o022),
        )
        assert proc.returncode == 0, proc.stderr[-3000:]
        assert "report written to report/index.html" in proc.stdout

    return _once_per_run(tmp_path_factory, "readme", make) / "report"


@pytest.fixture(scope="session")
def fitted_throw_folder(tmp_path_factory):
    """A folder with ``train.csv`` (125 factorial ballistic throws) and ``model`` (the default
    kernel map fitted on it), both made through the CLI with relative paths. Shared: copy it
    (:func:`copy_fitted_throw_folder`) before writing into it."""
    from dmpmanifold.cli import main

    d = tmp_path_factory.mktemp("fitted")
    old = os.getcwd()
    os.chdir(d)
    try:
        assert main(["dataset", "--member", "single", "--design", "factorial", "--q", "5", "--out", "train.csv"]) == 0
        assert main(["fit", "--data", "train.csv", "--out", "model"]) == 0
    finally:
        os.chdir(old)
    return d


def copy_fitted_throw_folder(src: Path, dst: Path) -> Path:
    """``train.csv`` and ``model`` of :func:`fitted_throw_folder` copied into ``dst`` (returned)."""
    dst.mkdir(parents=True, exist_ok=True)
    shutil.copy2(src / "train.csv", dst / "train.csv")
    shutil.copytree(src / "model", dst / "model")
    return dst


@pytest.fixture
def folder(tmp_path, monkeypatch):
    """A temporary working folder: a command's relative --out lands here, as a user types it
    (a test module may define its own ``folder``, which then wins)."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def example_work_folder(example: Path, tmp_path: Path, monkeypatch) -> Path:
    """``tmp_path`` holding an example task's files (``examples/<name>``), made the working folder."""
    for name in ("task.toml", "typical.csv", "measured.csv", "test.csv"):
        shutil.copy(example / name, tmp_path / name)
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.fixture(scope="module")
def saved_calibration(tmp_path_factory):
    """A detect-landing calibration from noisy clicks (a floor rms well above round-off), saved
    as a file: what the calibration-file tests edit."""
    from dmpmanifold.tasks.throw.vision import Calibration, PinholeCamera, mat_marker_pixels

    cam = PinholeCamera.overhead()
    px, fl = mat_marker_pixels(cam)
    px = px + np.random.default_rng(0).normal(0.0, 0.5, px.shape)
    path = tmp_path_factory.mktemp("cal") / "cal.json"
    Calibration.from_points(px, fl, camera_matrix=cam.camera_matrix).save(path)
    return path
