"""Round 9 of the hostile-input generator (docs/reliability.md, round 9).

What rounds 1-8 left out, added to ``hostile.cases``:

- gap models written by other pedcli or scikit-learn versions or by hand (``model9``: the
  bundle's version keys missing or other, its pipeline fitted on other columns, another
  estimator type, untrusted types, zipped wrong, members damaged, thresholds and the
  crossing-start distributions out of range), gaps tables written by other pedcli versions
  (``gaps9``: another ``pedcli_version`` / table name in the footer, no pedcli footer);
- files a valid run opens that no earlier round damaged (``EXTRA_FILES``, formats ending in
  ``9``: predict's gaze and truth tables, report's other figures and ``params.json``, the
  input folders' manifests);
- on every file of every command: other encodings (UTF-16 BE, a Latin-1 no-break space, a
  cp1252 dash), NaN / -inf / 1.8e308 in the first or last row of every numeric column and
  int64 overflow in integer columns, duplicated / swapped / backwards / equal time stamps,
  empty-but-valid JSON, a 16 MB line, the file replaced while the command runs (at its
  second open: renamed over, or rewritten in place);
- cases that are not a damaged file (target ``@...``, run by :func:`check_special`):
  arguments (duplicated models or features), a stage failing inside ``pedcli run`` (one
  line, not two), ``--set`` overrides of the wrong type (the tiny pipeline run, and
  ``pipelines/paper.yaml --dry-run``), inputs and ``--out`` under names with spaces, a
  newline, a tab, unicode, a leading dash; permissions (run as ``nobody``: an unreadable
  input file or folder, a read-only ``--out``); a dead run's staging folder whose pid now
  belongs to a live process.

Families (``hostile.EXPECT``) besides the earlier ones: ``model_refuse`` / ``model_same`` /
``model_tell`` (refused or warned, never read silently), ``replaced`` (refused, or the
outputs and the input hashes they record are those of one version of the file), ``args``,
``names`` (the outputs of the valid run), ``perm``, ``stale`` (after the run no staging
folder of a dead run is left).
"""

from __future__ import annotations

import contextlib
import ctypes
import io
import json
import os
import shutil
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pyarrow as pa
import pyarrow.parquet as pq

from pedcli import __version__
from tests.reliability.hostile7 import _csv_rows, _csv_write

if TYPE_CHECKING:
    from tests.reliability.hostile import Case, Outcome

Mutate = Callable[[Path], None]

EXTRA_FILES: dict[str, dict[str, str]] = {
    "features": {"tracks/.pedcli-outputs.json": "manifest9"},
    "predict": {"tracks/gaze.parquet": "parquet9", "tracks/truth_actions.parquet": "parquet9",
                "tracks/.pedcli-outputs.json": "manifest9"},
    "evaluate": {"predictions/.pedcli-outputs.json": "manifest9"},
    "compare": {"features/.pedcli-outputs.json": "manifest9"},
    "report": {"results/evaluation/params.json": "json9",
               "results/evaluation/error_by_state.png": "png9",
               "results/comparison/acceptance_curve.png": "png9",
               "results/comparison/walking_speed.png": "png9"},
}
# the main input of each command: replaced while the command runs
REPLACED = {"ingest-csv": "logs/session/pedestrian.csv", "features": "tracks/pedestrians.parquet",
            "train-csv": "gaps/gaps.csv", "train-parquet": "gaps/gaps.parquet",
            "predict": "tracks/pedestrians.parquet", "evaluate": "predictions/predictions.parquet",
            "compare": "features/gaps.parquet", "compare-reference": "reference/ref.yaml",
            "report": "results/comparison/comparison.json",
            "convert-dut": "dut/intersection_02_traj_ped_filtered.csv",
            "convert-tracks": "tracks-src/ped.csv", "simulate": "params/params.json"}
TIME_COLUMNS = ("t_s", "frame", "gap_start_s", "origin_s", "start_s", "time_s")
TEXT_FORMATS = {"csv", "json", "yaml", "pipeline", "ros2map", "ratio", "json9", "manifest9"}


# ---------------------------------------------------------------- text
def _recode(fn: Callable[[str], str], encoding: str) -> Mutate:
    def apply(p: Path) -> None:
        p.write_bytes(fn(p.read_text(encoding="utf-8")).encode(encoding))
    return apply


def _first_number(text: str, new: Callable[[str], str]) -> str:
    """``text`` with its first number after the first line (a data cell, a JSON/YAML
    value) passed through ``new``."""
    import re

    start = text.find("\n") + 1 if text.count("\n") > 1 else 0
    m = re.compile(r"(?<![\w.])\d+\.\d+").search(text, start)
    if m is None:
        return text
    return text[:m.start()] + new(m.group()) + text[m.end():]


def text9(fmt: str) -> dict[str, tuple[str, Mutate]]:
    # a CSV's first number after its header is a cell; a JSON or YAML file's may be in prose
    cell = "text" if fmt == "csv" else "json"

    def nbsp(num: str) -> str:
        whole, frac = num.split(".")
        return (whole[:-3] + "\u00a0" + whole[-3:] if len(whole) > 3 else "1\u00a0" + whole) \
            + "." + frac
    return {
        "UTF-16 BE with BOM": ("text", _recode(lambda t: "\ufeff" + t, "utf-16-be")),
        "a Latin-1 no-break space inside a number": ("text", _recode(
            lambda t: _first_number(t, nbsp), "latin-1")),
        "a cp1252 en dash as the minus of a number": ("text", _recode(
            lambda t: _first_number(t, lambda n: "\u2013" + n), "cp1252")),
        "a UTF-8 no-break space inside a number": (cell, _recode(
            lambda t: _first_number(t, nbsp), "utf-8")),
    }


def long_line9(fmt: str) -> dict[str, tuple[str, Mutate]]:
    big = 16 * 2**20

    def csv_cell(p: Path) -> None:
        h, b = _csv_rows(p)
        if b:
            b[len(b) // 2][-1] = "7" * big
        _csv_write(p, h, b)

    def json_leaf(p: Path) -> None:
        doc = json.loads(p.read_text(encoding="utf-8"))
        if isinstance(doc, dict):
            doc["note"] = "x" * big
        p.write_text(json.dumps(doc), encoding="utf-8")

    def no_newline(p: Path) -> None:  # the whole file on one line: every newline a space
        p.write_bytes(p.read_bytes().replace(b"\r", b"").replace(b"\n", b" ") + b" " * big)
    out = {"a 16 MB line (the file without line breaks)": ("text", no_newline)}
    if fmt == "csv":
        out["a 16 MB cell"] = ("table", csv_cell)
    elif fmt in ("json", "json9"):
        out["a 16 MB string under an unknown key"] = ("json", json_leaf)
    return out


# ---------------------------------------------------------------- CSV / Parquet values
def _is_num(cells: list[str]) -> bool:
    try:
        [float(c) for c in cells if c != ""]
    except ValueError:
        return False
    return any(c != "" for c in cells)


def _is_int(cells: list[str]) -> bool:
    return _is_num(cells) and all(c.lstrip("-").isdigit() for c in cells if c)


def csv_values9(p: Path) -> dict[str, tuple[str, Mutate]]:
    h, b = _csv_rows(p)
    if not b:
        return {}
    cols = [i for i in range(len(h)) if _is_num([r[i] for r in b if i < len(r)])][:5]

    def cell(i: int, row: int, value: str) -> Mutate:
        def apply(q: Path) -> None:
            hh, bb = _csv_rows(q)
            if i < len(bb[row]):
                bb[row][i] = value
            _csv_write(q, hh, bb)
        return apply
    out: dict[str, tuple[str, Mutate]] = {}
    for i in cols:
        n = h[i]
        out[f"NaN in the first row of column {n}"] = ("table", cell(i, 0, "NaN"))
        out[f"-inf in the last row of column {n}"] = ("table", cell(i, -1, "-inf"))
        out[f"1.8e308 (beyond a double) in column {n}"] = ("table", cell(i, len(b) // 2,
                                                                         "1.8e308"))
        if _is_int([r[i] for r in b if i < len(r)]):
            out[f"2**64 (beyond int64) in column {n}"] = ("table", cell(i, len(b) // 2,
                                                                        str(2**64)))
    t = next((i for i, n in enumerate(h) if n in TIME_COLUMNS), None)
    if t is not None and len(b) > 3:
        out.update(_time_edits_csv(t))
    return out


def _time_edits_csv(t: int) -> dict[str, tuple[str, Mutate]]:
    def edit(fn: Callable[[list[list[str]]], list[list[str]]]) -> Mutate:
        def apply(q: Path) -> None:
            hh, bb = _csv_rows(q)
            _csv_write(q, hh, fn(bb))
        return apply

    def swap(b: list[list[str]]) -> list[list[str]]:
        k = len(b) // 2
        b[k][t], b[k + 1][t] = b[k + 1][t], b[k][t]
        return b

    def back(b: list[list[str]]) -> list[list[str]]:
        b[-1][t] = b[0][t]
        return b

    def equal(b: list[list[str]]) -> list[list[str]]:
        for r in b:
            r[t] = b[0][t]
        return b

    def twin(b: list[list[str]]) -> list[list[str]]:  # a second row at one time, other values
        k = len(b) // 2
        other = [c if j == t or not _is_num([c]) else str(float(c) + 0.5)
                 for j, c in enumerate(b[k])]
        return [*b[:k + 1], other, *b[k + 1:]]
    return {"two rows' time stamps swapped": ("table", edit(swap)),
            "the last time stamp back at the first": ("table", edit(back)),
            "every time stamp equal": ("table", edit(equal)),
            "a second row at one time stamp with other values": ("table", edit(twin))}


def _pq(fn: Callable[[pa.Table], pa.Table]) -> Mutate:
    def apply(p: Path) -> None:
        t = pq.read_table(p)
        pq.write_table(fn(t), p)
    return apply


def _set_cell(name: str, row: int, value: Any) -> Callable[[pa.Table], pa.Table]:
    def fn(t: pa.Table) -> pa.Table:
        col = t.column(name).to_pylist()
        col[row] = value
        i = t.schema.get_field_index(name)
        f = t.schema.field(name)
        return t.set_column(i, f, pa.array(col, f.type))
    return fn


def parquet_values9(p: Path) -> dict[str, tuple[str, Mutate]]:
    t = pq.read_table(p)
    if t.num_rows == 0:
        return {}
    out: dict[str, tuple[str, Mutate]] = {}
    floats = [f.name for f in t.schema if pa.types.is_floating(f.type)][:4]
    ints = [f.name for f in t.schema if pa.types.is_integer(f.type)][:2]
    for n in floats:
        out[f"NaN in the first row of column {n}"] = ("table", _pq(_set_cell(n, 0, float("nan"))))
        out[f"-inf in the last row of column {n}"] = ("table", _pq(
            _set_cell(n, t.num_rows - 1, float("-inf"))))
    for n in ints:
        if pa.types.is_signed_integer(t.schema.field(n).type):
            top = 2 ** (t.schema.field(n).type.bit_width - 1) - 1
            out[f"the largest integer in column {n}"] = ("table", _pq(
                _set_cell(n, t.num_rows // 2, top)))
    tc = next((n for n in TIME_COLUMNS if n in t.schema.names), None)
    if tc is not None and t.num_rows > 3:
        out.update(_time_edits_parquet(tc))
    return out


def _time_edits_parquet(tc: str) -> dict[str, tuple[str, Mutate]]:
    def swap(t: pa.Table) -> pa.Table:
        k = t.num_rows // 2
        v = t.column(tc).to_pylist()
        return _set_cell(tc, k + 1, v[k])(_set_cell(tc, k, v[k + 1])(t))

    def back(t: pa.Table) -> pa.Table:
        return _set_cell(tc, t.num_rows - 1, t.column(tc)[0].as_py())(t)

    def equal(t: pa.Table) -> pa.Table:
        f = t.schema.field(tc)
        i = t.schema.get_field_index(tc)
        return t.set_column(i, f, pa.array([t.column(tc)[0].as_py()] * t.num_rows, f.type))

    def twin(t: pa.Table) -> pa.Table:
        k = t.num_rows // 2
        row = t.slice(k, 1)
        for f in row.schema:
            if pa.types.is_floating(f.type) and f.name != tc:
                v = row.column(f.name)[0].as_py()
                if v is not None:
                    row = _set_cell(f.name, 0, v + 0.5)(row)
        return pa.concat_tables([t.slice(0, k + 1), row, t.slice(k + 1)])
    return {"two rows' time stamps swapped": ("table", _pq(swap)),
            "the last time stamp back at the first": ("table", _pq(back)),
            "every time stamp equal": ("table", _pq(equal)),
            "a second row at one time stamp with other values": ("table", _pq(twin))}


def json_empty9(p: Path) -> dict[str, tuple[str, Mutate]]:
    def empty_lists(obj: Any) -> Any:
        if isinstance(obj, dict):
            return {k: empty_lists(v) for k, v in obj.items()}
        if isinstance(obj, list):
            return []
        return obj
    out = {"every list emptied": ("json", lambda q: q.write_text(json.dumps(empty_lists(
        json.loads(q.read_text(encoding="utf-8"))))))}
    return out


# ---------------------------------------------------------------- gap-model bundles
def _payload(p: Path) -> dict[str, Any]:
    import skops.io as sio

    from pedcli.gapmodel.bundle import TRUSTED_TYPES
    payload: dict[str, Any] = sio.loads(p.read_bytes(), trusted=TRUSTED_TYPES)
    return payload


def _dump(p: Path, payload: Any) -> None:
    import skops.io as sio

    p.write_bytes(sio.dumps(payload))


def _edit_payload(fn: Callable[[dict[str, Any]], Any]) -> Mutate:
    def apply(p: Path) -> None:
        _dump(p, fn(_payload(p)))
    return apply


def _key(k: str, value: Any) -> Callable[[dict[str, Any]], dict[str, Any]]:
    def fn(d: dict[str, Any]) -> dict[str, Any]:
        if value is _DROP:
            d.pop(k, None)
        else:
            d[k] = value
        return d
    return fn


_DROP = object()


def _schema_edit(fn: Callable[[Any], Any]) -> Mutate:
    """Edit the skops file's schema.json (the JSON tree of the objects) in place."""
    def apply(p: Path) -> None:
        zin = zipfile.ZipFile(io.BytesIO(p.read_bytes()))
        members = {n: zin.read(n) for n in zin.namelist()}
        members["schema.json"] = json.dumps(fn(json.loads(members["schema.json"]))).encode()
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w") as z:
            for n, data in members.items():
                z.writestr(n, data)
        p.write_bytes(buf.getvalue())
    return apply


def _walk_set(key: str, value: Any) -> Callable[[Any], Any]:
    """Every object's attribute ``key`` (a JsonNode) set to ``value`` (JSON text)."""
    def fn(node: Any) -> Any:
        if isinstance(node, dict):
            for k, v in node.items():
                if k == key and isinstance(v, dict) and v.get("__loader__") == "JsonNode":
                    v["content"] = value
                else:
                    fn(v)
        elif isinstance(node, list):
            for v in node:
                fn(v)
        return node
    return fn


def _other_pipeline(kind: str) -> Callable[[dict[str, Any]], dict[str, Any]]:
    def fn(d: dict[str, Any]) -> dict[str, Any]:
        import numpy as np
        import pandas as pd
        from sklearn.cluster import KMeans
        from sklearn.linear_model import LinearRegression, LogisticRegression
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler

        names = list(d["feature_names"])
        rng = np.random.default_rng(0)
        X = pd.DataFrame(rng.normal(size=(60, len(names))), columns=names)
        y = np.arange(60) % 2 == 0
        if kind == "logreg":
            d["pipeline"] = make_pipeline(StandardScaler(), LogisticRegression()).fit(X, y)
        elif kind == "regressor":
            d["pipeline"] = LinearRegression().fit(X, y.astype(float))
        elif kind == "kmeans":
            d["pipeline"] = KMeans(2, n_init=1, random_state=0).fit(X)
        elif kind == "text classes":
            d["pipeline"] = LogisticRegression().fit(X, np.where(y, "yes", "no"))
        elif kind == "three classes":
            d["pipeline"] = LogisticRegression().fit(X, np.arange(60) % 3)
        elif kind == "other columns":
            Xo = X.set_axis([f"{n}_v1" for n in names], axis=1)
            d["pipeline"] = LogisticRegression().fit(Xo, y)
            d["feature_names"] = list(Xo.columns)
        elif kind == "one column fewer":
            d["pipeline"] = LogisticRegression().fit(X.iloc[:, 1:], y)
            d["feature_names"] = names[1:]
        elif kind == "columns reordered":
            Xr = X[names[::-1]]
            d["pipeline"] = LogisticRegression().fit(Xr, y)
            d["feature_names"] = names[::-1]
        elif kind == "a function transformer (eval)":
            from sklearn.preprocessing import FunctionTransformer
            d["pipeline"] = make_pipeline(FunctionTransformer(eval), LogisticRegression())
        elif kind == "NaN coefficients":
            m = LogisticRegression().fit(X, y)
            m.coef_[:] = np.nan
            d["pipeline"] = m
        return d
    return fn


def model9() -> dict[str, tuple[str, Mutate]]:
    """A gap_model.skops written by other pedcli / scikit-learn versions or by hand."""
    import gzip

    def zipped_again(p: Path) -> None:
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w") as z:
            z.writestr("gap_model.skops", p.read_bytes())
        p.write_bytes(buf.getvalue())

    def member(fn: Callable[[dict[str, bytes]], dict[str, bytes]]) -> Mutate:
        def apply(p: Path) -> None:
            zin = zipfile.ZipFile(io.BytesIO(p.read_bytes()))
            members = fn({n: zin.read(n) for n in zin.namelist()})
            buf = io.BytesIO()
            with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
                for n, data in members.items():
                    z.writestr(n, data)
            p.write_bytes(buf.getvalue())
        return apply

    def first_npy(fn: Callable[[bytes], bytes]) -> Callable[[dict[str, bytes]], dict[str, bytes]]:
        def f(m: dict[str, bytes]) -> dict[str, bytes]:
            # the largest array (the support vectors or their coefficients)
            name = max((n for n in m if n.endswith(".npy")), key=lambda n: len(m[n]))
            m[name] = fn(m[name])
            return m
        return f

    def npy_other_shape(raw: bytes) -> bytes:
        import numpy as np
        a = np.load(io.BytesIO(raw))
        buf = io.BytesIO()
        np.save(buf, a.reshape(-1)[: max(1, a.size // 2)])
        return buf.getvalue()

    def npy_nan(raw: bytes) -> bytes:
        import numpy as np
        a = np.load(io.BytesIO(raw)).astype(np.float64)
        a[...] = np.nan
        buf = io.BytesIO()
        np.save(buf, a)
        return buf.getvalue()

    def npy_object(raw: bytes) -> bytes:
        import numpy as np
        buf = io.BytesIO()
        np.save(buf, np.array([{"a": 1}], dtype=object), allow_pickle=True)
        return buf.getvalue()

    def bomb(m: dict[str, bytes]) -> dict[str, bytes]:
        m["schema.json"] = m["schema.json"] + b" " * (256 * 2**20)
        return m

    sk = "_sklearn_version"
    return {
        # versions
        "format_version missing": ("model_refuse", _edit_payload(_key("format_version", _DROP))),
        "format_version 1 (an older pedcli)": ("model_refuse", _edit_payload(
            _key("format_version", 1))),
        "format_version 3 (a newer pedcli)": ("model_refuse", _edit_payload(
            _key("format_version", 3))),
        "format_version the text '2'": ("model_refuse", _edit_payload(_key("format_version", "2"))),
        "pedcli_version missing": ("model_refuse", _edit_payload(_key("pedcli_version", _DROP))),
        "pedcli_version this pedcli's, written anew (same format)": (
            "model_same", _edit_payload(_key("pedcli_version", __version__))),
        # another release: one warning since round 14 (the layout is format_version's)
        "pedcli_version 9.4.0 (another pedcli, same format)": ("model_tell", _edit_payload(
            _key("pedcli_version", "9.4.0"))),
        "pedcli_version a number": ("model_refuse", _edit_payload(_key("pedcli_version", 7))),
        "library_versions missing": ("model_same", _edit_payload(_key("library_versions", _DROP))),
        "library_versions naming scikit-learn 0.24.2": ("model_tell", _edit_payload(
            lambda d: {**d, "library_versions": {**d.get("library_versions", {}),
                                                 "scikit-learn": "0.24.2"}})),
        "library_versions a list": ("model_refuse", _edit_payload(
            _key("library_versions", ["scikit-learn", "1.0"]))),
        "every estimator pickled by scikit-learn 1.0.2": ("model_tell", _schema_edit(
            _walk_set(sk, json.dumps("1.0.2")))),
        "every estimator's scikit-learn version removed": ("model_tell", _schema_edit(
            _walk_set(sk, json.dumps(None)))),
        "skops protocol 99": ("model_refuse", _schema_edit(lambda s: {**s, "protocol": 99})),
        "skops version 0.1": ("model_same", _schema_edit(lambda s: {**s, "_skops_version": "0.1"})),
        # the estimator
        "a logistic regression in place of the SVM": ("model_any", _edit_payload(
            _other_pipeline("logreg"))),
        "a regressor in place of the classifier": ("model_refuse", _edit_payload(
            _other_pipeline("regressor"))),
        "a KMeans in place of the classifier": ("model_refuse", _edit_payload(
            _other_pipeline("kmeans"))),
        "a classifier of text classes yes/no": ("model_refuse", _edit_payload(
            _other_pipeline("text classes"))),
        "a classifier of three classes": ("model_refuse", _edit_payload(
            _other_pipeline("three classes"))),
        "fitted on other columns (renamed in a later pedcli)": ("model_refuse", _edit_payload(
            _other_pipeline("other columns"))),
        "fitted on one column fewer": ("model_any", _edit_payload(
            _other_pipeline("one column fewer"))),
        "fitted on the columns in another order": ("model_any", _edit_payload(
            _other_pipeline("columns reordered"))),
        "NaN coefficients": ("model_refuse", _edit_payload(_other_pipeline("NaN coefficients"))),
        "the pipeline a dict": ("model_refuse", _edit_payload(_key("pipeline", {"a": 1}))),
        "the pipeline None": ("model_refuse", _edit_payload(_key("pipeline", None))),
        "the payload a list": ("model_refuse", _edit_payload(lambda d: [d])),
        # untrusted types
        "a FunctionTransformer calling eval": ("model_refuse", _edit_payload(
            _other_pipeline("a function transformer (eval)"))),
        "an object of module os, class system": ("model_refuse", _schema_edit(
            lambda s: {**s, "content": {**s["content"], "note": {
                "__class__": "system", "__module__": "os", "__loader__": "ObjectNode",
                "content": {"__class__": "dict", "__module__": "builtins",
                            "__loader__": "DictNode", "content": {}, "key_types": {
                                "__class__": "list", "__module__": "builtins",
                                "__loader__": "ListNode", "content": []}}}}})),
        # values
        "decision_threshold NaN": ("model_refuse", _edit_payload(
            _key("decision_threshold", float("nan")))),
        "decision_threshold true": ("model_refuse", _edit_payload(
            _key("decision_threshold", True))),
        "accept_proba_threshold 1.5": ("model_refuse", _edit_payload(
            _key("accept_proba_threshold", 1.5))),
        "t_cross_rate_per_s 0": ("model_refuse", _edit_payload(_key("t_cross_rate_per_s", 0.0))),
        "t_cross_rate_per_s negative": ("model_refuse", _edit_payload(
            _key("t_cross_rate_per_s", -2.0))),
        "t_cross_loc_s 1e300": ("model_refuse", _edit_payload(_key("t_cross_loc_s", 1e300))),
        "v_start_sd_mps negative": ("model_refuse", _edit_payload(_key("v_start_sd_mps", -1.0))),
        "v_start_mean_mps 1e300": ("model_refuse", _edit_payload(_key("v_start_mean_mps", 1e300))),
        "training_summary text": ("model_refuse", _edit_payload(_key("training_summary", "x"))),
        "training_summary empty": ("model_any", _edit_payload(_key("training_summary", {}))),
        "protocol text": ("model_refuse", _edit_payload(_key("protocol", "x"))),
        "feature_names empty": ("model_refuse", _edit_payload(_key("feature_names", []))),
        # zipped wrong
        "the model zipped again (a zip in a zip)": ("model_refuse", zipped_again),
        "the model gzip-compressed": ("model_refuse", lambda p: p.write_bytes(
            gzip.compress(p.read_bytes(), mtime=0))),
        "members deflated (same)": ("model_same", member(lambda m: m)),
        "schema.json padded to 256 MB (deflated: a zip bomb)": ("model_refuse", member(bomb)),
        "an array member missing": ("model_refuse", member(lambda m: {
            k: v for k, v in m.items() if k != max((n for n in m if n.endswith(".npy")),
                                                  key=lambda n: len(m[n]))})),
        "an array member of another shape": ("model_refuse", member(first_npy(npy_other_shape))),
        "an array member all NaN": ("model_refuse", member(first_npy(npy_nan))),
        "an array member holding a pickled object": ("model_refuse", member(
            first_npy(npy_object))),
        "an empty zip": ("model_refuse", lambda p: p.write_bytes(
            b"PK\x05\x06" + b"\0" * 18)),
        "a pickle file named gap_model.skops": ("model_refuse", lambda p: p.write_bytes(
            b"\x80\x04\x95\x05\x00\x00\x00\x00\x00\x00\x00}\x94.")),
    }


def gaps9(p: Path) -> dict[str, tuple[str, Mutate]]:
    """A gaps table written by another pedcli version (its footer) or another tool."""
    def footer(edit: Callable[[dict[bytes, bytes]], dict[bytes, bytes]]) -> Mutate:
        def apply(q: Path) -> None:
            from pedcli.io.parquet import META_DIGEST, metadata_digest
            t = pq.read_table(q)
            meta = edit(dict(t.schema.metadata or {}))
            if META_DIGEST.encode() in meta:
                plain = {k.decode(): v.decode() for k, v in meta.items()
                         if not k.startswith(b"ARROW:")}
                meta[META_DIGEST.encode()] = metadata_digest(plain, t.schema.names).encode()
            pq.write_table(t.replace_schema_metadata(meta), q)
        return apply

    def pandas_written(q: Path) -> None:
        pq.read_table(q).to_pandas().to_parquet(q, index=False)
    out: dict[str, tuple[str, Mutate]] = {
        "written by pedcli 0.1.0 (its footer)": ("same", footer(
            lambda m: {**m, b"pedcli_version": b"0.1.0"})),
        "written by pandas (no pedcli footer)": ("same", pandas_written),
        "its footer naming another table (crossings)": ("table", footer(
            lambda m: {**m, b"pedcli_table": b"crossings"})),
    }
    if p.suffix == ".parquet" and "gap_start_s" in pq.read_schema(p).names:
        names = pq.read_schema(p).names
        if "crossing_id" in names:
            out["an older table without crossing_id"] = ("table", _pq(
                lambda t: t.drop_columns(["crossing_id"])))
    return out


# ---------------------------------------------------------------- input manifests
def manifest9() -> dict[str, tuple[str, Mutate]]:
    def doc(fn: Callable[[dict[str, Any]], Any]) -> Mutate:
        return lambda p: p.write_text(json.dumps(fn(json.loads(p.read_text()))))
    return {
        "the input's manifest removed": ("same", lambda p: p.unlink()),
        "the input's manifest naming another stage (train)": ("table", doc(
            lambda d: {**d, "stage": "train"})),
        "the input's manifest listing ../../victim.txt": ("same", doc(
            lambda d: {**d, "files": [*d["files"], "../../victim.txt"]})),
        "the input's manifest listing a file that is gone": ("same", doc(
            lambda d: {**d, "files": [*d["files"], "gone.parquet"]})),
        "the input's manifest not JSON": ("same", lambda p: p.write_text("{oops")),
    }


# ---------------------------------------------------------------- replaced during the run
_REPLACE: dict[str, Any] = {}  # the armed replacement (the audit hook reads it)
_HOOKED = [False]


def _hook(event: str, args: tuple[Any, ...]) -> None:
    if event != "open" or not _REPLACE or not isinstance(args[0], (str, os.PathLike)):
        return
    try:
        same = os.path.realpath(args[0]) == _REPLACE["path"]
    except (TypeError, ValueError, OSError):
        return
    if not same:
        return
    _REPLACE["opens"] += 1
    if _REPLACE["opens"] == 2 and not _REPLACE.get("done"):
        _REPLACE["done"] = True
        target = Path(_REPLACE["path"])
        if _REPLACE["how"] == "rename":
            tmp = target.parent.parent / f".{target.name}.replacement"
            tmp.write_bytes(_REPLACE["data"])
            os.replace(tmp, target)
        else:
            with open(os.open(target, os.O_WRONLY | os.O_TRUNC), "wb", closefd=True) as fh:
                fh.write(_REPLACE["data"])


def shorter_version(p: Path) -> bytes:
    """Another valid version of ``p``: its first 60 % of rows (CSV, Parquet), another value
    (JSON, YAML)."""
    if p.suffix == ".parquet":
        t = pq.read_table(p)
        buf = io.BytesIO()
        pq.write_table(t.slice(0, max(1, int(t.num_rows * 0.6))), buf)
        return buf.getvalue()
    if p.suffix == ".csv":
        lines = p.read_bytes().splitlines(keepends=True)
        return b"".join(lines[:max(2, int(len(lines) * 0.6))])
    if p.suffix == ".json":
        doc = json.loads(p.read_text())
        doc["_replaced"] = True
        return json.dumps(doc).encode()
    return p.read_bytes() + b"\n# replaced\n"


def replaced9(path: Path) -> dict[str, tuple[str, Mutate]]:
    if not any(path.as_posix().endswith("/" + t) for t in REPLACED.values()):
        return {}

    def arm(how: str) -> Mutate:
        def apply(p: Path) -> None:
            if not _HOOKED[0]:
                sys.addaudithook(_hook)
                _HOOKED[0] = True
            _REPLACE.clear()
            _REPLACE.update(path=os.path.realpath(p), data=shorter_version(p), how=how,
                            opens=0)
        return apply
    return {"replaced by a shorter version at its second open (renamed over)": (
        "replaced", arm("rename")),
        "rewritten in place at its second open (same inode)": ("replaced", arm("inplace"))}


def disarm() -> None:
    _REPLACE.clear()


# ---------------------------------------------------------------- all file mutations
_CACHE: dict[tuple[str, str], list[tuple[str, str, Mutate]]] = {}


def round9_mutations(path: Path, fmt: str) -> list[tuple[str, str, Mutate]]:
    """(family, name, mutate) of round 9 for a file of format ``fmt`` (made once per file:
    the mutations read the valid file, which does not change)."""
    key = (str(path), fmt)
    if key not in _CACHE:
        _CACHE[key] = _round9_mutations(path, fmt)
    return _CACHE[key]


def _round9_mutations(path: Path, fmt: str) -> list[tuple[str, str, Mutate]]:
    from tests.reliability import hostile8

    out: list[tuple[str, str, Mutate]] = []
    base = fmt[:-1] if fmt.endswith("9") else fmt
    if fmt.endswith("9") and fmt != "manifest9":
        out += hostile8.extra_mutations(path, base)
    found: dict[str, tuple[str, Mutate]] = {}
    if fmt in TEXT_FORMATS and fmt != "manifest9":
        found.update(text9(fmt))
        found.update(long_line9(fmt))
    if base == "csv":
        found.update(csv_values9(path))
    elif base == "parquet":
        found.update(parquet_values9(path))
        if path.name == "gaps.parquet":
            found.update(gaps9(path))
    elif base == "json":
        found.update(json_empty9(path))
    elif fmt == "manifest9":
        found.update(manifest9())
    elif fmt == "binary" and path.suffix == ".skops":
        found.update(model9())
    found.update(replaced9(path))
    return out + [(family, name, m) for name, (family, m) in found.items()]


# ---------------------------------------------------------------- cases that are not a file
ARGS: dict[str, list[tuple[str, list[str]]]] = {
    "train-csv": [("--models logreg,logreg", ["--models", "logreg,logreg"]),
                  ("--models 'logreg, logreg'", ["--models", "logreg, logreg"]),
                  ("--models logreg,,", ["--models", "logreg,,"]),
                  ("--features gaze_ratio,gaze_ratio,wait_time_s",
                   ["--features", "gaze_ratio,gaze_ratio,wait_time_s"])],
    "predict": [("--models hybrid,hybrid", ["--models", "hybrid,hybrid"]),
                ("--models cv,,cv", ["--models", "cv,,cv"]),
                ("--models ''", ["--models", ""]),
                ("--models hybrid,cv,hybrid", ["--models", "hybrid,cv,hybrid"])],
}
NAMES = {"a space": "with space", "a newline": "new\nline", "a tab": "tab\there",
         "unicode (NFC and CJK)": "é日本", "a leading dash": "-dash", "a trailing space": "end ",
         "a backslash and quotes": "b\\s'q\"", "a dollar and braces": "$HOME${x}"}
PERMS = ("an unreadable input file (mode 000)", "an unreadable input folder (mode 000)",
         "--out a read-only folder holding the previous outputs",
         "--out inside a read-only folder",
         "a previous output file read-only (mode 444)")
PERM_FAMILY = {PERMS[0]: "perm", PERMS[1]: "perm", PERMS[2]: "perm", PERMS[3]: "perm",
               PERMS[4]: "same"}
SUB_PERM = "an unreadable sub-folder of the results (mode 000)"  # report: results/evaluation
STAGE_FAIL = {"pedestrian.csv empty": ("logs/session/pedestrian.csv", b""),
              "scene.json not JSON": ("logs/session/scene.json", b"{oops"),
              "vehicles.csv of random bytes": ("logs/session/vehicles.csv",
                                               bytes(range(256)) * 8)}
SETS_RUN = {"--set logs= (empty)": ["logs="],
            "--set logs=a missing folder": ["logs=/nonexistent/x"],
            "--set ingest.workers=two": ["ingest.workers=two"],
            "--set ingest.workers=0": ["ingest.workers=0"],
            "--set features.decision-zone-m=abc": ["features.decision-zone-m=abc"],
            "--set logs=[1, 2]": ["logs=[1, 2]"]}
SETS_PAPER = {"--set seed=abc": ["seed=abc"], "--set seed=1.5": ["seed=1.5"],
              "--set seed=": ["seed="], "--set repeats=-3": ["repeats=-3"],
              "--set participants=1e9": ["participants=1e9"],
              "--set horizon_s=nan": ["horizon_s=nan"], "--set dt_s=inf": ["dt_s=inf"],
              "--set dt_s=0": ["dt_s=0"], "--set dut_horizon_s=-5": ["dut_horizon_s=-5"],
              "--set sim-train.repeats=ten": ["sim-train.repeats=ten"],
              "--set sim.format=csvx": ["sim.format=csvx"],
              "--set seed=[1, 2]": ["seed=[1, 2]"], "--set seed={a: 1}": ["seed={a: 1}"],
              "--set seed=${seed}": ["seed=${seed}"], "--set seed=7 (ok)": ["seed=7"],
              "--set vavi=/dev/zero": ["vavi=/dev/zero"],
              "--set participants=true": ["participants=true"]}
STALE = ("a dead run's staging folder whose pid is now a live process",)

# cases that still break a rule after round 9, each left to the module's owner or documented
# (docs/reliability.md, round 9): the sample test leaves them out
OPEN: frozenset[str] = frozenset()  # none since session 13 (main 7c95e2f had four)


def special_cases(command: str) -> list[tuple[str, str, str]]:
    """(target, mutation, family) of the cases of ``command`` that damage no file."""
    out = [("@args", n, "args") for n, _ in ARGS.get(command, [])]
    if command != "run":
        out += [("@names", f"inputs and --out under a name with {n}", "names") for n in NAMES]
        out += [("@perm", n, PERM_FAMILY[n]) for n in PERMS]
        out += [("@perm", SUB_PERM, "perm")] if command == "report" else []
        out += [("@stale", n, "stale") for n in STALE]
    else:
        out += [("@stage", f"a stage failing: {n}", "pipeline") for n in STAGE_FAIL]
        out += [("@set", n, "pipeline") for n in SETS_RUN]
        out += [("@paper", n, "ok" if "(ok)" in n else "pipeline") for n in SETS_PAPER]
        # the harness writes the pipeline file: a line break or ${x} in its paths is YAML's
        # or the pipeline's own syntax there (refused, naming the file), not a name
        out += [("@names", f"inputs under a name with {n}", "names") for n in NAMES
                if n not in ("a newline", "a dollar and braces")]
    return out


# ---------------------------------------------------------------- running the special cases
class _CapHeader(ctypes.Structure):
    _fields_ = [("version", ctypes.c_uint32), ("pid", ctypes.c_int)]


class _CapData(ctypes.Structure):
    _fields_ = [("effective", ctypes.c_uint32), ("permitted", ctypes.c_uint32),
                ("inheritable", ctypes.c_uint32)]


_DAC = (1 << 1) | (1 << 2)  # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH


@contextlib.contextmanager
def permissions_apply() -> Any:
    """Run the block (this thread) without the capabilities that let root ignore file
    modes: the tests run as root, whom permissions never stop; with them dropped from the
    effective set a mode of 000 or 555 holds for root's own files too (the permitted set
    keeps them, so they are raised again after)."""
    libc = ctypes.CDLL(None, use_errno=True)
    hdr, data = _CapHeader(0x20080522, 0), (_CapData * 2)()
    if libc.capget(ctypes.byref(hdr), data) != 0:
        raise OSError(ctypes.get_errno(), "capget")
    saved = data[0].effective
    data[0].effective &= ~_DAC
    if libc.capset(ctypes.byref(hdr), data) != 0:
        raise OSError(ctypes.get_errno(), "capset")
    try:
        yield
    finally:
        data[0].effective = saved
        libc.capset(ctypes.byref(hdr), data)


def check_special(inputs: Path, root: Path, case: Case, valid: Outcome
                  ) -> tuple[str, list[str], Outcome]:
    """Run a case whose target starts with ``@`` (see :func:`special_cases`)."""
    from tests.reliability import hostile

    kind, name = case.target, case.mutation
    out = root / "out"
    named: tuple[str, ...] = (Path(hostile.COMMANDS[case.command][1](root)[1]).name,)
    previous = None
    if kind == "@args":
        extra = dict(ARGS[case.command])[name]
        outcome = _run_argv(root, case.command, out, extra)
        named = (extra[0],)
    elif kind == "@names":
        weird = root / NAMES[name.rsplit(" with ", 1)[1]] / "x"
        weird.mkdir(parents=True)
        hostile.prepare(inputs, weird, case.command) if case.command != "run" else \
            _prepare_run(inputs, weird)
        outcome = hostile.run(weird, case.command, weird / "out")
    elif kind == "@perm":
        outcome, named, previous = _perm(root, case, valid)
    elif kind == "@stale":
        outcome = _stale(root, case.command, out)
        # the dead run's folder, removed: the one change beside --out a run may make
        outcome.outside_changed = [k for k in outcome.outside_changed
                                   if not k.startswith(".out.1.abcd1234.partial")]
    elif kind == "@stage":
        rel, data = STAGE_FAIL[name.removeprefix("a stage failing: ")]
        (root / rel).write_bytes(data)
        outcome = hostile.run(root, "run", out)
        named = (Path(rel).name,)
    elif kind == "@set":
        outcome = _run_argv(root, "run", out, ["--set", *SETS_RUN[name]])
        named = ("--set", "pipe.yaml", "logs")
    elif kind == "@paper":
        outcome = _paper(root, SETS_PAPER[name])
        named = ("paper.yaml", "--set")
    else:
        raise LookupError(case.id)
    category, problems = hostile.verdict(case, outcome, valid, named, previous)
    if kind == "@names" and category in ("ok", "warned") and valid is not None \
            and outcome.warned == valid.warned \
            and _without_root(outcome.out_files, weird) == _without_root(valid.out_files, root):
        category = "same"  # the tables name their sources: the same files elsewhere
    if kind == "@args":  # fewer models: fewer rows, by request
        problems = [p for p in problems if not p.startswith("silent drop")]
    if kind == "@stage":  # the failed run's record is what this run wrote
        problems = [p for p in problems if p != "output left after a refusal"
                    or set(outcome.out_files) - {"pipeline_run.json", ".pedcli-state.json"}]
    if kind == "@stale" and category != "refused":
        left = [p.name for p in root.glob(".out.*.partial")]
        if left:
            problems.append(f"staging folder of a dead run left: {left[0]}")
    if category not in hostile.EXPECT[case.family]:
        problems.append(f"{category}, expected {' or '.join(sorted(hostile.EXPECT[case.family]))}")
    return category, problems, outcome


def _without_root(files: dict[str, bytes], root: Path) -> dict[str, Any]:
    """The outputs as :func:`hostile._comparable` has them, Parquet tables as rows with
    ``root`` in their texts replaced (a sessions table names its source files)."""
    import html

    from tests.reliability import hostile

    quoted = json.dumps(str(root))[1:-1].encode()  # as a JSON file has it (\t, \u00e9)
    escaped = html.escape(str(root)).encode()  # as report.html has it (&#x27;, &quot;)
    out = hostile._comparable({k: v.replace(str(root).encode(), b"<root>")
                               .replace(quoted, b"<root>").replace(escaped, b"<root>")
                               for k, v in files.items()})
    for k, raw in files.items():
        if k.endswith(".parquet"):
            with contextlib.suppress(OSError, pa.ArrowException):
                rows = pq.read_table(io.BytesIO(raw)).to_pylist()
                out[k] = [{c: v.replace(str(root), "<root>") if isinstance(v, str) else v
                           for c, v in r.items()} for r in rows]
        elif k.endswith(".skops"):  # a zip: its members (the model names its gaps table)
            with contextlib.suppress(zipfile.BadZipFile, OSError):
                z = zipfile.ZipFile(io.BytesIO(raw))
                twice = json.dumps(quoted.decode())[1:-1].encode()  # a JSON text in JSON
                out[k] = {n: z.read(n).replace(str(root).encode(), b"<root>")
                          .replace(twice, b"<root>").replace(quoted, b"<root>")
                          for n in z.namelist()}
    return out


def _prepare_run(inputs: Path, weird: Path) -> None:
    from tests.reliability.hostile import _pipeline_text

    shutil.copytree(inputs / "logs", weird / "logs", symlinks=True)
    (weird / "pipeline").mkdir()
    text = _pipeline_text(weird)
    for p in (weird / "pipeline" / "work", weird / "logs" / "session"):
        text = text.replace(f": {p}\n", f": {json.dumps(str(p))}\n")
    (weird / "pipeline" / "pipe.yaml").write_text(text)


def _run_argv(root: Path, command: str, out: Path, extra: list[str]) -> Outcome:
    from tests.reliability import hostile

    argv = hostile.COMMANDS[command][1]
    saved = hostile.COMMANDS[command]
    hostile.COMMANDS[command] = (saved[0], lambda r: [*_drop_models(argv(r), extra), *extra])
    try:
        return hostile.run(root, command, out)
    finally:
        hostile.COMMANDS[command] = saved


def _drop_models(argv: list[str], extra: list[str]) -> list[str]:
    """``argv`` without the options ``extra`` gives again (``--models`` of train-csv)."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
            continue
        if a in extra[::2] and a.startswith("--"):
            skip = True
            continue
        out.append(a)
    return out


def _perm(root: Path, case: Case, valid: Outcome
          ) -> tuple[Outcome, tuple[str, ...], dict[str, bytes] | None]:
    from tests.reliability import hostile

    argv = hostile.COMMANDS[case.command][1](root)
    out = root / "out"
    first = next(Path(a) for a in argv if a.startswith(str(root)))  # the first path argument
    target = first if first.is_file() else next(
        (q for q in sorted(first.rglob("*")) if q.is_file() and not q.name.startswith(".")),
        first)
    previous = None
    named: tuple[str, ...] = (target.name,)
    for rel, data in (valid.out_files.items() if case.mutation in PERMS[2:] else ()):
        if data not in (b"<dir>", b"<link>"):
            (out / rel).parent.mkdir(parents=True, exist_ok=True)
            (out / rel).write_bytes(data)
    if case.mutation == PERMS[0]:
        target.chmod(0)
    elif case.mutation == PERMS[1]:
        folder = first if first.is_dir() else first.parent
        folder.chmod(0)
        named = (folder.name,)
    elif case.mutation == PERMS[2]:
        for p in [out, *out.rglob("*")]:
            if p.is_dir():
                p.chmod(0o555)
        previous = hostile._tree(out, out / "__none__")
        named = ("out",)
    elif case.mutation == PERMS[3]:
        out = root / "ro" / "out"
        out.parent.mkdir()
        out.parent.chmod(0o555)
        named = ("ro",)
    elif case.mutation == PERMS[4]:
        for p in out.rglob("*"):
            if p.is_file():
                p.chmod(0o444)
    elif case.mutation == SUB_PERM:
        (root / "results" / "evaluation").chmod(0)
        named = ("evaluation",)
    plain = hostile._main

    def limited(main: Callable[[list[str]], Any], args: list[str]) -> int:
        with permissions_apply():
            return plain(main, args)
    hostile._main = limited
    try:
        outcome = hostile.run(root, case.command, out)
    finally:
        hostile._main = plain
        for p in [root, *root.rglob("*")]:
            with contextlib.suppress(OSError):
                if not p.is_symlink():
                    p.chmod(0o755 if p.is_dir() else 0o644)
    return outcome, named, previous


def _stale(root: Path, command: str, out: Path) -> Outcome:
    from tests.reliability import hostile

    # pid 1 is always alive; its (unlocked) staging folder is a dead run's whose pid came back
    stale = root / ".out.1.abcd1234.partial"
    stale.mkdir()
    (stale / "gaps.parquet").write_bytes(b"half-written")
    hour_ago = os.stat(stale).st_mtime - 3600  # the run died an hour ago
    os.utime(stale, (hour_ago, hour_ago))
    return hostile.run(root, command, out)


def _paper(root: Path, sets: list[str]) -> Outcome:
    from tests.reliability import hostile
    from tests.reliability.hostile import REPO

    saved = hostile.COMMANDS["run"]
    pipe = root / "paper" / "paper.yaml"
    pipe.parent.mkdir()
    text = (REPO / "pipelines" / "paper.yaml").read_text()
    text = text.replace("work: results/paper", f"work: {root / 'paper' / 'work'}")
    text = text.replace("../shared/data", str(REPO.parent / "shared" / "data"))
    pipe.write_text(text)
    args: list[str] = []
    for s in sets:
        args += ["--set", s]
    hostile.COMMANDS["run"] = (saved[0], lambda r: ["run", str(pipe), "--dry-run", *args])
    try:
        return hostile.run(root, "run", root / "out")
    finally:
        hostile.COMMANDS["run"] = saved


_VALID_B: dict[str, Outcome] = {}


def judge_replaced(inputs: Path, root: Path, case: Case, outcome: Outcome, valid: Outcome
                   ) -> tuple[str, list[str], Outcome]:
    """A file replaced while its command ran: refused, or outputs (and the SHA-256 they
    record) of one version of it, the first (``valid``) or the replacement."""
    from tests.reliability import hostile

    outcome.outside_changed = [k for k in outcome.outside_changed if k != case.target]
    category, problems = hostile.verdict(case, outcome, valid, hostile.named_file(case))
    if category == "refused":
        return category, problems, outcome
    problems = [p for p in problems if not p.startswith("silent drop")]
    versions = [valid]
    key = f"{case.command}:{case.target}"
    if key not in _VALID_B:
        data = shorter_version(inputs / case.target)
        shutil.rmtree(root)
        root.mkdir()
        hostile.prepare(inputs, root, case.command)
        (root / case.target).write_bytes(data)
        _VALID_B[key] = hostile.run(root, case.command, root / "out")
    versions.append(_VALID_B[key])
    got = hostile._comparable(outcome.out_files)
    match = next((v for v in versions if v.code == 0 and hostile._comparable(v.out_files) == got),
                 None)
    if match is None:
        problems.append(f"outputs of neither version of {Path(case.target).name}")
    elif _digests(outcome.out_files) != _digests(match.out_files):
        problems.append(f"records the SHA-256 of another version of {Path(case.target).name} "
                        "than the one it read")
    return ("same" if match is not None else category), problems, outcome


def _digests(files: dict[str, bytes]) -> dict[str, Any]:
    """Every value of a key naming a SHA-256 in the JSON outputs (path -> value)."""
    found: dict[str, Any] = {}

    def walk(obj: Any, where: str) -> None:
        if isinstance(obj, dict):
            for k, v in obj.items():
                if "sha256" in str(k) and not isinstance(v, (dict, list)):
                    found[f"{where}.{k}"] = v
                else:
                    walk(v, f"{where}.{k}")
        elif isinstance(obj, list):
            for i, v in enumerate(obj):
                walk(v, f"{where}[{i}]")
    for name, raw in files.items():
        if name.endswith(".json") and not name.endswith(".pedcli-state.json"):
            with contextlib.suppress(ValueError):
                walk(json.loads(raw), name)
    return found


def is_round9_file(fmt: str) -> bool:
    return fmt.endswith("9")
