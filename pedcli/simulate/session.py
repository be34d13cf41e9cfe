"""One simulated session: the joint pedestrian-vehicle loop.

The loop advances the pedestrian (:class:`~pedcli.simulate.walker.Walker`), the vehicles and
the gaze process in steps of ``task.dt_s`` (50 ms) in the crosswalk frame; gap starts are
found between steps (:mod:`pedcli.simulate.gapstart`) and decided by the latent model; the
:class:`~pedcli.simulate.recorder.Recorder` keeps the true states for the sensors
(:mod:`pedcli.simulate.logbuild`).

Truth definitions (docs/design.md "Gaps and features"):

- a **gap starts** when a vehicle's front x passes the pedestrian's x (x_vehicle - x_ped
  goes from < 0 to >= 0); the gap ends at the next such pass of any vehicle;
- it is **evaluated** when at its start the pedestrian is in ``wait`` or in ``approach`` with
  |x| < the scene's decision zone (``task.decision_zone_m``), from ``pedestrian.turn_s``
  after the approach began (turning round at the ball box); it is **accepted** when the
  pedestrian's ``cross`` starts before it ends; a waiting pedestrian decides on it shortly
  before it opens (:meth:`SessionRun._anticipate`), everyone else at its start;
- its features are those at the gap start: ``av_distance_m``/``av_speed_mps`` of the next
  approaching vehicle = the nearest vehicle, in either lane, whose front is behind the
  pedestrian's x (longitudinal distance, m; speed, m/s); ``wait_time_s`` since the
  current wait began (0 while approaching); ``gaze_ratio`` = share of the previous 1 s
  fixating a vehicle; ``curb_distance_m`` = |y| - road half width (negative on the road);
  ``cw_distance_m`` = hypot(x, curb distance) (the distance to the crosswalk's kerb point,
  as pedcli's features and the released VR table measure it); ``ped_speed_mps`` = mean
  speed over the previous 1 s. ``vehicle_id`` is that next approaching vehicle.
- ``/truth/action`` messages are events: the action holds from the message's time on.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from pedcli.errors import ParameterError
from pedcli.io.log_writer import SessionLog
from pedcli.simulate import pedestrian as ped
from pedcli.simulate.decision import LatentModel, load_params
from pedcli.simulate.gapstart import (
    Step,
    approaching_ids,
    next_vehicle,
    safe_start_time,
    vehicle_passes,
)
from pedcli.simulate.logbuild import build_log
from pedcli.simulate.recorder import Recorder
from pedcli.simulate.scenario import CONDITIONS, GEOMETRY
from pedcli.simulate.sensors import GazeProcess
from pedcli.simulate.vehicles import BEHAVIOURS, Fleet, Vehicle
from pedcli.simulate.walker import Walker

CONDITION_INDEX = {c: i for i, c in enumerate(CONDITIONS)}


@dataclass(frozen=True)
class SessionSpec:
    """What to simulate: participant (1-based index), condition, study seed, options."""

    participant: int
    condition: str
    seed: int
    n_participants: int = 30
    crossings: int | None = None
    tracker_rate_hz: float | None = None
    eye_rate_hz: float | None = None
    vehicle_rate_hz: float | None = None
    params_path: str | None = None

    @property
    def participant_id(self) -> str:
        width = max(2, len(str(self.n_participants)))
        return f"p{self.participant:0{width}d}"


@dataclass
class SessionResult:
    """A simulated session: its log and a summary of what happened."""

    log: SessionLog
    summary: dict[str, Any] = field(default_factory=dict)


@dataclass
class Traffic:
    """The spawn process: one vehicle every 3 s or 5 s (``task.spawn_gap_probs``), random
    lane, each with its own full speed N(mean, sd) (``task.full_speed_mps``: the VR engine's
    speeds scatter around their set value)."""

    fleet: Fleet
    rng: np.random.Generator
    spawn_gaps_s: list[float]
    spawn_gap_cdf: list[float]  # cumulative probabilities of spawn_gaps_s
    next_spawn: float
    full_speed: tuple[float, float]  # mean, sd (m/s)
    spawn_times: list[float] = field(default_factory=list)

    def spawn_until(self, t: float) -> None:
        while self.next_spawn <= t + 1e-9:
            v_full = self.full_speed[0] + self.full_speed[1] * float(self.rng.normal())
            self.fleet.spawn(self.next_spawn, int(self.rng.integers(1, 3)), v_full)
            self.spawn_times.append(self.next_spawn)
            i = bisect.bisect_right(self.spawn_gap_cdf, float(self.rng.random()))
            self.next_spawn += self.spawn_gaps_s[min(i, len(self.spawn_gaps_s) - 1)]


def session_rngs(seed: int, participant: int, condition: str) -> tuple[np.random.Generator, ...]:
    """Independent generators: participant traits (shared by the participant's sessions),
    and per session: traffic, pedestrian/decisions, gaze, sensors, the session intercept,
    aborted attempts (the sixth child: the first five are those of a five-child spawn, so
    sessions without an abort are what they were before aborts existed), the early
    decisions of approaching pedestrians (the seventh)."""
    traits = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(participant, 0)))
    ss = np.random.SeedSequence(seed, spawn_key=(participant, 1 + CONDITION_INDEX[condition]))
    return (traits, *[np.random.default_rng(s) for s in ss.spawn(7)])


class SessionRun:
    """The state of one session while it runs; :meth:`run` steps it to the end."""

    def __init__(self, spec: SessionSpec, params: dict[str, Any]) -> None:
        if spec.condition not in BEHAVIOURS:
            raise ParameterError(f"unknown condition {spec.condition!r}; expected one of "
                                 f"{', '.join(CONDITIONS)}")
        task = params["task"]
        n_cross = int(spec.crossings if spec.crossings is not None else task["crossings"])
        if n_cross < 1:
            raise ParameterError(f"crossings must be at least 1, found {n_cross}")
        self.spec, self.params = spec, params
        self.model = LatentModel.from_params(params, spec.condition)
        (r_traits, r_traffic, self.rng, r_gaze, self.sensor_rng, r_session,
         r_abort, self.steer_rng) = session_rngs(spec.seed, spec.participant, spec.condition)
        self.traits = ped.draw_traits(r_traits, params)
        # the session's intercept: the participant's, at this condition's spread, plus the
        # session's own deviation
        self.intercept = self.model.intercept_sd * self.traits.intercept_z + float(
            r_session.normal(0.0, self.model.session_sd))
        self.behaviour = BEHAVIOURS[spec.condition]
        self.geo = replace(GEOMETRY, decision_zone_m=float(task["decision_zone_m"]),
                           ball_distance_m=float(task["ball_distance_m"]))
        self.fleet = Fleet(self.behaviour, self.geo)
        self.gaze = GazeProcess(r_gaze, self.traits.gaze_vehicle_share, params["sensors"]["gaze"])
        self.walker = Walker(self.traits, params["pedestrian"], self.rng, self.geo, n_cross,
                             float(task["end_pause_s"]), abort_rng=r_abort)
        self.recorder = Recorder()
        self.dt = float(task["dt_s"])
        self.t = -float(task["warmup_s"])
        cdf = np.cumsum(np.asarray(task["spawn_gap_probs"], dtype=np.float64))
        self.traffic = Traffic(self.fleet, r_traffic, [float(s) for s in task["spawn_gaps_s"]],
                               [float(c) for c in cdf / cdf[-1]], self.t,
                               (float(task["full_speed_mps"][0]),
                                float(task["full_speed_mps"][1])))

    @property
    def t_end(self) -> float:
        assert self.walker.t_end is not None
        return self.walker.t_end

    def run(self) -> SessionRun:
        """Step until the walker's last walk away (plus the end pause) is over."""
        max_t = float(self.params["task"]["max_session_s"])
        w = self.walker
        while True:
            if self.t >= 0:
                if not self.recorder.started:
                    self.recorder.record(self.t, w.position(), self.fleet.vehicles)
                k = w.k
                w.transition(self.t, self.fleet.vehicles)
                if w.k != k and w.state == "approach":
                    self._zone_entry()
            if w.t_end is not None and self.t >= w.t_end:
                return self
            if self.t > max_t:
                raise ParameterError(f"session {self.spec.participant_id}-{self.spec.condition}"
                                     f" did not finish within {max_t:.0f} s of simulated time")
            self.traffic.spawn_until(self.t)
            self._advance()

    def _advance(self) -> None:
        """Move everything to t + dt; gaze, speed window and gap starts in (t, t + dt]."""
        t, dt, w = self.t, self.dt, self.walker
        prev_pos = w.position()
        prev_x = {v.vid: v.x for v in self.fleet.vehicles}
        if t >= 0:
            self._anticipate(t)
            w.move(dt)
        pos = w.position()
        self.fleet.step(dt, pos[0], pos[1])
        t_new = t + dt
        if t >= 0:
            self.gaze.update(t_new, w.gaze_action, approaching_ids(self.fleet.vehicles, pos[0]))
            w.record_speed(t_new)
            step = Step(t, dt, prev_pos, pos, prev_x, self.fleet.vehicles)
            for t_pass, passing in vehicle_passes(step):
                self._gap_start(step, t_pass, passing)
        self.t = t_new
        if self.t >= 0:
            self.recorder.record(self.t, pos, self.fleet.vehicles)

    def _features(self, xp: float, yp: float, t_gap: float, t_now: float,
                  nxt: tuple[float, Vehicle]) -> dict[str, float]:
        """Table II features of a gap opening at ``t_gap``, pedestrian at (xp, yp), next
        vehicle (its x at ``t_gap``, vehicle); gaze and speed windows end at ``t_now``."""
        w = self.walker
        return {
            "av_distance_m": xp - nxt[0],
            "av_speed_mps": nxt[1].v,
            "wait_time_s": (t_gap - w.wait_start) if w.state == "wait" else 0.0,
            "gaze_ratio": self.gaze.vehicle_ratio(t_now),
            "curb_distance_m": abs(yp) - self.geo.half_width_m,
            "cw_distance_m": math.hypot(xp, abs(yp) - self.geo.half_width_m),
            "ped_speed_mps": w.mean_speed(t_now),
        }

    def _zone_entry(self) -> None:
        """A new approach starting (the set-off at the ball box): pedcli's features evaluate
        the gap then running only when the pedestrian enters the decision zone from outside
        (``evaluated_at = "zone_entry"``), not when it sets off or turns where it stands, so
        a set-off is no entry and nothing is recorded (before, a set-off inside the zone
        was). The simulated pedestrian starts every approach at the ball box, inside the
        zone in the VR task (10.36 m, zone 11 m): it never enters from outside."""

    def _anticipate(self, t: float) -> None:
        """A waiting pedestrian decides on the coming gap ``lead_s`` before it opens (when
        the vehicle about to pass is that close); accepting, they may creep up to the kerb
        (``waiting.creep_prob``). An approaching pedestrian still walking when that vehicle
        passes decides the same way (:meth:`_anticipate_approach`)."""
        w = self.walker
        if w.state == "approach" and w.pending is None and w.decides(t):
            self._anticipate_approach(t)
            return
        if w.state != "wait" or w.pending is not None or w.sway is None or not w.decides(t):
            return
        xp, yp = w.position()
        up = self._coming(xp)
        if len(up) < 2 or (w.anticipated is not None and w.anticipated[0] == up[0].vid):
            return
        tau = (xp - up[0].x) / up[0].v
        if tau > w.lead_s:
            return
        feats = self._features(xp, yp, t + tau, t, (up[1].x + up[1].v * tau, up[1]))
        p = self.model.p_accept(self.intercept, **feats)
        accept = float(self.rng.random()) < p
        w.anticipated = (up[0].vid, accept, p)
        w.draw_lead()
        if accept and float(self.rng.random()) < float(w.pp["waiting"]["creep_prob"]):
            w.sway.creep()

    def _coming(self, xp: float) -> list[Vehicle]:
        """The vehicles still to pass ``xp`` and moving, nearest first."""
        moving = float(self.walker.pp["hurry_min_vehicle_speed_mps"])  # slower: standing
        return sorted((v for v in self.fleet.vehicles if v.x < xp and v.v > moving),
                      key=lambda v: xp - v.x)

    def _anticipate_approach(self, t: float) -> None:
        """An approaching pedestrian decides on the coming gap a lead (``waiting.
        decision_lead_range_s``) before it opens, on the features at the point its walk
        reaches by the pass, when it will still be walking then and the gap will be
        evaluated; taking it, it heads for the kerb (``approach_steer_curb_m``,
        :meth:`Walker.steer_to_kerb`). The lead and the decision draw from the session's
        seventh generator."""
        w = self.walker
        xp, _ = w.position()
        up = self._coming(xp)
        if len(up) < 2 or (w.anticipated is not None and w.anticipated[0] == up[0].vid):
            return
        if w.approach_lead is None or w.approach_lead[0] != up[0].vid:
            lead = float(self.steer_rng.uniform(*w.pp["waiting"]["decision_lead_range_s"]))
            w.approach_lead = (up[0].vid, lead)
        tau = (xp - up[0].x) / up[0].v
        if tau > w.approach_lead[1]:
            return
        ahead = w.leg.v * tau
        if ahead >= w.leg.remaining():
            return  # at the wait point by then: decided there, as a waiting pedestrian
        xq, yq = w.leg.position_at(w.leg.s + ahead)
        if not w.evaluates(xq, t + tau):
            return
        feats = self._features(xq, yq, t + tau, t, (up[1].x + up[1].v * tau, up[1]))
        p = self.model.p_accept(self.intercept, **feats)
        accept = float(self.steer_rng.random()) < p
        w.anticipated = (up[0].vid, accept, p)
        if accept:
            w.steer_to_kerb()

    def _gap_start(self, step: Step, t_pass: float, passing: Vehicle) -> None:
        """A vehicle passed at ``t_pass``: record the gap when evaluated, and decide it."""
        w = self.walker
        w.vehicle_passed(t_pass)
        f = step.fraction(t_pass)
        xp, yp = step.ped_at(f)
        w.open_gap = None
        if not w.evaluates(xp, t_pass):
            return
        nxt = next_vehicle(step, f, xp, passing)
        if nxt is None:
            return  # no vehicle approaching: not a gap
        w_next = nxt[1]
        feats = self._features(xp, yp, t_pass, t_pass, nxt)
        early = w.anticipated if w.anticipated and w.anticipated[0] == passing.vid else None
        if early is not None:  # decided before the gap opened
            p, accept = early[2], w.pending is None and w.decides(t_pass) and early[1]
            w.anticipated = None if w.state == "approach" else w.anticipated
        else:
            p = self.model.p_accept(self.intercept, **feats)
            accept = (w.pending is None and w.decides(t_pass)
                      and float(self.rng.random()) < p)
        w.gaps.append({"gap_start_s": t_pass, "vehicle_id": w_next.vid, "p_accept": p,
                       "accepted": False, "decided": accept, "aborted": False,
                       "state": w.state,
                       "crossing": w.k, "evaluated_at": "gap_start", **feats})
        w.open_gap = len(w.gaps) - 1
        if accept:
            t_safe = safe_start_time(step, f, (xp, yp), passing, self.behaviour,
                                     self.traits.crossing_speed_mps, self.geo)
            w.plan_crossing(t_pass, self.model.delay(self.rng, t_safe))


def simulate_session(spec: SessionSpec, params: dict[str, Any] | None = None) -> SessionResult:
    """Simulate one session and return its log (world frame) and a summary."""
    P = params if params is not None else load_params(spec.params_path)
    log, summary = build_log(SessionRun(spec, P).run())
    return SessionResult(log=log, summary=summary)
