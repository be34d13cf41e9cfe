# sample_logs/ through every stage and the report, in under 2 minutes (CI runs it):
#   pedcli run pipelines/smoke.yaml
description: sample_logs -> ingest -> features -> train -> predict -> evaluate -> compare -> report
work: results/smoke
vars:
  logs: sample_logs
  seed: 7
stages:
  ingest:
    command: ingest ${logs} --out ${out}
    out: ${work}/tracks
    deps: ["${logs}"]
    outputs: [pedestrians.parquet, vehicles.parquet, gaze.parquet, sessions.parquet,
              ingest_report.json]
  features:
    command: features ${work}/tracks --out ${out}
    out: ${work}/features
    deps: ["${work}/tracks"]
    outputs: [actions.parquet, gaps.parquet, crossings.parquet, features_report.json,
              params.json]
  train:
    command: train ${work}/features/gaps.parquet --out ${out}
    out: ${work}/model
    deps: ["${work}/features/gaps.parquet"]
    params:
      split: random
      seed: ${seed}
      test-size: 0.2
    outputs: [classifier_metrics.json, classifier_metrics.csv, feature_ranking.csv,
              feature_ranking.json, reliability_diagram.png, gap_model.skops, params.json]
  predict:
    command: predict ${work}/tracks --model ${work}/model --out ${out}
    out: ${work}/predictions
    deps: ["${work}/tracks", "${work}/model/gap_model.skops"]
    params:
      horizon-s: 10
      dt-s: 0.1
      seed: ${seed}
    outputs: [predictions.parquet, params.json]
  evaluate:
    command: evaluate ${work}/predictions --out ${out}
    out: ${work}/evaluation
    deps: ["${work}/predictions"]
    outputs: [trajectory_metrics.json, trajectory_metrics.csv,
              trajectory_metrics_by_state.json, trajectory_metrics_by_state.csv,
              error_vs_horizon.png, error_by_state.png, params.json]
  compare:
    command: compare ${work}/features --out ${out}
    out: ${work}/comparison
    deps: ["${work}/features"]
    outputs: [comparison.json, comparison.csv, walking_speed.csv, gap_cdf.png,
              walking_speed.png, params.json]
  report:
    command: >-
      report ${work}/tracks ${work}/features ${work}/model ${work}/evaluation
      ${work}/comparison --out ${out}
    out: ${work}/report
    deps: ["${work}/tracks", "${work}/features", "${work}/model", "${work}/evaluation",
           "${work}/comparison"]
    outputs: [report.md, report.html, params.json]
