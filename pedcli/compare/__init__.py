"""Crossing behaviour against human-driven-vehicle references (paper section V-C, Fig. 5).

``run_compare`` is the ``pedcli compare`` stage (its options: :class:`CompareConfig`);
``compare_study`` the same on tables in memory (:class:`Study`). Reference curves are YAML
data files (:mod:`pedcli.compare.references`).
"""

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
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

# each name's module, imported on first use: a module of the package alone (the report reads
# pedcli.compare.result) then does not import the stage's libraries (scipy, scikit-learn,
# matplotlib, pandas)
_WHERE = {
    "CompareConfig": "config", "Binning": "distributions",
    "AcceptanceCurveReference": "references", "GapCdfReference": "references",
    "SpeedReference": "references", "load_reference": "references",
    "load_references": "references", "shipped_reference_names": "references",
    "Comparison": "stage", "Study": "stage", "compare_study": "stage", "load_study": "stage",
    "run_compare": "stage",
}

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


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        import importlib

        return getattr(importlib.import_module(f"pedcli.compare.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'pedcli.compare' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_WHERE])
