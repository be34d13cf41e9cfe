"""tools/svm_rule_study.py: its ``pooled`` rule is what ``pedcli train`` scores."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pedcli.gapmodel.dataset import load_gaps
from pedcli.gapmodel.protocols import Protocol, make_splits

TOOL = Path(__file__).resolve().parents[2] / "tools" / "svm_rule_study.py"


def _tool():
    spec = importlib.util.spec_from_file_location("svm_rule_study", TOOL)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


def test_pooled_rule_is_trains_svm_f1_by_crossing(tmp_path, shared_data, cli):
    table = pd.read_csv(shared_data / "vavi" / "vavi_gaps_p01-p10.csv")
    sub = tmp_path / "gaps.csv"
    table[table["participant_id"].isin(["p01", "p02", "p05"])].to_csv(sub, index=False)
    out = tmp_path / "model"
    res = cli("train", sub, "--out", out, "--split", "crossing", "--seed", "3", "--models", "svm",
              "--no-ranking")
    assert res.code == 0, res.err
    trained = json.loads((out / "classifier_metrics.json").read_text())["models"]["svm"]["f1"]

    tool = _tool()
    data = load_gaps(sub)
    rows = [tool.part_f1(data.X, data.y, data.crossings, s.seed, s.train, s.test,
                         data.feature_names)
            for s in make_splits(data.y, data.crossings, Protocol(split="crossing", seed=3))]
    assert len(rows) == 5 and set(rows[0]) == set(tool.RULES)
    assert np.mean([r["pooled"] for r in rows]) == pytest.approx(trained, abs=1e-9)
    assert all(0.0 <= r[n] <= 1.0 for r in rows for n in tool.RULES)


def test_derived_inputs_read_only_the_seven_columns():
    tool = _tool()
    X = pd.DataFrame({"av_distance_m": [30.0, 12.0, 5.0], "av_speed_mps": [15.0, 4.0, 0.0],
                      "ped_speed_mps": [0.0, 1.2, 0.5]})
    tta = tool.time_to_arrival(X)
    assert tta.tolist() == pytest.approx([2.0, 3.0, 5.0 / tool.MIN_AV_SPEED_MPS])
    assert list(tool.INPUTS["seven"](X).columns) == list(X.columns)
    assert tool.INPUTS["tta"](X)["tta_s"].tolist() == pytest.approx(tta.tolist())
    assert tool.INPUTS["log_tta"](X)["log_tta"].tolist() == pytest.approx(np.log(tta).tolist())
    swapped = tool.INPUTS["tta_for_distance"](X)
    assert "av_distance_m" not in swapped and "tta_s" in swapped
    assert list(X.columns) == ["av_distance_m", "av_speed_mps", "ped_speed_mps"]  # not edited


def test_train_fraction_keeps_whole_crossings():
    tool = _tool()
    crossings = np.repeat(np.array(["a", "b", "c", "d"]), [3, 2, 4, 1])
    train = np.array([0, 1, 2, 3, 4, 5, 6, 7, 8])  # crossing "d" (row 9) is the test part
    kept = tool.keep_crossings(train, crossings, 2 / 3, np.random.default_rng(0))
    keys = set(crossings[kept].tolist())
    assert len(keys) == 2 and keys <= {"a", "b", "c"}
    for k in keys:  # every row of a kept crossing, none of the others
        assert set(kept.tolist()) >= set(np.flatnonzero(crossings == k).tolist())
    assert set(kept.tolist()) <= set(train.tolist())


def test_variants_label_every_test_gap_and_keep_the_kept_rule(shared_data):
    table = pd.read_csv(shared_data / "vavi" / "vavi_gaps_p01-p10.csv")
    tool = _tool()
    keep = table["participant_id"].isin(["p01", "p02", "p05"]).to_numpy()
    data = load_gaps(shared_data / "vavi" / "vavi_gaps_p01-p10.csv")
    X, y, crossings = data.X[keep], data.y[keep], data.crossings[keep]
    s = make_splits(y, crossings, Protocol(split="crossing", seed=3))[0]
    args = (X, y, crossings, s.seed, s.train, s.test, data.feature_names)
    alone = tool.part_labels(*args)
    every = tool.part_labels(*args, variants=tuple(tool.VARIANTS), crossings=crossings)
    assert set(every) == set(tool.RULES) | set(tool.VARIANTS)
    assert all(v.dtype == bool and v.shape == (s.test.size,) for v in every.values())
    for name in tool.RULES:  # the variants leave the kept SVM's labels alone
        assert np.array_equal(every[name], alone[name])
    assert all(every[v].any() for v in ("fold_average", "bag_crossings", "two_weights"))

    tp = tool.tune_part(*args, crossings=crossings)
    two = tp.points[tool._two_weights_best(tp)]
    assert two["class_weight"] in tool.TWO_WEIGHTS
    scores = [sc for p, (sc, _) in zip(tp.points, tp.scored, strict=True)
              if p["class_weight"] in tool.TWO_WEIGHTS]
    assert tp.scored[tool._two_weights_best(tp)][0] == max(scores)


def test_bootstrap_weights_draw_whole_units():
    tool = _tool()
    units = np.repeat(np.array(["a", "b", "c", "d", "e"]), [3, 2, 4, 1, 2])
    rng = np.random.default_rng(0)
    drawn = set()
    for _ in range(20):
        w = tool.bootstrap_weights(units, rng)
        per_unit = {u: set(w[units == u].tolist()) for u in np.unique(units)}
        assert all(len(v) == 1 for v in per_unit.values())  # one weight per unit
        assert sum(next(iter(v)) for v in per_unit.values()) == 5  # five draws
        drawn |= {u for u, v in per_unit.items() if next(iter(v)) > 0}
    assert drawn == {"a", "b", "c", "d", "e"}
