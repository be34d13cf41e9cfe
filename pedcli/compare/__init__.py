"""Crossing behaviour against human-driven-vehicle references (paper section V-C, Fig. 5).

``run_compare`` is the ``pedcli compare`` stage (its options: :class:`CompareConfig`);
``compare_study`` the same on tables in memory (:class:`Study`). Reference curves are YAML
data files (:mod:`pedcli.compare.references`).
"""

from pedcli.compare.config import CompareConfig
from pedcli.compare.distributions import Binning
from pedcli.compare.references import (
    AcceptanceCurveReference,
    GapCdfReference,
    SpeedReference,
    load_reference,
    load_references,
    shipped_reference_names,
)
from pedcli.compare.stage import Comparison, Study, compare_study, load_study, run_compare

__all__ = [
    "AcceptanceCurveReference",
    "Binning",
    "CompareConfig",
    "Comparison",
    "GapCdfReference",
    "SpeedReference",
    "Study",
    "compare_study",
    "load_reference",
    "load_references",
    "load_study",
    "run_compare",
    "shipped_reference_names",
]
