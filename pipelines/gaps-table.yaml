# Train and rank the gap-acceptance models on a gaps table you give:
#   pedcli run pipelines/gaps-table.yaml --set gaps=../shared/data/vavi/vavi_gaps_p01-p10.csv
# The table is CSV or Parquet in the gaps-table layout of DESIGN.md. Change the work folder
# per table (--set work=results/vavi) to keep results of several tables apart.
description: >-
  Tables III and IV (classifier metrics, drop-column feature ranking, reliability diagram)
  on a given gaps table, under the paper's random 80/20 split, split by participant and by
  crossing (the authors' protocol; needs crossing_id).
work: results/gaps-table
vars:
  gaps: null          # required: --set gaps=PATH
  seed: 2020
  repeats: 5
  workers: 2          # train's tasks on 2 processes (outputs identical to 1)
stages:
  train:
    command: train ${gaps} --out ${out}
    out: ${work}/model
    deps: ["${gaps}"]
    params:
      split: random
      seed: ${seed}
      test-size: 0.2
      repeats: ${repeats}
      workers: ${workers}
  train-participant:
    command: train ${gaps} --out ${out}
    out: ${work}/model-participant
    deps: ["${gaps}"]
    params:
      split: participant
      seed: ${seed}
      workers: ${workers}
  train-crossing:
    command: train ${gaps} --out ${out}
    out: ${work}/model-crossing
    deps: ["${gaps}"]
    params:
      split: crossing
      seed: ${seed}
      workers: ${workers}
  report:
    command: report ${work}/model ${work}/model-participant ${work}/model-crossing --out ${out}
    out: ${work}/report
    deps: ["${work}/model", "${work}/model-participant", "${work}/model-crossing"]
