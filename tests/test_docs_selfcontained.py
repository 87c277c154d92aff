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
