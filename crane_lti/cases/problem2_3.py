"""Problem 2.3 of the report: the wave forces that produce the measured boat motion.

The measured motion is :func:`crane_lti.cases.scenarios.measured_motion_2_3`; the
reconstruction is :func:`crane_lti.analysis.inverse.reconstruct_wave_forces`.
"""

from __future__ import annotations

import numpy as np

from crane_lti.analysis.inverse import MAX_SAMPLES, reconstruct_wave_forces
from crane_lti.cases.scenarios import measured_motion_2_3
from crane_lti.checks import as_float
from crane_lti.models.nonlinear import CraneModel
from crane_lti.params import CraneParams

__all__ = ["REPORT_2_3", "problem2_3_results"]

#: Values printed in the report's section 2.3 (table and theta_2 statistics).
REPORT_2_3: dict[str, dict[str, float]] = {
    "Fw1": {"mean": 5.34e7, "amplitude": 4.62e7, "period": 31.41, "frequency": 0.200},
    "Fw2": {"mean": 4.99e7, "amplitude": 5.71e7, "period": 31.41, "frequency": 0.200},
    "th2": {"mean": -0.05768, "amplitude": 0.04703, "final": -0.00687},
}


def problem2_3_results(
    params: CraneParams | None = None, dt: float = 0.01, every: float = 1.0
) -> dict:
    """Section 2.3 reproduced: wave forces for the measured motion, s locked at s0.

    ``th2(0) = -0.0623`` rad, ``th2'(0) = -0.0011`` rad/s, ``M = 0``, t in [0, 300] s,
    motion :func:`crane_lti.cases.scenarios.measured_motion_2_3`.

    Parameters
    ----------
    params : CraneParams, optional
        Parameters (default: :class:`CraneParams` defaults); the rod is locked at
        ``params.s0``.
    dt : float, optional
        Time step [s] of the grid on which the statistics are computed (default 0.01),
        in [300 / MAX_SAMPLES, 300] (at most :data:`MAX_SAMPLES` samples).
    every : float, optional
        Spacing [s] of the returned time series (default 1); a multiple of ``dt``.

    Returns
    -------
    dict
        JSON-able: ``table`` (for Fw1, Fw2: mean, amplitude, period, frequency; for th2:
        mean, amplitude, final; each ``{"ours": ..., "report": ...}``), ``series``
        (``t, y1, th1, th2, Fw1, Fw2`` every ``every`` seconds), ``setup`` and
        ``solver``.
    """
    params = CraneParams() if params is None else params
    dt = as_float(dt, "dt", low=300.0 / MAX_SAMPLES, high=300.0)
    every = as_float(every, "every", low=dt, high=300.0)
    steps = round(300.0 / dt)
    stride = round(every / dt)
    if not np.isclose(steps * dt, 300.0) or not np.isclose(stride * dt, every) or stride < 1:
        raise ValueError(f"dt = {dt} must divide 300 s and every = {every} must be a "
                         "multiple of dt")
    t = np.linspace(0.0, 300.0, steps + 1)
    model = CraneModel(params, lock_s=params.s0)
    th2_0, th2d_0 = -0.0623, -0.0011
    res = reconstruct_wave_forces(model, measured_motion_2_3(), t, [th2_0], [th2d_0])
    stats = res.summary()
    table = {
        sig: {key: {"ours": stats[sig][key], "report": printed}
              for key, printed in REPORT_2_3[sig].items()}
        for sig in REPORT_2_3
    }
    sel = slice(None, None, stride)
    series = {
        "t": res.t[sel],
        "y1": res.coordinate("y1")[sel],
        "th1": res.coordinate("th1")[sel],
        "th2": res.coordinate("th2")[sel],
        "Fw1": res.Fw1[sel],
        "Fw2": res.Fw2[sel],
    }
    return {
        "setup": {
            "motion": "y1 = 1.55 + 1.16 sin(0.2 t - pi/4), th1 = -0.06 + 0.09 sin(0.2 t + pi/6)",
            "th2_0": th2_0, "th2_dot_0": th2d_0, "M": 0.0, "s_locked": params.s0,
            "t_end": 300.0, "dt_statistics": dt,
            "definitions": "mean: time average over [0, 300] s; amplitude: half peak-to-"
                           "peak; period: mean spacing of upward zero crossings of the "
                           "mean-removed signal; final: value at t = 300 s",
            "params": params.as_dict(),
        },
        "table": table,
        "series": {k: [float(v) for v in arr] for k, arr in series.items()},
        "solver": res.solver,
    }
