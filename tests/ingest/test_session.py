"""read_mcap's windows: batches decoded together give what batch-by-batch decoding gives,
the same first error included."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import orjson
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pedcli.errors import PedcliError
from pedcli.ingest import session
from pedcli.ingest.streams import read_part
from pedcli.io import log_schemas as ls
from pedcli.io.mcap_bulk import Options, Topic, write_mcap
from tests.ingest.scripted import scene

TOPICS = (ls.SCENE, ls.VEHICLE_STATE, ls.GAZE_TOPIC, ls.PEDESTRIAN_STATE)
BAD = {  # a hostile payload per topic and kind
    ls.VEHICLE_STATE: [b'{"vehicle_id": 5, "x": 1, "y": 2, "speed_mps": 3}',
                       b'{"vehicle_id": "v1", "x": 1, "y": 2, "speed_mps": 3, "lane": 2.5}',
                       b"[1, 2]"],
    ls.GAZE_TOPIC: [b'{"target_kind": "sky"}', b"not json"],
    ls.PEDESTRIAN_STATE: [b'{"x": 1.0, "y": 2.0}', b'{"pedestrian_id": "p", "x": "far"}'],
}


def _good(topic: str, k: int) -> bytes:
    if topic == ls.VEHICLE_STATE:
        return orjson.dumps({"vehicle_id": f"v{k % 3}", "x": 100.0 + k, "y": -30.0,
                             "speed_mps": 10.0, "lane": 1 + k % 2})
    if topic == ls.GAZE_TOPIC:
        return orjson.dumps({"target_kind": "road", "target_id": None, "confidence": 0.9})
    return orjson.dumps({"pedestrian_id": "p01", "x": 110.0 + k / 100, "y": -33.0})


def _mcap(bad: list[tuple[int, int]], n: int = 240) -> bytes:
    """A multi-chunk session of ``n`` messages after /scene; ``bad``: (message, kind) pairs
    replaced by a hostile payload of their topic."""
    channel = np.concatenate(([1], 2 + np.arange(n) % 3))
    payloads = [orjson.dumps(scene("p01-window").to_dict())]
    payloads += [_good(TOPICS[c - 1], k) for k, c in enumerate(channel[1:].tolist())]
    for pos, kind in bad:
        topic = TOPICS[int(channel[1 + pos % n]) - 1]
        payloads[1 + pos % n] = BAD[topic][kind % len(BAD[topic])]
    fh = io.BytesIO()
    write_mcap(fh, [Topic(t, ls.schema_name(t), ls.SCHEMA_ENCODING,
                          ls.schema_text(t).encode(), ls.MESSAGE_ENCODING) for t in TOPICS],
               channel, 10**18 + 10**7 * np.arange(n + 1), payloads,
               Options("test", chunk_size=1024))
    return fh.getvalue()


def _outcome(path: Path, parts: Path) -> object:
    """The error message, or the counts and part tables of the session."""
    try:
        rd = session.read_mcap(path, "s.mcap", parts, batch_messages=16)
    except PedcliError as exc:
        return str(exc)
    tables = {name: read_part(Path(p[0])) for name, p in rd.parts.items()}
    return rd.counts, {k: t.to_pylist() for k, t in tables.items()}


@settings(max_examples=30, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(bad=st.lists(st.tuples(st.integers(0, 10**4), st.integers(0, 2)), max_size=3))
def test_windows_match_batch_by_batch(tmp_path_factory: pytest.TempPathFactory,
                                      bad: list[tuple[int, int]]) -> None:
    folder = tmp_path_factory.mktemp("w")
    path = folder / "s.mcap"
    path.write_bytes(_mcap(bad))
    windowed = _outcome(path, folder / "a")  # one window: the whole file
    outcomes = {}
    for name, limit in (("WINDOW_MESSAGES", 1), ("WINDOW_MESSAGES", 37), ("WINDOW_BYTES", 900)):
        with pytest.MonkeyPatch.context() as mp:  # 1 message: every batch decoded on its own
            mp.setattr(session, name, limit)
            outcomes[limit] = _outcome(path, folder / f"w{limit}")
    assert windowed == outcomes[1] == outcomes[37] == outcomes[900]
    if bad:
        assert isinstance(windowed, str) and "s.mcap" in windowed
