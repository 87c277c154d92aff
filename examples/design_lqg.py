"""Synthesis of the headline output-feedback controller of the compensation scenario.

Design: discrete LQG at 10 Hz on the linearization at the trim th2 = 0.3 rad, s = 22 m
with the report's waves at their mean force (Fw1 = Fw2 = 5e7 N); measured y1, th1,
th2, s (noise 1 cm, 3e-4 rad, 1e-4 rad, 1 mm); wave model: bias + 0.2 rad/s harmonic
on each wave force (the report's sin^2 forces), input-bias states on M and F, and by
default a 0.4 rad/s harmonic on the wave forces and on M, F (``--omegas 0.2 0.4``):
the second-order kinematics and dynamics of the nonlinear crane act at twice the wave
frequency; compensation weights (load point 1 cm against the actuator headroom at the
trim); regulator-equation feedforward.

Writes the controller file (linear ``C_P x`` regulation) and its exact variant (the load
point ``P(q_hat)`` of the kinematics in the loop and the model's nonlinear dynamics
cancelled on M, F: ``exact_output_controller(comp, dynamics=True)``), and prints the H2
prediction and the attenuation of the linear load point on the sampled linear plant
driven by the report's waves.

    python examples/design_lqg.py --out headline_lqg.json --out-exact headline_lqg_exact.json
"""

from __future__ import annotations

import argparse

import numpy as np

import crane_lti as cl
from crane_lti.controllers.compensator import (
    ACTUATOR_LIMITS,
    design_compensator,
    linear_loop,
    predicted_rms,
)
from crane_lti.controllers.disturbance import bias, combine, harmonics
from crane_lti.controllers.exact import exact_output_controller
from crane_lti.controllers.files import save_controller

NOISE = {"y1": 0.01, "th1": 3e-4, "th2": 1e-4, "s": 1e-3}


def report_waves(t: float) -> dict[str, float]:
    """The report's wave forces Fw1 = 1e8 sin^2(0.1 t + pi/4), Fw2 = 1e8 sin^2(0.1 t) [N]."""
    return {"Fw1": 1e8 * np.sin(0.1 * t + np.pi / 4) ** 2, "Fw2": 1e8 * np.sin(0.1 * t) ** 2}


def design(Ts: float = 0.1, omegas=(0.2, 0.4)):
    """The headline compensator and its linearization.

    ``omegas``: wave-force harmonics [rad/s]; those above 0.2 rad/s are put on M and F
    as well (second-order effects of the nonlinear crane enter everywhere).
    """
    model = cl.CraneModel()
    trim = cl.trim(model, fixed={"th2": 0.3, "s": 22.0}, u=[5e7, 5e7, 0.0, 0.0])
    lin = cl.linearize(model, trim)
    parts = [bias(("Fw1", "Fw2"), drift=1e5),
             harmonics(("Fw1", "Fw2"), tuple(omegas), drift=1e5),
             bias(("M", "F"), drift=(1e5, 1e4))]
    higher = tuple(w for w in omegas if w > 0.2)
    if higher:
        parts.append(harmonics(("M", "F"), higher, drift=(1e5, 1e4)))
    return design_compensator(lin, combine(*parts), Ts=Ts, noise=NOISE), lin


def attenuation(comp, lin, t_end: float = 600.0) -> dict[str, float]:
    """dB of the linear load point on the sampled linear plant (metrics over 300-600 s)."""
    ol = linear_loop(lin, None, t_end, report_waves)
    sel = ol.t >= 300.0
    rms_open = float(np.sqrt(np.mean(np.sum((ol.z[sel] - ol.z[sel].mean(0)) ** 2, axis=1))))
    res = linear_loop(lin, comp.controller, t_end, report_waves,
                      noise=[NOISE[m] for m in comp.measured], limits=ACTUATOR_LIMITS)
    rms_closed = res.rms(300.0, t_end)
    return {"rms_open": rms_open, "rms_closed": rms_closed,
            "attenuation_db": 20 * np.log10(rms_open / rms_closed),
            "peak_M": float(np.abs(res.u[:, 0]).max()), "peak_F": float(np.abs(res.u[:, 1]).max())}


def main(argv=None) -> dict:
    """Design, write the controller file, print the numbers; returns them."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="headline_lqg.json", help="controller file to write")
    ap.add_argument("--out-exact", default="headline_lqg_exact.json",
                    help="controller file of the variant with the exact load point and "
                         "dynamics")
    ap.add_argument("--Ts", type=float, default=0.1, help="sample period [s]")
    ap.add_argument("--omegas", type=float, nargs="+", default=[0.2, 0.4],
                    help="wave-force harmonics of the disturbance model [rad/s]")
    args = ap.parse_args(argv)
    comp, lin = design(args.Ts, tuple(args.omegas))
    path = save_controller(comp.controller, args.out, plant=lin)
    path_exact = save_controller(exact_output_controller(comp, dynamics=True), args.out_exact,
                                 plant=lin)
    pred = predicted_rms(comp)
    pred_noise = predicted_rms(comp, process=False)
    att = attenuation(comp, lin)
    print(f"wrote {path} and {path_exact}")
    print(f"states {len(comp.controller.state_names)}, max |z| regulator "
          f"{np.abs(comp.regulator.eigenvalues).max():.4f}, estimator "
          f"{np.abs(comp.kalman.eigenvalues).max():.4f}")
    print(f"H2 prediction RMS |P - P_ref|: {pred['norm'] * 1e3:.2f} mm "
          f"(measurement noise only: {pred_noise['norm'] * 1e3:.2f} mm)")
    print(f"linear plant, report's waves: RMS open {att['rms_open']:.3f} m, closed "
          f"{att['rms_closed'] * 1e3:.2f} mm, attenuation {att['attenuation_db']:.1f} dB, "
          f"peak M {att['peak_M']:.3e} N m, peak F {att['peak_F']:.3e} N")
    return {"path": str(path), "path_exact": str(path_exact), "predicted": pred,
            "predicted_noise": pred_noise, **att}


if __name__ == "__main__":
    main()
