"""The malformed-input corpus: each case builds its bad input in a temporary folder.

A case is ``(stage, name, build)``; ``build(tmp, valid)`` writes the bad input under ``tmp``
and returns ``(argv_without_out, path_the_error_must_name)``. The test adds ``--out OUT``.
Inputs are derived from the repo's sample logs (see conftest.py), so the corpus is generated,
not stored: every case is a few lines that say exactly what is wrong with the file.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

Build = Callable[[Path, dict[str, Path]], tuple[list[str], Path]]
CASES: list[tuple[str, str, Build]] = []


def case(stage: str, name: str) -> Callable[[Build], Build]:
    def register(build: Build) -> Build:
        CASES.append((stage, name, build))
        return build
    return register


def _text(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def _csv_session(tmp: Path, valid: dict[str, Path]) -> Path:
    dst = tmp / "session"
    shutil.copytree(valid["csv_session"], dst)
    return dst


def _edit_csv(path: Path, edit: Callable[[list[str]], list[str]]) -> Path:
    path.write_text("\n".join(edit(path.read_text().splitlines())) + "\n")
    return path


def _copy_dir(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def _drop_column(path: Path, column: str) -> Path:
    table = pq.read_table(path)
    pq.write_table(table.drop_columns([column]), path)
    return path


# ---------------------------------------------------------------- ingest
@case("ingest", "missing path")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = tmp / "nowhere.mcap"
    return ["ingest", str(p)], p


@case("ingest", "empty .mcap")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = _text(tmp / "empty.mcap", "")
    return ["ingest", str(p)], p


@case("ingest", "text file named .mcap")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = _text(tmp / "notes.mcap", "t_s,x,y\n0,1,2\n")
    return ["ingest", str(p)], p


@case("ingest", "mcap cut inside its magic")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = tmp / "cut.mcap"
    p.write_bytes(valid["mcap"].read_bytes()[:5])
    return ["ingest", str(p)], p


@case("ingest", "csv pedestrian.csv missing column")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    s = _csv_session(tmp, valid)
    p = _edit_csv(s / "pedestrian.csv",
                  lambda lines: [",".join(line.split(",")[:3]) for line in lines])
    return ["ingest", str(s)], p


@case("ingest", "csv non-numeric cell")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    s = _csv_session(tmp, valid)
    p = _edit_csv(s / "vehicles.csv",
                  lambda lines: [*lines[:5], "1.0,av1,abc,2.0,10.0,1", *lines[5:]])
    return ["ingest", str(s)], p


@case("ingest", "csv empty pedestrian.csv")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    s = _csv_session(tmp, valid)
    p = _text(s / "pedestrian.csv", "")
    return ["ingest", str(s)], p


@case("ingest", "scene.json not JSON")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    s = _csv_session(tmp, valid)
    p = _text(s / "scene.json", "{not json")
    return ["ingest", str(s)], p


@case("ingest", "scene.json empty")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    s = _csv_session(tmp, valid)
    p = _text(s / "scene.json", "")
    return ["ingest", str(s)], p


def _scene_change(key: str, value: object) -> Build:
    def build(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
        s = _csv_session(tmp, valid)
        scene = json.loads((s / "scene.json").read_text())
        target = scene
        *parents, last = key.split(".")
        for k in parents:
            target = target[k]
        target[last] = value
        p = _text(s / "scene.json", json.dumps(scene))
        return ["ingest", str(s)], p
    return build


for _key, _value in [("road.lanes", 0), ("road.lane_width_m", -3.5),
                     ("crosswalk.width_m", 0.0), ("crosswalk.origin_xy", [1.0]),
                     ("crosswalk.road_heading_rad", "east"), ("decision_zone_m", -1.0)]:
    case("ingest", f"impossible scene {_key}={_value!r}")(_scene_change(_key, _value))


@case("ingest", "scene.json is a list")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    s = _csv_session(tmp, valid)
    p = _text(s / "scene.json", "[1, 2]")
    return ["ingest", str(s)], p


def _mcap_with_log_time(path: Path, valid: dict[str, Path], log_time: int) -> Path:
    """A valid scene, then one pedestrian sample at ``log_time`` (ns)."""
    import orjson
    from mcap.writer import Writer

    from pedcli.io import log_schemas as ls

    scene = json.loads((valid["csv_session"] / "scene.json").read_text())
    t0 = 1_700_000_000_000_000_000
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start()
        ids = {}
        for topic in (ls.SCENE, "/pedestrian/state"):
            sid = w.register_schema(ls.schema_name(topic), ls.SCHEMA_ENCODING,
                                    ls.schema_text(topic).encode())
            ids[topic] = w.register_channel(topic, ls.MESSAGE_ENCODING, sid)
        w.add_message(ids[ls.SCENE], log_time=t0, publish_time=t0, data=orjson.dumps(scene))
        w.add_message(ids["/pedestrian/state"], log_time=log_time, publish_time=t0,
                      data=b'{"pedestrian_id": "a", "x": 1.0, "y": 2.0}')
        w.finish()
    return path


@case("ingest", "mcap log_time 2^64-1")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = _mcap_with_log_time(tmp / "future.mcap", valid, 2**64 - 1)
    return ["ingest", str(p)], p


# ---------------------------------------------------------------- features
@case("features", "missing tracks folder")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = tmp / "no-tracks"
    return ["features", str(p)], p


@case("features", "empty tracks folder")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = tmp / "tracks"
    p.mkdir()
    return ["features", str(p)], p


@case("features", "text file named pedestrians.parquet")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    t = _copy_dir(valid["tracks"], tmp / "tracks")
    p = _text(t / "pedestrians.parquet", "hello")
    return ["features", str(t)], p


@case("features", "pedestrians.parquet missing a column")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    t = _copy_dir(valid["tracks"], tmp / "tracks")
    p = _drop_column(t / "pedestrians.parquet", _first_float_column(t / "pedestrians.parquet"))
    return ["features", str(t)], p


@case("features", "truncated vehicles.parquet")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    t = _copy_dir(valid["tracks"], tmp / "tracks")
    p = t / "vehicles.parquet"
    p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])
    return ["features", str(t)], p


def _first_float_column(path: Path) -> str:
    schema = pq.read_schema(path)
    return next(f.name for f in schema if pa.types.is_floating(f.type))


# ---------------------------------------------------------------- train
_GAP_HEADER = ("session_id,participant_id,condition,pedestrian_id,gap_start_s,av_distance_m,"
               "av_speed_mps,wait_time_s,gaze_ratio,curb_distance_m,cw_distance_m,"
               "ped_speed_mps,accepted")


def _gap_rows(n: int, accepted: Callable[[int], bool]) -> list[str]:
    return [f"s{i % 4},p{i % 4},c,ped1,{i}.0,{20 + i},{8 + i % 3},{i % 5},0.5,0.3,0.5,"
            f"{0.1 * (i % 4)},{accepted(i)}" for i in range(n)]


def _train_on_row3(tmp: Path, cells: str) -> tuple[list[str], Path]:
    """``train`` on a valid gaps.csv whose row 3 has ``cells`` in place of its gaze ratio
    and kerb distance (",0.5,0.3,")."""
    rows = _gap_rows(40, lambda i: i % 2 == 0)
    rows[3] = rows[3].replace(",0.5,0.3,", cells, 1)
    p = _text(tmp / "gaps.csv", "\n".join([_GAP_HEADER, *rows]) + "\n")
    return ["train", str(p), "--no-ranking"], p


@case("train", "missing gaps file")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = tmp / "gaps.csv"
    return ["train", str(p), "--no-ranking"], p


@case("train", "empty gaps.csv")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = _text(tmp / "gaps.csv", "")
    return ["train", str(p), "--no-ranking"], p


@case("train", "gaps.csv without the label column")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    lines = [_GAP_HEADER, *_gap_rows(40, lambda i: i % 2 == 0)]
    p = _text(tmp / "gaps.csv", "\n".join(",".join(x.split(",")[:-1]) for x in lines) + "\n")
    return ["train", str(p), "--no-ranking"], p


@case("train", "gaps.csv with one class only")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = _text(tmp / "gaps.csv", "\n".join([_GAP_HEADER, *_gap_rows(40, lambda i: True)]) + "\n")
    return ["train", str(p), "--no-ranking"], p


@case("train", "gaps.csv with a non-numeric feature cell")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    return _train_on_row3(tmp, ",0.5,kerb,")


@case("train", "gaps.csv with an infinite feature")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    return _train_on_row3(tmp, ",0.5,inf,")


@case("train", "gaps.csv with a gaze ratio of 7 (a share lies in [0, 1])")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    return _train_on_row3(tmp, ",7,0.3,")


@case("train", "gaps.csv with a bad label")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    rows = _gap_rows(40, lambda i: i % 2 == 0)
    rows[5] = rows[5].rsplit(",", 1)[0] + ",maybe"
    p = _text(tmp / "gaps.csv", "\n".join([_GAP_HEADER, *rows]) + "\n")
    return ["train", str(p), "--no-ranking"], p


@case("train", "text file named gaps.parquet")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = _text(tmp / "gaps.parquet", "not parquet")
    return ["train", str(p), "--no-ranking"], p


# ---------------------------------------------------------------- predict
@case("predict", "missing tracks folder")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = tmp / "no-tracks"
    return ["predict", str(p), "--models", "cv"], p


@case("predict", "text file named pedestrians.parquet")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    t = _copy_dir(valid["tracks"], tmp / "tracks")
    p = _text(t / "pedestrians.parquet", "hello")
    return ["predict", str(t), "--models", "cv"], p


@case("predict", "model file that is not skops")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = _text(tmp / "gap_model.skops", "not a zip")
    return ["predict", str(valid["tracks"]), "--model", str(p)], p


@case("predict", "missing model file")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = tmp / "model" / "gap_model.skops"
    return ["predict", str(valid["tracks"]), "--model", str(p)], p


# ---------------------------------------------------------------- evaluate
@case("evaluate", "missing predictions")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = tmp / "predictions.parquet"
    return ["evaluate", str(p)], p


@case("evaluate", "text file named predictions.parquet")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = _text(tmp / "predictions.parquet", "nope")
    return ["evaluate", str(p)], p


@case("evaluate", "parquet of another table")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = tmp / "predictions.parquet"
    shutil.copy(valid["tracks"] / "pedestrians.parquet", p)
    return ["evaluate", str(p)], p


# ---------------------------------------------------------------- compare
@case("compare", "missing features folder")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = tmp / "no-features"
    return ["compare", str(p), "--bootstrap", "0"], p


@case("compare", "text file named crossings.parquet")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    f = _copy_dir(valid["features"], tmp / "features")
    p = _text(f / "crossings.parquet", "nope")
    return ["compare", str(f), "--bootstrap", "0"], p


@case("compare", "reference file not JSON")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = _text(tmp / "ref.json", "{oops")
    return ["compare", str(valid["features"]), "--reference", str(p), "--bootstrap", "0"], p


# ---------------------------------------------------------------- report
@case("report", "missing results folder")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = tmp / "no-results"
    return ["report", str(p)], p


# ---------------------------------------------------------------- run
@case("run", "missing pipeline file")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = tmp / "pipe.yaml"
    return ["run", str(p)], p


@case("run", "pipeline not YAML")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = _text(tmp / "pipe.yaml", "stages: [unclosed\n  - : :")
    return ["run", str(p)], p


@case("run", "pipeline with an unknown key")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = _text(tmp / "pipe.yaml", "work: w\nstages:\n  a: {command: version, outputs: [o], "
                                 "colour: red}\n")
    return ["run", str(p)], p


@case("run", "pipeline with a cycle")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = _text(tmp / "pipe.yaml",
              "work: w\nstages:\n"
              "  a: {command: version, out: w/a, deps: [w/b/o], outputs: [o]}\n"
              "  b: {command: version, out: w/b, deps: [w/a/o], outputs: [o]}\n")
    return ["run", str(p)], p


@case("run", "empty pipeline file")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = _text(tmp / "pipe.yaml", "")
    return ["run", str(p)], p


# ---------------------------------------------------------------- simulate
@case("simulate", "params file not JSON")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = _text(tmp / "params.json", "{oops")
    return ["simulate", "-n", "1", "--params", str(p)], p


@case("simulate", "missing params file")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = tmp / "params.json"
    return ["simulate", "-n", "1", "--params", str(p)], p


# ---------------------------------------------------------------- convert
@case("convert", "missing DUT folder")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = tmp / "no-dut"
    return ["convert", "dut", str(p)], p


@case("convert", "DUT folder without clips")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    p = tmp / "dut"
    _text(p / "readme.txt", "nothing here")
    return ["convert", "dut", str(p)], p


# ---------------------------------------------------------------- model files (skops)
class Intruder:
    """A type no pedcli model contains."""

    def __init__(self) -> None:
        self.payload = "os.system('echo owned')"


def _model_with(tmp: Path, valid: dict[str, Path], intruder: object) -> tuple[list[str], Path]:
    import skops.io as sio

    from pedcli.predict.stage import default_model_path

    payload = sio.load(default_model_path(), trusted=sio.get_untrusted_types(
        file=default_model_path()))
    payload["training_summary"] = {"x": intruder}
    p = tmp / "gap_model.skops"
    sio.dump(payload, p)
    return ["predict", str(valid["tracks"]), "--model", str(p)], p


@case("predict", "model file carrying an untrusted class")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    return _model_with(tmp, valid, Intruder())


@case("predict", "model file carrying a Fraction")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    from fractions import Fraction

    return _model_with(tmp, valid, Fraction(1, 3))


@case("predict", "skops file that is not a gap model")
def _(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
    import skops.io as sio

    p = tmp / "gap_model.skops"
    sio.dump({"hello": [1, 2, 3]}, p)
    return ["predict", str(valid["tracks"]), "--model", str(p)], p


# ---------------------------------------------------------------- round 2: every command x
# {missing input, empty file, wrong type, binary garbage, truncated, NaN/inf/huge values,
# unicode and spaces in paths, symlinks} (out = input and unusable --out folders:
# tests/reliability/test_outdir.py; option values: tests/reliability/test_options.py)
GARBAGE = bytes((i * 73 + 41) % 256 for i in range(3000))  # not UTF-8, no magic bytes
ODD_DIR = "dossier é avec espaces"


def _garbage(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(GARBAGE)
    return path


def _dangling(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.symlink_to(path.parent / "gone-for-good")
    return path


def _edit_table(path: Path, column: str, row: int, value: float) -> Path:
    df = pq.read_table(path).to_pandas()
    df.loc[row, column] = value
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), path)
    return path


def _tracks(tmp: Path, valid: dict[str, Path], name: str = "tracks") -> Path:
    return _copy_dir(valid["tracks"], tmp / name)


def _add(stage: str, name: str, build: Build) -> None:
    case(stage, name)(build)


# ingest
_add("ingest", "binary garbage named .mcap",
     lambda t, v: (["ingest", str(p := _garbage(t / "noise.mcap"))], p))
_add("ingest", "dangling symlink",
     lambda t, v: (["ingest", str(p := _dangling(t / "link.mcap"))], p))
_add("ingest", "symlink to a text file named .mcap",
     lambda t, v: (["ingest", str(_symlink(t / "to-notes.mcap", _text(t / "n.txt", "x\n")))],
                   t / "to-notes.mcap"))
_add("ingest", "garbage .mcap in a folder with unicode and spaces",
     lambda t, v: (["ingest", str(p := _garbage(t / ODD_DIR / "séance 1.mcap"))], p))
_add("ingest", "mcap log_time 2^63 (one past int64)",
     lambda t, v: (["ingest", str(p := _mcap_with_log_time(t / "edge.mcap", v, 2**63))], p))
_add("ingest", "binary garbage pedestrian.csv",
     lambda t, v: (["ingest", str(s := _csv_session(t, v))], _garbage(s / "pedestrian.csv")))
_add("ingest", "scene.json binary garbage",
     lambda t, v: (["ingest", str(s := _csv_session(t, v))], _garbage(s / "scene.json")))


def _symlink(link: Path, target: Path) -> Path:
    link.parent.mkdir(parents=True, exist_ok=True)
    link.symlink_to(target)
    return link


# features and predict: the same tracks folder problems
def _tracks_case(stage: str, name: str, damage: Callable[[Path], Path]) -> None:
    extra = ["--models", "cv"] if stage == "predict" else []

    def build(tmp: Path, valid: dict[str, Path]) -> tuple[list[str], Path]:
        t = _tracks(tmp, valid, "pistes é")
        return [stage, str(t), *extra], damage(t)
    case(stage, name)(build)


for _stage in ("features", "predict"):
    _tracks_case(_stage, "binary garbage sessions.parquet",
                 lambda t: _garbage(t / "sessions.parquet"))
    _tracks_case(_stage, "empty (0 bytes) vehicles.parquet", lambda t: _text(
        t / "vehicles.parquet", ""))
    _tracks_case(_stage, "position of 1e308 m", lambda t: _edit_table(
        t / "pedestrians.parquet", "x_m", 3, 1e308))
    _tracks_case(_stage, "positions a million times too large", lambda t: _edit_table(
        t / "pedestrians.parquet", "y_m", 0, 3.0e7))
    _tracks_case(_stage, "infinite vehicle speed", lambda t: _edit_table(
        t / "vehicles.parquet", "speed_mps", 2, float("inf")))
    _tracks_case(_stage, "no vehicles.parquet", lambda t: (
        (t / "vehicles.parquet").unlink(), t)[1])
    _tracks_case(_stage, "tracks is a file", lambda t: (
        shutil.rmtree(t), _garbage(t))[1])

_add("predict", "truncated gap model", lambda t, v: (
    ["predict", str(v["tracks"]), "--model", str(p := _truncated_model(t))], p))
_add("predict", "--model folder without a model", lambda t, v: (
    ["predict", str(v["tracks"]), "--model", str(p := _folder(t / "model"))], p))


def _truncated_model(tmp: Path) -> Path:
    from pedcli.predict.stage import default_model_path

    return _truncated_copy(default_model_path(), tmp / "gap_model.skops")


def _folder(path: Path) -> Path:
    path.mkdir(parents=True)
    return path


# train
_add("train", "binary garbage gaps.csv", lambda t, v: (
    ["train", str(p := _garbage(t / "gaps.csv")), "--no-ranking"], p))
_add("train", "folder without a gaps table", lambda t, v: (
    ["train", str(p := _tracks(t, v)), "--no-ranking"], p))
_add("train", "gaps.csv in a folder with unicode and spaces", lambda t, v: (
    ["train", str(p := _text(t / ODD_DIR / "écarts.csv", "")), "--no-ranking"], p))
_add("train", "dangling symlink as the gaps table", lambda t, v: (
    ["train", str(p := _dangling(t / "gaps.csv")), "--no-ranking"], p))

# evaluate
_add("evaluate", "binary garbage predictions.parquet", lambda t, v: (
    ["evaluate", str(p := _garbage(t / "predictions.parquet"))], p))
_add("evaluate", "folder without predictions", lambda t, v: (
    ["evaluate", str(p := _tracks(t, v))], p))
_add("evaluate", "truncated predictions.parquet", lambda t, v: (
    ["evaluate", str(p := _truncated_copy(v["tracks"] / "pedestrians.parquet",
                                          t / "predictions.parquet"))], p))


def _truncated_copy(src: Path, dst: Path) -> Path:
    data = src.read_bytes()
    dst.write_bytes(data[: len(data) // 2])
    return dst


# compare
_add("compare", "binary garbage reference", lambda t, v: (
    ["compare", str(v["features"]), "--reference", str(p := _garbage(t / "ref.yaml")),
     "--bootstrap", "0"], p))
_add("compare", "crossings.parquet binary garbage in a unicode folder", lambda t, v: (
    ["compare", str(t / ODD_DIR), "--bootstrap", "0"],
    _garbage(t / ODD_DIR / "crossings.parquet")))
_add("compare", "crossings with an infinite gap", lambda t, v: (
    ["compare", str(f := _copy_dir(v["features"], t / "features")), "--bootstrap", "0"],
    _edit_table(f / "crossings.parquet", "accepted_gap_s", 0, float("inf"))))

# report
_add("report", "binary garbage result file", lambda t, v: (
    ["report", str(p := _garbage(t / "comparison.json"))], p))
_add("report", "folder without results", lambda t, v: (
    ["report", str(p := _text(t / "empty" / "notes.txt", "").parent)], p))  # a stray file
_add("report", "empty result file", lambda t, v: (
    ["report", str(p := _text(t / "trajectory_metrics.json", ""))], p))

# run
_add("run", "binary garbage pipeline", lambda t, v: (
    ["run", str(p := _garbage(t / "pipe.yaml"))], p))
_add("run", "pipeline is a folder", lambda t, v: (
    ["run", str(p := _folder(t / "pipe.yaml"))], p))
_add("run", "stage out escaping work", lambda t, v: (
    ["run", str(p := _text(t / "pipe.yaml",
                           f"work: {t / 'w'}\nstages:\n  a:\n    command: simulate --out "
                           "${out}\n    out: ${work}/../../escaped\n    outputs: [x]\n"))], p))
_add("run", "work is a file", lambda t, v: (
    ["run", str(p := _text(t / "pipe.yaml",
                           f"work: {_text(t / 'w', 'x')}\nstages:\n  a: {{command: version, "
                           "outputs: [o]}\n"))], p))

# simulate
_add("simulate", "binary garbage params", lambda t, v: (
    ["simulate", "-n", "1", "--params", str(p := _garbage(t / "params.json"))], p))
_add("simulate", "params is a folder", lambda t, v: (
    ["simulate", "-n", "1", "--params", str(p := _folder(t / "params.json"))], p))
_add("simulate", "params is a JSON list", lambda t, v: (
    ["simulate", "-n", "1", "--params", str(p := _text(t / "params.json", "[1, 2]"))], p))
_add("simulate", "params with an infinite value", lambda t, v: (
    ["simulate", "-n", "1", "--params", str(p := _params_with(t, "Infinity"))], p))
_add("simulate", "params with text for a number", lambda t, v: (
    ["simulate", "-n", "1", "--params", str(p := _params_with(t, '"fast"'))], p))


def _params_with(tmp: Path, value: str) -> Path:
    from pedcli.simulate.decision import load_params

    params = load_params(None)
    params["pedestrian"]["sidewalk_speed_mean_mps"] = "@@"
    return _text(tmp / "params.json", json.dumps(params).replace('"@@"', value))


# convert
_add("convert", "DUT folder is a file", lambda t, v: (
    ["convert", "dut", str(p := _garbage(t / "dut"))], p))
_add("convert", "incomplete DUT clip (binary garbage)", lambda t, v: (
    ["convert", "dut", str(t / "dut")],
    _garbage(t / "dut" / "intersection_01_traj_ped_filtered.csv").with_name(
        "intersection_01_traj_veh_filtered.csv")))
_add("convert", "DUT clip with a position of 1e300 m", lambda t, v: (
    ["convert", "dut", str(t / "dut")], _dut_clip_with(t / "dut", "x_est", "1e300")))


def _dut_clip_with(folder: Path, column: str, value: str) -> Path:
    """A synthetic DUT clip whose pedestrian file holds ``value`` in one ``column`` cell."""
    from tests.convert import synthetic

    ped = synthetic.write_clip(folder, "01")["ped"]
    lines = ped.read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[2].split(",")
    cells[header.index(column)] = value
    lines[2] = ",".join(cells)
    return _text(ped, "\n".join(lines) + "\n")


# train
_add("train", "gaps.csv of every byte value (the CSV parser's message ends in a line break)",
     lambda t, v: (["train", str(p := t / "gaps.csv"), "--no-ranking"],
                   _bytes(p, bytes(range(256)) * 10)))


def _bytes(path: Path, data: bytes) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path


# ---------------------------------------------------------------- round 3: tables that parse
# but say something no recording says (found by mutating the sample tracks: each of these
# ended in exit 0 with silently wrong numbers, or in an internal error)
def _edit_rows(path: Path, edit: Callable[[pa.Table], pa.Table]) -> Path:
    pq.write_table(edit(pq.read_table(path)), path)
    return path


def _set_cells(path: Path, column: str, rows: range | list[int], value: object) -> Path:
    df = pq.read_table(path).to_pandas()
    df.loc[list(rows), column] = value
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), path)
    return path


for _stage in ("features", "predict"):
    # counted twice: features found other crossings and gaps (exit 0)
    _tracks_case(_stage, "pedestrians.parquet with every sample twice", lambda t: _edit_rows(
        t / "pedestrians.parquet", lambda tab: pa.concat_tables([tab, tab])))
    _tracks_case(_stage, "vehicles.parquet with every sample twice", lambda t: _edit_rows(
        t / "vehicles.parquet", lambda tab: pa.concat_tables([tab, tab])))
    # predict: a session twice doubled its origins (exit 0); features refused it already
    _tracks_case(_stage, "sessions.parquet listing a session twice", lambda t: _edit_rows(
        t / "sessions.parquet", lambda tab: pa.concat_tables([tab, tab.slice(0, 1)])))
    # a road no data fits: features read it (exit 0), predict ended in an internal error
    _tracks_case(_stage, "sessions.parquet with a lane width of 1e300 m", lambda t: _set_cells(
        t / "sessions.parquet", "lane_width_m", [0], 1e300))
    _tracks_case(_stage, "sessions.parquet with a negative crosswalk width", lambda t: _set_cells(
        t / "sessions.parquet", "crosswalk_width_m", [0], -3.0))
    _tracks_case(_stage, "sessions.parquet with an infinite origin", lambda t: _set_cells(
        t / "sessions.parquet", "origin_x_m", [0], float("inf")))
    # predict read 0 lanes (exit 0); features refused it already
    _tracks_case(_stage, "sessions.parquet with 0 lanes", lambda t: _set_cells(
        t / "sessions.parquet", "lanes", [0], 0))
    # gaze kinds outside the log contract were counted as 'not a vehicle' (exit 0)
    _tracks_case(_stage, "gaze.parquet with an unknown target kind", lambda t: _set_cells(
        t / "gaze.parquet", "target_kind", range(0, 50), "alien"))
    # predict read only the sessions of sessions.parquet: the other rows vanished (exit 0)
    _tracks_case(_stage, "vehicles.parquet of a session sessions.parquet lacks",
                 lambda t: _set_cells(t / "vehicles.parquet", "session_id", range(0, 50),
                                      "ghost"))
    _tracks_case(_stage, "pedestrians.parquet of a session sessions.parquet lacks",
                 lambda t: _set_cells(t / "pedestrians.parquet", "session_id", range(0, 50),
                                      "ghost"))

# ingest: scenes that parse as JSON but overflowed (internal errors)
case("ingest", "impossible scene road.lanes=10**30")(_scene_change("road.lanes", 10**30))
case("ingest", "impossible scene road.lane_width_m=1e9")(_scene_change("road.lane_width_m", 1e9))
case("ingest", "impossible scene crosswalk.width_m=1e300")(
    _scene_change("crosswalk.width_m", 1e300))
_add("ingest", "scene.json nested 100000 lists deep", lambda t, v: (
    ["ingest", str(s := _csv_session(t, v))],
    _text(s / "scene.json", "[" * 100000 + "]" * 100000)))


# evaluate: predictions that parse but cannot be scored (before: a NaN future dropped its
# origin from every metric, 1e300 m made them infinite with NumPy warnings, an unknown origin
# state vanished from the by-state table; all exit 0); a params.json that is not JSON was
# read as "no history"
def _predictions(tmp: Path, edit: Callable[[dict[str, list[object]]], None] | None = None
                 ) -> Path:
    """A small valid predictions.parquet (2 origins x cv x 10 steps of 0.1 s), edited."""
    from pedcli.tables import PREDICTIONS

    rows: dict[str, list[object]] = {c: [] for c in PREDICTIONS.columns}
    for origin in (1.0, 2.0):
        for k in range(1, 11):
            for col, val in (("session_id", "s1"), ("pedestrian_id", "p1"), ("origin_s", origin),
                             ("model", "cv"), ("sample", 0), ("horizon_s", k / 10),
                             ("x_m", 0.1 * k), ("y_m", 1.0), ("state", "approach"),
                             ("origin_state", "approach"), ("true_x_m", 0.12 * k),
                             ("true_y_m", 1.0)):
                rows[col].append(val)
    if edit is not None:
        edit(rows)
    folder = tmp / "predictions"
    folder.mkdir(parents=True)
    pq.write_table(pa.Table.from_pydict(rows, schema=PREDICTIONS.schema),
                   folder / "predictions.parquet")
    return folder / "predictions.parquet"


def _cell(column: str, value: object) -> Callable[[dict[str, list[object]]], None]:
    def edit(rows: dict[str, list[object]]) -> None:
        rows[column][3] = value
    return edit


_add("evaluate", "predictions with a NaN position", lambda t, v: (
    ["evaluate", str(p := _predictions(t, _cell("x_m", float("nan"))))], p))
_add("evaluate", "predictions with a position of 1e300 m", lambda t, v: (
    ["evaluate", str(p := _predictions(t, _cell("y_m", 1e300)))], p))
_add("evaluate", "predictions with an infinite true position", lambda t, v: (
    ["evaluate", str(p := _predictions(t, _cell("true_x_m", float("inf"))))], p))
_add("evaluate", "predictions with an unknown origin state", lambda t, v: (
    ["evaluate", str(p := _predictions(t, lambda rows: rows["origin_state"].__setitem__(
        slice(None), ["dance"] * len(rows["origin_state"]))))], p))
_add("evaluate", "params.json beside the predictions is not JSON", lambda t, v: (
    ["evaluate", str(_predictions(t).parent)],
    _text(t / "predictions" / "params.json", "{oops")))

# compare: a features table with copies (counted twice in the CDFs, exit 0) or a walking speed
# of 1e300 m/s (only negative and infinite values were refused)
_add("compare", "crossings.parquet with every crossing twice", lambda t, v: (
    ["compare", str(f := _copy_dir(v["features"], t / "features")), "--bootstrap", "0"],
    _edit_rows(f / "crossings.parquet", lambda tab: pa.concat_tables([tab, tab]))))
_add("compare", "gaps.parquet with every gap twice", lambda t, v: (
    ["compare", str(f := _copy_dir(v["features"], t / "features")), "--bootstrap", "0"],
    _edit_rows(f / "gaps.parquet", lambda tab: pa.concat_tables([tab, tab]))))
_add("compare", "crossings with a walking speed of 1e300 m/s", lambda t, v: (
    ["compare", str(f := _copy_dir(v["features"], t / "features")), "--bootstrap", "0"],
    _edit_table(f / "crossings.parquet", "crossing_speed_mps", 0, 1e300)))

# report: a result file nested deeper than Python's JSON reader recurses (an internal
# RecursionError before)
_add("report", "result file nested 50000 lists deep", lambda t, v: (
    ["report", str(p := _text(t / "trajectory_metrics.json", "[" * 50000 + "]" * 50000))], p))

# ingest: a broken link where an optional stream's file belongs was read as "no gaze" /
# "no vehicles" (exit 0, the stream silently absent)
for _name in ("vehicles.csv", "gaze.csv"):
    _add("ingest", f"{_name} is a dangling symlink", lambda t, v, n=_name: (
        ["ingest", str(s := _csv_session(t, v))], _dangling_replacing(s / n)))


def _dangling_replacing(path: Path) -> Path:
    path.unlink()
    return _dangling(path)

# YAML nested 5000 lists deep: an internal RecursionError in every YAML reader but the
# pipeline's
_DEEP_YAML = "[" * 5000 + "]" * 5000
_add("ingest", "topic map nested 5000 lists deep", lambda t, v: (
    ["ingest", str(v["mcap"]), "--topics", str(p := _text(t / "map.yaml", _DEEP_YAML))], p))
_add("convert", "convert tracks spec nested 5000 lists deep", lambda t, v: (
    ["convert", "tracks", str(p := _text(t / "spec.yaml", _DEEP_YAML))], p))
_add("compare", "reference file nested 5000 lists deep", lambda t, v: (
    ["compare", str(v["features"]), "--reference", str(p := _text(t / "ref.yaml", _DEEP_YAML)),
     "--bootstrap", "0"], p))
_add("convert", "DUT --geometry file nested 5000 lists deep", lambda t, v: (
    ["convert", "dut", str(_dut_clip_with(t / "dut", "x_est", "5.0").parent), "--geometry",
     str(p := _text(t / "geometry.yaml", _DEEP_YAML))], p))

# report: a --simulated path that does not exist, or that holds none of the results read, was
# ignored: the simulated results were then presented as real ones (exit 0)
_add("report", "--simulated path that does not exist", lambda t, v: (
    ["report", str(v["features"]), "--simulated", str(p := t / "sim-typo")], p))
_add("report", "--simulated path outside the results", lambda t, v: (
    ["report", str(v["features"]), "--simulated", str(p := _copy_dir(v["features"],
                                                                      t / "sim"))], p))

# ---------------------------------------------------------------- round 4 (hostile.py found
# these; each ended in exit 0 with changed numbers, or exit 70, before)


def _flip_data_byte(path: Path) -> Path:
    """One byte of the first data page flipped (zstd and Parquet still decode it)."""
    raw = bytearray(path.read_bytes())
    raw[int(len(raw) * 0.02)] ^= 0xFF
    path.write_bytes(bytes(raw))
    return path


def _csv_cell(path: Path, column: str, value: str, row: int = 5) -> Path:
    lines = path.read_text().splitlines()
    k = lines[0].split(",").index(column)
    cells = lines[row].split(",")
    cells[k] = value
    lines[row] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    return path


def _ros2_map() -> str:
    from tests.ingest.ros2_bag import TOPIC_MAP
    return TOPIC_MAP


for _stage in ("features", "predict"):
    _tracks_case(_stage, "a byte flipped in a pedestrians.parquet data page",
                 lambda t: _flip_data_byte(t / "pedestrians.parquet"))
_add("ingest", "NUL byte inside pedestrian.csv", lambda t, v: (
    ["ingest", str(s := _csv_session(t, v))],
    _bytes(s / "pedestrian.csv", (v["csv_session"] / "pedestrian.csv").read_bytes()
           .replace(b"p01", b"p\x0001", 3))))
_add("ingest", "gaze confidence of inf (a share in [0, 1])", lambda t, v: (
    ["ingest", str(s := _csv_session(t, v))], _csv_cell(s / "gaze.csv", "confidence", "inf")))
_add("ingest", "vehicle lane of inf (was read as no lane)", lambda t, v: (
    ["ingest", str(s := _csv_session(t, v))], _csv_cell(s / "vehicles.csv", "lane", "inf")))
_add("ingest", "ROS 2 bag of one byte (was struct.error, exit 70)", lambda t, v: (
    ["ingest", str(p := _bytes(t / "bag.mcap", b"\x89")), "--topics",
     str(_text(t / "map.yaml", _ros2_map()))], p))
_add("evaluate", "predictions column named twice (was KeyError, exit 70)", lambda t, v: (
    ["evaluate", str(p := _predictions(t, None))],
    _edit_rows(p, lambda tab: tab.append_column("model", tab.column("model")))))
_add("evaluate", "null session_id in predictions (NumPy warnings before the error)",
     lambda t, v: (["evaluate", str(p := _predictions(t, None))],
                   _set_cells(p, "session_id", [3], None)))
_add("compare", "gaps.parquet with an infinite vehicle distance (was 'no vehicle')", lambda t, v: (
    ["compare", str(f := _copy_dir(v["features"], t / "features")), "--bootstrap", "0"],
    _edit_table(f / "gaps.parquet", "av_distance_m", 0, float("inf"))))
_add("convert", "DUT pedestrian id of 1e308 (overflowed int64 with a NumPy warning)",
     lambda t, v: (["convert", "dut", str((p := _dut_clip_with(t / "dut", "id", "1e308")).parent)],
                   p))
_add("report", "a folder named trajectory_metrics.json (its section vanished)", lambda t, v: (
    ["report", str(r := t / "results")],
    _folder(r / "evaluation" / "trajectory_metrics.json")))
