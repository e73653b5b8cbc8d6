"""The one wording of a unit slip (``_validation.PlausibleRange`` / ``plausible_float``): properties.

A value is accepted exactly when it lies in its range, comes back unchanged, and a refusal
names the value, its unit and the range, and offers the other unit only when the value read
in it would have been accepted.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmpmanifold._validation import UNIT_SLIPS, PlausibleRange, plausible_float
from dmpmanifold.errors import ValidationError

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)


@st.composite
def ranges(draw) -> PlausibleRange:
    low = draw(st.floats(min_value=-1e3, max_value=1e3, allow_nan=False))
    high = low + draw(st.floats(min_value=1e-6, max_value=1e3, allow_nan=False))
    return PlausibleRange(low, high, draw(st.sampled_from(["", "s", "m", "kg", "deg"])),
                          low_open=draw(st.booleans()), high_open=draw(st.booleans()),
                          hint=draw(st.one_of(st.none(), st.sampled_from(sorted(UNIT_SLIPS)))))


@settings(max_examples=300, deadline=None)
@given(plausible=ranges(), x=finite)
def test_accepted_exactly_inside_and_unchanged(plausible, x):
    inside = (plausible.low < x if plausible.low_open else plausible.low <= x) and \
        (x < plausible.high if plausible.high_open else x <= plausible.high)
    assert plausible.contains(x) == inside
    if inside:
        assert plausible_float(x, "v", plausible) == x
        return
    with pytest.raises(ValidationError) as exc:
        plausible_float(x, "v", plausible)
    text = str(exc.value)
    unit = f" {plausible.unit}" if plausible.unit else ""
    assert text.startswith(f"v = {x:g}{unit} is outside its plausible range {plausible.text()}")
    assert "\n" not in text
    # the other unit is offered only where the value, read in it, would have been accepted
    offered = plausible.hint is not None and plausible.contains(x * UNIT_SLIPS[plausible.hint][2])
    assert ("; is it " in text) == offered


@settings(max_examples=100, deadline=None)
@given(plausible=ranges(), x=st.one_of(st.just(math.nan), st.just(math.inf), st.just("1.0"), st.just(True)))
def test_what_is_no_finite_real_number_is_refused_named(plausible, x):
    with pytest.raises(ValidationError, match=r"^v\b"):
        plausible_float(x, "v", plausible)


def test_the_ranges_text_marks_open_ends():
    assert PlausibleRange(0.0, 60.0, "s", low_open=True).text() == "(0, 60] s"
    assert PlausibleRange(0.0, 1.0, high_open=True).text() == "[0, 1)"
    with pytest.raises(ValueError, match="unknown unit hint"):
        PlausibleRange(0.0, 1.0, hint="furlong")
