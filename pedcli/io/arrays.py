"""NumPy arrays and short string lists as Arrow arrays, built from their buffers.

``pa.array`` (and ``pa.scalar``, ``pa.table`` of a dict) asks pyarrow's pandas shim whether
its argument is a pandas object, which imports pandas (~0.3 s) at the first call, in a
command (``ingest``) that never makes a DataFrame. These build the same arrays from the
values' buffers (``pa.Array.from_buffers``), as ``pa.array`` of the NumPy array would:
no nulls unless ``valid`` is given, NaN kept as a value.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc


def numeric(values: np.ndarray, type: pa.DataType | None = None,
            valid: np.ndarray | None = None) -> pa.Array:
    """The 1-D numeric (or bool) array ``values`` as an Arrow array of ``type`` (default:
    the NumPy dtype's Arrow type); ``valid`` (bool, same length): False marks a null."""
    a = np.ascontiguousarray(values)
    if a.ndim != 1:
        raise ValueError(f"expected a 1-D array, found shape {a.shape}")
    arrow_type = pa.from_numpy_dtype(a.dtype)
    if a.dtype == np.bool_:
        data = pa.py_buffer(np.packbits(a, bitorder="little"))
    else:
        data = pa.py_buffer(a)
    validity = _validity(valid) if valid is not None else None
    arr = pa.Array.from_buffers(arrow_type, len(a), [validity, data])
    return arr if type is None or type.equals(arrow_type) else arr.cast(type)


def booleans(mask: np.ndarray) -> pa.BooleanArray:
    """A boolean mask (e.g. for ``Table.filter``) as an Arrow boolean array."""
    return numeric(np.asarray(mask, dtype=bool))


def strings(values: Sequence[str | None]) -> pa.StringArray:
    """Strings (None: null) as an Arrow string array (short lists: enum sets, ids)."""
    encoded = [b"" if v is None else v.encode("utf-8") for v in values]
    offsets = np.zeros(len(encoded) + 1, dtype=np.int32)
    np.cumsum([len(b) for b in encoded], out=offsets[1:])
    return pa.Array.from_buffers(pa.string(), len(encoded),
                                 [_validity([v is not None for v in values]),
                                  pa.py_buffer(offsets), pa.py_buffer(b"".join(encoded))])


def column(values: Sequence[Any], type: pa.DataType) -> pa.Array:
    """A short list of Python values (None: null) as an Arrow array of ``type`` (string,
    boolean, integer or floating point), as ``pa.array(values, type=type)`` makes it."""
    if pa.types.is_string(type):
        return strings(values)
    valid = [v is not None for v in values]
    dtype = np.bool_ if pa.types.is_boolean(type) else type.to_pandas_dtype()
    filled = np.array([v if v is not None else 0 for v in values], dtype=dtype)
    return numeric(filled, type, valid=np.array(valid, dtype=bool))


def _validity(valid: Sequence[bool] | np.ndarray) -> pa.Buffer | None:
    """The validity bitmap of ``valid`` (None when every value is valid)."""
    v = np.asarray(valid, dtype=bool)
    return None if bool(v.all()) else pa.py_buffer(np.packbits(v, bitorder="little"))


def float_scalar(value: float) -> pa.Scalar:
    """``value`` as an Arrow float64 scalar (e.g. the fill value of ``pc.fill_null``)."""
    return numeric(np.array([value], dtype=np.float64))[0]


def floats(col: pa.Array | pa.ChunkedArray) -> np.ndarray:
    """A numeric column as float64 values (n,), a null as NaN: what ``to_numpy(
    zero_copy_only=False)`` gives (integers converted as NumPy converts them), read through
    DLPack (``to_numpy`` goes through pyarrow's pandas conversion, which imports pandas)."""
    arr = col.combine_chunks() if isinstance(col, pa.ChunkedArray) else col
    if not pa.types.is_float64(arr.type):
        arr = arr.cast(pa.float64(), safe=False)
    if arr.null_count:
        arr = pc.fill_null(arr, float_scalar(math.nan))
    return np.from_dlpack(arr)


def integers(col: pa.Array | pa.ChunkedArray) -> np.ndarray:
    """An integer column without nulls (e.g. dictionary indices) as a NumPy array (n,)."""
    arr = col.combine_chunks() if isinstance(col, pa.ChunkedArray) else col
    if arr.null_count:
        raise ValueError("an integer column with nulls has no NumPy integer form")
    return np.from_dlpack(arr)
