"""rollout(tau=5000) meant as 5 s was refused for its size with only "use a coarser dt", which
would then have run a 5000 s motion: the refusal now says tau is likely in ms."""

import numpy as np
import pytest

from dmpmanifold.dmp.dmp import DMP
from dmpmanifold.errors import ValidationError


@pytest.fixture(scope="module")
def dmp():
    t = np.linspace(0.0, 1.0, 101)
    return DMP(2, n_basis=20).fit(t, np.column_stack([t, t**2]))


def test_a_tau_in_ms_is_refused_with_the_hint(dmp):
    with pytest.raises(ValidationError) as info:
        dmp.rollout(tau=5000)
    assert str(info.value).endswith("(use a coarser dt, a shorter t_end or fewer basis functions); tau = 5000 s is "
                                    "5000 times the demonstration's 1 s: is it in ms? 5000 ms is 5 s")


def test_a_large_tau_not_in_ms_and_the_usual_ones_are_as_before(dmp):
    # 1e5 ms would be 100 s, 100 times the demonstration: no such hint
    with pytest.raises(ValidationError) as info:
        dmp.rollout(tau=1e5, dt=0.01)
    assert "is it in ms" not in str(info.value)
    assert dmp.rollout(tau=2.0).t[-1] == pytest.approx(2.0)
    assert dmp.rollout(tau=300.0, dt=0.1).t[-1] == pytest.approx(300.0)  # legal, if slow: not refused
