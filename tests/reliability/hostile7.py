"""Round 7 of the hostile-input generator (docs/reliability.md, round 7).

New classes of hostile input, over every command and input format, added to
``hostile.mutations_of`` (``round7_mutations``) and, for every command, the places where its
``--out`` cannot be written (``OUT_PLACES``, target ``hostile.OUT``; ``out_path`` makes
them). Families (``hostile.EXPECT``): ``out`` must be refused with one line naming the
place and leave a previous ``--out`` as it was; ``units`` (positions or times in other units)
refused or warned, never read as metres and seconds.
"""

from __future__ import annotations

import csv
import gzip
import io
import json
import os
import re
import shutil
import unicodedata
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

if TYPE_CHECKING:
    from tests.reliability.hostile import Case, Outcome

Mutate = Callable[[Path], None]

# --out places nothing can be written to (tests run as root: permissions do not stop it)
OUT_PLACES = (
    "--out under a regular file",
    "--out under /proc",
    "--out in /proc/self",
    "--out a symlink into /proc/self",
    "--out /dev/full (a device)",
    "--out with a 300-byte name",
    "--out holding a folder where an output file goes",
    "--out holding a file where an output folder goes",
)
# a pipeline's work (pedcli run has no --out)
RUN_OUT_PLACES = OUT_PLACES[:6]


def out_path(case: Case, root: Path, valid: Outcome) -> tuple[Path, tuple[str, ...]]:
    """Make the place ``case`` names under ``root`` and return it (what ``--out`` is given)
    with the names one of which the refusal must hold. For ``pedcli run`` the pipeline's
    ``work`` is pointed there (the refusal names the pipeline file)."""
    name = case.mutation
    if name == "--out under a regular file":
        (root / "afile").write_text("a file, not a folder\n")
        out = root / "afile" / "out"
    elif name == "--out under /proc":
        out = Path("/proc/pedcli-hostile/out")
    elif name == "--out in /proc/self":
        out = Path("/proc/self/pedcli-hostile")
    elif name == "--out a symlink into /proc/self":
        out = root / "out"
        out.symlink_to("/proc/self/fdinfo")
    elif name == "--out /dev/full (a device)":
        out = Path("/dev/full")
    elif name == "--out with a 300-byte name":
        out = root / ("o" * 300)
    else:
        out = root / "out"
        files = sorted(k for k in valid.out_files if valid.out_files[k] not in (b"<dir>",
                                                                                b"<link>"))
        for rel in files:
            (out / rel).parent.mkdir(parents=True, exist_ok=True)
            (out / rel).write_bytes(valid.out_files[rel])
        if name == "--out holding a folder where an output file goes":
            first = next(k for k in files if not k.startswith("."))
            (out / first).unlink()
            (out / first).mkdir()
            (out / first / "kept.txt").write_text("the user's\n")
        else:
            nested = [k for k in files if "/" in k]
            target = nested[0].split("/")[0] if nested else None
            if target is None:  # no sub-folder among the outputs: one it would write into
                target = files[0]
            else:
                shutil.rmtree(out / target)
            (out / target).unlink(missing_ok=True)
            (out / target).write_text("a file where a folder goes\n")
            if not nested:
                (out / target).unlink()
                (out / target).mkdir()  # then the same as a folder in place of a file
    if case.command == "run":
        pipe = root / "pipeline" / "pipe.yaml"
        text = pipe.read_text()
        pipe.write_text(text.replace(f"work: {root / 'pipeline' / 'work'}",
                                     f"work: {out}", 1))
        return out, ("pipe.yaml",)
    return out, (str(out),)


# ---------------------------------------------------------------- text, any format
def _bytes(fn: Callable[[bytes], bytes]) -> Mutate:
    def apply(p: Path) -> None:
        p.write_bytes(fn(p.read_bytes()))
    return apply


def _text(fn: Callable[[str], str]) -> Mutate:
    def apply(p: Path) -> None:
        p.write_text(fn(p.read_text(encoding="utf-8")), encoding="utf-8", newline="")
    return apply


def _mixed_endings(t: str) -> str:
    lines = t.split("\n")
    return "".join(ln + ("\r\n" if k % 2 else "\n") for k, ln in enumerate(lines[:-1])) \
        + lines[-1]


def _first_word(t: str, fn: Callable[[str], str]) -> str:
    m = re.search(r"[A-Za-z_]+", t)
    return t if m is None else t[:m.start()] + fn(m.group()) + t[m.end():]


TEXT7: dict[str, tuple[str, Mutate]] = {
    # family "same": a reader must take these as the valid file
    "mixed line ends (CRLF and LF)": ("same", _text(_mixed_endings)),
    "blank lines at the end": ("same", _text(lambda t: t.rstrip("\n") + "\n\n\n")),
    # family "text": refused, warned or read as the valid file, never other values
    "CR line ends (classic Mac)": ("text", _text(lambda t: t.replace("\n", "\r"))),
    "UTF-8 BOM twice": ("text", _bytes(lambda b: b"\xef\xbb\xbf\xef\xbb\xbf" + b)),
    "UTF-32": ("text", _bytes(lambda b: b.decode("utf-8").encode("utf-32"))),
    "a BOM in the middle (two files joined)": ("text", _bytes(
        lambda b: b[:len(b) // 2] + b"\xef\xbb\xbf" + b[len(b) // 2:])),
    "an overlong UTF-8 sequence": ("text", _bytes(
        lambda b: b[:len(b) // 3] + b"\xc0\xaf" + b[len(b) // 3:])),
    "a UTF-16 surrogate encoded in UTF-8": ("text", _bytes(
        lambda b: b[:len(b) // 3] + b"\xed\xa0\x80" + b[len(b) // 3:])),
    "a zero-width space in the first name": ("text", _text(
        lambda t: _first_word(t, lambda w: w[:1] + "\u200b" + w[1:]))),
    "the first name in NFD-decomposed accents": ("text", _text(
        lambda t: _first_word(t, lambda w: w + "e\u0301"))),
    "a form feed and a vertical tab in the middle": ("text", _text(
        lambda t: t[:len(t) // 2] + "\f\v" + t[len(t) // 2:])),
    "only whitespace": ("bytes", _text(lambda t: " \n\t\n")),
    "only a BOM": ("bytes", _bytes(lambda b: b"\xef\xbb\xbf")),
    "gzip-compressed contents": ("bytes", _bytes(lambda b: gzip.compress(b, mtime=0))),
    "a 1 MB line appended": ("text", _text(lambda t: t + "x" * 2**20 + "\n")),
}


def _binary7() -> dict[str, tuple[str, Mutate]]:
    return {"gzip-compressed contents": ("bytes", _bytes(lambda b: gzip.compress(b, mtime=0))),
            "only zeros, same size": ("bytes", _bytes(lambda b: bytes(len(b)))),
            "a second copy appended": ("bytes", _bytes(lambda b: b + b))}


# ---------------------------------------------------------------- CSV
def _csv_rows(p: Path) -> tuple[list[str], list[list[str]]]:
    rows = list(csv.reader(io.StringIO(p.read_text(encoding="utf-8"))))
    return rows[0], rows[1:]


def _csv_write(p: Path, header: list[str], body: list[list[str]]) -> None:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows([header, *body])
    p.write_text(buf.getvalue(), encoding="utf-8")


def _csv(fn: Callable[[list[str], list[list[str]]], None]) -> Mutate:
    def apply(p: Path) -> None:
        header, body = _csv_rows(p)
        fn(header, body)
        _csv_write(p, header, body)
    return apply


def _numeric_col(cells: list[str]) -> bool:
    try:
        [float(c) for c in cells if c]
    except ValueError:
        return False
    return any(cells)


def _set_mid(col: int, value: str) -> Callable[[list[str], list[list[str]]], None]:
    def fn(h: list[str], b: list[list[str]]) -> None:
        b[len(b) // 2][col] = value
    return fn


def _each(col: int, fn: Callable[[str], str]) -> Callable[[list[str], list[list[str]]], None]:
    def edit(h: list[str], b: list[list[str]]) -> None:
        for r in b:
            if col < len(r) and r[col]:
                r[col] = fn(r[col])
    return edit


NUMBER_SPELLINGS = {  # how other tools write a number, or no number (family "table")
    "NA": "NA", "NULL": "NULL", "#N/A": "#N/A", "a dash": "-", "#VALUE!": "#VALUE!",
    "TRUE": "TRUE", "1_000.5 (underscores)": "1_000.5", "0x1p3 (hex float)": "0x1p3",
    "full-width digits": "\uff11\uff12.\uff15", "1e-320 (subnormal)": "1e-320",
    "-0.0": "-0.0", "+1.5 and .5": "+.5", "a 100 kB number": "1" * 100_000,
    "ISO date": "2024-01-01T12:00:00",
}


def csv7(p: Path) -> dict[str, tuple[str, Mutate]]:
    header, body = _csv_rows(p)
    numeric = [i for i in range(len(header)) if _numeric_col([r[i] for r in body if i < len(r)])]
    text = [i for i in range(len(header)) if i not in numeric
            and any(r[i] for r in body if i < len(r))]
    out: dict[str, tuple[str, Mutate]] = {}
    for i in numeric[:4]:
        for kind, value in NUMBER_SPELLINGS.items():
            out[f"{kind} in column {header[i]}"] = ("table", _csv(_set_mid(i, value)))
    for i in text[:2]:
        name = header[i]
        out[f"unicode ids in column {name} (accent, emoji, right-to-left mark)"] = (
            "table", _csv(_each(i, lambda c: c + "é🚶\u200f")))
        out[f"ids with leading zeros in column {name}"] = ("table", _csv(_each(
            i, lambda c: "00" + c)))
        out[f"a 10 kB id in column {name}"] = ("table", _csv(_set_mid(i, "x" * 10_000)))
        out[f"a line break inside a quoted cell of column {name}"] = (
            "table", _csv(_set_mid(i, "a\nb")))
    out["an unterminated quote"] = ("text", _text(
        lambda t: t[:t.index("\n") + 1] + '"' + t[t.index("\n") + 1:]))
    out["header names with spaces around"] = ("text", _text(
        lambda t: ",".join(f" {c} " for c in t[:t.index("\n")].split(",")) + t[t.index("\n"):]))
    out["rows sorted by id then time"] = ("table", _csv(
        lambda h, b: b.sort(key=lambda r: tuple(r[k] for k in text[:1]))))
    return out


def _moves(p: Path) -> bool:
    """Whether the file's agents move fast enough for x100 to be beyond physics: the
    median moving speed above 0.2 m/s (pedcli.io.motion; DUT frames at 23.98 fps)."""
    import numpy as np
    import pandas as pd

    from pedcli.io.motion import moving_speeds

    df = pd.read_csv(p)
    t = df["t_s"] if "t_s" in df else df["frame"] / 23.98 if "frame" in df else None
    ids = next((df[c] for c in ("pedestrian_id", "vehicle_id", "id") if c in df), None)
    xs = next((c for c in ("x", "x_est") if c in df), None)
    ys = next((c for c in ("y", "y_est") if c in df), None)
    if t is None or ids is None or xs is None or ys is None:
        return False
    v = moving_speeds(t.to_numpy(), ids.astype(str).to_numpy(dtype=object),
                      df[xs].to_numpy(), df[ys].to_numpy())
    return bool(np.nanmedian(v) > 0.2) if np.isfinite(v).any() else False


def units_csv(p: Path) -> dict[str, tuple[str, Mutate]]:
    """Positions, times and speeds of a track CSV in other units (family "units")."""
    header, _ = _csv_rows(p)
    pos = [i for i, n in enumerate(header) if n in ("x", "y", "x_est", "y_est")]
    times = [i for i, n in enumerate(header) if n in ("t_s", "t")]
    speed = [i for i, n in enumerate(header) if n in ("speed_mps", "vel_est")]

    def scale(cols: list[int], f: float, offset: float = 0.0) -> Mutate:
        def fn(h: list[str], b: list[list[str]]) -> None:
            for r in b:
                for i in cols:
                    if r[i]:
                        r[i] = repr(float(r[i]) * f + offset)
        return _csv(fn)
    out: dict[str, tuple[str, Mutate]] = {}
    if pos and _moves(p):  # parked cars x100 still crawl: no physics tells (docs)
        out["positions in centimetres (x100)"] = ("units", scale(pos + speed, 100.0))
        out["positions in millimetres (x1000)"] = ("units", scale(pos + speed, 1000.0))
    if times:
        out["times in milliseconds (x1000)"] = ("units", scale(times, 1000.0))
        out["times as Unix time stamps (+1.7e9 s)"] = ("units", scale(times, 1.0, 1.7e9))
    if speed and "speed_mps" in header:
        out["speeds in km/h (x3.6)"] = ("units", scale(speed, 3.6))
    return out


# ---------------------------------------------------------------- JSON
def _json_text(fn: Callable[[str], str]) -> Mutate:
    def apply(p: Path) -> None:
        p.write_text(fn(p.read_text(encoding="utf-8")), encoding="utf-8")
    return apply


def _json_doc(fn: Callable[[Any], Any]) -> Mutate:
    def apply(p: Path) -> None:
        p.write_text(json.dumps(fn(json.loads(p.read_text(encoding="utf-8")))),
                     encoding="utf-8")
    return apply


def _leaf_paths(doc: Any, kind: type | tuple[type, ...]) -> list[tuple[Any, ...]]:
    from tests.reliability.hostile import _leaves

    return [path for path, v in _leaves(doc) if path and isinstance(v, kind)
            and not isinstance(v, bool) and not str(path[0]).startswith("_")]


def _set_path(path: tuple[Any, ...], value: Any) -> Callable[[Any], Any]:
    from tests.reliability.hostile import _at

    return _at(path, value)


def json7(p: Path) -> dict[str, tuple[str, Mutate]]:
    doc = json.loads(p.read_text(encoding="utf-8"))
    out: dict[str, tuple[str, Mutate]] = {
        "a // comment line first": ("json", _json_text(lambda t: "// exported\n" + t)),
        "a /* comment */ inside": ("json", _json_text(
            lambda t: t[:1] + "/* note */" + t[1:])),
        "a trailing comma": ("json", _json_text(
            lambda t: t.rstrip()[:-1].rstrip() + ",}" if t.rstrip().endswith("}") else t)),
        "single quotes instead of double": ("json", _json_text(
            lambda t: t.replace('"', "'"))),
        "the document a string": ("json", _json_doc(lambda d: "a string")),
        "an empty object": ("json", _json_doc(lambda d: {})),
        "keys escaped as \\u sequences (same)": ("same", _json_text(
            lambda t: re.sub(r'"([a-z])([a-z_]*)":',
                             lambda m: f'"\\u{ord(m.group(1)):04x}{m.group(2)}":', t))),
        "keys in upper case": ("json", _json_doc(lambda d: {str(k).upper(): v for k, v in
                                                            d.items()}
                                                 if isinstance(d, dict) else d)),
    }
    strings = _leaf_paths(doc, str)
    numbers = _leaf_paths(doc, (int, float))
    ints = [q for q in numbers if isinstance(_get(doc, q), int)]
    if strings:
        q = strings[len(strings) // 2]
        name = ".".join(map(str, q))
        out[f"{name} a lone surrogate"] = ("json", _json_text(
            lambda t, q=q: _marked(t, q, '"\\ud800x"')))
        out[f"{name} with a NUL"] = ("json", _json_text(
            lambda t, q=q: _marked(t, q, '"a\\u0000b"')))
        out[f"{name} 1 MB long"] = ("json", _json_doc(_set_path(q, "x" * 1_000_000)))
        out[f"{name} with a path escape (../../etc)"] = ("json", _json_doc(
            _set_path(q, "../../../../etc/passwd")))
    if numbers:
        q = numbers[len(numbers) // 3]
        name = ".".join(map(str, q))
        out[f"{name} 10**30"] = ("json", _json_doc(_set_path(q, 10**30)))
        out[f"{name} -0.0"] = ("json", _json_doc(_set_path(q, -0.0)))
        out[f"{name} 1e-320"] = ("json", _json_doc(_set_path(q, 1e-320)))
    if ints:
        q = ints[0]
        out[f"{'.'.join(map(str, q))} 1.5 (a fraction where an integer goes)"] = (
            "json", _json_doc(_set_path(q, 1.5)))
        out[f"{'.'.join(map(str, q))} 2**64"] = ("json", _json_doc(_set_path(q, 2**64)))
    return out


def _get(doc: Any, path: tuple[Any, ...]) -> Any:
    for k in path:
        doc = doc[k]
    return doc


def _marked(text: str, path: tuple[Any, ...], token: str) -> str:
    """The JSON text with the leaf at ``path`` written as the raw ``token``."""
    doc = json.loads(text)
    _set_path(path, "__hostile7__")(doc)
    return json.dumps(doc).replace('"__hostile7__"', token)


# ---------------------------------------------------------------- YAML
def _yaml_append(extra: str) -> Mutate:
    return _text(lambda t: t.rstrip("\n") + "\n" + extra)


YAML7: dict[str, Mutate] = {
    "a complex key (? [a, b])": _yaml_append("? [a, b]\n: x\n"),
    "a YAML 1.1 boolean key (no:)": _yaml_append("no: 1\n"),
    "a null key (~:)": _yaml_append("~: 1\n"),
    "a float key (1.5:)": _yaml_append("1.5: x\n"),
    "a second YAML document": _yaml_append("---\nother: 1\n"),
    "a !!binary value": _yaml_append("blob: !!binary aGVsbG8=\n"),
    "a !!set value": _yaml_append("things: !!set {a, b}\n"),
    "a NUL escape in a double-quoted value": _yaml_append('note: "a\\0b"\n'),
    "an unquoted timestamp value": _yaml_append("when: 2024-01-01 12:00:00\n"),
    "a merge key (<<)": _text(lambda t: "base: &b {k: 1}\n" + t.rstrip("\n")
                              + "\nmerged:\n  <<: *b\n"),
    "the document a bare string": _text(lambda t: "just a string\n"),
    "the document null (~)": _text(lambda t: "~\n"),
}


def pipeline7() -> dict[str, Mutate]:
    """Pipelines a runner must refuse (family "pipeline")."""
    from tests.reliability.hostile import _sub as sub
    return {
        "a stage named with a slash and ..": sub("  features:\n", "  ../../x/features:\n"),
        "a stage named no (a YAML boolean)": sub("  features:\n", "  no:\n"),
        "a stage named 7 (a number)": sub("  features:\n", "  7:\n"),
        "a command with a NUL (YAML escape)": sub("command: ingest ${logs} --out ${out}",
                                                  'command: "ingest ${logs}\\0 --out ${out}"'),
        "a command with shell syntax (; rm -rf)": sub("--out ${out}\n",
                                                      "--out ${out}; rm -rf /tmp/x\n"),
        "work under ~ (home)": _text(lambda t: re.sub(r"^work: .*$", "work: ~/pedcli-hostile",
                                                      t, count=1, flags=re.M)),
        "two stages writing one out": sub("out: ${work}/features", "out: ${work}/tracks"),
        "a stage depending on its own out": sub('deps: ["${work}/tracks"]',
                                                'deps: ["${work}/features"]'),
        "a variable holding a NUL": sub("vars:\n", 'vars:\n  nul: "a\\0b"\n'),
        "a stage list of 10 000 stages": _text(lambda t: t + "".join(
            f"  s{k}:\n    command: features ${{work}}/tracks --out ${{out}}\n"
            f"    out: ${{work}}/s{k}\n    deps: [\"${{work}}/tracks\"]\n" for k in range(10_000))
            + "  s0:\n    command: x\n"),
    }


# ---------------------------------------------------------------- Parquet
def _pq(fn: Callable[[pa.Table], pa.Table], **write: Any) -> Mutate:
    def apply(p: Path) -> None:
        pq.write_table(fn(pq.read_table(p)), p, **write)
    return apply


def _retype(name: str, typ: pa.DataType) -> Callable[[pa.Table], pa.Table]:
    def fn(t: pa.Table) -> pa.Table:
        i = t.schema.get_field_index(name)
        return t.set_column(i, pa.field(name, typ), t.column(name).cast(typ, safe=False))
    return fn


def _with_meta(meta: dict[bytes, bytes]) -> Callable[[pa.Table], pa.Table]:
    return lambda t: t.replace_schema_metadata({**(t.schema.metadata or {}), **meta})


def _listify(name: str) -> Callable[[pa.Table], pa.Table]:
    def fn(t: pa.Table) -> pa.Table:
        i = t.schema.get_field_index(name)
        vals = pa.array([[v] for v in t.column(name).to_pylist()])
        return t.set_column(i, name, vals)
    return fn


def _structify(name: str) -> Callable[[pa.Table], pa.Table]:
    def fn(t: pa.Table) -> pa.Table:
        i = t.schema.get_field_index(name)
        vals = pa.array([{"v": v} for v in t.column(name).to_pylist()])
        return t.set_column(i, name, vals)
    return fn


def _all_null(name: str) -> Callable[[pa.Table], pa.Table]:
    def fn(t: pa.Table) -> pa.Table:
        i = t.schema.get_field_index(name)
        return t.set_column(i, name, pa.nulls(t.num_rows))
    return fn


def _map_strings(name: str, f: Callable[[str], str]) -> Callable[[pa.Table], pa.Table]:
    def fn(t: pa.Table) -> pa.Table:
        i = t.schema.get_field_index(name)
        vals = [None if v is None else f(v) for v in t.column(name).cast(pa.string()).to_pylist()]
        return t.set_column(i, pa.field(name, pa.string()), pa.array(vals, pa.string()))
    return fn


def _scale(names: list[str], f: float) -> Callable[[pa.Table], pa.Table]:
    def fn(t: pa.Table) -> pa.Table:
        for n in names:
            i = t.schema.get_field_index(n)
            t = t.set_column(i, t.schema.field(n), pc.multiply(t.column(n), f))
        return t
    return fn


def parquet7(p: Path) -> dict[str, tuple[str, Mutate]]:
    table = pq.read_table(p)
    schema = table.schema
    floats = [f.name for f in schema if pa.types.is_floating(f.type)]
    ints = [f.name for f in schema if pa.types.is_integer(f.type)]
    strings = [f.name for f in schema if pa.types.is_string(f.type)
               or pa.types.is_large_string(f.type) or pa.types.is_dictionary(f.type)]
    out: dict[str, tuple[str, Mutate]] = {
        # a footer pedcli wrote carries a checksum of its metadata: an edit is refused there
        "pandas metadata that is not JSON": ("bytes", _pq(_with_meta(
            {b"pandas": b"{not json"}))),
        "pandas metadata naming other columns": ("bytes", _pq(_with_meta(
            {b"pandas": json.dumps({"index_columns": ["nowhere"], "columns": [
                {"name": "nowhere", "field_name": "nowhere", "pandas_type": "int64",
                 "numpy_type": "int64", "metadata": None}], "pandas_version": "2.0.0"}
            ).encode()}))),
        "1 MB of schema metadata": ("bytes", _pq(_with_meta({b"note": b"x" * 2**20}))),
        "data page v2, format 2.6 (same)": ("same", _pq(lambda t: t, data_page_version="2.0",
                                                      version="2.6")),
        "one row per row group (same)": ("same", _pq(lambda t: t, row_group_size=1)
                                         if table.num_rows <= 3000 else _pq(lambda t: t)),
        "no statistics (same)": ("same", _pq(lambda t: t, write_statistics=False)),
        "snappy and no dictionary (same)": ("same", _pq(lambda t: t, compression="snappy",
                                                        use_dictionary=False)),
    }
    for n in floats[:3]:
        out[f"column {n} as float16"] = ("table", _pq(_retype(n, pa.float16())))
        out[f"column {n} as decimal128(12, 3)"] = ("table", _pq(_retype(n, pa.decimal128(12, 3))))
        out[f"column {n} a list of one number per row"] = ("table", _pq(_listify(n)))
        out[f"column {n} all null (null type)"] = ("table", _pq(_all_null(n)))
    for n in [c for c in floats if c in ("t_s", "gap_start_s", "origin_s")][:1]:
        out[f"column {n} as a timestamp type"] = ("table", _pq(
            lambda t, n=n: _retype(n, pa.timestamp("ms"))(_retype(n, pa.int64())(
                _scale([n], 1e3)(t)))))
        out[f"column {n} as int64 nanoseconds"] = ("table", _pq(
            lambda t, n=n: _retype(n, pa.int64())(_scale([n], 1e9)(t))))
    for n in ints[:2]:
        out[f"column {n} as uint64"] = ("table", _pq(_retype(n, pa.uint64())))
        out[f"column {n} as float64"] = ("table", _pq(_retype(n, pa.float64())))
    for n in strings[:2]:
        out[f"column {n} as binary"] = ("table", _pq(_retype(n, pa.binary())))
        out[f"column {n} a struct per row"] = ("table", _pq(_structify(n)))
        if n != "session_id":  # the session id must match the sessions table's
            out[f"unicode ids in column {n} (accent, emoji, right-to-left mark)"] = (
                "table", _pq(_map_strings(n, lambda v: v + "é🚶\u200f")))
            out[f"empty-string ids in column {n}"] = ("table", _pq(_map_strings(
                n, lambda v: "")))
        out[f"ids NFD vs NFC in column {n}"] = ("table", _pq(_map_strings(
            n, lambda v: unicodedata.normalize("NFD", v + "é"))))
    if "session_id" in schema.names and table.num_rows:
        out["every session_id renamed (no session matches the other tables)"] = (
            "table", _pq(_map_strings("session_id", lambda v: v + "-other")))
    pos = [n for n in ("x_m", "y_m") if n in floats]
    if pos and p.name in ("pedestrians.parquet", "vehicles.parquet"):
        extra = ["speed_mps"] if "speed_mps" in floats else []
        out["positions in centimetres (x100)"] = ("units", _pq(_scale(pos + extra, 100.0)))
        out["times in milliseconds (x1000)"] = ("table", _pq(_scale(["t_s"], 1000.0)))
        if extra:
            out["speeds in km/h (x3.6)"] = ("units", _pq(_scale(extra, 3.6)))
    return out


# ---------------------------------------------------------------- MCAP
def mcap7(p: Path) -> dict[str, tuple[str, Mutate]]:
    from tests.reliability.hostile import PED, _mcap_rewrite, _ped_field, mcap_copy

    def rewrite_all(edit: Callable[[Any, list[Any]], None], **writer: Any) -> Mutate:
        def apply(q: Path) -> None:
            mcap_copy(q, edit, **writer)
        return apply

    def extras(w: Any, msgs: list[Any]) -> None:
        t = msgs[0][2].log_time
        w.add_attachment(t, t, "notes.txt", "text/plain", b"recorded on a sunny day")
        w.add_metadata("device", {"serial": "1234", "firmware": "2.1"})

    def payload_text(fn: Callable[[bytes], bytes]) -> Callable[[str, dict[str, Any]], Any]:
        count = [0]

        def edit(topic: str, obj: dict[str, Any]) -> Any:
            if topic == PED:
                count[0] += 1
                if count[0] == 50:
                    return fn(json.dumps(obj).encode())
            return obj
        return edit

    def first_key_twice(b: bytes) -> bytes:
        obj = json.loads(b)
        k = next(iter(obj))
        return b[:-1] + b', "' + k.encode() + b'": "other"}'

    return {
        "attachments and metadata records added (same)": ("same", rewrite_all(extras)),
        # session times stay (relative to /scene); sessions.parquet's start_time_ns moves
        "every log time shifted to start at 0": ("mcap", _mcap_rewrite(
            edit_time=lambda k, t: t - 1_700_000_000 * 10**9 if t >= 1_700_000_000 * 10**9
            else t)),
        "log times in microseconds (/1000)": ("units", _mcap_rewrite(
            edit_time=lambda k, t: t // 1000)),
        "log times in milliseconds (/10**6)": ("units", _mcap_rewrite(
            edit_time=lambda k, t: t // 10**6)),
        "pedestrian positions in centimetres (x100)": ("units", _mcap_rewrite(
            edit_payload=lambda topic, o: {**o, "x": o["x"] * 100, "y": o["y"] * 100}
            if topic == PED else o)),
        "a pedestrian payload with a key twice": ("mcap", _mcap_rewrite(
            edit_payload=payload_text(first_key_twice))),
        "a pedestrian payload with a UTF-8 BOM": ("mcap", _mcap_rewrite(
            edit_payload=payload_text(lambda b: b"\xef\xbb\xbf" + b))),
        "a pedestrian payload with a NaN token": ("mcap", _mcap_rewrite(
            edit_payload=payload_text(lambda b: re.sub(rb'"x": [-0-9.e]+', b'"x": NaN', b)))),
        "a pedestrian payload with a lone surrogate id": ("mcap", _mcap_rewrite(
            edit_payload=payload_text(lambda b: re.sub(rb'"pedestrian_id": "[^"]*"',
                                                       b'"pedestrian_id": "\\\\ud800"', b)))),
        "pedestrian ids as numbers": ("mcap", _ped_field("pedestrian_id", 7, every=True)),
        "pedestrian ids unicode (accent, emoji)": ("mcap", _ped_field(
            "pedestrian_id", "pié🚶", every=True)),
        "the scene message last": ("mcap", _mcap_rewrite(
            edit_time=lambda k, t: t + 10**12 if k == 0 else t)),
    }


# ---------------------------------------------------------------- model bundle (skops zip)
def _zip_edit(fn: Callable[[zipfile.ZipFile, zipfile.ZipFile], None]) -> Mutate:
    def apply(p: Path) -> None:
        src = zipfile.ZipFile(io.BytesIO(p.read_bytes()))
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as dst:
            fn(src, dst)
        p.write_bytes(buf.getvalue())
    return apply


def _copy_members(src: zipfile.ZipFile, dst: zipfile.ZipFile,
                  edit: Callable[[str, bytes], tuple[str, bytes] | None] | None = None,
                  compress: int = zipfile.ZIP_DEFLATED) -> None:
    for info in src.infolist():
        data = src.read(info.filename)
        name = info.filename
        if edit is not None:
            got = edit(name, data)
            if got is None:
                continue
            name, data = got
        dst.writestr(zipfile.ZipInfo(name, date_time=info.date_time), data,
                     compress_type=compress)


def model7() -> dict[str, tuple[str, Mutate]]:
    def schema_edit(fn: Callable[[dict[str, Any]], dict[str, Any]]) -> Mutate:
        return _zip_edit(lambda s, d: _copy_members(s, d, lambda n, b: (
            n, json.dumps(fn(json.loads(b))).encode() if n == "schema.json" else b)))
    return {
        "an extra zip member (same)": ("same", _zip_edit(
            lambda s, d: (_copy_members(s, d), d.writestr("notes.txt", "hello")))),
        "stored uncompressed (same)": ("same", _zip_edit(
            lambda s, d: _copy_members(s, d, compress=zipfile.ZIP_STORED))),
        "a zip comment (same)": ("same", _zip_edit(
            lambda s, d: (_copy_members(s, d), setattr(d, "comment", b"exported")))),
        "a member named ../../escape": ("bytes", _zip_edit(
            lambda s, d: (_copy_members(s, d), d.writestr("../../escape.txt", "x")))),
        "schema.json removed": ("bytes", _zip_edit(lambda s, d: _copy_members(
            s, d, lambda n, b: None if n == "schema.json" else (n, b)))),
        "schema.json a list": ("bytes", schema_edit(lambda j: [j])),  # type: ignore[arg-type,return-value]
        "schema.json protocol 99": ("bytes", schema_edit(lambda j: {**j, "protocol": 99})),
        "schema.json with a key twice": ("bytes", _zip_edit(lambda s, d: _copy_members(
            s, d, lambda n, b: (n, b[:-1] + b', "protocol": 0}') if n == "schema.json"
            else (n, b)))),
        "a member duplicated (two entries, one name)": ("bytes", _zip_edit(
            lambda s, d: (_copy_members(s, d), d.writestr("schema.json", "{}")))),
    }


# ---------------------------------------------------------------- symlinks and special files
def special7() -> dict[str, tuple[str, Mutate]]:
    def link_to(target: str) -> Mutate:
        def apply(p: Path) -> None:
            p.unlink()
            p.symlink_to(target)
        return apply

    def chain(p: Path) -> None:  # 30 links, then the file: the same outputs
        hidden = p.parent.parent / f".{p.parent.name}-{p.name}.real"
        shutil.move(str(p), hidden)
        prev = hidden
        for k in range(30):
            link = p.parent.parent / f".{p.parent.name}-{p.name}.link{k}"
            link.symlink_to(prev)
            prev = link
        p.symlink_to(prev)

    def relative(p: Path) -> None:
        hidden = p.parent.parent / f".{p.parent.name}-{p.name}.real"
        shutil.move(str(p), hidden)
        p.symlink_to(os.path.relpath(hidden, p.parent))

    def hardlink(p: Path) -> None:
        hidden = p.parent.parent / f".{p.parent.name}-{p.name}.real"
        shutil.copy(p, hidden)
        p.unlink()
        os.link(hidden, p)

    def fifo(p: Path) -> None:
        p.unlink()
        os.mkfifo(p)
    return {
        "a symlink to /dev/null": ("bytes", link_to("/dev/null")),
        "a symlink to /dev/zero (endless)": ("bytes", link_to("/dev/zero")),
        "a symlink to /proc/self/status": ("bytes", link_to("/proc/self/status")),
        "a named pipe (FIFO) in its place": ("bytes", fifo),
        "a chain of 30 symlinks (same)": ("same", chain),
        "a relative symlink (same)": ("same", relative),
        "a hard link (same)": ("same", hardlink),
    }


def round7_mutations(path: Path, fmt: str) -> list[tuple[str, str, Mutate]]:
    """(family, name, mutate) of round 7 for a file of format ``fmt``."""
    found: dict[str, tuple[str, Mutate]] = dict(special7())
    text = fmt in {"csv", "json", "yaml", "pipeline", "ros2map", "ratio"}
    if text:
        found.update(TEXT7)
        if fmt == "json":  # a renamed key is an unknown key plus a missing one (round 4)
            for name in ("a zero-width space in the first name",
                         "the first name in NFD-decomposed accents"):
                found[name] = ("json", TEXT7[name][1])
    else:
        found.update(_binary7())
    if fmt == "csv":
        found.update(csv7(path))
        found.update(units_csv(path))
    elif fmt == "json":
        found.update(json7(path))
    elif fmt in ("yaml", "ros2map"):
        found.update({n: ("json", m) for n, m in YAML7.items()})
    elif fmt == "pipeline":
        found.update({n: ("pipeline", m) for n, m in {**YAML7, **pipeline7()}.items()})
    elif fmt == "parquet":
        found.update(parquet7(path))
    elif fmt == "mcap":
        found.update(mcap7(path))
    elif fmt == "binary":
        found.update(model7())
    return [(family, name, m) for name, (family, m) in found.items()]
