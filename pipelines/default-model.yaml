# The gap model pedcli ships (pedcli/data/default_gap_model.skops), used by `pedcli predict`
# when no --model is given. Rebuild it with
#   pedcli run pipelines/default-model.yaml
#   cp results/default-model/model/gap_model.skops pedcli/data/default_gap_model.skops
# It is trained on a simulated 30-participant study with its own seed (2021), so studies
# simulated with other seeds (the paper pipeline uses 2020) are held out from it.
description: >-
  Simulated 30-participant study (seed 2021) -> ingest -> features -> cubic SVM with Platt
  scaling and the t_cross / v_start distributions -> gap_model.skops (the default model).
work: results/default-model
vars:
  participants: 30
  seed: 2021
  workers: 2          # train's tasks on 2 processes (outputs identical to 1)
stages:
  simulate:
    command: simulate --out ${out}
    out: ${work}/logs
    params:
      participants: ${participants}
      seed: ${seed}
      format: mcap
  ingest:
    command: ingest ${work}/logs --out ${out}
    out: ${work}/tracks
    deps: ["${work}/logs"]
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
      models: svm
      no-ranking: true
      workers: ${workers}
