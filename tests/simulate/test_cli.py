"""`pedcli simulate` end to end: files written, MCAP readable, bad options exit 2."""

from __future__ import annotations

import json
import subprocess
import sys

from mcap.reader import make_reader

from tests.conftest import REPO


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "pedcli", "simulate", *args], cwd=REPO,
                          capture_output=True, text=True)


def test_simulate_writes_sessions_and_summary(tmp_path):
    out = _run("--participants", "1", "--seed", "2", "--out", str(tmp_path / "d"),
               "--crossings", "2", "--quiet")
    assert out.returncode == 0, out.stderr
    files = sorted(p.name for p in (tmp_path / "d").iterdir())
    assert files == [".pedcli-outputs.json", "p01-aggressive.mcap", "p01-defensive.mcap",
                     "p01-normal.mcap", "params.json", "simulation.json"]
    rec = json.loads((tmp_path / "d" / "simulation.json").read_text())
    assert json.loads((tmp_path / "d" / "params.json").read_text())["command"]["seed"] == 2
    assert rec["totals"]["sessions"] == 3 and rec["totals"]["crossings"] == 6
    with open(tmp_path / "d" / "p01-normal.mcap", "rb") as fh:
        reader = make_reader(fh)
        topics = {c.topic for c in reader.get_summary().channels.values()}
        msgs = list(reader.iter_messages(topics=["/scene"]))
    assert topics == {"/scene", "/pedestrian/state", "/vehicle/state", "/gaze",
                      "/truth/action", "/truth/gap"}
    scene = json.loads(msgs[0][2].data)
    assert scene["session_id"] == "p01-normal" and scene["road"]["lanes"] == 2


def test_bad_condition_and_participants_exit_2(tmp_path):
    for args in (["--conditions", "reckless"], ["--participants", "0"], ["--format", "xml"]):
        out = _run("--out", str(tmp_path / "x"), "--quiet", *args)
        assert out.returncode == 2
        assert "Traceback" not in out.stderr
        assert out.stderr.strip().count("\n") == 0
    assert not (tmp_path / "x").exists() or not any((tmp_path / "x").iterdir())
