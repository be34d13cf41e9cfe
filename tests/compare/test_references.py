"""Reference files: shipped ones, a user's digitised curve, and validation errors."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from pedcli.compare.references import (
    AcceptanceCurveReference,
    GapCdfReference,
    SpeedReference,
    load_reference,
    load_references,
    parse_reference,
    shipped_reference_names,
)
from pedcli.errors import InputError, ParameterError, PedcliError

FIXTURE = Path(__file__).parent / "fixtures" / "yannis2013_digitised_TEST_FIXTURE.yaml"


def test_shipped_references_load_and_carry_provenance():
    names = shipped_reference_names()
    assert {"brewer2006", "realworld_speed_ref33", "jayaraman2020_vr_speed"} <= set(names)
    for ref in load_references():
        prov = ref.provenance()
        for key in ("citation", "obtained", "source", "units", "measure",
                    "measure_definition", "sha256", "file"):
            assert prov[key], key
        assert prov["test_fixture"] is False  # shipped data is never a test fixture


def test_brewer_is_the_public_logit_as_an_acceptance_curve():
    ref = load_reference("brewer2006")
    assert isinstance(ref, AcceptanceCurveReference) and ref.obtained == "parametric"
    assert ref.kind == "acceptance_curve"
    g = np.array([0.0, 2.0, 4.0, 6.0, 6.2064 / 0.9420, 8.0, 10.0, 14.0])
    p_stop = 1 / (1 + np.exp(-(6.2064 - 0.9420 * g)))  # the simulators' form: p_go = 1 - p_stop
    np.testing.assert_allclose(ref.p_accept(g), 1 - p_stop, atol=1e-12)
    assert ref.p50_gap_s == pytest.approx(6.2064 / 0.9420)
    assert ref.p_accept(ref.p50_gap_s) == pytest.approx(0.5)
    # provenance says where the coefficients come from
    assert "reproduced by public pedestrian simulators" in ref.source
    assert "NOT read from" in ref.source


def test_a_logit_is_not_accepted_as_a_gap_distribution():
    doc = _brewer_dict()
    doc.update(kind="gap_cdf")
    with pytest.raises(InputError, match=r"model.family: expected a distribution of accepted "
                                         r"gaps .*kind: acceptance_curve"):
        parse_reference(doc, "x.yaml")


def test_speed_references_hold_the_papers_numbers():
    real = load_reference("realworld_speed_ref33")
    vr = load_reference("jayaraman2020_vr_speed")
    assert isinstance(real, SpeedReference) and isinstance(vr, SpeedReference)
    assert (real.sidewalk_mps, real.crossing_mps) == (1.48, 1.58)
    assert (vr.sidewalk_mps, vr.crossing_mps) == (1.52, 1.68)
    assert "[33]" in real.citation


def test_user_digitised_curve_loads_from_a_path():
    ref = load_reference(str(FIXTURE))
    assert isinstance(ref, GapCdfReference)
    assert ref.obtained == "digitised" and ref.test_fixture
    assert ref.file == str(FIXTURE)
    # linear between points, 0 below the first point, 1 above the last, flat where flat
    np.testing.assert_allclose(ref.cdf(np.array([0.0, 1.0, 1.5, 3.5, 5.5, 9.0, 30.0])),
                               [0.0, 0.0, 0.05, 0.425, 0.75, 1.0, 1.0])
    assert ref.upper_s == 9.0
    assert ref.provenance()["curve"]["n_points"] == 8


def test_unknown_name_and_missing_file():
    with pytest.raises(ParameterError, match=r"unknown reference 'nope'.*brewer2006"):
        load_reference("nope")
    with pytest.raises(InputError, match="no such reference file"):
        load_reference("missing/ref.yaml")


def test_duplicate_names_rejected():
    with pytest.raises(ParameterError, match="two references are named 'brewer2006'"):
        load_references(["brewer2006", "brewer2006"])


def _fixture_dict() -> dict:
    return yaml.safe_load(FIXTURE.read_text())


def _speed_dict() -> dict:
    return yaml.safe_load(load_reference_path("realworld_speed_ref33").read_text())


def load_reference_path(name: str) -> Path:
    from pedcli.compare.references import shipped_dir
    return shipped_dir() / f"{name}.yaml"


def _brewer_dict() -> dict:
    return yaml.safe_load(load_reference_path("brewer2006").read_text())


BAD = [
    ("points", lambda d: d.pop("citation"), "citation: expected a value"),
    ("points", lambda d: d.update(format="v0"), "format: expected 'pedcli-reference/1'"),
    ("points", lambda d: d.update(kind="gap"), "kind: expected one of"),
    ("points", lambda d: d.update(obtained="guessed"), "obtained: expected one of"),
    ("points", lambda d: d.update(units="ms"), "units: expected 's'"),
    ("points", lambda d: d.update(colour="red"), "colour: expected only the fields"),
    ("points", lambda d: d.update(name="Has Space"), "name: expected lower-case"),
    ("points", lambda d: d["points"].__setitem__(0, {"gap_s": 1.0,
                                                   "cumulative_probability": 0.05}),
     r"points\[0\].cumulative_probability: expected 0"),
    ("points", lambda d: d["points"].__setitem__(-1, [9.0, 0.97]),
     r"points\[7\].cumulative_probability: expected 1"),
    ("points", lambda d: d["points"].__setitem__(3, [2.5, 0.55]),
     r"points\[3\].gap_s: expected gaps in increasing order"),
    ("points", lambda d: d["points"].__setitem__(3, [4.0, 0.2]),
     r"points\[3\].cumulative_probability: expected a non-decreasing"),
    ("points", lambda d: d["points"].__setitem__(2, [3.0, "x"]),
     r"points\[2\].cumulative_probability: expected a number"),
    ("points", lambda d: d["points"].__setitem__(2, [-3.0, 0.1]), r"points\[2\].gap_s"),
    ("points", lambda d: d["points"].__setitem__(2, [3.0, 0.3, 1]), r"points\[2\]: expected"),
    ("points", lambda d: d.update(model={"family": "normal", "mean_s": 5, "sd_s": 1}),
     "model/points: expected exactly one"),
    ("points", lambda d: d.update(obtained="parametric"), "obtained: expected 'tabulated'"),
    ("points", lambda d: d.update(test_fixture="yes"), "test_fixture: expected true or false"),
    ("model", lambda d: d["model"].update(slope=-0.9), "model.slope: expected a number > 0"),
    ("model", lambda d: d["model"].update(family="weibull"), "model.family: expected one of"),
    ("model", lambda d: d["model"].pop("intercept"), "model.intercept: expected a number"),
    ("model", lambda d: d["model"].update(shape=2), "model.shape: expected only"),
    ("model", lambda d: d.update(obtained="digitised"), "obtained: expected 'parametric'"),
    ("model", lambda d: d.pop("model"), "model: expected a mapping"),
    ("speed", lambda d: d["speeds_mps"].pop("crossing"), "speeds_mps: expected a mapping"),
    ("speed", lambda d: d["speeds_mps"].update(crossing=15.8),
     "speeds_mps.crossing: expected a walking speed"),
    ("speed", lambda d: d.update(units="km/h"), "units: expected 'm/s'"),
    ("speed", lambda d: d.update(sd_mps={"sidewalk": -1}), "sd_mps.sidewalk: expected"),
]


@pytest.mark.parametrize(("base", "mutate", "message"), BAD,
                         ids=[f"{b}-{m[:30]}" for b, _, m in BAD])
def test_validation_names_file_and_field(tmp_path, base, mutate, message):
    doc = copy.deepcopy({"points": _fixture_dict, "model": _brewer_dict,
                         "speed": _speed_dict}[base]())
    mutate(doc)
    path = tmp_path / "bad_ref.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(InputError, match=message) as info:
        load_reference(path)
    assert info.value.path == str(path)
    assert "reference field" in str(info.value)


def test_not_yaml_or_not_a_mapping(tmp_path):
    bad = tmp_path / "broken.yaml"
    bad.write_text("points: [1, 2\n")
    with pytest.raises(InputError, match="not valid YAML"):
        load_reference(bad)
    bad.write_text("- just a list\n")
    with pytest.raises(PedcliError, match="top level"):
        load_reference(bad)
    # the YAML users write is read by one loader: a key given twice (PyYAML kept the last)
    # and aliases repeating aliases (a YAML bomb) are refused, naming the file
    doc = yaml.safe_dump(_speed_dict())
    bad.write_text(doc + "name: twice\n")
    with pytest.raises(InputError, match=r"not valid YAML.*duplicate") as info:
        load_reference(bad)
    assert info.value.path == str(bad)
    bomb = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n"
        for p, c in zip("abcdefgh", "bcdefghi", strict=True))
    bad.write_text(bomb)
    with pytest.raises(InputError, match=r"not valid YAML.*aliases expand"):
        load_reference(bad)


def test_parse_reference_accepts_valid_speed_with_sd():
    doc = _speed_dict()
    doc["sd_mps"] = {"sidewalk": 0.2}
    ref = parse_reference(doc, "x.yaml")
    assert isinstance(ref, SpeedReference)
    assert ref.sidewalk_sd_mps == 0.2 and ref.crossing_sd_mps is None
