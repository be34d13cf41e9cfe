"""Units told by physics: how fast the people and vehicles of a track table move.

Positions in centimetres, millimetres or pixels read as metres, or times in milliseconds or
frames read as seconds, stay inside :data:`pedcli.plausible.LIMITS` for a scene of a few tens
of metres, but they make people move faster than anyone runs or slower than anyone walks. Each
agent's *moving speed* is the 90th percentile of its speed over windows of at least
:data:`WINDOW_S` (so tracker jitter between frames does not count; a waiting pedestrian's
walk still does), or its whole track's when that is shorter. The bounds are physical, not
fitted to any data set:

- the median pedestrian moves faster than anyone runs (:data:`PERSON_MAX_MPS`, the 100 m
  world record's peak is 12.4 m/s): an error;
- the fastest tenth of the pedestrians moves slower than half the slowest walking pace
  (:data:`SLOW_WALK_MPS` / 2; frail elderly people walk at about 0.5 m/s): a warning (a data
  set of people standing still is possible, one of people crossing a road at that pace not);
- the median vehicle moves faster than :data:`pedcli.plausible.LIMITS` ``speed_mps``: an error;
- a vehicle speed column that is not the speed of the positions (the median ratio over
  moving samples beyond :data:`SPEED_RATIO`): an error (km/h give 3.6, mph 2.24).

The same bounds hold for every agent, not only the median one (:func:`agent_problem`,
:func:`speed_column_outliers`): a file whose rows of one agent are in other units than the
others' (one vehicle's positions in centimetres, one vehicle's speed in km/h; a file joined
from two sources) has a median that looks right. A single pedestrian faster than anyone runs,
a single vehicle beyond any road speed, or a single vehicle's speed column (over at least 10
moving windows of its own) off its positions' speed by more than :data:`SPEED_RATIO` is an
error naming the agent. On the real DUT clips 01-10 the fastest pedestrian moves at 2.8 m/s
and the vehicles' own ratios lie in 0.75-1.28.

A stream whose clock steps forward (one sensor's clock, or the log's) is told by its tracks
too (:func:`time_jumps`): an agent that moves before and after a hole of at least
:data:`JUMP_MIN_S` in its samples, but is found again where it was (within
:data:`JUMP_STILL` of its speed times the hole's length), did not vanish: its times jumped.
A real dropout (occlusion, a lost message) leaves the agent where it walked to; a hole of
fewer than :data:`JUMP_MIN_STEPS` sample steps is not judged (a track sampled at 2 Hz whose
walker stops just as two samples are lost).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pedcli.plausible import LIMITS

WINDOW_S = 1.0
PERSON_MAX_MPS = 12.5
SLOW_WALK_MPS = 0.5
SPEED_RATIO = 2.0
MOVING_MPS = 1.0  # a vehicle sample counts for the speed-column check when its positions move
JUMP_MIN_S = 1.0  # holes in an agent's samples this long or longer are looked at,
JUMP_MIN_STEPS = 10  # ... when they are this many of the agent's median sample steps or more
JUMP_STILL = 0.1  # ... and are a jump of the clock when it moved at most this share of
#                   its speed before and after times the hole's length
JUMP_MOVING_MPS = {"pedestrian": SLOW_WALK_MPS, "vehicle": 2.0}  # moving before and after


def moving_speeds(t: np.ndarray, ids: np.ndarray, x: np.ndarray, y: np.ndarray,
                  window_s: float = WINDOW_S) -> np.ndarray:
    """Each agent's moving speed (distance units per time unit), in the order of its first
    row; NaN for an agent whose samples all share one time."""
    t = np.asarray(t, np.float64)
    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)
    codes, first = _codes(_ids(ids))
    order = np.lexsort((t, codes))
    t, x, y, codes = t[order], x[order], y[order], codes[order]
    cuts = np.flatnonzero(np.diff(codes)) + 1
    out = np.full(len(first), np.nan)
    for lo, hi in zip([0, *cuts.tolist()], [*cuts.tolist(), len(t)], strict=True):
        tt, xx, yy = t[lo:hi], x[lo:hi], y[lo:hi]
        if len(tt) < 2 or not tt[-1] > tt[0]:
            continue
        j = np.searchsorted(tt, tt + window_s, side="left")
        ok = j < len(tt)
        if ok.any():
            i = np.flatnonzero(ok)
            with np.errstate(all="ignore"):
                v = np.hypot(xx[j[ok]] - xx[i], yy[j[ok]] - yy[i]) / (tt[j[ok]] - tt[i])
            v = v[np.isfinite(v)]
            speed = float(np.quantile(v, 0.9)) if len(v) else np.nan
        else:  # shorter than one window: its whole span
            with np.errstate(all="ignore"):
                speed = float(np.hypot(xx[-1] - xx[0], yy[-1] - yy[0]) / (tt[-1] - tt[0]))
        out[int(codes[lo])] = speed
    return out


def _ids(ids: np.ndarray) -> np.ndarray:
    a = np.asarray(ids)
    return a if np.issubdtype(a.dtype, np.integer) else np.asarray(ids, dtype=object)


def _codes(ids: np.ndarray) -> tuple[np.ndarray, list[object]]:
    """Agent codes 0.. in the order of first appearance, and the agents (integer ids, e.g.
    Arrow dictionary indices, are taken as they are)."""
    if np.issubdtype(ids.dtype, np.integer):
        uniq, first, inverse = np.unique(ids, return_index=True, return_inverse=True)
        rank = np.empty(len(uniq), np.int64)
        rank[np.argsort(first, kind="stable")] = np.arange(len(uniq))
        return rank[inverse], list(uniq[np.argsort(first, kind="stable")])
    seen: dict[object, int] = {}
    codes = np.empty(len(ids), np.int64)
    for k, v in enumerate(ids):
        codes[k] = seen.setdefault(v, len(seen))
    return codes, list(seen)


def unit_problem(kind: str, speeds: np.ndarray) -> tuple[str, str] | None:
    """("error" | "warning", what the speeds say) when the moving speeds of ``kind``
    ("pedestrian" or "vehicle") agents are not those of people or vehicles in metres and
    seconds; None when they are (or nothing moves)."""
    v = np.asarray(speeds, np.float64)
    v = v[np.isfinite(v)]
    if not len(v):
        return None
    if kind == "pedestrian":
        median = float(np.median(v))
        if median > PERSON_MAX_MPS:
            return "error", (f"the median pedestrian moves at {median:.4g} m/s (each one's "
                             f"90th-percentile speed over {WINDOW_S:g} s, {len(v)} "
                             f"pedestrian(s)), faster than anyone runs ({PERSON_MAX_MPS:g} m/s)")
        fast = float(np.quantile(v, 0.9))
        if fast < SLOW_WALK_MPS / 2:
            return "warning", (f"the fastest tenth of the pedestrians moves at {fast:.3g} m/s "
                               f"(each one's 90th-percentile speed over {WINDOW_S:g} s, "
                               f"{len(v)} pedestrian(s)), under half the slowest walking pace "
                               f"({SLOW_WALK_MPS:g} m/s)")
        return None
    median = float(np.median(v))
    if median > LIMITS["speed_mps"]:
        return "error", (f"the median vehicle moves at {median:.4g} m/s (each one's "
                         f"90th-percentile speed over {WINDOW_S:g} s, {len(v)} vehicle(s)), "
                         f"faster than any road vehicle ({LIMITS['speed_mps']:g} m/s)")
    return None


def agent_problem(kind: str, speeds: np.ndarray, names: Sequence[object] | None = None
                  ) -> str | None:
    """What the fastest agents say when some of ``kind`` move beyond what any person runs
    or any road vehicle drives though the median one does not (their rows in other units
    than the others'); None otherwise. ``speeds`` as :func:`moving_speeds` gives them, in
    the order of ``names`` (the agents; their positions 0.. when not given)."""
    v = np.asarray(speeds, np.float64)
    ok = np.isfinite(v)
    if not ok.any():
        return None
    limit, what = ((PERSON_MAX_MPS, "faster than anyone runs") if kind == "pedestrian"
                   else (LIMITS["speed_mps"], "faster than any road vehicle"))
    median = float(np.median(v[ok]))
    beyond = np.flatnonzero(ok & (v > limit))
    if median > limit or not len(beyond):
        return None
    worst = int(beyond[np.argmax(v[beyond])])
    name = _name(names[worst] if names is not None else worst)
    return (f"{len(beyond)} of the {int(ok.sum())} {kind}s move {what} ({limit:g} m/s), "
            f"{kind} {name} at {v[worst]:.4g} m/s (its 90th-percentile speed over "
            f"{WINDOW_S:g} s), where the median {kind} moves at {median:.3g} m/s: its rows "
            "in other units than the others' (centimetres, millimetres, another source "
            "joined in?), or two agents under one id")


def _name(agent: object) -> str:
    """An agent for messages (features joins session and id with a NUL)."""
    return str(agent).replace("\x00", " ")


def _coded(code: int, agents: Sequence[object], names: Sequence[object] | None) -> str:
    """The agent behind a :func:`_codes` code, for messages (``names``: what integer ids
    stand for, as in :func:`track_problems`)."""
    agent = agents[code]
    return _name(names[int(agent)] if names is not None else agent)  # type: ignore[call-overload]


def speed_column_ratio(t: np.ndarray, ids: np.ndarray, x: np.ndarray, y: np.ndarray,
                       given: np.ndarray, window_s: float = WINDOW_S) -> float | None:
    """Median of the speed column against the speed of the positions over windows of
    ``window_s`` (each sample to the first one ``window_s`` later, same agent: the mean of
    |given| over the window against the distance over the window's time), over the windows
    that move at least :data:`MOVING_MPS` by either measure (times in milliseconds make the
    positions crawl, not the speed column); None when fewer than 10 do. Over a
    second tracker noise of a few centimetres changes the positions' speed by a few
    centimetres a second (a central difference between frames would double a slow car's
    speed at 5 cm and 30 Hz)."""
    return _median_ratio(_agent_ratios(t, ids, x, y, given, window_s))


def _median_ratio(ratios: list[tuple[int, np.ndarray]]) -> float | None:
    r_all = np.concatenate([r for _, r in ratios]) if ratios else np.zeros(0)
    return float(np.median(r_all)) if len(r_all) >= 10 else None


def speed_column_outliers(t: np.ndarray, ids: np.ndarray, x: np.ndarray, y: np.ndarray,
                          given: np.ndarray, names: Sequence[object] | None = None,
                          window_s: float = WINDOW_S) -> tuple[int, object, float] | None:
    """(how many, the worst agent, its ratio) of the agents whose own speed-column ratio
    (:func:`speed_column_ratio` over at least 10 of their own moving windows) lies outside
    [1 / :data:`SPEED_RATIO`, :data:`SPEED_RATIO`]; None when none does. ``names`` as in
    :func:`agent_problem` (agents in the order of their first row)."""
    return _outliers(_agent_ratios(t, ids, x, y, given, window_s), names)


def _outliers(ratios: list[tuple[int, np.ndarray]], names: Sequence[object] | None
              ) -> tuple[int, object, float] | None:
    bad: list[tuple[float, int, float]] = []
    for code, r in ratios:
        if len(r) >= 10:
            ratio = float(np.median(r))
            if not 1 / SPEED_RATIO <= ratio <= SPEED_RATIO:
                bad.append((abs(np.log(max(ratio, 1e-12))), code, ratio))
    if not bad:
        return None
    _, code, ratio = max(bad)
    return len(bad), (names[code] if names is not None else code), ratio


def _agent_ratios(t: np.ndarray, ids: np.ndarray, x: np.ndarray, y: np.ndarray,
                  given: np.ndarray, window_s: float) -> list[tuple[int, np.ndarray]]:
    """Per agent (its code, in the order of first rows): the speed column against the
    positions' speed over each moving window (:func:`speed_column_ratio`)."""
    t = np.asarray(t, np.float64)
    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)
    g = np.abs(np.asarray(given, np.float64))
    codes, _ = _codes(_ids(ids))
    order = np.lexsort((t, codes))
    tt, xx, yy, gg, cc = t[order], x[order], y[order], g[order], codes[order]
    cuts = np.flatnonzero(np.diff(cc)) + 1
    ratios: list[tuple[int, np.ndarray]] = []
    for lo, hi in zip([0, *cuts.tolist()], [*cuts.tolist(), len(tt)], strict=True):
        ta, xa, ya, ga = tt[lo:hi], xx[lo:hi], yy[lo:hi], gg[lo:hi]
        j = np.searchsorted(ta, ta + window_s, side="left")
        i = np.flatnonzero(j < len(ta))
        if not len(i):
            continue
        j = j[i]
        finite = np.isfinite(ga)
        csum = np.concatenate([[0.0], np.cumsum(np.where(finite, ga, 0.0))])
        cnt = np.concatenate([[0], np.cumsum(finite)])
        with np.errstate(all="ignore"):
            pos = np.hypot(xa[j] - xa[i], ya[j] - ya[i]) / (ta[j] - ta[i])
            mean_given = (csum[j + 1] - csum[i]) / (cnt[j + 1] - cnt[i])
            r = mean_given / np.maximum(pos, 1e-9)
        ok = (np.isfinite(pos) & np.isfinite(mean_given)
              & ((pos >= MOVING_MPS) | (mean_given >= MOVING_MPS)))
        ratios.append((int(cc[lo]), r[ok]))
    return ratios


def time_jumps(kind: str, t: np.ndarray, ids: np.ndarray, x: np.ndarray, y: np.ndarray
               ) -> list[tuple[float, float, float, float, object]]:
    """Holes in the agents' samples that are jumps of the clock: ``(t, hole_s, moved_m,
    speed_mps, agent)`` for each hole of at least :data:`JUMP_MIN_S` across which an agent
    moving at least :data:`JUMP_MOVING_MPS` over the :data:`WINDOW_S` before and after it
    moved at most :data:`JUMP_STILL` of that speed times the hole (by time); holes shorter
    than :data:`JUMP_MIN_STEPS` of the agent's median sample step are not judged."""
    t = np.asarray(t, np.float64)
    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)
    if len(t) < 4:
        return []
    codes, agents = _codes(_ids(ids))
    order = np.lexsort((t, codes))
    t, x, y, codes = t[order], x[order], y[order], codes[order]
    with np.errstate(all="ignore"):
        hole = (np.diff(t) >= JUMP_MIN_S) & (np.diff(codes) == 0)
    found = []
    cuts = np.concatenate([[0], np.flatnonzero(np.diff(codes)) + 1, [len(t)]])
    for i in np.flatnonzero(hole).tolist():
        a = int(np.searchsorted(cuts, i, side="right")) - 1
        lo, hi = int(cuts[a]), int(cuts[a + 1])
        j0 = lo + int(np.searchsorted(t[lo:i + 1], t[i] - WINDOW_S, side="left"))
        j1 = lo + int(np.searchsorted(t[lo:hi], t[i + 1] + WINDOW_S, side="right")) - 1
        dt = float(t[i + 1] - t[i])
        if dt < JUMP_MIN_STEPS * float(np.median(np.diff(t[lo:hi]))):
            continue
        span_b, span_a = t[i] - t[j0], t[j1] - t[i + 1]
        if not (span_b >= WINDOW_S / 2 and span_a >= WINDOW_S / 2):
            continue
        v = min(np.hypot(x[i] - x[j0], y[i] - y[j0]) / span_b,
                np.hypot(x[j1] - x[i + 1], y[j1] - y[i + 1]) / span_a)
        moved = float(np.hypot(x[i + 1] - x[i], y[i + 1] - y[i]))
        if v >= JUMP_MOVING_MPS[kind] and moved <= JUMP_STILL * v * dt:
            found.append((float(t[i]), dt, moved, float(v), agents[int(codes[i])]))
    return sorted(found, key=lambda f: f[0])


def jump_problem(kind: str, t: np.ndarray, ids: np.ndarray, x: np.ndarray, y: np.ndarray,
                 names: Sequence[object] | None = None) -> str | None:
    """What :func:`time_jumps` finds, as one message (None when nothing); ``names`` as in
    :func:`track_problems`."""
    jumps = time_jumps(kind, t, ids, x, y)
    if not jumps:
        return None
    at, hole, moved, speed, agent = jumps[0]
    name = _name(names[int(agent)] if names is not None else agent)  # type: ignore[call-overload]
    return (f"{len(jumps)} time jump(s) in the {kind}s' samples: {kind} {name} is not seen "
            f"for {hole:.3f} s after t = {at:.3f} s and is then where it was ({moved:.2f} m "
            f"on), though it moves at {speed:.3g} m/s before and after: its times jump, it "
            "does not (the clock of this stream stepped forward?); correct the times or "
            "split the log at the step")


# Vehicles drive along the road: x of the crosswalk frame. A share of their travel along y
# above this is a frame turned by the scene's road heading (degrees read as radians, the
# crosswalk's heading given for the road's: 90 degrees off). Where traffic also turns or
# crosses (the DUT intersection), the share is up to 0.44 in clips 01-10; the simulated
# studies' is under 0.001. Judged once the vehicles travelled MIN_TRAVEL_M in all.
ACROSS_SHARE = 0.75
MIN_TRAVEL_M = 50.0


def heading_problem(t: np.ndarray, ids: np.ndarray, x: np.ndarray, y: np.ndarray
                    ) -> str | None:
    """A message when the vehicles' samples (crosswalk frame) travel mostly across the road
    (:data:`ACROSS_SHARE` of the summed |dx| + |dy| between each vehicle's consecutive
    samples along y); None when they travel along it or too little to tell."""
    if len(t) < 2:
        return None
    codes, _ = _codes(_ids(ids))
    order = np.lexsort((np.asarray(t, np.float64), codes))
    same = codes[order][1:] == codes[order][:-1]
    dx = np.abs(np.diff(np.asarray(x, np.float64)[order]))[same]
    dy = np.abs(np.diff(np.asarray(y, np.float64)[order]))[same]
    ok = np.isfinite(dx) & np.isfinite(dy)
    along, across = float(dx[ok].sum()), float(dy[ok].sum())
    if along + across < MIN_TRAVEL_M or across <= ACROSS_SHARE * (along + across):
        return None
    return (f"{across / (along + across):.0%} of the vehicles' travel is across the road (y "
            "of the crosswalk frame), not along it (x): the scene's road heading "
            "(crosswalk.road_heading_rad) is not the road's (degrees read as radians? the "
            "crosswalk's heading, 90 degrees off?)")


def copy_problem(kind: str, t: np.ndarray, ids: np.ndarray, x: np.ndarray, y: np.ndarray,
                 names: Sequence[object] | None = None) -> str | None:
    """A message when two agents of one kind have the very same samples (times and
    positions, at least 2 of them): one agent under two ids (a file, or a source, read
    twice, renumbered). None when every agent's samples are its own. Agents are compared
    in full only when their sample count, first and last samples agree."""
    if len(t) < 4:
        return None
    codes, agents = _codes(_ids(ids))
    tt, xx, yy = (np.asarray(a, np.float64) for a in (t, x, y))
    order = np.lexsort((tt, codes))
    c, tt, xx, yy = codes[order], tt[order], xx[order], yy[order]
    cuts = np.flatnonzero(np.diff(c)) + 1
    lo = np.concatenate([[0], cuts])
    hi = np.concatenate([cuts, [len(c)]])
    summary: dict[tuple[float, ...], list[int]] = {}
    for k, (a, b) in enumerate(zip(lo.tolist(), hi.tolist(), strict=True)):
        if b - a >= 2:
            summary.setdefault((b - a, tt[a], xx[a], yy[a], tt[b - 1], xx[b - 1], yy[b - 1]),
                               []).append(k)
    copies: list[tuple[int, int]] = []
    for group in (g for g in summary.values() if len(g) > 1):
        seen: dict[bytes, int] = {}
        for k in group:
            a, b = int(lo[k]), int(hi[k])
            key = tt[a:b].tobytes() + xx[a:b].tobytes() + yy[a:b].tobytes()
            first = seen.setdefault(key, int(c[a]))
            if first != int(c[a]):
                copies.append((first, int(c[a])))
    if not copies:
        return None
    copies.sort(key=lambda pair: pair[1])

    a, b = copies[0]
    return (f"{len(copies)} {kind}(s) repeat another {kind}'s samples exactly (the same times "
            f"and positions): {kind} {_coded(b, agents, names)} is {kind} "
            f"{_coded(a, agents, names)} under another id (a "
            "file or a source read twice, renumbered, or a tracker's double?): each copy "
            "counts as one more agent in the gaps and crossings; remove the copies")


# A copy shifted by a constant (positions, times or both: a track pasted at another place or
# time) repeats another agent's steps exactly: the same number of samples, and each step's
# dt, dx and dy equal to rounding (SHIFT_ROUND: 1 us, 1 um; two agents of the world never
# move alike to a micrometre at every step, tracker noise alone differs by millimetres).
# Judged for pedestrians only (people never repeat each other's steps; vehicles do: two
# cars at one set speed on one clock, or a simulator's identical yielding profiles), and
# only for a track of at least SHIFT_MIN_STEPS steps that moves at least SHIFT_MIN_PATH_M
# and whose step speed varies by at least SHIFT_MIN_SPEED_RANGE_MPS (a scripted walker at
# constant velocity, or one standing still, steps alike without being a copy).
SHIFT_MIN_STEPS = 10
SHIFT_MIN_PATH_M = 1.0
SHIFT_MIN_SPEED_RANGE_MPS = 0.05
SHIFT_ROUND = 1e-6


def shifted_copy_problem(kind: str, t: np.ndarray, ids: np.ndarray, x: np.ndarray,
                         y: np.ndarray, names: Sequence[object] | None = None) -> str | None:
    """A message when a pedestrian's steps (dt, dx, dy between consecutive samples) repeat
    another's exactly while its samples do not (that is :func:`copy_problem`'s): a copy
    shifted in place or time. None when none is, and for vehicles (not judged). Agents are
    compared in full only when their step count, first and last steps agree."""
    if kind != "pedestrian" or len(t) < 2 * (SHIFT_MIN_STEPS + 1):
        return None
    codes, agents = _codes(_ids(ids))
    tt, xx, yy = (np.asarray(a, np.float64) for a in (t, x, y))
    order = np.lexsort((tt, codes))
    c, tt, xx, yy = codes[order], tt[order], xx[order], yy[order]
    with np.errstate(all="ignore"):
        steps = np.round(np.stack([np.diff(tt), np.diff(xx), np.diff(yy)]) / SHIFT_ROUND)
        path = np.hypot(np.diff(xx), np.diff(yy))
        speed = path / np.diff(tt)
    lo = np.flatnonzero(np.r_[True, c[1:] != c[:-1]])  # each agent's first row
    hi = np.r_[lo[1:], len(c)]
    summary: dict[tuple[float, ...], list[int]] = {}
    for k in np.flatnonzero(hi - lo > SHIFT_MIN_STEPS).tolist():
        a, b = int(lo[k]), int(hi[k]) - 1  # its steps: a .. b - 1
        st = steps[:, a:b]
        v = speed[a:b]
        if (not np.isfinite(st).all() or float(path[a:b].sum()) < SHIFT_MIN_PATH_M
                or not np.isfinite(v).all() or float(np.ptp(v)) < SHIFT_MIN_SPEED_RANGE_MPS):
            continue
        summary.setdefault((b - a, *st[:, 0].tolist(), *st[:, -1].tolist()), []).append(k)
    pairs: list[tuple[int, int]] = []
    for group in (g for g in summary.values() if len(g) > 1):
        seen: dict[bytes, tuple[int, bytes]] = {}
        for k in group:
            a, b = int(lo[k]), int(hi[k])
            whole = tt[a:b].tobytes() + xx[a:b].tobytes() + yy[a:b].tobytes()
            first = seen.setdefault(steps[:, a:b - 1].tobytes(), (int(c[a]), whole))
            if first[0] != int(c[a]) and first[1] != whole:
                pairs.append((first[0], int(c[a])))
    if not pairs:
        return None

    a, b = pairs[0]
    return (f"{len(pairs)} {kind}(s) repeat another {kind}'s steps exactly, shifted in place or "
            f"time: {kind} {_coded(b, agents, names)} moves as {kind} {_coded(a, agents, names)} "
            "does, to a micrometre at each "
            f"of its samples (a track pasted at another place or time?): each copy counts as "
            "one more agent in the gaps and crossings; remove the copies")


UNIT_HINT = ("positions in other units than metres (centimetres, millimetres, pixels) or "
             "times in other units than seconds (milliseconds, frames)?")


def track_problems(kind: str, t: np.ndarray, ids: np.ndarray, x: np.ndarray, y: np.ndarray,
                   speed: np.ndarray | None = None, names: Sequence[object] | None = None
                   ) -> list[tuple[str, str]]:
    """Every (level, message) :func:`unit_problem`, :func:`agent_problem`, for vehicles
    with a ``speed`` column the speed-column checks (the median and each vehicle's),
    :func:`jump_problem`, :func:`copy_problem`, :func:`shifted_copy_problem` and, for
    vehicles, :func:`heading_problem` (a warning) find in one session's samples of one kind
    (each message ends in what it may mean). ``names``: for integer ``ids`` that code text
    ids (Arrow dictionary indices), the id each code stands for (messages name agents by
    it)."""
    found = []
    speeds = moving_speeds(t, ids, x, y)
    _, agents = _codes(_ids(ids))
    shown = [names[int(a)] if names is not None else a  # type: ignore[call-overload]
             for a in agents]
    p = unit_problem(kind, speeds)
    if p is not None:
        found.append((p[0], f"{p[1]}: {UNIT_HINT}"))
    else:
        one = agent_problem(kind, speeds, shown)
        if one is not None:
            found.append(("error", one))
    if speed is not None and kind == "vehicle" and len(t):
        ratios = _agent_ratios(t, ids, x, y, speed, WINDOW_S)  # once for both checks
        ratio = _median_ratio(ratios)
        if ratio is not None and not 1 / SPEED_RATIO <= ratio <= SPEED_RATIO:
            found.append(("error", f"the speed column is {ratio:.3g} times the speed of the "
                          "positions (median over moving samples; km/h read as m/s give 3.6, "
                          "mph 2.24): speeds in other units than m/s?"))
        elif (odd := _outliers(ratios, shown)) is not None:
            found.append(("error", speed_outlier_message(*odd)))
    jump = jump_problem(kind, t, ids, x, y, names)
    if jump is not None:
        found.append(("error", jump))
    copies = copy_problem(kind, t, ids, x, y, names)
    if copies is not None:  # a warning: the real DUT clip 04 has one (ped-10, ped-11)
        found.append(("warning", copies))
    if (shifted := shifted_copy_problem(kind, t, ids, x, y, names)) is not None:
        found.append(("warning", shifted))
    if kind == "vehicle" and (turned := heading_problem(t, ids, x, y)) is not None:
        found.append(("warning", turned))
    if speed is not None and kind == "vehicle" and (back := negative_speeds(speed)):
        found.append(("warning", back))
    return found


def negative_speeds(speed: np.ndarray) -> str | None:
    """A message when vehicles' speed column has negative values: a speed is a magnitude
    (the gaps' av_speed_mps is read from it, and train refuses a negative one); negative
    values are a signed velocity (reversing, or the road's direction against x)."""
    s = np.asarray(speed, np.float64)
    n = int((s < 0).sum())
    if not n:
        return None
    return (f"{n} of {len(s)} samples have a negative speed_mps (down to {float(s.min()):.3g}): "
            "a speed is a magnitude (a signed velocity logged?); their gaps get a negative "
            "av_speed_mps, which train refuses: log |speed|")


def speed_outlier_message(n: int, agent: object, ratio: float) -> str:
    """The message of :func:`speed_column_outliers`' finding."""
    return (f"{n} vehicle(s) whose own speed column is not the speed of their positions: "
            f"vehicle {_name(agent)}'s is {ratio:.3g} times it (median over its moving "
            "samples; km/h read as m/s give 3.6, mph 2.24), the other vehicles' agree: that "
            "vehicle's speeds in other units than m/s (another source joined in?)")
