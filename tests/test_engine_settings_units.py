"""Unit slips in the engine's throw settings (timestep_s, settle_s, max_flight_s, release_jitter_s): refused, named.

``timestep_s=1`` (ms typed as s) was refused in the contact's words ("contact.solref time
constant must be >= 2 timestep_s = 2 s"); ``settle_s=1000`` or ``release_jitter_s=5`` ran.
"""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from conftest import assert_refused


# ----------------------------------------------------------------------------- the engine's settings

@pytest.mark.parametrize("kwargs, message", [
    (dict(timestep_s=1), "timestep_s = 1 s is outside its plausible range [1e-05, 0.01] s; is it in ms? 1 ms is 0.001 s"),
    (dict(settle_s=1000), "settle_s = 1000 s is outside its plausible range (0, 60] s; is it in ms? 1000 ms is 1 s"),
    (dict(release_jitter_s=5), "release_jitter_s = 5 s is outside its plausible range [0, 0.1] s; "
                               "is it in ms? 5 ms is 0.005 s"),
    (dict(timestep_s=1e-7), "timestep_s = 1e-07 s is outside its plausible range [1e-05, 0.01] s"),
], ids=["timestep-ms", "settle-ms", "jitter-ms", "timestep-tiny"])
def test_engine_settings_in_ms_are_refused_before_any_throw(monkeypatch, kwargs, message):
    # timestep_s=1 was refused as "contact.solref time constant must be >= 2 timestep_s = 2 s"
    from dmpmanifold.tasks.throw.engine import sim

    def no_engine(*args, **kw):
        raise AssertionError("the engine was built before the settings were checked")

    monkeypatch.setattr(sim, "_engine", no_engine)
    monkeypatch.setattr(sim, "_run_chunk", no_engine)
    assert_refused(lambda: sim.simulate_engine_throw(0.6, 0.0, 0.9, **kwargs), message)
    assert_refused(lambda: sim.simulate_engine_throws([0.6], [0.0], [0.9], **kwargs), message)
    if "timestep_s" in kwargs:
        monkeypatch.setattr(sim, "_import_mujoco", no_engine)
        assert_refused(lambda: sim.EngineThrow(**kwargs), message)


def test_the_cell_checks_settle_s_and_max_flight_s_as_the_engine(monkeypatch):
    from dmpmanifold.tasks.throw.cell import sim

    def no_throw(*args, **kw):
        raise AssertionError("a throw ran before the settings were checked")

    monkeypatch.setattr(sim, "_run_chunk", no_throw)
    monkeypatch.setattr(sim, "_execute", no_throw)
    message = "settle_s = 1000 s is outside its plausible range (0, 60] s; is it in ms? 1000 ms is 1 s"
    assert_refused(lambda: sim.simulate_cell_throws([0.6], [0.0], [0.9], settle_s=1000), message)
    assert_refused(lambda: sim.simulate_cell_throw(0.6, 0.0, 0.9, settle_s=1000), message)
    from dmpmanifold.tasks.throw.engine.sim import check_max_flight_s

    assert_refused(lambda: check_max_flight_s(3000),
             "max_flight_s = 3000 s is outside its plausible range (0, 60] s; is it in ms? 3000 ms is 3 s")


@pytest.mark.parametrize("make", ["hp6_mjcf", "hp6_cell_mjcf", "strike_cell_mjcf", "MujocoStrikeCell"])
def test_every_cell_builder_names_a_timestep_in_ms(make):
    # the throw's engine checked it since 14b8354; its MJCF builders, the shared cell builder
    # and the strike cell only required > 0 (and <= 0.01 s: "timestep_s must be <= 0.01")
    from dmpmanifold.robots import hp6_mjcf
    from dmpmanifold.tasks.strike import cell as strike_cell
    from dmpmanifold.tasks.throw.engine import mjcf

    build = {
        "hp6_mjcf": lambda: mjcf.hp6_mjcf(timestep_s=2),
        "hp6_cell_mjcf": lambda: hp6_mjcf.hp6_cell_mjcf(timestep_s=2),
        "strike_cell_mjcf": lambda: strike_cell.strike_cell_mjcf(timestep_s=2),
        "MujocoStrikeCell": lambda: strike_cell.MujocoStrikeCell(timestep_s=2),
    }[make]
    assert_refused(build, "timestep_s = 2 s is outside its plausible range [1e-05, 0.01] s; is it in ms? 2 ms is 0.002 s")
