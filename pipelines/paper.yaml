# The paper (Jayaraman et al. 2020) on real data first, then the simulated study as a check of
# the pipeline:   pedcli run pipelines/paper.yaml
# Real data: the paper's VR gap table and the DUT drone clips, looked for in ../shared/data
# beside the repository (--set vavi=PATH --set dut=PATH to point elsewhere).
# Override with --set, e.g. --set seed=7 or --set sim-train.repeats=10 (docs/pipelines.md).
description: >-
  Real data: Table III on the VR gap table under the paper's random 80/20 split (10 seeds),
  split by participant and by crossing, with the released wait column and its causal
  correction; trajectory prediction (hybrid automaton vs constant velocity) on the DUT clips.
  Simulated study (10 participants) as a pipeline check: ingest, features, Table III, prediction,
  evaluation; its AV gaps against the DUT clips' human-driven cars and the HDV references.
  One report.
work: results/paper
vars:
  vavi: ../shared/data/vavi/vavi_gaps_p01-p10.csv
  dut: ../shared/data/dut
  # the simulated study checks every stage; 10 participants keep the main job at 2-3 min on
  # 2 cores (the simulator's realism is measured on 30: python -m pedcli.simulate.realism)
  participants: 10
  seed: 2020
  repeats: 10
  horizon_s: 10
  dut_horizon_s: 5
  dt_s: 0.1
# Only vr-random's gap_model.skops is read (by dut-predict; sim-predict uses pedcli's default
# model): the other train stages run with no-model (their Table III is the same; pedcli knows
# that train --no-model writes no model file, so their outputs need no list).
# Up to two stages run at once (docs/pipelines.md); among the stages ready to run the earliest
# in this file starts first, so the simulated study, the longest chain, comes first here.
# The report shows the real data first.
jobs: 2
stages:
  # ---------------------------------------------------------------- simulated: pipeline check
  sim:
    description: the VR study simulated, 3 driving behaviours per participant, seeded
    command: simulate --out ${out}
    out: ${work}/sim/logs
    params: {participants: "${participants}", seed: "${seed}", format: mcap}
  sim-ingest:
    command: ingest ${work}/sim/logs --out ${out}
    out: ${work}/sim/tracks
    deps: ["${work}/sim/logs"]
  sim-features:
    command: features ${work}/sim/tracks --out ${out}
    out: ${work}/sim/features
    deps: ["${work}/sim/tracks"]
  sim-train:
    description: Table III on the simulated gaps (a check of the pipeline, not evidence)
    command: train ${work}/sim/features/gaps.parquet --out ${out}
    out: ${work}/sim/model
    deps: ["${work}/sim/features/gaps.parquet"]
    params: {split: random, seed: "${seed}", test-size: 0.2, repeats: 5, no-ranking: true,
             no-model: true}
  sim-predict:
    # The automaton's gap model is pedcli's default one (trained on a different simulated
    # study, seed 2021; pipelines/default-model.yaml), not sim-train's: that one saw 80 % of
    # this study's gaps, so trajectory errors at those gaps would be optimistic.
    command: predict ${work}/sim/tracks --out ${out}
    out: ${work}/sim/predictions
    deps: ["${work}/sim/tracks"]
    params: {horizon-s: "${horizon_s}", dt-s: "${dt_s}", seed: "${seed}"}
  sim-evaluate:
    command: evaluate ${work}/sim/predictions --out ${out}
    out: ${work}/sim/evaluation
    deps: ["${work}/sim/predictions"]
  compare:
    description: >-
      simulated AV study against the DUT clips' human-driven cars and the HDV references
      (a demonstration of the like-for-like comparison: the AV side is simulated)
    command: compare ${work}/sim/features --hdv ${work}/dut/features --out ${out}
    out: ${work}/comparison
    deps: ["${work}/sim/features", "${work}/dut/features"]
    params: {seed: "${seed}"}
  # ---------------------------------------------------------------- real: VR gaps (Table III)
  vr-random:
    description: Table III and IV on the real VR gaps, the paper's random 80/20 split
    command: train ${vavi} --out ${out}
    out: ${work}/vr/model-random
    deps: ["${vavi}"]
    params: {split: random, seed: "${seed}", test-size: 0.2, repeats: "${repeats}"}
  vr-participant:
    description: the same models, 5 folds grouped by participant
    command: train ${vavi} --out ${out}
    out: ${work}/vr/model-participant
    deps: ["${vavi}"]
    params: {split: participant, seed: "${seed}", no-ranking: true, no-model: true}
  vr-crossing:
    description: the same models, 5 folds grouped by crossing (the authors' protocol)
    command: train ${vavi} --out ${out}
    out: ${work}/vr/model-crossing
    deps: ["${vavi}"]
    params: {split: crossing, seed: "${seed}", no-ranking: true, no-model: true}
  vr-random-causal:
    description: random 80/20 with the causal wait time (the released one sums to the gap end)
    command: train ${vavi} --out ${out}
    out: ${work}/vr/model-random-causal
    deps: ["${vavi}"]
    params: {split: random, seed: "${seed}", test-size: 0.2, repeats: "${repeats}",
             causal-wait: true, no-ranking: true, no-model: true}
  vr-participant-causal:
    command: train ${vavi} --out ${out}
    out: ${work}/vr/model-participant-causal
    deps: ["${vavi}"]
    params: {split: participant, seed: "${seed}", causal-wait: true, no-ranking: true,
             no-model: true}
  vr-crossing-causal:
    command: train ${vavi} --out ${out}
    out: ${work}/vr/model-crossing-causal
    deps: ["${vavi}"]
    params: {split: crossing, seed: "${seed}", causal-wait: true, no-ranking: true,
             no-model: true}
  # ---------------------------------------------------------------- real: DUT clips (Fig. 6)
  dut-convert:
    description: one CSV session per clip, crosswalk geometry measured from its image
    command: convert dut ${dut} --out ${out}
    out: ${work}/dut/logs
    deps: ["${dut}"]
  dut-ingest:
    command: ingest ${work}/dut/logs --out ${out}
    out: ${work}/dut/tracks
    deps: ["${work}/dut/logs"]
  dut-features:
    command: features ${work}/dut/tracks --out ${out}
    out: ${work}/dut/features
    deps: ["${work}/dut/tracks"]
  dut-predict:
    description: the automaton's gap model is the SVM fitted on the real VR gaps (vr-random)
    command: predict ${work}/dut/tracks --model ${work}/vr/model-random --out ${out}
    out: ${work}/dut/predictions
    deps: ["${work}/dut/tracks", "${work}/vr/model-random/gap_model.skops"]
    params: {horizon-s: "${dut_horizon_s}", dt-s: "${dt_s}", seed: "${seed}"}
  dut-evaluate:
    command: evaluate ${work}/dut/predictions --out ${out}
    out: ${work}/dut/evaluation
    deps: ["${work}/dut/predictions"]
  dut-breakdown:
    description: hybrid vs CV by horizon, origin state and predicted transition
    command: convert dut-breakdown ${work}/dut --out ${out}
    out: ${work}/dut/breakdown
    deps: ["${work}/dut/logs/convert_report.json", "${work}/dut/features",
           "${work}/dut/predictions", "${work}/dut/evaluation"]
    params:
      # the automaton's yield reaction time was chosen on clips 01-05 (pedcli/predict/
      # hybrid.py, HybridParams): the comparison is also given on clips 06-10 alone
      tuning-clips: dut-01,dut-02,dut-03,dut-04,dut-05
      quiet: true
  # ---------------------------------------------------------------- the report, real data first
  report:
    command: >-
      report ${work}/vr/model-random ${work}/vr/model-participant ${work}/vr/model-crossing
      ${work}/vr/model-random-causal ${work}/vr/model-participant-causal
      ${work}/vr/model-crossing-causal ${work}/dut/tracks ${work}/dut/features
      ${work}/dut/evaluation ${work}/dut/breakdown ${work}/sim/tracks ${work}/sim/features
      ${work}/sim/model ${work}/sim/evaluation ${work}/comparison --real ${work}/vr
      --real ${work}/dut --simulated ${work}/sim --out ${out}
    out: ${work}/report
    deps: ["${work}/vr/model-random", "${work}/vr/model-participant", "${work}/vr/model-crossing",
           "${work}/vr/model-random-causal", "${work}/vr/model-participant-causal",
           "${work}/vr/model-crossing-causal", "${work}/dut/tracks", "${work}/dut/features",
           "${work}/dut/evaluation", "${work}/dut/breakdown", "${work}/sim/tracks",
           "${work}/sim/features", "${work}/sim/model", "${work}/sim/evaluation",
           "${work}/comparison"]
