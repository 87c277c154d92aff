"""The report's cases: the load cases of sections 1.7 and 2.3, Problem 2.3, and the
compensation headline (:mod:`crane_lti.cases.compensation`, its runs and results, and
:mod:`crane_lti.cases.compensation_cases`, its typed scenarios and designs, and
:mod:`crane_lti.cases.robust_study`, the designs over the uncertainty set; imported on
demand: they run the validation engine).
"""

from __future__ import annotations

from crane_lti.cases import problem2_3, scenarios
from crane_lti.cases.problem2_3 import *  # noqa: F403
from crane_lti.cases.scenarios import *  # noqa: F403

__all__ = [
    *scenarios.__all__,
    *problem2_3.__all__,
]
