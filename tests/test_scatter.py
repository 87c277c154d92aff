"""Scatter diagrams from records, the Tz -> Tp conversion and the shipped table."""

from __future__ import annotations

import numpy as np
import pytest

from crane_lti.errors import ScenarioError
from crane_lti.models.waves import jonswap_spectrum
from crane_lti.validation.scatter import (
    SHIPPED_TABLES,
    read_scatter_csv,
    scatter_from_records,
    scatter_on_grid,
    shipped_table,
    tz_over_tp,
    write_scatter_csv,
)


def test_records_are_binned_by_hand():
    # Hs classes (0, 1], (1, 2], ...; Tp classes [2, 4), [4, 6), [6, 8), [8, 10)
    Hs = [0.0, 0.5, 1.0, 1.2, 2.0, 3.5]
    Tp = [3.9, 4.0, 5.9, 8.1, 4.5, 7.99]
    t = scatter_from_records(Hs, Tp, period="Tp", source="hand")
    assert t.Hs.tolist() == [1.0, 2.0, 3.0, 4.0]
    assert t.Tp.tolist() == [3.0, 5.0, 7.0, 9.0]
    expected = np.zeros((4, 4))
    expected[0, 0] = 1          # (0, 3.9)
    expected[0, 1] = 2          # (0.5, 4.0), (1.0, 5.9)
    expected[1, 3] = 1          # (1.2, 8.1)
    expected[1, 1] = 1          # (2.0, 4.5)
    expected[3, 2] = 1          # (3.5, 7.99)
    np.testing.assert_array_equal(t.p, expected)
    assert t.p.sum() == len(Hs) and t.source == "hand"


def test_tz_is_converted_with_the_jonswap_ratio():
    r = tz_over_tp(3.3)
    t = scatter_from_records([1.0, 1.0], [9.0 * r, 11.0 * r], period="Tz", gamma=3.3)
    assert t.Tp.tolist() == [9.0, 11.0] and t.p.tolist() == [[1.0, 1.0]]


@pytest.mark.parametrize("gamma", [1.0, 2.0, 3.3, 5.0, 7.0])
def test_tz_over_tp_agrees_with_the_spectral_moments(gamma):
    # Tz = 2 pi sqrt(m0 / m2) of the toolbox's own JONSWAP spectrum; DNV's fit is within
    # 0.2 % over gamma 1-7 (0.18 % at gamma = 1, where the exact ratio is 0.7104)
    w = np.linspace(1e-3, 40.0, 400_001)
    S = jonswap_spectrum(w, 2.0, 10.0, gamma)
    tz = 2 * np.pi * np.sqrt(np.trapezoid(S, w) / np.trapezoid(S * w**2, w))
    assert tz / 10.0 == pytest.approx(tz_over_tp(gamma), rel=2e-3)


def test_pierson_moskowitz_limit():
    assert (1.25 * np.pi) ** -0.25 == pytest.approx(tz_over_tp(1.0), rel=2e-3)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"Hs": [1.0, -1.0], "T": [5.0, 5.0]}, "Hs"),
    ({"Hs": [1.0], "T": [0.0]}, "T"),
    ({"Hs": [1.0, 2.0], "T": [5.0]}, "shapes"),
    ({"Hs": [1.0], "T": [5.0], "period": "Tm"}, "period"),
    ({"Hs": [1.0], "T": [5.0], "gamma": 9.0}, "gamma"),
    ({"Hs": [1.0], "T": [5.0], "Hs_step": 0.0}, "Hs_step"),
])
def test_bad_records_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        scatter_from_records(**kwargs)


def test_a_table_round_trips_through_csv(tmp_path):
    t = scatter_from_records([0.4, 1.5, 2.2, 2.9], [5.0, 7.0, 7.5, 9.1], period="Tp")
    back = read_scatter_csv(write_scatter_csv(t, tmp_path / "t.csv"))
    np.testing.assert_array_equal(back.Hs, t.Hs)
    np.testing.assert_array_equal(back.Tp, t.Tp)
    np.testing.assert_array_equal(back.p, t.p)


def test_the_shipped_table_is_the_benchmark_record():
    t = shipped_table("ec_benchmark_A")
    assert t.p.sum() == 82805          # every hour of the 1996-2005 record, none lost
    assert t.Hs.tolist() == [float(k) for k in range(1, 9)]
    assert t.Tp.tolist() == [3.0 + 2 * j for j in range(8)]
    assert "OMAE" in t.source and t.source == SHIPPED_TABLES["ec_benchmark_A"]
    with pytest.warns(UserWarning, match="outside the grid"):
        p = scatter_on_grid(t, [1.0, 2.0], [9.0, 11.0])
    sub = np.array([[8628, 2157], [3841, 1549]], dtype=float)   # the table's own cells
    np.testing.assert_allclose(p, sub / sub.sum(), rtol=0, atol=1e-15)


def test_an_unknown_shipped_table_names_the_shipped_ones():
    with pytest.raises(ScenarioError, match="ec_benchmark_A"):
        shipped_table("north_atlantic")


def test_the_example_script_writes_what_the_library_bins(tmp_path, capsys):
    import runpy
    from pathlib import Path

    rec = tmp_path / "record.txt"
    rec.write_text("time; Hs (m); Tz (s)\n1996-01-01-00; 0.28; 4.72\n"
                   "1996-01-01-01; 1.6; 7.1\n1996-01-01-02; 2.4; 9.0\n")
    script = Path(__file__).resolve().parents[1] / "examples" / "scatter_from_hindcast.py"
    main = runpy.run_path(str(script))["main"]
    main([str(rec), str(tmp_path / "out.csv")])
    got = read_scatter_csv(tmp_path / "out.csv")
    want = scatter_from_records([0.28, 1.6, 2.4], [4.72, 7.1, 9.0], period="Tz")
    np.testing.assert_array_equal(got.p, want.p)
    np.testing.assert_array_equal(got.Tp, want.Tp)
    assert "3 records" in capsys.readouterr().out
