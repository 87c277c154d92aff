"""The values printed in the source report, which ``report.md`` compares with the run.

*Assignment 1, 4DM10 Multibody and Nonlinear Dynamics, Q2 2025, Group 17*; its errors are
in docs/errata.md.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["REPORT"]

#: Values as printed in the source report (see docs/errata.md).
REPORT: dict[str, Any] = {
    "kw": 32e6,
    "equilibria": [(-0.008309, -0.057657, -0.028829), (0.0, 0.0, np.pi / 2)],
    "M": 1e9 * np.array(
        [[0.0320, 0.0012, 0.0725], [0.0012, 9.7625, 0.0209], [0.0725, 0.0209, 3.8090]]
    ),
    "D": 1e10 * np.array([[0.0045, -0.0013, 0], [-0.0013, 1.0350, -0.0300], [0, -0.0300, 0.0300]]),
    "K": 1e10 * np.array([[0.0064, -0.0018, 0], [-0.0018, 1.2533, -0.0021], [0, -0.0021, 0.0042]]),
    "eigenvalues": [
        -0.7336 + 1.2465j, -0.7336 - 1.2465j, -0.5301 + 0.9995j, -0.5301 - 0.9995j,
        -0.0393 + 0.0972j, -0.0393 - 0.0972j,
    ],
    "frequencies": [0.1047, 1.1324, 1.4464],
    "frequencies_hz": [0.0167, 0.1802, 0.2302],
    "mode_shapes": [[0.013, 0.002, 1.000], [-0.768, -1.000, 0.025], [1.000, -0.002, -0.019]],
}
