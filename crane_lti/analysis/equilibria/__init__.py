"""Equilibria, trimming and calibration of the reduced model.

``box`` (the default search box and the coordinates' scales), ``selection``
(:class:`Equilibrium`, :func:`match_equilibrium`, :func:`nearest`), ``search``
(:func:`find_equilibria`, :func:`choose_operating_point`, :func:`calibrate_kw`),
``trimming`` (:func:`trim`; a module named ``trim`` would be shadowed here by the
function). The imports run one way: box < selection < search; trimming needs box only.
"""

from __future__ import annotations

from crane_lti.analysis.equilibria import box, search, selection, trimming
from crane_lti.analysis.equilibria.box import *  # noqa: F403
from crane_lti.analysis.equilibria.search import *  # noqa: F403
from crane_lti.analysis.equilibria.selection import *  # noqa: F403
from crane_lti.analysis.equilibria.trimming import *  # noqa: F403

__all__ = [*box.__all__, *selection.__all__, *search.__all__, *trimming.__all__]
