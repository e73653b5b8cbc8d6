"""An interrupted study ends its progress line, so the command's one line stands on its own."""

from __future__ import annotations

import pytest


def _unit(k: int) -> dict:
    if k == 2:
        raise KeyboardInterrupt  # Ctrl-C while the second unit runs
    return {"k": k}


def test_an_interrupted_step_ends_its_progress_line(tmp_path, capsys):
    from dmpmanifold.study.cache import StepCache
    from dmpmanifold.study.units import run_units

    cache = StepCache(tmp_path / "cache")
    # the traceback held, as the CLI's except clause holds it while it prints its line
    with pytest.raises(KeyboardInterrupt) as info:
        run_units(cache, "s", {(1,): "a", (2,): "b"}, _unit, (), 1, "2/4 number of kernels", True)
    err = capsys.readouterr().err
    # the bar was left mid-line: 'dmpmanifold reproduce: interrupted' was printed after it on the
    # same line ('... 1/2 [00:00<00:00, ...]dmpmanifold reproduce: interrupted'), the bar redrawn below
    assert err.endswith("\n")
    assert "1/2" in err.rsplit("\r", 1)[-1]  # its last state: the unit that finished
    assert cache.misses == 1  # the finished unit is kept for the rerun
    assert info.type is KeyboardInterrupt
