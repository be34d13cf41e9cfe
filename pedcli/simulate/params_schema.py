"""JSON Schema of the simulator parameter file (``pedcli/data/simulator_params.json``).

Every parameter has its type and its range (units in the key names); ``_doc`` notes are
allowed anywhere; the fit records (``decision.fit`` and the other ``*_fit`` blocks) are
checked for what the simulator reads from them. Ranges ``[low, high]`` must also be
ordered (``x-ordered``, checked by :func:`problem`). ``pedcli/data/simulator_params.schema.json``
(packaged beside the parameters, for users) is generated from :data:`SCHEMA`
(``python -m pedcli.simulate.params_schema``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import jsonschema

from pedcli.simulate.scenario import CONDITIONS

SCHEMA_FILE = "simulator_params.schema.json"
N_COVARIATES = 12  # pedcli.simulate.fit_decision.COVARIATES


def num(lo: float, hi: float, integer: bool = False) -> dict[str, Any]:
    """A number in [lo, hi]."""
    return {"type": "integer" if integer else "number", "minimum": lo, "maximum": hi}


def pair(lo: float, hi: float, ordered: bool = True) -> dict[str, Any]:
    """Two numbers in [lo, hi] (a range [low, high] when ``ordered``)."""
    out: dict[str, Any] = {"type": "array", "items": num(lo, hi), "minItems": 2, "maxItems": 2}
    if ordered:
        out["x-ordered"] = True
    return out


def weights(n: int) -> dict[str, Any]:
    """``n`` non-negative weights."""
    return {"type": "array", "items": num(0.0, 1e6), "minItems": n, "maxItems": n}


def obj(props: dict[str, Any], extra: bool = False,
        optional: tuple[str, ...] = ()) -> dict[str, Any]:
    """An object with ``props`` (required unless ``optional``; ``_doc``-like notes
    allowed; other keys only when ``extra``)."""
    out: dict[str, Any] = {"type": "object", "required": [k for k in props if k not in optional],
                           "properties": props, "patternProperties": {"^_": {}}}
    if not extra:
        out["additionalProperties"] = False
    return out


PROB = num(0.0, 1.0)
STATES = ("approach", "wait", "wait_decided", "cross", "walkaway")

DECISION = obj({
    "fit": obj({"intercept": num(-50, 50),
                "coefficients": {"type": "array", "items": num(-50, 50),
                                 "minItems": N_COVARIATES, "maxItems": N_COVARIATES},
                "sigma_u": num(0, 10)}, extra=True),
    "delay_fit": obj({"shift_s": num(0, 30), "mean_excess_s": num(0, 60)}, extra=True),
    "calibration": obj({"offset": obj({"waiting": num(-20, 20), "approaching": num(-20, 20)}),
                        "delay_margin_s": num(0, 10),
                        "impatience_after_s": num(0, 1e4), "impatience_per_s": num(0, 10)}),
    "heldout_scale": obj({"scale": num(0, 20),
                          "sigma_u": obj({c: num(0, 10) for c in CONDITIONS}),
                          "sigma_session": num(0, 10)}, extra=True),
    "moment_fit": {"type": "object"},
}, optional=("moment_fit",))

WAITING = obj({
    "sway_speed_sd_mps": num(0, 1), "sway_tau_s": num(0.01, 60), "sway_return_s": num(0.01, 600),
    "step_rate_hz": num(0, 5), "step_length_range_m": pair(0, 3),
    "step_speed_range_mps": pair(0, 3), "step_kerb_prob": PROB, "kerb_min_m": num(0, 2),
    "decision_lead_range_s": pair(0, 10), "creep_prob": PROB,
    "creep_length_range_m": pair(0, 3), "creep_speed_range_mps": pair(0, 3),
})

ABORT = obj({
    "prob": PROB, "depth_range_m": pair(0, 6), "dwell_range_s": pair(0, 600),
    "drift_range_m": pair(0, 3), "speed_mps": num(0.05, 5), "accel_mps2": num(0.05, 20),
    "settle_s": num(0, 60),
})

PEDESTRIAN = obj({
    "sidewalk_speed_mean_mps": num(0.1, 4), "sidewalk_speed_between_sd_mps": num(0, 2),
    "sidewalk_speed_within_sd_mps": num(0, 2), "sidewalk_speed_between_clip_mps": pair(0.1, 5),
    "sidewalk_speed_clip_mps": pair(0.1, 5), "crossing_minus_sidewalk_mean_mps": num(-3, 3),
    "crossing_minus_sidewalk_between_sd_mps": num(0, 2),
    "crossing_speed_within_sd_mps": num(0, 2), "crossing_speed_between_clip_mps": pair(0.1, 5),
    "crossing_speed_clip_mps": pair(0.1, 5), "walk_offset_range_m": pair(0, 4),
    "wait_offset_between_m": pair(0, 4, ordered=False), "wait_offset_clip_m": pair(0, 4),
    "wait_offset_within_sd_m": num(0, 4), "wait_x_lognormal_m": pair(1e-3, 10, ordered=False),
    "wait_x_clip_m": pair(0, 10), "cross_drift_range_m": pair(0, 5),
    "far_offset_range_m": pair(0, 4), "accel_mps2": num(0.05, 20),
    "hurry_max_mps": num(0.1, 10), "hurry_horizon_s": num(0, 60), "hurry_min_time_s": num(0.01, 60),
    "hurry_min_vehicle_speed_mps": num(0, 40), "arrival_min_speed_mps": num(0.01, 5),
    "decel_mps2": num(0.05, 20), "approach_decel_mps2": num(0.05, 20),
    "approach_kerb_speed_mps": num(0, 3), "approach_accel_mps2": num(0.02, 20),
    "approach_drift_m": num(0.1, 50), "approach_steer_curb_m": num(0, 4),
    "approach_steer_max_slope": num(0, 10),
    "ball_pause_range_s": pair(0, 60), "set_off_max_wait_s": num(0, 600),
    "set_off_clear_s": pair(0, 10), "turn_s": num(0, 10),
    "gaze_vehicle_share_beta": pair(1e-3, 1e4, ordered=False), "waiting": WAITING,
    "cross_accel_range_mps2": pair(0.05, 20), "abort": ABORT,
})

GAZE = obj({
    "fixation_mean_s": num(0.01, 10), "fixation_shape": num(0.1, 100),
    "fixation_mean_factor": obj({s: num(0.01, 100) for s in STATES}),
    "second_vehicle_prob": PROB,
    # each state's vehicle share: the personal share x a factor, or fixed (one of the two,
    # checked by :func:`problem`)
    "vehicle_share_factor": obj({s: num(0, 10) for s in STATES}, optional=STATES),
    "vehicle_share_fixed": obj({s: PROB for s in STATES}, optional=STATES),
    "before_first_pass_vehicle_share": PROB,
    "other_targets": obj({s: weights(3) for s in STATES}),
    "confidence_range": pair(0, 1), "blink_rate_hz": num(0, 10),
    "blink_duration_s": pair(0, 2),
})

SENSORS = obj({
    "tracker_rate_hz_range": pair(1, 1000), "tracker_noise_sd_m": num(0, 1),
    "tracker_resolution_m": num(0, 0.1),
    "tracker_jitter_sd_s": num(0, 0.1), "tracker_drop_prob": num(0, 0.9),
    "eye_rate_hz_range": pair(1, 1000), "eye_jitter_sd_s": num(0, 0.1),
    "eye_drop_prob": num(0, 0.9), "vehicle_rate_hz": num(1, 1000),
    "vehicle_jitter_sd_s": num(0, 0.1), "vehicle_drop_prob": num(0, 0.9), "gaze": GAZE,
})

TASK = obj({
    "crossings": num(1, 1000, integer=True),
    "spawn_gaps_s": {"type": "array", "items": num(0.5, 600), "minItems": 1},
    "spawn_gap_probs": {"type": "array", "items": num(0, 1), "minItems": 1},
    "dt_s": num(0.001, 0.5), "warmup_s": num(0, 600), "end_pause_s": num(0, 600),
    "max_session_s": num(1, 1e6), "decision_zone_m": num(0, 100),
    "ball_distance_m": num(1, 100), "full_speed_mps": pair(0, 60, ordered=False),
})

SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "$id": f"https://pedcli.invalid/schemas/{SCHEMA_FILE}",
    "title": "pedcli simulator parameters",
    **obj({"decision": DECISION, "pedestrian": PEDESTRIAN, "sensors": SENSORS, "task": TASK}),
}

_VALIDATOR = jsonschema.Draft202012Validator(SCHEMA)


def _expected(schema: dict[str, Any]) -> str:
    t = schema.get("type")
    if t in ("number", "integer"):
        kind = "an integer" if t == "integer" else "a number"
        return f"{kind} in [{schema['minimum']:g}, {schema['maximum']:g}]"
    if t == "array":
        n = schema.get("minItems")
        fixed = n == schema.get("maxItems")
        return f"a list of {n if fixed else f'at least {n}'}" + (
            " [low, high] with low <= high" if schema.get("x-ordered") else "")
    return "an object"


def _ordered_problems(doc: Any, schema: dict[str, Any], where: str) -> str | None:
    """The first ``x-ordered`` pair whose low exceeds its high, as a message."""
    if schema.get("x-ordered") and isinstance(doc, list) and len(doc) == 2 \
            and doc[0] > doc[1]:
        return f"{where} must be {_expected(schema)}, found {json.dumps(doc)}"
    for key, sub in schema.get("properties", {}).items():
        if isinstance(doc, dict) and key in doc:
            found = _ordered_problems(doc[key], sub, f"{where}.{key}" if where else key)
            if found:
                return found
    return None


def _spawn_problem(task: dict[str, Any]) -> str | None:
    """``task.spawn_gap_probs``: one probability per spawn gap, summing to 1."""
    probs = task["spawn_gap_probs"]
    if len(probs) != len(task["spawn_gaps_s"]) or abs(sum(probs) - 1.0) > 1e-6:
        return (f"task.spawn_gap_probs must be one probability per task.spawn_gaps_s entry "
                f"({len(task['spawn_gaps_s'])}) summing to 1, found {json.dumps(probs)[:40]}")
    return None


def _gaze_problem(gaze: dict[str, Any]) -> str | None:
    """``sensors.gaze``: every state's vehicle share is given once, as a factor of the
    personal share or fixed."""
    factor, fixed = gaze["vehicle_share_factor"], gaze["vehicle_share_fixed"]
    for state in STATES:
        if (state in factor) == (state in fixed):
            return (f"sensors.gaze: state {state} needs its vehicle share in exactly one of "
                    f"vehicle_share_factor and vehicle_share_fixed, found "
                    f"{'both' if state in factor else 'neither'}")
    return None


def problem(doc: Any) -> str | None:
    """The first violation of :data:`SCHEMA` in ``doc`` as text naming the key, or None."""
    errors = sorted(_VALIDATOR.iter_errors(doc), key=lambda e: list(map(str, e.absolute_path)))
    if not errors:
        return (_ordered_problems(doc, SCHEMA, "") or _spawn_problem(doc["task"])
                or _gaze_problem(doc["sensors"]["gaze"]))
    err = errors[0]
    where = ".".join(str(p) for p in err.absolute_path) or "the file"
    if err.validator == "required":
        missing = next(k for k in err.validator_value if k not in err.instance)
        return f"missing {where + '.' if err.absolute_path else ''}{missing}"
    if err.validator == "additionalProperties":
        allowed = set(err.schema["properties"])
        extra = next(k for k in err.instance if k not in allowed and not k.startswith("_"))
        return f"unknown key {where + '.' if err.absolute_path else ''}{extra}"
    found = json.dumps(err.instance)
    return f"{where} must be {_expected(err.schema)}, found {found[:40]}"


def schema_text() -> str:
    """The canonical text of the schema file."""
    return json.dumps(SCHEMA, indent=2) + "\n"


def schema_path() -> Path:
    """The packaged schema file."""
    return Path(__file__).resolve().parent.parent / "data" / SCHEMA_FILE


def main() -> None:
    path = Path(sys.argv[1]) / SCHEMA_FILE if len(sys.argv) > 1 else schema_path()
    path.write_text(schema_text(), encoding="utf-8")


if __name__ == "__main__":
    main()
