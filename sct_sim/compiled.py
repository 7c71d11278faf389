"""The decorator that compiles the control tick's small-array arithmetic (docs/design.md §3.10).

A control tick asks the cylinder about one point a few times (project it, then its place for
the orientation and the progress) and assembles the IK's small QP. In plain Python each
cylinder question costs tens of microseconds of interpreter work on 3-vectors, more than a
physics step; compiled with numba it is about a microsecond, and a block of points is the same
function in a compiled loop.

``cache=True`` keeps the machine code beside the using module (or in numba's user cache when that
folder is read-only), so a new process loads it instead of compiling; ``nogil=True`` lets the
session's threads run beside a query; ``error_model="numpy"`` makes a float division by zero
give inf instead of a raised exception (the callers never divide by zero: every divisor is a norm
checked against a floor first).
"""

from __future__ import annotations

from numba import njit

compiled = njit(cache=True, nogil=True, error_model="numpy")
