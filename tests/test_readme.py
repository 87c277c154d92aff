"""The README's Python examples run as written."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
GUIDE = README.parent / "docs" / "guide.md"
BLOCKS = [(doc.name, i, block) for doc in (README, GUIDE)
          for i, block in enumerate(re.findall(r"```python\n(.*?)```", doc.read_text(),
                                               flags=re.S))]


@pytest.mark.slow
@pytest.mark.parametrize("name,index,block", BLOCKS, ids=[f"{n}-{i}" for n, i, _ in BLOCKS])
def test_readme_python_block_runs(name, index, block, monkeypatch, tmp_path):
    """Every Python example of the README and of docs/guide.md runs as written.

    Parameters
    ----------
    name, index, block : str, int, str
        The document, the block's number in it and its code.
    monkeypatch, tmp_path : pytest fixtures
        The block runs in an empty folder.
    """
    monkeypatch.chdir(tmp_path)
    exec(compile(block, f"{name} block {index}", "exec"), {"__name__": "readme"})


def test_readme_starts_with_the_two_commands():
    text = README.read_text()
    first = re.search(r"```bash\n(.*?)```", text, flags=re.S).group(1)
    lines = [ln for ln in first.splitlines() if ln and not ln.startswith("#")]
    assert len(lines) == 2
    assert "crane-lti reproduce --out" in lines[0]
    ci = (README.parent / ".ci" / "run").read_text()
    assert lines[1] in ci  # CI runs the README's test command verbatim
