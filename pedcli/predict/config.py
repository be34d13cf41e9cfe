"""The options of the ``predict`` stage in one object, checked once."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from pedcli.errors import ParameterError
from pedcli.options import check_option
from pedcli.predict.hybrid import HybridParams
from pedcli.predict.origins import OriginParams
from pedcli.predict.tracking import IMPLEMENTATIONS, TrackingParams

MODELS = ("cv", "hybrid")


@dataclass(frozen=True)
class PredictConfig:
    """What ``pedcli predict`` was asked: the gap model (a ``gap_model.skops`` file or its
    folder; ``None``: the shipped default), the predictors, the horizon grid (seconds), the
    sampled futures K per origin, the seed, the engine and the Kalman filter implementation.

    :meth:`check` is the only validation (errors name the command-line option).
    """

    model: str | Path | None = None
    models: tuple[str, ...] = ("hybrid", "cv")
    horizon_s: float = 10.0
    dt_s: float = 0.1
    stride_s: float = 1.0
    history_s: float = 1.0
    samples: int = 5
    seed: int = 0
    workers: int = 1
    dask_address: str | None = None
    tracking: TrackingParams = field(default_factory=TrackingParams)

    def check(self) -> PredictConfig:
        """This config with ``models`` stripped and de-duplicated; ParameterError if any
        option is out of range."""
        models = tuple(dict.fromkeys(m.strip() for m in self.models))
        bad = [m for m in models if m not in MODELS]
        if bad or not models:
            raise ParameterError(f"--models: unknown model(s) {', '.join(bad) or '(none)'}; "
                                 f"expected a comma-separated subset of {', '.join(MODELS)}")
        for name, value in (("--horizon-s", self.horizon_s), ("--dt-s", self.dt_s),
                            ("--stride-s", self.stride_s), ("--history-s", self.history_s),
                            ("--samples", self.samples), ("--seed", self.seed),
                            ("--workers", self.workers)):
            check_option(name, value)  # finite and in range (pedcli.options.BOUNDS)
        # what the ranges cannot say: the horizon is a whole number of steps, at least one
        dt, horizon = self.dt_s, self.horizon_s
        if horizon < dt:
            raise ParameterError(f"--horizon-s {horizon} must be at least --dt-s {dt}")
        if abs(horizon / dt - round(horizon / dt)) > 1e-6:
            raise ParameterError(f"--horizon-s {horizon} is not a whole number of --dt-s {dt}")
        if self.tracking.implementation not in IMPLEMENTATIONS:
            raise ParameterError(f"--tracker {self.tracking.implementation!r}: expected one of "
                                 f"{', '.join(IMPLEMENTATIONS)}")
        return replace(self, models=models)

    @property
    def origins(self) -> OriginParams:
        return OriginParams(horizon_s=self.horizon_s, dt_s=self.dt_s, stride_s=self.stride_s,
                            history_s=self.history_s)

    @property
    def hybrid(self) -> HybridParams:
        return HybridParams(dt_s=self.dt_s, n_steps=self.origins.n_steps,
                            n_samples=self.samples)

    def params(self, model_path: Path | None, model_hash: str | None) -> dict[str, Any]:
        """The ``params.json`` block of a run with this config (without library versions)."""
        op = self.origins
        return {
            "protocol": {"dt_s": self.dt_s, "horizon_s": self.horizon_s,
                         "stride_s": self.stride_s, "history_s": self.history_s,
                         "samples": self.samples, "seed": self.seed,
                         "models": list(self.models)},
            "model_file": model_path.name if model_path else None,
            "model_sha256": model_hash,
            "tracking": asdict(self.tracking),
            "origins": {"max_age_s": op.max_age_s, "max_vehicles": op.max_vehicles,
                        "feature_window_s": op.feature_window_s},
            "hybrid": asdict(self.hybrid),
        }
