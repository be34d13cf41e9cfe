"""The options of the ``compare`` stage in one object, checked once."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pedcli.compare import distributions as dist
from pedcli.errors import ParameterError
from pedcli.options import check_option


@dataclass(frozen=True)
class CompareConfig:
    """What ``pedcli compare`` was asked: the references (shipped names or YAML paths;
    ``None``: every shipped reference), the human-driven-vehicle study's features folder
    (``hdv``), the bootstrap's seed and replicates, the KL bins (seconds, smoothing
    ``epsilon``), and whether the study is ``simulated`` (labelled so in every output even
    when its features report saw no simulator truth).

    :meth:`check` is the only validation (errors name the command-line option).
    """

    references: Sequence[str | Path] | None = None
    hdv: str | Path | None = None
    seed: int = 0
    bootstrap: int = 1000
    bin_width_s: float = dist.DEFAULT_BIN_WIDTH_S
    max_gap_s: float = dist.DEFAULT_MAX_GAP_S
    epsilon: float = dist.DEFAULT_EPSILON
    simulated: bool = False

    def check(self) -> CompareConfig:
        """This config; ParameterError if an option is out of range or the bins do not fit."""
        for name, value in (("--seed", self.seed), ("--bootstrap", self.bootstrap),
                            ("--bin-width", self.bin_width_s), ("--max-gap", self.max_gap_s)):
            check_option(name, value)  # finite and in range (pedcli.options.BOUNDS)
        if any(not str(r).strip() for r in self.references or ()):
            raise ParameterError("--reference: an empty name (an unset shell variable?); give "
                                 "a shipped reference name or a YAML file")
        self.binning  # noqa: B018 (Binning checks the bins fit)
        return self

    @property
    def binning(self) -> dist.Binning:
        return dist.Binning(self.bin_width_s, self.max_gap_s, self.epsilon)

    def parameters(self, reference_names: list[str]) -> dict[str, Any]:
        """comparison.json's ``parameters`` (the references by name)."""
        return {"seed": self.seed, "bootstrap": self.bootstrap,
                "bin_width_s": self.bin_width_s, "max_gap_s": self.max_gap_s,
                "epsilon": self.epsilon, "hdv": None if self.hdv is None else Path(self.hdv).name,
                "references": reference_names}
