"""Re-planning in the loop: the Problem of the moment from the own state and the tracks, and the method's call.

**The Problem of a re-plan** (``problem_from_tracks``). The route stays the scenario's: the same initial
course line, final stage line and objective J = t_f + |d| / V0 (d from the initial course line), so a plan made
on the way steers back to the route and the tail of an optimal plan is again optimal. The own ship is wherever
she is. It is compiled by the one compiler, ``workbench.problem.compile_problem``, from a Scenario built of the
tracks: the own ship at the origin on the scenario's initial course and speed, the remaining distance to the
stage line as the horizon, each acquired track as an ARPA target (bearing, range, course and speed relative to
her, the scenario's length and beam of that target). The compiled problem is then moved into the route frame:
its initial state becomes the own ship's true state (position, heading, yaw rate, speed; time 0 = now) and every
target track and the stage line are shifted by her position. Nothing of the scenario's true targets enters.

**The call** (``Replanner``). A registered planner is called through its ordinary ``solve(problem)``; a
planner whose ``solve_with_details`` takes a ``warm`` start is given the one ``warm_start(details, dt)`` makes of its
previous solve: collocation and shooting (``methods/ocp/warm.py``) start from their previous solution shifted to
now, on the solver they built (the transcription cache), the DP from a bound on J (``methods/dp/planner.BoundHint``:
the same plan, sooner); a
lattice planner whose plans list their lattice states (``stats["node_t_s"]``: the DP) takes over, on a
periodic re-plan, at the current plan's next lattice state, so that the re-plan lies on the same lattice,
reuses the cached move tables and, with unchanged tracks, reproduces the current plan's tail exactly
(Bellman); it re-plans from the own ship's state at once when that state is more than ``max_commit_s`` ahead
or the current plan meets a predicted zone before it, and on every event (a target acquired, lost or
manoeuvring, a predicted zone entry). A reactive method with ``decide(problem_like, own_state, t_s, memory)
-> Decision`` (issue 18's
``sbmpc`` and ``vo``) is called at every re-plan with the tracks as its targets (absolute time), and its course
and speed become a straight plan from the own ship that the autopilot follows until the next decision.

A re-plan that fails, raises, gives no trajectory or takes longer than ``budget_s`` keeps the previous plan
(the event log says which and why). The one-off build of a structure the method meets for the first time (the
plan's ``build_time_s``: a new target count's NLP and its compiled library, decision 50; the DP reports none, its
move tables are in ``stats``) and numba's compilation of a kernel the solve calls for the first time on this
install (``workbench.jit_timing``: the DP's take about 30 s on a fresh install, decision 51) are not counted
against the budget: a ship's system would have them made before sailing, and the loop's outcome would otherwise
depend on whether this machine's caches had them. The latency
logged is the whole wall time. A plan that is not optimal or feasible (a planner under the colreg policy
calls a plan infeasible when the COLREG audit of that plan alone, judged as if the encounter began at the re-plan,
finds a rule broken) is taken only when there is no other plan, or when the current plan meets a predicted zone
and the new one is clearer (its smallest margin larger): otherwise the ship holds the manoeuvre she is on
(docs/decisions.md item 45; before, such a plan was taken whenever it was clear of every predicted zone, and
collocation's re-plans took real port turns that way).

**Close quarters** (``close_quarters``, ``ReplanSettings.close_quarters``). A re-plan whose own ship is inside some
track's zone cannot be planned; by default it is a decision of the ``vo`` method instead, followed as a straight
plan, until a re-plan from outside every zone is the planner's again (its plan taken if it is clear of the
predicted zones, whatever its own audit says); with "refuse" it keeps the current plan, as before decision 53.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import units
from ..colreg import ColregParams
from ..errors import ScenarioError
from ..jit_timing import compile_timer
from ..plan import Plan, PlanStatus, trajectory_plan
from ..problem import Policy, Problem, compile_problem
from ..scenario import OwnShip, Planning, Scenario, Target
from .close_quarters import CLOSE_QUARTERS, reactive_layer, window_margins, zones_entered, zones_holding_start
from .close_quarters import note as close_quarters_note
from .tracker import TrackEstimate

OK = (PlanStatus.OPTIMAL, PlanStatus.FEASIBLE)


@dataclass(frozen=True)
class ReplanSettings:
    """When and how the loop re-plans (SI)."""

    replan_every_s: float = 30.0
    """Periodic re-plan interval (s), while some acquired target is still closing."""
    budget_s: float = 10.0
    """A re-plan whose wall time exceeds this is discarded (the previous plan is kept). A wall-clock limit: a run
    whose re-plans come near it may differ between machines; the default is ~30x the measured warm latencies."""
    max_commit_s: float = 300.0
    """Lattice planners: the longest the current plan is kept before the re-plan takes over at its next lattice
    state (s); beyond it, or when the current plan meets a predicted zone before that state, the re-plan starts
    from the own ship's state."""
    course_change_deg: float = 5.0
    """A track's course change (deg) that, if also statistically significant, is a re-plan event."""
    speed_change_kn: float = 1.0
    """A track's speed change (kn) that, if also statistically significant, is a re-plan event."""
    risk_ds: float = 2.0
    """The periodic re-plans go on while the current plan passes some acquired target within this many Ds (the audit's
    risk band, ``ColregParams.dcpa_risk_ds``) with the closest approach still ahead."""
    lookahead_s: float = 1200.0
    """How far ahead (s) the current plan is checked against the tracks' predicted zones (20 min: beyond it a track's
    velocity error moves her predicted position by more than a zone's size, so an entry predicted that far is
    noise more often than not)."""

    ample_margin_s: float = 60.0
    """Under the colreg policy the re-plans' give-way stage begins this much (s) before the audit's
    (``loop_planning_params``): the audit judges the executed track, whose onset lags the plan's turn by the
    steering and the autopilot, and the true targets, whose TCPA the tracks misjudge by seconds to tens of seconds. A
    plan that turns exactly at the audit's stage is then late by a few seconds about half the time
    (docs/decisions.md item 48). 0: the audit's stage."""

    close_quarters: str = "vo"
    """A re-plan whose own ship is inside a track's zone: "vo" (the velocity-obstacle method decides until she is
    out, ``close_quarters``; the default) or "refuse" (the current plan is kept until she is out, as before
    docs/decisions.md item 53)."""

    imminent_s: float = 240.0
    """With ``close_quarters`` = "vo": a re-plan that finds no clear plan (the planner's status neither optimal nor
    feasible) while the plan to be followed enters some track's zone within this many seconds is a close-quarters
    decision too (0: only inside a zone). 4 min is 1.3-2.7 nm at the 20-40 kn the Imazu ships close at, the range
    where a close-quarters situation begins in open water; on dp's 360 five-seed runs 120 s left 4 runs inside Ds,
    240 and 360 s 2 each, the audit unchanged (docs/decisions.md item 54)."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.imminent_s) and self.imminent_s >= 0):
            raise ValueError(f"ReplanSettings.imminent_s: must be a finite number >= 0, not {self.imminent_s!r}")
        if self.close_quarters not in CLOSE_QUARTERS:
            raise ValueError(f"ReplanSettings.close_quarters: must be one of {', '.join(CLOSE_QUARTERS)}, not "
                             f"{self.close_quarters!r}")
        if not (math.isfinite(self.ample_margin_s) and self.ample_margin_s >= 0):
            raise ValueError("ReplanSettings.ample_margin_s: must be a finite number >= 0, not "
                             f"{self.ample_margin_s!r}")
        for name in ("replan_every_s", "budget_s", "max_commit_s", "lookahead_s", "risk_ds"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"ReplanSettings.{name}: must be a finite number > 0, not {v!r}")


# ------------------------------------------------------------------------------------------------- problems
def _targets(scenario: Scenario, own_x: float, own_y: float, tracks: list[TrackEstimate]) -> tuple[Target, ...]:
    sizes = {t.id: (t.length_m, t.width_m) for t in scenario.targets}
    out = []
    for tr in tracks:
        dx, dy = tr.x_m - own_x, tr.y_m - own_y
        dist = units.m_to_nm(math.hypot(dx, dy))
        if dist > 50.0:  # beyond the scenario format's range: not a target of this encounter yet
            continue
        length, width = sizes.get(tr.id, (150.0, 25.0))
        out.append(Target(id=tr.id, bearing_deg=float(units.course_to_deg(math.atan2(dx, dy))) % 360.0,
                          distance_nm=max(dist, 1e-6), course_deg=float(units.course_to_deg(tr.course_rad)) % 360.0,
                          speed_kn=min(units.ms_to_kn(tr.speed_ms), 50.0), length_m=length, width_m=width))
    return tuple(out)


def problem_from_tracks(scenario: Scenario, own_state, tracks: list[TrackEstimate], shape: str, policy: str,
                        maneuver: str | None = None, scale=None, check_start: bool = True) -> Problem | None:
    """The Problem of a re-plan (module docstring): own_state (6,) the own ship's state (route frame; its time is
    the tracks' time and becomes the problem's time 0), tracks the acquired tracks at that time. None when the own
    ship is on or past the stage line. ScenarioError when she is inside a track's zone (no plan can start there;
    ``compile_problem``'s check, at the scenario's initial course and speed), unless ``check_start`` is False
    (``close_quarters.zones_holding_start`` then judges her start at her true heading and speed)."""
    x = np.asarray(own_state, dtype=float)
    course0 = units.deg_to_rad(scenario.own_ship.course_deg)
    along = x[0] * math.sin(course0) + x[1] * math.cos(course0)
    horizon_m = units.nm_to_m(scenario.planning.horizon_nm)
    left = horizon_m - along
    if left <= 1.0:
        return None
    local = Scenario(name=scenario.name, description=f"re-plan at t = {x[5]:.1f} s",
                     own_ship=OwnShip(preset=scenario.own_ship.preset, course_deg=scenario.own_ship.course_deg,
                                      speed_kn=scenario.own_ship.speed_kn),
                     conditions=scenario.conditions,
                     planning=Planning(horizon_nm=min(units.m_to_nm(left), 100.0),
                                       maneuver=scenario.planning.maneuver,
                                       min_speed_kn=scenario.planning.min_speed_kn),
                     targets=_targets(scenario, x[0], x[1], tracks))
    pb = compile_problem(local, shape, scale=scale, maneuver=maneuver, policy=policy, check_start=check_start)
    return to_route_frame(pb, x, horizon_m)


def to_route_frame(problem: Problem, own_state, horizon_m: float) -> Problem:
    """A problem compiled with the own ship at the origin, moved so that she is at own_state's position (route
    frame), with own_state's heading, yaw rate and speed as the initial state at time 0 and the route's horizon."""
    x = np.asarray(own_state, dtype=float)
    x0 = np.array([x[0], x[1], x[2], x[3], x[4], 0.0])
    targets = tuple(dataclasses.replace(t, x0_m=t.x0_m + x[0], y0_m=t.y0_m + x[1]) for t in problem.targets)
    return dataclasses.replace(problem, x0=x0, targets=targets, horizon_m=float(horizon_m))


def absolute_time(problem: Problem, t0_s: float) -> Problem:
    """The same problem with the clock of the simulation: targets' positions at time t (s) since the start of the
    encounter, the initial state's time t0_s (what a reactive ``decide`` reads)."""
    targets = tuple(dataclasses.replace(t, x0_m=t.x0_m - t.vx_ms * t0_s, y0_m=t.y0_m - t.vy_ms * t0_s)
                    for t in problem.targets)
    x0 = np.array(problem.x0, dtype=float)
    x0[5] = t0_s
    return dataclasses.replace(problem, x0=x0, targets=targets)


def predicted(tracks: list[TrackEstimate], t_s: float) -> list[TrackEstimate]:
    """The tracks moved on at constant velocity to t_s (covariances as they are: for the problem only)."""
    return [dataclasses.replace(tr, t_s=t_s, x_m=tr.x_m + tr.vx_ms * (t_s - tr.t_s),
                                y_m=tr.y_m + tr.vy_ms * (t_s - tr.t_s)) for tr in tracks]


@functools.lru_cache(maxsize=8)
def loop_planning_params(margin_s: float) -> ColregParams:
    """The audit's ``ColregParams`` with the give-way stage (rules 8(a), 16) moved margin_s (s) earlier: TCPA
    ``give_way_tcpa_s`` + margin_s and the range ``give_way_range_ds`` scaled by the same factor. One (frozen)
    instance per margin: every re-plan's problem carries the same."""
    p = ColregParams()
    f = (p.give_way_tcpa_s + margin_s) / p.give_way_tcpa_s
    return dataclasses.replace(p, give_way_tcpa_s=p.give_way_tcpa_s + margin_s,
                               give_way_range_ds=p.give_way_range_ds * f)


def latch_duties(problem: Problem, latched: dict) -> Problem:
    """The problem with the own ship's duties held from the re-plan that first gave each target one.

    ``compile_problem`` classifies every target from the own ship's initial course and speed at the start of the
    problem; a re-plan's start lies on the way, where a target the own ship is already giving way to may no longer
    count as at risk, and her duty (no turn to port before she is past and clear, rule 14/15) would be lost with
    the classification: the plan would turn back to the route across her bow. So, as the audit judges an encounter
    by its first class with risk, a duty once found is kept for that target (``latched``: id -> Duty, updated in
    place); the planners' restrictions end it when she is past and clear (``forbidden_states``)."""
    if not problem.duties and not latched:
        return problem
    index = {t.id: i for i, t in enumerate(problem.targets)}
    for d in problem.duties:
        latched.setdefault(d.target_id, d)
    duties = tuple(dataclasses.replace(d, index=index[tid]) for tid, d in sorted(latched.items()) if tid in index)
    return dataclasses.replace(problem, duties=tuple(sorted(duties, key=lambda d: d.index)))


# ------------------------------------------------------------------------------------------------- plans
def shifted(plan: Plan, t0_s: float) -> Plan:
    """``plan`` with its times moved by t0_s (a re-plan's times start at 0), its lattice states' times too."""
    stats = plan.stats
    if "node_t_s" in stats:
        stats = {**stats, "node_t_s": [t + t0_s for t in stats["node_t_s"]]}
    return dataclasses.replace(plan, t_s=plan.t_s + t0_s, stats=stats)


def state_at(plan: Plan, t_s: float) -> np.ndarray:
    """The plan's state (6,) at t_s, linear between samples (exact at a sample)."""
    return np.array([np.interp(t_s, plan.t_s, a) for a in plan.states.T])


def splice(route: Problem, method: str, old: Plan, new: Plan, t_switch: float) -> Plan:
    """The old plan up to t_switch, then the new one (which starts there)."""
    keep = old.t_s < t_switch - 1e-6
    states = np.vstack([old.states[keep], new.states])
    controls = np.vstack([old.controls[keep], new.controls])
    return trajectory_plan(route, method, states, controls, new.status, new.solve_time_s, message=new.message,
                           stats=dict(new.stats))


def straight_plan(route: Problem, method: str, own_state, course_rad: float, speed_ms: float, rpm: float,
                  message: str, stats: dict) -> Plan:
    """A straight run from own_state (6, absolute time) on course_rad at speed_ms to beyond the stage line, sampled
    every 10 s (a reactive decision as a plan the autopilot follows)."""
    x = np.asarray(own_state, dtype=float)
    along = route.along_track(x[0], x[1])
    v_along = speed_ms * math.cos(course_rad - route.course0_rad)
    left = max(route.horizon_m - along, 0.0)
    dur = (left / v_along if v_along > 0.1 else 3600.0) + 600.0
    t = np.arange(0.0, dur + 10.0, 10.0)
    states = np.column_stack([x[0] + speed_ms * math.sin(course_rad) * t, x[1] + speed_ms * math.cos(course_rad) * t,
                              np.full(t.size, course_rad), np.zeros(t.size), np.full(t.size, speed_ms), x[5] + t])
    controls = np.column_stack([np.zeros(t.size), np.full(t.size, rpm)])
    plan = trajectory_plan(route, method, states, controls, PlanStatus.FEASIBLE, 0.0, message=message, stats=stats)
    return plan


def min_margin(problem: Problem, plan_rel: Plan, t_from: float = 0.0, t_to: float = math.inf) -> float:
    """Smallest implicit zone margin (dimensionless, < 0 inside) of a plan (times relative to the problem's 0)
    between t_from and t_to against the problem's targets (``close_quarters.window_margins``); +inf without targets
    or samples."""
    g = window_margins(problem, plan_rel, t_from, t_to)
    return float(g.min()) if g.size else math.inf


# ------------------------------------------------------------------------------------------------- the caller
@dataclass
class ReplanResult:
    """What one re-plan did (times absolute, s; latencies wall-clock, s)."""

    t_s: float
    reason: str
    plan: Plan | None
    """The plan to follow from now on (spliced if the re-plan took over later), or None to keep the current one."""
    status: str
    accepted: bool
    latency_s: float
    solve_s: float
    start: str
    """"now" (from the own ship's state), "node at T s" (a lattice state of the current plan) or "decision"."""
    n_targets: int
    message: str = ""
    warm: bool = False
    J_s: float = math.nan

    def to_row(self) -> dict[str, Any]:
        return {"t_s": self.t_s, "event": "replan", "reason": self.reason, "status": self.status,
                "accepted": self.accepted, "latency_ms": 1e3 * self.latency_s, "solve_ms": 1e3 * self.solve_s,
                "start": self.start, "warm": self.warm, "targets": self.n_targets, "J_s": self.J_s,
                "message": self.message}


@dataclass
class Replanner:
    """Calls one method on the problems of the moment (module docstring). ``route`` is the scenario's own problem
    (route frame, true initial targets): the frame executed and spliced plans are built in."""

    method: Any
    scenario: Scenario
    route: Problem
    shape: str
    policy: str
    maneuver: str | None
    settings: ReplanSettings = field(default_factory=ReplanSettings)
    scale: Any = None
    current: Plan | None = None
    _details: Any = None
    _details_t0: float = 0.0
    _details_n: int = -1
    _memory: Any = None
    last_problem: Problem | None = None
    """The problem of the last re-plan (for the loop's zone screen)."""
    record: list | None = None
    """If a list: each solve's (problem, warm start or None) is appended (benchmarks/bench_replan.py re-solves them
    cold)."""
    in_close_quarters: bool = False
    """Whether a close-quarters episode is on (``close_quarters``): from its first decision until a plan of the
    planner is taken again."""
    _cq_method: Any = None
    _cq_memory: Any = None
    duties: dict = field(default_factory=dict)
    """Under the colreg policy: the own ship's duty to each target (by id), latched at the first re-plan that gave
    her one (``latch_duties``)."""

    @property
    def name(self) -> str:
        return str(self.method.name)

    @property
    def reactive(self) -> bool:
        return callable(getattr(self.method, "decide", None))

    @property
    def deciding(self) -> bool:
        """Whether the plan followed is a held decision (a reactive method's, or a close-quarters decision): the
        loop decides again at least every ``run.REACTIVE_EVERY_S``."""
        return self.reactive or self.in_close_quarters

    @property
    def warm_capable(self) -> bool:
        """Whether the method takes a warm start: ``solve_with_details(problem, warm=...)`` and ``warm_start(details,
        dt_s)`` (the CasADi methods, ``methods/ocp/warm.py``)."""
        fn = getattr(self.method, "solve_with_details", None)
        return fn is not None and callable(getattr(self.method, "warm_start", None)) and \
            "warm" in inspect.signature(fn).parameters

    def problem(self, own_state, tracks) -> Problem | None:
        """``problem_from_tracks`` with this re-planner's scenario, shape, policy, manoeuvre and scale, and the
        latched duties (``latch_duties``)."""
        pb = problem_from_tracks(self.scenario, own_state, tracks, self.shape, self.policy, self.maneuver, self.scale,
                                 check_start=self.settings.close_quarters == "refuse")
        if pb is None:
            return None
        pb = latch_duties(pb, self.duties)
        if pb.policy is Policy.COLREG and self.settings.ample_margin_s > 0:
            pb = dataclasses.replace(pb, planning_colreg=loop_planning_params(self.settings.ample_margin_s))
        return pb

    def replan(self, t_s: float, own_state, tracks: list[TrackEstimate], reason: str) -> ReplanResult:
        """Re-plan at t_s from own_state (6,) with the acquired ``tracks`` (at t_s)."""
        clock = time.perf_counter()
        try:
            out = self._replan(t_s, np.asarray(own_state, float), tracks, reason, clock)
        except ScenarioError as exc:
            out = ReplanResult(t_s, reason, None, "refused", False, time.perf_counter() - clock, 0.0, "now",
                               len(tracks),
                               f"no problem: {exc}")
        except Exception as exc:  # noqa: BLE001 - a method's crash keeps the previous plan, logged
            out = ReplanResult(t_s, reason, None, "failed", False, time.perf_counter() - clock, 0.0, "now", len(tracks),
                               f"{type(exc).__name__}: {exc}")
        if out.accepted and out.plan is not None:
            self.current = out.plan
            if out.start != "decision":  # the planner's plan again: the close-quarters episode is over
                self.in_close_quarters, self._cq_memory = False, None
        return out

    # -------------------------------------------------------------------------------------------- internals
    def _replan(self, t_s, x, tracks, reason, clock) -> ReplanResult:
        if self.reactive:
            return self._decide(t_s, x, tracks, reason, clock)
        now = None  # the problem from the own ship's state, once compiled for the close-quarters check
        if self.settings.close_quarters != "refuse" and tracks:
            now = self.problem(x, tracks)
            inside = zones_holding_start(now) if now is not None else []
            if now is not None and inside:
                return self._close_quarters(t_s, x, now, inside, reason, clock)
        start, t0, x_start, tr_start = "now", t_s, x, tracks
        anchor = self._anchor(t_s, x, tracks) if reason == "periodic" else None
        if anchor is not None:
            t0, x_start = anchor
            tr_start = predicted(tracks, t0)
            start = f"node at {t0:.0f} s"
        pb = self.last_problem = now if now is not None and anchor is None else self.problem(x_start, tr_start)
        if pb is None:
            return ReplanResult(t_s, reason, None, "past the line", False, time.perf_counter() - clock, 0.0, start,
                                len(tracks), "the own ship is on the stage line")
        solve_clock = time.perf_counter()
        with compile_timer() as jit:  # numba's first compilation of a kernel: one-off too (module doc)
            plan_rel, warm = self._solve(pb, t0)
        solve_s = time.perf_counter() - solve_clock
        new = shifted(plan_rel, t0)
        if self.current is not None and t0 > t_s + 1e-9:
            new = splice(self.route, self.name, self.current, new, t0)
        latency = time.perf_counter() - clock
        build = float(plan_rel.build_time_s or 0.0) + jit.seconds  # one-off: not the budget's (module doc)
        build = min(build, latency) if math.isfinite(build) and build > 0.0 else 0.0
        accepted, note = self._accept(pb, plan_rel, latency - build, t_s, x, tracks)
        if now is not None and self.settings.imminent_s > 0 and plan_rel.status not in OK:
            followed = new if accepted else self.current
            ahead = [] if followed is None else zones_entered(now, shifted(followed, -t_s), self.settings.imminent_s)
            if ahead:
                return self._close_quarters(t_s, x, now, ahead, reason, clock,
                                            f"no clear plan ({plan_rel.status.value}) and the zone of target "
                                            f"{', '.join(map(str, ahead))} within {self.settings.imminent_s:g} s")
        if latency > self.settings.budget_s >= latency - build:  # the build made the difference: say so
            note = "; ".join(n for n in (note, f"{latency:.2f} s, {build:.2f} s of it a one-off build, not counted "
                                         f"against the {self.settings.budget_s:g} s budget") if n)
        msg = "; ".join(m for m in (note, plan_rel.message) if m)
        return ReplanResult(t_s, reason, new if accepted else None, plan_rel.status.value, accepted, latency, solve_s,
                            start, pb.n_targets, msg, warm, float(plan_rel.J_s + t0))

    def _solve(self, pb: Problem, t0: float) -> tuple[Plan, bool]:
        if not self.warm_capable:
            if self.record is not None:
                self.record.append((pb, None))
            return self.method.solve(pb), False
        start = None
        if self._details is not None and self._details_n == pb.n_targets:
            start = self.method.warm_start(self._details, t0 - self._details_t0)
        if self.record is not None:
            self.record.append((pb, start))
        plan, details = self.method.solve_with_details(pb, warm=start)
        if start is not None and plan.status not in OK and not getattr(self.method, "warm_exact", False):
            # the warm start did not converge: the method's own start (not for a method whose warm start cannot
            # change the plan, the DP's bound)
            plan, details = self.method.solve_with_details(pb)
            plan = dataclasses.replace(plan, message=f"warm start failed, solved from the method's own guess; "
                                                     f"{plan.message}")
            start = None
        if plan.status in OK:
            self._details, self._details_t0, self._details_n = details, t0, pb.n_targets
        return plan, start is not None

    def _anchor(self, t_s, x, tracks) -> tuple[float, np.ndarray] | None:
        """(time, state) of the current plan's next lattice state, when the re-plan may take over there."""
        cur = self.current
        if cur is None or "node_t_s" not in cur.stats:
            return None
        nodes = np.asarray(cur.stats["node_t_s"], float)
        ahead = nodes[nodes >= t_s - 1e-6]
        if ahead.size == 0 or ahead[0] - t_s > self.settings.max_commit_s:
            return None
        t_n = float(ahead[0])
        if t_n > t_s + 1e-6 and tracks:  # the part kept until then must be clear of the tracks' predicted zones
            pb = self.problem(x, tracks)
            if pb is None or min_margin(pb, shifted(cur, -t_s), 0.0, t_n - t_s) < 0.0:
                return None
        return t_n, state_at(cur, t_n)

    def _accept(self, pb: Problem, plan_rel: Plan, latency: float, t_s, x, tracks) -> tuple[bool, str]:
        if plan_rel.n_samples < 2 or not np.all(np.isfinite(plan_rel.states)):
            return False, "no trajectory: the current plan is kept"
        if latency > self.settings.budget_s:
            return False, f"over the {self.settings.budget_s:g} s budget ({latency:.2f} s): the current plan is kept"
        if plan_rel.status in OK:
            return True, ""
        if self.current is None:
            return True, "accepted although not optimal: there is no other plan"
        if self.in_close_quarters and min_margin(pb, plan_rel, 0.0, self.settings.lookahead_s) >= 0.0:
            return True, ("accepted although not optimal: it is clear of the predicted zones and replaces a "
                          "close-quarters decision")
        now = self.problem(x, tracks)
        if now is None:
            return False, "the current plan is kept"
        cur = min_margin(now, shifted(self.current, -t_s), 0.0, self.settings.lookahead_s)
        new = min_margin(pb, plan_rel, 0.0, self.settings.lookahead_s)
        if cur < 0.0 and new > cur:
            return True, ("accepted although not optimal: the current plan meets a predicted zone and this one is "
                          "clearer")
        return False, "not optimal: the current plan is kept"

    def _close_quarters(self, t_s, x, pb: Problem, inside: list[int], reason, clock, why: str = "") -> ReplanResult:
        """A decision of the reactive layer (``close_quarters``) from the own ship's state, held as a straight plan.
        ``inside``: the ids of the zones that hold her, or of those ahead when ``why`` (the log's words) is given."""
        if self._cq_method is None:
            self._cq_method = reactive_layer(self.settings.close_quarters)
        self.last_problem = pb
        solve_clock = time.perf_counter()
        d = self._cq_method.decide(absolute_time(pb, t_s), x, t_s, self._cq_memory)
        solve_s = time.perf_counter() - solve_clock
        self._cq_memory, self.in_close_quarters = d.memory, True
        msg = close_quarters_note(inside, self.settings.close_quarters, d.behaviour, why)
        msg += f" ({d.note})" if d.note else ""
        plan = straight_plan(self.route, self.name, x, d.course_rad, d.speed_ms, d.rpm, msg,
                             {"decision": d.behaviour, "close_quarters": inside})
        return ReplanResult(t_s, reason, plan, "decided", True, time.perf_counter() - clock, solve_s, "decision",
                            pb.n_targets, msg)

    def _decide(self, t_s, x, tracks, reason, clock) -> ReplanResult:
        pb = self.last_problem = self.problem(x, tracks)
        if pb is None:
            return ReplanResult(t_s, reason, None, "past the line", False, time.perf_counter() - clock, 0.0,
                                "decision", len(tracks))
        solve_clock = time.perf_counter()
        d = self.method.decide(absolute_time(pb, t_s), x, t_s, self._memory)
        solve_s = time.perf_counter() - solve_clock
        self._memory = d.memory
        plan = straight_plan(self.route, self.name, x, d.course_rad, d.speed_ms, d.rpm,
                             f"decision {d.behaviour}{': ' + d.note if d.note else ''}", {"decision": d.behaviour})
        return ReplanResult(t_s, reason, plan, "decided", True, time.perf_counter() - clock, solve_s, "decision",
                            pb.n_targets, d.behaviour)
