"""The figures of ``crane-lti validate`` (crane_lti.plotting.validation): what they show."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from crane_lti.plotting.validation import plot_commands, plot_load_point  # noqa: E402


def _series():
    t = np.linspace(0.0, 100.0, 1001)
    ref = np.array([30.0, 12.0])
    return {
        "t": t, "P_ref": ref,
        "xP_open": ref[0] + 1.5 * np.sin(0.6 * t), "yP_open": ref[1] + 0.8 * np.sin(0.6 * t),
        "xP": ref[0] + 2e-3 * np.sin(0.6 * t + 0.3), "yP": ref[1] - 1e-3 * np.cos(0.6 * t),
    }


def test_the_closed_loop_residual_has_its_own_panel_in_mm_scaled_to_it():
    s = _series()
    fig = plot_load_point(s, window=(50.0, 100.0))
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels == ["xP - xP_ref\nopen loop [m]", "xP - xP_ref\nclosed loop [mm]",
                      "yP - yP_ref\nopen loop [m]", "yP - yP_ref\nclosed loop [mm]"]
    for k, name in enumerate(("xP", "yP")):
        residual_mm = 1e3 * (s[name] - s["P_ref"][k])
        lo, hi = fig.axes[2 * k + 1].get_ylim()
        # the axis spans the closed-loop residual and is scaled to it (not to the open loop)
        assert lo <= residual_mm.min() and hi >= residual_mm.max()
        assert hi - lo < 1.5 * (residual_mm.max() - residual_mm.min())
        open_m = s[f"{name}_open"] - s["P_ref"][k]
        lo, hi = fig.axes[2 * k].get_ylim()
        assert lo <= open_m.min() and hi >= open_m.max()
    plt.close(fig)


def test_commands_show_their_limits():
    t = np.linspace(0.0, 10.0, 101)
    s = {"t": t, "commands": {"M": 3e8 * np.sin(t)}, "applied": {"M": 2e8 * np.sin(t)},
         "limits": {"M": 2e8}, "u_trim": {"M": 1e7}}
    fig = plot_commands(s)
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
    assert "limit +/-2e+08" in lines and fig.axes[0].get_ylabel() == "M [N m]"
    assert np.allclose(lines["limit +/-2e+08"].get_ydata(), 2e8)
    plt.close(fig)
