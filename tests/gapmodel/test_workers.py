"""`pedcli train --workers 2` (worker processes and the side process that renders the figure
and writes the model file) gives the bytes of `--workers 1`; each part's refits start as soon
as its own tuning is done."""

from __future__ import annotations

import time
from pathlib import Path

from pedcli.gapmodel.tasks import tuned_in_turn
from pedcli.parallel import TaskPool
from tests.helpers import run_cli

OUTPUTS = ["classifier_metrics.json", "classifier_metrics.csv", "classifier_metrics.md",
           "feature_ranking.json", "feature_ranking.csv", "reliability_diagram.png",
           "gap_model.skops", "params.json"]


def test_cli_with_workers_writes_the_bytes_of_one_worker(gaps_csv: Path, tmp_path: Path,
                                                         capsys) -> None:
    args = ["train", gaps_csv, "--repeats", "2", "--models", "svm,logreg,cpd,gb", "--quiet"]
    assert run_cli(capsys, *args, "--out", tmp_path / "one").code == 0
    assert run_cli(capsys, *args, "--out", tmp_path / "two", "--workers", "2").code == 0
    for name in OUTPUTS:
        assert (tmp_path / "one" / name).read_bytes() == (tmp_path / "two" / name).read_bytes(), \
            name


def test_bad_input_with_workers_is_one_line_and_writes_nothing(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "gaps.csv"
    bad.write_text("a,b\n1,2\n")
    res = run_cli(capsys, "train", bad, "--out", tmp_path / "m", "--workers", "2")
    assert res.code == 2
    assert len(res.err.strip().splitlines()) == 1 and str(bad) in res.err
    assert not (tmp_path / "m").exists()


def _sleep(s: float) -> float:
    time.sleep(s)
    return s


def test_a_part_is_ready_when_its_last_tuning_task_is() -> None:
    with TaskPool(workers=2) as pool:
        futures = {0: [pool.submit(_sleep, 0.3), pool.submit(_sleep, 0.0)],
                   1: [pool.submit(_sleep, 0.0)], 2: [pool.submit(_sleep, 0.1)]}
        seen = []
        for k in tuned_in_turn(pool, futures):
            assert all(f.done() for f in futures[k])
            seen.append(k)
    assert sorted(seen) == [0, 1, 2]
    with TaskPool() as pool:  # in-process: every task ran at submission, parts in order
        futures = {k: [pool.submit(_sleep, 0.0)] for k in (2, 0)}
        assert list(tuned_in_turn(pool, futures)) == [2, 0]
