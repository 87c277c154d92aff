"""The models of the crane: geometry, the reduced model, waves, the dependent model.

``geometry`` (points, Jacobians), ``nonlinear`` (:class:`CraneModel`, the reduced
model), ``waves`` (seas and hull wave forces), ``hull_validity`` (the hull model's
frequency limit), ``dependent`` (the 9-coordinate model with multipliers:
``dependent.model`` is on this face, its numba ``dependent.kernels`` are not).
"""

from __future__ import annotations

from crane_lti.models import dependent, geometry, hull_validity, nonlinear, waves
from crane_lti.models.dependent.model import *  # noqa: F403
from crane_lti.models.geometry import *  # noqa: F403
from crane_lti.models.hull_validity import *  # noqa: F403
from crane_lti.models.nonlinear import *  # noqa: F403
from crane_lti.models.waves import *  # noqa: F403

__all__ = [
    *geometry.__all__,
    *nonlinear.__all__,
    *waves.__all__,
    *hull_validity.__all__,
    *dependent.model.__all__,
]
