"""The log writer: MCAP and CSV sessions that follow the log contract, deterministically."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pandas as pd
import pytest
from mcap.reader import make_reader

from pedcli.io.log_writer import DEFAULT_T0_NS, write_csv_session, write_mcap_session
from tests.io.sessions import small_log


def _messages(path: Path) -> list[tuple[str, int, dict]]:
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        return [(ch.topic, m.log_time, json.loads(m.data))
                for _, ch, m in reader.iter_messages(log_time_order=False)]


def test_mcap_scene_first_and_every_sample(tmp_path: Path) -> None:
    log = small_log()
    path = tmp_path / "s.mcap"
    write_mcap_session(log, path)
    msgs = _messages(path)
    assert msgs[0][0] == "/scene" and msgs[0][1] == DEFAULT_T0_NS
    assert msgs[0][2] == log.scene.to_dict()
    counts = pd.Series([m[0] for m in msgs]).value_counts()
    assert counts["/pedestrian/state"] == len(log.pedestrians)
    assert counts["/vehicle/state"] == len(log.vehicles)
    assert counts["/gaze"] == len(log.gaze)
    assert counts["/truth/action"] == 2 and counts["/truth/gap"] == 1
    times = [m[1] for m in msgs]
    assert times == sorted(times)
    peds = [m for m in msgs if m[0] == "/pedestrian/state"]
    assert peds[5][2]["x"] == log.pedestrians["x"].iloc[5]
    assert peds[5][1] - DEFAULT_T0_NS == round(log.pedestrians["t_s"].iloc[5] * 1e9)
    veh = [m[2] for m in msgs if m[0] == "/vehicle/state"]
    assert "lane" not in veh[3] and veh[5]["lane"] == 2
    gaze = [m[2] for m in msgs if m[0] == "/gaze"]
    assert gaze[1]["target_id"] is None


def test_mcap_messages_follow_their_schemas(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    write_mcap_session(small_log(), path)
    with open(path, "rb") as fh:
        for schema, channel, message in make_reader(fh).iter_messages():
            assert schema is not None and schema.encoding == "jsonschema"
            assert channel.message_encoding == "json"
            jsonschema.validate(json.loads(message.data), json.loads(schema.data))


def test_mcap_is_deterministic(tmp_path: Path) -> None:
    write_mcap_session(small_log(), tmp_path / "a.mcap")
    write_mcap_session(small_log(), tmp_path / "b.mcap")
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()


def test_mcap_without_summary(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    write_mcap_session(small_log(), path, summary=False, compression="lz4")
    with open(path, "rb") as fh:
        assert make_reader(fh).get_summary() is None
    assert len(_messages(path)) == 1 + 50 + 100 + 50 + 2 + 1


def test_mcap_rejects_negative_times(tmp_path: Path) -> None:
    log = small_log()
    log.pedestrians.loc[0, "t_s"] = -1.0
    with pytest.raises(ValueError, match="negative"):
        write_mcap_session(log, tmp_path / "s.mcap")
    assert not list(tmp_path.iterdir())


def test_csv_session_round_trip(tmp_path: Path) -> None:
    log = small_log()
    folder = tmp_path / "sess"
    write_csv_session(log, folder)
    names = sorted(p.name for p in folder.iterdir())
    assert names == ["gaze.csv", "pedestrian.csv", "scene.json", "truth_actions.csv",
                     "truth_gaps.csv", "vehicles.csv"]
    assert json.loads((folder / "scene.json").read_text()) == log.scene.to_dict()
    ped = pd.read_csv(folder / "pedestrian.csv")
    assert list(ped.columns) == ["t_s", "pedestrian_id", "x", "y"]
    assert (ped["x"].to_numpy() == log.pedestrians["x"].to_numpy()).all()
    veh = pd.read_csv(folder / "vehicles.csv")
    assert list(veh.columns) == ["t_s", "vehicle_id", "x", "y", "speed_mps", "lane"]
    assert pd.isna(veh["lane"].iloc[3])
    write_csv_session(log, tmp_path / "again")
    for name in names:
        assert (folder / name).read_bytes() == (tmp_path / "again" / name).read_bytes()
