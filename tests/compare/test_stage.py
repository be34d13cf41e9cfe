"""The compare stage end to end: outputs, gap policy, determinism, bad input, CLI."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from scipy import stats

from pedcli.compare import compare_crossings, load_references, run_compare
from pedcli.compare.stage import OUTPUT_FILES, check_crossings
from pedcli.errors import InputError
from pedcli.io.parquet import read_table, write_table
from pedcli.tables import CROSSINGS
from tests.compare.scripted import participants_for, scripted_crossings
from tests.compare.test_references import FIXTURE
from tests.conftest import REPO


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
    folder = tmp_path / "features"
    write_table(df, CROSSINGS, folder / "crossings.parquet")
    return folder


def test_run_compare_writes_every_output(features, tmp_path):
    out = tmp_path / "cmp"
    res = run_compare(features, out, seed=3, bootstrap=50)
    for name in OUTPUT_FILES:
        assert (out / name).stat().st_size > 0, name
    js = json.loads((out / "comparison.json").read_text())
    for key in ("kl_divergence", "ks", "wasserstein_s", "walking_speed_mps", "references",
                "binning", "kl_divergence_ci95", "ks_ci95", "wasserstein_s_ci95",
                "kl_direction", "walking_speed_test", "walking_speed_references"):
        assert key in js, key
    assert set(js["walking_speed_mps"]) == {"sidewalk", "crossing", "sidewalk_sd",
                                            "crossing_sd", "n_crossings", "n_participants"}
    assert set(js["kl_divergence"]) == {"brewer2006"}
    assert js["kl_divergence"]["brewer2006"] > 0
    lo, hi = js["kl_divergence_ci95"]["brewer2006"]
    assert lo <= hi
    assert "P = histogram of this study" in js["kl_direction"]
    assert js["walking_speed_references"]["realworld_speed_ref33"]["crossing_mps"] == 1.58
    assert js["walking_speed_references"]["jayaraman2020_vr_speed"]["sidewalk_mps"] == 1.52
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
    assert any(line.startswith("brewer2006,accepted_gap,kl_divergence,") for line in csv)


def test_outputs_are_byte_identical_with_the_same_seed(features, tmp_path):
    run_compare(features, tmp_path / "a", seed=5, bootstrap=30)
    run_compare(features, tmp_path / "b", seed=5, bootstrap=30)
    for name in OUTPUT_FILES:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    a = json.loads((tmp_path / "a" / "comparison.json").read_text())
    df = check_crossings(read_table(features / "crossings.parquet", CROSSINGS))
    c = compare_crossings(df, load_references(), seed=6, bootstrap=30).summary
    assert a["kl_divergence"] == c["kl_divergence"]  # the estimate does not use the seed
    assert a["kl_divergence_ci95"] != c["kl_divergence_ci95"]  # the bootstrap does


def test_matching_reference_is_close_and_distant_one_is_far(tmp_path):
    # gaps that follow the test fixture's curve exactly (its quantiles): KL ~ 0, W ~ 0
    ref, brewer = load_references([str(FIXTURE), "brewer2006"])
    u = (np.arange(400) + 0.5) / 400
    pts = ref.points
    gaps = np.interp(u, pts[:, 1], pts[:, 0])
    res = compare_crossings(participants_for(gaps, 8), [ref, brewer], bootstrap=0)
    s = res.summary
    assert s["kl_divergence"][ref.name] < 0.01
    assert s["ks"][ref.name] < 0.01
    assert s["wasserstein_s"][ref.name] < 0.01
    assert s["kl_divergence"]["brewer2006"] > 0.5
    assert s["wasserstein_s"]["brewer2006"] > 1.0
    assert s["kl_divergence_ci95"][ref.name] is None  # bootstrap 0: no interval


def test_no_gap_references_and_no_gaps(tmp_path):
    df = scripted_crossings(np.full(8, np.nan), n_participants=2, per_participant=4)
    res = compare_crossings(df, load_references(["brewer2006", "realworld_speed_ref33"]),
                            bootstrap=10)
    s = res.summary
    assert s["gap_sample"]["n_used"] == 0 and "no accepted gaps" in s["gap_sample"]["note"]
    assert s["kl_divergence"]["brewer2006"] != s["kl_divergence"]["brewer2006"]  # NaN
    res2 = compare_crossings(df, load_references(["realworld_speed_ref33"]), bootstrap=10)
    assert res2.summary["kl_divergence"] == {}
    assert res2.summary["walking_speed_mps"]["crossing"] == pytest.approx(1.66)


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
    with pytest.raises(InputError, match=r"no crossings\.parquet"):
        run_compare(tmp_path, tmp_path / "out", bootstrap=0)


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
    assert "4 of 60 crossings left out of the gap CDF" in stderr
    js = json.loads((out / "comparison.json").read_text())
    assert set(js["kl_divergence"]) == {"brewer2006", "yannis2013_test_fixture"}
    assert js["walking_speed_references"] == {}
    code, stdout, stderr = _cli(capsys, "compare", str(features), "--out", str(out),
                                "--bootstrap", "0", "--quiet")
    assert code == 0 and stdout == "" and stderr == ""


def test_cli_bad_input_is_one_line_exit_2(tmp_path, capsys):
    code, _, stderr = _cli(capsys, "compare", str(tmp_path), "--out", str(tmp_path / "o"))
    assert code == 2 and "Traceback" not in stderr
    assert stderr.strip().count("\n") == 0 and "crossings.parquet" in stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("format: pedcli-reference/1\nkind: gap_cdf\n")
    code, _, stderr = _cli(capsys, "compare", str(tmp_path), "--out", str(tmp_path / "o"),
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
    r = subprocess.run([sys.executable, "-m", "pedcli", "compare", str(tmp_path / "none"),
                        "--out", str(tmp_path / "o")], cwd=REPO, capture_output=True,
                       text=True)
    assert r.returncode == 2 and r.stderr.startswith("pedcli: error:")
