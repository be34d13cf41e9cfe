"""The realism comparison: KS per feature and class, summaries, the Markdown table."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import pedcli.simulate.realism as realism_mod
from pedcli.errors import InputError
from pedcli.simulate.realism import (
    KS_FEATURES,
    acceptance,
    ks_table,
    markdown,
    real_vs_real,
    summary,
)


def _gaps(rng: np.random.Generator, n: int, shift: float) -> pd.DataFrame:
    df = pd.DataFrame({f: rng.normal(shift, 1.0, n) for f in KS_FEATURES})
    df["accepted"] = np.arange(n) % 4 == 0
    return df


def test_ks_is_small_for_the_same_distribution_and_large_for_shifted_ones():
    rng = np.random.default_rng(0)
    same = ks_table(_gaps(rng, 2000, 0.0), _gaps(rng, 2000, 0.0))
    assert len(same) == 2 * len(KS_FEATURES)
    assert same["ks"].max() < 0.1
    far = ks_table(_gaps(rng, 400, 0.0), _gaps(rng, 400, 3.0))
    assert far["ks"].min() > 0.8
    assert set(far["gaps"]) == {"accepted", "rejected"}
    assert (far.loc[far["gaps"] == "accepted", "n_sim"] == 100).all()


def test_summary_and_markdown():
    rng = np.random.default_rng(1)
    sim, real = _gaps(rng, 40, 0.0), _gaps(rng, 80, 0.5)
    s = summary(sim, np.array([0.0, 2.0, 10.0]))
    assert s == {"gaps": 40, "accepted_share": pytest.approx(0.25), "wait_median_s": 2.0,
                 "wait_mean_s": pytest.approx(4.0)}
    result = {"ks": {"all": ks_table(sim, real).to_dict(orient="records")},
              "simulated": s, "real": {"all": summary(real, np.array([1.0]))},
              "f1_simulated": {"svm": 0.6, "logreg": 0.5},
              "f1_real": {"svm": 0.62, "logreg": 0.45},
              "f1_real_causal": {"svm": 0.58, "logreg": 0.44}}
    md = markdown(result)
    assert "| av_distance_m | accepted |" in md
    assert "| F1 svm (train --split random --seed 0) | 0.600 | 0.620 |" in md
    assert "| F1 svm, real with --causal-wait | | 0.580 |" in md
    assert "| accepted_share | 0.250 |" in md


def test_acceptance_points_hold_or_fail_by_their_bounds():
    rng = np.random.default_rng(2)
    sim, real = _gaps(rng, 400, 0.0), _gaps(rng, 400, 0.0)
    far = _gaps(rng, 400, 3.0)
    result = {"ks": {"all": ks_table(sim, real).to_dict(orient="records"),
                     "held_out": ks_table(sim, far).to_dict(orient="records")},
              "simulated": summary(sim, np.array([1.0])),
              "real": {"all": {**summary(real, np.array([1.0])), "accepted_share": 0.27},
                       "held_out": {**summary(far, np.array([1.0])), "accepted_share": 0.20}},
              "f1_simulated": {"svm": 0.70, "logreg": 0.40},
              "f1_real": {"svm": 0.77, "logreg": 0.42}}
    rows = {(r["point"].split()[0], r["part"]): r for r in acceptance(result)}
    assert rows[("largest", "all")]["holds"] and not rows[("largest", "held_out")]["holds"]
    assert rows[("largest", "held_out")]["simulated"] > 0.8
    assert rows[("accepted", "all")]["holds"]          # 0.25 vs 0.27
    assert not rows[("accepted", "held_out")]["holds"]  # 0.25 vs 0.20
    assert not rows[("F1", "all")]["holds"]           # 0.70 vs 0.77
    assert not rows[("svm", "all")]["holds"]           # 0.30 below the real 0.35
    assert rows[("svm", "all")]["simulated"] == pytest.approx(0.30)
    md = markdown({**result, "acceptance": acceptance(result),
                   "f1_real_causal": {"svm": 0.68, "logreg": 0.42}})
    assert "| svm - logreg F1, sim >= real | all | 0.300 | 0.350 |  | no |" in md


def _participants(rng: np.random.Generator, n_ids: int, per_id: int,
                  shifts: dict[int, float]) -> pd.DataFrame:
    frames = []
    for i in range(n_ids):
        df = _gaps(rng, per_id, shifts.get(i, 0.0))
        df["participant_id"] = f"p{i:02d}"
        frames.append(df)
    return pd.concat(frames, ignore_index=True)


def test_real_vs_real_counts_every_split_and_sees_a_different_participant():
    rng = np.random.default_rng(3)
    alike = real_vs_real(_participants(rng, 6, 400, {}), 2)
    assert alike["splits"] == 15 and alike["participants"] == 6
    assert alike["largest_ks_median"] < 0.15 and alike["share_within_bound"] > 0.5
    odd = real_vs_real(_participants(rng, 6, 400, {0: 2.0}), 2)
    assert odd["largest_ks_min"] > alike["largest_ks_median"]
    assert odd["largest_ks_min"] <= odd["largest_ks_p10"] <= odd["largest_ks_median"]
    with pytest.raises(InputError):
        real_vs_real(_participants(rng, 3, 10, {}), 3)


def test_repeats_read_every_seed_and_render_beside_the_seed_0_points(monkeypatch, tmp_path):
    svm, logreg = [0.70, 0.80, 0.60], [0.50, 0.40, 0.50]

    def fake_pedcli(*args: str) -> None:
        assert args[args.index("--repeats") + 1] == "3"
        out = Path(args[args.index("--out") + 1])
        out.mkdir(parents=True)
        per = {"svm": [{"f1": f} for f in svm], "logreg": [{"f1": f} for f in logreg]}
        (out / "classifier_metrics.json").write_text(json.dumps({"per_evaluation": per}))

    monkeypatch.setattr(realism_mod, "_pedcli", fake_pedcli)
    r = realism_mod.train_f1_repeats(tmp_path / "gaps.parquet", tmp_path / "t", 3)
    assert r["svm"] == pytest.approx(0.70) and r["logreg"] == pytest.approx(0.4667, abs=1e-4)
    assert r["gap"] == pytest.approx(0.2333, abs=1e-4)
    assert r["gap_sd"] == pytest.approx(np.std([0.2, 0.4, 0.1], ddof=1))
    rng = np.random.default_rng(4)
    sim, real = _gaps(rng, 40, 0.0), _gaps(rng, 80, 0.0)
    result = {"ks": {"all": ks_table(sim, real).to_dict(orient="records")},
              "simulated": summary(sim, np.array([1.0])),
              "real": {"all": summary(real, np.array([1.0]))},
              "f1_simulated": {"svm": 0.6, "logreg": 0.5}, "f1_real": {"svm": 0.62, "logreg": 0.45},
              "f1_real_causal": {"svm": 0.58, "logreg": 0.44},
              "f1_repeats": {"simulated": r, "real": r, "real_causal": r}}
    md = markdown(result)
    assert "| train --split random, seeds 0-2 (mean ± sd) |" in md
    assert "| real (all), --causal-wait | 0.700 ± 0.100 | 0.467 ± 0.058 | 0.233 ± 0.153 |" in md
    assert "seeds 0-2" not in markdown({k: v for k, v in result.items() if k != "f1_repeats"})
