"""`pedcli report`: every table and figure, paper values beside, missing pieces said, nothing
invented, self-contained HTML, deterministic bytes."""

from __future__ import annotations

import io
import json
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pytest

from pedcli.errors import InputError, SchemaError
from pedcli.report import build_report


def _png(path: Path, label: str) -> None:
    fig, ax = plt.subplots(figsize=(2, 1.5))
    ax.plot([0, 1], [0, 1], label=label)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    plt.close(fig)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(buf.getvalue())


def _json(path: Path, obj: object) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj))


def _comparison() -> dict[str, object]:
    """A comparison.json following its schema, with the values the report must show."""
    curve = {"gap_s": [0.0, 10.0], "p_accept": [0.01, 0.99]}
    return {
        "kl_divergence": {"brewer2006": 0.2345, "yannis2013-digitised": 0.1919},
        "kl_divergence_ci95": {}, "ks": {"brewer2006": 0.1112},
        "ks_ci95": {"brewer2006": [0.05, 0.2]}, "ks_pvalue": {}, "ks_note": "",
        "wasserstein_s": {"brewer2006": 0.4321}, "wasserstein_s_ci95": {},
        "wasserstein_note": "",
        "walking_speed_mps": {"sidewalk": 1.5111, "crossing": 1.6999, "sidewalk_sd": 0.1222,
                              "crossing_sd": 0.1333, "n_crossings": 18, "n_participants": 1},
        "walking_speed_ci95": {"sidewalk": None, "crossing": None},
        "walking_speed_test": {"ttest_rel": None, "wilcoxon": None, "data_origin": "simulated",
                               "label": "built in"},
        "walking_speed_by_condition": {}, "walking_speed_counts": {},
        "walking_speed_definition": "", "walking_speed_reference_note": {},
        "walking_speed_references": {},
        "references": [{"name": "brewer2006", "kind": "acceptance_curve",
                        "citation": "Brewer et al. 2006, TRR 1982", "file": "brewer2006.yaml",
                        "sha256": "0" * 64}],
        "paper_kl": {"value_nats": 0.17, "against": "Yannis et al. (2013)",
                     "beside": {"yannis2013-digitised": 0.1919}, "what_differs": ["bins"],
                     "note": None},
        "acceptance_curve": {"study": {"p50_gap_s": 4.4321, "p50_gap_s_ci95": [4.1, 4.8],
                                       "curve": curve},
                             "brewer2006": {"p50_gap_s": 6.5885, "max_abs_dp": 0.6543,
                                            "curve": curve}},
        "acceptance_curve_protocol": "",
        "binning": {"edges_s": [0, 1, 2], "bin_width_s": 1.0, "max_gap_s": 2.0, "n_bins": 2,
                    "smoothing": "add 1e-6", "direction": "KL(P||Q)"},
        "bootstrap": {"replicates": 0, "seed": 0, "unit": "participant"},
        "data_origin": "simulated", "hdv_study": None, "inputs": {}, "kl_direction": "",
        "gap_sample": {"n_crossings": 18, "n_used": 17, "excluded_vehicle_stopped": 1},
        "parameters": {}, "protocol": "", "versions": {},
    }


def _ingest_report(session_ids: list[str], truth: int = 0) -> dict[str, object]:
    """An ingest_report.json following its schema: 414 pedestrian samples per session kept,
    ``truth`` simulator truth gaps (0: recorded data)."""
    def counts(n: int) -> dict[str, int]:
        return {"pedestrians": 414 * n, "vehicles": 50 * n, "gaze": 0, "truth_gaps": truth * n}

    def streams(n: int) -> dict[str, object]:
        return {k: {"read": v, "kept": v, "rejected": 0, "repaired": {"duplicates_removed": 0}}
                for k, v in counts(n).items()}
    sessions = [{"session_id": s, "participant_id": "p01", "condition": "normal",
                 "source_path": f"logs/{s}", "source_format": "csv", "reader": {"mode": "csv"},
                 "streams": streams(1), "repaired_records": 4, "rejected_records": 0,
                 "ignored": {}, "warnings": []} for s in session_ids]
    return {"stage": "ingest", "pedcli_version": "0.1.0", "versions": {},
            "parameters": {"inputs": ["logs"], "strict": False}, "frame": "crosswalk",
            "session_count": len(sessions), "sessions": sessions,
            "totals": {k: {"read": v, "kept": v, "duplicates_removed": 0}
                       for k, v in counts(len(sessions)).items()},
            "repaired_records": 4 * len(sessions), "rejected_records": 0,
            "warnings": ["logs/x: 4 duplicates removed"]}


@pytest.fixture
def results(tmp_path: Path) -> Path:
    w = tmp_path / "w"
    _json(w / "tracks/ingest_report.json", _ingest_report(["p01-normal", "p01-aggressive"]))
    _json(w / "tracks/params.json", {"command": "ingest", "inputs": ["sample_logs"]})
    _json(w / "features/features_report.json", {
        "protocol": {"evaluated": "in wait"}, "sessions_without_gaze": [], "truth_check": None,
        "sessions": [{"session_id": "p01-normal", "participant_id": "p01",
                      "condition": "normal", "pedestrians": 1, "pedestrian_samples": 900,
                      "crossings": 4, "gaps_evaluated": 123, "gaps_accepted": 4,
                      "gaze_missing": False}],
        "totals": {"pedestrians": 1, "pedestrian_samples": 900, "crossings": 4,
                   "gaps_evaluated": 123, "gaps_accepted": 4}})
    _json(w / "model/classifier_metrics.json", {
        "protocol": {"description": "random 80/20", "split": "random", "test_size": 0.2,
                     "seed": 7, "repeats": 5},
        "models": {
            "svm": {"accuracy": 0.8123, "accuracy_sd": 0.0211, "precision": 0.6111,
                    "recall": 0.5222, "f1": 0.5633, "brier": 0.1234, "roc_auc": 0.8765,
                    "n_test": 40},
            "logreg": {"accuracy": 0.7011, "precision": 0.6011, "recall": 0.4011,
                       "f1": 0.4811, "f1_sd": 0.0311, "brier": 0.2, "roc_auc": 0.7,
                       "n_test": 40},
            "cpd": {"accuracy": 0.6511, "precision": 0.5511, "recall": 0.3511, "f1": 0.4311,
                    "brier": 0.25, "roc_auc": 0.66, "n_test": 40}}})
    _json(w / "model/feature_ranking.json", {"protocol": {"split": "random"}, "features": [
        {"rank": 1, "feature": "av_distance_m", "f1": 0.4411, "delta_f1": -0.1222,
         "permutation_importance": 0.0912},
        {"rank": 2, "feature": "gaze_ratio", "f1": 0.5511, "delta_f1": -0.0122,
         "permutation_importance": 0.0012}]})
    _png(w / "model/reliability_diagram.png", "reli")
    _json(w / "model/params.json", {"command": "train", "seed": 7})
    _json(w / "evaluation/trajectory_metrics.json", {
        "protocol": {"dt_s": 0.1, "horizons_s": [1, 2], "n_origins": 999, "history_s": 1.0},
        "rows": [{"model": m, "horizon_s": h, "ade_m": 0.1 * h + (0.05 if m == "cv" else 0),
                  "fde_m": 0.2 * h, "rmse_m": 0.15 * h, "min_ade_m": 0.09 * h,
                  "min_fde_m": 0.18 * h, "n": 999} for m in ("hybrid", "cv") for h in (1, 2)]})
    _json(w / "evaluation/trajectory_metrics_by_state.json", {
        "protocol": {"dt_s": 0.1}, "rows": [{"origin_state": "wait", "model": "hybrid",
                                             "horizon_s": 1, "ade_m": 0.3131, "n": 12}]})
    for name in ("error_vs_horizon.png", "error_by_state.png"):
        _png(w / "evaluation" / name, name)
    _json(w / "comparison/comparison.json", _comparison())
    for name in ("gap_cdf.png", "acceptance_curve.png", "walking_speed.png"):
        _png(w / "comparison" / name, name)
    return w


def test_every_table_and_figure_with_paper_values(results: Path, tmp_path: Path) -> None:
    out = tmp_path / "report"
    summary = build_report([results], out)
    md = (out / "report.md").read_text()
    page = (out / "report.html").read_text()
    assert summary.n_figures == 6 and summary.n_inputs == 15
    assert summary.missing == []
    for title in ("Table III", "Table IV", "Reliability diagram", "Fig. 6",
                  "Trajectory errors by horizon", "by the discrete state", "Fig. 5a",
                  "Fig. 5b", "Walking speed", "KL divergence", "Provenance"):
        assert title in md and title in page
    # ours, as in the files
    for ours in ("0.812 ± 0.021", "0.563", "0.481 ± 0.031", "0.441", "0.313", "0.234",
                 "0.111 [0.050, 0.200]", "1.511", "1.700", "0.192", "999", "4.432",
                 "0.654"):
        assert ours in md, ours
    # the paper's, beside
    for published in ("0.880", "0.740", "0.600", "0.560", "0.630", "0.750", "0.170", "1.520",
                      "1.680", "1.480", "1.580"):
        assert published in md, published
    # protocols next to the metrics
    assert "split: random" in md and "dt_s: 0.1;" in md and "KL(P||Q)" in md
    # the features report: one row per session, then the totals
    assert "| p01-normal | normal | 1 | 900 | 4 | 123 | – | 4 | no |" in md
    assert "| total |  | 1 | 900 | 4 | 123 | – | 4 | 0 |" in md
    assert "1 session(s), recorded data" in md
    # figures: files beside the Markdown, embedded in the HTML
    links = re.findall(r"!\[[^]]*\]\(([^)]+)\)", md)
    assert len(links) == 6 and all((out / link).is_file() for link in links)
    assert page.count('src="data:image/png;base64,') == 6
    assert "http://" not in page and "https://" not in page
    assert re.findall(r'src="(?!data:)', page) == []
    # hashes of the inputs
    from pedcli.provenance import file_sha256
    assert file_sha256(results / "model/classifier_metrics.json") in md


def test_deterministic_bytes(results: Path, tmp_path: Path) -> None:
    build_report([results], tmp_path / "a")
    build_report([results], tmp_path / "b")
    for name in ("report.md", "report.html"):
        a = (tmp_path / "a" / name).read_bytes()
        b = (tmp_path / "b" / name).read_bytes()
        assert a == b


def test_missing_pieces_are_said_and_no_numbers_invented(results: Path, tmp_path: Path) -> None:
    out = tmp_path / "r"
    summary = build_report([results / "tracks"], out)
    md = (out / "report.md").read_text()
    assert len(summary.missing) >= 8
    for piece in ("Table III: not produced", "Table IV: not produced", "Fig. 6: not produced",
                  "Fig. 5a: not produced", "Fig. 5b: not produced",
                  "Reliability diagram: not produced", "Comparison with HDV references: "
                  "not produced"):
        assert piece in md, piece
    # no classifier results: no Table III rows, so none of the paper's numbers either
    for published in ("0.880", "0.740", "1.520"):
        assert published not in md


def test_the_report_folder_itself_is_not_read_back(results: Path, tmp_path: Path) -> None:
    build_report([results], results / "report")
    summary = build_report([results], results / "report")
    assert summary.n_inputs == 15
    # nor is an earlier report elsewhere in the folder (its params.json is no stage's)
    summary = build_report([results], tmp_path / "elsewhere")
    assert summary.n_inputs == 15
    assert "Parameters of report" not in (tmp_path / "elsewhere" / "report.md").read_text()


def test_bad_inputs(results: Path, tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no such results"):
        build_report([tmp_path / "none"], tmp_path / "o")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no pedcli result files"):
        build_report([tmp_path / "empty"], tmp_path / "o")
    (results / "model/classifier_metrics.json").write_text("{broken")
    with pytest.raises(InputError, match=r"classifier_metrics\.json: not a readable JSON"):
        build_report([results], tmp_path / "o")
    assert not (tmp_path / "o").exists()  # nothing half-written
    (results / "model/classifier_metrics.json").write_text("{}")
    with pytest.raises(SchemaError, match=r"classifier_metrics\.json: the top level: 'protocol' "
                                          "is a required property"):
        build_report([results], tmp_path / "o")
    (results / "model/classifier_metrics.json").unlink()
    doc = _comparison()
    del doc["ks"]  # a key the report reads, not guessed at: the file is refused by name
    _json(results / "comparison/comparison.json", doc)
    with pytest.raises(InputError, match=r"comparison\.json: not a comparison result .*'ks'"):
        build_report([results], tmp_path / "o")
    _json(results / "comparison/comparison.json", _comparison())
    (results / "comparison/gap_cdf.png").write_text("not a png")
    with pytest.raises(InputError, match=r"gap_cdf\.png: not a PNG"):
        build_report([results], tmp_path / "o")


def test_cli_report(results: Path, tmp_path: Path, cli) -> None:
    res = cli("report", results / "model", results / "evaluation", "--out", tmp_path / "r")
    assert res.code == 0, res.err
    assert "report.html" in res.out and (tmp_path / "r" / "report.html").exists()
    res = cli("report", tmp_path / "nope", "--out", tmp_path / "r2")
    assert res.code == 2
    assert res.err.strip().splitlines() == [
        f"pedcli: error: {tmp_path / 'nope'}: no such results file or folder"]


def test_real_world_section_from_the_dut_breakdown(results: Path, tmp_path: Path) -> None:
    from pedcli.convert.dut_analysis import goal_check, model_comparison

    rows = [{"model": m, "horizon_s": h, "ade_m": a, "fde_m": 2 * a, "rmse_m": 1.5 * a, "n": 9}
            for m, hs in (("cv", (0.31, 0.52, 0.74)), ("hybrid", (0.30, 0.51, 0.7712)))
            for h, a in zip((3.0, 4.0, 5.0), hs, strict=True)]
    by_h = model_comparison(rows)
    _json(results / "breakdown/dut_breakdown.json", {
        "protocol": {"horizon_s": 5.0}, "by_transition": [],
        "by_horizon": by_h, "goal": goal_check(by_h),
        "evaluation_protocol": {"dt_s": 0.1, "n_origins": 9, "scoring": "sample 0"},
        "by_state": model_comparison([{**r, "origin_state": "approach"} for r in rows],
                                     ("origin_state",)),
        "gap_model": {"gap_evaluations": 17, "accepted_futures": 3},
        "observed": {"pedestrians": 41, "crossings": 12, "crosswalk_cars": 2}})
    out = tmp_path / "report"
    build_report([results], out)
    md = (out / "report.md").read_text()
    sec = md.split("## Real-world validation")[1].split("\n## ")[0]
    assert "| 5 | 0.740 | 0.771 | +0.031 (+4.2 %) |" in sec  # hybrid worse at 5 s
    assert "| 3 | 0.310 | 0.300 | -0.010 (-3.2 %) |" in sec
    assert "**not met** — no worse at 3 s: yes; better at 4 s: yes, 5 s: no" in sec
    assert "| approach | 4 | 0.520 | 0.510 | -0.010 (-1.9 %) |" in sec
    assert "41 pedestrians, 12 crossings, 2 cars" in sec and "Protocol: dt_s: 0.1" in sec
    assert "| gap_evaluations | 17 |" in sec
    # without the breakdown there is no real-world section (and nothing "not produced")
    build_report([results / "model"], tmp_path / "r2")
    assert "Real-world" not in (tmp_path / "r2" / "report.md").read_text()
    # a breakdown without its required blocks is refused by name, not shown half
    _json(results / "breakdown/dut_breakdown.json", {"by_horizon": by_h})
    with pytest.raises(SchemaError, match=r"dut_breakdown\.json: the top level: 'protocol'"):
        build_report([results], tmp_path / "r3")


def test_table_iii_overview_lists_runs_in_the_order_given(results: Path, tmp_path: Path
                                                          ) -> None:
    """Several train folders: one overview row each, in command order (real data first when
    given first), the wait column and the SVM rule written beside the F1."""
    real = tmp_path / "vr" / "model-random-causal"
    _json(real / "classifier_metrics.json", {
        "protocol": {"description": "random 80/20, 10 seeds", "input": "vavi_gaps.csv",
                     "wait_time_s": "causal (wait at the gap start)",
                     "rule": "decision value >= t (inner CV)"},
        "models": {m: {"accuracy": acc, "precision": 0.5, "recall": 0.5, "f1": f1, "n_test": 40,
                       "f1_sd": 0.0432} for m, f1, acc in (("svm", 0.6543, 0.8711),
                                                           ("logreg", 0.4812, 0.8),
                                                           ("cpd", 0.3911, 0.7))}})
    out = tmp_path / "report"
    build_report([real, results], out, simulated=[results])
    md = (out / "report.md").read_text()
    assert "Table III at a glance" in md
    # the simulated study's tables and figures say so; the real run's do not
    assert "Table III — model (simulated: a check of the pipeline, not evidence)" in md
    assert "Fig. 6 — evaluation (simulated: a check of the pipeline, not evidence)" in md
    assert "model-random-causal (simulated" not in md
    overview = md[md.index("Table III at a glance"):]
    first, second = overview.index("model-random-causal"), overview.index("| model |")
    assert first < second  # the folder given first comes first
    assert "causal (wait at the gap start)" in overview
    assert "0.654 ± 0.043" in overview and "0.563" in overview
    assert "SVM labels: decision value >= t (inner CV)" in overview


def test_test_part_sizes_are_counts_not_three_decimal_floats() -> None:
    from pedcli.report.cells import count_cell

    assert (count_cell(187.8), count_cell(188.0), count_cell(40), count_cell(None)) == (
        "187.8", "188", "40", "–")


def test_same_named_folders_keep_their_own_figures_and_names(results: Path, tmp_path: Path
                                                             ) -> None:
    """Two studies' evaluation folders: each table and figure names its own folder by as
    much of its path as tells them apart, and each figure file beside report.md is its own
    (not the other study's under the same name)."""
    real, sim = tmp_path / "dut" / "evaluation", tmp_path / "sim" / "evaluation"
    for folder, label in ((real, "real figure"), (sim, "simulated figure")):
        _json(folder / "trajectory_metrics.json",
              json.loads((results / "evaluation/trajectory_metrics.json").read_text()))
        for name in ("error_vs_horizon.png", "error_by_state.png"):
            _png(folder / name, f"{label} {name}")
    out = tmp_path / "report"
    build_report([real, sim], out, simulated=[sim])
    md = (out / "report.md").read_text()
    assert "### Trajectory errors by horizon — dut/evaluation\n" in md
    assert "### Fig. 6 — sim/evaluation (simulated: a check of the pipeline, not evidence)" in md
    links = re.findall(r"!\[[^]]*\]\(([^)]+)\)", md)
    assert len(links) == len(set(links)) == 4
    for link in links:
        source = (real if "dut-" in link else sim) / link.split("evaluation-")[1]
        assert (out / link).read_bytes() == source.read_bytes(), link


def test_the_files_own_word_on_simulated_or_recorded_data(results: Path, tmp_path: Path
                                                          ) -> None:
    """Without --simulated, a folder whose files carry simulator truth (ingest, features) or
    a comparison of simulated data is labelled simulated; recorded data are labelled real;
    a model folder, whose files do not say, carries no label."""
    _json(results / "tracks/ingest_report.json", _ingest_report(["p01-normal"], truth=3))
    features = json.loads((results / "features/features_report.json").read_text())
    features["truth_check"] = {"gaps": {"truth": 3}, "labels": {"samples": 900}}
    _json(results / "features/features_report.json", features)
    _json(tmp_path / "dut/tracks/ingest_report.json", _ingest_report(["dut-01"]))
    out = tmp_path / "report"
    build_report([tmp_path / "dut", results], out)
    md = (out / "report.md").read_text()
    sim = "(simulated: a check of the pipeline, not evidence)"
    assert f"### Ingest report — w/tracks {sim}" in md
    assert "### Ingest report — dut/tracks (real: recorded data)" in md
    assert f"### Features report — features {sim}" in md
    assert f"### Fig. 5a — comparison {sim}" in md  # comparison.json: data_origin simulated
    assert "### Table III — model (" in md and "model (real" not in md
    assert "model (simulated" not in md


def test_an_ingest_report_of_another_shape_is_refused_by_name(results: Path, tmp_path: Path,
                                                               cli) -> None:
    _json(results / "tracks/ingest_report.json", {"n_sessions": 3, "repaired": {"x": 4}})
    with pytest.raises(SchemaError, match=r"ingest_report\.json: the top level: 'stage' is a "
                                          "required property"):
        build_report([results], tmp_path / "o")
    res = cli("report", results, "--out", tmp_path / "o")
    assert res.code == 2 and not (tmp_path / "o").exists()
    lines = res.err.strip().splitlines()
    assert len(lines) == 1 and "ingest_report.json: the top level: 'stage'" in lines[0]
    assert "Traceback" not in res.err


def test_real_results_are_labelled_real_and_never_simulated_ones(results: Path, tmp_path: Path,
                                                                cli) -> None:
    """--real labels a folder whose files do not say (a model) as real; a folder whose files
    say simulated is refused under --real, in one line naming it."""
    out = tmp_path / "report"
    build_report([results / "model", results / "evaluation"], out, real=[results / "model"])
    md = (out / "report.md").read_text()
    assert "### Table III — model (real: recorded data)" in md
    assert "### Fig. 6 — evaluation\n" in md  # not given as real, nothing says: no label
    res = cli("report", results, "--real", results, "--out", tmp_path / "r2")
    assert res.code == 2 and not (tmp_path / "r2").exists()
    assert res.err.strip().splitlines() == [
        f"pedcli: error: {results / 'comparison'}: --real: its results say they are simulated "
        "(simulator truth or a simulated comparison)"]
    res = cli("report", results / "model", "--real", tmp_path / "typo", "--out", tmp_path / "r3")
    assert res.code == 2 and "--real: no such results file or folder" in res.err
    res = cli("report", results / "model", "--real", results / "model", "--simulated",
              results, "--out", tmp_path / "r4")
    assert res.code == 2 and res.err.strip().splitlines() == [
        f"pedcli: error: {results / 'model'}: given with both --real and --simulated"]


def test_the_hdv_comparison_names_the_origin_of_both_studies(results: Path, tmp_path: Path
                                                             ) -> None:
    doc = _comparison()
    doc["hdv_study"] = {
        "kl_divergence": 0.9, "kl_divergence_ci95": [0.5, 1.2], "kl_divergence_reverse": 0.8,
        "kl_divergence_reverse_ci95": None, "ks_statistic": 0.4, "ks_statistic_ci95": None,
        "wasserstein_s": 2.5, "wasserstein_s_ci95": None, "n_gaps": [149, 89],
        "kl_sensitivity": [], "hdv_data_origin": "recorded", "kl_direction": "KL(P||Q)",
        "gap_sample": {"study": {}, "hdv_study": {}}}
    _json(results / "comparison/comparison.json", doc)
    out = tmp_path / "report"
    build_report([results], out)
    md = (out / "report.md").read_text()
    hdv = md.split("### Accepted gaps: this study (P) against the HDV study (Q)")[1]
    assert hdv.split("\n\n")[1].startswith("Protocol: P: simulated data, Q: recorded data;")
    assert "| gaps [P, Q] | 149, 89 |" in hdv


def test_the_reason_nothing_is_beside_the_papers_kl_reads_as_a_sentence(results: Path,
                                                                        tmp_path: Path) -> None:
    doc = _comparison()
    doc["paper_kl"] = {"value_nats": 0.17, "against": "Yannis et al. (2013)", "beside": {},
                       "what_differs": [],
                       "note": "no digitised curve was given; logit references are curves"}
    doc["kl_divergence"], doc["ks"], doc["wasserstein_s"] = {}, {}, {}
    _json(results / "comparison/comparison.json", doc)
    build_report([results], tmp_path / "r")
    md = (tmp_path / "r" / "report.md").read_text()
    assert ("no KS or Wasserstein values. No digitised curve was given; logit references are "
            "curves.*") in md
