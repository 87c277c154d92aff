"""The units of the entries of results.json (``units`` of ``crane-lti reproduce``).

The control section adds :data:`crane_lti.cases.compensation.CONTROL_UNITS` when it runs.
"""

from __future__ import annotations

__all__ = ["UNITS"]

#: Units of the entries of results.json, by dotted path (``*`` for every list item or
#: key). Entries not listed are dimensionless (counts, flags, names, ratios).
UNITS: dict[str, str] = {
    "params": "SI (see docs/parameters.md: kg, kg m^2, m, N/m, N s/m, N m s/rad, m/s^2)",
    "wall_time_s": "s",
    "problem1.initial_state": "m, rad, rad, m, m/s, rad/s, rad/s, m/s",
    "problem1.t_final": "s",
    "animation.wall_time_s": "s",
    "animation.speed": "simulated s per s",
    "animation.fps": "1/s",
    "problem1.seed_scenario.t": "s",
    "problem1.seed_scenario.y1": "m",
    "problem1.seed_scenario.th1": "rad",
    "problem1.seed_scenario.th2": "rad",
    "problem1.seed_scenario.s": "m",
    "problem1.seed_scenario.xP": "m",
    "problem1.seed_scenario.yP": "m",
    "problem1.seed_scenario.lambda": "N, N, N, N m, N (lambda_x1, lambda_Ax, lambda_Ay, "
                                     "lambda_th, lambda_n)",
    "problem1.seed_scenario.h_norm_max": "m (h4 in rad)",
    "problem1.seed_scenario.wall_time_s": "s",
    "problem1.stabilization.*.max_abs_h": "m (h4 in rad)",
    "problem1.stabilization.*.max_abs_hdot": "m/s (h4 in rad/s)",
    "problem1.stabilization.*.wall_time_s": "s",
    "problem2.kw": "N/m",
    "problem2.equilibria.*.y1": "m",
    "problem2.equilibria.*.th1": "rad",
    "problem2.equilibria.*.th2": "rad",
    "problem2.equilibria.*.residual": "N, N m (norm of the static force)",
    "problem2.operating_point.q": "m, rad, rad",
    "problem2.linearization.q0": "m, rad, rad",
    "problem2.linearization.M": "kg, kg m, kg m^2 (rows/columns y1, th1, th2)",
    "problem2.linearization.D": "N s/m, N s, N m s/rad",
    "problem2.linearization.K": "N/m, N, N m/rad",
    "problem2.linearization.S": "m/m = 1, rad (generalized force per N m of M)",
    "problem2.eigenvalues": "1/s ([re, im] pairs)",
    "problem2.natural_frequencies": "rad/s",
    "problem2.undamped_frequencies": "rad/s",
    "problem2.mode_shapes": "m, rad, rad (normalized to max |.| = 1)",
    "problem2.frf.w": "rad/s",
    "problem2.frf.abs_undamped": "m/(N m)",
    "problem2.frf.abs_damped": "m/(N m)",
    "problem2.frf.slopes_db_per_decade": "dB/decade",
    "problem2.frf.fitted_slopes_db_per_decade": "dB/decade",
    "problem2.frf.static_gain": "m/(N m)",
    "problem2.residual_at_printed_point": "N, N m",
    "problem2.frequency_sensitivities.omega": "rad/s",
    "problem2.frequency_sensitivities.absolute": "rad/s per unit of the parameter",
    "problem2.wave_forces_2_3.table.Fw1": "N (period s, frequency rad/s)",
    "problem2.wave_forces_2_3.table.Fw2": "N (period s, frequency rad/s)",
    "problem2.wave_forces_2_3.table.th2": "rad",
    "problem2.free_s.equilibria.*.s": "m",
    "problem2.free_s.eigenvalues": "1/s ([re, im] pairs)",
}
