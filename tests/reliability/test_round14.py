"""Round 14 (docs/reliability.md, round 14): what round 13 left, and a fresh round of cases
by hand over every command; the ones that broke a rule. Inputs are the repo's sample logs,
the shipped gap model and synthetic gaps tables; no dataset is fetched."""

from __future__ import annotations

import json
import warnings
import zipfile
from pathlib import Path

import pandas as pd
import pytest

from pedcli.errors import PedcliWarning, SchemaError
from pedcli.gapmodel.bundle import load_bundle
from pedcli.gapmodel.dataset import load_gaps
from tests.reliability.conftest import REPO, call
from tests.reliability.conftest import refused_one_line as _refused

MCAP = REPO / "sample_logs" / "mcap" / "p01-aggressive.mcap"
MODEL = REPO / "pedcli" / "data" / "default_gap_model.skops"


# --- a gaps table in millimetres --------------------------------------------------------------

def _gaps_table(tmp_path: Path) -> pd.DataFrame:
    """A gaps table in the layout of docs/design.md with the VR table's spread of values."""
    from tests.gapmodel.conftest import synthetic_gaps

    return synthetic_gaps(80)


@pytest.mark.parametrize(("column", "scale"), [("av_distance_m", 1000.0),
                                               ("curb_distance_m", 1000.0),
                                               ("cw_distance_m", 1000.0),
                                               ("av_distance_m", 100.0)])
def test_a_gaps_table_with_distances_in_millimetres_is_refused(
        tmp_path: Path, column: str, scale: float) -> None:
    """Distances written in millimetres (or the AV's in centimetres): on main 01da8d8 the
    table trained without a word (an AV 40 m away read as 40 km). Now |av_distance_m| above
    1 km, or a pedestrian's distance to the kerb or the crosswalk above 100 m, is no gap
    judged at a crosswalk: refused, naming the column. The same table in metres loads."""
    df = _gaps_table(tmp_path)
    df.to_csv(tmp_path / "m.csv", index=False)
    assert load_gaps(tmp_path / "m.csv").n_rows == len(df)
    df[column] = df[column] * scale
    df.to_csv(tmp_path / "mm.csv", index=False)
    with pytest.raises(SchemaError, match=rf"feature {column} is .* no gap judged at a "
                                          r"crosswalk has"):
        load_gaps(tmp_path / "mm.csv")


@pytest.mark.parametrize(("column", "scale", "ratio"), [("av_speed_mps", 3.6, "0.278"),
                                                        ("av_speed_mps", 2.23694, "0.447"),
                                                        ("av_distance_m", 3.28084, "3.28")])
def test_a_vr_table_with_the_speed_in_kmh_or_the_distance_in_feet_is_refused(
        tmp_path: Path, column: str, scale: float, ratio: str) -> None:
    """A table in the released VR table's layout, whose ``expected_gap_s`` is the AV's time
    to arrival, with ``av_speed_mps`` in km/h or mph (below the 150 m/s ceiling for any
    town traffic) or ``av_distance_m`` in feet: on 01da8d8 trained without a word. Now the
    median av_distance_m / av_speed_mps over expected_gap_s must lie in [0.5, 2]."""
    df = _gaps_table(tmp_path)
    df["expected_gap_s"] = (df["av_distance_m"] / df["av_speed_mps"]).round(2)
    df.to_csv(tmp_path / "m.csv", index=False)
    assert load_gaps(tmp_path / "m.csv").n_rows == len(df)
    df[column] = df[column] * scale
    df.to_csv(tmp_path / "other.csv", index=False)
    with pytest.raises(SchemaError, match=rf"av_distance_m / av_speed_mps is {ratio} times "
                                          "expected_gap_s in the median row"):
        load_gaps(tmp_path / "other.csv")


def test_a_wait_in_milliseconds_is_refused(tmp_path: Path) -> None:
    """``wait_time_s`` in ms (a median wait of 6 s read as 6000 s): on 01da8d8 trained
    (below the 1e6 cap). Now a wait over an hour is refused."""
    df = _gaps_table(tmp_path)
    df["wait_time_s"] = df["wait_time_s"] * 1000.0
    df.to_csv(tmp_path / "ms.csv", index=False)
    with pytest.raises(SchemaError, match=r"feature wait_time_s is .* beyond 3600 s "
                                          r"\(milliseconds\?\)"):
        load_gaps(tmp_path / "ms.csv")


def test_train_refuses_the_millimetre_table_in_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    df = _gaps_table(tmp_path)
    df["av_distance_m"] = df["av_distance_m"] * 1000.0
    df.to_csv(tmp_path / "mm.csv", index=False)
    out = tmp_path / "model"
    line = _refused(call(["train", str(tmp_path / "mm.csv"), "--out", str(out), "--quiet"],
                         capsys), out)
    assert f"{tmp_path / 'mm.csv'}: gaps table: feature av_distance_m is" in line, line
    assert "millimetres" in line


# --- a model of another pedcli -----------------------------------------------------------------

def _model_of_version(tmp_path: Path, version: str) -> Path:
    """The shipped model with its pedcli_version replaced (a model of another release)."""
    p = tmp_path / "gap_model.skops"
    with zipfile.ZipFile(MODEL) as z:
        members = {n: z.read(n) for n in z.namelist()}
    schema = json.loads(members["schema.json"])
    schema["content"]["pedcli_version"]["content"] = json.dumps(version)
    members["schema.json"] = json.dumps(schema).encode()
    with zipfile.ZipFile(p, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)
    return p


@pytest.mark.parametrize("version", ["9.4.0", "0.0.1"])
def test_a_model_of_another_pedcli_loads_with_one_warning(tmp_path: Path, version: str) -> None:
    """On main 01da8d8 a model whose pedcli_version is another release loaded without a
    word (another scikit-learn is warned about). A warning, not a refusal: the layout is
    guarded by format_version; what may differ is how that release computed the features."""
    import pedcli

    p = _model_of_version(tmp_path, version)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert load_bundle(p).feature_names
    ours = [str(w.message) for w in caught if issubclass(w.category, PedcliWarning)]
    assert ours == [f"{p}: gap model written by pedcli {version}, this is "
                    f"{pedcli.__version__}: the features it was trained on may be computed "
                    "differently here; retrain with `pedcli train`"], ours
    (tmp_path / "same").mkdir()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert load_bundle(_model_of_version(tmp_path / "same", pedcli.__version__))


# --- one MCAP topic on two channels ------------------------------------------------------------

def _two_channels(path: Path, other_schema: bool) -> Path:
    """The sample MCAP session with its /vehicle/state messages copied onto a second channel
    of the same topic (vehicle ids prefixed ``w``): with another schema whose speed field is
    ``speed_kmh`` (two recorders, or a field renamed between them), or the same schema."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(MCAP, "rb") as src, open(path, "wb") as fh:
        w = Writer(fh)
        w.start()
        channels: dict[str, int] = {}
        for schema, channel, message in make_reader(src).iter_messages(log_time_order=False):
            if channel.topic not in channels:
                sid = w.register_schema(schema.name, schema.encoding, schema.data)
                channels[channel.topic] = w.register_channel(
                    channel.topic, channel.message_encoding, sid)
                if channel.topic == "/vehicle/state":
                    sid2 = w.register_schema(
                        "VehicleStateV2", "jsonschema", json.dumps({"type": "object"}).encode()
                    ) if other_schema else sid
                    channels["second"] = w.register_channel(channel.topic, "json", sid2)
            if channel.topic == "/vehicle/state":
                obj = json.loads(message.data)
                obj["vehicle_id"] = "w" + obj["vehicle_id"]
                if other_schema:
                    obj["speed_kmh"] = obj.pop("speed_mps") * 3.6
                w.add_message(channels["second"], message.log_time, json.dumps(obj).encode(),
                              message.publish_time)
            w.add_message(channels[channel.topic], message.log_time, message.data,
                          message.publish_time)
        w.finish()
    return path


def test_one_topic_on_two_channels_with_different_schemas_is_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """On main 01da8d8 the second channel's 1964 messages were dropped with a warning that
    they miss a speed (exit 0). Now: one line naming the file, the topic and both schemas.
    The same schema on two channels (two publishers of one recorder) reads both."""
    (tmp_path / "logs").mkdir()
    bad = _two_channels(tmp_path / "logs" / "two.mcap", other_schema=True)
    out = tmp_path / "tracks"
    line = _refused(call(["ingest", str(bad), "--out", str(out)], capsys), out)
    assert line.startswith(f"pedcli: error: {bad}: topic /vehicle/state is carried on "
                           "channels with different schemas ("), line
    assert "VehicleStateV2 (channel" in line and "VehicleState (channel" in line
    same = _two_channels(tmp_path / "same.mcap", other_schema=False)
    done = call(["ingest", str(same), "--out", str(tmp_path / "same-tracks")], capsys)
    assert done.code == 0 and "warning" not in done.err, done.err
    ids = pd.read_parquet(tmp_path / "same-tracks" / "vehicles.parquet")["vehicle_id"]
    assert {str(v)[0] for v in ids.unique()} == {"v", "w"}
