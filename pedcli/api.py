"""pedcli's Python API: the tables and the gap model the CLI writes, for a notebook.

Every loader reads pedcli's own output folders and checks each table against its schema
(:mod:`pedcli.tables`), so the DataFrames have exactly the documented columns and dtypes
(positions in the crosswalk frame, metres, seconds; see ``docs/api.md``). Bad input raises a
:class:`pedcli.errors.PedcliError` subclass naming the file.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from pedcli.errors import InputError, ModelError
from pedcli.io.parquet import read_metadata, read_table
from pedcli.tables import (
    ACTIONS_TABLE,
    CROSSINGS,
    GAPS,
    GAZE,
    PEDESTRIANS,
    PREDICTIONS,
    SESSIONS,
    TRUTH_ACTIONS,
    TRUTH_GAPS,
    VEHICLES,
    TableSpec,
)

TRACK_TABLES: tuple[TableSpec, ...] = (PEDESTRIANS, VEHICLES, GAZE, SESSIONS)
TRUTH_TABLES: tuple[TableSpec, ...] = (TRUTH_ACTIONS, TRUTH_GAPS)  # simulated logs only
FEATURE_TABLES: tuple[TableSpec, ...] = (ACTIONS_TABLE, GAPS, CROSSINGS)


def _folder(path: str | Path, what: str) -> Path:
    p = Path(path)
    if not p.is_dir():
        raise InputError(f"no such folder; expected the output folder of `pedcli {what}`", p)
    return p


def _read(folder: Path, spec: TableSpec, sessions: Sequence[str] | None) -> pd.DataFrame:
    filters = [("session_id", "in", list(sessions))] if sessions is not None else None
    return read_table(folder / f"{spec.name}.parquet", spec, filters=filters)


def _tables(folder: Path, required: tuple[TableSpec, ...], optional: tuple[TableSpec, ...],
            sessions: Sequence[str] | None) -> dict[str, pd.DataFrame]:
    out = {spec.name: _read(folder, spec, sessions) for spec in required}
    for spec in optional:
        if (folder / f"{spec.name}.parquet").is_file():
            out[spec.name] = _read(folder, spec, sessions)
    return out


def load_tracks(folder: str | Path,
                sessions: Sequence[str] | None = None) -> dict[str, pd.DataFrame]:
    """The tables ``pedcli ingest`` wrote in ``folder``, keyed by table name.

    ``pedestrians``, ``vehicles``, ``gaze`` and ``sessions`` always; ``truth_actions`` and
    ``truth_gaps`` when the folder has them (simulated logs). ``sessions``: read only these
    session ids (row groups of other sessions are skipped).
    """
    return _tables(_folder(folder, "ingest"), TRACK_TABLES, TRUTH_TABLES, sessions)


def load_features(folder: str | Path,
                  sessions: Sequence[str] | None = None) -> dict[str, pd.DataFrame]:
    """The tables ``pedcli features`` wrote in ``folder``: ``actions``, ``gaps``,
    ``crossings`` (one row per sample, evaluated gap and crossing)."""
    return _tables(_folder(folder, "features"), FEATURE_TABLES, (), sessions)


def load_predictions(path: str | Path, sessions: Sequence[str] | None = None) -> pd.DataFrame:
    """``predictions.parquet`` of ``pedcli predict`` (its folder or the file): one row per
    origin, model, sample and horizon step."""
    p = Path(path)
    if p.is_dir():
        p = p / f"{PREDICTIONS.name}.parquet"
    filters = [("session_id", "in", list(sessions))] if sessions is not None else None
    return read_table(p, PREDICTIONS, filters=filters)


def load_metadata(path: str | Path) -> dict[str, Any]:
    """The key-value metadata pedcli writes into a Parquet file: ``pedcli_version``,
    ``pedcli_table``, ``frame``, ``units`` (column -> unit) and ``columns`` (column -> one-line
    meaning); ``{}`` for a file pedcli did not write."""
    return read_metadata(path)


def load_gap_model(path: str | Path | None = None) -> Any:
    """The fitted gap-acceptance classifier of ``pedcli train`` (``gap_model.skops`` or its
    folder; ``None``: the model shipped with pedcli), loaded safely with skops.

    It is a scikit-learn estimator fitted on named columns: ``feature_names_in_`` lists them
    and ``predict_proba(df)`` takes a DataFrame of those columns (NaN allowed: imputed with
    the training medians); columns missing, extra or in another order raise ``ValueError``.
    The ``predict_proba`` column of class True (``list(classes_).index(True)``) is
    P(gap accepted).
    """
    from pedcli.gapmodel.bundle import load_bundle
    from pedcli.predict.stage import resolve_model_path

    p = resolve_model_path(path)
    pipeline = load_bundle(p).pipeline
    if getattr(pipeline, "feature_names_in_", None) is None:
        raise ModelError("this gap model was fitted without column names (written by an "
                         "older pedcli); retrain it with `pedcli train`", p)
    return pipeline
