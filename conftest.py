"""Test tiers and parallel scheduling for every item pytest collects here (tests/, the
notebooks/ run by nbmake, the doctests of crane_lti/).

At the repository root so that it applies whatever path is given on the command line
(``python -m pytest notebooks`` too). ``python -m pytest -q -m "not slow"`` is the quick
tier; the README's ``python -m pytest -q`` runs everything (docs/validation.md).
"""

import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")  # also for the notebook kernels started here


def _group(item, root) -> str:
    mark = item.get_closest_marker("xdist_group")
    if mark is not None:
        return str(mark.args[0] if mark.args else mark.kwargs.get("name", "default"))
    try:
        return item.path.relative_to(root).as_posix()
    except ValueError:
        return item.path.as_posix()


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Mark the notebooks ``slow``; give each item an ``xdist_group`` (its file unless it
    has one); order the groups longest first.

    With ``--dist loadgroup`` (pyproject.toml) a group is one unit of work for one
    worker: a file's module fixtures (a ``crane-lti reproduce`` run, 300 s simulations)
    run once, as with ``--dist loadfile``, and an explicit group (``xdist_group("dask")``:
    the tests that start a dask LocalCluster) keeps its tests on one worker, one after
    the other. With ``--no-loadscope-reorder`` the workers take the groups in the order
    left here: the notebooks, then the groups with a slow test, then the others, each
    by decreasing number of items, so that no long group starts last.

    Parameters
    ----------
    config : pytest.Config
        Its ``rootpath`` names the groups (paths relative to the repository).
    items : list of pytest.Item
        The collected items, changed in place.
    """
    groups: dict[str, list] = {}
    for item in items:
        if item.path.suffix == ".ipynb":
            item.add_marker(pytest.mark.slow)
        name = _group(item, config.rootpath)
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(name))
        groups.setdefault(name, []).append(item)

    def rank(group):
        if any(i.path.suffix == ".ipynb" for i in group):
            return 0, -len(group)
        return (1 if any(i.get_closest_marker("slow") for i in group) else 2), -len(group)

    items[:] = [i for group in sorted(groups.values(), key=rank) for i in group]
