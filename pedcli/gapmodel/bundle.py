"""The saved gap-acceptance model: a fitted pipeline plus what is needed to use it honestly.

A bundle is stored with skops (never pickle). On disk it is a skops file holding a plain
``dict`` (the dataclass fields); :func:`load_bundle` refuses any file that carries a type
outside skops' defaults and the explicit :data:`TRUSTED_TYPES` list, and checks the
loaded content before building a :class:`GapModelBundle`.

Missing features at prediction time: the pipelines pedcli trains start with a
``SimpleImputer(strategy="median")`` fitted on the training data, so a NaN feature (for
example ``gaze_ratio`` of sessions recorded without an eye tracker) is replaced by its
training median. :meth:`GapModelBundle.predict_accept_proba` never fails on NaN; callers
that care can count NaNs with :meth:`GapModelBundle.nan_counts`.

The crossing-start distributions used by the hybrid automaton (Algorithm 1 of the paper):

- ``t_cross``: delay between the gap start of an accepted gap and the start of crossing,
  exponential with rate ``t_cross_rate_per_s`` (1/s) shifted by ``t_cross_loc_s`` (s):
  ``t_cross = loc + Exp(rate)``, so the mean delay is ``loc + 1/rate``.
- ``v_start``: pedestrian speed at the start of crossing (m/s), Gaussian with mean
  ``v_start_mean_mps`` and sd ``v_start_sd_mps``.

Each is ``None`` when the training table had no data for it.

The classification rule (:mod:`pedcli.gapmodel.svm`): a gap is accepted when the SVM's decision
value reaches ``decision_threshold``, i.e. exactly when its Platt probability reaches
``accept_proba_threshold`` (the sigmoid at that threshold); :meth:`predict_accept` and
:meth:`accepts` give that rule, so the model that Table III scores is the model that predicts.

The pipeline is fitted on a DataFrame of the named feature columns: a DataFrame with missing or
misordered columns is refused (:class:`ModelError` here, scikit-learn's ``ValueError`` when
the pipeline is used directly); arrays must hold the columns in ``feature_names`` order.
"""

from __future__ import annotations

import io
import json
import math
import re
import warnings
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pedcli.errors import ModelError, PedcliWarning
from pedcli.gapmodel.cubic import CubicSVMProba, compile_cubic, probe_rows
from pedcli.io.atomic import write_bytes_atomic

FORMAT = "pedcli-gap-model"
FORMAT_VERSION = 2

# Types beyond skops' default trusted set (scikit-learn estimators, builtins, numpy arrays)
# that a pedcli gap model may contain. Anything else in a file is refused.
TRUSTED_TYPES: list[str] = [
    "numpy.dtype",
    "sklearn.calibration._CalibratedClassifier",
    "sklearn.calibration._SigmoidCalibration",
    "sklearn.model_selection._split.StratifiedKFold",  # the seeded Platt calibration folds
]

_FIXED_ZIP_TIME = (1980, 1, 1, 0, 0, 0)

# A gap model's schema.json is ~0.2 MB, its arrays well under 1 MB: members beyond these
# sizes (as the zip's directory states them, before anything is decompressed) are refused,
# so that a small file cannot expand to gigabytes in memory (a zip bomb).
MAX_SCHEMA_BYTES = 32 * 2**20
MAX_UNPACKED_BYTES = 256 * 2**20

# The crossing-start distributions: values a pedestrian can have (a mean speed above the
# fastest run, 12.5 m/s as in pedcli.io.motion, or a delay of hours is no model of people).
MAX_SPEED_MPS = 12.5
MAX_DELAY_S = 600.0


@dataclass
class GapModelBundle:
    """A fitted gap-acceptance model and its provenance.

    ``pipeline`` is a fitted scikit-learn estimator with ``predict_proba`` whose input is a
    DataFrame of the columns ``feature_names`` (units as in the column names); class ``True``
    is "gap accepted". ``decision_threshold`` is the SVM's threshold on its decision value,
    ``accept_proba_threshold`` the Platt probability at it.
    """

    pipeline: Any
    feature_names: list[str]
    protocol: dict[str, Any]
    training_summary: dict[str, Any]
    pedcli_version: str
    decision_threshold: float
    accept_proba_threshold: float
    t_cross_rate_per_s: float | None = None
    t_cross_loc_s: float | None = None
    v_start_mean_mps: float | None = None
    v_start_sd_mps: float | None = None
    library_versions: dict[str, str] = field(default_factory=dict)

    def frame(self, X: Any) -> pd.DataFrame:
        """``X`` as a DataFrame of the model's columns; refuses other columns (ModelError).

        A DataFrame must have exactly ``feature_names`` in that order; an array (n, d) or (d,)
        is taken to be in that order.
        """
        if isinstance(X, pd.DataFrame):
            cols = [str(c) for c in X.columns]
            if cols != self.feature_names:
                missing = [c for c in self.feature_names if c not in cols]
                extra = [c for c in cols if c not in self.feature_names]
                what = (f"missing {', '.join(missing)}" if missing else
                        f"extra {', '.join(extra)}" if extra else "in another order")
                raise ModelError(f"gap model expects the columns {', '.join(self.feature_names)}"
                                 f" in this order; the table's are {what}")
            return X.astype(np.float64)
        arr = np.asarray(X, dtype=np.float64)
        if arr.ndim == 1 and arr.shape[0] == len(self.feature_names):
            arr = arr.reshape(1, -1)
        if arr.ndim != 2 or arr.shape[1] != len(self.feature_names):
            raise ModelError(
                f"gap model expects features of shape (n, {len(self.feature_names)}) "
                f"in the order {', '.join(self.feature_names)}; got shape {arr.shape}")
        return pd.DataFrame(arr, columns=self.feature_names, copy=False)

    def predict_accept_proba(self, X: Any) -> np.ndarray:
        """Platt P(gap accepted) for each row of ``X`` (see :meth:`frame`) -> shape (n,).

        NaN features are imputed with their training medians inside the pipeline.
        """
        df = self.frame(X)
        if len(df) == 0:
            return np.zeros(0, dtype=np.float64)
        col = _positive_index(list(self.pipeline.classes_))
        fast = self._cubic(col)
        if fast is not None:
            return fast(df)
        proba = self.pipeline.predict_proba(df)
        return np.asarray(proba[:, col], dtype=np.float64)

    def predict_accept(self, X: Any) -> np.ndarray:
        """The model's decision (n,) bool: Platt P >= ``accept_proba_threshold``, which is
        the SVM's decision value >= ``decision_threshold`` (the sigmoid increases; checked
        when ``train`` saves the model)."""
        return self.accepts(self.predict_accept_proba(X))

    def accepts(self, proba: np.ndarray) -> np.ndarray:
        """The same rule on Platt probabilities: ``proba >= accept_proba_threshold`` (bool)."""
        return np.asarray(proba, dtype=np.float64) >= self.accept_proba_threshold

    def _cubic(self, col: int) -> CubicSVMProba | None:
        """The cubic SVM as its polynomial (see :mod:`pedcli.gapmodel.cubic`), built once
        per loaded bundle and only when it reproduces ``predict_proba``; else None."""
        key = "_cubic_form"
        if key not in self.__dict__:
            self.__dict__[key] = compile_cubic(
                self.pipeline, col,
                self.frame(probe_rows(self.training_summary, self.feature_names)))
        fast: CubicSVMProba | None = self.__dict__[key]
        return fast

    def nan_counts(self, X: np.ndarray) -> dict[str, int]:
        """Number of NaN values per feature in ``X`` (these are imputed at prediction)."""
        arr = np.asarray(X, dtype=np.float64).reshape(-1, len(self.feature_names))
        counts = np.isnan(arr).sum(axis=0)
        return {n: int(c) for n, c in zip(self.feature_names, counts, strict=True) if c}


def _positive_index(classes: list[Any]) -> int:
    for i, c in enumerate(classes):
        if c is True or c == 1 or (isinstance(c, (np.bool_, bool)) and bool(c)):
            return i
    raise ModelError(f"gap model classes {classes} have no 'accepted' (True/1) class")


def save_bundle(bundle: GapModelBundle, path: str | Path) -> None:
    """Write ``bundle`` to ``path`` with skops, atomically and with deterministic bytes."""
    payload: dict[str, Any] = {"format": FORMAT, "format_version": FORMAT_VERSION}
    for f in fields(bundle):
        value = getattr(bundle, f.name)
        # metadata as fresh JSON values: no object shared with the pipeline, so the bytes do
        # not depend on where the pipeline was fitted (in this process or a worker)
        payload[f.name] = json.loads(json.dumps(_plain(value))) if f.name != "pipeline" \
            else value
    import skops.io as sio

    raw = sio.dumps(payload)
    write_bytes_atomic(path, _canonical_zip(raw))


def load_bundle(path: str | Path, computable: Sequence[str] | None = None) -> GapModelBundle:
    """Load a bundle written by :func:`save_bundle`, refusing untrusted content.

    Raises :class:`ModelError` (naming the file) if the file is missing, not a skops file,
    carries a type outside skops' defaults and :data:`TRUSTED_TYPES`, is not a pedcli
    gap model, or (``computable`` given: the features the caller can compute, e.g. the
    Table II ones for ``pedcli predict``) uses a feature the caller cannot compute.
    """
    import skops.io as sio

    p = Path(path)
    if not p.is_file():
        raise ModelError("no such model file; expected gap_model.skops from `pedcli train`", p)
    data = p.read_bytes()
    _check_zip(data, p)
    try:
        untrusted = sio.get_untrusted_types(data=data)
    except Exception as exc:  # not a zip, no schema.json, bad JSON ...
        raise ModelError(f"not a skops model file ({type(exc).__name__}: {exc})", p) from exc
    unexpected = sorted(set(untrusted) - set(TRUSTED_TYPES))
    if unexpected:
        raise ModelError(
            "refusing to load: the file contains types pedcli does not trust: "
            f"{', '.join(unexpected)}", p)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            payload = sio.loads(data, trusted=TRUSTED_TYPES)
        except Exception as exc:
            raise ModelError(f"cannot load the skops model ({type(exc).__name__}: {exc})",
                             p) from exc
    pickled_by = sorted({str(getattr(w.message, "original_sklearn_version", None)
                             or "of unknown version")
                         for w in caught
                         if type(w.message).__name__ == "InconsistentVersionWarning"})
    bundle = _from_payload(payload, p)
    missing = [f for f in bundle.feature_names if f not in (computable or bundle.feature_names)]
    if missing and computable is not None:
        raise ModelError(
            f"the gap model uses {', '.join(missing)}, which cannot be computed here (only "
            f"{', '.join(computable)}); retrain it with --features among those", p)
    _check_probe(bundle, p)
    _warn_other_sklearn(bundle, pickled_by, p)
    _warn_other_pedcli(bundle, p)
    return bundle


def _check_zip(data: bytes, p: Path) -> None:
    """Refuse, before anything is decompressed, a zip whose members would unpack to more
    than a gap model holds (a zip bomb), or that is not a zip at all."""
    try:
        infos = zipfile.ZipFile(io.BytesIO(data)).infolist()
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        raise ModelError(f"not a skops model file ({type(exc).__name__}: {exc})", p) from exc
    schema = next((i.file_size for i in infos if i.filename == "schema.json"), 0)
    total = sum(i.file_size for i in infos)
    if schema > MAX_SCHEMA_BYTES or total > MAX_UNPACKED_BYTES:
        raise ModelError(
            f"not a gap model pedcli wrote: its members unpack to {total / 2**20:.0f} MB "
            f"(schema.json {schema / 2**20:.0f} MB; a gap model is under 1 MB); refusing to "
            "decompress it", p)


def _check_probe(bundle: GapModelBundle, p: Path) -> None:
    """The pipeline's Platt probabilities on rows like its training rows: finite, in [0, 1]
    (a damaged array member loads, then fails or gives NaN at every prediction)."""
    try:
        rows = probe_rows(bundle.training_summary, bundle.feature_names)
    except (TypeError, ValueError, AttributeError):
        rows = np.zeros((4, len(bundle.feature_names)))
    # complete rows: a pipeline without an imputer is a model too (NaN is the caller's care)
    rows = np.where(np.isfinite(rows), rows, 0.0)
    try:
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            proba = np.asarray(bundle.pipeline.predict_proba(bundle.frame(rows)),
                               dtype=np.float64)
    except Exception as exc:  # the pipeline's own arrays do not fit together
        raise ModelError("gap model pipeline fails on rows like its training rows "
                         f"({type(exc).__name__}: {' '.join(str(exc).split())[:200]}); the "
                         "file is damaged: retrain with `pedcli train`", p) from exc
    if proba.ndim != 2 or not np.isfinite(proba).all() or (proba < 0).any() \
            or (proba > 1).any():
        raise ModelError("gap model pipeline gives probabilities that are NaN, infinite or "
                         "outside [0, 1] on rows like its training rows; the file is damaged: "
                         "retrain with `pedcli train`", p)


def _warn_other_sklearn(bundle: GapModelBundle, pickled_by: list[str], p: Path) -> None:
    """One warning naming the file when the model was written by another scikit-learn:
    its estimators may predict differently here (scikit-learn says so itself, in a warning
    of several lines per estimator)."""
    import sklearn

    here = sklearn.__version__
    recorded = bundle.library_versions.get("scikit-learn")
    # the bundle's record may name a release line ("1.9" for 1.9.1): the same line is no other
    line = recorded is not None and here.split(".")[:len(recorded.split("."))] == \
        recorded.split(".")
    other = sorted({*(v for v in pickled_by if v != here),
                    *([recorded] if recorded and not line else [])})
    if other:
        warnings.warn(PedcliWarning(
            f"{p}: gap model written by scikit-learn {', '.join(other)}, this is {here}: its "
            "predictions may differ from the ones it was trained to give; retrain with "
            "`pedcli train`"), stacklevel=3)


def _warn_other_pedcli(bundle: GapModelBundle, p: Path) -> None:
    """One warning naming the file when the model was written by another pedcli version.

    A warning, not a refusal: :data:`FORMAT_VERSION` already refuses a layout this pedcli
    cannot read, and a model of another release loads and predicts; what may differ is how
    that release computed the features it was trained on (the features of the tracks
    predicted here are this release's), which only a retrain settles."""
    from pedcli import __version__

    if bundle.pedcli_version != __version__:
        shown = bundle.pedcli_version.strip()[:40] or "(empty)"
        warnings.warn(PedcliWarning(
            f"{p}: gap model written by pedcli {shown}, this is {__version__}: the features "
            "it was trained on may be computed differently here; retrain with `pedcli "
            "train`"), stacklevel=3)


def _from_payload(payload: Any, p: Path) -> GapModelBundle:
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise ModelError(f"not a pedcli gap model (expected format {FORMAT!r})", p)
    if payload.get("format_version") != FORMAT_VERSION:
        raise ModelError(
            f"gap model format version {payload.get('format_version')} is not supported; "
            f"expected {FORMAT_VERSION} (retrain with this pedcli)", p)
    names = [f.name for f in fields(GapModelBundle)]
    required = ["pipeline", "feature_names", "protocol", "training_summary", "pedcli_version",
                "decision_threshold", "accept_proba_threshold"]
    missing = [n for n in required if n not in payload]
    if missing:
        raise ModelError(f"gap model lacks {', '.join(missing)}", p)
    kwargs = {n: payload[n] for n in names if n in payload}
    pipe = kwargs["pipeline"]
    if not hasattr(pipe, "predict_proba") or not hasattr(pipe, "classes_"):
        raise ModelError("gap model pipeline is not a fitted classifier with predict_proba", p)
    classes = list(getattr(pipe, "classes_", []))
    if len(classes) != 2 or not all(isinstance(c, (bool, np.bool_, int, np.integer))
                                    and c in (0, 1) for c in classes):
        shown = ", ".join(repr(c.item() if isinstance(c, np.generic) else c) for c in classes)
        raise ModelError(f"gap model pipeline classes are [{shown}]; a gap model has two, "
                         "False/True (or 0/1): rejected and accepted", p)
    feats = kwargs["feature_names"]
    if not isinstance(feats, list) or not all(isinstance(s, str) for s in feats):
        raise ModelError("gap model feature_names is not a list of column names", p)
    if len(set(feats)) != len(feats):
        raise ModelError("gap model feature_names names a column twice", p)
    for key in ("protocol", "training_summary"):
        if not isinstance(kwargs[key], dict):
            raise ModelError(f"gap model {key} is not a mapping (found "
                             f"{type(kwargs[key]).__name__})", p)
    if not isinstance(kwargs["pedcli_version"], str):
        raise ModelError("gap model pedcli_version is not text (found "
                         f"{type(kwargs['pedcli_version']).__name__})", p)
    versions = kwargs.get("library_versions", {})
    if not isinstance(versions, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                                 for k, v in versions.items()):
        raise ModelError("gap model library_versions is not a mapping of library names to "
                         "version texts", p)
    n_in = getattr(pipe, "n_features_in_", len(feats))
    if n_in != len(feats):
        raise ModelError(
            f"gap model pipeline expects {n_in} features but lists {len(feats)}", p)
    fitted = [str(c) for c in getattr(pipe, "feature_names_in_", [])]
    if not fitted:
        raise ModelError("the gap model was fitted without column names (an array); retrain "
                         "it with `pedcli train`", p)
    if fitted != feats:
        raise ModelError(f"gap model pipeline was fitted on the columns {', '.join(fitted)}, "
                         f"not its feature_names {', '.join(feats)}", p)
    for key in ("decision_threshold", "accept_proba_threshold"):
        v = kwargs[key]
        if not _finite(v):
            raise ModelError(f"gap model {key} is not a finite number: {v!r}", p)
    if not 0.0 < kwargs["accept_proba_threshold"] < 1.0:
        raise ModelError("gap model accept_proba_threshold is not a probability in (0, 1)", p)
    # the crossing-start distributions: t_cross = loc + Exp(rate), v_start ~ N(mean, sd)
    limits = {"t_cross_rate_per_s": (1.0 / MAX_DELAY_S, math.inf, "a rate per second, > 0"),
              "t_cross_loc_s": (0.0, MAX_DELAY_S, f"a delay in [0, {MAX_DELAY_S:g}] s"),
              "v_start_mean_mps": (0.0, MAX_SPEED_MPS, f"a speed in [0, {MAX_SPEED_MPS}] m/s"),
              "v_start_sd_mps": (0.0, MAX_SPEED_MPS, f"a spread in [0, {MAX_SPEED_MPS}] m/s")}
    for key, (lo, hi, what) in limits.items():
        v = kwargs.get(key)
        if v is None:
            continue
        if not _finite(v):
            raise ModelError(f"gap model {key} is not a finite number: {v!r}", p)
        if not lo <= v <= hi:
            raise ModelError(f"gap model {key} is {v!r}; expected {what}", p)
    return GapModelBundle(**kwargs)


def _finite(v: Any) -> bool:
    """A finite real number (not a bool: ``True`` is an int to Python, not a threshold)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _plain(obj: Any) -> Any:
    """Convert numpy scalars/arrays in metadata to builtins (skops stores those as JSON)."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


_NPY = re.compile(r"^\d+\.npy$")


def _canonical_zip(raw: bytes) -> bytes:
    """Rewrite a skops zip so equal objects give equal bytes.

    skops names array members and memo ids after Python ``id()`` values and stamps members
    with the current time; both are renumbered in first-use order and the time is fixed.
    The mapping is one-to-one, so the loaded objects (shared references included) are
    unchanged.
    """
    zin = zipfile.ZipFile(io.BytesIO(raw))
    schema = json.loads(zin.read("schema.json"))
    id_map: dict[int, int] = {}
    file_map: dict[str, str] = {}

    def walk(node: Any) -> None:
        if isinstance(node, dict):
            for key, value in node.items():
                if key == "__id__" and isinstance(value, int):
                    node[key] = id_map.setdefault(value, len(id_map) + 1)
                elif key == "file" and isinstance(value, str) and _NPY.match(value):
                    node[key] = file_map.setdefault(value, f"{len(file_map) + 1:06d}.npy")
                else:
                    walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    walk(schema)
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as zout:
        members = {"schema.json": json.dumps(schema, indent=2).encode("utf-8")}
        for info in zin.infolist():
            if info.filename == "schema.json":
                continue
            new_name = file_map.get(info.filename)
            if new_name is None:
                raise ModelError(f"skops wrote an unexpected member {info.filename!r}")
            members[new_name] = zin.read(info.filename)
        for name in sorted(members):
            zi = zipfile.ZipInfo(name, date_time=_FIXED_ZIP_TIME)
            zi.compress_type = zipfile.ZIP_STORED
            zi.external_attr = 0o644 << 16
            zout.writestr(zi, members[name])
    return out.getvalue()
