"""Tolerances for comparing numbers that the BLAS kernel computes (shared by the tests).

OpenBLAS picks its kernels per CPU (``OPENBLAS_CORETYPE``), and a matrix-vector
product of a C-ordered and of an F-ordered copy of the same matrix sums in another
order. Two controllers with bit-identical matrices (a design and its file round trip,
whose loaded arrays are C-ordered where the design's may be F-ordered or strided)
therefore run apart in the last bits on some machines (1e-16 .. 5e-14 relative seen),
while repeating a run of one object is exact (the same arrays, the same kernel).
"""

from __future__ import annotations

import numpy as np

__all__ = ["RUN_RTOL", "assert_same_commands"]

#: Two runs of one controller through different objects agree to this fraction of
#: each command's largest magnitude over the run. Measured on the suite's controllers
#: (compensator, dlqr, exact-output with and without dynamics, MPC, 20-40 samples):
#: a relative perturbation of 1e-16 of the measurements moves a run by at most 5e3
#: times that, 5e-13 of a command's scale (the gains cancel, the estimator recursion
#: accumulates), so
#: a last-bit difference in each of the ~100 roundings of a run gives at most about
#: 5e3 * 100 * 1.1e-16 = 6e-11. 1e-9 leaves a factor 15 over that bound (2e4 over the
#: largest difference seen, 5.4e-14) and still fails on a real change: the compensator's
#: matrices stored in single precision (6e-8 relative) move its run by 1.3e-7.
RUN_RTOL: float = 1e-9

RUN_WHY = ("rtol {rtol:g} of each command's largest magnitude: the same design through "
           "another object (file round trip, other array layout) sums in another order; "
           "the run's sensitivity to a 1e-16 relative input change is <= 5e3, so the "
           "last-bit differences give < 6e-11")


def assert_same_commands(actual, desired, *, rtol: float = RUN_RTOL, what: str = "") -> None:
    """Assert two command sequences agree to ``rtol`` of each command's scale.

    Parameters
    ----------
    actual, desired : array_like, shape (n_samples, n_commands)
        The two runs (``desired`` gives the scale: each column's largest magnitude).
    rtol : float, optional
        Tolerance relative to each command's scale (default :data:`RUN_RTOL`).
    what : str, optional
        What is compared, for the message.
    """
    a = np.atleast_2d(np.asarray(actual, dtype=float))
    d = np.atleast_2d(np.asarray(desired, dtype=float))
    assert a.shape == d.shape, f"{what}: shapes {a.shape} and {d.shape}"
    scale = np.abs(d).max(axis=0)
    assert np.all(scale > 0), f"{what}: a command is zero over the whole run: {scale}"
    worst = float((np.abs(a - d) / scale).max())
    assert worst <= rtol, (f"{what}: runs differ by {worst:.3g} of a command's scale > "
                           + RUN_WHY.format(rtol=rtol))
