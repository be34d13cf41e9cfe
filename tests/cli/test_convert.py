"""`pedcli convert dut-breakdown`'s printed rows."""

from __future__ import annotations

from pedcli.cli.convert import BREAKDOWN_COLUMNS, _breakdown_rows


def test_breakdown_rows_print_a_difference_that_rounds_to_none_as_zero() -> None:
    r = {"horizon_s": 1.0, "ade_cv_m": 0.107, "ade_hybrid_m": 0.107, "fde_cv_m": 0.2,
         "fde_hybrid_m": 0.2, "rmse_cv_m": 0.3, "rmse_hybrid_m": 0.3, "n": 9}
    rows = _breakdown_rows([{**r, "ade_diff_pct": -0.02}, {**r, "ade_diff_pct": -0.44},
                            {**r, "ade_diff_pct": 4.25}])
    assert [row[3] for row in rows] == ["0.0", "-0.4", "+4.2"]
    assert len(rows[0]) == len(BREAKDOWN_COLUMNS) and rows[0][0] == "1"
