# Shipped reference: Brewer et al. (2006) pedestrian gap-acceptance logit (format: docs/references.md)
format: pedcli-reference/1
name: brewer2006
kind: acceptance_curve
label: Brewer et al. 2006 (logit, HDV)
citation: >-
  Brewer, M. A., Fitzpatrick, K., Whitacre, J. A., & Lord, D. (2006). Exploration of
  pedestrian gap-acceptance behavior at selected locations. Transportation Research Record,
  1982, 132-140.
obtained: parametric
source: >-
  Logit coefficients (6.2064 and -0.9420 per second of gap, written p_stop = sigmoid(6.2064 -
  0.9420 gap), p_go = 1 - p_stop) as reproduced by public pedestrian simulators (e.g. the
  BrewerGapModel of the open-source CARLA pedestrian simulator
  adhocmaster/carla-jaywalker-experiments, agents/pedestrians/gap_models/BrewerGapModel.py).
  Here p_go = 1 / (1 + exp(-(-6.2064 + 0.9420 gap))), the same curve. They were NOT read from
  the original paper by the pedcli authors; check them against the paper before citing numbers
  derived from them.
units: s
measure: gap acceptance probability (P(accept | gap size))
measure_definition: >-
  P(accept | gap) for a gap (s) between vehicles offered to a pedestrian waiting to cross,
  from a logit model of observed accept / reject decisions at real-world (human-driven
  vehicle) crossings. It is not the distribution of accepted gaps (that is the offered-gap
  density times this curve, so it depends on the traffic offered); pedcli compares it with a
  logit fitted to a study's evaluated gaps, curve against curve.
model:
  family: logit
  formula: "P(accept | gap_s) = 1 / (1 + exp(-(intercept + slope * gap_s)))"
  intercept: -6.2064
  slope: 0.9420
notes: >-
  The gap accepted half of the time is 6.2064 / 0.9420 = 6.59 s; the curve rises from 10 % to
  90 % between 4.26 s and 8.92 s.
site: real-world crossings studied by Brewer et al. (2006); see the citation
