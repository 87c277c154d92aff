"""The operating-point rule under every parameter at 1/3 and 3 times its default.

For the s-locked Problem 2 model (target: the printed first equilibrium) and the
free-s model trimmed at th2 = 0.3, s = 22 (target: that pose, inputs from
:func:`trim`), :func:`choose_operating_point` either returns a stable equilibrium on
the target's branch, or one off it with a warning (``moved``); each outcome is stated
below and checked against an independent eigenvalue computation.
"""

import warnings
from pathlib import Path

import numpy as np
import pytest

import crane_lti as cl
from crane_lti.errors import OperatingPointError, OperatingPointWarning

DOC = Path(__file__).resolve().parents[1] / "docs" / "bad_input.md"
BEGIN, END = "<!-- sweep: begin -->", "<!-- sweep: end -->"
PRINTED = (-0.008309, -0.057657, -0.028829)
POSE = {"th2": 0.3, "s": 22.0}
BASE = cl.CraneParams()
#: Expected outcome (Problem 2, trim pose): "on" the target's branch, or "moved" off it
#: (the near-level branch no longer exists, or the trimmed pose is unstable).
EXPECTED = {
    ("kw", 1 / 3): ("on", "on"), ("kw", 3): ("on", "moved"),
    ("m1", 1 / 3): ("on", "on"), ("m1", 3): ("on", "on"),
    ("m2", 1 / 3): ("moved", "on"), ("m2", 3): ("moved", "moved"),
    ("m3", 1 / 3): ("moved", "on"), ("m3", 3): ("moved", "moved"),
    ("mL", 1 / 3): ("moved", "on"), ("mL", 3): ("moved", "moved"),
    ("k1", 1 / 3): ("moved", "moved"), ("k1", 3): ("moved", "on"),
    ("k2", 1 / 3): ("on", "moved"), ("k2", 3): ("on", "on"),
    ("d", 1 / 3): ("on", "on"), ("d", 3): ("on", "on"),
    ("dt", 1 / 3): ("on", "on"), ("dt", 3): ("on", "on"),
    ("dw", 1 / 3): ("on", "on"), ("dw", 3): ("on", "on"),
}


def _check(model, target, u, expected: str):
    eqs = cl.find_equilibria(model, u, n_starts=128)
    assert eqs.complete
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", OperatingPointWarning)
        op = cl.choose_operating_point(model, target, u=u, on_far="warn", equilibria=eqs)
    warned = [w for w in caught if issubclass(w.category, OperatingPointWarning)]
    assert op.moved == (expected == "moved") == bool(warned)
    # independent check: eigenvalues of a fresh linearization, residual of the statics
    lin = cl.linearize(model, op.q, u)
    assert np.linalg.eigvals(lin.A).real.max() < 0
    assert op.equilibrium.residual < 1e-6 * model.params.g * model.params.total_mass
    # no stable equilibrium is nearer the target than the chosen one
    stable = [e for e in eqs if e.stable]
    dist = [cl.match_equilibrium([e], target, on_far="ignore").distance for e in stable]
    assert op.distance == pytest.approx(min(dist), abs=1e-12)
    if expected == "on":
        assert all(abs(op.deviation[c]) <= op.tol[c] for c in op.deviation)
    with pytest.raises(OperatingPointError) if expected == "moved" else _no_error():
        cl.choose_operating_point(model, target, u=u, equilibria=eqs)
    return op


class _no_error:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


@pytest.mark.parametrize(("name", "factor"), list(EXPECTED), ids=[
    f"{n}x{f:.3g}" for n, f in EXPECTED])
@pytest.mark.slow
def test_operating_point_rule_under_parameter_changes(name, factor):
    p = BASE.replace(**{name: getattr(BASE, name) * factor})
    p2, trimmed = EXPECTED[name, factor]
    _check(cl.CraneModel(p, lock_s=p.s0), PRINTED, None, p2)
    model = cl.CraneModel(p)
    r = cl.trim(model, fixed=POSE)
    _check(model, POSE, r.u, trimmed)


def render_table() -> str:
    """The Markdown table of ``EXPECTED`` (docs/bad_input.md, between the markers)."""
    rows = ["| parameter | factor | Problem 2 (printed pose) | trim th2 = 0.3, s = 22 |",
            "|---|---|---|---|"]
    for (name, factor), (p2, trimmed) in EXPECTED.items():
        rows.append(f"| {name} | {'1/3' if factor < 1 else '3'} | {p2} | {trimmed} |")
    return "\n".join(rows)


def test_docs_table_matches_the_expectations():
    text = DOC.read_text()
    body = text[text.index(BEGIN) + len(BEGIN):text.index(END)].strip()
    assert body == render_table(), "run python tests/test_operating_point_sweep.py"


if __name__ == "__main__":
    text = DOC.read_text()
    start, stop = text.index(BEGIN) + len(BEGIN), text.index(END)
    DOC.write_text(text[:start] + "\n" + render_table() + "\n" + text[stop:])
    print(f"wrote {DOC}")
