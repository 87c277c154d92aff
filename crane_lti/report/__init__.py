"""``crane-lti reproduce``: results.json and report.md from computed results.

Not imported by ``import crane_lti``.
"""

from __future__ import annotations

from crane_lti.report import claims, control, results
from crane_lti.report.claims import *  # noqa: F403
from crane_lti.report.control import *  # noqa: F403
from crane_lti.report.results import *  # noqa: F403

__all__ = [
    *claims.__all__,
    *results.__all__,
    *control.__all__,
]
