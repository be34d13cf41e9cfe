"""The `predict` stage: tracks (+ gap model) -> predictions.parquet and params.json.

Algorithm 1's loop, per pedestrian: the Kalman filter runs causally over the measurements
(predict to each sample time, update with it); at every origin on the stride grid while the
pedestrian is tracked, the filter state at the origin is the start of an N-step prediction
with each requested model. Predictions from different origins are independent, so they
are computed in batches of origins (vectorised across origins and samples).
"""

from __future__ import annotations

import functools
import json
import warnings
from collections import deque
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from importlib import resources
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa

from pedcli.errors import InputError, ModelError, PedcliWarning
from pedcli.features.inputs import check_samples, check_sessions, session_counts
from pedcli.io.atomic import atomic_outputs
from pedcli.io.jsonio import write_json
from pedcli.io.outdir import check_out
from pedcli.io.parquet import find_table, parquet_writer, read_table
from pedcli.parallel import TaskPool
from pedcli.predict.config import MODELS, PredictConfig
from pedcli.predict.cv import predict_cv
from pedcli.predict.hybrid import GapModel, HybridParams, predict_hybrid
from pedcli.predict.origins import (
    OriginBatch,
    OriginParams,
    SessionInput,
    concat_batches,
    sessions_origins,
)
from pedcli.predict.states import STATE_NAMES
from pedcli.predict.tracking import TrackingParams, TrackReport
from pedcli.provenance import file_sha256, library_versions
from pedcli.tables import (
    GAP_FEATURES,
    GAZE,
    PEDESTRIANS,
    PREDICTIONS,
    SESSIONS,
    TRUTH_ACTIONS,
    TRUTH_GAPS,
    VEHICLES,
)

CHUNK_ORIGINS = 2048
MAX_GROUP_SESSIONS = 64
WRITE_SCHEMA = pa.schema([
    pa.field(f.name, pa.dictionary(pa.int32(), pa.string()), nullable=f.nullable)
    if pa.types.is_string(f.type) else f for f in PREDICTIONS.schema])
DICTIONARY_COLUMNS = ("session_id", "pedestrian_id", "origin_s", "model", "sample", "horizon_s",
                      "state", "origin_state")
DEFAULT_MODEL_RESOURCE = "default_gap_model.skops"


@dataclass
class PredictSummary:
    """What the stage did: counts per model and session, repairs, parameters."""

    n_origins: int
    n_rows: int
    models: list[str]
    origins_by_state: dict[str, int]
    per_session: dict[str, int]
    tracking: dict[str, int]
    n_gap_evaluations: int
    n_accepted_futures: int
    params: dict[str, Any] = field(default_factory=dict)


def default_model_path() -> Path:
    """The gap model shipped with pedcli (package data)."""
    return Path(str(resources.files("pedcli") / "data" / DEFAULT_MODEL_RESOURCE))


def resolve_model_path(model: str | Path | None) -> Path:
    """``MODEL_DIR/gap_model.skops``, a .skops file itself, or the shipped default."""
    if model is None:
        p = default_model_path()
        if not p.is_file():
            raise ModelError("pedcli's default gap model is not installed; pass --model", p)
        return p
    p = Path(model)
    if p.is_dir():
        p = p / "gap_model.skops"
    if not p.is_file():
        raise ModelError("no gap model here; expected gap_model.skops from `pedcli train`", p)
    return p


def check_trained_hash(model_path: Path, sha256: str) -> None:
    """Warn when the ``params.json`` beside a model (``pedcli train``'s) records another
    ``model_sha256``: the model file was replaced or edited after train wrote it (train's
    metrics and notes are not this model's). A folder without it, or without the key
    (trained before it was recorded), is not judged."""
    params = model_path.parent / "params.json"
    if not params.is_file():
        return
    try:
        obj = json.loads(params.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return  # not train's params.json: nothing to compare
    if not isinstance(obj, dict) or obj.get("stage") != "train":
        return
    recorded = obj.get("model_sha256")
    if isinstance(recorded, str) and recorded != sha256:
        warnings.warn(PedcliWarning(
            f"{model_path}: its SHA-256 {sha256[:12]}... is not the {recorded[:12]}... "
            f"that {params} records for the model `pedcli train` wrote there: the model was "
            "replaced or edited since (the metrics beside it are not this model's)"),
            stacklevel=3)


def load_gap_model(path: Path) -> GapModel:
    """Load a gap-model bundle with the gapmodel stage's safe loader."""
    try:
        from pedcli.gapmodel.bundle import load_bundle
    except ImportError as exc:  # pragma: no cover - gapmodel is part of pedcli
        raise ModelError(f"cannot load gap models: {exc}", path) from exc
    bundle: GapModel = load_bundle(path, computable=GAP_FEATURES)  # what the automaton computes
    return bundle


@dataclass(frozen=True)
class _GroupTask:
    """Sessions tracked together; the task reads their rows from ``tracks`` itself."""

    tracks: Path
    sessions: pd.DataFrame  # the SESSIONS rows to read, in order
    origins: OriginParams
    tracking: TrackingParams
    seed: int
    context: bool


def _run_group(task: _GroupTask) -> tuple[list[tuple[OriginBatch, TrackReport]], list[str]]:
    """The group's origins and tracking repairs per session, and the input warnings of
    :func:`check_samples` (returned: a worker process's warnings would be lost)."""
    warned: list[str] = []
    inputs = _read_group(task.tracks, task.sessions, warned)
    return sessions_origins(inputs, task.origins, task.tracking, task.seed,
                            task.context), warned


def _read_group(tracks: Path, sessions: pd.DataFrame, warned: list[str] | None = None
                ) -> list[SessionInput]:
    """Read only these sessions' rows of the ingest tables (Parquet row-group filters);
    what :func:`check_samples` warns about (units, frame, copies) is added to ``warned``."""
    found: list[str] = []
    ids = [str(s) for s in sessions["session_id"]]
    filt = [("session_id", "in", ids)]
    ppath = find_table(tracks, PEDESTRIANS)
    peds = read_table(ppath, PEDESTRIANS, filters=filt)
    found += _check_each_session(peds, PEDESTRIANS.name, ppath)
    vpath = tracks / "vehicles.parquet"
    vehicles = read_table(vpath, VEHICLES, filters=filt) if vpath.exists() else pd.DataFrame(
        columns=VEHICLES.columns)
    found += _check_each_session(vehicles, VEHICLES.name, vpath)
    gpath = tracks / "gaze.parquet"
    gaze = read_table(gpath, GAZE, filters=filt) if gpath.exists() else pd.DataFrame(
        columns=GAZE.columns)
    found += _check_each_session(gaze, GAZE.name, gpath)
    if warned is not None:
        warned += found
    return _session_inputs(peds, vehicles, gaze, sessions)


def _check_each_session(df: pd.DataFrame, name: str, path: Path) -> list[str]:
    """:func:`check_samples` one session at a time, as features checks them: what it finds
    does not depend on which sessions a group holds (--workers), and two sessions with the
    same traffic (a scripted study) are not one session's copies."""
    if not len(df) or "session_id" not in df.columns:
        return check_samples(df, name, path)
    found: list[str] = []
    for _, part in df.groupby("session_id", sort=False, observed=True):
        found += [w for w in check_samples(part, name, path) if w not in found]
    return found


def _session_inputs(peds: pd.DataFrame, vehicles: pd.DataFrame, gaze: pd.DataFrame,
                    sess: pd.DataFrame) -> list[SessionInput]:
    """One input per session of ``sess`` (in its order) that has pedestrian samples."""
    by_p = dict(tuple(peds.groupby("session_id", sort=False)))
    by_v = dict(tuple(vehicles.groupby("session_id", sort=False))) if len(vehicles) else {}
    by_g = dict(tuple(gaze.groupby("session_id", sort=False))) if len(gaze) else {}
    inputs = []
    for _, row in sess.iterrows():
        sid = row["session_id"]
        if sid not in by_p:
            continue
        inputs.append(SessionInput(by_p[sid], by_v.get(sid, vehicles.iloc[0:0]),
                                   by_g.get(sid, gaze.iloc[0:0]), row))
    return inputs


def session_groups(n_sessions: int, workers: int, parallel: bool) -> list[slice]:
    """Contiguous groups of sessions tracked together (one task each).

    At most ``MAX_GROUP_SESSIONS`` per group (a task's inputs and origins stay bounded in
    memory); with several workers or a cluster at least one group per worker (a group has a
    fixed cost: reading its rows of three tables). Grouping never changes a result.
    """
    if n_sessions == 0:
        return []
    n_groups = -(-n_sessions // MAX_GROUP_SESSIONS)
    if parallel:
        n_groups = max(n_groups, max(workers, 1))
    n_groups = min(n_groups, n_sessions)
    edges = np.linspace(0, n_sessions, n_groups + 1).round().astype(int)
    return [slice(int(a), int(b)) for a, b in pairwise(edges)]


@dataclass(frozen=True)
class ModelFile:
    """A gap model file named by its content: each process loads it once
    (:func:`cached_model`), so chunk tasks carry the name, not a pickled model."""

    path: str
    sha256: str


@functools.lru_cache(maxsize=4)
def cached_model(ref: ModelFile) -> GapModel:
    """The gap model of ``ref``, loaded once per process; worker processes forked after the
    stage loaded it inherit the loaded model (and scikit-learn)."""
    return load_gap_model(Path(ref.path))


@dataclass(frozen=True)
class _ChunkTask:
    """One chunk of origins and the gap model (a file reference, or a model given in
    memory, which then travels with the task)."""

    batch: OriginBatch
    models: tuple[str, ...]
    model: GapModel | ModelFile | None
    hybrid: HybridParams


@dataclass
class ChunkResult:
    """Futures of one chunk: ``xy`` (n, F, N, 2), ``state`` (n, F, N), future labels."""

    xy: np.ndarray
    state: np.ndarray
    future_model: list[str]
    future_sample: list[int]
    n_eval: int = 0
    n_accepted: int = 0


def predict_chunk(batch: OriginBatch, models: tuple[str, ...], model: GapModel | None,
                  hp: HybridParams) -> ChunkResult:
    """Run the requested models on a batch of origins; futures in the order cv, hybrid."""
    xys, sts, fm, fs = [], [], [], []
    n_eval = n_acc = 0
    N = hp.n_steps
    if "cv" in models:
        xy = predict_cv(batch, N, hp.dt_s)
        xys.append(xy[:, None])
        sts.append(np.repeat(batch.q0[:, None, None], N, axis=2).astype(np.int8))
        fm.append("cv")
        fs.append(0)
    if "hybrid" in models:
        if model is None:
            raise ModelError("the hybrid model needs a gap model")
        res = predict_hybrid(batch, model, hp)
        xys.append(res.xy_m)
        sts.append(res.state)
        fm += ["hybrid"] * (hp.n_samples + 1)
        fs += list(range(hp.n_samples + 1))
        n_eval, n_acc = res.n_gap_evaluations, res.n_accepted
    return ChunkResult(np.concatenate(xys, axis=1), np.concatenate(sts, axis=1), fm, fs,
                       n_eval, n_acc)


def _run_chunk(task: _ChunkTask) -> tuple[pa.Table, int, int]:
    """Predict one chunk and build its PREDICTIONS rows (in the worker, when parallel)."""
    model = cached_model(task.model) if isinstance(task.model, ModelFile) else task.model
    res = predict_chunk(task.batch, task.models, model, task.hybrid)
    return chunk_table(task.batch, res, task.hybrid.dt_s), res.n_eval, res.n_accepted


def _str_column(values: np.ndarray, repeat: int) -> pa.Array:
    uniq, inv = np.unique(values.astype(str), return_inverse=True)
    idx = pa.array(np.repeat(inv.astype(np.int32), repeat))
    return pa.DictionaryArray.from_arrays(idx, pa.array(uniq.tolist(), pa.string()))


def chunk_table(batch: OriginBatch, res: ChunkResult, dt_s: float) -> pa.Table:
    """The PREDICTIONS rows of one chunk, ordered origin, future (cv, hybrid 0..K), step.

    String columns stay dictionary-encoded (:data:`WRITE_SCHEMA`): half the bytes to send
    from a worker, no strings materialised; the file stores them as Parquet strings (read
    back, the table has the PREDICTIONS schema).
    """
    n, F, N = res.state.shape
    per_origin = F * N
    horizon = np.round(dt_s * np.arange(1, N + 1), 9)
    names = np.asarray(STATE_NAMES)
    model_idx = np.array([MODELS.index(m) for m in res.future_model], dtype=np.int32)
    cols = {
        "session_id": _str_column(batch.session_id, per_origin),
        "pedestrian_id": _str_column(batch.pedestrian_id, per_origin),
        "origin_s": pa.array(np.repeat(batch.origin_s, per_origin)),
        "model": pa.DictionaryArray.from_arrays(
            pa.array(np.tile(np.repeat(model_idx, N), n)),
            pa.array(list(MODELS), pa.string())),
        "sample": pa.array(np.tile(np.repeat(np.array(res.future_sample, np.int32), N), n)),
        "horizon_s": pa.array(np.tile(horizon, n * F)),
        "x_m": pa.array(res.xy[..., 0].ravel()),
        "y_m": pa.array(res.xy[..., 1].ravel()),
        "state": pa.DictionaryArray.from_arrays(
            pa.array(res.state.ravel().astype(np.int32)),
            pa.array(names.tolist(), pa.string())),
        "origin_state": pa.DictionaryArray.from_arrays(
            pa.array(np.repeat(batch.q0.astype(np.int32), per_origin)),
            pa.array(names.tolist(), pa.string())),
        "true_x_m": pa.array(np.repeat(batch.truth_xy_m[:, None, :, 0], F, axis=1).ravel(),
                             from_pandas=True),
        "true_y_m": pa.array(np.repeat(batch.truth_xy_m[:, None, :, 1], F, axis=1).ravel(),
                             from_pandas=True),
    }
    return pa.Table.from_arrays([cols[c] for c in PREDICTIONS.columns], schema=WRITE_SCHEMA)


def plan_groups(tracks: Path, op: OriginParams, tp: TrackingParams, seed: int,
                context: bool, pool: TaskPool) -> list[_GroupTask]:
    """Group tasks (session_id order) over the sessions that have pedestrian samples; each
    reads its own sessions' rows. ``context=False`` (constant velocity only) skips the
    hybrid model's origin context."""
    ppath = find_table(tracks, PEDESTRIANS)
    spath = find_table(tracks, SESSIONS)
    sessions = read_table(spath, SESSIONS)
    check_sessions(sessions, spath)
    sess = sessions.sort_values("session_id", kind="stable").reset_index(drop=True)
    known = set(sess["session_id"].astype(str))
    present = set(session_counts(ppath, PEDESTRIANS, known))
    for spec in (VEHICLES, GAZE):
        if (tracks / f"{spec.name}.parquet").exists():
            session_counts(tracks / f"{spec.name}.parquet", spec, known)
    sess = sess[sess["session_id"].astype(str).isin(present)].reset_index(drop=True)
    return [_GroupTask(tracks, sess.iloc[g], op, tp, seed, context)
            for g in session_groups(len(sess), pool.workers, pool.parallel)]


def build_origins(tracks: Path, op: OriginParams, tp: TrackingParams, seed: int,
                  workers: int = 1, dask_address: str | None = None,
                  on_done: Callable[[int], None] | None = None, context: bool = True,
                  ) -> tuple[OriginBatch, TrackReport, dict[str, int]]:
    """Track every pedestrian of a tracks folder and collect the origins of all sessions
    (in session order): the origins, the tracking repairs, origins per session.

    ``on_done(i)`` is called with the number of sessions done minus one.
    """
    with TaskPool(workers, dask_address) as pool:
        tasks = plan_groups(tracks, op, tp, seed, context, pool)
        return _collect(tasks, [pool.submit(_run_group, t) for t in tasks], op, on_done)


def _task_ids(t: _GroupTask) -> list[str]:
    return [str(sid) for sid in t.sessions["session_id"]]


def _collect(tasks: list[_GroupTask], futures: list[Any], op: OriginParams,
             on_done: Callable[[int], None] | None
             ) -> tuple[OriginBatch, TrackReport, dict[str, int]]:
    """Gather the group results in order: the study's origins, repairs, origins per session."""
    batches: list[OriginBatch] = []
    report = TrackReport()
    per_session: dict[str, int] = {}
    warned: list[str] = []
    for t, f in zip(tasks, futures, strict=True):
        ids = _task_ids(t)
        results, found = f.result()
        warned += [w for w in found if w not in warned]
        for sid, (b, r) in zip(ids, results, strict=True):
            report.add(r)
            per_session[sid] = len(b)
            batches.append(b)
        if on_done is not None:
            on_done(len(per_session) - 1)
    _warn_tracks(warned)
    return concat_batches(batches, op.n_steps, op.max_vehicles), report, per_session


def _warn_tracks(warned: list[str]) -> None:
    """One warning line for what the track checks found (as `pedcli features` says it)."""
    if len(warned) == 1:
        warnings.warn(PedcliWarning(warned[0]), stacklevel=3)
    elif warned:
        warnings.warn(PedcliWarning(
            f"{len(warned)} problems in the tracks (units, frame or copies), first: "
            f"{warned[0]}"), stacklevel=3)


def run_predict(tracks: str | Path, out_dir: str | Path, config: PredictConfig | None = None,
                *, gap_model: GapModel | None = None,
                progress: Callable[[str, int, int], None] | None = None,
                **options: Any) -> PredictSummary:
    """Predict every origin of every pedestrian in ``tracks``; write ``out_dir``.

    ``config`` holds the options (checked here, once); ``options`` are its fields as keyword
    arguments instead (``run_predict(t, o, stride_s=2.0)``). ``gap_model`` (an already loaded
    bundle) overrides ``config.model`` (a path). ``progress(stage, done, total)`` drives
    progress bars. Writes ``predictions.parquet`` (PREDICTIONS schema) and ``params.json``.
    """
    if config is not None and options:
        raise TypeError("run_predict: give a PredictConfig or its fields, not both")
    cfg = (config if config is not None else PredictConfig(**options)).check()
    check_out(out_dir, "predict", inputs=[tracks] if cfg.model is None else [tracks, cfg.model])
    tracks = Path(tracks)
    if not tracks.exists():
        raise InputError("no such tracks folder; expected the output of `pedcli ingest`", tracks)
    if not tracks.is_dir():
        raise InputError("expected a folder holding the ingest tables", tracks)
    # as in features: a missing vehicles table is refused, not read as an empty road
    for spec in (PEDESTRIANS, VEHICLES, GAZE, SESSIONS):
        find_table(tracks, spec)
    model: GapModel | ModelFile | None = gap_model if "hybrid" in cfg.models else None
    model_path = model_hash = None
    if "hybrid" in cfg.models and gap_model is None:
        model_path = resolve_model_path(cfg.model)
        model_hash = file_sha256(model_path)
        check_trained_hash(model_path, model_hash)
        model = ModelFile(str(model_path), model_hash)
    params = {**cfg.params(model_path, model_hash), "data_origin": tracks_origin(tracks),
              "library_versions": library_versions()}
    op = cfg.origins
    # one BLAS thread here too (workers already have one): the matrices are small, and
    # idle BLAS threads spinning on the other core only cost CPU
    with TaskPool(cfg.workers, cfg.dask_address) as pool, _one_blas_thread():
        tasks = plan_groups(tracks, op, cfg.tracking, cfg.seed, "hybrid" in cfg.models, pool)
        n_sess = sum(len(_task_ids(t)) for t in tasks)
        if isinstance(model, ModelFile):  # before the pool forks: workers inherit it
            cached_model(model)
        futures = [pool.submit(_run_group, t) for t in tasks]
        batch, report, per_session = _collect(
            tasks, futures, op, (lambda i: progress("track", i + 1, n_sess)) if progress
            else None)
        if not sum(per_session.values()):
            warnings.warn(PedcliWarning(
                f"{tracks}: no origin to predict from: no track holds {op.history_s:g} s of "
                f"history before an origin (origins every {op.stride_s:g} s)"), stacklevel=2)
        return _predict_and_write(_Origins(batch, report, per_session), pool, out_dir,
                                  cfg, model, params, progress)


def tracks_origin(tracks: Path) -> str:
    """"simulated" when the tracks hold simulator truth rows (``truth_actions`` or
    ``truth_gaps``, which ingest keeps from simulated logs), else "recorded"."""
    for spec in (TRUTH_ACTIONS, TRUTH_GAPS):
        path = tracks / f"{spec.name}.parquet"
        if path.is_file() and len(read_table(path, spec)):
            return "simulated"
    return "recorded"


@dataclass
class _Origins:
    """The study's origins, tracking repairs and origins per session."""

    batch: OriginBatch
    report: TrackReport
    per_session: dict[str, int]


def _one_blas_thread() -> Any:
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - comes with scikit-learn
        import contextlib

        return contextlib.nullcontext()
    return threadpool_limits(1, user_api="blas")


def _predict_and_write(origins: _Origins, pool: TaskPool, out_dir: str | Path,
                       cfg: PredictConfig, model: GapModel | ModelFile | None,
                       params: dict[str, Any],
                       progress: Callable[[str, int, int], None] | None) -> PredictSummary:
    """Predict every chunk of origins (through ``pool``) and write the outputs atomically."""
    batch, report, per_session = origins.batch, origins.report, origins.per_session
    models, hp = cfg.models, cfg.hybrid
    starts = list(range(0, len(batch), CHUNK_ORIGINS))
    ctasks = [_ChunkTask(batch.take(slice(s, s + CHUNK_ORIGINS)), models, model, hp)
              for s in starts]
    n_rows = n_eval = n_acc = 0
    with atomic_outputs(out_dir, "predict") as stage:
        path = stage / "predictions.parquet"
        # dictionary-encode only the low-cardinality columns: trying it on the positions
        # costs a third of the write time and makes the file larger
        with parquet_writer(path, WRITE_SCHEMA, PREDICTIONS,
                            use_dictionary=list(DICTIONARY_COLUMNS)) as writer:
            # chunks are predicted (possibly in parallel, one pool for all) and their
            # tables written in order as they arrive
            # with workers, a writer thread encodes while the next results arrive (Arrow
            # releases the GIL); --workers 1 stays on one core
            with ThreadPoolExecutor(max_workers=1) as write_thread:
                writes: deque[Any] = deque()
                for i, (tab, ne, na) in enumerate(pool.imap(_run_chunk, ctasks)):
                    if pool.parallel:
                        writes.append(write_thread.submit(writer.write_table, tab))
                        while len(writes) > 2:
                            writes.popleft().result()
                    else:
                        writer.write_table(tab)
                    n_rows += tab.num_rows
                    n_eval += ne
                    n_acc += na
                    if progress:
                        progress("predict", i + 1, len(ctasks))
                for w in writes:
                    w.result()
            if not ctasks:
                writer.write_table(WRITE_SCHEMA.empty_table())
        counts = {str(STATE_NAMES[c]): int(np.sum(batch.q0 == c)) for c in range(4)}
        summary = PredictSummary(
            n_origins=len(batch), n_rows=n_rows, models=list(models), origins_by_state=counts,
            per_session=per_session, tracking=vars(report).copy(), n_gap_evaluations=n_eval,
            n_accepted_futures=n_acc, params=params)
        write_json(stage / "params.json", {**params, "summary": {
            "n_origins": summary.n_origins, "n_rows": n_rows, "origins_by_state": counts,
            "origins_per_session": per_session, "tracking_repairs": summary.tracking,
            "n_gap_evaluations": n_eval, "n_accepted_futures": n_acc}})
    return summary
