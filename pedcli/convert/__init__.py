"""Adapters that turn public pedestrian datasets into pedcli's CSV sessions (the log contract).

- :mod:`pedcli.convert.dut`: the DUT crosswalk drone clips (Yang et al., IEEE IV 2019).
- :mod:`pedcli.convert.geometry`: the DUT site's crosswalk geometry, measured per clip from the
  background image and the pixel-to-metre ratio, and its check against the trajectories.
- :mod:`pedcli.convert.overlay`: a figure of a clip's trajectories and measured geometry drawn
  on its background image (to check both by eye).
"""
