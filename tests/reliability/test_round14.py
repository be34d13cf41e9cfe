"""Round 14 (docs/reliability.md, round 14): what round 13 left, and a fresh round of cases
by hand over every command; the ones that broke a rule. Inputs are the repo's sample logs,
the shipped gap model and synthetic gaps tables; no dataset is fetched."""

from __future__ import annotations

import json
import shutil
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
    of the same topic (vehicle ids prefixed ``w``, 3 m further on): with another schema
    whose speed field is ``speed_kmh`` (two recorders, or a field renamed between them), or
    the same schema."""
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
                obj["x"] += 3.0  # another car beside it, not a copy (copies are refused)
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


# --- YAML files users write -------------------------------------------------------------------

_BOMB = ["a: &a [x, x, x, x, x, x, x, x, x, x]"] + [
    f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]"
    for p, c in zip("abcdefgh", "bcdefghi", strict=True)]


def _bag(tmp_path: Path) -> Path:
    from tests.ingest.ros2_bag import write_bag

    (tmp_path / "logs").mkdir()
    write_bag(tmp_path / "logs" / "lab.mcap", seconds=6.0)
    return tmp_path / "logs" / "lab.mcap"


def test_a_topic_map_with_an_alias_bomb_is_refused_at_once(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Nine lines of YAML aliases repeating aliases (10^9 values) as one field's value: on
    01da8d8 ingest --topics had not finished after 10 min (the JSON Schema check walks
    every value; PyYAML builds them as shared references in no time). Now one line, before
    any walk."""
    from tests.ingest.ros2_bag import TOPIC_MAP

    bag = _bag(tmp_path)
    anchors = "streams:\n  _anchors:\n" + "".join(f"    {line}\n" for line in _BOMB)
    text = TOPIC_MAP.replace("streams:\n", anchors, 1).replace(
        "      x: pose.pose.position.x\n", "      x: {norm: *i}\n")
    (tmp_path / "map.yaml").write_text(text)
    out = tmp_path / "tracks"
    line = _refused(call(["ingest", str(bag), "--topics", str(tmp_path / "map.yaml"), "--out",
                          str(out)], capsys), out)
    assert "not a readable YAML topic map: its aliases expand it to 2.35e+09 values" in line


@pytest.mark.parametrize("where", ["topic map", "convert tracks spec", "convert dut geometry"])
def test_a_key_given_twice_in_a_users_yaml_is_refused(tmp_path: Path, where: str) -> None:
    """PyYAML keeps the last of two equal keys without a word: a topic map's second
    ``vehicles`` stream replaced the first, a spec's second ``fps`` the first, a geometry
    file's second ``dut-01`` the first (on 01da8d8 all read, exit 0). Now refused, naming
    the key and its line (as pipeline files have been since round 13)."""
    from pedcli.convert.combine import read_overrides
    from pedcli.convert.tracks import load_spec
    from pedcli.errors import InputError
    from pedcli.ingest.topicmap import load_topic_map
    from tests.ingest.ros2_bag import TOPIC_MAP

    p = tmp_path / "file.yaml"
    if where == "topic map":
        p.write_text(TOPIC_MAP + "  vehicles:\n    topic: /other\n    fields: {}\n")
        load, key = load_topic_map, "vehicles"
    elif where == "convert tracks spec":
        p.write_text("fps: 25\ncolumns: {id: id, frame: f, x: x, y: y}\nfps: 30\n"
                     "sessions: []\n")
        load, key = load_spec, "fps"
    else:
        entry = "  origin_xy_m: [1, 2]\n  road_width_m: 7\n  crosswalk_width_m: 3\n"
        p.write_text(f"dut-01:\n{entry}dut-01:\n{entry}")
        load, key = read_overrides, "dut-01"
    with pytest.raises(InputError, match=rf"line \d+: .*duplicated key '{key}'$|"
                                         rf"duplicated key '{key}' \(line \d+"):
        load(p)


# --- the road's heading --------------------------------------------------------------------

def _csv_session(tmp_path: Path, heading: float) -> Path:
    session = tmp_path / f"h{heading:g}" / "p01-normal"
    shutil.copytree(REPO / "sample_logs" / "csv" / "p01-normal", session)
    scene = json.loads((session / "scene.json").read_text())
    scene["crosswalk"]["road_heading_rad"] = heading
    (session / "scene.json").write_text(json.dumps(scene))
    return session


@pytest.mark.parametrize("heading", [2.0944 + 1.5708])
def test_a_road_heading_in_degrees_or_turned_90_degrees_is_warned(
        tmp_path: Path, heading: float, capsys: pytest.CaptureFixture[str]) -> None:
    """The crosswalk's heading given for the road's (90 degrees more): on 01da8d8 ingested
    without a word, every vehicle driving across the road in the crosswalk frame (features
    then found 7 gaps where there are 3). Now a warning naming vehicles.csv (100 % of the
    vehicles' travel across the road); the sample session as it is reads without a warning
    (the DUT clips' share is at most 0.44, where traffic turns). The heading in degrees
    (120), warned in round 14, is refused since round 15 (test_round15)."""
    session = _csv_session(tmp_path, heading)
    out = session.parent / "tracks"
    done = call(["ingest", str(session), "--out", str(out)], capsys)
    warned = [line for line in done.err.splitlines() if line.startswith("warning: ")]
    assert done.code == 0
    turned = [w for w in warned if w.startswith(f"warning: {session / 'vehicles.csv'}: "
                                                "vehicles: ") and "across the road" in w]
    assert len(turned) == 1, warned
    good = _csv_session(tmp_path, 2.0944)
    done = call(["ingest", str(good), "--out", str(good.parent / "tracks")], capsys)
    assert done.code == 0 and "warning" not in done.err, done.err


def test_a_vehicle_repeated_under_another_id_is_warned(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Every row of vehicle v0003 appended again as v9003 (a file joined twice, the copy
    renumbered): on 01da8d8 ingested as two vehicles in one place without a word, each
    opening its own gaps. Now a warning naming both ids (not a refusal: the real DUT clip
    04 has two pedestrians, ped-10 and ped-11, with the very same 145 samples); --strict
    refuses."""
    session = _csv_session(tmp_path, 2.0944)
    df = pd.read_csv(session / "vehicles.csv", dtype={"vehicle_id": str})
    copy = df[df["vehicle_id"] == "v0003"].assign(vehicle_id="v9003")
    pd.concat([df, copy]).sort_values("t_s", kind="stable").to_csv(
        session / "vehicles.csv", index=False)
    done = call(["ingest", str(session), "--out", str(session.parent / "tracks")], capsys)
    assert done.code == 0
    assert (f"warning: {session / 'vehicles.csv'}: vehicles: 1 vehicle(s) repeat another "
            "vehicle's samples exactly (the same times and positions): vehicle v9003 is "
            "vehicle v0003 under another id") in done.err, done.err
    out = session.parent / "strict"
    line = _refused(call(["ingest", str(session), "--out", str(out), "--strict"], capsys), out)
    assert "vehicle v9003 is vehicle v0003 under another id" in line


def test_negative_vehicle_speeds_are_warned(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Every vehicle speed logged negative (a signed velocity): on 01da8d8 ingest and
    features read it without a word (features wrote gaps with av_speed_mps -15.7, which train
    then refused naming the gaps table). Now ingest warns, naming vehicles.csv."""
    session = _csv_session(tmp_path, 2.0944)
    df = pd.read_csv(session / "vehicles.csv", dtype={"vehicle_id": str})
    df["speed_mps"] = -df["speed_mps"]
    df.to_csv(session / "vehicles.csv", index=False)
    done = call(["ingest", str(session), "--out", str(session.parent / "tracks")], capsys)
    assert done.code == 0
    assert f"warning: {session / 'vehicles.csv'}: vehicles: 1569 of 1569 samples have a " \
           "negative speed_mps" in done.err, done.err


# --- convert ----------------------------------------------------------------------------------

def _dut_clip(tmp_path: Path) -> Path:
    """Synthetic DUT clip 01 (tests/convert/synthetic.py) in ``tmp_path/dut``."""
    from tests.convert.synthetic import write_clip

    src = tmp_path / "dut"
    src.mkdir()
    write_clip(src, "01")
    return src


def test_convert_dut_refuses_rows_of_another_label(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """50 rows of the pedestrian file labelled ``bicycle``: on 01da8d8 converted as
    pedestrians without a word (the label column was not read). Now refused, naming the
    line and the label; the clip as written converts."""
    src = _dut_clip(tmp_path)
    ped = next(src.glob("*_traj_ped_filtered.csv"))
    assert call(["convert", "dut", str(src), "--out", str(tmp_path / "good")],
                capsys).code == 0
    df = pd.read_csv(ped)
    df.loc[df.index[:50], "label"] = "bicycle"
    df.to_csv(ped, index=False)
    out = tmp_path / "logs"
    line = _refused(call(["convert", "dut", str(src), "--out", str(out)], capsys), out)
    assert line == (f"pedcli: error: {ped}: line 2, column label: 'bicycle' (50 row(s) of "
                    "label(s) 'bicycle'); this file holds label 'ped' only: other agents "
                    "would be read as its own"), line


@pytest.mark.parametrize("twice", ["as vehicles too", "in a second session"])
def test_convert_tracks_refuses_a_file_read_by_two_sources(
        tmp_path: Path, twice: str, capsys: pytest.CaptureFixture[str]) -> None:
    """The pedestrian file given again as the vehicles' source, or a session copied under
    another id: on 01da8d8 converted without a word (every pedestrian also a vehicle; one
    clip counted as two sessions). Now refused, naming both sources."""
    import yaml

    src = _dut_clip(tmp_path)
    ped = next(src.glob("*_traj_ped_filtered.csv")).name
    veh = next(src.glob("*_traj_veh_filtered.csv")).name
    session = {"id": "dut-01", "scene": {"crosswalk_centre_m": [16.0, 8.0],
                                         "road_heading_rad": 1.6, "crosswalk_width_m": 3.0,
                                         "lanes": 2, "lane_width_m": 3.5, "one_way": False},
               "sources": [{"files": ped, "agent": "pedestrian"},
                           {"files": veh, "agent": "vehicle", "id_prefix": "veh-"}]}
    spec = {"root": str(src), "fps": 23.98,
            "columns": {"id": "id", "frame": "frame", "x": "x_est", "y": "y_est"},
            "sessions": [session]}
    (tmp_path / "good.yaml").write_text(yaml.safe_dump(spec))
    assert call(["convert", "tracks", str(tmp_path / "good.yaml"), "--out",
                 str(tmp_path / "good")], capsys).code == 0
    if twice == "as vehicles too":
        session["sources"][1]["files"] = ped
        where, other, kinds = "sessions[0].sources[1]", "sessions[0].sources[0]", \
            "as pedestrians there, as vehicles here"
    else:
        spec["sessions"].append({**session, "id": "dut-01b"})
        where, other, kinds = "sessions[1].sources[0]", "sessions[0].sources[0]", \
            "as pedestrians there, as pedestrians here"
    (tmp_path / "spec.yaml").write_text(yaml.safe_dump(spec))
    out = tmp_path / "logs"
    line = _refused(call(["convert", "tracks", str(tmp_path / "spec.yaml"), "--out", str(out)],
                         capsys), out)
    assert line.startswith(f"pedcli: error: {tmp_path / 'spec.yaml'}: {where}.files: {ped} is "
                           f"also read by {other}: rows of it would be converted twice "
                           f"({kinds})"), line


def test_a_gaps_header_naming_a_column_twice_is_refused(tmp_path: Path) -> None:
    """``av_distance_m`` twice in the header (two exports joined side by side, the second
    in mm): on 01da8d8 pandas renamed the second ``av_distance_m.1`` and train used the
    first without a word."""
    df = _gaps_table(tmp_path)
    text = df.assign(extra=df["av_distance_m"] * 1000).to_csv(index=False)
    (tmp_path / "twice.csv").write_text(text.replace(",extra", ",av_distance_m", 1))
    with pytest.raises(SchemaError, match=r"the header names column\(s\) av_distance_m twice"):
        load_gaps(tmp_path / "twice.csv")
