"""Reference curves are data: YAML files with provenance, loaded by name or path, validated.

Three kinds of reference (the format is documented in ``docs/references.md``):

* ``gap_cdf`` — a cumulative distribution of accepted gaps, in seconds, given either as a
  parametric distribution (``model:``) or as ``points:`` (gap_s, cumulative_probability) read
  from a table or digitised from a figure.
* ``acceptance_curve`` — P(accept | gap size) from a logit model of accept / reject decisions
  (``model: {family: logit, ...}``). It is not a distribution of accepted gaps (that is the
  offered-gap density times this curve) and is compared curve against curve.
* ``walking_speed`` — mean walking speeds on the sidewalk and while crossing, in m/s.

Shipped references live in ``pedcli/data/references/<name>.yaml``; a user's file is given by
path. Every problem raises :class:`~pedcli.errors.InputError` naming the file and the field.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import yaml
from scipy import special, stats

from pedcli.errors import InputError, ParameterError, PedcliWarning
from pedcli.io.csv_reader import damage_note
from pedcli.io.files import check_regular, check_unchanged, fingerprint, read_text
from pedcli.io.yamlio import load_yaml, yaml_problem
from pedcli.provenance import file_sha256

FORMAT = "pedcli-reference/1"
KINDS = ("gap_cdf", "acceptance_curve", "walking_speed")
OBTAINED = ("tabulated", "parametric", "digitised")
UNITS = {"gap_cdf": "s", "acceptance_curve": "s", "walking_speed": "m/s"}
# Parametric families of an accepted-gap CDF and their parameters (all gaps in seconds).
FAMILIES: dict[str, tuple[str, ...]] = {
    "normal": ("mean_s", "sd_s"),
    "lognormal": ("median_s", "sigma"),
    "exponential": ("mean_s",),
}
# A parametric curve's upper end for numerical work: the gap where its CDF reaches 1 - this.
UPPER_TAIL = 1e-6
_COMMON_REQUIRED = ("format", "name", "kind", "citation", "obtained", "source", "units",
                    "measure", "measure_definition")
_COMMON_OPTIONAL = ("label", "url", "notes", "site", "test_fixture")
# Families of an acceptance curve: P(accept | gap) = 1 / (1 + exp(-(intercept + slope*gap))).
CURVE_FAMILIES: dict[str, tuple[str, ...]] = {"logit": ("intercept", "slope")}
_KIND_FIELDS = {"gap_cdf": ("model", "points"), "acceptance_curve": ("model",),
                "walking_speed": ("speeds_mps", "sd_mps")}
_NAME_RE = re.compile(r"^[a-z0-9][a-z0-9_.-]*$")
_PROB_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class Reference:
    """Fields every reference file has (its provenance)."""

    name: str
    kind: str
    label: str
    citation: str
    obtained: str
    source: str
    units: str
    measure: str
    measure_definition: str
    file: str
    sha256: str
    url: str | None = None
    notes: str | None = None
    site: str | None = None
    test_fixture: bool = False

    def provenance(self) -> dict[str, Any]:
        """The provenance record written into comparison.json."""
        return {
            "name": self.name, "kind": self.kind, "label": self.label,
            "citation": self.citation, "obtained": self.obtained, "source": self.source,
            "units": self.units, "measure": self.measure,
            "measure_definition": self.measure_definition, "url": self.url,
            "notes": self.notes, "site": self.site, "test_fixture": self.test_fixture,
            "file": self.file, "sha256": self.sha256,
        }


@dataclass(frozen=True, eq=False)
class GapCdfReference(Reference):
    """A cumulative distribution of gaps (s), taken on gap >= 0.

    ``cdf(gap_s)`` maps an array of gaps (s) to cumulative probabilities in [0, 1].
    A parametric curve with mass below 0 s (``mass_below_zero``) is truncated at 0 s and
    renormalised; ``points`` are interpolated linearly and must run from probability 0 to 1.
    """

    family: str | None = None
    params: dict[str, float] = field(default_factory=dict)
    points: np.ndarray | None = None  # shape (n, 2): gap_s, cumulative_probability
    mass_below_zero: float = 0.0
    upper_s: float = math.nan  # where the CDF reaches 1 (points) or 1 - UPPER_TAIL (model)

    def cdf(self, gap_s: np.ndarray | Sequence[float] | float) -> np.ndarray:
        """Cumulative probability at each gap (s); shape of ``gap_s``."""
        g = np.asarray(gap_s, dtype=float)
        if self.points is not None:
            return np.interp(g, self.points[:, 0], self.points[:, 1], left=0.0, right=1.0)
        dist = _frozen(self.family or "", self.params)
        f0 = self.mass_below_zero
        out = (dist.cdf(np.maximum(g, 0.0)) - f0) / (1.0 - f0)
        return np.clip(np.where(g < 0, 0.0, out), 0.0, 1.0)

    def provenance(self) -> dict[str, Any]:
        out = super().provenance()
        if self.points is not None:
            out["curve"] = {"type": "points", "n_points": len(self.points),
                            "gap_range_s": [float(self.points[0, 0]),
                                            float(self.points[-1, 0])],
                            "interpolation": "linear; 0 below the first point, 1 above the last"}
        else:
            out["curve"] = {"type": "model", "family": self.family, "params": dict(self.params),
                            "mass_below_zero_truncated": self.mass_below_zero,
                            "truncation": "taken on gap >= 0 s and renormalised"}
        return out


@dataclass(frozen=True, eq=False)
class AcceptanceCurveReference(Reference):
    """P(accept | gap) = 1 / (1 + exp(-(intercept + slope * gap_s))), slope > 0 (per s)."""

    intercept: float = math.nan
    slope: float = math.nan

    def p_accept(self, gap_s: np.ndarray | Sequence[float] | float) -> np.ndarray:
        """Probability of accepting a gap of each size (s); shape of ``gap_s``."""
        return np.asarray(special.expit(self.intercept + self.slope * np.asarray(gap_s,
                                                                                 dtype=float)))

    @property
    def p50_gap_s(self) -> float:
        """The gap (s) accepted half of the time."""
        return -self.intercept / self.slope

    def provenance(self) -> dict[str, Any]:
        out = super().provenance()
        out["curve"] = {"type": "model", "family": "logit",
                        "params": {"intercept": self.intercept, "slope": self.slope},
                        "formula": "P(accept | gap_s) = 1 / (1 + exp(-(intercept + slope * "
                                   "gap_s)))"}
        return out


@dataclass(frozen=True, eq=False)
class SpeedReference(Reference):
    """Mean walking speeds (m/s) on the sidewalk and while crossing (sd if published)."""

    sidewalk_mps: float = math.nan
    crossing_mps: float = math.nan
    sidewalk_sd_mps: float | None = None
    crossing_sd_mps: float | None = None

    def provenance(self) -> dict[str, Any]:
        out = super().provenance()
        out["speeds_mps"] = {"sidewalk": self.sidewalk_mps, "crossing": self.crossing_mps}
        out["sd_mps"] = {"sidewalk": self.sidewalk_sd_mps, "crossing": self.crossing_sd_mps}
        return out


AnyReference = GapCdfReference | AcceptanceCurveReference | SpeedReference


def shipped_dir() -> Path:
    """The folder of the references shipped with pedcli."""
    return Path(str(resources.files("pedcli").joinpath("data", "references")))


def shipped_reference_names() -> list[str]:
    """Names of the shipped references (file stems), sorted."""
    return sorted(p.stem for p in shipped_dir().glob("*.yaml"))


def load_reference(spec: str | Path) -> AnyReference:
    """Load a reference by shipped name (e.g. ``brewer2006``) or by path to a YAML file."""
    text = str(spec)
    path = Path(text)
    looks_like_file = path.suffix.lower() in (".yaml", ".yml") or "/" in text or "\\" in text
    if path.is_file() or looks_like_file:
        if not path.is_file():
            raise InputError("no such reference file; expected a YAML reference "
                             "(see docs/references.md)", path)
        return load_reference_file(path, display=text)
    if text in shipped_reference_names():
        p = shipped_dir() / f"{text}.yaml"
        return load_reference_file(p, display=f"pedcli/data/references/{p.name}")
    raise ParameterError(
        f"unknown reference {text!r}; shipped references: "
        f"{', '.join(shipped_reference_names())}; or give the path of a YAML reference file")


def load_references(specs: Sequence[str | Path] | None = None) -> list[AnyReference]:
    """Load several references (default: every shipped one); names must be unique."""
    names = list(specs) if specs else shipped_reference_names()
    refs = [load_reference(s) for s in names]
    seen: dict[str, str] = {}
    for ref in refs:
        if ref.name in seen:
            raise ParameterError(f"two references are named {ref.name!r} ({seen[ref.name]} and "
                                 f"{ref.file}); reference names must be unique")
        seen[ref.name] = ref.file
    return refs


def load_reference_file(path: str | Path, display: str | None = None) -> AnyReference:
    """Read and validate one reference YAML file."""
    p = Path(path)
    check_regular(p)
    read = fingerprint([p])  # the version read (checked once it is hashed)
    note = damage_note(p) if p.is_file() else None
    try:
        raw = load_yaml(read_text(p))
    except RecursionError:
        raise InputError("not valid YAML: nested too deeply", p) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the reference file: {exc}", p) from exc
    except yaml.YAMLError as exc:
        hint = "" if p.suffix.lower() in (".yaml", ".yml") else (
            " (a reference curve is a YAML file, see docs/references.md)")
        raise InputError(f"not valid YAML{hint}: {yaml_problem(exc)}", p) from exc
    ref = parse_reference(raw, p, display=display, sha256=file_sha256(p))
    check_unchanged(read)
    if note:  # a file cut short may still parse: said once it is read
        warnings.warn(PedcliWarning(f"{p}: {note}"), stacklevel=2)
    return ref


def parse_reference(raw: Any, path: str | Path, display: str | None = None,
                    sha256: str = "") -> AnyReference:
    """Validate a parsed reference mapping; ``path`` names the file in error messages."""
    v = _Validator(path)
    if not isinstance(raw, dict):
        v.fail("(top level)", "a mapping of reference fields", type(raw).__name__)
    kind = raw.get("kind")
    if kind not in KINDS:
        v.fail("kind", f"one of {', '.join(KINDS)}", repr(kind))
    allowed = set(_COMMON_REQUIRED) | set(_COMMON_OPTIONAL) | set(_KIND_FIELDS[kind])
    unknown = sorted(str(k) for k in raw if k not in allowed)
    if unknown:
        v.fail(unknown[0], f"only the fields {', '.join(sorted(allowed))}", "an unknown field")
    for key in _COMMON_REQUIRED:
        if key not in raw or raw[key] is None:
            v.fail(key, "a value (required field)", "nothing")
    if raw["format"] != FORMAT:
        v.fail("format", repr(FORMAT), repr(raw["format"]))
    name = v.text(raw, "name")
    if not _NAME_RE.match(name):
        v.fail("name", "lower-case letters, digits, '_', '-' or '.'", repr(name))
    obtained = v.text(raw, "obtained")
    if obtained not in OBTAINED:
        v.fail("obtained", f"one of {', '.join(OBTAINED)}", repr(obtained))
    units = v.text(raw, "units")
    if units != UNITS[kind]:
        v.fail("units", repr(UNITS[kind]) + f" for a {kind} reference", repr(units))
    test_fixture = raw.get("test_fixture", False)
    if not isinstance(test_fixture, bool):
        v.fail("test_fixture", "true or false", repr(test_fixture))
    common: dict[str, Any] = {
        "name": name, "kind": kind, "label": v.text(raw, "label", default=name),
        "citation": v.text(raw, "citation"), "obtained": obtained,
        "source": v.text(raw, "source"), "units": units, "measure": v.text(raw, "measure"),
        "measure_definition": v.text(raw, "measure_definition"),
        "file": display if display is not None else str(path), "sha256": sha256,
        "url": v.text(raw, "url", default=None), "notes": v.text(raw, "notes", default=None),
        "site": v.text(raw, "site", default=None), "test_fixture": test_fixture,
    }
    if kind == "gap_cdf":
        return _parse_gap_cdf(raw, v, common)
    if kind == "acceptance_curve":
        return _parse_acceptance_curve(raw, v, common)
    return _parse_speeds(raw, v, common)


def _parse_gap_cdf(raw: dict[str, Any], v: _Validator, common: dict[str, Any]) -> GapCdfReference:
    has_model, has_points = raw.get("model") is not None, raw.get("points") is not None
    if has_model == has_points:
        v.fail("model/points", "exactly one of 'model' (parametric) or 'points' (tabulated or "
               "digitised)", "both" if has_model else "neither")
    if has_model:
        if common["obtained"] != "parametric":
            v.fail("obtained", "'parametric' for a reference given by a model", repr(
                common["obtained"]))
        family, params = _parse_model(raw["model"], v)
        dist = _frozen(family, params)
        f0 = float(dist.cdf(0.0))
        upper = float(dist.ppf(f0 + (1.0 - f0) * (1.0 - UPPER_TAIL)))
        return GapCdfReference(**common, family=family, params=params, mass_below_zero=f0,
                               upper_s=upper)
    if common["obtained"] == "parametric":
        v.fail("obtained", "'tabulated' or 'digitised' for a reference given by points",
               "'parametric'")
    pts = _parse_points(raw["points"], v)
    return GapCdfReference(**common, points=pts, upper_s=float(pts[-1, 0]))


def _parse_acceptance_curve(raw: dict[str, Any], v: _Validator,
                            common: dict[str, Any]) -> AcceptanceCurveReference:
    if raw.get("model") is None:
        v.fail("model", "a mapping with 'family: logit', 'intercept' and 'slope'", "nothing")
    if common["obtained"] != "parametric":
        v.fail("obtained", "'parametric' for an acceptance curve given by a model",
               repr(common["obtained"]))
    _, params = _parse_model(raw["model"], v, CURVE_FAMILIES)
    if params["slope"] <= 0:
        v.fail("model.slope", "a number > 0 (P(accept) must rise with the gap)",
               repr(params["slope"]))
    return AcceptanceCurveReference(**common, intercept=params["intercept"],
                                    slope=params["slope"])


def _parse_model(model: Any, v: _Validator,
                 families: dict[str, tuple[str, ...]] = FAMILIES
                 ) -> tuple[str, dict[str, float]]:
    if not isinstance(model, dict):
        v.fail("model", "a mapping with 'family' and its parameters", type(model).__name__)
    family = model.get("family")
    if family in ("logistic_cdf", "logit") and families is FAMILIES:
        v.fail("model.family", "a distribution of accepted gaps (a logit P(accept | gap) is "
               "not one: give it as kind: acceptance_curve, family: logit; see "
               "docs/references.md)", repr(family))
    if family not in families:
        v.fail("model.family", f"one of {', '.join(families)}", repr(family))
    allowed = {"family", "formula", *families[family]}
    unknown = sorted(str(k) for k in model if k not in allowed)
    if unknown:
        v.fail(f"model.{unknown[0]}", f"only {', '.join(sorted(allowed))} for family {family}",
               "an unknown field")
    params = {k: v.number(model.get(k), f"model.{k}") for k in families[family]}
    positive = {"logit": (), "normal": ("sd_s",), "lognormal": ("median_s", "sigma"),
                "exponential": ("mean_s",)}[family]
    for k in positive:
        if params[k] <= 0:
            v.fail(f"model.{k}", "a number > 0", repr(params[k]))
    return str(family), params


def _parse_points(points: Any, v: _Validator) -> np.ndarray:
    if not isinstance(points, list) or len(points) < 2:
        v.fail("points", "a list of at least 2 points", repr(points)[:60])
    rows: list[tuple[float, float]] = []
    for i, pt in enumerate(points):
        where = f"points[{i}]"
        if isinstance(pt, dict):
            extra = sorted(set(map(str, pt)) - {"gap_s", "cumulative_probability"})
            if extra:
                v.fail(f"{where}.{extra[0]}", "only gap_s and cumulative_probability",
                       "an unknown field")
            g, c = pt.get("gap_s"), pt.get("cumulative_probability")
        elif isinstance(pt, list) and len(pt) == 2:
            g, c = pt
        else:
            v.fail(where, "{gap_s: ..., cumulative_probability: ...} or [gap_s, probability]",
                   repr(pt))
        gap = v.number(g, f"{where}.gap_s")
        prob = v.number(c, f"{where}.cumulative_probability")
        if gap < 0:
            v.fail(f"{where}.gap_s", "a gap >= 0 s", repr(gap))
        if not 0.0 <= prob <= 1.0:
            v.fail(f"{where}.cumulative_probability", "a probability in [0, 1]", repr(prob))
        if rows and gap <= rows[-1][0]:
            v.fail(f"{where}.gap_s", f"gaps in increasing order (> {rows[-1][0]})", repr(gap))
        if rows and prob < rows[-1][1]:
            v.fail(f"{where}.cumulative_probability",
                   f"a non-decreasing cumulative probability (>= {rows[-1][1]})", repr(prob))
        rows.append((gap, prob))
    if rows[0][1] > _PROB_TOL:
        v.fail("points[0].cumulative_probability",
               "0 (start the curve where it leaves 0; see docs/references.md)", repr(rows[0][1]))
    if rows[-1][1] < 1.0 - _PROB_TOL:
        v.fail(f"points[{len(rows) - 1}].cumulative_probability",
               "1 (end the curve where it reaches 1; see docs/references.md)", repr(rows[-1][1]))
    return np.array(rows, dtype=float)


def _parse_speeds(raw: dict[str, Any], v: _Validator, common: dict[str, Any]) -> SpeedReference:
    speeds = raw.get("speeds_mps")
    if not isinstance(speeds, dict) or set(speeds) != {"sidewalk", "crossing"}:
        v.fail("speeds_mps", "a mapping with exactly 'sidewalk' and 'crossing' (m/s)",
               repr(speeds))
    values = {k: v.number(speeds[k], f"speeds_mps.{k}") for k in ("sidewalk", "crossing")}
    for k, val in values.items():
        if not 0.0 < val < 5.0:
            v.fail(f"speeds_mps.{k}", "a walking speed in (0, 5) m/s", repr(val))
    sd: dict[str, float | None] = {"sidewalk": None, "crossing": None}
    raw_sd = raw.get("sd_mps")
    if raw_sd is not None:
        if not isinstance(raw_sd, dict) or not set(raw_sd) <= {"sidewalk", "crossing"}:
            v.fail("sd_mps", "a mapping with 'sidewalk' and/or 'crossing' (m/s)", repr(raw_sd))
        for k, val in raw_sd.items():
            if val is not None:
                num = v.number(val, f"sd_mps.{k}")
                if num < 0:
                    v.fail(f"sd_mps.{k}", "a standard deviation >= 0", repr(num))
                sd[k] = num
    return SpeedReference(**common, sidewalk_mps=values["sidewalk"],
                          crossing_mps=values["crossing"], sidewalk_sd_mps=sd["sidewalk"],
                          crossing_sd_mps=sd["crossing"])


def _frozen(family: str, params: dict[str, float]) -> Any:
    """The scipy.stats frozen distribution of a parametric gap CDF."""
    makers: dict[str, Callable[[dict[str, float]], Any]] = {
        "normal": lambda p: stats.norm(loc=p["mean_s"], scale=p["sd_s"]),
        "lognormal": lambda p: stats.lognorm(s=p["sigma"], scale=p["median_s"]),
        "exponential": lambda p: stats.expon(scale=p["mean_s"]),
    }
    return makers[family](params)


class _Validator:
    """Field checks that raise InputError naming the file and the field."""

    def __init__(self, path: str | Path) -> None:
        self.path = path

    def fail(self, where: str, expected: str, found: str) -> NoReturn:
        raise InputError(f"reference field {where}: expected {expected}, found {found}",
                         self.path)

    def text(self, raw: dict[str, Any], key: str, default: Any = ...) -> Any:
        val = raw.get(key)
        if val is None:
            if default is ...:
                self.fail(key, "a value (required field)", "nothing")
            return default
        if not isinstance(val, str) or not val.strip():
            self.fail(key, "a non-empty text", repr(val))
        return val.strip()

    def number(self, val: Any, where: str) -> float:
        if isinstance(val, bool) or not isinstance(val, (int, float)):
            self.fail(where, "a number", repr(val))
        num = float(val)
        if not math.isfinite(num):
            self.fail(where, "a finite number", repr(val))
        return num
