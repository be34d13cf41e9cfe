"""Loading and checking a gaps table for training."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pedcli.errors import InputError, SchemaError
from pedcli.gapmodel.dataset import feature_summary, load_gaps
from pedcli.tables import GAP_FEATURES
from tests.gapmodel.conftest import VAVI, synthetic_gaps


def test_csv_and_parquet_load_the_same(tmp_path):
    df = synthetic_gaps(60)
    df.to_csv(tmp_path / "g.csv", index=False)
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), tmp_path / "gaps.parquet")
    a = load_gaps(tmp_path / "g.csv")
    b = load_gaps(tmp_path)  # a folder holding gaps.parquet
    assert b.path.name == "gaps.parquet"
    np.testing.assert_allclose(a.X, b.X)
    assert a.feature_names == list(GAP_FEATURES)
    assert a.X.shape == (60, 7)
    assert a.n_accepted == int(df["accepted"].sum())
    assert a.participants == ["p01", "p02", "p03", "p04"]


def test_missing_feature_column_names_it(tmp_path):
    df = synthetic_gaps(40).drop(columns=["gaze_ratio"])
    df.to_csv(tmp_path / "g.csv", index=False)
    with pytest.raises(SchemaError, match=r"missing column.*gaze_ratio") as info:
        load_gaps(tmp_path / "g.csv")
    assert "g.csv" in str(info.value)
    # ... unless the features chosen do not include it
    data = load_gaps(tmp_path / "g.csv", features=["av_distance_m", "av_speed_mps"])
    assert data.X.shape == (40, 2)


def test_a_header_with_spaces_around_the_names_says_so(tmp_path):
    df = synthetic_gaps(40)
    (tmp_path / "g.csv").write_text(df.to_csv(index=False).replace(",", ", "))
    with pytest.raises(SchemaError, match=r"missing column.*' participant_id'.*spaces around"):
        load_gaps(tmp_path / "g.csv")


def test_missing_label_column(tmp_path):
    synthetic_gaps(40).drop(columns=["accepted"]).to_csv(tmp_path / "g.csv", index=False)
    with pytest.raises(SchemaError, match="accepted"):
        load_gaps(tmp_path / "g.csv")


def test_extra_feature_column(tmp_path):
    df = synthetic_gaps(40)
    df["expected_gap_s"] = df["av_distance_m"] / df["av_speed_mps"]
    df.to_csv(tmp_path / "g.csv", index=False)
    data = load_gaps(tmp_path / "g.csv", features=["expected_gap_s", "cw_distance_m"])
    np.testing.assert_allclose(data.X[:, 0], df["expected_gap_s"])


def test_single_class_and_too_few(tmp_path):
    df = synthetic_gaps(40)
    df["accepted"] = False
    df.to_csv(tmp_path / "g.csv", index=False)
    with pytest.raises(InputError, match="only rejected"):
        load_gaps(tmp_path / "g.csv")
    df = synthetic_gaps(40)
    df["accepted"] = False
    df.loc[:1, "accepted"] = True
    df.to_csv(tmp_path / "g.csv", index=False)
    with pytest.raises(InputError, match="at least 3 of each"):
        load_gaps(tmp_path / "g.csv")
    synthetic_gaps(6).to_csv(tmp_path / "g.csv", index=False)
    with pytest.raises(InputError, match="at least 10"):
        load_gaps(tmp_path / "g.csv")


def test_labels_as_01_and_text(tmp_path):
    df = synthetic_gaps(40)
    want = df["accepted"].to_numpy()
    df["accepted"] = want.astype(int)
    df.to_csv(tmp_path / "g.csv", index=False)
    np.testing.assert_array_equal(load_gaps(tmp_path / "g.csv").y, want)
    df["accepted"] = np.where(want, "TRUE", "false")
    df.to_csv(tmp_path / "g.csv", index=False)
    np.testing.assert_array_equal(load_gaps(tmp_path / "g.csv").y, want)
    df["accepted"] = np.where(want, 2, 0)  # e.g. the sheet's crossing-decision codes
    df.to_csv(tmp_path / "g.csv", index=False)
    with pytest.raises(SchemaError, match="true/false or 0/1; found 2"):
        load_gaps(tmp_path / "g.csv")


@pytest.mark.parametrize(("column", "value", "match"), [
    ("gaze_ratio", 7.0,
     r"gaze_ratio is 7 in row\(s\) \[2\]; by its definition it lies in \[0, 1\]"),
    ("gaze_ratio", -0.5, r"gaze_ratio is -0.5"),
    ("av_distance_m", -3.0, r"av_distance_m is -3 .*\[0, inf\]"),
    ("wait_time_s", -1.0, "wait_time_s is -1"),
    ("ped_speed_mps", -0.2, "ped_speed_mps is -0.2"),
    ("cw_distance_m", -0.1, "cw_distance_m is -0.1"),
])
def test_values_outside_a_features_definition_are_refused(tmp_path, column, value, match):
    df = synthetic_gaps(40)
    df.loc[2, column] = value
    df.to_csv(tmp_path / "g.csv", index=False)
    with pytest.raises(SchemaError, match=match):
        load_gaps(tmp_path / "g.csv")


def test_signed_features_and_the_domain_edges_are_kept(tmp_path):
    df = synthetic_gaps(40)
    df.loc[2, "curb_distance_m"] = -0.5  # signed: on the road side of the kerb
    df.loc[3, ["gaze_ratio", "wait_time_s", "ped_speed_mps"]] = [1.0, 0.0, 0.0]
    df.to_csv(tmp_path / "g.csv", index=False)
    assert load_gaps(tmp_path / "g.csv").X.shape == (40, 7)


def test_nan_features_are_counted_empty_or_infinite_ones_refused(tmp_path):
    df = synthetic_gaps(40)
    df.loc[[1, 5, 7], "gaze_ratio"] = np.nan
    df.to_csv(tmp_path / "g.csv", index=False)
    data = load_gaps(tmp_path / "g.csv")
    assert data.nan_counts == {"gaze_ratio": 3}
    assert feature_summary(data)["gaze_ratio"]["n_nan"] == 3
    df["gaze_ratio"] = np.nan
    df.to_csv(tmp_path / "g.csv", index=False)
    with pytest.raises(SchemaError, match="gaze_ratio has no values"):
        load_gaps(tmp_path / "g.csv")
    df = synthetic_gaps(40)
    df.loc[3, "wait_time_s"] = np.inf
    df.to_csv(tmp_path / "g.csv", index=False)
    with pytest.raises(SchemaError, match=r"wait_time_s is infinite in row\(s\) \[3\]"):
        load_gaps(tmp_path / "g.csv")
    df = synthetic_gaps(40)
    df["ped_speed_mps"] = "fast"
    df.to_csv(tmp_path / "g.csv", index=False)
    with pytest.raises(SchemaError, match="ped_speed_mps is not numeric"):
        load_gaps(tmp_path / "g.csv")


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        load_gaps(tmp_path / "nope.csv")
    with pytest.raises(InputError, match=r"no gaps\.parquet"):
        load_gaps(tmp_path)


def test_crossing_start_from_crossings_parquet_beside(tmp_path):
    df = synthetic_gaps(60)
    df["crossing_delay_s"] = np.where(df["accepted"], 0.5, np.nan)
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), tmp_path / "gaps.parquet")
    pq.write_table(pa.table({"start_speed_mps": [1.0, 1.5, None, 2.0]}),
                   tmp_path / "crossings.parquet")
    data = load_gaps(tmp_path / "gaps.parquet")
    np.testing.assert_allclose(data.start_speeds_mps, [1.0, 1.5, 2.0])
    assert data.crossing_delays_s is not None
    assert data.crossing_delays_s.size == int(df["accepted"].sum())


def test_vavi_table_loads(shared_data):
    data = load_gaps(shared_data / VAVI)
    assert data.n_rows == 939 and data.n_accepted == 180
    assert len(data.participants) == 10
    assert data.nan_counts == {}
    # the released table's gap start -> on the road delay of the accepted gaps
    assert data.crossing_delays_s is not None and data.crossing_delays_s.size == 180
    assert data.crossing_delays_s.mean() == pytest.approx(2.331, abs=1e-3)
    assert data.crossing_delay_source.endswith(":on_road_offset_s")
    assert data.start_speeds_mps is None


@pytest.mark.parametrize("column, value, match", [
    ("av_distance_m", 1e300, r"av_distance_m is .* in row\(s\) \[4\]"),
    ("av_distance_m", -1e7, r"av_distance_m is .* in row\(s\) \[4\]"),
    ("gap_start_s", "abc", r"column gap_start_s: .*'abc'"),  # a text where a number belongs
])
def test_a_bad_value_is_refused_naming_its_column(tmp_path, column, value, match):
    df = synthetic_gaps(40)
    df[column] = df[column].astype(object)
    df.loc[4, column] = value
    df.to_csv(tmp_path / "g.csv", index=False)
    with pytest.raises(SchemaError, match=match) as info:
        load_gaps(tmp_path / "g.csv")
    assert "g.csv" in str(info.value)


def test_duplicated_rows_are_counted_and_grouped(tmp_path):
    df = synthetic_gaps(40)
    pd.concat([df, df.iloc[[3, 3, 7]]], ignore_index=True).to_csv(tmp_path / "g.csv",
                                                                   index=False)
    data = load_gaps(tmp_path / "g.csv")
    assert data.n_duplicates == 3
    g = data.split_groups("random")
    assert g is not None and g[40] == g[41] == g[3] and g[42] == g[7]
    assert len(set(g.tolist())) == 40
    assert data.split_groups("participant") is data.groups


def test_vavi_crossing_keys_and_causal_wait(shared_data):
    data = load_gaps(shared_data / VAVI)
    keys = data.split_groups("crossing")
    assert keys is not None and len(set(keys.tolist())) == 180  # 10 x 3 sessions x 6
    causal = load_gaps(shared_data / VAVI, causal_wait=True)
    j = causal.feature_names.index("wait_time_s")
    assert np.all(causal.X[:, j] <= data.X[:, j] + 1e-9)
    assert causal.wait_column.startswith("causal")


def test_ids_differing_by_spaces_are_refused_by_the_loader(tmp_path):
    # A library caller of load_gaps (not only `pedcli train`) must not get an eleventh
    # participant out of "p03" and "p03 ".
    df = synthetic_gaps(60)
    rows = df.index[df["participant_id"] == "p03"][::2]
    df.loc[rows, "participant_id"] = "p03 "
    df.to_csv(tmp_path / "g.csv", index=False)
    with pytest.raises(InputError, match=r"'p03' and 'p03 ' differ only by spaces") as info:
        load_gaps(tmp_path / "g.csv")
    assert "g.csv" in str(info.value)


def test_ids_differing_in_case_are_kept_apart_with_a_note(tmp_path):
    df = synthetic_gaps(60)
    df.loc[df["participant_id"] == "p04", "participant_id"] = "P04"
    df.loc[df.index[:3], "participant_id"] = "p04"
    df.to_csv(tmp_path / "g.csv", index=False)
    data = load_gaps(tmp_path / "g.csv")
    assert "P04" in data.participants and "p04" in data.participants
    assert any("differ only in letter case" in n for n in data.id_notes)


@pytest.mark.parametrize(("col", "value"), [("av_speed_mps", 300.0), ("ped_speed_mps", 45.0),
                                            ("av_speed_mps", -2.0)])
def test_speeds_beyond_any_road_vehicle_or_runner_are_refused(tmp_path, col, value):
    df = synthetic_gaps(60)
    df.loc[df.index[7], col] = value
    df.to_csv(tmp_path / "g.csv", index=False)
    with pytest.raises(SchemaError, match=rf"feature {col} is {value:g} in row\(s\) \[7\]"):
        load_gaps(tmp_path / "g.csv")
