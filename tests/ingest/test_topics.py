"""`ingest --topics MAP.yaml`: a ROS 2 bag (CDR) written here, a JSON log of another lab and
a protobuf one, mapped to the log contract; bad maps named in one line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pedcli
from pedcli.errors import InputError, SceneError, SchemaError
from pedcli.frames import world_to_crosswalk
from pedcli.ingest import ingest
from pedcli.ingest.topicmap import load_topic_map
from tests.conftest import REPO
from tests.helpers import write_json_mcap
from tests.ingest.ros2_bag import SCENE, T0_NS, TOPIC_MAP, write_bag


@pytest.fixture
def bag(tmp_path: Path) -> tuple[Path, Path, dict[str, list]]:
    logs = tmp_path / "logs"
    logs.mkdir()
    truth = write_bag(logs / "lab-ros2.mcap")
    tmap = tmp_path / "ros2.yaml"
    tmap.write_text(TOPIC_MAP, encoding="utf-8")
    return logs, tmap, truth


def test_ros2_bag_becomes_the_contract_tables(bag, tmp_path: Path) -> None:
    logs, tmap, truth = bag
    res = ingest([logs], tmp_path / "tracks", topics=tmap)
    tracks = pedcli.load_tracks(tmp_path / "tracks")
    ped, veh, sess = tracks["pedestrians"], tracks["vehicles"], tracks["sessions"]
    assert sess["session_id"].tolist() == ["lab-ros2"]
    assert sess["start_time_ns"].tolist() == [T0_NS]  # the first pose's header stamp
    assert sess["source_format"].tolist() == ["mcap"]
    # positions: world -> crosswalk frame with the side file's scene; times: header stamps
    t, x, y = (np.array(c) for c in zip(*truth["ped"], strict=True))
    ex, ey = world_to_crosswalk(x, y, tuple(SCENE["crosswalk"]["origin_xy"]),
                                SCENE["crosswalk"]["road_heading_rad"])
    assert len(ped) == len(t) and set(ped["pedestrian_id"]) == {"ped1"}
    np.testing.assert_allclose(ped["t_s"], t, atol=1e-9)
    np.testing.assert_allclose(ped["x_m"], ex, atol=1e-9)
    np.testing.assert_allclose(ped["y_m"], ey, atol=1e-9)
    assert set(veh["vehicle_id"]) == {"av1"} and len(veh) == len(truth["av"])
    np.testing.assert_allclose(veh["speed_mps"], 8.0)  # the norm of the twist
    assert veh["lane"].isna().all() and tracks["gaze"].empty
    # vehicle travels along world +y = the road heading: crosswalk x grows
    assert np.all(np.diff(veh["x_m"]) > 0)
    rep = res.report.sessions[0]
    assert rep["reader"]["mode"] == "topic map"
    assert rep["reader"]["mapped_messages"] == {"/av/odom": 40, "/ped/pose": 120}
    assert rep["ignored"]["topics"] == {"/rosout_like": 1}
    assert any("/rosout_like" in w for w in res.warnings)
    assert res.report.parameters["topics"] == str(tmap)


def test_features_run_on_the_mapped_tracks(bag, tmp_path: Path) -> None:
    from pedcli.features.stage import run_features

    logs, tmap, _ = bag
    ingest([logs], tmp_path / "tracks", topics=tmap)
    run_features(tmp_path / "tracks", tmp_path / "features")
    feats = pedcli.load_features(tmp_path / "features")
    assert len(feats["actions"]) == 120


def test_json_log_of_another_lab_with_a_scene_topic(tmp_path: Path) -> None:
    messages: list[tuple[str, int, object]] = [
        ("/lab/people", 900, {"who": 7, "p": [10.0, 5.0]}), ("/lab/scene", 1_000, SCENE)]
    for k in range(5):
        t = 1_000 + k * 100_000_000
        messages += [("/lab/people", t, {"who": 7, "p": [10.0 + 0.1 * k, 5.0],
                                         "t_ms": t // 1_000_000}),
                     ("/lab/eyes", t, {"code": k % 2, "obj": None})]
    path = write_json_mcap(tmp_path / "other.mcap", messages)
    tmap = tmp_path / "lab.yaml"
    tmap.write_text("""
scene: {topic: /lab/scene}
streams:
  pedestrians:
    topic: /lab/people
    fields: {pedestrian_id: who, x: "p[0]", y: "p[1]"}
  gaze:
    topic: /lab/eyes
    fields:
      target_kind: {field: code, map: {0: road, 1: vehicle}}
      target_id: obj
""", encoding="utf-8")
    ingest([path], tmp_path / "tracks", topics=tmap)
    tracks = pedcli.load_tracks(tmp_path / "tracks")
    ped = tracks["pedestrians"]
    assert tracks["sessions"]["start_time_ns"].tolist() == [1_000]  # the scene's log_time
    assert ped["pedestrian_id"].unique().tolist() == ["7"]  # integer ids become strings
    np.testing.assert_allclose(ped["t_s"], [-1e-7, 0, 0.1, 0.2, 0.3, 0.4], atol=1e-12)
    # heading pi/2: world +x is crosswalk -y
    np.testing.assert_allclose(ped["y_m"].iloc[1:], -0.1 * np.arange(5.0), atol=1e-9)
    assert tracks["gaze"]["target_kind"].tolist() == ["road", "vehicle"] * 2 + ["road"]


def test_protobuf_log(tmp_path: Path) -> None:
    from google.protobuf import descriptor_pb2, descriptor_pool
    from google.protobuf.message_factory import GetMessageClass
    from mcap_protobuf.writer import Writer

    fdp = descriptor_pb2.FileDescriptorProto(name="lab/pose.proto", package="lab",
                                             syntax="proto3")
    msg = fdp.message_type.add(name="Pose")
    for i, (name, typ) in enumerate([("id", 9), ("x", 1), ("y", 1)], start=1):
        msg.field.add(name=name, number=i, type=typ, label=1)
    pool = descriptor_pool.DescriptorPool()
    pose_cls = GetMessageClass(pool.Add(fdp).message_types_by_name["Pose"])
    path = tmp_path / "proto.mcap"
    with open(path, "wb") as fh, Writer(fh) as w:
        for k in range(4):
            w.write_message("/pose", pose_cls(id="a", x=10.0, y=5.0 + k),
                            log_time=T0_NS + k * 10**8, publish_time=T0_NS + k * 10**8)
    (tmp_path / "proto.scene.json").write_text(json.dumps(SCENE))
    tmap = tmp_path / "p.yaml"
    tmap.write_text("scene: {file: '{stem}.scene.json'}\nstreams:\n  pedestrians:\n"
                    "    topic: /pose\n    fields: {pedestrian_id: id, x: x, y: y}\n")
    ingest([path], tmp_path / "tracks", topics=tmap)
    ped = pedcli.load_tracks(tmp_path / "tracks")["pedestrians"]
    np.testing.assert_allclose(ped["x_m"], np.arange(4.0), atol=1e-9)
    np.testing.assert_allclose(ped["t_s"], [0, 0.1, 0.2, 0.3])


@pytest.mark.parametrize("text, message", [
    ("scene: {file: s.json}\n", "streams"),
    ("scene: {file: s.json}\nstreams: {cars: {topic: /a, fields: {}}}\n", "cars"),
    ("scene: {file: s.json}\nstreams:\n  pedestrians: {topic: /a, fields: {x: p.x}}\n",
     "no mapping for pedestrian_id, y"),
    ("scene: {file: s.json}\nstreams:\n  pedestrians:\n    topic: /a\n    fields: "
     "{pedestrian_id: i, x: a, y: b, speed: c}\n", "speed is not a field"),
    ("scene: {file: s.json}\nstreams:\n  pedestrians:\n    topic: /a\n    time: {field: t}\n"
     "    fields: {pedestrian_id: i, x: a, y: b}\n", "streams.pedestrians"),
    ("scene: {file: s.json}\nstreams:\n  pedestrians: {topic: /a, fields: {pedestrian_id: i, "
     "x: a, y: b}}\n  vehicles: {topic: /a, fields: {vehicle_id: i, x: a, y: b, speed_mps: "
     "c}}\n", "mapped twice"),
    ("[1, 2", "not a readable YAML"),
])
def test_bad_topic_maps_are_named(tmp_path: Path, text: str, message: str) -> None:
    p = tmp_path / "map.yaml"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(InputError, match=message) as err:
        load_topic_map(p)
    assert str(err.value).startswith(str(p)) and "\n" not in str(err.value)


def test_bad_sessions_are_named(bag, tmp_path: Path) -> None:
    logs, tmap, _ = bag
    (logs / "lab-ros2.scene.json").unlink()
    with pytest.raises(SceneError, match="no scene side file"):
        ingest([logs], tmp_path / "t1", topics=tmap)
    write_bag(logs / "lab-ros2.mcap")
    tmap.write_text(TOPIC_MAP.replace("pose.position.y", "pose.position.w"), encoding="utf-8")
    with pytest.raises(SchemaError, match=r"/ped/pose message 1: the topic map names a field"):
        ingest([logs], tmp_path / "t2", topics=tmap)
    tmap.write_text(TOPIC_MAP.replace("pedestrian_id: {value: ped1}", "pedestrian_id: ped1"),
                    encoding="utf-8")
    with pytest.raises(SchemaError, match=r"constants are written \{value: \.\.\.\}"):
        ingest([logs], tmp_path / "t3", topics=tmap)
    assert not any((tmp_path / d).exists() for d in ("t1", "t2", "t3"))


def test_cli_ingest_topics_and_the_error_line(bag, tmp_path: Path) -> None:
    logs, tmap, _ = bag
    run = [sys.executable, "-m", "pedcli", "ingest", str(logs), "--out", str(tmp_path / "o")]
    ok = subprocess.run([*run, "--topics", str(tmap), "--quiet"], cwd=REPO,
                        capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    assert pedcli.load_tracks(tmp_path / "o")["pedestrians"].shape[0] == 120
    plain = subprocess.run(run, cwd=REPO, capture_output=True, text=True)
    assert plain.returncode == 2 and "no /scene message" in plain.stderr
    missing = subprocess.run([*run, "--topics", str(tmp_path / "none.yaml")], cwd=REPO,
                             capture_output=True, text=True)
    assert missing.returncode == 2
    assert missing.stderr.strip().splitlines() == [
        f"pedcli: error: {tmp_path / 'none.yaml'}: no such topic map file; expected a YAML "
        "file (see docs/design.md)"]
    assert "Traceback" not in missing.stderr
