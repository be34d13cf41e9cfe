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
  features:
    command: features ${work}/tracks --out ${out}
    out: ${work}/features
    deps: ["${work}/tracks"]
  train:
    command: train ${work}/features/gaps.parquet --out ${out}
    out: ${work}/model
    deps: ["${work}/features/gaps.parquet"]
    params:
      split: random
      seed: ${seed}
      test-size: 0.2
  predict:
    command: predict ${work}/tracks --model ${work}/model --out ${out}
    out: ${work}/predictions
    deps: ["${work}/tracks", "${work}/model/gap_model.skops"]
    params:
      horizon-s: 10
      dt-s: 0.1
      seed: ${seed}
  evaluate:
    command: evaluate ${work}/predictions --out ${out}
    out: ${work}/evaluation
    deps: ["${work}/predictions"]
  compare:
    command: compare ${work}/features --out ${out}
    out: ${work}/comparison
    deps: ["${work}/features"]
  report:
    command: >-
      report ${work}/tracks ${work}/features ${work}/model ${work}/evaluation
      ${work}/comparison --simulated ${work} --out ${out}
    out: ${work}/report
    deps: ["${work}/tracks", "${work}/features", "${work}/model", "${work}/evaluation",
           "${work}/comparison"]
