"""Round 9 of the reliability work: what the round-9 hostile inputs found (gap models of
other versions or damaged, a stage failing inside ``pedcli run``, duplicated models, stale
and simultaneous staging folders, inputs replaced while a stage reads them), each fixed and
pinned here (docs/reliability.md, round 9)."""

from __future__ import annotations

import fcntl
import os
import shutil
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

from pedcli.errors import ModelError, ParameterError, PedcliWarning
from pedcli.gapmodel.bundle import load_bundle
from pedcli.io.atomic import atomic_outputs, remove_stale_staging
from pedcli.io.files import check_unchanged, fingerprint
from pedcli.io.outdir import STARTED
from tests.reliability import hostile9
from tests.reliability.conftest import REPO, call

MODEL = REPO / "pedcli" / "data" / "default_gap_model.skops"
MODEL9 = hostile9.model9()


def _model(tmp_path: Path, mutation: str) -> Path:
    p = tmp_path / "gap_model.skops"
    shutil.copy(MODEL, p)
    MODEL9[mutation][1](p)
    return p


# every refusal of the loader names the file and says what is wrong, in one line
REFUSED = {
    "pedcli_version a number": "pedcli_version is not text",
    "library_versions a list": "library_versions is not a mapping",
    "a classifier of text classes yes/no": "classes are ['no', 'yes']",
    "a classifier of three classes": "classes are [0, 1, 2]",
    "NaN coefficients": "probabilities that are NaN",
    "an array member of another shape": "fails on rows like its training rows",
    "an array member all NaN": "probabilities that are NaN",
    "decision_threshold true": "decision_threshold is not a finite number: True",
    "t_cross_rate_per_s 0": "t_cross_rate_per_s is 0.0; expected a rate",
    "t_cross_rate_per_s negative": "t_cross_rate_per_s is -2.0",
    "t_cross_loc_s 1e300": "t_cross_loc_s is 1e+300; expected a delay in [0, 600] s",
    "v_start_sd_mps negative": "v_start_sd_mps is -1.0",
    "v_start_mean_mps 1e300": "v_start_mean_mps is 1e+300; expected a speed",
    "training_summary text": "training_summary is not a mapping",
    "protocol text": "protocol is not a mapping",
    "schema.json padded to 256 MB (deflated: a zip bomb)": "refusing to decompress it",
}


@pytest.mark.parametrize("mutation", sorted(REFUSED))
def test_a_gap_model_pedcli_cannot_use_is_refused_naming_the_file(
        tmp_path: Path, mutation: str) -> None:
    """On main 7e583ad each of these loaded: predict ran on with a three-class model, NaN
    coefficients (every probability NaN), a negative crossing-delay rate or speed spread
    (sampled futures from a distribution that does not exist), a threshold ``true``; a
    model of text classes was refused without naming the file; an array member of another
    shape ended in an internal error (exit 70); a 256 MB schema.json was decompressed."""
    p = _model(tmp_path, mutation)
    with pytest.raises(ModelError) as info:
        load_bundle(p)
    message = str(info.value)
    assert message.startswith(str(p)) and REFUSED[mutation] in message, message
    assert "\n" not in message


@pytest.mark.parametrize("mutation", ["library_versions naming scikit-learn 0.24.2",
                                      "every estimator pickled by scikit-learn 1.0.2",
                                      "every estimator's scikit-learn version removed"])
def test_a_gap_model_of_another_scikit_learn_is_one_warning_naming_it(
        tmp_path: Path, mutation: str) -> None:
    """scikit-learn's own warning was printed as several stray lines per estimator (or not
    at all when only the bundle's library_versions told); now one PedcliWarning naming the
    file and both versions, and the model is used."""
    import sklearn

    p = _model(tmp_path, mutation)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        bundle = load_bundle(p)
    assert bundle.pipeline is not None
    ours = [w for w in caught if issubclass(w.category, PedcliWarning)]
    assert len(caught) == 1 and len(ours) == 1, [str(w.message) for w in caught]
    text = str(ours[0].message)
    assert str(p) in text and f"this is {sklearn.__version__}" in text


@pytest.mark.parametrize("mutation", ["pedcli_version this pedcli's, written anew (same format)",
                                      "library_versions missing", "members deflated (same)",
                                      "a logistic regression in place of the SVM"])
def test_a_gap_model_that_differs_harmlessly_still_loads(tmp_path: Path, mutation: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert load_bundle(_model(tmp_path, mutation)).feature_names


def test_the_shipped_model_loads_without_a_word() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert len(load_bundle(MODEL).feature_names) == 7


def test_a_stage_failing_inside_run_is_one_line(tmp_path: Path) -> None:
    """A stage's own error line was streamed, then the run's (which repeats it): two lines.
    Now only the run's, naming the pipeline, the stage and the damaged file."""
    session = tmp_path / "session"
    shutil.copytree(REPO / "sample_logs" / "csv" / "p01-normal", session)
    (session / "pedestrian.csv").write_text("")
    (tmp_path / "p.yaml").write_text(
        "work: w\nstages:\n  ingest:\n    command: ingest ${logs} --out ${out}\n"
        "    out: ${work}/tracks\n    deps: ['${logs}']\n"
        f"vars:\n  logs: {session}\n")
    done = subprocess.run([sys.executable, "-m", "pedcli", "run", "p.yaml"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": str(REPO)})
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert lines[0].startswith("pedcli: error: ") and "p.yaml" in lines[0]
    assert "stage 'ingest' failed" in lines[0] and "pedestrian.csv: empty file" in lines[0]


@pytest.mark.parametrize("models, what", [("hybrid,hybrid", "hybrid given more than once"),
                                          ("hybrid,cv,hybrid", "hybrid given more than once"),
                                          ("cv,,cv", "an empty name between commas")])
def test_predict_refuses_a_model_named_twice(valid: dict[str, Path], tmp_path: Path,
                                             models: str, what: str,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    """``--models hybrid,hybrid`` was taken as ``hybrid`` (the duplicate dropped, cv left
    out without a word)."""
    done = call(["predict", str(valid["tracks"]), "--models", models, "--out",
                 str(tmp_path / "out")], capsys)
    lines = done.err.strip().splitlines()
    assert done.code == 2 and len(lines) == 1 and what in lines[0], done.err
    assert not (tmp_path / "out").exists()


def test_a_dead_runs_staging_folder_is_removed_though_its_pid_came_back(tmp_path: Path) -> None:
    """A SIGKILLed run's staging folder whose pid now belongs to a live process (pid 1, a
    reused pid) was never removed: only dead pids were. Unlocked and untouched for a minute
    on a file system with locks, it is a dead run's."""
    out = tmp_path / "out"
    stale = tmp_path / ".out.1.abcd1234.partial"
    stale.mkdir()
    (stale / "gaps.parquet").write_bytes(b"half")
    fresh = tmp_path / f".out.{os.getppid()}.efgh5678.partial"  # a live run's, just made
    fresh.mkdir()
    hour_ago = time.time() - 3600
    os.utime(stale, (hour_ago, hour_ago))
    assert remove_stale_staging(out) == [stale]
    assert fresh.exists()


def _other_run(tmp_path: Path, started: int | None) -> int:
    """Another run's staging folder of ``out``, locked (held by the returned fd)."""
    other = tmp_path / ".out.1.zzzz9999.partial"
    other.mkdir()
    if started is not None:
        (other / STARTED).write_text(str(started))
    fd = os.open(other, os.O_RDONLY)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    return fd


def test_of_two_runs_started_together_the_later_gives_way_and_the_earlier_goes_on(
        tmp_path: Path) -> None:
    """Two runs that made their staging folders within the same moment both saw the other's
    lock and both were refused. Now only the one that started second is."""
    out = tmp_path / "out"
    fd = _other_run(tmp_path, time.time_ns() + 10**12)  # started after this run
    try:
        with atomic_outputs(out, "features") as stage:
            (stage / "a.txt").write_text("mine\n")
        assert (out / "a.txt").read_text() == "mine\n"
        assert not (out / STARTED).exists()
    finally:
        os.close(fd)


@pytest.mark.parametrize("started", [0, None])
def test_a_run_that_started_first_or_an_older_pedcli_keeps_the_folder(
        tmp_path: Path, started: int | None) -> None:
    out = tmp_path / "out"
    fd = _other_run(tmp_path, started)
    try:
        with pytest.raises(ParameterError, match="is being written by another pedcli run"), \
                atomic_outputs(out, "features") as stage:
            (stage / "a.txt").write_text("mine\n")
        assert not out.exists()
    finally:
        os.close(fd)


def test_a_file_replaced_after_it_was_read_is_refused(tmp_path: Path) -> None:
    p = tmp_path / "t.parquet"
    p.write_bytes(b"first")
    read = fingerprint([p])
    check_unchanged(read)
    (tmp_path / "new").write_bytes(b"second version")
    os.replace(tmp_path / "new", p)
    with pytest.raises(Exception, match="changed while this run read it"):
        check_unchanged(read)


@pytest.mark.parametrize("command", ["features", "evaluate", "compare", "train-parquet",
                                     "train-csv"])
def test_an_input_replaced_while_the_stage_reads_it_is_refused(
        command: str, tmp_path: Path, tmp_path_factory: pytest.TempPathFactory) -> None:
    """The features, evaluate and compare outputs held one version's data and the other's
    SHA-256 when the input was renamed over (or rewritten in place) after its first open
    (measured: the round-9 cases on main 7e583ad); train's too until session 13 (it hashed
    the gaps table apart from reading it: round 9's open case, on main 7c95e2f)."""
    from tests.reliability import hostile

    inputs = _hostile_inputs(tmp_path_factory)
    target = hostile9.REPLACED[command]
    case = hostile.Case(command, target, "replaced by a shorter version at its second open "
                        "(renamed over)", "replaced")
    root = tmp_path / "case"
    root.mkdir()
    hostile.prepare(inputs, root, command)
    valid = hostile.run(root, command, root / "out")
    shutil.rmtree(root)
    root.mkdir()
    hostile.prepare(inputs, root, command)
    category, problems, outcome = hostile.check_case(inputs, root, case, valid)
    assert not problems, (problems, outcome.err_lines)
    assert category == "refused" and "changed while this run read it" in outcome.err_lines[0]


_INPUTS: list[Path] = []


def _hostile_inputs(factory: pytest.TempPathFactory) -> Path:
    if not _INPUTS:
        from tests.reliability import hostile

        root = factory.mktemp("hostile9-base")
        hostile.base(root)
        _INPUTS.append(root)
    return _INPUTS[0]


def test_a_file_name_with_a_line_break_is_shown_escaped_on_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A folder named ``a<newline>b``: the error line showed a space for the line break (one
    line, but not the name); now ``a\\nb``, as the shell would write it."""
    folder = tmp_path / "a\nb"
    folder.mkdir()
    done = call(["features", str(folder), "--out", str(tmp_path / "out")], capsys)
    lines = done.err.strip().splitlines()
    assert done.code == 2 and len(lines) == 1, done.err
    assert f"{tmp_path}/a\\nb: no pedestrians.parquet here" in lines[0]


def test_report_refuses_a_results_folder_it_cannot_read(
        tmp_path: Path, tmp_path_factory: pytest.TempPathFactory,
        capsys: pytest.CaptureFixture[str]) -> None:
    """An unreadable sub-folder of the results (mode 000; the tests run as root, so the
    capabilities that ignore file modes are dropped for the run) was skipped by os.walk
    without a word: on main 7e583ad report wrote a report without trajectory metrics,
    exit 0. Now one line naming the folder, exit 2, nothing written."""
    results = tmp_path / "results"
    shutil.copytree(_hostile_inputs(tmp_path_factory) / "results", results)
    (results / "evaluation").chmod(0)
    try:
        with hostile9.permissions_apply():
            done = call(["report", str(results), "--out", str(tmp_path / "out")], capsys)
    finally:
        (results / "evaluation").chmod(0o755)
    lines = done.err.strip().splitlines()
    assert done.code == 2 and len(lines) == 1, done.err
    assert f"{results / 'evaluation'}: cannot read this folder" in lines[0]
    assert not (tmp_path / "out").exists()


def test_an_error_quoting_a_16_mb_line_is_one_short_line(
        tmp_path: Path, tmp_path_factory: pytest.TempPathFactory,
        capsys: pytest.CaptureFixture[str]) -> None:
    """A DUT vehicle CSV whose line breaks were lost (one 16 MB line): the message quoted the
    whole header, and the CLI's one-line regular expression (``\\s*`` around the breaks) ran
    for minutes over its 16 MB of trailing spaces (no answer in 60 s on main 7e583ad). Now
    the found columns are cut and the line is made in linear time, cut at MAX_LINE."""
    from pedcli.cli import MAX_LINE

    dut = tmp_path / "dut"
    shutil.copytree(_hostile_inputs(tmp_path_factory) / "dut", dut)
    veh = next(dut.glob("*_traj_veh_filtered.csv"))
    hostile9.long_line9("csv")["a 16 MB line (the file without line breaks)"][1](veh)
    done = call(["convert", "dut", str(dut), "--out", str(tmp_path / "out")], capsys)
    lines = done.err.strip().splitlines()
    assert done.code == 2 and len(lines) == 1, done.err[:500]
    assert f"{veh}: missing column(s)" in lines[0] and len(lines[0]) < MAX_LINE + 100
