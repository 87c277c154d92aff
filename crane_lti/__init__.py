"""crane_lti: control design and linear analysis of a floating telescopic crane.

The package face is every subpackage's ``__all__`` (itself built from its modules'
``__all__``), in the layer order of the architecture (``docs/architecture.md``):
``errors``, ``params`` -> ``models`` -> ``analysis`` -> ``controllers`` ->
``simulation`` -> ``validation`` -> ``cases``. ``crane_lti.report`` (``crane-lti
reproduce``), ``crane_lti.cases.compensation`` and ``crane_lti.plotting`` are imported on
demand.
"""

from __future__ import annotations

# first: points numba's cache at the user cache folder before any compiled function
# of the package is defined (crane_lti.cache)
from crane_lti import cache  # noqa: F401  isort: skip

from crane_lti import (
    analysis,
    cases,
    controllers,
    errors,
    models,
    params,
    simulation,
    uncertainty,
    validation,
)
from crane_lti.analysis import *  # noqa: F403
from crane_lti.cases import *  # noqa: F403
from crane_lti.controllers import *  # noqa: F403
from crane_lti.errors import *  # noqa: F403
from crane_lti.models import *  # noqa: F403
from crane_lti.params import *  # noqa: F403
from crane_lti.simulation import *  # noqa: F403
from crane_lti.uncertainty import *  # noqa: F403
from crane_lti.validation import *  # noqa: F403

__all__ = [*errors.__all__, *params.__all__, *uncertainty.__all__, *models.__all__,
           *analysis.__all__, *controllers.__all__, *simulation.__all__, *validation.__all__,
           *cases.__all__]
__version__ = "0.1.0"
