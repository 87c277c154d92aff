"""Analysis of the models: operating points, linearization, modes, FRFs, structure,
inverse dynamics.

``equilibria`` (search, selection, trim), ``linearization`` (:func:`linearize`,
:class:`LinearModel`), ``derivatives`` (complex-step Jacobians), ``modal``
(eigenvalues, modes), ``frequency`` (FRFs, asymptotes, sensitivities), ``structure``
(DOF, actuation, minimal coordinates), ``inverse`` (wave forces from boat motion),
``workspace`` (trims, headroom, stability and structure over a grid of poses).
"""

from __future__ import annotations

from crane_lti.analysis import (
    derivatives,
    equilibria,
    frequency,
    inverse,
    linearization,
    modal,
    structure,
    workspace,
)
from crane_lti.analysis.derivatives import *  # noqa: F403
from crane_lti.analysis.equilibria import *  # noqa: F403
from crane_lti.analysis.frequency import *  # noqa: F403
from crane_lti.analysis.inverse import *  # noqa: F403
from crane_lti.analysis.linearization import *  # noqa: F403
from crane_lti.analysis.modal import *  # noqa: F403
from crane_lti.analysis.structure import *  # noqa: F403
from crane_lti.analysis.workspace import *  # noqa: F403

__all__ = [
    *derivatives.__all__,
    *equilibria.__all__,
    *linearization.__all__,
    *modal.__all__,
    *frequency.__all__,
    *structure.__all__,
    *inverse.__all__,
    *workspace.__all__,
]
