"""Crossing behaviour against human-driven-vehicle references (paper section V-C, Fig. 5).

``run_compare`` is the ``pedcli compare`` stage; ``compare_crossings`` the same on a table in
memory. Reference curves are YAML data files (:mod:`pedcli.compare.references`).
"""

from pedcli.compare.distributions import Binning
from pedcli.compare.references import (
    GapCdfReference,
    SpeedReference,
    load_reference,
    load_references,
    shipped_reference_names,
)
from pedcli.compare.stage import Comparison, compare_crossings, run_compare

__all__ = [
    "Binning",
    "Comparison",
    "GapCdfReference",
    "SpeedReference",
    "compare_crossings",
    "load_reference",
    "load_references",
    "run_compare",
    "shipped_reference_names",
]
