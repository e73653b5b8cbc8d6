"""Regression tests of reported DMP defects, one section each."""

from __future__ import annotations

import collections
import dataclasses

import numpy as np
import pytest

import dmpmanifold as dm
from dmpmanifold.dmp import DMP, TDMP, minimum_jerk_arc
from dmpmanifold.dmp import quaternion as Q
from dmpmanifold.dmp.coupling import sphere_avoidance
from dmpmanifold.dmp.online import OnlineDMP, OnlineState, initial_state, online_parameters, online_step
from dmpmanifold.dmp.operator import build_rollout_operator, check_dt, rollout_operator, time_grid
from dmpmanifold.dmp.tdmp import _TYPICAL_ROLLOUTS_MAX
from dmpmanifold.errors import ValidationError

TAU = 1.0  # s: long enough to show a dropped last sample (any grid of more than one step does)


@pytest.fixture(scope="module")
def demo() -> tuple[np.ndarray, np.ndarray]:
    return minimum_jerk_arc(duration=TAU, dt=0.001)


@pytest.fixture(scope="module")
def dmp(demo) -> DMP:
    return DMP(3, 30).fit(*demo)


@pytest.fixture(scope="module")
def tdmp(demo) -> TDMP:
    return TDMP(*demo)


@pytest.fixture(scope="module")
def pose(demo) -> dm.PoseDMP:
    t, y = demo
    r = t / TAU
    rv = np.stack((0.8 * r, 0.3 * r**2, -0.6 * r), axis=1)  # (T, 3) rad
    return dm.PoseDMP(n_basis=30, tau=TAU).fit(t, y, Q.from_rotation_vector(rv))


# --------------------------------------------------------------------- 1. float32 time step

LOW_PRECISION = [np.float32(0.001), np.float16(0.001), np.array(0.001, dtype=np.float32)]


@pytest.mark.parametrize("dt", LOW_PRECISION, ids=["float32", "float16", "float32-0d-array"])
def test_check_dt_reads_a_low_precision_step_as_the_decimal_it_prints(dt):
    # np.float32(0.001) is 0.0010000000474974513: 4.7e-8 off, beyond the grid's 1e-9 tolerance
    x = check_dt(dt)
    assert type(x) is float and x == 0.001
    assert check_dt(np.float32(1 / 3)) == float(str(np.float32(1 / 3))) == 0.33333334


@pytest.mark.parametrize("value", [0.001, 0.1 + 0.2, 1 / 3, 2.0**-30, 1e300])
def test_check_dt_keeps_a_float64_step_bit_for_bit(value):
    for v in (value, np.float64(value), np.array(value), np.longdouble(value)):
        x = check_dt(v)
        assert type(x) is float and x.hex() == value.hex()


@pytest.mark.parametrize("bad", [np.float32("nan"), np.float32("inf"), np.float32(-0.001),
                                 np.float16(0.0), np.array([0.001], dtype=np.float32), True, "0.001"])
def test_check_dt_refuses_what_it_refused_naming_dt(bad):
    with pytest.raises(ValidationError, match="dt"):
        check_dt(bad)


def _same_rollout(a, b) -> None:
    np.testing.assert_array_equal(a.t, b.t)
    for name in ("position", "velocity", "acceleration", "orientation", "angular_velocity"):
        if getattr(a, name, None) is not None:
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


@pytest.mark.parametrize("dt32", [np.float32(0.001), np.float16(0.001)], ids=["float32", "float16"])
def test_low_precision_dt_gives_the_float_dt_motion_everywhere(dmp, tdmp, pose, dt32):
    # HEAD: 1000 samples ending at 0.999000024 s (float32) instead of 1001 ending at 1 s
    n = round(TAU / 0.001) + 1
    goal = np.array([0.5, -0.1, 0.4])
    x0 = tdmp.typical_start
    ref = dmp.rollout(dt=0.001)
    assert ref.n_steps == n and ref.t[-1] == TAU
    _same_rollout(dmp.rollout(dt=dt32), ref)
    _same_rollout(dmp.rollout(dt=dt32, fields=("position",), dtype=np.float32),
                  dmp.rollout(dt=0.001, fields=("position",), dtype=np.float32))
    np.testing.assert_array_equal(time_grid(dt32, TAU), time_grid(0.001, TAU))
    np.testing.assert_array_equal(dmp.rollout_operator(dt32).P_pos, dmp.rollout_operator(0.001).P_pos)
    args = (TAU, 150.0, 24.9, 1.0, dmp.centres, dmp.widths)
    np.testing.assert_array_equal(rollout_operator(dt32, *args).t, rollout_operator(0.001, *args).t)
    np.testing.assert_array_equal(build_rollout_operator(dt32, *args).P_pos, build_rollout_operator(0.001, *args).P_pos)
    # TDMP: every entry point
    _same_rollout(tdmp.typical_rollout(dt32), tdmp.typical_rollout(0.001))
    _same_rollout(tdmp.rollout(x0, goal, dt32), tdmp.rollout(x0, goal, 0.001))
    _same_rollout(tdmp.rollout_fast(x0, goal, dt32), tdmp.rollout_fast(x0, goal, 0.001))
    _same_rollout(tdmp.adapt(x0, goal, dt32)[2], tdmp.adapt(x0, goal, 0.001)[2])
    # orientation and pose: the grid and the integrator's step
    _same_rollout(pose.orientation_dmp.rollout(dt=dt32), pose.orientation_dmp.rollout(dt=0.001))
    _same_rollout(pose.rollout(dt=dt32), pose.rollout(dt=0.001))
    # online: run and step (HEAD's run ended at 1.0000000475 s, its step at 0.0010000000475 s)
    run32, run = OnlineDMP(dmp).run(dt32, until=TAU), OnlineDMP(dmp).run(0.001, until=TAU)
    _same_rollout(run32, run)
    o = OnlineDMP(dmp)
    assert o.step(dt32).t == 0.001
    p = online_parameters(dmp)
    s0 = initial_state(p, dmp.start_, dmp.goal_)
    np.testing.assert_array_equal(online_step(p, s0, dt32).position, online_step(p, s0, 0.001).position)
    # the demo generator takes a dt too
    for a, b in zip(minimum_jerk_arc(duration=TAU, dt=dt32), minimum_jerk_arc(duration=TAU, dt=0.001)):
        np.testing.assert_array_equal(a, b)


def test_float64_dt_rollout_is_unchanged(dmp):
    # a step that is not a short decimal: np.float64 and float give the same bits, as before
    dt = 1 / 1024 + 1e-17
    a, b = dmp.rollout(dt=dt), dmp.rollout(dt=np.float64(dt))
    _same_rollout(a, b)
    assert a.t[1] == dt


def test_a_low_precision_t_end_ends_the_grid_where_it_prints(dmp):
    # np.float32(0.7) is 0.699999988: the 0.1 s grid lost its last sample (0.6 s, not 0.7 s)
    t = time_grid(0.1, np.float32(0.7))
    assert t.shape == (8,) and t[-1] == pytest.approx(0.7, abs=1e-15)
    r = dmp.rollout(dt=0.001, t_end=np.float32(0.7))
    assert r.t.shape == (701,) and r.t[-1] == pytest.approx(0.7, abs=1e-12)
    np.testing.assert_array_equal(r.position, dmp.rollout(dt=0.001, t_end=0.7).position)
    with pytest.raises(ValidationError, match="t_end"):
        time_grid(0.1, np.float32(np.nan))


@pytest.mark.parametrize("tau32", [np.float32(0.7), np.float16(0.7), np.array(0.7, dtype=np.float32)],
                         ids=["float32", "float16", "0-d float32"])
def test_a_low_precision_tau_gives_the_float_tau_motion_everywhere(demo, dmp, tdmp, pose, tau32):
    # np.float32(0.7) is 0.699999988: the roll-out ended at 0.699 s, 700 samples, not 701
    ref = dmp.rollout(dt=0.001, tau=0.7)
    assert ref.n_steps == 701 and ref.t[-1] == pytest.approx(0.7, abs=1e-12)
    _same_rollout(dmp.rollout(dt=0.001, tau=tau32), ref)
    np.testing.assert_array_equal(dmp.rollout_operator(0.001, tau32).P_pos, dmp.rollout_operator(0.001, 0.7).P_pos)
    np.testing.assert_array_equal(dmp.phase(ref.t, tau32), dmp.phase(ref.t, 0.7))
    args = (150.0, 24.9, 1.0, dmp.centres, dmp.widths)
    np.testing.assert_array_equal(rollout_operator(0.001, tau32, *args).t, rollout_operator(0.001, 0.7, *args).t)
    # a DMP built or set with such a tau
    built = DMP(3, 30, tau=tau32).fit(*demo)
    assert built.tau == 0.7
    _same_rollout(built.rollout(dt=0.001), DMP(3, 30, tau=0.7).fit(*demo).rollout(dt=0.001))
    # TDMP, orientation and pose
    _same_rollout(tdmp.typical_rollout(0.001, tau32), tdmp.typical_rollout(0.001, 0.7))
    _same_rollout(pose.orientation_dmp.rollout(dt=0.001, tau=tau32), pose.orientation_dmp.rollout(dt=0.001, tau=0.7))
    _same_rollout(pose.rollout(dt=0.001, tau=tau32), pose.rollout(dt=0.001, tau=0.7))
    # online: the parameters hold the decimal
    assert online_parameters(dmp, tau=tau32).tau == 0.7
    _same_rollout(OnlineDMP(dmp, tau=tau32).run(0.001, until=0.7), OnlineDMP(dmp, tau=0.7).run(0.001, until=0.7))


# --------------------------------------------------------------------- 2. read-only online state

ARRAYS = [f.name for f in dataclasses.fields(OnlineState) if f.name not in ("t", "phase")]


def _assert_read_only(state: OnlineState) -> None:
    for name in ARRAYS:
        arr = getattr(state, name)
        assert not arr.flags.writeable, name
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 1.0


@pytest.mark.parametrize("integrator", ["exact", "euler"])
@pytest.mark.parametrize("alpha_g", [10.0, np.inf])
def test_online_states_are_read_only_and_writing_cannot_change_the_motion(dmp, integrator, alpha_g):
    # HEAD: the returned state *is* the DMP's state; state.position[:] = 0 moved the next step
    # 0.4 m, state.start[:] = 1 changed every later step
    kw = dict(integrator=integrator, alpha_g=alpha_g)
    touched, clean = OnlineDMP(dmp, **kw), OnlineDMP(dmp, **kw)
    goal = dmp.goal_ + 0.05
    kept = []  # every state returned, with copies of its arrays when it was returned
    for step in range(60):
        if step == 20:
            states = [touched.set_goal(goal)]
            clean.set_goal(goal)
        elif step == 40:
            coupling = sphere_avoidance(np.array([[0.3, 0.0, 0.3]]), np.array([0.05]), 0.02)
            states = [touched.set_couplings(coupling)]
            clean.set_couplings(coupling)
        else:
            states = []
        states += [touched.step(0.001), touched.state]
        clean.step(0.001)
        for st in states:
            _assert_read_only(st)
            kept.append((st, {name: getattr(st, name).copy() for name in ARRAYS}))
        np.testing.assert_array_equal(touched.state.position, clean.state.position)
        np.testing.assert_array_equal(touched.state.velocity, clean.state.velocity)
    # and no later step changed a state it had returned (a flag alone does not show that:
    # the stepper could write through an array of its own that the state shares)
    for st, copies in kept:
        for name, value in copies.items():
            np.testing.assert_array_equal(getattr(st, name), value, err_msg=name)
    _assert_read_only(touched.reset())


def test_a_coupling_cannot_write_into_the_state_it_is_given(dmp):
    def writes(state):
        state.position[0] += 1.0  # a careless coupling term
        return np.zeros(3)

    with pytest.raises(ValueError, match="read-only"):
        OnlineDMP(dmp, couplings=writes)


def test_a_constructed_state_holds_read_only_views_of_the_callers_arrays():
    arrays = [np.arange(3.0) + k for k in range(7)]
    st = OnlineState(0.0, 1.0, *arrays)
    _assert_read_only(st)
    for name, mine in zip(ARRAYS, arrays):
        assert np.shares_memory(getattr(st, name), mine)  # a view, not a copy
        assert mine.flags.writeable  # the caller's array keeps its flags
    # dataclasses.replace goes through the same constructor
    _assert_read_only(dataclasses.replace(st, goal=np.ones(3)))


# --------------------------------------------------------------------- 3. LRU typical roll-outs


def test_typical_rollout_cache_keeps_a_hot_entry_among_16_others(demo, monkeypatch):
    # HEAD dropped the oldest *made* entry: the hot key, made first, was rebuilt each round
    model = TDMP(*demo)
    built = collections.Counter()
    real = model.dmp.rollout

    def counting(*args, **kwargs):
        built[args[3]] += 1  # tau
        return real(*args, **kwargs)

    monkeypatch.setattr(model.dmp, "rollout", counting)
    others = [TAU + 0.01 * k for k in range(1, _TYPICAL_ROLLOUTS_MAX + 1)]  # 16 other taus
    hot = model.typical_rollout(0.001, TAU)
    for _ in range(3):
        for tau in others:
            assert model.typical_rollout(0.001, TAU) is hot
            model.typical_rollout(0.001, tau)
            assert len(model._typical_rollouts) <= _TYPICAL_ROLLOUTS_MAX
    assert built[TAU] == 1
    assert sum(built.values()) == 1 + 3 * len(others)  # the others cycle through the 15 free slots
    # the bound still holds and the least recently used goes: after 16 new keys the hot one is out
    for k in range(_TYPICAL_ROLLOUTS_MAX):
        model.typical_rollout(0.002, TAU + 1.0 + k)
    assert len(model._typical_rollouts) == _TYPICAL_ROLLOUTS_MAX
    model.typical_rollout(0.001, TAU)
    assert built[TAU] == 2
