"""The `evaluate` stage: predictions.parquet -> trajectory metrics (JSON, CSV) and figures."""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path
from typing import Any

import pandas as pd

from pedcli.errors import InputError, PedcliWarning
from pedcli.evaluate.metrics import METRIC_KEYS, Evaluation, evaluate_futures, load_futures
from pedcli.evaluate.plots import plot_error_by_state, plot_error_vs_horizon
from pedcli.io.atomic import atomic_outputs, write_text_atomic
from pedcli.io.files import check_regular, check_unchanged, fingerprint
from pedcli.io.jsonio import loads_strict, write_json
from pedcli.io.outdir import check_out
from pedcli.provenance import file_sha256, library_versions
from pedcli.results import TrajectoryMetrics, TrajectoryMetricsByState

ROW_COLUMNS = ["model", "horizon_s", *METRIC_KEYS, "n"]


def _predict_params(pred_path: Path) -> tuple[Path, Any]:
    """``params.json`` beside the predictions and its content (None when absent); a
    params.json that is not JSON is an error."""
    params = (pred_path if pred_path.is_dir() else pred_path.parent) / "params.json"
    if params.is_symlink() and not params.exists():  # not "absent": a link to nothing
        raise InputError("broken symbolic link (its target does not exist)", params)
    if not params.exists():
        return params, None
    check_regular(params)
    try:
        return params, loads_strict(params.read_text(encoding="utf-8-sig"))
    except (OSError, ValueError, RecursionError) as exc:
        raise InputError(f"not a readable params.json of `pedcli predict`: {exc}",
                         params) from exc


def _history_from_params(params: Path, obj: Any) -> float | None:
    """The observed history of ``predict``'s params.json ``obj`` (None when absent or
    written by another stage)."""
    if obj is None:
        return None
    try:
        value = obj["protocol"]["history_s"]
        history = float(value) if value is not None else None
    except (KeyError, TypeError, ValueError):
        history, value = None, "absent"
    if history is not None and not (math.isfinite(history) and history >= 0):
        history = None
    if history is None and value is not None and isinstance(obj, dict) \
            and isinstance(obj.get("protocol"), dict):  # predict's params.json
        warnings.warn(PedcliWarning(
            f"{params}: protocol.history_s is {value!r}, not a number of seconds: the "
            "metrics give the observed history as unknown"), stacklevel=3)
    return history


def _gap_model_from_params(params: Path, obj: Any) -> dict[str, str] | None:
    """The gap model predict used, as its params.json names it (``model_file``,
    ``model_sha256``): ``{"file", "sha256"}``; None when predict used none (constant
    velocity only) or the params are absent or another stage's. Text of another type is a
    warning, not a guess."""
    if not isinstance(obj, dict) or "model_file" not in obj:
        return None
    name, sha = obj.get("model_file"), obj.get("model_sha256")
    if name is None and sha is None:
        return None
    if not (isinstance(name, str) and isinstance(sha, str)):
        warnings.warn(PedcliWarning(
            f"{params}: model_file / model_sha256 are {name!r} / {sha!r}, not text: the "
            "metrics name no gap model"), stacklevel=3)
        return None
    return {"file": name, "sha256": sha}


def _data_origin(obj: Any) -> str:
    """"simulated" or "recorded" when predict's params.json says what its tracks were
    (``data_origin``, or ``tracks.data_origin``); "" when it does not (the figure titles then
    name the sessions only)."""
    if not isinstance(obj, dict):
        return ""
    tracks = obj.get("tracks")
    origin = obj.get("data_origin") or (tracks.get("data_origin")
                                         if isinstance(tracks, dict) else None)
    return origin if origin in ("simulated", "recorded") else ""


def run_evaluate(predictions: str | Path, out_dir: str | Path,
                 max_horizon_s: float = 10.0) -> Evaluation:
    """Score ``predictions`` (file or folder) and write the metric tables and figures.

    The observed history comes from ``params.json`` beside the predictions (null if absent).
    """
    pred = Path(predictions)
    check_out(out_dir, "evaluate", inputs=[pred])
    pred_file = pred / "predictions.parquet" if pred.is_dir() else pred
    read = fingerprint([pred_file, pred_file.parent / "params.json"])  # the versions read
    fut = load_futures(pred)
    params_path, params = _predict_params(pred)
    ev = evaluate_futures(fut, _history_from_params(params_path, params), max_horizon_s)
    pred_sha = file_sha256(pred_file)
    check_unchanged(read)  # the hash names the version the futures came from
    inputs = {"predictions": {"file": os.path.abspath(pred_file), "sha256": pred_sha},
              "gap_model": _gap_model_from_params(params_path, params)}
    if ev.protocol["n_origins"] == 0:
        warnings.warn(PedcliWarning(
            f"{pred_file}: no origin has ground truth at every step up to "
            f"{ev.protocol['horizons_s'][-1]:g} s: every metric is empty"), stacklevel=2)
    with atomic_outputs(out_dir, "evaluate") as stage:
        TrajectoryMetrics(protocol=ev.protocol, rows=ev.rows, inputs=inputs).save(stage)
        write_text_atomic(stage / "trajectory_metrics.csv",
                          pd.DataFrame(ev.rows, columns=ROW_COLUMNS).to_csv(
                              index=False, float_format="%.6g", lineterminator="\n"))
        TrajectoryMetricsByState(protocol=ev.protocol, rows=ev.rows_by_state,
                                 inputs=inputs).save(stage)
        write_text_atomic(stage / "trajectory_metrics_by_state.csv",
                          pd.DataFrame(ev.rows_by_state,
                                       columns=["origin_state", *ROW_COLUMNS]).to_csv(
                              index=False, float_format="%.6g", lineterminator="\n"))
        origin = _data_origin(params)
        plot_error_vs_horizon(ev.rows, ev.protocol, stage / "error_vs_horizon.png", ev.sessions,
                              origin)
        plot_error_by_state(ev.rows_by_state, ev.protocol, stage / "error_by_state.png",
                            ev.sessions, origin)
        write_json(stage / "params.json", {
            "predictions": pred_file.name, "predictions_sha256": pred_sha,
            "gap_model": inputs["gap_model"],
            "max_horizon_s": max_horizon_s, "protocol": ev.protocol,
            "scoring": "origins with ground truth at every step up to the largest horizon; "
                       "ADE/FDE/RMSE of sample 0 (most likely future); minADE/minFDE over "
                       "samples 1..K (sample 0 for models without samples)",
            "n_origins_partial": ev.n_origins_partial,
            "library_versions": library_versions()})
    return ev
