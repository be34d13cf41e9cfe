"""The compare stage end to end: outputs, gap policy, determinism, bad input, CLI."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from pedcli.compare import Study, compare_study, load_references, load_study, run_compare
from pedcli.compare.stage import OUTPUT_FILES, check_crossings, check_finite
from pedcli.errors import InputError, PedcliWarning
from pedcli.io.parquet import write_table
from pedcli.tables import ACTIONS_TABLE, CROSSINGS, GAPS
from tests.compare.scripted import (
    logit_gaps,
    participants_for,
    scripted_actions,
    scripted_crossings,
)
from tests.compare.test_references import FIXTURE
from tests.helpers import run_process


def write_study(folder, crossings, gaps=None, seed=0):
    """Write a features folder: crossings + their scripted tracks + a gaps table."""
    actions, crossings = scripted_actions(crossings)
    if gaps is None:
        gaps = logit_gaps(crossings["participant_id"].nunique(), 20, -8.0, 2.0, seed=seed)
    write_table(crossings, CROSSINGS, folder / "crossings.parquet")
    write_table(actions, ACTIONS_TABLE, folder / "actions.parquet")
    write_table(gaps, GAPS, folder / "gaps.parquet")
    return folder


@pytest.fixture
def features(tmp_path):
    gaps = stats.gamma(4.0, scale=1.2).ppf((np.arange(60) + 0.5) / 60)
    rng = np.random.default_rng(0)
    gaps = rng.permutation(gaps)
    stopped = np.zeros(60, dtype=bool)
    stopped[:3] = True
    df = scripted_crossings(gaps, n_participants=6, per_participant=10, noise_mps=0.03,
                            stopped=stopped)
    df["vehicle_stopped"] = df["vehicle_stopped"].astype(object)
    df.loc[3, "vehicle_stopped"] = None
    df.loc[4, "accepted_gap_s"] = np.nan
    return write_study(tmp_path / "features", df)


def _study(crossings, gaps=None):
    actions, crossings = scripted_actions(crossings)
    if gaps is None:
        gaps = logit_gaps(crossings["participant_id"].nunique(), 20, -8.0, 2.0)
    return Study(crossings=crossings, gaps=gaps, actions=actions)


def test_run_compare_writes_every_output(features, tmp_path):
    out = tmp_path / "cmp"
    res = run_compare(features, out, seed=3, bootstrap=50)
    for name in OUTPUT_FILES:
        assert (out / name).stat().st_size > 0, name
    js = json.loads((out / "comparison.json").read_text())
    for key in ("kl_divergence", "ks", "wasserstein_s", "walking_speed_mps", "references",
                "binning", "kl_divergence_ci95", "ks_ci95", "wasserstein_s_ci95",
                "kl_direction", "walking_speed_test", "walking_speed_references",
                "acceptance_curve", "hdv_study", "paper_kl"):
        assert key in js, key
    assert set(js["walking_speed_mps"]) == {"sidewalk", "crossing", "sidewalk_sd",
                                            "crossing_sd", "n_crossings", "n_participants"}
    # brewer2006 is a logit P(accept | gap): compared curve against curve, never by KL
    assert js["kl_divergence"] == {} and js["hdv_study"] is None
    assert set(js["acceptance_curve"]) == {"study", "brewer2006"}
    for entry in js["acceptance_curve"].values():
        assert isinstance(entry["p50_gap_s"], float)
        assert len(entry["curve"]["gap_s"]) == len(entry["curve"]["p_accept"])
    assert js["acceptance_curve"]["brewer2006"]["p50_gap_s"] == pytest.approx(6.5885, abs=1e-3)
    assert js["paper_kl"]["value_nats"] == 0.17 and js["paper_kl"]["beside"] == {}
    assert js["walking_speed_references"]["realworld_speed_ref33"]["crossing_mps"] == 1.58
    assert js["walking_speed_references"]["jayaraman2020_vr_speed"]["sidewalk_mps"] == 1.52
    assert js["walking_speed_reference_note"]["real_world_sidewalk_authors_plot_mps"] == 1.40
    assert js["walking_speed_test"]["data_origin"] == "unknown"  # no features_report.json
    # the scripted tracks walk at 1.45 + 0.02 k and cross at 1.65 + 0.02 k (k = 0..5);
    # the smoothing rounds the corners of the scripted paths, hence 0.05
    assert js["walking_speed_mps"]["sidewalk"] == pytest.approx(1.50, abs=0.05)
    assert js["walking_speed_mps"]["crossing"] == pytest.approx(1.70, abs=0.05)
    # gap policy: 3 stopped vehicles and 1 missing gap are excluded and counted, the unknown
    # vehicle_stopped is kept and counted
    gs = js["gap_sample"]
    assert gs["n_crossings"] == 60 and gs["n_used"] == 56
    assert gs["excluded_vehicle_stopped"] == 3 and gs["excluded_no_accepted_gap"] == 1
    assert gs["included_vehicle_stopped_unknown"] == 1
    assert {r["name"] for r in js["references"]} == {
        "brewer2006", "realworld_speed_ref33", "jayaraman2020_vr_speed"}
    assert res.summary["walking_speed_mps"]["n_participants"] == 6
    csv = (out / "comparison.csv").read_text().splitlines()
    assert csv[0].startswith("reference,measure,metric,value,ci95_low,ci95_high")


def test_outputs_are_byte_identical_with_the_same_seed(features, tmp_path):
    with pytest.warns(PedcliWarning, match="compared with itself"):
        run_compare(features, tmp_path / "a", seed=5, bootstrap=30, hdv=features)
    with pytest.warns(PedcliWarning, match="compared with itself"):
        run_compare(features, tmp_path / "b", seed=5, bootstrap=30, hdv=features)
    for name in OUTPUT_FILES:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    a = json.loads((tmp_path / "a" / "comparison.json").read_text())
    c = compare_study(load_study(features), load_references(), hdv=load_study(features),
                      seed=6, bootstrap=30).summary
    assert a["hdv_study"]["kl_divergence"] == c["hdv_study"]["kl_divergence"]  # no seed
    assert a["hdv_study"]["kl_divergence_ci95"] != c["hdv_study"]["kl_divergence_ci95"]


def test_a_study_against_itself_is_zero_and_the_interval_shows_the_noise(features):
    study = load_study(features)
    h = compare_study(study, [], hdv=study, bootstrap=200, seed=1).summary["hdv_study"]
    assert h["kl_divergence"] < 0.01 and h["kl_divergence_reverse"] < 0.01
    assert h["ks_statistic"] < 0.01 and h["wasserstein_s"] < 1e-9
    assert h["n_gaps"] == [56, 56] and h["n_participants"] == [6, 6]
    lo, hi = h["kl_divergence_ci95"]
    assert 0 <= lo < hi  # resampling alone moves KL away from 0
    widths = {r["bin_width_s"] for r in h["kl_sensitivity"]}
    assert widths == {0.25, 0.5, 1.0, 2.0}
    assert all(r["kl_divergence"] < 0.01 for r in h["kl_sensitivity"])


def test_a_shifted_study_is_far_in_both_directions():
    base = stats.gamma(4.0, scale=1.2).ppf((np.arange(60) + 0.5) / 60)
    p = _study(participants_for(base, 6))
    q = _study(participants_for(base + 3.0, 6))
    h = compare_study(p, [], hdv=q, bootstrap=0).summary["hdv_study"]
    assert h["kl_divergence"] > 1.0 and h["kl_divergence_reverse"] > 1.0
    assert h["kl_divergence"] != h["kl_divergence_reverse"]
    assert h["wasserstein_s"] == pytest.approx(3.0, abs=1e-9)
    assert h["ks_statistic"] > 0.5 and h["kl_divergence_ci95"] is None


def test_matching_reference_is_close_and_distant_one_is_far():
    # gaps that follow the test fixture's curve exactly (its quantiles): KL ~ 0, W ~ 0
    ref = load_references([str(FIXTURE)])[0]
    u = (np.arange(400) + 0.5) / 400
    pts = ref.points
    gaps = np.interp(u, pts[:, 1], pts[:, 0])
    s = compare_study(_study(participants_for(gaps, 8)), [ref], bootstrap=0).summary
    assert s["kl_divergence"][ref.name] < 0.01
    assert s["ks"][ref.name] < 0.01
    assert s["wasserstein_s"][ref.name] < 0.01
    assert s["kl_divergence_ci95"][ref.name] is None  # bootstrap 0: no interval
    s2 = compare_study(_study(participants_for(gaps + 4.0, 8)), [ref], bootstrap=0).summary
    assert s2["kl_divergence"][ref.name] > 1.0 and s2["wasserstein_s"][ref.name] > 3.9
    # a Yannis et al. accepted-gap CDF is like for like with the paper's 0.17: it stands beside
    assert s["paper_kl"]["beside"] == {ref.name: s["kl_divergence"][ref.name]}
    assert any("bins" in d for d in s["paper_kl"]["what_differs"])


def test_a_logit_study_recovers_its_own_p50_within_its_interval():
    # decisions drawn from P(accept | g) = expit(-6 + 1.5 g): p50 = 4 s
    gaps = logit_gaps(12, 80, -6.0, 1.5, seed=4)
    study = _study(scripted_crossings(n_participants=12, per_participant=2), gaps)
    c = compare_study(study, load_references(["brewer2006"]), bootstrap=300,
                      seed=2).summary["acceptance_curve"]
    lo, hi = c["study"]["p50_gap_s_ci95"]
    assert lo < 4.0 < hi and hi - lo < 1.0
    assert c["study"]["p50_within_gap_size_range"] is True
    assert c["study"]["slope_per_s"] == pytest.approx(1.5, rel=0.3)
    # against Brewer (p50 6.59 s, slope 0.942) on the same axis
    g = np.array(c["brewer2006"]["curve"]["gap_s"])
    inside = (g >= 1.0) & (g <= 10.0)
    p_true = 1 / (1 + np.exp(-(-6.0 + 1.5 * g)))
    p_brewer = 1 / (1 + np.exp(-(-6.2064 + 0.9420 * g)))
    assert c["brewer2006"]["max_abs_dp"] == pytest.approx(
        np.abs(p_true - p_brewer)[inside].max(), abs=0.08)
    dlo, dhi = c["brewer2006"]["max_abs_dp_ci95"]
    assert dlo <= c["brewer2006"]["max_abs_dp"] <= dhi


def test_no_logit_without_both_outcomes():
    gaps = logit_gaps(4, 10, -50.0, 0.0)  # nobody accepts
    study = _study(scripted_crossings(), gaps)
    c = compare_study(study, load_references(["brewer2006"]), bootstrap=10).summary[
        "acceptance_curve"]
    assert c["study"]["p50_gap_s"] is None and "no logit" in c["study"]["note"]
    assert c["brewer2006"]["max_abs_dp"] is None
    assert isinstance(c["brewer2006"]["p50_gap_s"], float)


def test_no_gap_references_and_no_gaps():
    df = scripted_crossings(np.full(8, np.nan), n_participants=2, per_participant=4)
    res = compare_study(_study(df), load_references(["realworld_speed_ref33"]), bootstrap=10)
    s = res.summary
    assert s["gap_sample"]["n_used"] == 0 and "no accepted gaps" in s["gap_sample"]["note"]
    assert s["kl_divergence"] == {}
    assert s["walking_speed_mps"]["crossing"] == pytest.approx(1.66, abs=0.05)


def test_bad_input_raises_pedcli_error(tmp_path):
    df = scripted_crossings()
    df.loc[2, "accepted_gap_s"] = -1.0
    with pytest.raises(InputError, match=r"accepted_gap_s.*negative.*crossing 2"):
        check_crossings(df, "x.parquet")
    with pytest.raises(InputError, match="no rows"):
        check_crossings(df.iloc[:0], "x.parquet")
    with pytest.raises(InputError, match="crossings"):
        check_crossings(df.drop(columns=["accepted_gap_s", "crossing_speed_mps"]).assign(
            crossing_id=None), "x.parquet")
    (tmp_path / "features").mkdir()
    with pytest.raises(InputError, match=r"no crossings\.parquet"):
        run_compare(tmp_path / "features", tmp_path / "out", bootstrap=0)
    write_table(df.iloc[:2].assign(accepted_gap_s=1.0), CROSSINGS, tmp_path / "f" /
                "crossings.parquet")
    with pytest.raises(InputError, match=r"no gaps\.parquet"):
        run_compare(tmp_path / "f", tmp_path / "out", bootstrap=0)
    with pytest.raises(InputError, match=r"nowhere: no such file or folder; expected "
                       r"crossings\.parquet"):
        load_study(tmp_path / "nowhere", (CROSSINGS,))
    (tmp_path / "f" / "features_report.json").write_text("{not json")
    with pytest.raises(InputError, match=r"features_report\.json.*not a readable JSON"):
        load_study(tmp_path / "f", (CROSSINGS,))


def _cli(capsys, *args: str) -> tuple[int, str, str]:
    """Run ``pedcli ARGS`` in-process (pedcli.cli.main: the real error policy)."""
    from pedcli.cli import main
    try:
        main(list(args))
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_with_user_reference(features, tmp_path, capsys):
    out = tmp_path / "cli"
    code, stdout, stderr = _cli(capsys, "compare", str(features), "--out", str(out),
                                "--reference", "brewer2006", "--reference", str(FIXTURE),
                                "--bootstrap", "20", "--seed", "1")
    assert code == 0, stderr
    assert "KL(P||Q)" in stdout and "yannis2013_test_fixture" in stdout
    assert "P(accept | gap size)" in stdout and "brewer2006" in stdout
    assert "4 of 60 crossings left out of the gap CDF" in stderr
    js = json.loads((out / "comparison.json").read_text())
    assert set(js["kl_divergence"]) == {"yannis2013_test_fixture"}
    assert set(js["acceptance_curve"]) == {"study", "brewer2006"}
    assert js["walking_speed_references"] == {}
    code, stdout, stderr = _cli(capsys, "compare", str(features), "--hdv", str(features),
                                "--out", str(out), "--bootstrap", "10")
    assert code == 0, stderr
    assert "HDV study (Q, 56 gaps)" in stdout
    assert json.loads((out / "comparison.json").read_text())["hdv_study"]["n_gaps"] == [56, 56]
    code, stdout, stderr = _cli(capsys, "compare", str(features), "--out", str(out),
                                "--bootstrap", "0", "--quiet")
    assert code == 0 and stdout == "" and stderr == ""


def test_cli_bad_input_is_one_line_exit_2(tmp_path, capsys):
    features = tmp_path / "features"
    features.mkdir()
    code, _, stderr = _cli(capsys, "compare", str(features), "--out", str(tmp_path / "o"))
    assert code == 2 and "Traceback" not in stderr
    assert stderr.strip().count("\n") == 0 and "crossings.parquet" in stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("format: pedcli-reference/1\nkind: gap_cdf\n")
    code, _, stderr = _cli(capsys, "compare", str(features), "--out", str(tmp_path / "o"),
                           "--reference", str(bad))
    assert code == 2 and "bad.yaml" in stderr and "reference field" in stderr
    assert stderr.strip().count("\n") == 0
    assert not (tmp_path / "o").exists()


def test_cli_defaults_match_the_library():
    from pedcli.cli import compare as cli_compare
    from pedcli.compare import distributions as dist
    assert cli_compare.DEFAULT_BIN_WIDTH_S == dist.DEFAULT_BIN_WIDTH_S
    assert cli_compare.DEFAULT_MAX_GAP_S == dist.DEFAULT_MAX_GAP_S


def test_cli_subprocess_smoke(tmp_path):
    """One real process: python -m pedcli compare exits 2 on a missing folder."""
    r = run_process("compare", tmp_path / "none", "--out", tmp_path / "o")
    assert r.returncode == 2 and r.stderr.startswith(b"pedcli: error:")


def test_an_infinite_or_implausible_feature_is_named_with_its_row():
    """check_finite names the table, the column, how many values and the first one's row;
    an empty cell (not measured) passes."""
    ok = pd.DataFrame({"av_distance_m": [10.0, np.nan], "wait_time_s": [0.0, 3.0]})
    check_finite(ok, GAPS, "gaps.parquet")
    bad = ok.assign(av_distance_m=[12.0, np.inf], wait_time_s=[1e308, 1e308])
    with pytest.raises(InputError) as err:
        check_finite(bad, GAPS, "gaps.parquet")
    msg = str(err.value)
    assert "gaps table: column av_distance_m has 1 infinite or implausible value(s), " \
           "first inf in row 1; expected a finite value with |value| <=" in msg, msg
    assert "gaps.parquet" in msg
