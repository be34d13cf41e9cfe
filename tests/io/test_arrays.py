import subprocess
import sys

import numpy as np
import pyarrow as pa
import pytest

from pedcli.io import arrays
from tests.conftest import REPO


@pytest.mark.parametrize("values", [
    np.array([1.5, np.nan, -0.0, np.inf]), np.arange(5, dtype=np.int32),
    np.arange(5, dtype=np.int64)[::2], np.array([True, False, True, True, False, True, False,
                                                  False, True]), np.zeros(0)])
def test_numeric_is_pa_array(values):
    for typ in (None, pa.float64()):
        got, want = arrays.numeric(values, typ), pa.array(values, typ)
        assert got.type == want.type and got.null_count == 0 == want.null_count
        np.testing.assert_array_equal(np.asarray(got), np.asarray(want))  # NaN equals NaN


def test_numeric_with_nulls_is_pa_array_with_a_mask():
    values = np.array([1, 2, 3, 4, 5, 6, 7, 8, 9], dtype=np.int32)
    valid = np.array([True, False, True, True, True, True, True, True, False])
    got = arrays.numeric(values, valid=valid)
    assert got.equals(pa.array(values, mask=~valid)) and got.null_count == 2


def test_strings_and_columns_are_pa_array():
    assert arrays.strings(["a", "é", "", None]).equals(pa.array(["a", "é", "", None]))
    assert arrays.strings([]).equals(pa.array([], pa.string()))
    for values, typ in [([1, None, 3], pa.int64()), ([0.5, None], pa.float64()),
                        ([True, None, False], pa.bool_()), (["x", None], pa.string()),
                        ([2**40, -1], pa.int64())]:
        assert arrays.column(values, typ).equals(pa.array(values, type=typ))


def test_floats_and_integers_are_to_numpy():
    chunked = pa.chunked_array([pa.array([1.0, None, 3.0]), pa.array([4.5])])
    np.testing.assert_array_equal(arrays.floats(chunked), [1.0, np.nan, 3.0, 4.5])
    ints = pa.array([2**53 + 1, None, -7], pa.int64())
    np.testing.assert_array_equal(arrays.floats(ints),
                                  np.asarray(ints.to_numpy(zero_copy_only=False), np.float64))
    assert arrays.floats(pa.chunked_array([], pa.float64())).shape == (0,)
    got = arrays.integers(pa.chunked_array([pa.array([3, 1], pa.int32())]))
    assert got.dtype == np.int32 and got.tolist() == [3, 1]
    with pytest.raises(ValueError):
        arrays.integers(pa.array([1, None]))


def test_ingest_never_imports_pandas(tmp_path):
    """``ingest`` makes no DataFrame: pyarrow's conversions would import pandas (~0.3 s of the
    command) at the first ``pa.array`` or ``to_numpy``; the MCAP path builds its arrays
    without them."""
    code = ("import sys; from pedcli.ingest import ingest; "
            f"ingest([{str(REPO / 'sample_logs' / 'mcap')!r}], {str(tmp_path / 'out')!r}); "
            "print('pandas' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True,
                         text=True, check=True)
    assert out.stdout.split()[-1] == "False"
    assert (tmp_path / "out" / "pedestrians.parquet").is_file()
