"""Test tiers and parallel grouping for every item pytest collects here (tests/, the
notebooks/ run by nbmake, the doctests of crane_lti/).

At the repository root so that it applies whatever path is given on the command line
(``python -m pytest notebooks`` too). ``python -m pytest -q -m "not slow"`` is the quick
tier; the README's ``python -m pytest -q`` runs everything (docs/validation.md).
"""

import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")  # also for the notebook kernels started here


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Mark the notebooks ``slow``; put each item without an explicit ``xdist_group``
    in the group of its file.

    With ``--dist loadgroup`` (pyproject.toml) a group runs on one worker: a file's
    module fixtures (a ``crane-lti reproduce`` run, 300 s simulations) run once, as
    with ``--dist loadfile``, and an explicit group (``xdist_group("dask")``: the tests
    that start a dask LocalCluster) keeps its tests on one worker, one after the other,
    whatever their files.

    Parameters
    ----------
    config : pytest.Config
        Its ``rootpath`` names the groups (paths relative to the repository).
    items : list of pytest.Item
        The collected items, changed in place.
    """
    root = config.rootpath
    for item in items:
        if item.path.suffix == ".ipynb":
            item.add_marker(pytest.mark.slow)
        if item.get_closest_marker("xdist_group") is None:
            try:
                group = item.path.relative_to(root).as_posix()
            except ValueError:
                group = item.path.as_posix()
            item.add_marker(pytest.mark.xdist_group(group))
