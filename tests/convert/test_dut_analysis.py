"""The breakdown of hybrid vs CV errors by predicted transition."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pedcli.convert.dut_analysis import observed_behaviour, transition_table
from pedcli.errors import InputError


def _origin(pid: str, states: list[str], hybrid_x: np.ndarray, cv_x: np.ndarray,
            true_x: np.ndarray, origin_state: str) -> pd.DataFrame:
    h = np.arange(1, len(states) + 1) * 1.0
    rows = []
    for model, x in (("hybrid", hybrid_x), ("cv", cv_x)):
        rows.append(pd.DataFrame({
            "session_id": "s", "pedestrian_id": pid, "origin_s": 0.0, "model": model,
            "sample": 0, "horizon_s": h, "x_m": x, "y_m": 0.0,
            "state": states if model == "hybrid" else origin_state,
            "origin_state": origin_state, "true_x_m": true_x, "true_y_m": 0.0}))
    return pd.concat(rows)


def test_groups_by_transition_and_shares_the_difference() -> None:
    walk = np.arange(1, 6) * 1.0
    same = _origin("a", ["cross"] * 5, walk, walk, walk + 0.5, "cross")
    # the automaton stops the pedestrian after 2 s; the person walks on (CV is right)
    stop = _origin("b", ["approach", "approach", "wait", "wait", "wait"],
                   np.array([1, 2, 2, 2, 2.0]), walk, walk, "approach")
    short = _origin("c", ["cross"] * 5, walk, walk, walk, "cross")
    short.loc[short["horizon_s"] > 3, ["true_x_m", "true_y_m"]] = np.nan  # track ends at 3 s
    tab, n = transition_table(pd.concat([same, stop, short]), horizon_s=5.0)
    assert n == 2  # the origin without truth over the whole horizon is left out
    t = tab.set_index("sequence")
    assert t.loc["cross", "ade_diff_sum_m"] == 0.0
    assert t.loc["cross", "ade_cv_m"] == pytest.approx(0.5)
    # hybrid errors 0, 0, 1, 2, 3 -> ADE 1.2, FDE 3; CV errors 0
    assert t.loc["approach>wait", "ade_hybrid_m"] == pytest.approx(1.2)
    assert t.loc["approach>wait", "ade3_hybrid_m"] == pytest.approx(1 / 3)
    assert t.loc["approach>wait", "fde_hybrid_m"] == pytest.approx(3.0)
    assert t.loc["approach>wait", "share_of_ade_difference"] == pytest.approx(1.0)


def test_model_comparison_and_goal_check() -> None:
    from pedcli.convert.dut_analysis import goal_check, model_comparison

    def rows(cv: tuple[float, ...], hy: tuple[float, ...]) -> list[dict]:
        return [{"model": m, "horizon_s": h, "ade_m": a, "fde_m": a, "rmse_m": a, "n": 5}
                for m, vals in (("cv", cv), ("hybrid", hy))
                for h, a in zip((2.0, 3.0, 4.0, 5.0), vals, strict=True)]

    c = model_comparison(rows((0.2, 0.4, 0.6, 0.8), (0.21, 0.4, 0.55, 0.7)))
    assert [r["horizon_s"] for r in c] == [2.0, 3.0, 4.0, 5.0]
    assert c[3]["ade_diff_m"] == pytest.approx(-0.1)
    assert c[3]["ade_diff_pct"] == pytest.approx(-12.5)
    g = goal_check(c)
    assert g["met"] and g["no_worse_at"] and g["better_beyond"] == {"4": True, "5": True}
    # worse at 2 s does not matter; worse at 3 s or equal at 5 s does
    cv = (0.2, 0.4, 0.6, 0.8)
    assert not goal_check(model_comparison(rows(cv, (0.2, 0.41, 0.5, 0.7))))["met"]
    assert not goal_check(model_comparison(rows(cv, (0.2, 0.4, 0.5, 0.8))))["met"]


def test_clip_group_comparison_uses_only_the_given_clips() -> None:
    from pedcli.convert.dut_analysis import clip_group_comparison

    walk = np.arange(1, 6) * 1.0
    a = _origin("a", ["cross"] * 5, walk + 1.0, walk, walk, "cross")  # hybrid 1 m off
    b = _origin("b", ["cross"] * 5, walk, walk + 2.0, walk, "cross")  # cv 2 m off
    b["session_id"] = "t"
    rows = clip_group_comparison(pd.concat([a, b]), 5.0, ["t"], horizons_s=(3.0, 5.0))
    assert [r["horizon_s"] for r in rows] == [3.0, 5.0]
    assert rows[1]["n"] == 1 and rows[1]["ade_hybrid_m"] == pytest.approx(0.0)
    assert rows[1]["ade_cv_m"] == pytest.approx(2.0) and rows[1]["rmse_cv_m"] == pytest.approx(2.0)


@pytest.mark.parametrize(("text", "problem"), [
    ("{oops", "not a readable JSON file"),
    ("[" * 50000 + "]" * 50000, "not a readable JSON file"),  # was a RecursionError
    ("[1, 2]", "expected a JSON object"),
    ('{"clips": [1, 2]}', "clips: expected a list of clip entries"),  # was a TypeError
])
def test_unreadable_convert_report_names_the_file(tmp_path: Path, text: str,
                                                  problem: str) -> None:
    features = tmp_path / "features"
    features.mkdir()
    for name in ("crossings", "gaps", "actions"):
        pd.DataFrame({"wait_time_s": [0.5]}).to_parquet(features / f"{name}.parquet")
    report = tmp_path / "convert_report.json"
    report.write_text(text)
    with pytest.raises(InputError, match=problem) as err:
        observed_behaviour(features, report)
    assert err.value.path == str(report)


def test_unreadable_features_table_names_the_file(tmp_path: Path) -> None:
    features = tmp_path / "features"
    features.mkdir()
    (features / "crossings.parquet").write_bytes(b"PAR1 and then nothing")
    with pytest.raises(InputError, match="not a readable Parquet table") as err:
        observed_behaviour(features, tmp_path / "convert_report.json")
    assert err.value.path == str(features / "crossings.parquet")


def test_tuning_clips_absent_from_the_predictions_are_warned(tmp_path: Path) -> None:
    from pedcli.convert.dut_analysis import _warn_absent_tuning
    from pedcli.errors import PedcliWarning

    path = tmp_path / "predictions.parquet"
    with pytest.warns(PedcliWarning, match=r"dut-01, dut-02 not among .*every clip is held"):
        _warn_absent_tuning(["dut-01", "dut-02"], ["dut-11", "dut-12"], path)
    with pytest.warns(PedcliWarning, match=r"--tuning-clips dut-02 not among.*ignored"):
        _warn_absent_tuning(["dut-01", "dut-02"], ["dut-01", "dut-11"], path)
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _warn_absent_tuning(["dut-01"], ["dut-01", "dut-11"], path)


def test_the_breakdown_names_the_gap_model_predict_used(tmp_path: Path) -> None:
    from pedcli.convert.dut_analysis import _model_file
    from pedcli.errors import SchemaError
    from pedcli.results import DutBreakdown

    sha = "cd" * 32
    assert _model_file({"model_file": "gap_model.skops", "model_sha256": sha}) == {
        "file": "gap_model.skops", "sha256": sha}
    for params in ({}, {"model_file": None, "model_sha256": None},
                   {"model_file": 3, "model_sha256": sha}):
        assert _model_file(params) == {"file": None, "sha256": None}
    block = {"protocol": {}, "by_transition": [], "observed": {}}
    DutBreakdown(**block, gap_model={"file": "m.skops", "sha256": sha}).save(tmp_path)
    assert DutBreakdown.load(tmp_path / DutBreakdown.FILE).gap_model["sha256"] == sha
    with pytest.raises(SchemaError, match=r"gap_model\.file"):  # checked before writing
        DutBreakdown(**block, gap_model={"file": 3}).save(tmp_path / "x")
    assert not (tmp_path / "x").exists()
