"""decode_batch: payloads decoded together give what each payload decoded alone gives."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pedcli.errors import SchemaError
from pedcli.ingest.decode import decode_batch
from pedcli.io.mcap_reader import _joined

TOPIC = "/pedestrian/state"
GOOD = b'{"pedestrian_id":"p","x":1.5,"y":2}'
PIECES = [b"{", b"}", b"[", b"]", b",", b":", b" ", b"\n", b'"pedestrian_id"', b'"p"',
          b'"x"', b"1", b'"}{"', b'"{"', b"null", GOOD]


def _outcome(payloads: list[bytes], first: int = 1) -> object:
    data, bounds = _joined(payloads)
    try:
        return decode_batch(TOPIC, data, bounds, first, "f.mcap").to_pylist()
    except SchemaError as exc:
        return str(exc)


def _one_by_one(payloads: list[bytes]) -> object:
    rows: list[object] = []
    for k, p in enumerate(payloads):
        got = _outcome([p], k + 1)
        if isinstance(got, str):
            return got  # the first payload that fails, named by its number
        rows += got  # type: ignore[arg-type]
    return rows


@pytest.mark.parametrize("payloads", [
    [b'{"pedestrian_id":"a","x":1,"y":2}{"pedestrian_id":"b","x":3,"y":4}', b"{}"],
    [b'{"pedestrian_id":"a","x":1,"y":2} 5}', GOOD],
    [b'{"pedestrian_id":"a","x":1,"y":2}}', GOOD],
    [b'{"pedestrian_id":"a","x":{"y":2}', b'{"z":1}}'],
    [b'{"pedestrian_id":"a","x":[{"y":2}', b'{"z":1}]}'],
    [b'{"pedestrian_id":"a","x":1,"y":"}', b'{"pedestrian_id":"b"}'],
    [b'{"pedestrian_id":"{a}","x":1,"y":2}', b'{"pedestrian_id":"b}","x":3,"y":4}'],
])
def test_joined_payloads_decode_as_each_alone(payloads: list[bytes]) -> None:
    assert _outcome(payloads) == _one_by_one(payloads)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.lists(st.sampled_from(PIECES), min_size=1, max_size=7).map(b"".join),
                min_size=1, max_size=4))
def test_any_payloads_decode_as_each_alone(payloads: list[bytes]) -> None:
    assert _outcome(payloads) == _one_by_one(payloads)


@pytest.mark.parametrize("topic, payloads", [
    (TOPIC, [b"{}", b"{"]),  # a missing id before a later payload that is not JSON
    (TOPIC, [b"{}", b'{"pedestrian_id":"p","x":"one"}']),  # ... before a later wrong type
    ("/truth/action", [b'{"pedestrian_id":"p","action":"fly"}', b'{"action":"wait"}']),
    ("/truth/action", [b'{"action":"wait"}', b'{"pedestrian_id":"p","action":"fly"}']),
])
def test_the_first_bad_record_is_named_whatever_comes_after(topic: str,
                                                             payloads: list[bytes]) -> None:
    alone = []
    for k, p in enumerate(payloads):
        data, bounds = _joined([p])
        try:
            decode_batch(topic, data, bounds, k + 1, "f.mcap")
        except SchemaError as exc:
            alone.append(str(exc))
    data, bounds = _joined(payloads)
    with pytest.raises(SchemaError) as got:
        decode_batch(topic, data, bounds, 1, "f.mcap")
    assert str(got.value) == alone[0] and "message 1:" in alone[0]
