"""The HTML report reads anywhere: viewport meta, tables in scrolling containers, text left and
numbers right, Data and Provenance folded, specific alt texts, integers as integers; and, in a
real headless browser, no horizontal overflow of the page at 1280 and 390 px."""

from __future__ import annotations

import html
import json
import re
from pathlib import Path

import pytest

from pedcli.report import build_report
from pedcli.report.blocks import Table
from pedcli.report.render import display_rows
from tests.report import browser
from tests.report.test_report import _ingest_report, _json, _png

LONG = "p01-aggressive-session-with-a-rather-long-name-and-no-break-at-all-0123456789abcdef"


@pytest.fixture
def page(tmp_path: Path) -> Path:
    """A report with wide tables, long unbroken words and figures."""
    w = tmp_path / "work" / LONG
    _json(w / "tracks/ingest_report.json", _ingest_report([f"{LONG}-{k}" for k in range(30)]))
    _json(w / "tracks/params.json", {"command": "ingest", "inputs": [str(w / "logs")],
                                     "max_gap_s": 20.0, "bin_width_s": 0.5,
                                     "totals": {"read": 414400.0, "kept": 414400}})
    _json(w / "model/classifier_metrics.json", {
        "protocol": {"split": "random", "description": LONG, "seed": 7},
        "models": {m: {"accuracy": 0.8123, "precision": 0.61, "recall": 0.52, "f1": 0.56,
                       "brier": 0.12, "roc_auc": 0.87, "n_test": 40.0}
                   for m in ("svm", "logreg", "cpd", "gb")}})
    _png(w / "model/reliability_diagram.png", "reliability")
    _json(w / "evaluation/trajectory_metrics.json", {
        "protocol": {"dt_s": 0.1, "horizons_s": list(range(1, 11))},
        "rows": [{"model": m, "horizon_s": h, "ade_m": 0.1 * h, "fde_m": 0.2 * h,
                  "rmse_m": 0.15 * h, "min_ade_m": 0.09 * h, "min_fde_m": 0.18 * h,
                  "n": 999.0} for m in ("hybrid", "cv") for h in range(1, 11)]})
    _png(w / "evaluation/error_vs_horizon.png", "fig6")
    out = tmp_path / "report"
    build_report([tmp_path / "work"], out)
    return out / "report.html"


def test_page_structure(page: Path) -> None:
    text = page.read_text()
    assert '<meta name="viewport" content="width=device-width, initial-scale=1">' in text
    tables = text.count("<table>")
    assert tables > 5 and text.count('<div class="scroll"><table>') == tables
    folded = re.findall(r"<details[^>]*><summary><h2>([^<]*)</h2></summary>", text)
    assert folded == ["Data", "Provenance: inputs, parameters, seeds, versions"]
    alts = re.findall(r'<img alt="([^"]*)"', text)
    assert len(alts) == 2 and all(":" in a and len(a) > 40 for a in alts)
    assert any("ADE, FDE and RMSE against the prediction horizon" in html.unescape(a)
               for a in alts)
    # the model names are text (left), the metrics numbers (right)
    assert '<td>Support Vector Machine (cubic)</td><td class="num">0.812</td>' in text


def test_integers_as_integers(page: Path) -> None:
    md = page.with_name("report.md").read_text()
    assert "| totals.read | 414400 |" in md and "| params.max_gap_s | 20 |" not in md
    assert "| max_gap_s | 20 |" in md and "| bin_width_s | 0.500 |" in md
    assert "| 40 |" in md  # n_test 40.0 (every model) is a count
    assert "999.000" not in md and "40.000" not in md
    # a column with fractions keeps its decimals, whole values included
    rows = display_rows(Table("t", ["model", "accuracy"], [["a", "1.000"], ["b", "0.875"]]))
    assert rows == [["a", "1.000"], ["b", "0.875"]]
    assert display_rows(Table("t", ["n"], [["12.000"], ["–"]])) == [["12"], ["–"]]
    assert display_rows(Table("t", ["precision"], [["0.000"]])) == [["0.000"]]  # a score
    assert display_rows(Table("t", ["key", "value"], [["a", "1.000"], ["b", "3.000"]])) == \
        [["a", "1.000"], ["b", "3"]]


@pytest.mark.skipif(browser.chromium() is None,
                    reason="chromium is not installed (apt-get install chromium; .ci/run "
                           "installs it)")
@pytest.mark.parametrize("width", [1280, 390])
def test_no_horizontal_overflow_in_a_real_browser(page: Path, width: int) -> None:
    m = browser.measure(page, width)
    for state in ("closed", "opened"):  # the folded sections as the page opens, and opened
        got = m[state]
        assert got["viewport"] == width, json.dumps(m)
        assert got["page"] <= width, f"{state}: {json.dumps(got)[:600]}"
        assert got["sticking_out"] == []
    assert m["details"] == 2
    if width == 390:
        assert m["scrolling_tables"] >= 3  # the wide tables scroll in their own box


def test_options_in_running_text_stay_on_one_line(page: Path) -> None:
    text = page.read_text()
    assert '<span class="opt">--real</span>' in text
    assert '<span class="opt">--simulated</span>' in text
