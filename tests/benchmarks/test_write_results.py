"""docs/write_results.py: docs/results.md is generated from the stored result files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.benchmarks.scripts import REPO, load_script


def _module():  # type: ignore[no-untyped-def]
    return load_script("docs/write_results.py")


def test_sections_render_the_stored_figures(tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    mod = _module()
    monkeypatch.setattr(mod, "STORE", tmp_path)
    (tmp_path / "vr_random.json").write_text(json.dumps({
        "protocol": {"description": "random 80/20, 10 seeds", "n_rows": 939, "n_accepted": 180,
                     "n_participants": 10},
        "models": {"svm": {"f1": 0.6812, "f1_sd": 0.051, "accuracy": 0.88}}}))
    page = mod.render()
    assert "| svm | 0.880 | – | – | 0.681 ± 0.05 |" in page
    assert "939 gaps, 180 accepted, 10 participants" in page
    # a run not made is said to be missing, never filled in
    assert page.count("Not produced") == len(mod.RUNS) - 1


def test_shipped_page_is_current() -> None:
    assert (REPO / "docs" / "results.md").read_text(encoding="utf-8") == _module().render(), \
        "docs/results.md is stale: run python docs/write_results.py"


def test_readme_table_iii_block_is_current() -> None:
    mod = _module()
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    assert mod.readme_block() in readme, \
        "README.md's Table III block is stale: run python docs/write_results.py"


def test_glance_lists_real_runs_only_with_both_wait_columns(tmp_path: Path,
                                                            monkeypatch: pytest.MonkeyPatch
                                                            ) -> None:
    mod = _module()
    monkeypatch.setattr(mod, "STORE", tmp_path)
    assert mod.glance()[0].startswith("Not produced")
    for name, f1 in (("vr_random.json", 0.61), ("vr_crossing_causal.json", 0.52),
                     ("sim_random.json", 0.99)):
        (tmp_path / name).write_text(json.dumps({
            "protocol": {"description": name, "rule": "decision value >= t"},
            "models": {"svm": {"f1": f1, "f1_sd": 0.04}}}))
    table = "\n".join(mod.glance())
    assert "| released | vr_random.json | 0.610 ± 0.04 |" in table
    assert "| causal | vr_crossing_causal.json | 0.520 ± 0.04 |" in table
    assert "0.990" not in table  # the simulated study is not in the real-data table
    assert "SVM rule: decision value >= t" in table


def test_every_run_is_an_output_of_the_main_job(tmp_path: Path) -> None:
    """docs/results.md reads only files the README's main job writes, and its report is given
    the real-data folders before the simulated ones."""
    from pedcli.pipeline.spec import load_pipeline

    (tmp_path / "gaps.csv").write_text("x\n")  # stand-ins for ../shared/data
    (tmp_path / "dut").mkdir()
    (tmp_path / "dut" / "clip.csv").write_text("x\n")
    p = load_pipeline(REPO / "pipelines" / "paper.yaml", overrides=["vavi=gaps.csv", "dut=dut"],
                      root=tmp_path)
    outputs = {o.relative_to(tmp_path).as_posix() for s in p.stages.values() for o in s.outputs}
    for run in _module().RUNS:
        assert run.source in outputs, run.source
    argv = p.stages["report"].argv
    folders = [a for a in argv if any(k in a for k in ("/vr/", "/dut/", "/sim/"))]
    first_sim = min(i for i, a in enumerate(folders) if "/sim/" in a)
    assert all("/sim/" not in a for a in folders[:first_sim])
    assert "/vr/" in folders[0] and any("/dut/" in a for a in folders[:first_sim])
