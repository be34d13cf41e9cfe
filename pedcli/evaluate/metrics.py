"""Trajectory prediction metrics by horizon and by the discrete state at the origin.

For a model and a horizon h (s), over the scored origins, with d_k the distance (m) between
the predicted and the measured position k steps ahead of the origin (k*dt <= h):

- ``ade_m``: mean over origins of the mean of d_k over k <= h (most likely future, sample 0);
- ``fde_m``: mean over origins of d at k*dt = h (sample 0);
- ``rmse_m``: sqrt of the mean of d_k^2 over all origins and k <= h (sample 0);
- ``min_ade_m`` / ``min_fde_m``: mean over origins of the smallest ADE / FDE among the
  sampled futures 1..K; a model without sampled futures (the deterministic constant-velocity
  baseline, or K = 0) uses its single future, so there they equal ADE / FDE;
- ``n``: number of origins scored.

Scored origins: those with ground truth at every step up to the largest evaluated horizon
(the same origins on every row of a model, so errors at different horizons are comparable);
origins whose track ends earlier are left out and counted (``n_origins_partial``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from pedcli.errors import InputError, SchemaError
from pedcli.io.parquet import VERIFY
from pedcli.io.parquet_footer import verify_parquet
from pedcli.plausible import LIMITS
from pedcli.tables import ACTIONS, PREDICTIONS

METRIC_KEYS = ("ade_m", "fde_m", "rmse_m", "min_ade_m", "min_fde_m")


@dataclass
class Futures:
    """Predictions reshaped to one row per future.

    ``origin`` (F,) index of the origin; ``model`` (F,) model name; ``sample`` (F,);
    ``dist_m`` (F, N) distance to the truth (NaN where no truth); ``origin_state`` (n_o,).
    """

    origin: np.ndarray
    model: np.ndarray
    sample: np.ndarray
    dist_m: np.ndarray
    horizons_s: np.ndarray
    origin_state: np.ndarray
    n_origins: int
    sessions: tuple[str, ...] = ()  # the predictions' sessions, sorted


KEY_COLUMNS = ("session_id", "pedestrian_id", "model", "origin_state")


def _codes(col: pa.ChunkedArray) -> tuple[np.ndarray, list[str]]:
    """Integer codes (R,) of a column, numbered in order of first appearance, and the values.

    A dictionary column read from Parquet keeps its codes when they already count up in order
    of appearance (what pyarrow writes); any other column is encoded here.
    """
    if pa.types.is_dictionary(col.type) and col.num_chunks:
        col = col.unify_dictionaries()
        codes = np.concatenate([np.asarray(c.indices.to_numpy(zero_copy_only=False),
                                           dtype=np.int64) for c in col.chunks])
        values = col.chunk(0).dictionary
        first_seen = np.concatenate([[-1], np.maximum.accumulate(codes)[:-1]]) + 1
        if (codes <= first_seen).all() and codes.max(initial=-1) == len(values) - 1:
            return codes, [str(v) for v in values.to_pylist()]
        col = col.cast(values.type)
    enc = pc.dictionary_encode(col).combine_chunks()
    return (np.asarray(enc.indices.to_numpy(zero_copy_only=False), dtype=np.int64),
            [str(v) for v in enc.dictionary.to_pylist()])


def _lex_order(keys: list[np.ndarray]) -> np.ndarray | None:
    """The stable sort of rows by ``keys`` (most significant first); None if already sorted.

    Checking the order costs a few comparisons per row, sorting 13 M rows several seconds;
    `pedcli predict` writes its rows in this order. NaN keys always take the sort.
    """
    n = len(keys[0])
    ordered = not any(k.dtype.kind == "f" and np.isnan(k).any() for k in keys)
    tied = np.ones(max(n - 1, 0), dtype=bool)
    for k in keys:
        if not ordered:
            break
        ordered = not (tied & (k[1:] < k[:-1])).any()
        tied &= k[1:] == k[:-1]
    return None if ordered else np.lexsort(keys[::-1])


def load_futures(path: str | Path) -> Futures:
    """Read predictions.parquet and arrange it as futures x steps."""
    p = Path(path)
    if p.is_dir():
        p = p / "predictions.parquet"
    if not p.exists():
        raise InputError("no such file; expected predictions.parquet from `pedcli predict`", p)
    verify_parquet(p, "predictions")  # a damaged footer can abort or hang pyarrow
    try:
        schema = pq.read_schema(p)
    except (OSError, pa.ArrowException) as exc:
        raise SchemaError(f"cannot read the predictions table: {exc}", p) from exc
    twice = sorted({c for c in schema.names if schema.names.count(c) > 1})
    if twice:
        raise SchemaError(f"predictions table: column(s) {', '.join(twice)} appear more than "
                          "once", p)
    missing = [c for c in PREDICTIONS.columns if c not in schema.names]
    if missing:
        raise SchemaError(f"predictions table: missing column(s) {', '.join(missing)}", p)
    strings = [c for c in KEY_COLUMNS if pa.types.is_string(schema.field(c).type)]
    try:
        tab = pq.read_table(p, columns=[c for c in PREDICTIONS.columns if c != "state"],
                            read_dictionary=strings, **VERIFY)
    except (OSError, pa.ArrowException) as exc:
        raise SchemaError(f"cannot read the predictions table: {exc}", p) from exc
    return futures_from_table(tab, p)


# the numeric columns scored, and the limit of each (m, s; pedcli.plausible)
_CHECKED = {"origin_s": LIMITS["t_s"], "horizon_s": LIMITS["t_s"], "x_m": LIMITS["x_m"],
            "y_m": LIMITS["y_m"], "true_x_m": LIMITS["x_m"], "true_y_m": LIMITS["y_m"]}


def _check_values(tab: pa.Table, path: str | Path | None) -> None:
    """Every position and time finite and within what a scene holds (a missing truth is
    null, never NaN), every origin state one of the automaton's: a NaN prediction would drop
    its origin from the scores, 1e300 m would make them infinite, an unknown state would
    vanish from the by-state table; a null key or sample would be cast to garbage."""
    for field in PREDICTIONS.schema:
        if not field.nullable and field.name in tab.column_names \
                and tab.column(field.name).null_count:
            raise SchemaError(f"predictions table: column {field.name} has "
                              f"{tab.column(field.name).null_count} empty value(s); expected "
                              "none", path)
    for name in ("session_id", "pedestrian_id", "model", "origin_state"):
        typ = tab.column(name).type
        typ = typ.value_type if pa.types.is_dictionary(typ) else typ
        if not (pa.types.is_string(typ) or pa.types.is_large_string(typ)):
            raise SchemaError(f"predictions table: column {name} is not text ({typ})", path)
    for name, limit in _CHECKED.items():
        col = tab.column(name)
        if not pa.types.is_floating(col.type) and not pa.types.is_integer(col.type):
            raise SchemaError(f"predictions table: column {name} is not numeric ({col.type})",
                              path)
        bad = pc.invert(pc.less_equal(pc.abs(col.cast(pa.float64())), limit))
        n = pc.sum(bad.cast(pa.int64())).as_py() or 0  # nulls count as fine (no truth)
        if n:
            row = pc.index(pc.fill_null(bad, False), True).as_py()
            raise SchemaError(f"predictions table: column {name} has {n} value(s) that are "
                              f"NaN, infinite or beyond {limit:g} (row {row}: "
                              f"{col[row].as_py()!r}; metres and seconds)", path)
    states = pc.unique(tab.column("origin_state")).to_pylist()
    unknown = sorted(str(s) for s in states if s not in ACTIONS)
    if unknown:
        raise SchemaError(f"predictions table: origin_state {unknown[0]!r} is not one of "
                          f"{', '.join(ACTIONS)}", path)


def _check_repeats(keys: list[np.ndarray], tab: pa.Table, order: np.ndarray | None,
                   path: str | Path | None) -> None:
    """Refuse two rows with the same future (session, pedestrian, origin, model, sample) and
    horizon; ``keys`` are those columns (codes or values) in sorted row order."""
    same = np.ones(len(keys[0]) - 1, dtype=bool)
    for k in keys:
        same &= k[1:] == k[:-1]
    if same.any():
        i = int(np.argmax(same)) + 1
        row = int(order[i]) if order is not None else i
        r = {c: tab.column(c)[row].as_py() for c in
             ("session_id", "pedestrian_id", "origin_s", "model", "sample", "horizon_s")}
        raise SchemaError(
            f"predictions table: {int(same.sum())} row(s) repeat another row (row {row}: "
            f"session {r['session_id']}, pedestrian {r['pedestrian_id']}, origin "
            f"{r['origin_s']} s, model {r['model']}, sample {r['sample']}, horizon "
            f"{r['horizon_s']} s)", path)


def futures_from_table(tab: pa.Table, path: str | Path | None = None) -> Futures:
    """Arrange a PREDICTIONS table (Arrow) as futures x steps."""
    if tab.num_rows == 0:
        raise InputError("the predictions table is empty: nothing to evaluate", path)
    for i, f in enumerate(tab.schema):  # float32 from another writer: the keys are float64
        if pa.types.is_floating(f.type) and not pa.types.is_float64(f.type):
            tab = tab.set_column(i, pa.field(f.name, pa.float64()),
                                 tab.column(i).cast(pa.float64()))
    _check_values(tab, path)
    sess, session_names = _codes(tab.column("session_id"))
    ped, _ = _codes(tab.column("pedestrian_id"))
    model, model_names = _codes(tab.column("model"))
    ostate, ostate_names = _codes(tab.column("origin_state"))
    origin = tab.column("origin_s").to_numpy()
    sample = tab.column("sample").to_numpy().astype(np.int64)
    hz = tab.column("horizon_s").to_numpy()
    order = _lex_order([sess, ped, origin, model, sample, hz])

    def sort(a: np.ndarray) -> np.ndarray:
        return a if order is None else a[order]

    hz_s = np.round(sort(hz), 6)
    if (sample < 0).any():
        raise SchemaError(f"predictions table: sample is {int(sample.min())} in row "
                          f"{int(np.argmax(sample < 0))}; expected 0 (the most likely future) "
                          "or a positive sample number", path)
    if (hz <= 0).any():
        bad = int(np.argmax(hz <= 0))
        raise SchemaError(f"predictions table: horizon_s is {hz[bad]:g} in row {bad}; a "
                          "horizon is a time after the origin (s > 0)", path)
    _check_repeats([sort(k) for k in (sess, ped, origin, model, sample)] + [hz_s],
                   tab, order, path)
    horizons = np.unique(hz_s)
    N = len(horizons)
    if len(hz) % N:
        raise SchemaError("predictions table: futures do not all have the same horizons", path)
    F = len(hz) // N
    hz2 = hz_s.reshape(F, N)
    if not (hz2 == horizons[None, :]).all():
        raise SchemaError("predictions table: futures do not all have the same horizons", path)
    first = np.arange(0, F * N, N) if order is None else order.reshape(F, N)[:, 0]

    def col(name: str) -> np.ndarray:
        return sort(np.asarray(tab.column(name).to_numpy(zero_copy_only=False),
                               dtype=np.float64)).reshape(F, N)

    dist = np.hypot(col("x_m") - col("true_x_m"), col("y_m") - col("true_y_m"))
    okey = np.column_stack([sess[first], ped[first], origin[first].view(np.int64)])
    _, oidx = np.unique(okey, axis=0, return_inverse=True)
    oidx = oidx.ravel()
    n_o = int(oidx.max()) + 1
    ost = np.empty(n_o, dtype=object)
    ost[oidx] = np.asarray(ostate_names, dtype=object)[ostate[first]]
    return Futures(origin=oidx, model=np.asarray(model_names, dtype=object)[model[first]],
                   sample=sample[first], dist_m=dist, horizons_s=horizons, origin_state=ost,
                   n_origins=n_o, sessions=tuple(sorted(map(str, session_names))))


def eval_horizons(horizons_s: np.ndarray, max_s: float = 10.0) -> list[float]:
    """Whole seconds 1..min(max_s, predicted horizon) that are on the prediction grid."""
    hmax = float(horizons_s.max())
    out = [float(h) for h in range(1, int(np.floor(min(hmax, max_s) + 1e-9)) + 1)
           if np.any(np.abs(horizons_s - h) < 1e-6)]
    return out or [hmax]


def _rows(fut: Futures, horizons: list[float], keep_origin: np.ndarray) -> list[dict]:
    rows = []
    steps = [int(np.flatnonzero(np.abs(fut.horizons_s - h) < 1e-6)[0]) for h in horizons]
    for m in sorted(set(fut.model)):
        sel = (fut.model == m) & keep_origin[fut.origin]
        best = sel & (fut.sample == 0)
        drawn = sel & (fut.sample > 0)
        if not drawn.any():
            drawn = best
        d0 = fut.dist_m[best]
        cums = np.cumsum(d0, axis=1)
        cums2 = np.cumsum(d0 ** 2, axis=1)
        dd = fut.dist_m[drawn]
        cumd = np.cumsum(dd, axis=1)
        o_d = fut.origin[drawn]
        for h, j in zip(horizons, steps, strict=True):
            n = len(d0)
            row = {"model": m, "horizon_s": h, "n": int(n)}
            if n == 0:
                row.update(dict.fromkeys(METRIC_KEYS, float("nan")))
                rows.append(row)
                continue
            row["ade_m"] = float(np.mean(cums[:, j] / (j + 1)))
            row["fde_m"] = float(np.mean(d0[:, j]))
            row["rmse_m"] = float(np.sqrt(np.mean(cums2[:, j] / (j + 1))))
            ade_s = cumd[:, j] / (j + 1)
            fde_s = dd[:, j]
            min_ade = np.full(fut.n_origins, np.inf)
            min_fde = np.full(fut.n_origins, np.inf)
            np.minimum.at(min_ade, o_d, ade_s)
            np.minimum.at(min_fde, o_d, fde_s)
            used = np.isfinite(min_ade)
            row["min_ade_m"] = float(np.mean(min_ade[used]))
            row["min_fde_m"] = float(np.mean(min_fde[used]))
            rows.append(row)
    return rows


@dataclass
class Evaluation:
    protocol: dict
    rows: list[dict]
    rows_by_state: list[dict]
    n_origins_partial: int
    sessions: tuple[str, ...] = ()  # the predictions' sessions, sorted (figure titles)


def evaluate_futures(fut: Futures, history_s: float | None = None,
                     max_horizon_s: float = 10.0) -> Evaluation:
    """Metrics by horizon (1..10 s) for every model, overall and by origin state."""
    horizons = eval_horizons(fut.horizons_s, max_horizon_s)
    last = int(np.flatnonzero(np.abs(fut.horizons_s - horizons[-1]) < 1e-6)[0])
    complete = np.isfinite(fut.dist_m[:, : last + 1]).all(axis=1)
    keep = np.ones(fut.n_origins, dtype=bool)
    np.logical_and.at(keep, fut.origin, complete)
    dt = float(np.round(np.min(np.diff(fut.horizons_s)), 6)) if len(fut.horizons_s) > 1 \
        else float(fut.horizons_s[0])
    protocol = {"dt_s": dt, "horizons_s": horizons, "n_origins": int(keep.sum()),
                "history_s": history_s}
    rows = _rows(fut, horizons, keep)
    by_state = []
    states = [s for s in ACTIONS if s in set(fut.origin_state)]
    for s in states:
        for r in _rows(fut, horizons, keep & (fut.origin_state == s)):
            by_state.append({"origin_state": s, **r})
    return Evaluation(protocol, rows, by_state, int((~keep).sum()), fut.sessions)
