"""Round 15 (docs/reliability.md, round 15): what round 14 left, and a fresh round of cases
by hand; the ones that broke a rule. Inputs are the repo's sample logs, the shipped gap
model, and synthetic or scripted tables; no dataset is fetched."""

from __future__ import annotations

import json
import re
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pedcli.errors import InputError, SceneError, SchemaError
from pedcli.gapmodel.dataset import load_gaps
from pedcli.provenance import file_sha256
from pedcli.scene import parse_scene
from tests.reliability.conftest import REPO, call
from tests.reliability.conftest import refused_one_line as _refused

SAMPLE = REPO / "sample_logs" / "csv" / "p01-normal"
MODEL = REPO / "pedcli" / "data" / "default_gap_model.skops"


def _edit_parquet(path: Path, fn: Callable[[pd.DataFrame], pd.DataFrame]) -> None:
    """Rewrite a pedcli table through ``fn`` as pedcli writes it (schema, footer hash)."""
    from pedcli import tables
    from pedcli.io.parquet import read_table, write_table

    spec = next(v for v in vars(tables).values()
                if isinstance(v, tables.TableSpec) and v.name == path.stem)
    write_table(fn(read_table(path, spec)), spec, path)


def _warnings(err: str) -> list[str]:
    return [line for line in err.splitlines() if line.startswith("warning: ")]


# --- predict: the track warnings features gives -----------------------------------------------

def test_predict_says_what_features_says_of_swapped_vehicle_axes(
        valid: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The vehicles' x and y swapped in vehicles.parquet: `pedcli features` warns (round 14),
    `pedcli predict` on main 8d42326 said nothing, because the warnings check_samples returns
    were dropped (they come back from the worker tasks). Now one warning line naming the
    file; the tracks as they are predict without one."""
    tracks = tmp_path / "tracks"
    shutil.copytree(valid["tracks"], tracks)
    done = call(["predict", str(tracks), "--out", str(tmp_path / "ok"), "--models", "cv"],
                capsys)
    assert done.code == 0 and not _warnings(done.err), done.err
    _edit_parquet(tracks / "vehicles.parquet", lambda v: v.assign(x_m=v.y_m, y_m=v.x_m))
    done = call(["predict", str(tracks), "--out", str(tmp_path / "out"), "--models", "cv"],
                capsys)
    warned = _warnings(done.err)
    assert done.code == 0 and len(warned) == 1, done.err
    assert str(tracks / "vehicles.parquet") in warned[0] and "across the road" in warned[0]


# --- compare: train's ceilings and units ---------------------------------------------------

def _scripted_features(tmp_path: Path, crossings_fn: Callable[[pd.DataFrame], pd.DataFrame]
                       | None = None) -> Path:
    from scipy import stats

    from tests.compare.scripted import scripted_crossings
    from tests.compare.test_stage import write_study

    gaps = stats.gamma(4.0, scale=1.2).ppf((np.arange(60) + 0.5) / 60)
    df = scripted_crossings(np.random.default_rng(0).permutation(gaps), n_participants=6,
                            per_participant=10, noise_mps=0.03)
    folder = tmp_path / "features"
    folder.mkdir()
    write_study(folder, crossings_fn(df) if crossings_fn else df)
    return folder


@pytest.mark.parametrize(("table", "column", "scale", "match"), [
    ("gaps", "av_distance_m", 100.0, "column av_distance_m has .* value.s. no gap or crossing"),
    ("gaps", "curb_distance_m", 1000.0, "column curb_distance_m has .* value.s. no gap or"),
    ("crossings", "wait_time_s", 5000.0, "column wait_time_s has .* value.s. no gap or"),
    ("crossings", "crossing_speed_mps", 3.6, "median moving pedestrian goes .* km/h"),
])
def test_compare_refuses_what_train_refuses(
        tmp_path: Path, table: str, column: str, scale: float, match: str,
        capsys: pytest.CaptureFixture[str]) -> None:
    """Compare's check_finite allowed 1e5 m and 150 m/s: on main 8d42326 it compared a gaps
    table with distances in cm or mm, crossings with waits of hours (train refuses them) and
    crossings whose speeds were in km/h (a median of 6.1 "m/s") without a word. Now it
    shares train's ceilings (gapmodel dataset.SCENE_CEILINGS) and a walking speed ceiling
    on the median moving pedestrian (3 m/s, a jog): refused in one line naming the file.
    The scripted study as it is compares."""
    folder = _scripted_features(tmp_path)
    done = call(["compare", str(folder), "--out", str(tmp_path / "ok")], capsys)
    assert done.code == 0, done.err
    path = folder / f"{table}.parquet"
    _edit_parquet(path, lambda d: d.assign(**{column: d[column] * scale}))
    out = tmp_path / "out"
    line = _refused(call(["compare", str(folder), "--out", str(out)], capsys), out)
    assert line.startswith(f"pedcli: error: {path}: {table} table: "), line
    assert re.search(match, line), line


# --- train: units no ceiling sees ------------------------------------------------------------

def _timed_gaps(n: int = 160) -> pd.DataFrame:
    """synthetic_gaps with waits that grow with time inside each crossing (4 gaps per
    crossing, the wait starting at the first), as a waiting pedestrian's do."""
    from tests.gapmodel.conftest import synthetic_gaps

    df = synthetic_gaps(n)
    df["crossing_id"] = np.arange(n) // 16 + 1  # each participant's rows in blocks of 4
    first = df.groupby(["participant_id", "crossing_id"])["gap_start_s"].transform("min")
    df["wait_time_s"] = df["gap_start_s"] - first + 0.5
    df["ped_speed_mps"] = np.where(np.arange(n) % 3 == 0, 1.35, 0.05)  # walking or waiting
    return df


@pytest.mark.parametrize(("change", "match"), [
    (lambda d: d.assign(ped_speed_mps=d.ped_speed_mps * 3.6),
     "column ped_speed_mps: the median moving pedestrian goes 4.86 m/s"),
    (lambda d: d.assign(wait_time_s=d.wait_time_s / 60),
     "column wait_time_s grows 0.0167 s per second of gap_start_s"),
    (lambda d: d.assign(gap_start_s=d.gap_start_s / 60),
     "column wait_time_s grows 60 s per second of gap_start_s"),
])
def test_a_gaps_table_with_speeds_in_kmh_or_waits_in_minutes_is_refused(
        tmp_path: Path, change: Callable[[pd.DataFrame], pd.DataFrame], match: str) -> None:
    """A pedestrian speed in km/h (a 1.35 m/s walk read as 4.86, under the 12.5 m/s running
    ceiling) or waits in minutes (under every ceiling): on main 8d42326 trained without a
    word. Now the median moving pedestrian faster than a jog (3 m/s), or a wait that does not
    grow about one second per second of gap_start_s between the gaps of a crossing (outside
    0.05-4), is refused naming the column. The table in seconds and m/s loads."""
    df = _timed_gaps()
    df.to_csv(tmp_path / "ok.csv", index=False)
    assert load_gaps(tmp_path / "ok.csv").n_rows == len(df)
    change(df).to_csv(tmp_path / "bad.csv", index=False)
    with pytest.raises(SchemaError, match=match):
        load_gaps(tmp_path / "bad.csv")


def test_inverted_labels_are_a_note(tmp_path: Path) -> None:
    """``accepted`` inverted (True for the rejected gaps): on main 8d42326 trained without a
    word (a model that crosses in front of the nearest cars). Now a note (train prints it
    and keeps it in params.json): the accepted gaps are significantly the shorter ones
    (rank test z < -3), which no study of gap acceptance finds. Not a refusal: a test on
    the table's rows, not a physical bound. The table as made has no note."""
    from tests.gapmodel.conftest import synthetic_gaps

    df = synthetic_gaps(160)
    df.to_csv(tmp_path / "ok.csv", index=False)
    assert load_gaps(tmp_path / "ok.csv").id_notes == []
    df.assign(accepted=~df["accepted"]).to_csv(tmp_path / "inv.csv", index=False)
    notes = load_gaps(tmp_path / "inv.csv").id_notes
    assert len(notes) == 1 and notes[0].startswith(f"{tmp_path / 'inv.csv'}: gaps table: the "
                                                   "accepted gaps are the shorter ones"), notes


# --- the scene: heading beyond one turn, ids with control characters ------------------------

def _scene(**changes: object) -> dict[str, object]:
    scene = json.loads((SAMPLE / "scene.json").read_text())
    for key, value in changes.items():
        if key == "heading":
            scene["crosswalk"]["road_heading_rad"] = value
        else:
            scene[key] = value
    return scene


@pytest.mark.parametrize("heading", [120.0, -400.0, 6.3])
def test_a_road_heading_beyond_one_turn_is_refused(
        tmp_path: Path, heading: float, capsys: pytest.CaptureFixture[str]) -> None:
    """A heading in degrees (120 for the sample's 2.0944 rad): on main 8d42326 a warning at
    ingest only, while features and convert tracks read it silently (parse_scene had no
    range). Now parse_scene refuses |heading| > 2 pi, every reader alike: ingest in one line
    naming scene.json. 2 pi itself and 6.2 are read."""
    session = tmp_path / "logs" / "p01-normal"
    shutil.copytree(SAMPLE, session)
    (session / "scene.json").write_text(json.dumps(_scene(heading=heading)))
    out = tmp_path / "out"
    line = _refused(call(["ingest", str(session.parent), "--out", str(out)], capsys), out)
    assert line.startswith(f"pedcli: error: {session / 'scene.json'}: scene: "
                           "crosswalk.road_heading_rad is"), line
    for fine in (2 * np.pi, 6.2, -6.2):
        assert parse_scene(_scene(heading=fine)).road_heading_rad == fine


@pytest.mark.parametrize(("key", "value"), [("session_id", "p01\nnormal"),
                                            ("participant_id", "\x1b[2Jp01"),
                                            ("condition", "nor\u2028mal"),
                                            ("session_id", "p01\tnormal")])
def test_ids_with_control_characters_are_refused(
        tmp_path: Path, key: str, value: str, capsys: pytest.CaptureFixture[str]) -> None:
    """A session id with a newline, a participant id with an escape code, a condition with a
    line separator, a tab: on main 8d42326 ingested (ids go into table keys, folder names
    and one-line messages). Now refused in one line naming scene.json, and in a gaps table
    naming the column; never rewritten (a cleaned id could become another's). An id with a
    non-ASCII letter is read."""
    session = tmp_path / "logs" / "p01-normal"
    shutil.copytree(SAMPLE, session)
    (session / "scene.json").write_text(json.dumps(_scene(**{key: value})))
    out = tmp_path / "out"
    line = _refused(call(["ingest", str(session.parent), "--out", str(out)], capsys), out)
    assert f"scene: {key} {value!r} holds the control character" in line, line
    assert parse_scene(_scene(session_id="p01-normál")).session_id == "p01-normál"
    from tests.gapmodel.conftest import synthetic_gaps

    df = synthetic_gaps(80)
    col = "participant_id" if key == "participant_id" else "session_id"
    df.loc[df[col] == df[col].iloc[0], col] = value
    df.to_csv(tmp_path / "gaps.csv", index=False)
    with pytest.raises(InputError, match=f"gaps table: column {col}: id .* holds the control"):
        load_gaps(tmp_path / "gaps.csv")
    with pytest.raises(SceneError, match="holds the control character"):
        parse_scene(_scene(**{key: value}))


# --- a copy shifted in place or time ---------------------------------------------------------

@pytest.mark.parametrize(("dx", "dt"), [(2.0, 0.0), (0.0, 5.0), (1.0, 2.0), (0.01, 0.0)])
def test_a_pedestrian_copied_and_shifted_is_warned(
        tmp_path: Path, dx: float, dt: float, capsys: pytest.CaptureFixture[str]) -> None:
    """The sample's pedestrian appended again as p02, 2 m further along x, 5 s later, both,
    or 1 cm away: on main 8d42326 ingested as two pedestrians without a word (round 14 caught
    only exact copies). Now a warning naming both ids (each step of p02 equals p01's to a
    micrometre); --strict refuses. The same copy with 1 mm of noise on each sample is
    two pedestrians as far as anyone can tell: no warning."""
    def copy(noise: float) -> Path:
        session = tmp_path / f"logs{noise:g}" / "p01-normal"
        shutil.copytree(SAMPLE, session)
        p = pd.read_csv(session / "pedestrian.csv")
        jitter = np.random.default_rng(0).normal(0.0, noise, len(p)) if noise else 0.0
        c = p.assign(pedestrian_id="p02", x=p.x + dx + jitter, t_s=p.t_s + dt)
        pd.concat([p, c], ignore_index=True).to_csv(session / "pedestrian.csv", index=False)
        return session.parent

    logs = copy(0.0)
    done = call(["ingest", str(logs), "--out", str(tmp_path / "out")], capsys)
    warned = [w for w in _warnings(done.err) if "shifted in place or time" in w]
    assert done.code == 0 and len(warned) == 1, done.err
    assert "pedestrian p02 moves as pedestrian p01 does" in warned[0]
    out = tmp_path / "strict"
    _refused(call(["ingest", str(logs), "--out", str(out), "--strict"], capsys), out)
    done = call(["ingest", str(copy(0.001)), "--out", str(tmp_path / "noisy")], capsys)
    assert done.code == 0 and not _warnings(done.err), done.err


# --- the model's hash beside it ---------------------------------------------------------------

def test_train_records_the_models_hash_and_predict_warns_when_it_changed(
        valid: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """train's params.json had the gaps table's hash but not the model's: on main 8d42326
    a gap_model.skops replaced in train's folder was used without a word beside metrics that
    are not its own. Now train records ``model_sha256`` (save_bundle's bytes are
    deterministic) and predict warns when the model beside that params.json does not hash
    to it. The folder as train wrote it predicts without the warning."""
    from tests.gapmodel.conftest import synthetic_gaps

    synthetic_gaps(80).to_csv(tmp_path / "gaps.csv", index=False)
    model = tmp_path / "model"
    done = call(["train", str(tmp_path / "gaps.csv"), "--out", str(model), "--models", "svm",
                 "--no-ranking"], capsys)
    assert done.code == 0, done.err
    params = json.loads((model / "params.json").read_text())
    assert params["model_sha256"] == file_sha256(model / "gap_model.skops")
    done = call(["predict", str(valid["tracks"]), "--out", str(tmp_path / "p1"), "--model",
                 str(model)], capsys)
    assert done.code == 0 and not [w for w in _warnings(done.err) if "SHA-256" in w], done.err
    shutil.copy(MODEL, model / "gap_model.skops")
    done = call(["predict", str(valid["tracks"]), "--out", str(tmp_path / "p2"), "--model",
                 str(model)], capsys)
    warned = [w for w in _warnings(done.err) if "SHA-256" in w]
    assert done.code == 0 and len(warned) == 1, done.err
    assert warned[0].startswith(f"warning: {model / 'gap_model.skops'}: its SHA-256 ")


def test_predict_judges_each_session_on_its_own(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Two sessions with the same traffic (a scripted study replaying its vehicles, here
    the sample session under two ids): predict checked the samples of a group of sessions
    together, so it warned that one session's vehicles copy the other's (and what it found
    depended on how --workers grouped the sessions); features checks each session alone and
    says nothing. Now predict checks each session alone too."""
    logs = tmp_path / "logs"
    for sid in ("p01-normal", "p02-normal"):
        shutil.copytree(SAMPLE, logs / sid)
        (logs / sid / "scene.json").write_text(json.dumps(_scene(session_id=sid)))
    tracks = tmp_path / "tracks"
    assert call(["ingest", str(logs), "--out", str(tracks)], capsys).code == 0
    done = call(["features", str(tracks), "--out", str(tmp_path / "f")], capsys)
    assert done.code == 0 and not _warnings(done.err), done.err
    done = call(["predict", str(tracks), "--out", str(tmp_path / "p"), "--models", "cv"],
                capsys)
    assert done.code == 0 and not _warnings(done.err), done.err
