# The paper's whole study (Jayaraman et al. 2020): simulate the 30-participant VR study,
# then every stage, then the report.   pedcli run pipelines/paper.yaml
# Override with --set, e.g. --set seed=7 or --set train.repeats=10 (see docs/pipelines.md).
description: >-
  Simulated 30-participant study -> ingest -> features -> gap-acceptance models
  (the paper's random 80/20 split, and split by participant) -> hybrid vs constant-velocity
  trajectory prediction -> evaluation -> comparison with HDV references -> report.
work: results/paper
vars:
  participants: 30
  seed: 2020
  horizon_s: 10
  dt_s: 0.1
stages:
  simulate:
    description: the VR study, 30 participants x 3 driving behaviours, seeded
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
    description: Table III and IV under the paper's protocol (stratified random 80/20)
    command: train ${work}/features/gaps.parquet --out ${out}
    out: ${work}/model
    deps: ["${work}/features/gaps.parquet"]
    params:
      split: random
      seed: ${seed}
      test-size: 0.2
      repeats: 5
  train-participant:
    description: the same models, split by participant (no participant in train and test)
    command: train ${work}/features/gaps.parquet --out ${out}
    out: ${work}/model-participant
    deps: ["${work}/features/gaps.parquet"]
    params:
      split: participant
      seed: ${seed}
  predict:
    # The gap model of the automaton is pedcli's default one (trained on a different
    # simulated study, seed 2021; see pipelines/default-model.yaml), not ${work}/model: that
    # one saw 80 % of this study's gaps, so trajectory errors at those gaps would be
    # optimistic. (With --set seed=2021 the two studies would coincide.) The model ships
    # with pedcli, whose version is part of every stage's configuration.
    command: predict ${work}/tracks --out ${out}
    out: ${work}/predictions
    deps: ["${work}/tracks"]
    params:
      horizon-s: ${horizon_s}
      dt-s: ${dt_s}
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
      report ${work}/tracks ${work}/features ${work}/model ${work}/model-participant
      ${work}/evaluation ${work}/comparison --out ${out}
    out: ${work}/report
    deps: ["${work}/tracks", "${work}/features", "${work}/model", "${work}/model-participant",
           "${work}/evaluation", "${work}/comparison"]
