"""Calibration report: how the simulated study compares with the study's numbers.

``python -m pedcli.simulate.calibration [--participants 30] [--seed 11] [--workers 2]
[--real GAPS.csv] [--markdown FILE]`` simulates a study in memory (no files) and prints

- walking speeds measured from the tracker logs per truth segment (mean over segments of
  displacement / duration; sidewalk = approach and walk away, crossing = cross);
- waiting times (kerb arrival to crossing start, and ``wait_time_s`` at the accepted gap);
- evaluated and accepted gaps, per condition;
- F1 of a cubic-kernel SVM and of a logistic regression on the truth gaps (the seven
  Table II features, stratified random 80/20 split, 3 seeds; and 5-fold split by participant;
  C and coef0 tuned by 3-fold inner cross-validation on the training part);
- with ``--real``, the feature quantiles of accepted and rejected gaps, simulated beside real.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np
import pandas as pd

from pedcli.frames import world_to_crosswalk
from pedcli.parallel import map_tasks
from pedcli.simulate.study import SessionResult, SessionSpec, simulate_session, study_specs
from pedcli.tables import GAP_FEATURES


def _one(spec: SessionSpec) -> tuple[pd.DataFrame, dict[str, Any], dict[str, list[float]]]:
    res = simulate_session(spec)
    g = res.log.truth_gaps.copy() if res.log.truth_gaps is not None else pd.DataFrame()
    g["participant_id"] = spec.participant_id
    g["condition"] = spec.condition
    return g, res.summary, segment_speeds(res)


def segment_speeds(res: SessionResult, edge_samples: int = 5) -> dict[str, list[float]]:
    """Mean speed (m/s) of every truth segment, from the logged tracker positions.

    A segment's speed is the distance between the mean of its first and of its last
    ``edge_samples`` positions over the time between them (tracker noise averages out).
    Returns {"sidewalk": [...], "crossing": [...]} (approach + walk away, cross).
    """
    log = res.log
    sc = log.scene
    p = log.pedestrians
    x, y = world_to_crosswalk(p["x"], p["y"], sc.origin_xy_m, sc.road_heading_rad)
    t = p["t_s"].to_numpy()
    ev = log.truth_actions
    assert ev is not None
    times = ev["t_s"].to_numpy()
    acts = ev["action"].tolist()
    ends = [*times[1:].tolist(), float(t[-1])]
    out: dict[str, list[float]] = {"sidewalk": [], "crossing": []}
    for t0, t1, a in zip(times.tolist(), ends, acts, strict=True):
        if a == "wait":
            continue
        sel = np.flatnonzero((t >= t0) & (t < t1))
        if len(sel) < 2 * edge_samples + 2:
            continue
        a_i, b_i = sel[:edge_samples], sel[-edge_samples:]
        dx = x[b_i].mean() - x[a_i].mean()
        dy = y[b_i].mean() - y[a_i].mean()
        dt = t[b_i].mean() - t[a_i].mean()
        if dt <= 0.5:
            continue
        key = "crossing" if a == "cross" else "sidewalk"
        out[key].append(float(np.hypot(dx, dy) / dt))
    return out


def run_study(n_participants: int, seed: int, workers: int = 1,
              conditions: tuple[str, ...] = ("defensive", "normal", "aggressive"),
              ) -> tuple[pd.DataFrame, list[dict[str, Any]], dict[str, list[float]]]:
    """Simulate in memory; return truth gaps (all sessions), summaries and segment speeds."""
    specs = study_specs(n_participants, seed, conditions)
    res = map_tasks(_one, specs, workers=workers)
    gaps = pd.concat([r[0] for r in res], ignore_index=True)
    speeds: dict[str, list[float]] = {"sidewalk": [], "crossing": []}
    for r in res:
        for k in speeds:
            speeds[k].extend(r[2][k])
    return gaps, [r[1] for r in res], speeds


def classifier_f1(gaps: pd.DataFrame, seeds: int = 3) -> dict[str, float]:
    """F1 of a tuned cubic SVM and of logistic regression on truth gaps (see module doc)."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.metrics import f1_score
    from sklearn.model_selection import GridSearchCV, GroupKFold, train_test_split
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC

    X = gaps[list(GAP_FEATURES)].to_numpy(dtype=np.float64)
    y = gaps["accepted"].to_numpy(dtype=bool)
    svm = GridSearchCV(make_pipeline(StandardScaler(), SVC(kernel="poly", degree=3)),
                       {"svc__C": [0.1, 1.0, 10.0], "svc__coef0": [0.0, 1.0]},
                       scoring="f1", cv=3)
    lr = make_pipeline(StandardScaler(), LogisticRegression())
    f_svm, f_lr = [], []
    for s in range(seeds):
        Xtr, Xte, ytr, yte = train_test_split(X, y, test_size=0.2, stratify=y, random_state=s)
        f_svm.append(f1_score(yte, svm.fit(Xtr, ytr).predict(Xte)))
        f_lr.append(f1_score(yte, lr.fit(Xtr, ytr).predict(Xte)))
    f_grp = []
    for tr, te in GroupKFold(5).split(X, y, gaps["participant_id"]):
        f_grp.append(f1_score(y[te], svm.fit(X[tr], y[tr]).predict(X[te])))
    return {"svm_f1_random": float(np.mean(f_svm)), "svm_f1_random_sd": float(np.std(f_svm)),
            "logreg_f1_random": float(np.mean(f_lr)),
            "svm_f1_participant": float(np.mean(f_grp)),
            "oracle_f1_p_gt_0.5": float(f1_score(y, gaps["p_accept"] > 0.5))}


def feature_comparison(sim: pd.DataFrame, real: pd.DataFrame) -> pd.DataFrame:
    """Quantiles (10/50/90 %) and means of each feature, accepted and rejected, sim vs real."""
    rows = []
    for feat in GAP_FEATURES:
        for acc in (True, False):
            row: dict[str, Any] = {"feature": feat, "gaps": "accepted" if acc else "rejected"}
            for name, df in (("sim", sim), ("real", real)):
                v = df.loc[df["accepted"].astype(bool) == acc, feat].dropna().to_numpy()
                q = np.quantile(v, [0.1, 0.5, 0.9]) if len(v) else [np.nan] * 3
                row[f"{name} mean"] = float(np.mean(v)) if len(v) else np.nan
                row[f"{name} p10"], row[f"{name} p50"], row[f"{name} p90"] = (float(x) for x in q)
            rows.append(row)
    return pd.DataFrame(rows)


def report(n_participants: int, seed: int, workers: int,
           real_csv: str | None) -> tuple[dict[str, Any], pd.DataFrame | None]:
    """Everything the module prints, as a dict (and the comparison table when ``real_csv``)."""
    gaps, summaries, speeds = run_study(n_participants, seed, workers)
    waits = np.asarray([w for s in summaries for w in s["wait_times_s"]])
    acc = gaps[gaps["accepted"]]
    out: dict[str, Any] = {
        "participants": n_participants, "seed": seed,
        "sidewalk_speed_mps": float(np.mean(speeds["sidewalk"])),
        "crossing_speed_mps": float(np.mean(speeds["crossing"])),
        "crossing_speed_range_mps": [float(np.min(speeds["crossing"])),
                                     float(np.max(speeds["crossing"]))],
        "crossings": int(sum(s["crossings"] for s in summaries)),
        "gaps": len(gaps), "accepted": int(gaps["accepted"].sum()),
        "accepted_share": float(gaps["accepted"].mean()),
        "wait_kerb_to_cross_median_s": float(np.median(waits)),
        "wait_kerb_to_cross_mean_s": float(np.mean(waits)),
        "wait_kerb_to_cross_max_s": float(np.max(waits)),
        "wait_at_accepted_gap_median_s": float(acc["wait_time_s"].median()),
        "wait_at_accepted_gap_mean_s": float(acc["wait_time_s"].mean()),
        "accepted_expected_gap_s": {
            "mean": float((acc["av_distance_m"] / acc["av_speed_mps"]).mean()),
            "p10": float((acc["av_distance_m"] / acc["av_speed_mps"]).quantile(0.1)),
            "p50": float((acc["av_distance_m"] / acc["av_speed_mps"]).quantile(0.5)),
            "p90": float((acc["av_distance_m"] / acc["av_speed_mps"]).quantile(0.9))},
        "per_condition": {c: {"gaps": len(d), "accepted_share": float(d["accepted"].mean())}
                          for c, d in gaps.groupby("condition")},
        "conflicts": int(sum(s["conflicts"] for s in summaries)),
        "queue_clamps": int(sum(s["queue_clamps"] for s in summaries)),
        "blocked_spawns": int(sum(s["blocked_spawns"] for s in summaries)),
    }
    out.update(classifier_f1(gaps))
    comp = None
    if real_csv:
        real = pd.read_csv(real_csv)
        real["accepted"] = real["accepted"].astype(str).str.lower().isin(["true", "1"])
        comp = feature_comparison(gaps, real)
    return out, comp


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description="Simulator calibration report")
    ap.add_argument("--participants", type=int, default=30)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--real", default=None, help="real gaps table for the comparison")
    ap.add_argument("--markdown", default=None, help="write the comparison table here")
    args = ap.parse_args(argv)
    out, comp = report(args.participants, args.seed, args.workers, args.real)
    for k, v in out.items():
        print(f"{k}: {v}")
    if comp is not None:
        md = comp.to_markdown(index=False, floatfmt=".2f") if _has_tabulate() else \
            comp.round(2).to_string(index=False)
        print(md)
        if args.markdown:
            with open(args.markdown, "w", encoding="utf-8") as fh:
                fh.write(md + "\n")


def _has_tabulate() -> bool:
    try:
        import tabulate  # noqa: F401
    except ImportError:
        return False
    return True


if __name__ == "__main__":
    main()
