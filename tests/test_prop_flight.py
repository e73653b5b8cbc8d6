"""The throw's flight models: properties of the landing as a function of the release.

Mirror symmetry (y -> -y, beta -> -beta lands mirrored, exactly, for every model), continuity
in the release velocity, the drag flight tending to the ballistic one as the drag constant
goes to 0 (the difference linear in it), and the drag constant refused when it is no drag.
(Drag 0 equal to the ballistic flight, batch independence and the solve_ivp reference are
in tests/test_flight.py.)
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmpmanifold.errors import ValidationError
from dmpmanifold.tasks.throw.constants import GRAVITY_MPS2, LANDING_HEIGHT_M
from dmpmanifold.tasks.throw.flight import FLIGHT_MODELS, ballistic_landing, drag_landing, land, land_one

# a fixed order of examples: the same run on every machine
_SETTINGS = dict(max_examples=40, deadline=None, derandomize=True, database=None)

_xy = st.floats(-1.0, 1.0)
_z = st.floats(LANDING_HEIGHT_M, 2.0)
_v = st.floats(-5.0, 5.0)


@settings(**_SETTINGS)
@given(flight=st.sampled_from(FLIGHT_MODELS), x=_xy, y=_xy, z=_z, vx=_v, vy=_v, vz=_v,
       R=st.floats(0.4, 0.7), beta=st.floats(-1.5, 1.5))
def test_a_mirrored_release_lands_mirrored(flight, x, y, z, vx, vy, vz, R, beta):
    v1, p1 = land_one(flight, (x, y, z), (vx, vy, vz), R, beta, 0.7)
    v2, p2 = land_one(flight, (x, -y, z), (vx, -vy, vz), R, -beta, 0.7)
    assert v2 == (v1[0], -v1[1], v1[2])
    assert p2 == (p1[0], -p1[1], p1[2])
    if flight in ("ballistic", "drag"):  # the batched models too
        a = land(flight, np.array([[x, y, z]]), np.array([[vx, vy, vz]]))
        b = land(flight, np.array([[x, -y, z]]), np.array([[vx, -vy, vz]]))
        np.testing.assert_array_equal(b.position_m, a.position_m * [1, -1, 1])
        np.testing.assert_array_equal(b.time_s, a.time_s)


@settings(**_SETTINGS)
@given(flight=st.sampled_from(["ballistic", "drag"]), x=_xy, y=_xy, z=st.floats(LANDING_HEIGHT_M + 0.05, 2.0),
       vx=_v, vy=_v, vz=_v, dv=st.tuples(*[st.floats(-1e-6, 1e-6)] * 3))
def test_the_landing_is_continuous_in_the_release_velocity(flight, x, y, z, vx, vy, vz, dv):
    p = np.array([[x, y, z], [x, y, z]])
    v = np.array([[vx, vy, vz], [vx + dv[0], vy + dv[1], vz + dv[2]]])
    out = land(flight, p, v)
    # the flight time is at most ~2.5 s here: the landing moves < 5 s times the velocity change,
    # which a jump at an RK4 step boundary (each throw its own step count) would break
    moved = np.linalg.norm(out.position_m[1] - out.position_m[0])
    assert moved <= 5.0 * math.hypot(*dv) + 1e-12
    assert abs(out.time_s[1] - out.time_s[0]) <= 5.0 * math.hypot(*dv) + 1e-12


@settings(**_SETTINGS)
@given(x=_xy, y=_xy, z=_z, vx=_v, vy=_v, vz=_v, k=st.floats(1e-9, 1e-3))
def test_the_drag_flight_tends_to_the_ballistic_one_as_drag_vanishes(x, y, z, vx, vy, vz, k):
    p, v = np.array([[x, y, z]]), np.array([[vx, vy, vz]])
    vac, air = ballistic_landing(p, v), drag_landing(p, v, k_per_kg=k)
    t = float(vac.time_s[0])
    speed = math.sqrt(vx * vx + vy * vy + vz * vz) + GRAVITY_MPS2 * t  # the largest speed in flight
    # the drag acceleration is at most k speed^2: the landing moves O(k speed^2 t^2) (the time too)
    bound = 4.0 * k * speed**2 * (t * t + t) + 1e-12
    assert np.linalg.norm(air.position_m[0] - vac.position_m[0]) <= bound
    assert abs(air.time_s[0] - t) <= bound


@pytest.mark.parametrize("k", [math.nan, math.inf, -1.0, True, "0.1"])
def test_a_drag_constant_that_is_no_drag_is_refused_by_name(k):
    # NaN flew every throw on to max_time_s in 1e-6 s steps (minutes); -1 was "did not land"
    with pytest.raises(ValidationError, match=r"k_per_kg \[1/m\]"):
        drag_landing(np.array([[0.0, 0.0, LANDING_HEIGHT_M]]), np.array([[1.0, 0.0, -1.0]]), k_per_kg=k)
