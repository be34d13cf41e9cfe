"""Numbers from the text cells of a public dataset's CSV, checked cell by cell."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from pedcli.errors import SchemaError


def number_column(raw: pd.DataFrame, col: str, path: Path, limit: float | None = None,
                  unit: str = "") -> np.ndarray:
    """Column ``col`` of ``raw`` (text cells, header on line 1) as float64.

    Raises :class:`SchemaError` naming ``path``, the line and the column for a cell that is
    not a finite number, or (with ``limit``, in ``unit``) whose absolute value exceeds
    ``limit``: a value no crosswalk scene holds (see :mod:`pedcli.plausible`)."""
    num = pd.to_numeric(raw[col].str.strip(), errors="coerce").to_numpy(np.float64,
                                                                        na_value=np.nan)
    bad = ~np.isfinite(num)
    if bad.any():
        i = int(np.argmax(bad))
        raise SchemaError(f"line {i + 2}, column {col}: expected a finite number, found "
                          f"{raw[col].iloc[i]!r} ({int(bad.sum())} such cell(s))", path)
    if limit is not None:
        beyond = np.abs(num) > limit
        if beyond.any():
            i = int(np.argmax(beyond))
            raise SchemaError(f"line {i + 2}, column {col}: {num[i]:g} {unit} is beyond what "
                              f"a crosswalk scene holds (|value| <= {limit:g} {unit}; "
                              f"{int(beyond.sum())} such cell(s))", path)
    return num
