"""Behaviour extraction: action labels, traffic gaps, crossings and the Table II features.

Modules: :mod:`~pedcli.features.kinematics` (causal velocities), :mod:`~pedcli.features.guards`
(the paper's guards g1..g4), :mod:`~pedcli.features.actions` (labelling along tracks),
:mod:`~pedcli.features.gaps` (gap starts and Table II features), :mod:`~pedcli.features.crossings`
and :mod:`~pedcli.features.stage` (the ``features`` stage).
"""
