"""The judged sentences of the control section: each a :class:`Statement` made from the
values at its ``source`` in ``results["control"]``.

Every sentence that judges a number (a target met or missed, a count of stable cases, a
comparison of two designs) is a :class:`Statement`, and results.json keeps the
statements, so a test can re-check each one. No physics here.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass

from crane_lti.report.claims import fixed, fmt, fmt_db

__all__ = ["MPC_SLACK_DB", "TARGETS", "Statement", "judge", "statements"]

#: Targets of issue 9 [dB]: (required, aim).
TARGETS: dict[str, tuple[float, float]] = {
    "report_waves": (40.0, 50.0), "jonswap": (30.0, 35.0),
    # issue 18, over the uncertainty set with one sample of delay: (required, aim)
    "robust_mean": (35.0, 40.0), "robust_min": (25.0, 30.0), "robust_report_min": (45.0, 50.0)}
#: MPC may be worse than the clipped linear design by at most this [dB].
MPC_SLACK_DB = 0.5


@dataclass(frozen=True)
class Statement:
    """A judged sentence of the control section.

    Attributes
    ----------
    key : str
        Identifier.
    source : str
        Dotted path of the judged value in ``results["control"]``.
    value : float or None
        The value.
    bound : float
        The bound it is judged against.
    relation : str
        ``">="``, ``"<="`` or ``"<"``.
    met : bool
        ``value relation bound``.
    text : str
        The sentence.
    """

    key: str
    source: str
    value: float | None
    bound: float
    relation: str
    met: bool
    text: str

    def as_dict(self) -> dict:
        """JSON-able dictionary."""
        return asdict(self)


RELATIONS: dict[str, Callable[[float, float], bool]] = {
    ">=": lambda a, b: a >= b, "<=": lambda a, b: a <= b, "<": lambda a, b: a < b}


def judge(value, relation: str, bound: float) -> bool:
    """``value relation bound``; False for a missing value.

    Parameters
    ----------
    value : float or None
        The value.
    relation : str
        One of :data:`RELATIONS`.
    bound : float
        The bound.

    Returns
    -------
    bool
    """
    return value is not None and bool(RELATIONS[relation](float(value), float(bound)))


def _get(control: Mapping, path: str):
    v = control
    for part in path.split("."):
        v = v[int(part)] if isinstance(v, list) else v[part]
    return v


def _target(control, key, source, target, what) -> list[Statement]:
    need, aim = TARGETS[target]
    v = _get(control, source)
    out = []
    for k, b, word in ((f"{key} target", need, "target"), (f"{key} aim", aim, "aim")):
        met = judge(v, ">=", b)
        out.append(Statement(k, source, v, b, ">=", met,
                             f"{what}: {fmt_db(v)}, {'meets' if met else 'misses'} the "
                             f"{fmt(b, 3)} dB {word}."))
    return out


def _robust(control: Mapping) -> list[Statement]:
    """The targets of the designs over the uncertainty set (if computed)."""
    if "robust" not in control:
        return []
    r, rr = control["robust"], control["robust_report_waves"]
    st = _target(control, "robust mean", "robust.attenuation_db_mean", "robust_mean",
                 f"JONSWAP over the uncertainty set, mean over {r['runs']} runs")
    st += _target(control, "robust min", "robust.attenuation_db_min", "robust_min",
                  "JONSWAP over the uncertainty set, the worst run")
    st += _target(control, "robust report min", "robust_report_waves.attenuation_db_min",
                  "robust_report_min", "Report's waves over the uncertainty set, the worst run")
    for key, res, label in (("robust", r, "JONSWAP"),
                            ("robust_report_waves", rr, "Report's waves")):
        ok = res["stable_runs"] >= res["runs"]
        st.append(Statement(f"{key} stable", f"{key}.stable_runs", res["stable_runs"],
                            res["runs"], ">=", ok, f"{label} over the uncertainty set: "
                            f"{res['stable_runs']} of {res['runs']} runs stable."))
        dm = res["extra_delay_samples_min"]
        ok = judge(dm, ">=", 1)
        st.append(Statement(f"{key} delay margin", f"{key}.extra_delay_samples_min", dm, 1,
                            ">=", ok, f"{label} over the uncertainty set: the linearized loop "
                            f"{'stays' if ok else 'does NOT stay'} stable with one more "
                            f"sample of delay at every vertex ({dm} extra at the worst)."))
    return st


def statements(control: Mapping) -> list[Statement]:
    """The judged sentences of the control section.

    Parameters
    ----------
    control : mapping
        ``results["control"]`` (from :func:`crane_lti.cases.compensation.control_results`).

    Returns
    -------
    list of Statement
    """
    if "trim_infeasible" in control:
        return []
    st: list[Statement] = []
    st += _target(control, "report waves exact", "seed_compensation.attenuation_db",
                  "report_waves",
                  "Report's waves, exact load point P(q_hat) and dynamics in the loop")
    st += _target(control, "report waves linear", "seed_compensation_linear.attenuation_db",
                  "report_waves", "Report's waves, linear C_P x in the loop")
    st += _target(control, "jonswap mean", "irregular_waves.attenuation_db_mean", "jonswap",
                  f"JONSWAP, mean over {control['irregular_waves']['runs']} realizations")
    for src in ("seed_compensation", "seed_compensation_linear", "jonswap_compensation"):
        st.append(Statement(f"{src} stable", f"{src}.growth_ratio",
                            _get(control, f"{src}.growth_ratio"), 1.5, "<=",
                            bool(control[src]["stable"]),
                            f"{src}: {'stable' if control[src]['stable'] else 'NOT stable'} "
                            f"(growth ratio {fixed(control[src]['growth_ratio'], 3)}, "
                            f"max |z| {fixed(control[src]['max_abs_z'], 5)})."))
    iw = control["irregular_waves"]
    st.append(Statement("irregular stable", "irregular_waves.stable_runs", iw["stable_runs"],
                        iw["runs"], ">=", iw["stable_runs"] >= iw["runs"],
                        f"{iw['stable_runs']} of {iw['runs']} irregular-sea realizations "
                        "are stable by the rule (growth ratio <= 1.5, every |z| < 1)."))
    st.append(Statement("irregular stable relative", "irregular_waves.stable_runs_relative",
                        iw["stable_runs_relative"], iw["runs"], ">=",
                        iw["stable_runs_relative"] >= iw["runs"],
                        f"{iw['stable_runs_relative']} of {iw['runs']} are stable when the "
                        "growth ratio is judged against the open loop's on the same waves "
                        "(closed <= 1.5 max(1, open): the sea itself grows in some "
                        "windows)."))
    st += _robust(control)
    rob = control["robustness"]
    n_ok = sum(bool(r["stable"]) for r in rob)
    st.append(Statement("robustness stable", "robustness", n_ok, len(rob), ">=",
                        n_ok >= len(rob), f"{n_ok} of {len(rob)} robustness cases are stable."))
    mp = control["mpc"]
    for i, lim in enumerate(mp["limits_M"]):
        a, b = mp["attenuation_db_mpc"][i], mp["attenuation_db_linear"][i]
        ok0 = judge(a, ">=", 0.0)
        st.append(Statement(f"mpc {lim:g} >= 0 dB", f"mpc.attenuation_db_mpc.{i}", a, 0.0,
                            ">=", ok0, f"|M| <= {fmt(lim, 3)} N m: MPC {fmt_db(a)}, "
                            f"{'at least' if ok0 else 'below'} 0 dB."))
        short = None if a is None or b is None else b - a
        ok = judge(short, "<=", MPC_SLACK_DB)
        st.append(Statement(f"mpc {lim:g} vs clipped", f"mpc.attenuation_db_mpc.{i}", short,
                            MPC_SLACK_DB, "<=", ok,
                            f"|M| <= {fmt(lim, 3)} N m: MPC {fmt_db(a)} against the clipped "
                            f"linear design {fmt_db(b)}: "
                            + ("within" if ok else "NOT within")
                            + f" {MPC_SLACK_DB:g} dB of it or better."))
    return st
