import os

os.environ.setdefault("MPLBACKEND", "Agg")

import pytest  # noqa: E402


@pytest.fixture(scope="session")
def lin_wave_trim():
    """The compensation pose (th2 = 0.3, s = 22) trimmed at the report's mean wave force."""
    import crane_lti as cl

    model = cl.CraneModel()
    return cl.linearize(model, cl.trim(model, fixed={"th2": 0.3, "s": 22.0}, u=[5e7, 5e7, 0, 0]))
