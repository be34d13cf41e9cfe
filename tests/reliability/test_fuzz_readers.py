"""Property-based tests of the readers and the --out check: whatever the bytes or values, the
answer is the expected result or a PedcliError naming the file, never another exception.
(MCAP and CSV sessions: tests/ingest/test_fuzz.py; pipeline files: tests/pipeline/test_fuzz.py.)
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pedcli.errors import PedcliError
from pedcli.io.outdir import check_out
from pedcli.io.parquet import read_table
from pedcli.plausible import LIMITS
from pedcli.tables import PEDESTRIANS

# derandomize: the same examples every run (CI reproducible); PEDCLI_FUZZ_EXAMPLES=N draws more
_SETTINGS = settings(max_examples=int(os.environ.get("PEDCLI_FUZZ_EXAMPLES", "40")),
                     deadline=None, derandomize=True, database=None,
                     suppress_health_check=[HealthCheck.function_scoped_fixture])
_FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)
_JSON = st.recursive(st.none() | st.booleans() | st.integers() | _FLOATS | st.text(max_size=8),
                     lambda inner: st.lists(inner, max_size=4)
                     | st.dictionaries(st.text(max_size=8), inner, max_size=4), max_leaves=12)


def _expect_pedcli_error_or_ok(fn, path: Path) -> object:  # type: ignore[no-untyped-def]
    try:
        return fn(path)
    except PedcliError as exc:
        assert exc.path is not None and Path(exc.path).name == path.name, exc
        return None


def _read_written(name: str, content: str | bytes, reader: Callable[[Path], object]) -> object:
    """Write ``content`` into a file ``name`` of a new folder and read it with ``reader``."""
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / name
        if isinstance(content, bytes):
            p.write_bytes(content)
        else:
            p.write_text(content)
        return _expect_pedcli_error_or_ok(reader, p)


@_SETTINGS
@given(data=st.binary(max_size=2000))
def test_parquet_reader_on_random_bytes(data: bytes) -> None:
    _read_written("pedestrians.parquet", data, lambda q: read_table(q, PEDESTRIANS))


@_SETTINGS
@given(xs=st.lists(_FLOATS, min_size=1, max_size=20))
def test_parquet_reader_on_hostile_positions(xs: list[float]) -> None:
    """Non-finite or implausible positions are refused by name; others are read as they are."""
    n = len(xs)
    df = pd.DataFrame({"session_id": ["s"] * n, "pedestrian_id": ["p"] * n,
                       "t_s": np.arange(n, dtype=float), "x_m": xs, "y_m": np.zeros(n)})
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "pedestrians.parquet"
        pq.write_table(pa.Table.from_pandas(df, preserve_index=False), p)
        got = _expect_pedcli_error_or_ok(lambda q: read_table(q, PEDESTRIANS), p)
    beyond = [x for x in xs if not math.isnan(x) and abs(x) > LIMITS["x_m"]]
    assert (got is None) == (bool(beyond) or any(math.isnan(x) for x in xs))  # NaN: empty


@_SETTINGS
@given(doc=_JSON)
def test_scene_json_reader_on_random_json(doc: object) -> None:
    from pedcli.scene import load_scene_json

    _read_written("scene.json", json.dumps(doc), load_scene_json)


@_SETTINGS
@given(doc=_JSON)
def test_simulator_params_reader_on_random_json(doc: object) -> None:
    from pedcli.simulate.decision import load_params

    _read_written("params.json", json.dumps(doc), load_params)


@_SETTINGS
@given(key=st.sampled_from(["decision", "pedestrian", "sensors", "task"]), value=_JSON)
def test_simulator_params_reader_on_one_bad_block(key: str, value: object) -> None:
    from pedcli.simulate.decision import load_params

    params = load_params(None)
    params[key] = {k: value for k in params[key]}
    _read_written("params.json", json.dumps(params), load_params)


@_SETTINGS
@given(doc=_JSON)
def test_reference_reader_on_random_yaml(doc: object) -> None:
    from pedcli.compare.references import load_reference

    _read_written("ref.yaml", json.dumps(doc), load_reference)  # JSON is YAML


@_SETTINGS
@given(text=st.text(max_size=400))
def test_gaps_table_reader_on_random_text(text: str) -> None:
    from pedcli.gapmodel.dataset import load_gaps

    _read_written("gaps.csv", text, load_gaps)


# the out check: random trees of files, folders and symlinks
_NODE = st.sampled_from(["dir", "file", "link-to-input", "absent"])


@_SETTINGS
@given(kinds=st.lists(_NODE, min_size=1, max_size=3))
def test_check_out_refuses_exactly_the_unsafe_folders(kinds: list[str]) -> None:
    """An out path made of random parts is accepted iff it can be a new folder that neither
    is, holds, nor lies inside the input folder (resolved)."""
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        inp = root / "input"
        inp.mkdir()
        (inp / "a.parquet").write_text("x")
        out = root
        creatable = True  # below a file or an absent part, parts are only named
        for i, kind in enumerate(kinds):
            out = out / f"p{i}"
            if not creatable or kind == "absent":
                creatable = False
            elif kind == "dir":
                out.mkdir()
            elif kind == "file":
                out.write_text("x")
                creatable = False
            else:
                out.symlink_to(inp, target_is_directory=True)
        real = Path(os.path.realpath(out))
        unsafe = real == inp.resolve() or inp.resolve() in real.parents or any(
            p.is_file() for p in [out, *out.parents] if p.exists() and not p.is_dir()) or (
            out.exists() and not out.is_dir())
        if unsafe:
            with pytest.raises(PedcliError):
                check_out(out, "features", inputs=[inp])
        else:
            assert check_out(out, "features", inputs=[inp]) == out
