# Shipped reference: Brewer et al. (2006) pedestrian critical-gap curve (format: docs/references.md)
format: pedcli-reference/1
name: brewer2006
kind: gap_cdf
label: Brewer et al. 2006 (logit, HDV)
citation: >-
  Brewer, M. A., Fitzpatrick, K., Whitacre, J. A., & Lord, D. (2006). Exploration of
  pedestrian gap-acceptance behavior at selected locations. Transportation Research Record,
  1982, 132-140.
obtained: parametric
source: >-
  Logit coefficients (intercept 6.2064, slope -0.9420 per second of gap) as reproduced by public
  pedestrian simulators (e.g. the BrewerGapModel of the open-source CARLA pedestrian simulator
  adhocmaster/carla-jaywalker-experiments, agents/pedestrians/gap_models/BrewerGapModel.py:
  p_stop = sigmoid(6.2064 - 0.9420 gap), p_go = 1 - p_stop). They were NOT read from the
  original paper by the pedcli authors; check them against the paper before citing numbers
  derived from them.
units: s
measure: critical gap (probability that a gap of a given length is accepted)
measure_definition: >-
  P(accept | gap) for a gap (s) between vehicles offered to a pedestrian waiting to cross,
  from a logit model of observed accept/reject decisions at real-world (human-driven vehicle)
  crossings. Read as the cumulative distribution of the pedestrians' critical gap:
  P(critical gap <= g) = P(accept | gap = g). It is not the distribution of accepted gaps;
  comparing the two is what the comparison with this reference does, as Fig. 5a of
  Jayaraman et al. (2020) compares against a real-world curve.
model:
  family: logistic_cdf
  formula: "P(accept | gap_s) = 1 - 1/(1 + exp(-(intercept + slope * gap_s)))"
  intercept: 6.2064
  slope: -0.9420
notes: >-
  A logistic CDF with location 6.2064/0.9420 = 6.59 s (the gap accepted half of the time) and
  scale 1/0.9420 = 1.06 s. Its 0.20 % of mass below 0 s is cut off and the curve renormalised.
site: real-world crossings studied by Brewer et al. (2006); see the citation
