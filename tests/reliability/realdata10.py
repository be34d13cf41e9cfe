"""Round 10: real data shaped like the data the checks after a session use and we do not have.

The shared data are the paper's VR gap table of participants p01-p10 and DUT clips 01-10.
The checks rerun pedcli on more VR participants (the study had 30), more DUT clips (11-17
exist in the source), other datasets, laid out as the same files by other hands. Each case
below is built from the shared rows and changes what such data may differ in, with the
counts a correct reading must give: nothing may assume 10 participants, 10 clips or
two-digit clip numbers, and no row may be dropped without a word.

VR gap tables (:func:`vr_cases`): 30, 36 or 40 participants (3 and 5 too) made from the
shared rows (participant k
takes the rows of shared participant ``(k - 1) % 10 + 1``, its continuous features jittered
by a few per cent when k > 10), ids spelled otherwise (``P1``, integers, ``participant_001``,
``S 07``, 101-136, zero-padded integers), columns in another order, extra columns, a
participant with no accepted gap, one with a single row, labels as 0/1 or TRUE/FALSE, other
condition names, rows shuffled, Parquet, the minimum columns only, all of these at once
(:data:`COMBINED`), and three rows without a participant id (refused, naming the column).

DUT folders (:func:`dut_cases`): clips numbered 11-17, 001-010, 101-103 or 1-9, other clip
counts (1, 3, 14), a clip twice as long or a quarter as long, every third frame, frames from
0, and the pixel-to-metre ratio file in other shapes (no line end, CRLF, a byte-order mark,
blank lines and spaces, an integer; a unit after the number, a decimal comma, two numbers,
metres per pixel: one line naming the file).

:func:`check_vr` and :func:`check_dut` run a case through the real-data paths (``pedcli
train``'s reading, its splits and causal wait; ``pedcli convert dut``, ``ingest``,
``features``) and return the broken rules (an empty list: the case is read as it should be,
or refused in one line naming the file).
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

SHARED_VR = "vavi/vavi_gaps_p01-p10.csv"
JITTER = ("av_distance_m", "av_speed_mps", "curb_distance_m", "cw_distance_m", "ped_speed_mps",
          "adjacent_av_distance_m", "adjacent_av_speed_mps")
MINIMUM = ["session_id", "participant_id", "condition", "pedestrian_id", "gap_start_s",
           "av_distance_m", "av_speed_mps", "wait_time_s", "gaze_ratio", "curb_distance_m",
           "cw_distance_m", "ped_speed_mps", "accepted"]


@dataclass
class VrCase:
    """A gaps table written at ``path`` and what reading it must give: ``rows`` gaps,
    ``participants`` distinct participants, ``accepted`` accepted gaps; or, with
    ``refused``, a one-line refusal holding that text."""

    name: str
    path: Path
    rows: int = 0
    participants: int = 0
    accepted: int = 0
    refused: str | None = None
    table: pd.DataFrame = field(default_factory=pd.DataFrame, repr=False)
    source: pd.DataFrame = field(default_factory=pd.DataFrame, repr=False)  # rows' origin


def _spell(style: str) -> Callable[[int], Any]:
    return {"p01": lambda k: f"p{k:02d}", "P1": lambda k: f"P{k}", "int": lambda k: k,
            "participant_001": lambda k: f"participant_{k:03d}", "S 07": lambda k: f"S {k:02d}",
            "101": lambda k: 100 + k, "001": lambda k: f"{k:03d}"}[style]


def many_participants(real: pd.DataFrame, n: int = 36, style: str = "p01",
                      seed: int = 10) -> pd.DataFrame:
    """``n`` participants from the shared rows: participant k is shared participant
    ``(k - 1) % 10 + 1`` under a new id (``style``), sessions renamed with it; for k > 10 the
    continuous features are jittered (x N(1, 0.03), gaze ratio kept in [0, 1])."""
    rng = np.random.default_rng(seed)
    ids = sorted(real["participant_id"].unique())
    spell = _spell(style)
    parts = []
    for k in range(1, n + 1):
        src = ids[(k - 1) % len(ids)]
        d = real[real["participant_id"] == src].copy()
        new = spell(k)
        d["participant_id"] = new
        d["pedestrian_id"] = str(new)
        d["session_id"] = [f"{new}-{s.split('-', 1)[1]}" for s in d["session_id"]]
        if k > len(ids):
            for c in JITTER:
                if c in d.columns:
                    d[c] = (d[c] * rng.normal(1.0, 0.03, len(d))).round(4)
            d["gaze_ratio"] = d["gaze_ratio"].clip(0.0, 1.0)
        d["source_participant"] = src
        parts.append(d)
    return pd.concat(parts, ignore_index=True)


def _write(df: pd.DataFrame, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix == ".parquet":
        df.to_parquet(path, index=False)
    else:
        df.to_csv(path, index=False)


def _extra(df: pd.DataFrame) -> pd.DataFrame:
    out = df.copy()
    out.insert(0, "Unnamed: 0", np.arange(len(out)))
    out["notes"] = ["looked, then waited, crossed" if i % 7 == 0 else "" for i in range(len(out))]
    out["empty"] = np.nan
    out["trial_date"] = "2019-05-02"
    return out


def _no_accepted(df: pd.DataFrame, who: Any) -> pd.DataFrame:
    return df[~((df["participant_id"] == who) & df["accepted"].astype(bool))]


def _one_row(df: pd.DataFrame, src: Any, new: Any) -> pd.DataFrame:
    row = df[df["participant_id"] == src].head(1).assign(
        participant_id=new, pedestrian_id=str(new), session_id=f"{new}-s1")
    return pd.concat([df, row], ignore_index=True)


def _shuffle_columns(df: pd.DataFrame, seed: int) -> pd.DataFrame:
    return df[list(np.random.default_rng(seed).permutation(df.columns))]


def _combined(real: pd.DataFrame) -> pd.DataFrame:
    df = _one_row(_no_accepted(many_participants(real, 36, style="P1"), "P36"), "P5", "P37")
    df = _extra(df).sample(frac=1.0, random_state=5).reset_index(drop=True)
    return _shuffle_columns(df, 6)


def _blank_ids(df: pd.DataFrame) -> pd.DataFrame:
    out = df.copy().astype({"participant_id": object})
    out.loc[out.index[:3], "participant_id"] = np.nan
    return out


_COND = {"scenario1": "AV-aggressive", "scenario2": "AV-normal", "scenario3": "AV-defensive"}
COMBINED = "combined (P1-P37, no accepted gap, one row, extra columns, shuffled)"
SMALL = "13 participants (one without an accepted gap, one with a single row)"
Build = Callable[[pd.DataFrame], pd.DataFrame]
# name -> (the table from the shared one, file suffix, a refusal's text or None)
VR_BUILDERS: dict[str, tuple[Build, str, str | None]] = {
    "36 participants p01-p36": (lambda r: many_participants(r), ".csv", None),
    **{f"36 participants spelled {style}": (
        (lambda st: lambda r: many_participants(r, style=st))(style), ".csv", None)
       for style in ("P1", "int", "participant_001", "S 07", "101", "001")},
    "40 participants": (lambda r: many_participants(r, 40), ".csv", None),
    "30 participants": (lambda r: many_participants(r, 30), ".csv", None),
    "columns reversed": (lambda r: (lambda m: m[list(reversed(m.columns))])(
        many_participants(r)), ".csv", None),
    "columns shuffled": (lambda r: _shuffle_columns(many_participants(r), 3), ".csv", None),
    "extra columns (an index, text with commas, an empty one, a date)": (
        lambda r: _extra(many_participants(r)), ".csv", None),
    "a participant with no accepted gap": (
        lambda r: _no_accepted(many_participants(r), "p36"), ".csv", None),
    "a participant with one row": (
        lambda r: _one_row(many_participants(r), "p05", "p37"), ".csv", None),
    "labels as 0/1": (lambda r: (lambda m: m.assign(accepted=m["accepted"].astype(int)))(
        many_participants(r)), ".csv", None),
    "labels as TRUE/FALSE": (lambda r: (lambda m: m.assign(accepted=m["accepted"].map(
        {True: "TRUE", False: "FALSE"})))(many_participants(r)), ".csv", None),
    "other condition names": (lambda r: (lambda m: m.assign(
        condition=m["condition"].map(_COND)))(many_participants(r)), ".csv", None),
    "a fourth condition": (lambda r: (lambda m: m.assign(condition=np.where(
        m["participant_id"].isin(["p31", "p32"]), "scenario4", m["condition"])))(
        many_participants(r)), ".csv", None),
    "rows shuffled": (lambda r: many_participants(r).sample(
        frac=1.0, random_state=4).reset_index(drop=True), ".csv", None),
    "as Parquet": (lambda r: many_participants(r), ".parquet", None),
    "the minimum columns only": (lambda r: many_participants(r)[MINIMUM], ".csv", None),
    "3 participants": (lambda r: many_participants(r, 3), ".csv", None),
    "5 participants": (lambda r: many_participants(r, 5), ".csv", None),
    COMBINED: (_combined, ".csv", None),
    SMALL: (lambda r: _one_row(_no_accepted(many_participants(r, 12), "p12"), "p03", "p13"),
            ".csv", None),
    "three rows without a participant id": (
        lambda r: _blank_ids(many_participants(r)), ".csv", "participant_id"),
}
VR_NAMES = list(VR_BUILDERS)


def vr_cases(shared: Path, out: Path, only: list[str] | None = None) -> dict[str, VrCase]:
    """The VR cases (``only``: those named), written under ``out`` (one file each)."""
    real = pd.read_csv(shared / SHARED_VR)
    cases: dict[str, VrCase] = {}
    for i, (name, (build, suffix, refused)) in enumerate(VR_BUILDERS.items()):
        if only is not None and name not in only:
            continue
        df = build(real)
        path = out / f"{i:02d}-{name.split(' (')[0].replace(' ', '_').replace('/', '_')}{suffix}"
        written = df.drop(columns=["source_participant"], errors="ignore")
        _write(written, path)
        acc = written["accepted"].astype(str).str.lower().isin(["true", "1"]).sum()
        cases[name] = VrCase(name, path, len(written), written["participant_id"].nunique(),
                             int(acc), refused, written, df)
    return cases


def check_vr(case: VrCase) -> list[str]:
    """What reading ``case`` as ``pedcli train`` does breaks: counts, features, the wait
    made causal, the participant and crossing folds."""
    from pedcli.errors import PedcliError
    from pedcli.gapmodel.dataset import load_gaps
    from pedcli.gapmodel.protocols import Protocol, make_splits

    problems: list[str] = []
    try:
        data = load_gaps(case.path)
    except PedcliError as exc:
        if case.refused and case.refused in exc.message and exc.path:
            return []
        return [f"refused: {exc.message}"]
    if case.refused:
        return [f"read, expected a refusal naming {case.refused}"]
    if (data.n_rows, len(data.participants), data.n_accepted) != (
            case.rows, case.participants, case.accepted):
        problems.append(f"read {data.n_rows} rows, {len(data.participants)} participants, "
                        f"{data.n_accepted} accepted; the file has {case.rows}, "
                        f"{case.participants}, {case.accepted}")
        return problems
    want = case.table[list(data.feature_names)].to_numpy(np.float64)
    if not np.array_equal(np.isnan(want), np.isnan(data.X)) or not np.allclose(
            np.nan_to_num(want), np.nan_to_num(data.X)):
        problems.append("features read differ from the file's")
    if {"actual_gap_s", "crossing_id"} <= set(case.table.columns):
        try:
            causal = load_gaps(case.path, causal_wait=True)
        except PedcliError as exc:
            problems.append(f"--causal-wait refused: {exc.message}")
        else:
            problems += _causal_same(case, causal.X[:, causal.feature_names.index("wait_time_s")])
    for split in ("participant", "crossing", "random"):
        groups = data.split_groups(split) if split != "crossing" or data.crossings is not None \
            else None
        if split == "crossing" and groups is None:
            continue
        splits = make_splits(data.y, groups, Protocol(split=split, seed=0, test_size=0.2,
                                                      repeats=1, folds=5))
        tested = np.concatenate([sp.test for sp in splits])
        if split != "random" and sorted(tested.tolist()) != list(range(data.n_rows)):
            problems.append(f"--split {split}: the test folds hold {len(tested)} rows "
                            f"({len(set(tested.tolist()))} distinct) of {data.n_rows}")
        if split == "participant":
            for sp in splits:
                if set(data.groups[sp.train]) & set(data.groups[sp.test]):
                    problems.append("--split participant: a participant in train and test")
                    break
    return problems


def _causal_same(case: VrCase, wait: np.ndarray) -> list[str]:
    """The causal wait of each row must be its source row's in the shared table (the
    causal rule reads a crossing's gaps in time order: neither the row order nor the
    participant's id may change it)."""
    from pedcli.features.wait import causal_wait_time

    src = case.source
    if "source_participant" not in src.columns or len(src) != len(wait):
        return []
    src = src.assign(accepted=src["accepted"].astype(str).str.lower().isin(["true", "1"]))
    want = np.full(len(src), np.nan)
    for _, rows in src.groupby(src["participant_id"].astype(str), sort=False):
        # one copy at a time under its shared participant's ids
        ref = rows.assign(participant_id=rows["source_participant"], session_id=[
            f"{p}-{s.split('-', 1)[1]}" for p, s in
            zip(rows["source_participant"], rows["session_id"], strict=True)])
        want[src.index.get_indexer(rows.index)] = causal_wait_time(ref).to_numpy(np.float64)
    # jittered copies keep their waits and gap times: the causal wait is the source's
    if not np.allclose(want, wait, equal_nan=True):
        bad = int(np.sum(~np.isclose(want, wait, equal_nan=True)))
        return [f"--causal-wait: {bad} row(s) differ from the same rows of the shared table"]
    return []


# ---------------------------------------------------------------------------------- DUT


@dataclass
class DutCase:
    """A DUT folder at ``folder``: clip number -> (shared clip, ped rows, veh rows), or a
    one-line refusal holding ``refused`` (a text) naming ``refused_file``."""

    name: str
    folder: Path
    clips: dict[str, str]
    refused: str | None = None
    refused_file: str | None = None


STEMS = ("traj_ped_filtered.csv", "traj_veh_filtered.csv", "ratio_pixel2meter.txt",
         "background_GSOC.png")


def _copy_clip(shared: Path, src: str, out: Path, nn: str,
               edit: Callable[[pd.DataFrame], pd.DataFrame] | None = None,
               ratio: Callable[[float], bytes] | None = None) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for stem in STEMS:
        a, b = shared / f"intersection_{src}_{stem}", out / f"intersection_{nn}_{stem}"
        if stem.endswith(".csv") and edit is not None:
            edit(pd.read_csv(a)).to_csv(b, index=False)
        elif stem.startswith("ratio") and ratio is not None:
            b.write_bytes(ratio(float(a.read_text().strip())))
        else:
            shutil.copyfile(a, b)


def _twice(df: pd.DataFrame) -> pd.DataFrame:
    later = df.copy()
    later["frame"] = later["frame"] + int(df["frame"].max()) + 24
    later["id"] = later["id"] + int(df["id"].max()) + 1
    return pd.concat([df, later], ignore_index=True)


def _quarter(df: pd.DataFrame) -> pd.DataFrame:
    return df[df["frame"] <= df["frame"].min() + (df["frame"].max() - df["frame"].min()) // 4]


Ratio = Callable[[float], bytes]
# name -> (clip number here -> shared clip, an edit of both CSVs, the first clip's ratio file,
# a refusal's text or None)
DUT_SPECS: dict[str, tuple[dict[str, str], Build | None, Ratio | None, str | None]] = {
    "clips numbered 11-17": ({f"{10 + k}": f"{k:02d}" for k in range(1, 8)}, None, None, None),
    "clips numbered 001-010": ({f"{k:03d}": f"{k:02d}" for k in range(1, 11)}, None, None,
                               None),
    "clips numbered 101-103": ({f"{100 + k}": f"{k:02d}" for k in (1, 2, 3)}, None, None,
                               None),
    "clips numbered 1-9": ({f"{k}": f"{k:02d}" for k in range(1, 10)}, None, None, None),
    "one clip": ({"12": "02"}, None, None, None),
    "three clips": ({"13": "03", "15": "05", "17": "07"}, None, None, None),
    "fourteen clips": ({f"{k:02d}": f"{(k - 1) % 10 + 1:02d}" for k in range(1, 15)}, None,
                       None, None),
    "a clip twice as long": ({"11": "01"}, _twice, None, None),
    "a clip a quarter as long": ({"14": "04"}, _quarter, None, None),
    "every third frame": ({"16": "06"}, lambda d: d[d["frame"] % 3 == 1], None, None),
    "frames from 0": ({"13": "03"}, lambda d: d.assign(frame=d["frame"] - 1), None, None),
}
_SHAPES: dict[str, tuple[Ratio, str | None]] = {
    "no line end": (lambda r: repr(r).encode(), None),
    "CRLF": (lambda r: f"{r!r}\r\n".encode(), None),
    "a byte-order mark": (lambda r: b"\xef\xbb\xbf" + f"{r!r}\n".encode(), None),
    "spaces and blank lines": (lambda r: f"\n  {r!r}  \n\n\n".encode(), None),
    "an integer": (lambda r: f"{round(r)}\n".encode(), None),
    "a fixed-point number": (lambda r: f"{r:.4f}\n".encode(), None),
    "a unit after the number": (lambda r: f"{r!r} px/m\n".encode(), "expected one number"),
    "a decimal comma": (lambda r: f"{r:.4f}".replace(".", ",").encode(), "expected one number"),
    "two numbers": (lambda r: f"{r!r}\n{r!r}\n".encode(), "expected one number"),
    "metres per pixel": (lambda r: f"{1 / r!r}\n".encode(), "metres per pixel"),
}
DUT_SPECS.update({f"ratio file: {shape}": ({"12": "02"}, None, ratio, refused)
                  for shape, (ratio, refused) in _SHAPES.items()})
DUT_NAMES = list(DUT_SPECS)


def dut_cases(shared: Path, out: Path, only: list[str] | None = None) -> dict[str, DutCase]:
    """The DUT cases (``only``: those named), each a folder under ``out``."""
    cases: dict[str, DutCase] = {}
    for i, (name, (clips, edit, ratio, refused)) in enumerate(DUT_SPECS.items()):
        if only is not None and name not in only:
            continue
        folder = out / f"{i:02d}"
        first = next(iter(clips))
        for nn, src in clips.items():
            _copy_clip(shared / "dut", src, folder, nn, edit, ratio if nn == first else None)
        cases[name] = DutCase(name, folder, clips, refused,
                              f"intersection_{first}_ratio_pixel2meter.txt" if refused else None)
    return cases


def _clip_rows(case: DutCase, nn: str, kind: str) -> pd.DataFrame:
    return pd.read_csv(case.folder / f"intersection_{nn}_traj_{kind}_filtered.csv")


def check_dut(case: DutCase, work: Path, run: Callable[..., Any]) -> list[str]:
    """``pedcli convert dut`` then ``ingest`` and ``features`` on ``case`` (``run(*argv)``:
    the CLI in-process, returning ``.code`` and ``.err``): the broken rules."""
    out = work / "logs"
    res = run("convert", "dut", str(case.folder), "--out", str(out), "--quiet")
    lines = res.err.strip().splitlines()
    if case.refused:
        if res.code == 2 and len(lines) == 1 and case.refused in lines[0] and \
                str(case.refused_file) in lines[0] and not out.exists():
            return []
        return [f"expected one line naming {case.refused_file} ({case.refused}); "
                f"exit {res.code}: {lines[:3]}"]
    if res.code != 0:
        return [f"convert dut: exit {res.code}: {lines[:3]}"]
    report = json.loads((out / "convert_report.json").read_text())
    clips = {c["session_id"]: c for c in report["clips"]}
    want = {f"dut-{nn}" for nn in case.clips}
    problems: list[str] = []
    if set(clips) != want:
        return [f"convert dut: sessions {sorted(clips)}, expected {sorted(want)}"]
    for nn in case.clips:
        c = clips[f"dut-{nn}"]
        ped = _clip_rows(case, nn, "ped")
        veh = _clip_rows(case, nn, "veh")
        if (c["pedestrian_samples"], c["pedestrians"]) != (len(ped), ped["id"].nunique()):
            problems.append(f"dut-{nn}: {c['pedestrian_samples']} pedestrian samples of "
                            f"{c['pedestrians']} people written; the clip has {len(ped)} of "
                            f"{ped['id'].nunique()}")
        left = [v for k in ("parked_vehicles", "cross_street_vehicles") for v in c[k]
                if not v.get("written", False)]
        kept = c["vehicle_samples_written"] + sum(int(v["samples"]) for v in left)
        if kept != len(veh):
            problems.append(f"dut-{nn}: {c['vehicle_samples_written']} vehicle samples written "
                            f"and {kept - c['vehicle_samples_written']} listed as left out; "
                            f"the clip has {len(veh)}")
    res = run("ingest", str(out), "--out", str(work / "tracks"), "--quiet")
    if res.code != 0:
        return [*problems, f"ingest: exit {res.code}: {res.err.strip().splitlines()[:3]}"]
    peds = pd.read_parquet(work / "tracks" / "pedestrians.parquet")
    got = peds.groupby("session_id").size().to_dict()
    if got != {s: c["pedestrian_samples"] for s, c in clips.items()}:
        problems.append(f"ingest: pedestrian samples {got} differ from the conversion's")
    res = run("features", str(work / "tracks"), "--out", str(work / "features"), "--quiet")
    if res.code != 0:
        return [*problems, f"features: exit {res.code}: {res.err.strip().splitlines()[:3]}"]
    rep = json.loads((work / "features" / "features_report.json").read_text())
    if {s["session_id"] for s in rep["sessions"]} != want:
        problems.append("features: not every clip is a session of the features report")
    return problems

