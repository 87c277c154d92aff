"""summary.md of a validation run (crane_lti.validation.summary)."""

from __future__ import annotations

import json

import pytest

from crane_lti.validation.summary import fmt_value, md_table, validation_summary, write_summary


def _results():
    return {
        "scenario": {"name": "demo", "plant": {"model": "dependent"},
                     "operating_point": {"th2": 0.3, "s": 22.0},
                     "controller": {"recipe": "compensator", "Ts": 0.1, "delay": 1},
                     "waves": {"kind": "jonswap", "Hs": 2.0, "Tp": 10.0, "gamma": 3.3},
                     "sensors": {"names": ["y1"], "sigma": [0.01]},
                     "actuators": {"names": ["M", "F"], "limits": [2e8, 3e7]},
                     "duration": 120.0, "window": [60.0, 120.0], "runs": 2, "seed": 7},
        "units": {"rms_closed": "m", "attenuation_db": "dB", "peak_M": "N m", "peak_F": "N",
                  "saturated_fraction": "1", "stable": "bool"},
        "controller": {"kind": "LinearController", "Ts": 0.1, "states": 12,
                       "measured": ["y1"], "commands": ["M", "F"]},
        "n_runs": 2,
        "runs": [{"run": 0, "seed": 11, "rms_closed": 0.005, "attenuation_db": 43.1,
                  "peak_M": 8e7, "peak_F": 1.5e7, "stable": True},
                 {"run": 1, "seed": 12, "rms_closed": 0.004, "attenuation_db": 42.6,
                  "peak_M": 1e8, "peak_F": 3e7, "stable": True}],
        "aggregate": {k: {"mean": m, "min": lo, "max": hi} for k, m, lo, hi in (
            ("rms_closed", 0.0045, 0.004, 0.005), ("attenuation_db", 42.85, 42.6, 43.1),
            ("peak_M", 9e7, 8e7, 1e8), ("peak_F", 2.25e7, 1.5e7, 3e7),
            ("saturated_fraction", 0.01, 0.0, 0.02))},
        "loop": {"margins": {"channels": ["M", "F"], "gain_margin": [3.2, 1.8],
                             "phase_margin": [50.6, 41.0], "delay_margin": [0.35, 0.08],
                             "delay_margin_samples": [3.5, 0.8],
                             "loop_disk_margin": [0.6, 0.4], "disk_margin": 0.2855,
                             "disk_gain_margin_db": 2.5, "disk_phase_margin": 16.0,
                             "disk_frequency": 0.9},
                 "poles": [{"real": -0.835, "imag": 0.0, "magnitude": 0.835,
                            "damping": 0.057, "frequency": 31.4, "label": "actuator"}]},
        "flags": [{"what": "disk margin", "message": "alpha 0.2855 < 0.3"}],
        "failures": [{"run": 3, "seed": 99, "kind": "raised", "error_type": "ValueError",
                      "message": "boom"}],
        "not_aggregated": {"peak_F": "run 3: missing"},
        "figures": ["load_point.png", "inputs.png"],
    }


def test_summary_has_every_section_with_units():
    md = validation_summary(_results())
    for heading in ("# Validation summary: demo", "## Scenario", "## Controller",
                    "## Metrics", "## Saturation and stroke", "## Loop",
                    "## Warnings", "## Figures"):
        assert heading in md
    assert "| operating point | th2 = 0.3 rad, s = 22 m |" in md
    assert "jonswap, Hs = 2 m, Tp = 10 s, gamma = 3.3" in md
    assert ("| RMS \\|P - P_ref\\| (closed loop, P_ref the controller's target) | 0.0045 m | "
            "0.004 m | 0.005 m |") in md
    assert "| attenuation (reference / closed RMS) | 42.85 dB | 42.6 dB | 43.1 dB |" in md
    assert "| peak \\|F\\| applied | 2.25e+07 N | 3e+07 N | 100 % of the limit |" in md
    assert "| M | 3.2 | 50.6 deg | 0.35 s | 3.5 | 0.6 |" in md
    assert "alpha = 0.2855 (+-2.5 dB, +-16 deg)" in md
    assert "| -0.835 + 0j | 0.835 | 0.057 | 31.4 rad/s | actuator |" in md
    assert "- disk margin: alpha 0.2855 < 0.3" in md
    assert "- run 3 (seed 99) failed (raised): ValueError: boom" in md
    assert "- column peak_F not aggregated over every run: run 3: missing" in md
    assert "![load_point](load_point.png)" in md
    assert "| 1 | 12 | 0.004 | 42.6 | 1e+08 | 3e+07 | yes |" in md


def test_missing_sections_are_left_out_and_no_warnings_say_so():
    r = _results()
    for k in ("loop", "flags", "failures", "not_aggregated", "figures"):
        del r[k]
    md = validation_summary(r)
    assert "## Loop" not in md and "## Figures" not in md
    assert "## Warnings\n\nNone." in md


def test_write_summary_is_atomic_and_readable(tmp_path):
    path = write_summary(_results(), tmp_path)
    assert path.name == "summary.md" and path.read_text().startswith("# Validation summary")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.md"]
    json.dumps(_results())  # the input is what results.json holds: JSON-able


def test_formatting_helpers():
    assert fmt_value(None) == "-" and fmt_value(True) == "yes" and fmt_value(3, "1") == "3"
    assert fmt_value(float("inf"), "deg") == "inf deg" and fmt_value(0.123456, "m") == "0.1235 m"
    assert md_table(["a", "b"], [["x|y", "1"]]) == ["| a | b |", "|---|---|", "| x\\|y | 1 |"]
    with pytest.raises(ValueError, match="a row has 1 cells, the header 2"):
        md_table(["a", "b"], [["x"]])


def test_loop_report_of_a_scenario_flags_by_the_thresholds_given():
    from pathlib import Path

    from crane_lti.controllers.flags import Thresholds
    from crane_lti.validation.loop_report import MAX_POLES, loop_report
    from crane_lti.validation.runner import design_controller
    from crane_lti.validation.scenario_file import load_scenario

    sc = load_scenario(Path(__file__).resolve().parents[1] / "scenarios"
                       / "compensation_jonswap.toml")
    ctrl, lin = design_controller(sc)
    quiet = loop_report(sc, ctrl, lin)
    assert quiet["flags"] == [] and len(quiet["poles"]) == MAX_POLES
    dampings = [p["damping"] for p in quiet["poles"]]
    assert dampings == sorted(dampings)
    m = quiet["margins"]
    assert m["channels"] == ["M", "F"] and 0.3 < m["disk_margin"] < 1.0
    # stricter thresholds than the loop meets: each is flagged, by name and value
    strict = loop_report(sc, ctrl, lin, Thresholds(damping=0.2, disk_margin=0.9))
    whats = {f["what"] for f in strict["flags"]}
    assert len(whats) >= 2
    md = validation_summary({"loop": strict, "flags": strict["flags"]})
    assert md.count("\n- ") == len(strict["flags"])


def test_validate_records_the_wave_model_warning_and_the_design_flags(tmp_path):
    """A regular sea at 2 rad/s is beyond the hull model (1 rad/s): results.json and
    summary.md say so; the loop section and its flags come from the same run."""
    import warnings as _w

    from crane_lti.errors import HullModelValidityWarning
    from crane_lti.validation.run import validate
    from crane_lti.validation.scenario_file import parse_scenario

    sc = parse_scenario({"duration": 2.0, "runs": 1,
                         "controller": {"recipe": "dlqr"},
                         "waves": {"kind": "regular", "amplitude": 0.5, "omega": 2.0}})
    with _w.catch_warnings():
        _w.simplefilter("ignore", HullModelValidityWarning)  # the run's own warning
        res = validate(sc, tmp_path, workers=1, figures=False, progress=False)
    assert any(w.startswith("waves: ") and "1 rad/s" in w for w in res["warnings"])
    md = (tmp_path / "summary.md").read_text()
    assert "- waves: " in md and "## Loop (linear, at the operating point)" in md
    assert res["loop"]["margins"]["channels"] == ["M", "F"]
