"""Load and check a gaps table for training: features X, labels y, participant groups.

Accepts the ``gaps.parquet`` written by ``pedcli features`` (or the folder holding it) and any
CSV or Parquet file in the gaps-table layout of docs/design.md (extra columns kept, ignored unless
named in ``features``).

Missing feature values (NaN) are allowed and counted: the model pipelines impute them with the
training median (see :mod:`pedcli.gapmodel.models`). A feature with no value at all, an
infinite value or one beyond +-1e6 (no crosswalk scene has a distance, speed or wait that
large: a unit or export error), a value outside the feature's definitional range (a gaze
ratio outside [0, 1]; a negative distance to the AV or the crosswalk, wait or pedestrian
speed), a distance no gap judged at a crosswalk has (an AV beyond 1 km, a pedestrian over
100 m from the kerb or the crosswalk: millimetres), a non-numeric feature column, labels
other than booleans or 0/1, a single class or too few rows are errors naming the file and
the column.

Duplicated rows (identical in every column) are counted and reported; the copies of one gap
form a group (:attr:`GapsData.duplicate_groups`) that the random split keeps on one side, so
no copy of a test gap is in the training part.

``causal_wait`` replaces the released VR table's ``wait_time_s`` (accumulated to the gap's
end) by the wait at the gap start (:func:`pedcli.features.wait.causal_wait_time`).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pedcli.errors import InputError, SchemaError
from pedcli.features.wait import causal_wait_time
from pedcli.io.files import check_regular
from pedcli.io.motion import PERSON_MAX_MPS, SLOW_WALK_MPS
from pedcli.io.parquet import VERIFY, find_table
from pedcli.plausible import LIMITS
from pedcli.scene import id_problem
from pedcli.tables import CROSSINGS, GAP_FEATURES, GAPS, GAPS_REQUIRED_INPUT, validate

MIN_ROWS = 10  # below this no split is meaningful
MIN_PER_CLASS = 3  # accepted and rejected gaps each
FEATURE_LIMIT = 1e6  # |value| beyond this in any feature column is refused
# The range a feature has by its definition (docs/features.md): a share in [0, 1], distances,
# a wait and a mean speed magnitude never below 0. A value outside is an export or unit
# error (a percentage for the ratio, a signed coordinate for a distance), refused, not fitted.
# Speeds have the ceilings the track tables have: no road vehicle beyond 150 m/s (km/h or mph
# read as m/s stay below it only for slow traffic), no pedestrian faster than anyone runs.
# Distances have the ceilings of a gap judged at a crosswalk:
# - av_distance_m <= 1000 m: the vehicle a pedestrian judges the gap to is one the pedestrian
#   sees coming; 1 km is 6.7 s away at the 150 m/s ceiling and 72 s at 50 km/h, and four
#   times the stopping sight distance roads are designed for at 130 km/h (~250 m). The VR
#   table's farthest AV is 79 m, pedcli's simulated and DUT tables' 81 m and 12 m.
# - |curb_distance_m|, cw_distance_m <= 100 m: a gap is judged by a pedestrian waiting at, or
#   approaching, the crosswalk (the decision zone is 3 m in the paper, 11 m in the
#   simulator); on the road, |y| - half width is never below minus the half width of a road
#   (a 12-lane avenue is ~45 m wide). The VR table's farthest is 5.5 m / 10.8 m, DUT's 8.3 m.
# Metres written in millimetres (x1000) pass these only for distances under 1 m (AV) or 0.1 m
# (pedestrian): a table of them is refused. Centimetres are refused once an AV is 10 m away
# or a pedestrian 1 m from the crosswalk; feet (x3.3) are not caught.
# - wait_time_s <= 3600 s: nobody waits an hour at a kerb for a gap (the VR sessions last
#   minutes; the VR table's longest wait is 136 s, the simulated 197 s); a wait in
#   milliseconds is refused once it passes 3.6 s.
# A table that also has the released VR table's ``expected_gap_s`` (the AV's time to arrival,
# equal to av_distance_m / av_speed_mps in 86 % of its rows, 0.28-1.07 times it in all)
# is checked against it: a median ratio outside [0.5, 2] is a distance or a speed in other
# units (km/h or mph: 0.28 or 0.45; feet: 3.3), refused. Without the column, not checked.
# Round 15: units no ceiling sees (docs/reliability.md, round 15), each bound physical:
# - a crossing, or a pedestrian moving at a gap's start, goes at a walk (1.2-1.5 m/s; the
#   slowest walkers 0.5 m/s); the *median* moving pedestrian of a table at more than
#   MAX_MEDIAN_WALK_MPS = 3 m/s (a jog) is km/h read as m/s (x3.6: a 1.3 m/s walk reads 4.7);
#   moving: ped_speed_mps >= SLOW_WALK_MPS (waiting pedestrians' speeds say nothing).
# - between two gaps of one crossing, a waiting pedestrian's wait grows by the time between
#   the gaps' starts (one second per second: both are times); the median of (wait change)
#   / (gap start change) over the pairs where both grow outside WAIT_CLOCK_BOUNDS is a wait
#   in other units than gap_start_s (minutes: 1/60, milliseconds: 1000). The bounds leave
#   a factor 20 below 1 (a wait that starts between the gaps grows slower, and so do two
#   crossings' gaps paired in a table without crossing_id; waits unrelated to time, as in
#   a synthetic table, give about 0.2) and 4 above (the released VR table accumulates the
#   wait to the gap's end: up to 1.3). The VR table's median is 0.92, pedcli's 1.0.
# - gap acceptance grows with the time to arrival of the gap's vehicle in every study: a
#   table whose accepted gaps are the shorter ones (a rank test's z below -LABEL_Z, one-sided
#   p 0.001) has its labels inverted, or another vehicle's distance: a warning.
MAX_MEDIAN_WALK_MPS = 3.0
WAIT_CLOCK_BOUNDS = (0.05, 4.0)
LABEL_Z = 3.0
MAX_AV_DISTANCE_M = 1000.0
MAX_PED_DISTANCE_M = 100.0
MAX_WAIT_S = 3600.0
ARRIVAL_RATIO_BOUNDS = (0.5, 2.0)
FEATURE_DOMAINS: dict[str, tuple[float, float]] = {
    "gaze_ratio": (0.0, 1.0), "wait_time_s": (0.0, math.inf), "av_distance_m": (0.0, math.inf),
    "cw_distance_m": (0.0, math.inf), "ped_speed_mps": (0.0, PERSON_MAX_MPS),
    "av_speed_mps": (0.0, LIMITS["speed_mps"])}
# |value| beyond these is no scene's (the distances above), checked after the definitions
SCENE_CEILINGS: dict[str, float] = {
    "av_distance_m": MAX_AV_DISTANCE_M, "curb_distance_m": MAX_PED_DISTANCE_M,
    "cw_distance_m": MAX_PED_DISTANCE_M, "wait_time_s": MAX_WAIT_S}
_DOMAIN_TOLERANCE = 1e-9  # rounding of a computed share or distance
# accepted gaps' delay from the gap start to the crossing start, first found wins
DELAY_COLUMNS = ("crossing_delay_s", "on_road_offset_s")


@dataclass
class GapsData:
    """A checked gaps table ready for training.

    ``X``: float array (n, len(feature_names)) in the units of the column names, NaN where a
    feature is missing; ``y``: bool (n,), True = gap accepted; ``groups``: participant ids (n,);
    ``crossings``: crossing keys (n,) (participant|session|crossing_id) or None without a
    ``crossing_id`` column; ``duplicate_groups``: one id per distinct row (n,), or None when no
    row is duplicated; ``id_notes``: warnings about ids differing only in letter case, and
    labels that look inverted (:func:`label_notes`).
    """

    path: Path
    frame: pd.DataFrame
    feature_names: list[str]
    X: np.ndarray
    y: np.ndarray
    groups: np.ndarray
    nan_counts: dict[str, int] = field(default_factory=dict)
    start_speeds_mps: np.ndarray | None = None
    start_speed_source: str | None = None
    crossing_delays_s: np.ndarray | None = None
    crossing_delay_source: str | None = None
    crossings: np.ndarray | None = None
    duplicate_groups: np.ndarray | None = None
    n_duplicates: int = 0
    wait_column: str = "wait_time_s as given"
    id_notes: list[str] = field(default_factory=list)

    @property
    def features(self) -> pd.DataFrame:
        """The feature columns by name, (n, len(feature_names)) float (models fit on these)."""
        return pd.DataFrame(self.X, columns=self.feature_names)

    def split_groups(self, split: str) -> np.ndarray | None:
        """The groups a protocol keeps apart: participants, crossings, or duplicate copies."""
        if split == "participant":
            return self.groups
        if split == "crossing":
            if self.crossings is None:
                raise InputError("--split crossing needs a crossing_id column (the crossing "
                                 "each gap precedes, as pedcli features writes)", self.path)
            return self.crossings
        return self.duplicate_groups

    @property
    def n_rows(self) -> int:
        return int(self.y.shape[0])

    @property
    def n_accepted(self) -> int:
        return int(self.y.sum())

    @property
    def participants(self) -> list[str]:
        return sorted({str(g) for g in self.groups})


def read_any_table(path: Path) -> pd.DataFrame:
    """A CSV or Parquet file as a DataFrame (no schema check; a pipe or device refused)."""
    check_regular(path)
    try:
        if path.suffix.lower() == ".csv":
            _unique_header(_csv_header(path), path)
            return pd.read_csv(path)
        table = pq.read_table(path, **VERIFY)
        _unique_header(table.column_names, path)
        return table.to_pandas()
    except (OSError, ValueError, pa.ArrowException, pd.errors.ParserError) as exc:
        raise SchemaError(f"cannot read the gaps table: {exc}", path) from exc


def _csv_header(path: Path) -> list[str]:
    """The first row of a CSV file (empty when it cannot be read as UTF-8 text: pandas then
    says why)."""
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            return next(csv.reader(fh), [])
    except (UnicodeDecodeError, csv.Error):
        return []


def _unique_header(names: list[str], path: Path) -> None:
    """Refuse a header naming a column twice: pandas would rename the second (``x.1``) and
    train on the first without a word (two exports joined side by side, one in other
    units?)."""
    seen: set[str] = set()
    twice = [n for n in names if n in seen or seen.add(n)]  # type: ignore[func-returns-value]
    if twice:
        raise SchemaError(f"gaps table: the header names column(s) {', '.join(sorted(set(twice)))}"
                          " twice; which one is meant cannot be told: keep one", path)


def load_gaps(path: str | Path, features: list[str] | None = None,
              causal_wait: bool = False) -> GapsData:
    """Read and check the gaps table at ``path`` (a file, or a folder holding gaps.parquet).

    ``features`` defaults to the seven Table II features (:data:`GAP_FEATURES`);
    ``causal_wait`` turns the released table's ``wait_time_s`` into the wait at the gap start.
    """
    p = Path(path)
    if not p.exists():
        raise InputError("no such file or folder; expected a gaps table (CSV or Parquet)", p)
    p = find_table(p, GAPS)
    feats = list(features) if features else list(GAP_FEATURES)
    if len(set(feats)) != len(feats):
        raise SchemaError(f"--features lists a column twice: {', '.join(feats)}", p)
    raw = read_any_table(p)
    # The layout's id and label columns, and the chosen features (a table without gaze, for
    # example, trains with --features leaving gaze_ratio out).
    needed = list(dict.fromkeys(
        [*(c for c in GAPS_REQUIRED_INPUT if c not in GAP_FEATURES), *feats]))
    missing = [c for c in needed if c not in raw.columns]
    if missing:
        padded = [str(c) for c in raw.columns if str(c).strip() in missing]
        hint = (f" (the header has {', '.join(map(repr, padded[:3]))}: spaces around the "
                "names?)" if padded else "")
        raise SchemaError(
            f"gaps table: missing column(s) {', '.join(missing)}; expected at least "
            f"{', '.join(needed)}{hint}", p)
    raw = raw.copy()
    raw["accepted"] = _labels(raw["accepted"], p)
    # the waits as given (before --causal-wait), judged after the columns' own ranges
    clock = raw[[c for c in ("session_id", "pedestrian_id", "crossing_id", "wait_time_s",
                             "gap_start_s") if c in raw.columns]]
    if causal_wait:
        raw["wait_time_s"] = _causal_wait(raw, p)
    for c in feats:
        if not pd.api.types.is_numeric_dtype(raw[c]) or pd.api.types.is_bool_dtype(raw[c]):
            raise SchemaError(
                f"gaps table: feature column {c} is not numeric (dtype {raw[c].dtype})", p)
    df = validate(raw, GAPS, p)
    id_notes = _id_spellings(df, p)
    _check_arrival(df, feats, p)
    if "ped_speed_mps" in feats:
        check_walking(df["ped_speed_mps"], "gaps", p)
    id_notes += [f"{p}: {note}" for note in label_notes(df)]
    X = df[feats].to_numpy(dtype=np.float64, na_value=np.nan)
    y = df["accepted"].to_numpy(dtype=bool)
    groups = df["participant_id"].astype(str).to_numpy()
    nan_counts: dict[str, int] = {}
    for j, c in enumerate(feats):
        col = X[:, j]
        n_nan = int(np.isnan(col).sum())
        if np.isinf(col).any():
            rows = np.flatnonzero(np.isinf(col))[:5].tolist()
            raise SchemaError(f"gaps table: feature {c} is infinite in row(s) {rows}", p)
        with np.errstate(invalid="ignore"):
            huge = np.abs(col) > FEATURE_LIMIT
        if huge.any():
            rows = np.flatnonzero(huge)[:5].tolist()
            raise SchemaError(
                f"gaps table: feature {c} is {col[huge][0]:.3g} in row(s) {rows}; expected "
                f"|value| <= {FEATURE_LIMIT:.0e} (a unit or export error?)", p)
        _check_domain(c, col, p)
        if n_nan == len(col):
            raise SchemaError(
                f"gaps table: feature {c} has no values at all; leave it out with --features", p)
        if n_nan:
            nan_counts[c] = n_nan
    check_wait_clock(clock, "gaps", p)
    n, n_acc = len(y), int(y.sum())
    if n < MIN_ROWS:
        raise InputError(f"gaps table has {n} gap(s); training needs at least {MIN_ROWS}", p)
    if n_acc == 0 or n_acc == n:
        only = "accepted" if n_acc == n else "rejected"
        raise InputError(f"gaps table has only {only} gaps ({n}); a classifier needs both", p)
    if min(n_acc, n - n_acc) < MIN_PER_CLASS:
        raise InputError(
            f"gaps table has {n_acc} accepted and {n - n_acc} rejected gaps; training needs "
            f"at least {MIN_PER_CLASS} of each", p)
    data = GapsData(path=p, frame=df, feature_names=feats, X=X, y=y, groups=groups,
                    nan_counts=nan_counts, crossings=_crossing_keys(df),
                    wait_column="causal (wait at the gap start)" if causal_wait
                    else "wait_time_s as given", id_notes=id_notes)
    data.duplicate_groups, data.n_duplicates = _duplicates(df)
    _attach_crossing_start(data)
    return data


def _floats(col: pd.Series) -> np.ndarray:
    return pd.to_numeric(col, errors="coerce").to_numpy(dtype=np.float64, na_value=np.nan)


def check_walking(speeds: pd.Series, table: str, path: str | Path | None,
                  column: str = "ped_speed_mps") -> None:
    """SchemaError when the median moving pedestrian (``speeds`` >= SLOW_WALK_MPS) goes
    faster than :data:`MAX_MEDIAN_WALK_MPS`: speeds in km/h. Under MIN_ROWS moving rows,
    not judged."""
    v = _floats(speeds)
    with np.errstate(invalid="ignore"):
        v = v[v >= SLOW_WALK_MPS]
    if v.size < MIN_ROWS:
        return
    med = float(np.median(v))
    if med > MAX_MEDIAN_WALK_MPS:
        raise SchemaError(
            f"{table} table: column {column}: the median moving pedestrian goes {med:.3g} "
            f"m/s ({v.size} rows at >= {SLOW_WALK_MPS:g}), faster than a jog "
            f"({MAX_MEDIAN_WALK_MPS:g} m/s; people cross at a walk, 1.2-1.5 m/s): km/h "
            "or mph read as m/s? (x3.6, x2.24)", path)


def check_wait_clock(df: pd.DataFrame, table: str, path: str | Path | None) -> None:
    """SchemaError when ``wait_time_s`` does not grow with ``gap_start_s`` between a
    crossing's gaps (:data:`WAIT_CLOCK_BOUNDS`, median over the pairs where both grow): a
    wait in minutes or milliseconds. Gaps are paired within a crossing (``crossing_id``)
    or, without one, within a pedestrian's session; under MIN_ROWS pairs, not judged."""
    keys = [k for k in ("session_id", "pedestrian_id", "crossing_id") if k in df.columns]
    if "session_id" not in keys or not {"wait_time_s", "gap_start_s"} <= set(df.columns):
        return
    d = pd.DataFrame({"w": _floats(df["wait_time_s"]), "t": _floats(df["gap_start_s"])})
    for k in keys:
        d[k] = df[k].astype(str).to_numpy()
    d = d.sort_values([*keys, "t"], kind="stable")
    same = (d[keys].shift() == d[keys]).all(axis=1).to_numpy()
    dw = np.diff(d["w"].to_numpy(), prepend=np.nan)
    dt = np.diff(d["t"].to_numpy(), prepend=np.nan)
    with np.errstate(invalid="ignore"):
        ok = same & (dw > 0) & (dt > 0)
    if int(ok.sum()) < MIN_ROWS:
        return
    slope = float(np.median(dw[ok] / dt[ok]))
    lo, hi = WAIT_CLOCK_BOUNDS
    if not lo <= slope <= hi:
        raise SchemaError(
            f"{table} table: column wait_time_s grows {slope:.3g} s per second of gap_start_s "
            f"between a pedestrian's consecutive gaps (median over {int(ok.sum())} pairs; a "
            f"waiting pedestrian's wait grows 1 s per s, expected {lo:g}-{hi:g}): waits (or gap "
            "starts) in other units than seconds (waits in minutes: 0.0167, in ms: 1000)?", path)


def label_notes(df: pd.DataFrame) -> list[str]:
    """A note when the accepted gaps are significantly the shorter ones (the vehicle's time to
    arrival av_distance_m / av_speed_mps, rank-sum z below -:data:`LABEL_Z`): ``accepted``
    inverted? Without both AV columns or both labels, none."""
    if not {"av_distance_m", "av_speed_mps", "accepted"} <= set(df.columns):
        return []
    with np.errstate(divide="ignore", invalid="ignore"):
        tta = _floats(df["av_distance_m"]) / _floats(df["av_speed_mps"])
    acc = df["accepted"].to_numpy(dtype=bool)
    ok = np.isfinite(tta)
    tta, acc = tta[ok], acc[ok]
    n1, n0 = int(acc.sum()), int((~acc).sum())
    if min(n1, n0) < MIN_PER_CLASS:
        return []
    ranks = pd.Series(tta).rank().to_numpy()
    u = float(ranks[acc].sum()) - n1 * (n1 + 1) / 2
    z = (u - n1 * n0 / 2) / math.sqrt(n1 * n0 * (n1 + n0 + 1) / 12)
    if z >= -LABEL_Z:
        return []
    med_a, med_r = float(np.median(tta[acc])), float(np.median(tta[~acc]))
    return [f"gaps table: the accepted gaps are the shorter ones (median time to arrival "
            f"{med_a:.3g} s accepted, {med_r:.3g} s rejected; rank test z = {z:.2f}): "
            "pedestrians accept long gaps and reject short ones; accepted inverted?"]


def _id_spellings(df: pd.DataFrame, p: Path) -> list[str]:
    """Ids of one column that name one person or session twice: spaces around an id (an
    edit in a spreadsheet: invisible there) make another participant, who would sit on both
    sides of a participant split; refused, naming both. Ids that differ in letter case only
    (``P03``, ``p03``) are returned as notes (ids are text: pedcli keeps them apart)."""
    notes = []
    for col in ("participant_id", "session_id"):
        if col not in df.columns:
            continue
        ids = sorted({str(v) for v in df[col].dropna().unique()})
        for v in ids:  # as a log's scene (pedcli.scene.id_problem): refused, not cleaned
            if (why := id_problem(v)) is not None:
                raise InputError(f"gaps table: column {col}: id {v!r} {why}", p)
        trimmed: dict[str, list[str]] = {}
        folded: dict[str, list[str]] = {}
        for v in ids:
            trimmed.setdefault(v.strip(), []).append(v)
            folded.setdefault(v.strip().casefold(), []).append(v)
        padded = [vs for vs in trimmed.values() if len(vs) > 1]
        if padded:
            shown = "; ".join(" and ".join(repr(v) for v in vs) for vs in padded[:3])
            raise InputError(f"gaps table: column {col}: {shown} differ only by spaces around "
                             f"them ({len(padded)} such id(s)): one {col.split('_')[0]} under "
                             "two ids (a participant on both sides of a split); trim the ids", p)
        cased = [vs for vs in folded.values() if len(vs) > 1]
        if cased:
            shown = "; ".join(" and ".join(repr(v) for v in vs) for vs in cased[:3])
            notes.append(f"gaps table: column {col}: {shown} differ only in letter case: read "
                         "as different ids; if they name one, correct the table")
    return notes


def _causal_wait(raw: pd.DataFrame, p: Path) -> pd.Series:
    try:
        return causal_wait_time(raw)
    except InputError as exc:
        raise InputError(f"--causal-wait: {exc.message}", p) from exc


def _crossing_keys(df: pd.DataFrame) -> np.ndarray | None:
    """participant|session|crossing_id per gap; gaps before no crossing: participant|session."""
    if "crossing_id" not in df.columns:
        return None
    cid = pd.to_numeric(df["crossing_id"], errors="coerce")
    if cid.isna().all():  # no crossing numbered (or the column added empty by the schema)
        return None
    base = df["participant_id"].astype(str) + "|" + df["session_id"].astype(str)
    text = cid.map(lambda v: "none" if pd.isna(v) else str(int(v)))
    return (base + "|" + text).to_numpy(dtype=str)


def _duplicates(df: pd.DataFrame) -> tuple[np.ndarray | None, int]:
    """One group id per distinct row, and the number of rows that repeat an earlier one."""
    dup = df.duplicated(keep="first")
    if not dup.any():
        return None, 0
    ids = df.groupby(list(df.columns), sort=False, dropna=False).ngroup()
    return ids.to_numpy(dtype=np.int64), int(dup.sum())


def _check_domain(name: str, col: np.ndarray, path: Path) -> None:
    """SchemaError naming ``path`` when feature ``name`` leaves its definitional range
    (:data:`FEATURE_DOMAINS`) or a scene's (:data:`SCENE_CEILINGS`); NaN, a missing value,
    passes."""
    lo, hi = FEATURE_DOMAINS.get(name, (-math.inf, math.inf))
    with np.errstate(invalid="ignore"):
        out = (col < lo - _DOMAIN_TOLERANCE) | (col > hi + _DOMAIN_TOLERANCE)
    if out.any():
        rows = np.flatnonzero(out)[:5].tolist()
        raise SchemaError(
            f"gaps table: feature {name} is {col[out][0]:g} in row(s) {rows}; by its "
            f"definition it lies in [{lo:g}, {hi:g}]", path)
    ceiling = SCENE_CEILINGS.get(name, math.inf)
    with np.errstate(invalid="ignore"):
        far = np.abs(col) > ceiling
    if far.any():
        rows = np.flatnonzero(far)[:5].tolist()
        unit, other = ("s", "milliseconds") if name.endswith("_s") else (
            "m", "millimetres or centimetres")
        raise SchemaError(
            f"gaps table: feature {name} is {col[far][0]:g} in row(s) {rows} "
            f"({int(far.sum())} in all); no gap judged at a crosswalk has |{name}| beyond "
            f"{ceiling:g} {unit} ({other}?)", path)


def _check_arrival(df: pd.DataFrame, feats: list[str], path: Path) -> None:
    """SchemaError when the table's ``expected_gap_s`` (the released VR table's time to
    arrival) is not av_distance_m / av_speed_mps in the median (:data:`ARRIVAL_RATIO_BOUNDS`):
    one of the three in other units. Rows without all three, or a standing AV, are left out;
    a table without the column, or a training without both AV features, is not checked."""
    if not {"av_distance_m", "av_speed_mps"} <= set(feats) or not all(
            c in df.columns and pd.api.types.is_numeric_dtype(df[c])
            for c in ("expected_gap_s", "av_distance_m", "av_speed_mps")):
        return
    d, v, g = (df[c].to_numpy(dtype=np.float64, na_value=np.nan)
               for c in ("av_distance_m", "av_speed_mps", "expected_gap_s"))
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = d / v / g
    ratio = ratio[np.isfinite(ratio) & (ratio > 0)]
    if ratio.size < MIN_ROWS:
        return
    med = float(np.median(ratio))
    lo, hi = ARRIVAL_RATIO_BOUNDS
    if not lo <= med <= hi:
        raise SchemaError(
            f"gaps table: av_distance_m / av_speed_mps is {med:.3g} times expected_gap_s in "
            f"the median row (expected {lo:g}-{hi:g}: it is the AV's time to arrival); the "
            "distance or the speed is in other units (km/h, mph, mm, feet?)", path)


def _labels(col: pd.Series, p: Path) -> pd.Series:
    """``accepted`` as booleans: bool, 0/1, or the strings true/false (any case)."""
    if col.isna().any():
        rows = np.flatnonzero(col.isna().to_numpy())[:5].tolist()
        raise SchemaError(f"gaps table: column accepted is empty in row(s) {rows}", p)
    if pd.api.types.is_bool_dtype(col):
        return col.astype(bool)
    if pd.api.types.is_numeric_dtype(col):
        bad = ~col.isin([0, 1])
        if bad.any():
            vals = sorted({str(v) for v in col[bad].unique()})[:5]
            raise SchemaError(
                f"gaps table: column accepted must be true/false or 0/1; found {', '.join(vals)}",
                p)
        return col.astype(int).astype(bool)
    text = col.astype(str).str.strip().str.lower()
    mapping = {"true": True, "false": False, "1": True, "0": False}
    bad = ~text.isin(list(mapping))
    if bad.any():
        vals = sorted(set(col[bad].astype(str)))[:5]
        raise SchemaError(
            f"gaps table: column accepted must be true/false or 0/1; found {', '.join(vals)}", p)
    return text.map(mapping).astype(bool)


def _attach_crossing_start(data: GapsData) -> None:
    """Crossing-start delays and speeds for the t_cross / v_start distributions.

    Delays: the gaps table's ``crossing_delay_s`` of accepted gaps (pedcli's), else the
    released VR table's ``on_road_offset_s`` (gap start to stepping onto the road). Speeds:
    the column ``start_speed_mps`` of ``crossings.parquet`` in the same folder as the gaps
    table, else a ``start_speed_mps`` column of the gaps table (accepted gaps). Non-finite
    values are left out.
    """
    df = data.frame
    acc = df["accepted"].to_numpy(dtype=bool)
    for col in DELAY_COLUMNS:
        if col in df.columns:
            d = pd.to_numeric(df.loc[acc, col], errors="coerce").to_numpy(float)
            d = d[np.isfinite(d)]
            if d.size:
                data.crossing_delays_s, data.crossing_delay_source = d, f"{data.path}:{col}"
                break
    crossings = data.path.parent / f"{CROSSINGS.name}.parquet"
    speeds: np.ndarray | None = None
    if crossings.is_file():
        try:
            cdf = pq.read_table(crossings, columns=["start_speed_mps"], **VERIFY).to_pandas()
        except (OSError, ValueError, KeyError, pa.ArrowException) as exc:
            raise SchemaError(f"cannot read start_speed_mps: {exc}", crossings) from exc
        speeds = cdf["start_speed_mps"].to_numpy(dtype=np.float64, na_value=np.nan)
        data.start_speed_source = str(crossings)
    elif "start_speed_mps" in df.columns:
        speeds = pd.to_numeric(df.loc[acc, "start_speed_mps"], errors="coerce").to_numpy(float)
        data.start_speed_source = f"{data.path}:start_speed_mps"
    if speeds is not None:
        speeds = speeds[np.isfinite(speeds)]
        data.start_speeds_mps = speeds if speeds.size else None
        if not speeds.size:
            data.start_speed_source = None


def feature_summary(data: GapsData) -> dict[str, dict[str, float | int | None]]:
    """Per feature: mean, sd, median, min, max (NaN left out) and the NaN count."""
    out: dict[str, dict[str, float | int | None]] = {}
    for j, c in enumerate(data.feature_names):
        col = data.X[:, j]
        v = col[np.isfinite(col)]
        out[c] = {
            "mean": _f(np.mean(v)), "sd": _f(np.std(v, ddof=1)) if v.size > 1 else None,
            "median": _f(np.median(v)), "min": _f(np.min(v)), "max": _f(np.max(v)),
            "n_nan": int(col.size - v.size),
        }
    return out


def _f(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None
