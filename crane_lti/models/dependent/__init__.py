"""The crane in dependent coordinates: three free planar bodies and five constraints.

``kernels`` (the compiled per-state kernels: constraints, mass matrix, forces, the
14 x 14 system (1.104), the right-hand side the integrator calls, projection, the
reduced accelerations; numba) and ``model`` (:class:`DependentModel`, the batched
Python face, and the names of coordinates, constraints and multipliers). The face of
this package holds both; :mod:`crane_lti.models` shows only ``model``'s.
"""

from __future__ import annotations

from crane_lti.models.dependent import kernels, model
from crane_lti.models.dependent.kernels import *  # noqa: F403
from crane_lti.models.dependent.model import *  # noqa: F403

__all__ = [*model.__all__, *kernels.__all__]
