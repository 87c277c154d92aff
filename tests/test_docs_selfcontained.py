"""A clone stands alone: no tracked file refers to files outside the repository, and
the numbers quoted in docs/ are those the code computes."""

import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _tracked() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [ROOT / p for p in out.splitlines() if (ROOT / p).is_file()]


def test_no_reference_outside_the_repository():
    needle = "../" + "shared"
    hits = []
    for path in _tracked():
        try:
            text = path.read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue
        if needle in text:
            hits.append(str(path.relative_to(ROOT)))
    assert not hits, f"files referring to {needle}: {hits}"


def test_docs_exist_and_are_linked_from_the_readme():
    readme = (ROOT / "README.md").read_text()
    for doc in ("docs/errata.md", "docs/parameters.md", "docs/validation.md",
                "docs/results.md"):
        assert (ROOT / doc).is_file(), doc
        assert doc in readme, doc
    assert len(readme.splitlines()) < 250


def test_parameter_table_in_docs_matches_the_defaults():
    from crane_lti import CraneParams

    text = (ROOT / "docs" / "parameters.md").read_text()
    for name, value in CraneParams().as_dict().items():
        assert f"| `{name}` | {value:g} |" in text, name


@pytest.mark.slow
def test_numbers_quoted_in_the_errata_are_computed():
    """docs/errata.md quotes a few of our numbers; they are what the code computes."""
    import numpy as np

    from crane_lti.report.results import problem2_results

    text = (ROOT / "docs" / "errata.md").read_text()
    p2, obj = problem2_results(wave_dt=0.1)
    assert "about 1.45 rad/s" in text
    assert round(max(p2["undamped_frequencies"]), 2) == 1.45
    assert "about 1.9e3 N m" in text and round(p2["residual_at_printed_point"], -2) == 1900
    assert "1.25336e10" in text and f"{obj['linear'].K[1, 1]:.6g}" == "1.25336e+10"
    assert "-0.0393 +/- 0.0971i" in text
    slow = min(obj["eig"].eigenvalues, key=abs)
    assert (round(slow.real, 4), round(abs(slow.imag), 4)) == (-0.0393, 0.0971)
    assert "near -29 dB/decade" in text
    assert abs(p2["frf"]["fitted_slopes_db_per_decade"][0] + 29) < 1.0
    assert "eight in the stated ranges, two of them stable" in text
    assert len(p2["equilibria"]) == 8 and sum(e["stable"] for e in p2["equilibria"]) == 2
    assert "rank of d[h; z]/dq is 8 < 9" in text
    assert np.isfinite(p2["kw"])
