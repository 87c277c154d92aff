"""The shared scalar checks name the argument and the accepted range."""

import math

import numpy as np
import pytest

from crane_lti.checks import as_bool, as_float, as_int, check_span


def test_as_float():
    assert as_float(2, "x", low=0, low_open=True) == 2.0
    assert as_float(math.inf, "max_step", low=0, low_open=True, allow_inf=True) == math.inf
    with pytest.raises(TypeError, match="x must be a real number, got True"):
        as_float(True, "x")
    with pytest.raises(TypeError, match="x must be a real number"):
        as_float("1", "x")
    with pytest.raises(ValueError, match=r"rtol must be > 0, got -1"):
        as_float(-1, "rtol", low=0, low_open=True)
    with pytest.raises(ValueError, match=r"tol must be >= 0 and <= 1, got 2"):
        as_float(2, "tol", low=0, high=1)
    with pytest.raises(ValueError, match="finite"):
        as_float(np.nan, "x")
    with pytest.raises(ValueError, match="finite"):
        as_float(math.inf, "x", low=0)


def test_as_int_bool_span():
    assert as_int(np.int64(3), "n", low=1) == 3
    with pytest.raises(TypeError, match="n must be an integer, got 2.5"):
        as_int(2.5, "n")
    with pytest.raises(TypeError, match="integer"):
        as_int(True, "n")
    with pytest.raises(ValueError, match=r"n_starts must be >= 1 and <= 100, got 0"):
        as_int(0, "n_starts", low=1, high=100)
    assert as_bool(np.bool_(True), "flag") is True
    with pytest.raises(TypeError, match="flag must be True or False, got 1"):
        as_bool(1, "flag")
    assert check_span((0, 2)) == (0.0, 2.0)
    with pytest.raises(ValueError, match="t1 > t0"):
        check_span((2, 1))
    with pytest.raises(ValueError, match=r"t_span must be \(t0, t1\)"):
        check_span(3)
