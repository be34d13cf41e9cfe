"""Trajectory metrics against hand calculations; output files and their exact layout."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pedcli.evaluate.metrics import _codes
from pedcli.evaluate.stage import run_evaluate
from pedcli.io.parquet import write_table
from pedcli.tables import PREDICTIONS


def _table(rows):
    return pd.DataFrame(rows, columns=PREDICTIONS.columns)


def _futures(origin, model, sample, errors, state="wait", truth_until=None, dt=0.5):
    """Predictions along x with the given errors (m) at each step; truth at x = 0."""
    rows = []
    for k, e in enumerate(errors, start=1):
        h = k * dt
        has = truth_until is None or h <= truth_until
        rows.append(["s", "p", origin, model, sample, h, e, 0.0, "wait", state,
                     0.0 if has else np.nan, 0.0 if has else np.nan])
    return rows


@pytest.fixture
def preds(tmp_path):
    rows = []
    # origin 0: cv errors 1,2,3,4 ; hybrid ML 1,1,1,1 ; samples 2,2,2,2 and 0,0,0,8
    rows += _futures(0.0, "cv", 0, [1, 2, 3, 4])
    rows += _futures(0.0, "hybrid", 0, [1, 1, 1, 1])
    rows += _futures(0.0, "hybrid", 1, [2, 2, 2, 2])
    rows += _futures(0.0, "hybrid", 2, [0, 0, 0, 8])
    # origin 1 (approach): cv 0,0,0,0 ; hybrid 2,2,2,2, samples 1,1,1,1 and 3,3,3,3
    rows += _futures(1.0, "cv", 0, [0, 0, 0, 0], state="approach")
    rows += _futures(1.0, "hybrid", 0, [2, 2, 2, 2], state="approach")
    rows += _futures(1.0, "hybrid", 1, [1, 1, 1, 1], state="approach")
    rows += _futures(1.0, "hybrid", 2, [3, 3, 3, 3], state="approach")
    # origin 2: track ends after 1 s -> not scored
    rows += _futures(2.0, "cv", 0, [9, 9, 9, 9], truth_until=1.0)
    rows += _futures(2.0, "hybrid", 0, [9, 9, 9, 9], truth_until=1.0)
    path = tmp_path / "pred" / "predictions.parquet"
    write_table(_table(rows), PREDICTIONS, path)
    (tmp_path / "pred" / "params.json").write_text(json.dumps({"protocol": {"history_s": 2.0}}))
    return path


def test_metrics_match_hand_calculation(tmp_path, preds):
    ev = run_evaluate(preds, tmp_path / "ev")
    data = json.loads((tmp_path / "ev" / "trajectory_metrics.json").read_text())
    assert set(data) == {"protocol", "rows", "inputs"}
    assert data["protocol"] == {"dt_s": 0.5, "horizons_s": [1.0, 2.0], "n_origins": 2,
                                "history_s": 2.0}
    rows = {(r["model"], r["horizon_s"]): r for r in data["rows"]}
    assert set(rows[("cv", 1.0)]) == {"model", "horizon_s", "ade_m", "fde_m", "rmse_m",
                                      "min_ade_m", "min_fde_m", "n"}
    cv2 = rows[("cv", 2.0)]
    assert cv2["n"] == 2
    assert cv2["ade_m"] == pytest.approx((2.5 + 0) / 2)
    assert cv2["fde_m"] == pytest.approx(2.0)
    assert cv2["rmse_m"] == pytest.approx(np.sqrt((1 + 4 + 9 + 16) / 8))
    assert cv2["min_ade_m"] == cv2["ade_m"]  # deterministic: its single future
    h1 = rows[("hybrid", 1.0)]
    assert h1["ade_m"] == pytest.approx(1.5) and h1["fde_m"] == pytest.approx(1.5)
    assert h1["min_ade_m"] == pytest.approx((0 + 1) / 2)
    h2 = rows[("hybrid", 2.0)]
    assert h2["min_ade_m"] == pytest.approx((2 + 1) / 2)  # sample 2 has ADE 2 at 2 s
    assert h2["min_fde_m"] == pytest.approx((2 + 1) / 2)
    assert ev.n_origins_partial == 1
    by = pd.read_csv(tmp_path / "ev" / "trajectory_metrics_by_state.csv")
    w = by[(by.origin_state == "wait") & (by.model == "cv") & (by.horizon_s == 2.0)]
    assert w["ade_m"].item() == pytest.approx(2.5) and w["n"].item() == 1
    csv = pd.read_csv(tmp_path / "ev" / "trajectory_metrics.csv")
    assert list(csv.columns) == ["model", "horizon_s", "ade_m", "fde_m", "rmse_m",
                                 "min_ade_m", "min_fde_m", "n"]
    assert len(csv) == 4
    assert json.loads((tmp_path / "ev" / "params.json").read_text())["n_origins_partial"] == 1
    for png in ("error_vs_horizon.png", "error_by_state.png"):
        assert (tmp_path / "ev" / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_evaluate_is_deterministic(tmp_path, preds):
    run_evaluate(preds, tmp_path / "a")
    run_evaluate(preds, tmp_path / "b")
    for f in ("trajectory_metrics.json", "trajectory_metrics.csv", "error_vs_horizon.png"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes()


def test_missing_predictions_is_an_input_error(tmp_path):
    from pedcli.errors import InputError

    with pytest.raises(InputError, match=r"predictions\.parquet"):
        run_evaluate(tmp_path / "none", tmp_path / "o")


def test_rows_in_any_order_give_the_same_files(tmp_path, preds):
    """predict's own row order skips the sort; any other order is sorted to the same result."""
    run_evaluate(preds, tmp_path / "ordered")
    shuffled = tmp_path / "shuffled" / "predictions.parquet"
    table = pd.read_parquet(preds).sample(frac=1.0, random_state=3).reset_index(drop=True)
    write_table(table, PREDICTIONS, shuffled)
    (shuffled.parent / "params.json").write_bytes((preds.parent / "params.json").read_bytes())
    run_evaluate(shuffled, tmp_path / "shuffled_ev")
    for name in ("trajectory_metrics.csv", "trajectory_metrics_by_state.csv"):
        assert ((tmp_path / "ordered" / name).read_bytes()
                == (tmp_path / "shuffled_ev" / name).read_bytes()), name
    for name in ("trajectory_metrics.json", "trajectory_metrics_by_state.json"):
        a, b = (json.loads((tmp_path / d / name).read_text()) for d in ("ordered", "shuffled_ev"))
        # the same metrics; the inputs name each run's own predictions file
        assert a.pop("inputs")["predictions"] != b.pop("inputs")["predictions"]
        assert a == b, name


def test_results_name_the_predictions_and_the_gap_model_predict_used(tmp_path, preds):
    from pedcli.provenance import file_sha256
    from pedcli.results import TrajectoryMetrics, TrajectoryMetricsByState

    model = {"file": "gap_model.skops", "sha256": "ab" * 32}
    (preds.parent / "params.json").write_text(json.dumps({
        "protocol": {"history_s": 2.0}, "model_file": model["file"],
        "model_sha256": model["sha256"]}))
    run_evaluate(preds.parent, tmp_path / "ev")
    want = {"predictions": {"file": str(preds), "sha256": file_sha256(preds)},
            "gap_model": model}
    for cls in (TrajectoryMetrics, TrajectoryMetricsByState):
        assert cls.load(tmp_path / "ev" / cls.FILE).inputs == want
    params = json.loads((tmp_path / "ev" / "params.json").read_text())
    assert params["gap_model"] == model and params["predictions"] == "predictions.parquet"
    # constant velocity only: predict names no model, nor do the metrics
    (preds.parent / "params.json").write_text(json.dumps({
        "protocol": {"history_s": 2.0}, "model_file": None, "model_sha256": None}))
    run_evaluate(preds.parent, tmp_path / "ev_cv")
    data = json.loads((tmp_path / "ev_cv" / "trajectory_metrics.json").read_text())
    assert data["inputs"]["gap_model"] is None
    # a model named by a number is warned about, not carried on
    (preds.parent / "params.json").write_text(json.dumps({
        "protocol": {"history_s": 2.0}, "model_file": 7, "model_sha256": "x"}))
    from pedcli.errors import PedcliWarning

    with pytest.warns(PedcliWarning, match="model_file / model_sha256 are 7"):
        run_evaluate(preds.parent, tmp_path / "ev_bad")


def test_a_metrics_file_without_inputs_still_loads_and_a_bad_one_is_named(tmp_path, preds):
    from pedcli.errors import SchemaError
    from pedcli.results import TrajectoryMetrics

    run_evaluate(preds, tmp_path / "ev")
    path = tmp_path / "ev" / "trajectory_metrics.json"
    data = json.loads(path.read_text())
    data.pop("inputs")
    path.write_text(json.dumps(data))
    assert TrajectoryMetrics.load(path).inputs is None
    data["inputs"] = {"predictions": {"file": 1, "sha256": "x"}, "gap_model": None}
    path.write_text(json.dumps(data))
    with pytest.raises(SchemaError, match=r"inputs\.predictions\.file"):
        TrajectoryMetrics.load(path)
    with pytest.raises(SchemaError, match=r"trajectory_metrics\.json"):
        TrajectoryMetrics(protocol={}, rows=[], inputs=data["inputs"]).save(tmp_path)


def test_codes_number_values_in_order_of_first_appearance():
    """A dictionary column whose codes do not count up in appearance order is re-encoded."""
    plain = pa.chunked_array([["b", "a"], ["b", "c"]])
    unordered = pa.chunked_array([pa.DictionaryArray.from_arrays([1, 0], ["a", "b"]),
                                  pa.DictionaryArray.from_arrays([0, 1], ["b", "c"])])
    ordered = pa.chunked_array([pa.DictionaryArray.from_arrays([0, 1], ["b", "a"]),
                                pa.DictionaryArray.from_arrays([0, 1], ["b", "c"])])
    for col in (plain, unordered, ordered):
        codes, values = _codes(col)
        assert codes.tolist() == [0, 1, 0, 2] and values == ["b", "a", "c"]


def test_nothing_scored_is_warned_and_nan_predictions_are_refused(tmp_path):
    from pedcli.errors import PedcliWarning, SchemaError

    rows = _futures(0.0, "cv", 0, [1, 2, 3, 4], truth_until=1.0)  # the track ends early
    path = tmp_path / "pred" / "predictions.parquet"
    write_table(_table(rows), PREDICTIONS, path)
    with pytest.warns(PedcliWarning, match="no origin has ground truth"):
        ev = run_evaluate(path.parent, tmp_path / "ev")
    assert ev.protocol["n_origins"] == 0
    # a NaN prediction used to drop its origin from every metric without a word
    rows = _futures(0.0, "cv", 0, [1, np.nan, 3, 4])
    df = _table(rows)  # written as NaN, not null (pandas would make it null)
    pq.write_table(pa.Table.from_pydict({c: df[c].tolist() for c in df.columns},
                                        schema=PREDICTIONS.schema), path)
    with pytest.raises(SchemaError, match=r"column x_m has 1 value\(s\) that are NaN"):
        run_evaluate(path.parent, tmp_path / "ev2")


def test_repeated_rows_and_negative_samples_are_named(tmp_path, preds):
    from pedcli.errors import SchemaError

    table = pd.read_parquet(preds)
    cases = {"repeat": pd.concat([table, table.iloc[[5]]], ignore_index=True),
             "negative": table.assign(sample=table["sample"].where(table.index != 7, -1)),
             # one future's horizons negated: its rows used to be reported as repeats
             "horizon": table.assign(horizon_s=table["horizon_s"].where(
                 ~table.index.isin([4, 5, 6, 7]), -table["horizon_s"]))}
    for name, bad in cases.items():
        path = tmp_path / name / "predictions.parquet"
        write_table(bad, PREDICTIONS, path)
        (path.parent / "params.json").write_bytes((preds.parent / "params.json").read_bytes())
        with pytest.raises(SchemaError) as info:
            run_evaluate(path, tmp_path / f"{name}_ev")
        msg = str(info.value)
        assert "predictions.parquet" in msg and "same horizons" not in msg
        if name == "repeat":
            assert "1 row(s) repeat another row" in msg
            assert "model hybrid, sample 0, horizon 1.0 s" in msg
        elif name == "negative":
            assert "sample is -1 in row" in msg
        else:
            assert "horizon_s is -0.5 in row 4" in msg and "repeat another" not in msg


def test_figure_titles_name_the_data(tmp_path, preds, monkeypatch):
    """The figures say which data they show (the predictions' sessions), not only the dt."""
    from pedcli.evaluate import plots

    titles = {}

    def save(fig, path):
        titles[path.name] = fig._suptitle.get_text()
    monkeypatch.setattr(plots, "_save", save)
    run_evaluate(preds, tmp_path / "ev")
    assert titles["error_vs_horizon.png"].startswith(
        "Trajectory prediction error on 1 session s\n(")
    assert titles["error_by_state.png"].startswith("Error by discrete state at the origin on "
                                                   "1 session s\n(")
    # predict's params.json saying what its tracks were: the titles say it too (round 6)
    params = preds.parent / "params.json"
    for origin in ("recorded", "simulated"):
        params.write_text(json.dumps({"protocol": {"history_s": 2.0}, "data_origin": origin}))
        run_evaluate(preds, tmp_path / f"ev-{origin}")
        assert titles["error_vs_horizon.png"].startswith(
            f"Trajectory prediction error on {origin} data, 1 session s\n("), titles
        assert f"on {origin} data, 1 session s\n(" in titles["error_by_state.png"]
    clips = [f"dut-{k:02d}" for k in range(1, 11)]
    assert plots.data_source(clips) == "10 sessions dut-01 … dut-10"
    assert plots.data_source(["b", "a"]) == "2 sessions a, b" and plots.data_source([]) == ""
