"""All parameters of the ``features`` stage in one record (written to ``params.json``)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from pedcli.errors import ParameterError
from pedcli.features.actions import LabelParams
from pedcli.features.guards import DEFAULT_THRESHOLDS, GuardThresholds
from pedcli.features.kinematics import VelocityParams


@dataclass(frozen=True)
class GapParams:
    """Gap detection and Table II feature windows (seconds, m/s).

    Attributes:
        gaze_window_s: gaze ratio window before the gap start (the paper: 1 s).
        gaze_max_hold_s: a gaze sample holds until the next one, at most this long
            (longer eye-tracker dropouts are not counted as looking anywhere).
        gaze_min_cover: the ratio is NaN (and counted) when tracked gaze samples cover less
            than this share of the window.
        gaze_min_confidence: gaze samples with a confidence below this are not tracked time.
        speed_window_s: pedestrian speed feature window (the paper: 1 s).
        speed_max_hold_s: a pedestrian sample's speed holds at most this long.
        max_stale_s: a vehicle or pedestrian sample older than this is not "current"
            (vehicles gone from the log are not the next approaching vehicle).
        wait_merge_s: two waits separated by less than this (without crossing) are one wait.
        start_speed_window_s: v_start is the mean speed over this first part of a crossing.
        stop_speed_mps: a vehicle below this speed has stopped.
        heading_window_s: a vehicle's direction of travel is the sign of its x displacement
            over this trailing window (one frame's step is noise for a slow car).
        require_next_vehicle: leave out gaps with no vehicle approaching (default: keep them
            with NaN AV distance and speed; they are counted either way).
    """

    gaze_window_s: float = 1.0
    gaze_max_hold_s: float = 0.1
    gaze_min_cover: float = 0.5
    gaze_min_confidence: float = 0.5
    speed_window_s: float = 1.0
    speed_max_hold_s: float = 0.25
    max_stale_s: float = 0.5
    wait_merge_s: float = 1.0
    start_speed_window_s: float = 1.0
    stop_speed_mps: float = 0.5
    heading_window_s: float = 1.0
    require_next_vehicle: bool = False


@dataclass(frozen=True)
class FeatureParams:
    """Everything that shapes the features stage's outputs."""

    guards: GuardThresholds = DEFAULT_THRESHOLDS
    velocity: VelocityParams = field(default_factory=VelocityParams)
    labels: LabelParams = field(default_factory=LabelParams)
    gaps: GapParams = field(default_factory=GapParams)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def check(self) -> FeatureParams:
        """Raise :class:`ParameterError` for impossible values; return self."""
        g = self.guards
        if not 0 < g.wait_speed_mps <= g.move_speed_mps:
            raise ParameterError("guards: need 0 < wait_speed_mps <= move_speed_mps, found "
                                 f"{g.wait_speed_mps} and {g.move_speed_mps}")
        if self.velocity.window_s <= 0 or self.velocity.min_samples < 2:
            raise ParameterError("velocity: window_s must be > 0 and min_samples >= 2")
        if self.labels.min_duration_s < 0:
            raise ParameterError("labels: min_duration_s must be >= 0")
        for name, val in asdict(self.gaps).items():
            if val < 0:
                raise ParameterError(f"gaps: {name} must be >= 0, found {val}")
        return self
