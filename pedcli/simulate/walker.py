"""The simulated pedestrian's state machine: the ball task's legs and one function per
transition (approach -> wait -> cross -> walk away -> next approach).

The walker holds the truth it produces: ``events`` (``/truth/action``), ``crossings`` and
``gaps`` (the evaluated gaps, written by :mod:`pedcli.simulate.session`; those evaluated at
their start are the ``/truth/gap`` rows).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pedcli.simulate import pedestrian as ped
from pedcli.simulate.scenario import Geometry
from pedcli.simulate.sway import Sway
from pedcli.simulate.vehicles import Vehicle

EPS_S = 1e-9


def hurry_speed(vehicles: list[Vehicle], pos: tuple[float, float], geo: Geometry,
                pp: dict[str, Any]) -> float:
    """Crossing speed needed to clear each approaching vehicle's lane before it arrives at
    its current speed (capped at ``hurry_max_mps``; 0 when no vehicle faster than
    ``hurry_min_vehicle_speed_mps`` arrives within ``hurry_horizon_s``)."""
    need = 0.0
    for w in vehicles:
        d = pos[0] - w.x
        if d <= 0 or w.v < float(pp["hurry_min_vehicle_speed_mps"]):
            continue
        t_arr = d / w.v
        if t_arr > float(pp["hurry_horizon_s"]):
            continue
        far_edge = abs(geo.lane_center_y(w.lane) - pos[1]) + geo.lane_width_m / 2.0
        need = max(need, far_edge / max(t_arr, float(pp["hurry_min_time_s"])))
    return min(need, float(pp["hurry_max_mps"]))


@dataclass
class Walker:
    """One participant's session: traits, the current leg and state, and the truth so far.

    ``pp``: the ``pedestrian`` parameter block; ``rng``: the pedestrian/decision generator;
    ``n_cross``: crossings to walk; ``end_pause_s``: recording after the last walk away.
    """

    traits: ped.Traits
    pp: dict[str, Any]
    rng: np.random.Generator
    geo: Geometry
    n_cross: int
    end_pause_s: float
    k: int = 0
    state: str = "approach"
    side: int = -1
    direction: int = 1
    leg: ped.Leg = field(init=False)
    wait_offset_m: float = 0.0  # the current wait point's distance from the kerb
    sway: Sway | None = None  # movement while waiting
    lead_s: float = 0.0  # how long before a gap opens a waiting pedestrian decides on it
    anticipated: tuple[str, bool, float] | None = None  # (vehicle id, accept, p) decided early
    approach_lead: tuple[str, float] | None = None  # (vehicle id, lead s) while approaching
    wait_start: float = 0.0
    pending: float | None = None  # planned crossing start after an accepted decision
    open_gap: int | None = None
    t_end: float | None = None
    pause_until: float | None = None  # end of the stop at the ball box
    set_off_s: float | None = None  # the vehicle pass after the stop: the next approach starts
    events: list[tuple[float, str]] = field(default_factory=lambda: [(0.0, "approach")])
    gaps: list[dict[str, Any]] = field(default_factory=list)
    crossings: list[dict[str, Any]] = field(default_factory=list)
    speed_hist: deque[tuple[float, float]] = field(default_factory=deque)
    # aborted attempts (``pedestrian.abort``): their own generator, so that a session without
    # one draws exactly what it drew before the abort existed
    abort_rng: np.random.Generator | None = None
    abort: dict[str, Any] | None = None  # the attempt under way: phase, home, times
    aborts: list[dict[str, Any]] = field(default_factory=list)
    settle_until: float = -math.inf  # no decision before (after an aborted attempt)

    def __post_init__(self) -> None:
        start = (-self.geo.ball_distance_m, -(self.geo.half_width_m + self.traits.walk_offset_m))
        self._new_approach(start)

    @property
    def accel(self) -> tuple[float, float]:
        return float(self.pp["accel_mps2"]), float(self.pp["decel_mps2"])

    def position(self) -> tuple[float, float]:
        x, y = self.leg.position()
        if self.sway is None:
            return x, y
        return x + self.sway.dx, y + self.sway.dy

    def _side_speed(self) -> float:
        return float(np.clip(self.rng.normal(self.traits.sidewalk_speed_mps,
                                             self.pp["sidewalk_speed_within_sd_mps"]),
                             *self.pp["sidewalk_speed_clip_mps"]))

    def _new_approach(self, start: tuple[float, float]) -> None:
        self.side = -1 if self.k % 2 == 0 else 1
        self.direction = 1 if self.k % 2 == 0 else -1
        pp = self.pp
        median, sigma = pp["wait_x_lognormal_m"]
        x_wait = -self.direction * float(np.clip(median * math.exp(sigma * self.rng.normal()),
                                                 *pp["wait_x_clip_m"]))
        self.wait_offset_m = float(np.clip(self.rng.normal(self.traits.wait_offset_m,
                                                           pp["wait_offset_within_sd_m"]),
                                           *pp["wait_offset_clip_m"]))
        self.leg = ped.approach_leg(start, self.side, self.direction, self.traits,
                                    self._side_speed(), (x_wait, self.wait_offset_m),
                                    (float(pp["approach_accel_mps2"]),
                                     float(pp["approach_decel_mps2"])),
                                    self.geo, float(pp["approach_drift_m"]),
                                    (float(pp["approach_kerb_speed_mps"]),
                                     float(pp["decel_mps2"])))

    # --- transitions at time t ---------------------------------------------------------------

    def transition(self, t: float, vehicles: list[Vehicle]) -> None:
        """Apply the state changes due at ``t`` (at most one leg change)."""
        if self.abort is not None:
            self._abort_progress(t)
            return
        if self.state == "approach" and self.leg.done:
            self._reach_kerb(t)
        if self.state == "wait" and self._crossing_due(t):
            self.state = "cross"
        if self.state == "cross" and self.leg.kind != "cross":
            self._start_crossing(t, vehicles)
        elif self.state == "cross" and self.leg.done:
            self._start_walkaway(t)
        elif self.state == "walkaway" and self.leg.done:
            if self.pause_until is None:  # at the ball box: pick up a ball
                self.pause_until = t + float(self.rng.uniform(*self.pp["ball_pause_range_s"]))
            waited_out = t >= self.pause_until + float(self.pp["set_off_max_wait_s"]) - EPS_S
            due = waited_out or (self.set_off_s is not None and t >= self.set_off_s - EPS_S)
            if due and not self._pass_while_turning(vehicles):
                self.pause_until = self.set_off_s = None
                self._finish_round(t)

    def vehicle_passed(self, t_pass: float) -> None:
        """A vehicle passed the pedestrian at ``t_pass``: at the ball box, with the ball picked
        up, a pedestrian who waits for a pass (``set_off_max_wait_s`` > 0) sets off then. The
        packaged value is 0: the set-off does not wait for traffic (docs/simulator.md)."""
        if (self.state == "walkaway" and self.leg.done and self.pause_until is not None
                and self.set_off_s is None and t_pass >= self.pause_until - EPS_S):
            self.set_off_s = t_pass

    def _pass_while_turning(self, vehicles: list[Vehicle]) -> bool:
        """Would a vehicle pass the pedestrian's x ``set_off_clear_s`` after a set-off now?
        Then the set-off waits (a step at a time) until it has passed: a gap opening while
        pedcli's labels are still catching up with the set-off (0.36-0.42 s after it) is one
        the truth (``turn_s``) and the features could not agree on evaluating at its start.
        Sidewalk traffic does not react to the pedestrian, so the pass time is its distance
        over its speed."""
        lo, hi = (float(v) for v in self.pp["set_off_clear_s"])
        xp = self.position()[0]
        return any(w.x < xp and w.v > 0 and lo <= (xp - w.x) / w.v <= hi for w in vehicles)

    def _crossing_due(self, t: float) -> bool:
        return self.pending is not None and t >= self.pending - EPS_S

    def _reach_kerb(self, t: float) -> None:
        """End of the approach: cross on when the crossing is due, else wait."""
        if self._crossing_due(t):
            self.state = "cross"
        else:
            self.state = "wait"
            self.wait_start = t
            waiting = self.pp["waiting"]
            self.sway = Sway(self.rng, waiting, self.side,
                             self.wait_offset_m - float(waiting["kerb_min_m"]))
            self.draw_lead()
            self.events.append((t, "wait"))

    def steer_to_kerb(self) -> None:
        """Having decided to take the coming gap while approaching: head straight from here
        for the wait point's x at ``approach_steer_curb_m`` from the kerb (never further out
        than the wait point), keeping the walk's speed and cruise speed. The heading stays
        within ``approach_steer_max_slope`` (kerb distance per metre along the kerb) of the
        kerb line: walking towards the road faster than along it next to the kerb is a
        crossing start in pedcli's labels (``features.guards``), which the walker has not
        made."""
        leg = self.leg
        h = self.geo.half_width_m
        x, y = leg.position()
        reach = abs(abs(y) - h) - float(self.pp["approach_steer_max_slope"]) * abs(leg.px[-1] - x)
        curb = min(self.wait_offset_m, max(float(self.pp["approach_steer_curb_m"]), reach))
        new = ped.Leg("approach", [leg.position(), (leg.px[-1], self.side * (h + curb))],
                      leg.v, leg.v_cruise, leg.stop_at_end, leg.accel, leg.decel, leg.creep)
        new.v_cruise = leg.v_cruise
        self.leg = new
        self.wait_offset_m = curb

    def draw_lead(self) -> None:
        """The decision lead for the next gap (s before it opens)."""
        self.lead_s = float(self.rng.uniform(*self.pp["waiting"]["decision_lead_range_s"]))

    def decides(self, t: float) -> bool:
        """Can a gap starting at ``t`` be accepted? Not while an aborted attempt is under way
        (the pedestrian standing on the road has decided to go back), nor in the
        ``abort.settle_s`` after it is back (standing again before deciding anew)."""
        return self.abort is None and t >= self.settle_until - EPS_S

    def _draw_abort(self, t: float, pos: tuple[float, float], v0: float, wait_s: float) -> bool:
        """At a crossing start: is this attempt aborted (``pedestrian.abort.prob``, at most
        once per crossing)? If so the pedestrian steps ``depth_range_m`` past the kerb onto
        the road, stands there ``dwell_range_s`` and steps back to where it set off from."""
        ab = self.pp["abort"]
        if self.abort_rng is None or float(ab["prob"]) <= 0.0:
            return False
        if any(a["crossing"] == self.k for a in self.aborts):
            return False
        if float(self.abort_rng.random()) >= float(ab["prob"]):
            return False
        depth = float(self.abort_rng.uniform(*ab["depth_range_m"]))
        dwell = float(self.abort_rng.uniform(*ab["dwell_range_s"]))
        drift = self.direction * float(self.abort_rng.uniform(*ab["drift_range_m"]))
        h = self.geo.half_width_m
        out = (pos[0] + drift, self.side * (h - depth))
        self.leg = ped.Leg("abort_out", [pos, out], v0, float(ab["speed_mps"]), True,
                           float(ab["accel_mps2"]), self.accel[1])
        self.abort = {"crossing": self.k, "start_s": t, "wait_s": wait_s, "gap": self.open_gap,
                      "depth_m": depth, "dwell_s": dwell, "home": pos, "phase": "out"}
        if self.open_gap is not None:  # the gap it set off in: rejected, as in the real table
            self.gaps[self.open_gap]["aborted"] = True
        return True

    def _abort_progress(self, t: float) -> None:
        """The aborted attempt's phases: out onto the road (``cross``), standing there
        (``wait``), back to the set-off point (``cross``), then waiting again (``wait``)."""
        a = self.abort
        assert a is not None
        ab = self.pp["abort"]
        if a["phase"] == "out" and self.leg.done:
            a["phase"], a["until"] = "dwell", t + a["dwell_s"]
            self.state, self.wait_start = "wait", t
            # swaying where it stands, no step further into the road
            self.sway = Sway(self.rng, self.pp["waiting"], self.side, 0.0)
            self.events.append((t, "wait"))
        elif a["phase"] == "dwell" and t >= a["until"] - EPS_S:
            a["phase"] = "back"
            self.state = "cross"
            self.leg = ped.Leg("abort_back", [self.position(), a["home"]], 0.0,
                               float(ab["speed_mps"]), True, float(ab["accel_mps2"]),
                               self.accel[1])
            self.sway = None
            self.events.append((t, "cross"))
        elif a["phase"] == "back" and self.leg.done:
            a["end_s"] = t
            del a["phase"], a["until"]
            self.aborts.append(a)
            self.abort = None
            self.state, self.wait_start = "wait", t
            self.settle_until = t + float(ab["settle_s"])
            waiting = self.pp["waiting"]
            room = abs(a["home"][1]) - self.geo.half_width_m - float(waiting["kerb_min_m"])
            self.sway = Sway(self.rng, waiting, self.side, max(room, 0.0))
            self.draw_lead()
            self.events.append((t, "wait"))

    def _start_crossing(self, t: float, vehicles: list[Vehicle]) -> None:
        pp = self.pp
        pos = self.position()
        v0 = self.leg.v if self.sway is None else self.sway.speed  # a rolling start
        wait_s = t - self.wait_start if self.events[-1][1] == "wait" else 0.0
        if self._draw_abort(t, pos, v0, wait_s):
            self.sway = None
            self.anticipated = None
            self.pending = None
            self.events.append((t, "cross"))
            return
        v_c = float(np.clip(self.rng.normal(self.traits.crossing_speed_mps,
                                            pp["crossing_speed_within_sd_mps"]),
                            *pp["crossing_speed_clip_mps"]))
        v_c = max(v_c, hurry_speed(vehicles, pos, self.geo, pp))
        drift = self.direction * float(self.rng.uniform(*pp["cross_drift_range_m"]))
        far = float(self.rng.uniform(*pp["far_offset_range_m"]))
        accel = float(self.rng.uniform(*pp["cross_accel_range_mps2"]))  # hesitant .. brisk
        self.leg = ped.cross_leg(pos, self.side, drift, far, v0, v_c, (accel, self.accel[1]),
                                 self.geo)
        self.sway = None
        self.anticipated = None
        self.events.append((t, "cross"))
        self.crossings.append({"start_s": t, "wait_s": wait_s, "gap": self.open_gap})
        if self.open_gap is not None:
            self.gaps[self.open_gap]["accepted"] = True
        self.pending = None

    def _start_walkaway(self, t: float) -> None:
        self.state = "walkaway"
        self.crossings[-1]["end_s"] = t
        self.leg = ped.walkaway_leg(self.position(), -self.side, self.direction, self.traits,
                                    self.leg.v, self._side_speed(), self.accel, self.geo)
        self.events.append((t, "walkaway"))

    def _finish_round(self, t: float) -> None:
        """At the ball box: the next approach, or the end of the session."""
        self.k += 1
        if self.k >= self.n_cross:
            self.t_end = t + self.end_pause_s
            self.state = "done"
        else:
            self._new_approach(self.position())
            self.state = "approach"
            self.events.append((t, "approach"))

    # --- motion and decisions ----------------------------------------------------------------

    def move(self, dt: float) -> None:
        """Walk the current leg for ``dt`` seconds (swaying on the spot while waiting)."""
        if self.state == "wait" and self.sway is not None:
            self.sway.advance(dt)
        elif self.state not in ("wait", "done"):
            self.leg.step(dt)

    @property
    def gaze_action(self) -> str:
        """The state the gaze process looks by: ``wait_decided`` while waiting with the
        coming gap (or the crossing) decided on."""
        if self.state == "wait" and (self.pending is not None or (
                self.anticipated is not None and self.anticipated[1])):
            return "wait_decided"
        return self.state if self.state != "done" else "walkaway"

    def record_speed(self, t: float, window_s: float = 1.0) -> None:
        """Keep the true speed over the last ``window_s`` (the gap feature's window)."""
        v = self.leg.v if self.state != "wait" else (self.sway.speed if self.sway else 0.0)
        self.speed_hist.append((t, v))
        while self.speed_hist and self.speed_hist[0][0] <= t - window_s - EPS_S:
            self.speed_hist.popleft()

    def mean_speed(self, t: float) -> float:
        """Mean true speed (m/s) of the recorded window up to ``t``."""
        speeds = [s for tt, s in self.speed_hist if tt <= t + EPS_S]
        return float(np.mean(speeds)) if speeds else 0.0

    def evaluates(self, xp: float, t: float) -> bool:
        """Is a gap starting at ``t`` evaluated (waiting, or approaching inside the zone and
        past the turn at the ball box, ``turn_s`` after the approach began)?"""
        if self.state == "wait":
            return True
        return (self.state == "approach" and abs(xp) < self.geo.decision_zone_m
                and t >= self.events[-1][0] + float(self.pp["turn_s"]) - EPS_S)

    def plan_crossing(self, t_pass: float, delay_s: float) -> None:
        """Accepted at ``t_pass``: cross ``delay_s`` later (on reaching the kerb without
        stopping when the delay is over by then)."""
        self.pending = t_pass + delay_s
        if self.state == "approach":
            v_min = float(self.pp["arrival_min_speed_mps"])
            arrive = t_pass + self.leg.remaining() / max(self.leg.v, v_min)
            if self.pending <= arrive:
                self.leg.stop_at_end = False
