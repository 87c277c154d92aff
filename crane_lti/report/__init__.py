"""``crane-lti reproduce``: results.json and report.md from computed results.

One job per module: :mod:`~crane_lti.report.results` computes the results of Problems 1
and 2, :mod:`~crane_lti.report.figures` draws them, the ``markdown_*`` modules word each
section of report.md from them (:mod:`~crane_lti.report.claims` and
:mod:`~crane_lti.report.control_statements` make the judged sentences), and
:mod:`~crane_lti.report.run` puts them together (:func:`reproduce`).

Not imported by ``import crane_lti``.
"""

from __future__ import annotations

from crane_lti.report import (
    claims,
    context,
    control_statements,
    figures,
    markdown_control,
    markdown_problem1,
    markdown_problem2,
    markdown_summary,
    printed,
    results,
    run,
    units,
)
from crane_lti.report.claims import *  # noqa: F403
from crane_lti.report.context import *  # noqa: F403
from crane_lti.report.control_statements import *  # noqa: F403
from crane_lti.report.figures import *  # noqa: F403
from crane_lti.report.markdown_control import *  # noqa: F403
from crane_lti.report.markdown_problem1 import *  # noqa: F403
from crane_lti.report.markdown_problem2 import *  # noqa: F403
from crane_lti.report.markdown_summary import *  # noqa: F403
from crane_lti.report.printed import *  # noqa: F403
from crane_lti.report.results import *  # noqa: F403
from crane_lti.report.run import *  # noqa: F403
from crane_lti.report.units import *  # noqa: F403

__all__ = [
    *claims.__all__,
    *printed.__all__,
    *units.__all__,
    *context.__all__,
    *results.__all__,
    *control_statements.__all__,
    *figures.__all__,
    *markdown_summary.__all__,
    *markdown_problem1.__all__,
    *markdown_problem2.__all__,
    *markdown_control.__all__,
    *run.__all__,
]
