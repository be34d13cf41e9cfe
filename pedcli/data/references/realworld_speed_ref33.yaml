# Shipped reference: real-world walking speeds quoted by Jayaraman et al. (2020) from its [33]
format: pedcli-reference/1
name: realworld_speed_ref33
kind: walking_speed
label: real world, HDV (paper's [33])
citation: >-
  Reference [33] of Jayaraman, S. K., Tilbury, D. M., Yang, X. J., Pradhan, A. K., &
  Robert, L. P. (2020). Analysis and prediction of pedestrian crosswalk behavior during
  automated vehicle interactions. IEEE ICRA 2020. Numbers as quoted in section V-C of that paper.
obtained: tabulated
source: >-
  Section V-C (2) of Jayaraman et al. (2020): "Pedestrians tend to walk faster while crossing
  (1.58 m/s) [33] than on sidewalks (1.48 m/s)". Not read from [33] itself.
units: m/s
measure: mean walking speed on the sidewalk and while crossing
measure_definition: >-
  Mean pedestrian walking speed (m/s) on the sidewalk (approaching and walking away) and on
  the crosswalk while crossing, at real-world crossings with human-driven vehicles.
speeds_mps:
  sidewalk: 1.48
  crossing: 1.58
notes: >-
  The authors' released plotting code uses 1.40 m/s for the real-world sidewalk speed where the
  paper's text says 1.48 m/s; the text's value is used here.
site: two-lane uncontrolled mid-block crossing (as the paper chose its references)
