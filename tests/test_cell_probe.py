"""The robot cell and the engine at the edges of their parameters: failures are flagged throws, named."""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator
from contextlib import contextmanager

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from dmpmanifold.errors import ValidationError
from dmpmanifold.tasks.throw.cell.parameters import CellParameters
from dmpmanifold.tasks.throw.cell.sim import DEFAULT_MOUNT_TILT_DEG, simulate_cell_throws

TYPICAL = ([0.6], [0.0], [0.9])  # the box centre [m, rad, m]
# the stored tilt: no trial throws to set the holder for each parameter set
FIXED_TILT = CellParameters(mount_tilt_deg=DEFAULT_MOUNT_TILT_DEG)


@contextmanager
def _deadline(seconds: float) -> Iterator[None]:
    """Fail the test (rather than hang the suite) when the block runs longer than ``seconds``."""
    def expire(signum: int, frame: object) -> None:
        pytest.fail(f"no result within {seconds} s: the throw loops")

    old = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def test_a_ball_that_stays_in_the_cup_is_a_flagged_throw_not_a_hang():
    # an arm far too slow to fling the ball (rated speeds x 0.001): the ball stays seated; the
    # hold limit was skipped while it touched the cup, so the throw never ended
    params = FIXED_TILT.with_(speed_scale=1e-3)
    with _deadline(30.0):
        batch = simulate_cell_throws(*TYPICAL, params=params, camera=False, on_unreachable="nan")
    assert not batch.ok[0]
    assert "did not leave the cup" in batch.reason[0]


def test_an_unstable_simulation_is_named_not_an_attribute_error(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning to MUJOCO_LOG.TXT in the working folder
    # servo noise of 1 rad makes MuJoCo report a bad acceleration; reading the warning's
    # (non-existent) .time raised AttributeError out of the batch
    params = FIXED_TILT.with_(servo_noise_rad=1.0)
    batch = simulate_cell_throws(*TYPICAL, params=params, camera=False, on_unreachable="nan")
    assert not batch.ok[0]
    assert batch.reason[0].startswith("EngineError: MuJoCo reported a bad acceleration")
    assert "unstable" in batch.reason[0]


@pytest.mark.parametrize("delay_s", [1.0, 8.0])  # 8: milliseconds typed as seconds
def test_a_servo_delay_beyond_the_reference_is_refused(delay_s):
    # the reference runs ~1 s past the plan's end; a longer delay cut the delayed motion short
    # in the wording of every cell parameter's plausible range (tests/test_cell_units.py)
    with pytest.raises(ValidationError) as exc:
        CellParameters(servo_delay_s=delay_s)
    assert str(exc.value) == (f"CellParameters.servo_delay_s = {delay_s:g} s is outside its plausible range [0, 1) s; "
                              f"is it in ms? {delay_s:g} ms is {delay_s / 1000:g} s")
    assert CellParameters(servo_delay_s=0.5).servo_delay_s == 0.5


def test_a_larger_ball_lands_at_its_own_radius():
    # the cell's flight took the landing height at the engine's 26 mm: a 30 mm ball's first
    # contact was taken once it had sunk 4 mm into the floor (landing z = 0.026), and a 10 cm
    # ball never came down to it ("the ball did not land within max_flight_s")
    params = FIXED_TILT.with_(ball_radius_m=0.03).without_variation()
    batch = simulate_cell_throws(*TYPICAL, params=params, camera=False, on_unreachable="nan")
    assert batch.ok[0], batch.reason[0]
    res = batch.results[0]
    assert res.landing_position_m[2] == pytest.approx(0.03)
    assert res.rest_position_m[2] == pytest.approx(0.03, abs=1e-3)
