# Real-world validation on the DUT crosswalk clips (issue 9; docs/dut.md):
#   pedcli run pipelines/dut.yaml
# The ten drone clips of an unsignalized campus crosswalk (../shared/data/dut, not in this
# repository) -> CSV sessions with per-clip geometry -> ingest -> features -> hybrid vs
# constant-velocity prediction at horizons 1-5 s (the clips last 8-24 s) -> evaluation.
# The gap model is trained on the paper's own VR gaps (../shared/data/vavi), the study the
# hybrid model was built for; --set gaps=PATH trains it on another gaps table.
description: >-
  DUT real-world clips: convert (geometry measured per clip from the background images),
  ingest, features, gap model trained on the VR gaps, hybrid vs constant-velocity
  prediction (5 s horizon), evaluation overall and by the state at the origin, the breakdown
  by transition (pedcli convert dut-breakdown), report with a real-world section
  (results/dut/report).
work: results/dut
vars:
  dut: ../shared/data/dut
  gaps: ../shared/data/vavi/vavi_gaps_p01-p10.csv
  seed: 2020
  horizon_s: 5
  dt_s: 0.1
stages:
  convert:
    description: one CSV session per clip, crosswalk geometry measured from its image
    command: convert dut ${dut} --out ${out}
    out: ${work}/logs
    deps: ["${dut}"]
    params:
      overlays: true
    # the clips' sessions are found in the folder (their number is the data's); ingest
    # reads the folder, the report stands for the conversion
  ingest:
    command: ingest ${work}/logs --out ${out}
    out: ${work}/tracks
    deps: ["${work}/logs"]
  features:
    command: features ${work}/tracks --out ${out}
    out: ${work}/features
    deps: ["${work}/tracks"]
  train:
    description: the gap-acceptance model of the hybrid automaton, on the VR gaps
    command: train ${gaps} --out ${out}
    out: ${work}/model
    deps: ["${gaps}"]
    params:
      split: random
      seed: ${seed}
      models: svm          # the hybrid automaton needs the SVM only
      no-ranking: true     # Table IV is not needed here (pipelines/gaps-table.yaml has it)
  predict:
    command: predict ${work}/tracks --model ${work}/model --out ${out}
    out: ${work}/predictions
    deps: ["${work}/tracks", "${work}/model/gap_model.skops"]
    params:
      horizon-s: ${horizon_s}
      dt-s: ${dt_s}
      seed: ${seed}
  evaluate:
    command: evaluate ${work}/predictions --out ${out}
    out: ${work}/evaluation
    deps: ["${work}/predictions"]
  breakdown:
    description: hybrid vs CV by horizon, origin state and predicted transition; the goal check
    command: convert dut-breakdown ${work} --out ${out}
    out: ${work}/breakdown
    deps: ["${work}/logs/convert_report.json", "${work}/features", "${work}/predictions",
           "${work}/evaluation"]
    params:
      # the automaton's yield reaction time was chosen on these clips (pedcli/predict/
      # hybrid.py, HybridParams): the comparison is also given on clips 06-10 alone
      tuning-clips: dut-01,dut-02,dut-03,dut-04,dut-05
      quiet: true
  report:
    description: with the real-world section (from the breakdown)
    command: >-
      report ${work}/tracks ${work}/features ${work}/model ${work}/evaluation
      ${work}/breakdown --real ${work} --out ${out}
    out: ${work}/report
    deps: ["${work}/tracks", "${work}/features", "${work}/model", "${work}/evaluation",
           "${work}/breakdown"]
