"""A study interrupted (or out of disk) while it writes its report leaves no half-written file,
and a report folder reused by another run holds no stale output of the earlier one."""

from __future__ import annotations

import io
import os
from pathlib import Path

import pytest
from matplotlib.figure import Figure

from test_task_study_probe import TINY, _run


def _interrupted_savefig(monkeypatch) -> None:
    """``Figure.savefig`` that writes half of the real PNG to its target, then is interrupted
    (a Ctrl-C arriving mid-write)."""
    real = Figure.savefig

    def savefig(self, fname, *args, **kwargs):
        buf = io.BytesIO()
        real(self, buf, *args, **{**kwargs, "format": "png"})
        half = buf.getvalue()[: len(buf.getvalue()) // 2]
        if hasattr(fname, "write"):
            fname.write(half)
        else:
            Path(fname).write_bytes(half)
        raise KeyboardInterrupt

    monkeypatch.setattr(Figure, "savefig", savefig)


def _throw_typical_figure(path: Path) -> None:
    from dmpmanifold.tasks.throw.study import figures, steps

    figures.plot_typical_throw(steps.typical_throw_data(), path)


@pytest.fixture(scope="module")
def task_results(tmp_path_factory):
    return _run(TINY, tmp_path_factory.mktemp("tiny") / "r")


@pytest.mark.parametrize("which", ["throw", "task"])
def test_an_interrupted_figure_write_keeps_the_previous_figure(which, tmp_path, monkeypatch, request):
    from dmpmanifold.study.task_report import plot_task_kernels

    path = tmp_path / "fig.png"
    old = b"\x89PNG the previous run's figure"
    path.write_bytes(old)
    if which == "throw":
        draw = _throw_typical_figure
    else:
        results = request.getfixturevalue("task_results")  # its run draws with the real savefig
        draw = lambda p: plot_task_kernels(results, p)  # noqa: E731
    _interrupted_savefig(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        draw(path)
    assert path.read_bytes() == old  # not the truncated half of the new one
    assert sorted(os.listdir(tmp_path)) == ["fig.png"]  # and no temporary file left beside it


def test_a_full_disk_while_drawing_names_the_figure(tmp_path, monkeypatch):
    import errno

    from dmpmanifold import persistence

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(persistence.os, "fsync", full)
    path = tmp_path / "typical_throw.png"
    with pytest.raises(OSError) as info:
        _throw_typical_figure(path)
    assert info.value.filename is not None and Path(info.value.filename).name == "typical_throw.png"
    assert os.listdir(tmp_path) == []


def test_a_reused_report_folder_keeps_no_other_runs_figures_or_analyses(tmp_path):
    """A task study in a folder a throw study (or another task's) wrote: that run's Table I and
    typical-throw figures and its complexity/<flight> analyses went stale beside the new report."""
    import shutil

    out = tmp_path / "r"
    res = _run(TINY, out)
    mine = out / res["complexity"]["files"]["summary"]
    own = mine.parent.name
    for stale in ("ballistic", "attenuated"):  # an earlier throw study's analyses
        shutil.copytree(mine.parent, out / "complexity" / stale)
    for fig in ("table1.png", "typical_throw.png"):
        shutil.copy(out / "fig7_kernels.png", out / fig)
    (out / "complexity" / "notes").mkdir()  # not an analysis: the user's, kept
    (out / "complexity" / "notes" / "n.txt").write_text("mine")
    (out / "sketch.png").write_bytes(b"\x89PNG not a study figure")
    res = _run(TINY, out)
    assert sorted(p.name for p in (out / "complexity").iterdir()) == sorted([own, "notes"])
    assert not (out / "table1.png").exists() and not (out / "typical_throw.png").exists()
    assert (out / "fig7_kernels.png").is_file() and (out / "fig8_sizes.png").is_file()
    assert (out / "sketch.png").is_file() and (out / "complexity" / "notes" / "n.txt").read_text() == "mine"
    assert (out / res["complexity"]["files"]["summary"]).is_file()


def test_stale_outputs_are_only_the_studys_own(tmp_path):
    from dmpmanifold.study.report_folder import remove_stale_outputs

    (tmp_path / "table1.png").write_text("my own table, not a PNG")  # a study figure's name, not one
    (tmp_path / "fig7_kernels.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    (tmp_path / "fig8_sizes.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    assert remove_stale_outputs(tmp_path, ["fig7_kernels.png"], ["ballistic"]) == ["fig8_sizes.png"]
    assert sorted(os.listdir(tmp_path)) == ["fig7_kernels.png", "table1.png"]
