"""Size limits of the motion core, checked before anything is allocated.

A typo such as ``dt = 1e-12`` or ``n_basis = 10**9`` would otherwise ask for terabytes and
end in a MemoryError (or minutes of swapping). The limits live in this light module so that
modules which only validate configurations (:class:`~dmpmanifold.tasks.throw.throw.ThrowConfig`)
need not import the numerics; :mod:`dmpmanifold.dmp.basis` and
:mod:`dmpmanifold.dmp.operator` re-export them.

Building a roll-out operator holds about a dozen float64 arrays of (fine samples) x
(2 + n_basis) at once, ~100 bytes per entry; the paper's throw (5 s at 1 kHz, 30 basis
functions) has 160,032 entries.
"""

from __future__ import annotations

#: most basis functions per dimension (the paper uses 30).
MAX_BASIS_FUNCTIONS: int = 10_000
#: most samples of one roll-out grid, after oversampling (10 million: 2.8 h at 1 kHz).
MAX_ROLLOUT_SAMPLES: int = 10_000_000
#: most entries, fine samples x (2 + n_basis), of an operator or a fit's design matrix:
#: ~1 GB of temporaries while building, a 240 MB operator.
MAX_OPERATOR_ENTRIES: int = 10_000_000
#: most values (3 quantities x batch x dims x samples) one roll-out call returns: 800 MB.
MAX_ROLLOUT_VALUES: int = 100_000_000

#: largest |position| [m], |speed| [m/s], |time| [s] or meta parameter the physical models
#: (kinematics, flights, strikes) accept: far beyond any arm's reach (the HP6 reaches
#: ~1.4 m), and small enough that their squares and products stay finite in float64 (a value
#: of 1e300 used to come back as NaN with a handful of RuntimeWarnings).
MAX_PHYSICAL_MAGNITUDE: float = 1e6
