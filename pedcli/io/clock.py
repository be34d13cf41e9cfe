"""Clock steps between streams, told by the order a recorder wrote their messages in.

A recorder writes messages as they arrive. When two streams run on one clock, neighbouring
messages of the two in the file carry times a few milliseconds apart. When one stream's
clock steps (a sensor's clock set forward, a log writer that stamps messages with the
sensor's own time), its messages keep arriving among the others' but their times move by
the step: the difference between neighbouring messages of the two streams changes by the
step and keeps the new value. Nothing in the sorted tracks shows this for an agent standing
still, so it is told here, in file order:

- a dropout (messages lost) leaves no neighbouring pairs while it lasts and the same
  difference after it;
- a step of the whole log moves every stream alike (the tracks show it:
  :func:`pedcli.io.motion.time_jumps`);
- a file written stream by stream (not interleaved) has too few neighbouring pairs to be
  judged, and is not.

The differences of each pair of streams are summarised by the median of every
:data:`BLOCK` neighbouring pairs (in file order); a rolling median of :data:`RUN` such
blocks that moves more than :data:`STEP_S` from its first value is a step.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

BLOCK = 32  # neighbouring pairs of two streams summarised by one median
RUN = 3  # blocks of a rolling median (a level must hold for about two blocks)
STEP_S = 2.0  # a move of the rolling median this large is a clock step


@dataclass
class ClockWatch:
    """Neighbouring messages of different streams, in file order (see the module)."""

    # per pair of streams (a < b): (median of t(b) - t(a), t(a) of the block's first pair)
    blocks: dict[tuple[str, str], list[tuple[float, int]]] = field(default_factory=dict)
    # per stream: the largest step back in time between two of its messages in a row
    back: dict[str, float] = field(default_factory=dict)
    _pending: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]] = field(
        default_factory=dict)
    _codes: dict[str, int] = field(default_factory=dict)  # stream -> code, as first seen
    _last: tuple[int, int] | None = None  # (code, time) of the last message added
    _last_of: dict[int, int] = field(default_factory=dict)  # code -> its last time

    def add(self, keys: np.ndarray, names: dict[int, str], times_ns: np.ndarray) -> None:
        """Messages in file order: ``keys`` (small non-negative ints, e.g. channel ids)
        named by ``names`` (the stream or topic; keys of one name are one stream), their
        times in ns. All array operations: a message costs no Python step."""
        if not len(keys):
            return
        keys = np.asarray(keys, np.int64)
        lut = np.full(max(max(names, default=0), int(keys.max())) + 1, -1, np.int64)
        for k_, name in names.items():
            lut[k_] = self._codes.setdefault(name, len(self._codes))
        c = lut[keys]
        t = np.asarray(times_ns, np.int64)
        if (c < 0).any():  # a key without a name: not a stream (left out)
            t, c = t[c >= 0], c[c >= 0]
        if not len(c):
            return
        if self._last is not None:
            c = np.concatenate([[self._last[0]], c])
            t = np.concatenate([[self._last[1]], t])
        self._last = (int(c[-1]), int(t[-1]))
        streams = sorted(self._codes, key=self._codes.__getitem__)
        for code in np.flatnonzero(np.bincount(c)).tolist():
            ts = t[c == code]
            if code in self._last_of:  # (the carried message, if it is this stream's, twice)
                ts = np.concatenate([[self._last_of[code]], ts])
            if len(ts) > 1:
                step = float(np.max(ts[:-1] - ts[1:])) / 1e9
                if step > self.back.get(streams[code], 0.0):
                    self.back[streams[code]] = step
            self._last_of[code] = int(ts[-1])
        k = np.flatnonzero(c[1:] != c[:-1])
        if not len(k):
            return
        a, b = c[k], c[k + 1]
        d = (t[k + 1] - t[k]).astype(np.float64) / 1e9
        # each pair as (the stream named first, the other), in file order: d = t(b) - t(a)
        rank = np.empty(len(streams), np.int64)
        rank[np.argsort(np.array(streams, dtype=object), kind="stable")] = np.arange(
            len(streams))
        first = rank[a] < rank[b]
        lo, hi = np.where(first, a, b), np.where(first, b, a)
        d = np.where(first, d, -d)
        at_all = np.where(first, t[k], t[k + 1])  # the time of the message of a
        width = len(streams)
        pair = lo * width + hi
        for pid in np.flatnonzero(np.bincount(pair)).tolist():
            sel = pair == pid
            pair_key = (streams[pid // width], streams[pid % width])
            at = at_all[sel]
            old = self._pending.get(pair_key)
            diffs = d[sel]
            if old is not None:
                diffs, at = np.concatenate([old[0], diffs]), np.concatenate([old[1], at])
            n = len(diffs) // BLOCK * BLOCK
            if n:
                medians = np.median(diffs[:n].reshape(-1, BLOCK), axis=1)
                self.blocks.setdefault(pair_key, []).extend(
                    zip(medians.tolist(), at[:n:BLOCK].tolist(), strict=True))
            self._pending[pair_key] = (diffs[n:], at[n:])

    @staticmethod
    def joined(watches: Iterable[ClockWatch]) -> ClockWatch:
        """Watches of consecutive parts of one file (chunk ranges), as one."""
        out = ClockWatch()
        for w in watches:
            for key, blocks in w.blocks.items():
                out.blocks.setdefault(key, []).extend(blocks)
            for name, step in w.back.items():
                out.back[name] = max(step, out.back.get(name, 0.0))
        return out

    def step(self, streams: Iterable[str]) -> tuple[str, str, float, int, bool] | None:
        """The first clock step between two of ``streams``: ``(stepped, other, step_s,
        at_ns, sure)``: the stream whose times moved, by how much against ``other``, and the
        time on ``other``'s clock of the first block after it. ``sure`` when every stepping
        pair has ``stepped`` and the other stream of a stepping pair is steady against a
        third (with two streams only, either may have stepped: ``stepped`` is then the
        later-named one). None when there
        is no step."""
        wanted = set(streams)
        found, steady = [], []
        for (a, b), blocks in sorted(self.blocks.items()):
            if a not in wanted or b not in wanted or len(blocks) < 2 * RUN:
                continue
            m = np.array([x for x, _ in blocks])
            roll = np.median(np.lib.stride_tricks.sliding_window_view(m, RUN), axis=1)
            moved = np.flatnonzero(np.abs(roll - roll[0]) > STEP_S)
            if len(moved):
                i = int(moved[0])
                found.append((blocks[i + RUN // 2][1], a, b, float(roll[i] - roll[0])))
            else:
                steady.append({a, b})
        if not found:
            return None
        # the stream every stepping pair has, and no steady pair (a stream steady against
        # a third one kept its clock)
        common = set.intersection(*({a, b} for _, a, b, _ in found))
        candidates = common - set().union(*steady) if len(common) > 1 else common
        at, a, b, delta = min(found)
        sure = len(candidates) == 1 and (len(found) > 1 or bool(steady))
        if sure:
            stepped = next(iter(candidates))
            at, a, b, delta = min(f for f in found if stepped in f[1:3])
        else:
            stepped = b
        if stepped == a:  # delta is t(b) - t(a): a moved by -delta; at is on a's clock
            return a, b, -delta, at + round(delta * 1e9), sure
        return b, a, delta, at, sure


def step_message(watch: ClockWatch, streams: Iterable[str], t0_ns: int) -> str | None:
    """The clock step :meth:`ClockWatch.step` finds, as one message (None when none)."""
    found = watch.step(streams)
    if found is None:
        return None
    stepped, other, delta, at, sure = found
    what = (f"the times of {stepped} move {delta:+.3f} s against those of {other}" if sure
            else f"the times of {stepped} and {other} move {abs(delta):.3f} s apart")
    return (f"{what} at about t = {(at - t0_ns) / 1e9:.1f} s (on the clock of {other}): in "
            "the file their messages come in turn, as they arrived: one topic's clock "
            "stepped? Correct the times or split the log at the step")
