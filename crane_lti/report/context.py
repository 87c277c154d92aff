"""What the Markdown sections of ``report.md`` share: the claims made so far, and why a
printed value may not be like for like with ours."""

from __future__ import annotations

from crane_lti.params import CraneParams
from crane_lti.report.claims import Claim

__all__ = ["ReportContext"]


class ReportContext:
    """The claims of a report run and the reasons its comparisons are not like for like.

    Parameters
    ----------
    params : CraneParams
        Parameters of the run.
    p2 : dict or None
        ``results["problem2"]`` (whether the operating point moved); None while Problem 2
        is not computed (a report of the sections before it: nothing moved).

    Attributes
    ----------
    overrides : dict
        The parameters that differ from the defaults.
    defaults : dict
        The default parameters.
    claims : list of Claim
        Every claim made so far, in the order of report.md.
    moved : bool
        The operating point is on another branch than the printed one.
    params_unlike : str
        The overridden parameters in words (empty if none).
    """

    def __init__(self, params: CraneParams, p2: dict | None) -> None:
        defaults = CraneParams().as_dict()
        self.overrides = {k: v for k, v in params.as_dict().items() if defaults.get(k) != v}
        self.defaults = defaults
        self.claims: list[Claim] = []
        self.moved = p2 is not None and bool(p2["operating_point"]["moved"])
        self.params_unlike = (
            "other parameters, " + ", ".join(f"{k} = {v:g}" for k, v in self.overrides.items())
            if self.overrides else ""
        )

    def unlike(self, at_operating_point: bool = False) -> str:
        """Why a comparison is not like for like (empty if it is).

        Parameters
        ----------
        at_operating_point : bool, optional
            The value is computed at the operating point (so a moved point counts).

        Returns
        -------
        str
        """
        reasons = [self.params_unlike] if self.params_unlike else []
        if at_operating_point and self.moved:
            reasons.append("another equilibrium branch")
        return "; ".join(reasons)

    def say(self, claim: Claim) -> str:
        """Keep ``claim`` and return its sentence.

        Parameters
        ----------
        claim : Claim
            The claim.

        Returns
        -------
        str
        """
        self.claims.append(claim)
        return claim.text

    def say_as(self, claim: Claim, text: str) -> str:
        """Keep ``claim`` with its sentence replaced by ``text`` and return ``text``.

        Parameters
        ----------
        claim : Claim
            The claim.
        text : str
            The sentence worded for it (a note added to ``claim.text``, for instance).

        Returns
        -------
        str
        """
        return self.say(Claim(**{**claim.as_dict(), "text": text}))
