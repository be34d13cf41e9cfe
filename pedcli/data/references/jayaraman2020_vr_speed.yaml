# Shipped reference: the walking speeds Jayaraman et al. (2020) report for their own VR study
format: pedcli-reference/1
name: jayaraman2020_vr_speed
kind: walking_speed
label: paper's VR study, AV (Jayaraman et al. 2020)
citation: >-
  Jayaraman, S. K., Tilbury, D. M., Yang, X. J., Pradhan, A. K., & Robert, L. P. (2020).
  Analysis and prediction of pedestrian crosswalk behavior during automated vehicle
  interactions. IEEE ICRA 2020, section V-C (2) and Fig. 5b.
obtained: tabulated
source: >-
  Section V-C (2): "1.68 m/s while crossing compared to 1.52 m/s while on sidewalk" in the
  immersive virtual environment study with automated vehicles (30 participants).
units: m/s
measure: mean walking speed on the sidewalk and while crossing
measure_definition: >-
  Speed from finite differences of positions smoothed by a moving average, averaged on the
  sidewalk (approach and walk away) and while crossing, in the paper's VR study.
speeds_mps:
  sidewalk: 1.52
  crossing: 1.68
notes: >-
  Not a human-driven-vehicle reference: the result pedcli's reproduction of the study should
  come close to. The authors' material gives a crossing speed range of 0.40-3.29 m/s.
site: virtual two-lane mid-block crosswalk with automated vehicles
