"""A Ctrl-C (or SIGTERM) that Python swallows still stops the command.

Python raises ``KeyboardInterrupt`` wherever the main thread is; inside a ``__del__`` or a
garbage-collector callback the interpreter prints "Exception ignored" and goes on. These
tests make exactly that happen and check that the recorded signal ends the command with 130
(143), between two study units rather than after the whole study.
"""

import signal

import pytest

import dmpmanifold.cli as cli
import dmpmanifold.tasks.throw.study.steps as steps
from dmpmanifold import _interrupt
from dmpmanifold.cli import main

# the swallowed exception is the point: pytest's report of it is expected
pytestmark = pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")


@pytest.fixture
def kills(monkeypatch):
    """The CLI's worker kill, recorded instead of done: in-process, a real kill would take this
    test process's own joblib pool (and loky's resource tracker) with it, and a later test in
    the process would meet a relaunched tracker; tests/test_cli_bad_inputs.py checks the kill
    in a subprocess."""
    calls = []
    monkeypatch.setattr(cli, "_kill_workers", lambda: calls.append(True))
    return calls


class _SignalInDel:
    """Sends ``sig`` to this process from its ``__del__``: the handler's exception is ignored."""

    def __init__(self, sig: int) -> None:
        self.sig = sig

    def __del__(self) -> None:
        signal.raise_signal(self.sig)
        sum(range(10))  # bytecodes after the signal: the handler runs here, inside __del__


@pytest.mark.parametrize("sig,exc", [(signal.SIGINT, KeyboardInterrupt), (signal.SIGTERM, _interrupt.Terminated)])
def test_a_signal_swallowed_in_a_del_is_recorded_and_raised_again(sig, exc):
    restore = _interrupt.install()
    try:
        assert _interrupt.interrupted() is None
        _SignalInDel(sig)  # dropped at once: __del__ runs, its exception is swallowed
        assert _interrupt.interrupted() is exc
        with pytest.raises(exc):
            _interrupt.raise_if_interrupted()
    finally:
        restore()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert _interrupt.interrupted() is None  # forgotten: a later library call runs normally
    _interrupt.raise_if_interrupted()


@pytest.mark.parametrize("sig,status,word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")])
def test_reproduce_stops_after_the_unit_whose_interrupt_was_swallowed(tmp_path, monkeypatch, capsys, kills, sig, status,
                                                                     word):
    calls = []
    real = steps.unit_kernels

    def unit(*args, **kwargs):
        calls.append(args[1:])
        if len(calls) == 1:
            _SignalInDel(sig)
        return real(*args, **kwargs)

    monkeypatch.setattr(steps, "unit_kernels", unit)
    monkeypatch.chdir(tmp_path)
    code = main(["reproduce", "--quick", "--out", "r", "--jobs", "1", "--no-progress"])
    assert code == status
    assert capsys.readouterr().err.strip().endswith(f"dmpmanifold reproduce: {word}")
    assert len(calls) == 1, "the study went on after the interrupt"
    assert kills == [True]
    assert not (tmp_path / "r" / "index.html").exists()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    assert _interrupt.interrupted() is None


def test_a_mujoco_data_set_stops_after_the_throw_whose_interrupt_was_swallowed(tmp_path, monkeypatch, capsys, kills):
    import dmpmanifold.tasks.throw.engine.sim as sim

    calls = []
    real = sim._execute

    def execute(*args, **kwargs):
        calls.append(1)
        if len(calls) == 1:
            _SignalInDel(signal.SIGINT)
        return real(*args, **kwargs)

    monkeypatch.setattr(sim, "_execute", execute)
    monkeypatch.chdir(tmp_path)
    code = main(["dataset", "--member", "single", "--flight", "mujoco", "--design", "factorial", "--q", "2",
                 "--out", "d.csv", "--jobs", "1"])
    assert code == 130
    assert capsys.readouterr().err.strip().endswith("dmpmanifold dataset: interrupted")
    assert len(calls) == 1, "the data set went on after the interrupt"
    assert not (tmp_path / "d.csv").exists()
    assert kills == [True]
