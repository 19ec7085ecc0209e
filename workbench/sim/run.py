"""One closed-loop encounter: the world, the radar and tracker, the re-planning method and the autopilot in a loop.

Every ``dt_s`` (the autopilot's sample, 0.5 s): the targets' behaviours look at the true own ship and the targets
move; on a radar scan the tracker takes the returns and the loop decides whether to re-plan (``events``); the
autopilot (``workbench.tracking.PlanFollower``: LOS guidance along the plan followed, the Ziegler-Nichols PID,
the speed loop) commands rudder and rpm, and the own ship moves: ``workbench.model.dynamics`` with the steering
gear (``workbench.tracking.closed_loop.PlantStep``, the tracking loop's step traced into CasADi). The own ship
and the true targets are recorded every ``record_interval_s`` (1 s) until the own ship crosses the stage line,
or until ``max_time_factor`` x the straight run's time + 600 s.

Re-plan events (the first that applies is the logged reason; several at one scan make one re-plan):
a target acquired or lost, a track whose velocity changed (statistically significant, and by at least
``course_change_deg`` or ``speed_change_kn``), the current plan meeting a track's predicted zone within
``lookahead_s`` (checked every ``ZONE_CHECK_EVERY_S``: a screen with the zones' containing circles, then the exact
margins of the last re-plan's problem moved to the tracks of the moment, ``moved_problem``),
and every ``replan_every_s`` while the current plan still passes some acquired target within 2 Ds (the audit's risk
band) with the closest approach ahead: a plan that passes every track by more has nothing to refine, and a track
whose prediction comes closer again shows as a predicted zone entry. A zone-entry
re-plan is repeated at most every ``ZONE_EVENT_GAP_S``.

Randomness: one ``numpy.random.SeedSequence(seed)`` spawns the radar's generator (child 0) and one per target
(child 1 + j, the random behaviour's draws): the same seed gives the same run, whatever else runs.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import units
from ..plan import Plan, trajectory_plan
from ..problem import compile_problem
from ..registry import get_method
from ..scenario import Scenario
from ..tracking.closed_loop import Disturbance, PlanFollower, TrackingSettings, plant_step_function
from .behaviours import BEHAVIOURS, BehaviourParams
from .radar import RadarSettings, scan
from .replan import Replanner, ReplanResult, ReplanSettings, shifted, straight_plan
from .tracker import Tracker, TrackerSettings, TrackEstimate, velocity_change
from .world import World

DEFAULT_AUTOPILOT_RULE = "tyreus-luyben"
"""The autopilot's tuning rule in the loop: the best-damped of the tracking package's rules (docs/tracking.md). With
the Ziegler-Nichols default the heading overshoots a planned return to the course by up to 5.4 deg (imazu05, dp,
colreg targets; Tyreus-Luyben 3.0 deg), a transient to port that the audit would read as a port alteration."""
DEFAULT_AUDIT_DEADBAND_DEG = 5.0
"""The executed track's heading deadband in the audit (deg; the audit of plans uses 2 deg): an autopilot settling on
a new course overshoots by a few degrees (Tyreus-Luyben: 3.0 deg above), which is not an alteration of course."""
ZONE_EVENT_GAP_S = 60.0
"""Least time (s) since the last re-plan before a predicted zone entry makes another (the tracks' noise makes a
close pass flicker in and out of a predicted zone from scan to scan; a zone no plan can avoid must not make the
loop re-plan at every scan). After a re-plan that was not taken, the next zone-entry re-plan waits for the
periodic one's time (``replan_every_s``)."""
ZONE_CHECK_EVERY_S = 15.0
"""How often (s) the current plan is checked against the tracks' predicted zones (every fifth scan)."""

REACTIVE_EVERY_S = 30.0
"""A reactive method (``decide``) decides at least this often (s; ``--replan-every`` when shorter), whatever the
risk: its decision is a course held until the next one, so without it the ship held the last evasive course past
the line (imazu12, sbmpc: 64 deg off the route for 95 min). 30 s is ten radar scans, short against the minutes
these ships take to alter course by tens of degrees; Johansen et al. (2016) decide every 5 s for small craft."""


@dataclass(frozen=True)
class SimSettings:
    """Everything a closed-loop run is set with besides the scenario, method, policy, behaviours and seed."""

    radar: RadarSettings = field(default_factory=RadarSettings)
    tracker: TrackerSettings = field(default_factory=TrackerSettings)
    replan: ReplanSettings = field(default_factory=ReplanSettings)
    behaviour: BehaviourParams = field(default_factory=BehaviourParams)
    autopilot: TrackingSettings = field(default_factory=lambda: TrackingSettings(rule=DEFAULT_AUTOPILOT_RULE))
    """The tracking autopilot (``workbench.tracking``), with the Tyreus-Luyben rule (``DEFAULT_AUTOPILOT_RULE``)."""
    audit_deadband_deg: float = DEFAULT_AUDIT_DEADBAND_DEG
    """Heading deadband (deg) of the COLREG audit of the executed track (``ColregParams.course_deadband_deg``)."""
    shape: str = "ellipse"
    """The ship shape the COLREG zone policy gives (as ``workbench plan --shape``)."""
    max_time_factor: float = 2.0
    """The run stops unfinished after this x the straight run's time + 600 s."""

    def to_dict(self) -> dict[str, Any]:
        from dataclasses import asdict

        return asdict(self)


@dataclass
class SimResult:
    """A closed-loop run (SI units, times from the start of the encounter)."""

    scenario: Scenario
    method: str
    policy: str
    behaviours: tuple[str, ...]
    seed: int
    settings: SimSettings
    executed: Plan
    """The own ship's executed trajectory (route frame), a Plan of method ``<method>-loop`` cut at the stage line."""
    target_ids: tuple[int, ...]
    t_s: np.ndarray
    """(n,) record times, the executed plan's before its cut."""
    own: np.ndarray
    """(n, 6) the own ship's recorded states (x, y, psi, r, V, t) at the record times."""
    targets: np.ndarray
    """(n, J, 4) true x, y, vx, vy of every target at the record times."""
    modes: list[list[tuple[float, str]]]
    """Per target: (t_s, what her behaviour does from then), the first at 0."""
    track_rows: list[dict]
    """One row per track and scan: t_s, id, x_m, y_m, vx_ms, vy_ms, sd_pos_m, acquired, manoeuvring, nis."""
    events: list[dict]
    replans: list[ReplanResult]
    plans: list[tuple[float, Plan]]
    """(time taken over, plan followed from then) of every accepted plan."""
    reached: bool
    wall_time_s: float
    zone_radius_m: dict[int, float] = field(default_factory=dict)
    """Per target: the radius of her zone's containing circle at the largest risk scale (m), from the scenario."""

    @property
    def n_targets(self) -> int:
        return len(self.target_ids)


def target_behaviours(scenario: Scenario, behaviour: str | list[str] | None) -> tuple[str, ...]:
    """One behaviour per target: ``behaviour`` for all (a name), per target (a list), or the scenario's own
    ``behaviour`` keys (None or "file"; cv where a target has none)."""
    names: list[str]
    if behaviour is None or behaviour == "file":
        names = [str(t.behaviour or "cv") for t in scenario.targets]
    elif isinstance(behaviour, str):
        names = [behaviour] * len(scenario.targets)
    else:
        names = [str(b) for b in behaviour]
        if len(names) != len(scenario.targets):
            raise ValueError(f"behaviour: {len(names)} behaviours for {len(scenario.targets)} targets")
    for n in names:
        if n not in BEHAVIOURS:
            raise ValueError(f"behaviour: unknown behaviour {n!r}; choose one of {', '.join(BEHAVIOURS)}")
    return tuple(names)


class _Events:
    """The re-plan triggers (module docstring) and what they compare with."""

    def __init__(self, settings: ReplanSettings, ds_m: float) -> None:
        self.settings, self.ds_m = settings, ds_m
        self.used: dict[int, TrackEstimate] = {}
        self.last_replan_s = 0.0
        self.zone_after_s = 0.0
        self.next_zone_check_s = 0.0
        self.radius: dict[int, float] = {}

    def reasons(self, t_s: float, x, est: list[TrackEstimate], replanner: Replanner) -> list[str]:
        s = self.settings
        ids = {e.id for e in est}
        out = [f"target {i} acquired" for i in sorted(ids - set(self.used))]
        out += [f"target {i} lost" for i in sorted(set(self.used) - ids)]
        for e in est:
            then = self.used.get(e.id)
            if then is None:
                continue
            changed, dc, dv = velocity_change(e, then)
            if changed and (dc >= s.course_change_deg or dv >= s.speed_change_kn):
                out.append(f"target {e.id} changed course {dc:.0f} deg / speed {dv:.1f} kn")
        if est and t_s >= self.zone_after_s and t_s >= self.next_zone_check_s and replanner.current is not None:
            self.next_zone_check_s = t_s + ZONE_CHECK_EVERY_S
            hit = self._zone_entry(t_s, x, est, replanner)
            if hit:
                out.append(hit)
        if replanner.deciding:  # a held decision is a fixed course: decide again, at risk or not
            if not out and t_s - self.last_replan_s >= min(s.replan_every_s, REACTIVE_EVERY_S) - 1e-9:
                out.append("periodic")
        elif not out and t_s - self.last_replan_s >= s.replan_every_s - 1e-9 and self._at_risk(t_s, est, replanner):
            out.append("periodic")
        return out

    def _at_risk(self, t_s: float, est, replanner: Replanner) -> bool:
        """Whether the current plan still passes some acquired target within ``risk_ds`` Ds in the future (her
        track predicted at constant velocity, the plan's samples within the lookahead)."""
        plan = replanner.current
        if plan is None:
            return bool(est)
        sel = (plan.t_s >= t_s) & (plan.t_s <= t_s + self.settings.lookahead_s)
        if not sel.any():
            return False
        tt, px, py = plan.t_s[sel] - t_s, plan.x_m[sel], plan.y_m[sel]
        for e in est:
            d = np.hypot(px - (e.x_m + e.vx_ms * tt), py - (e.y_m + e.vy_ms * tt))
            k = int(np.argmin(d))
            if d[k] <= self.settings.risk_ds * self.ds_m and k > 0:  # closest approach ahead, inside the risk band
                return True
        return False

    def _zone_entry(self, t_s, x, est, replanner: Replanner) -> str:
        """A reason when the current plan meets a track's predicted zone within the lookahead, else ""."""
        plan = replanner.current
        if plan is None:
            return ""
        sel = (plan.t_s >= t_s) & (plan.t_s <= t_s + self.settings.lookahead_s)
        if not sel.any():
            return ""
        tt, px, py = plan.t_s[sel], plan.x_m[sel], plan.y_m[sel]
        near = False
        for e in est:
            r = self.radius.get(e.id)
            if r is None:
                near = True
                break
            d = np.hypot(px - (e.x_m + e.vx_ms * (tt - t_s)), py - (e.y_m + e.vy_ms * (tt - t_s)))
            if d.min() < r:
                near = True
                break
        if not near:
            return ""
        pb = moved_problem(replanner.last_problem, x, est)
        if pb is None:  # another set of targets than the last re-plan's: compile the problem of the moment
            try:
                pb = replanner.problem(x, est)
            except Exception:  # noqa: BLE001 - inside a zone already: that is a zone entry too
                return "inside a predicted zone"
        if pb is None:
            return ""
        rel = shifted(plan, -t_s)
        g = pb.margins(rel.t_s[sel], rel.x_m[sel], rel.y_m[sel], rel.psi_rad[sel], rel.v_m_s[sel])
        if g.min() >= 0.0:
            return ""
        k, j = np.unravel_index(int(np.argmin(g)), g.shape)
        return f"zone of target {pb.targets[j].id} predicted at t = {tt[k]:.0f} s"

    def consumed(self, t_s: float, est: list[TrackEstimate], taken: bool, problem_radius: dict[int, float]) -> None:
        self.used = {e.id: e for e in est}
        self.last_replan_s = t_s
        self.zone_after_s = t_s + (ZONE_EVENT_GAP_S if taken else self.settings.replan_every_s)
        self.radius.update(problem_radius)


def moved_problem(problem, own_state, tracks: list[TrackEstimate]):
    """The last re-plan's problem moved to now: the own ship's state at time 0 and each target where her track is now,
    with her track's velocity and course (zone sizes as they were); None when the targets are not the same."""
    if problem is None or [t.id for t in problem.targets] != [e.id for e in tracks]:
        return None
    import dataclasses

    x = np.asarray(own_state, dtype=float)
    targets = tuple(dataclasses.replace(t, x0_m=e.x_m, y0_m=e.y_m, vx_ms=e.vx_ms, vy_ms=e.vy_ms,
                                        course_rad=e.course_rad, speed_ms=e.speed_ms,
                                        zone=dataclasses.replace(t.zone, course_rad=e.course_rad))
                    for t, e in zip(problem.targets, tracks, strict=True))
    return dataclasses.replace(problem, targets=targets, x0=np.array([x[0], x[1], x[2], x[3], x[4], 0.0]))


def _zone_radii(problem) -> dict[int, float]:
    """Per target id: radius (m) of the circle containing her zone at the problem's largest risk scale."""
    s = problem.max_scale
    out = {}
    for t in problem.targets:
        z = t.zone
        out[t.id] = s * (z.radius_m if z.shape.value == "circle" else max(z.extent(), z.radius_m + z.ring_m))
    return out


def simulate_encounter(scenario: Scenario, method: str, *, policy: str = "colreg",
                       behaviour: str | list[str] | None = None, seed: int = 0, settings: SimSettings | None = None,
                       options: dict | None = None, maneuver: str | None = None, keep_plans: bool = True,
                       method_object=None, record: list | None = None) -> SimResult:
    """Run one closed-loop encounter (module docstring). ``method`` is a registered method's name, ``options`` its
    settings (``--set``); ``method_object`` an already built instance to reuse (a suite's worker keeps one);
    ``record`` a list that collects every re-plan's (problem, warm start) (``Replanner.record``)."""
    clock = time.perf_counter()
    settings = settings or SimSettings()
    names = target_behaviours(scenario, behaviour)
    route = compile_problem(scenario, settings.shape, maneuver=maneuver, policy=policy)
    ship = route.ship
    planner = method_object if method_object is not None else get_method(method, **(options or {}))
    replanner = Replanner(planner, scenario, route, settings.shape, policy, maneuver, settings.replan, record=record)
    seq = np.random.SeedSequence(int(seed))
    children = seq.spawn(1 + len(scenario.targets))
    radar_rng = np.random.default_rng(children[0])
    t_straight = route.horizon_m / route.speed0_ms
    t_max = settings.max_time_factor * t_straight + 600.0
    world = World(scenario, list(names), [np.random.default_rng(c) for c in children[1:]], settings.behaviour,
                  t_max)
    tracker = Tracker(settings.tracker)
    events = _Events(settings.replan, route.ds_m)
    follower = PlanFollower(ship, settings.autopilot, None, (route.bounds.speed_min_ms, route.bounds.speed_max_ms))
    h = follower.dt_s
    plant = plant_step_function(ship, follower.te_s, Disturbance(), h)
    scan_every = max(1, int(round(settings.radar.scan_period_s / h)))
    rec_every = follower.record_every
    log: list[dict] = []
    replans: list[ReplanResult] = []
    plans: list[tuple[float, Plan]] = []

    x0 = np.array(route.x0, dtype=float)
    first = replanner.replan(0.0, x0, [], "start")
    replans.append(first)
    if replanner.current is None:  # the method gave nothing at all: hold the initial course and speed
        replanner.current = straight_plan(route, planner.name, x0, route.course0_rad, route.speed0_ms,
                                          float(route.u0[1]), "fallback: hold course and speed", {})
        log.append({"t_s": 0.0, "event": "fallback", "reason": "start",
                    "message": f"the first plan failed ({first.message}); holding course and speed"})
    plans.append((0.0, replanner.current))
    z = follower.start(replanner.current)
    ids = tuple(t.id for t in world.targets)
    rows, held, tgt_rows = [], [], []
    modes = [[(0.0, tg.behaviour.mode)] for tg in world.targets]
    track_rows: list[dict] = []
    reached = False
    n_max = int(math.ceil(t_max / h))
    for k in range(n_max + 1):
        t = k * h
        x = z[:6].copy()
        x[5] = t
        if k and k % scan_every == 0:
            _scan(settings, t, x, world, tracker, radar_rng, track_rows)
            est = tracker.estimates(t)
            reasons = events.reasons(t, x, est, replanner)
            if reasons:
                res = replanner.replan(t, x, est, "; ".join(reasons))
                replans.append(res)
                if res.accepted and res.plan is not None:
                    follower.follow(res.plan)
                    plans.append((t, res.plan))
                pb = replanner.last_problem
                events.consumed(t, est, res.accepted, _zone_radii(pb) if pb is not None else {})
        world.decide(t, x)
        for j, tg in enumerate(world.targets):
            if tg.behaviour.mode != modes[j][-1][1]:
                modes[j].append((t, tg.behaviour.mode))
                log.append({"t_s": t, "event": "target", "reason": f"target {tg.id}", "message": tg.behaviour.mode})
        u, _ = follower.update(z)
        if k % rec_every == 0:
            rows.append(x)
            held.append((z[6], u[1]))
            tgt_rows.append(world.state())
            if route.along_track(x[0], x[1]) >= route.horizon_m:
                reached = True
                break
        z = plant(z, u)
        z[5] = t + h
        world.step(h)
        if not np.all(np.isfinite(z)):
            break
    states, controls = np.array(rows), np.array(held)
    from ..plan import PlanStatus

    status = PlanStatus.FEASIBLE if reached else PlanStatus.INFEASIBLE
    n_ok = sum(r.accepted for r in replans)
    msg = (f"closed loop with {planner.name}: {len(replans)} re-plans ({n_ok} taken), behaviours "
           f"{', '.join(sorted(set(names))) or 'none'}, seed {seed}")
    if not reached:
        msg += f"; stage line not reached by t = {states[-1, 5]:.0f} s"
    executed = trajectory_plan(route, f"{planner.name}-loop", states, controls, status, time.perf_counter() - clock,
                               message=msg, iterations=len(replans),
                               stats={"simulate": {"method": planner.name, "policy": policy, "seed": int(seed),
                                                   "behaviours": dict(zip([str(i) for i in ids], names, strict=True)),
                                                   "replans": len(replans), "replans_taken": n_ok}})
    tgt = np.array(tgt_rows).reshape(len(tgt_rows), len(ids), 4)
    events_all = sorted([r.to_row() for r in replans] + log, key=lambda r: r["t_s"])
    return SimResult(scenario, planner.name, policy, names, int(seed), settings, executed, ids, states[:, 5], states,
                     tgt,
                     modes, track_rows, events_all, replans, plans if keep_plans else [], reached,
                     time.perf_counter() - clock, _zone_radii(route))


def _scan(settings: SimSettings, t: float, x, world: World, tracker: Tracker, rng, track_rows: list[dict]) -> None:
    """One radar scan at t: returns, tracker update, one row per track."""
    ids = [tg.id for tg in world.targets]
    xy = world.state()[:, :2] if ids else np.zeros((0, 2))
    returns = scan(settings.radar, t, float(x[0]), float(x[1]), ids, xy, rng)
    nis = dict(tracker.process(returns, float(x[0]), float(x[1])))
    for tid, tr in sorted(tracker.tracks.items()):
        if tr.t_s != t:
            continue
        track_rows.append({"t_s": t, "id": tid, "x_m": float(tr.x[0]), "y_m": float(tr.x[1]), "vx_ms": float(tr.x[2]),
                           "vy_ms": float(tr.x[3]), "sd_pos_m": float(math.sqrt(0.5 * (tr.P[0, 0] + tr.P[1, 1]))),
                           "sd_vel_ms": float(math.sqrt(0.5 * (tr.P[2, 2] + tr.P[3, 3]))),
                           "acquired": tr.acquired(t), "manoeuvring": tr.manoeuvring, "nis": nis.get(tid, math.nan)})


def no_traffic(scenario: Scenario) -> Scenario:
    """The scenario without its targets (the reference run of time and distance lost)."""
    import dataclasses

    return dataclasses.replace(scenario, targets=())


def knots(v_ms: float) -> float:
    return float(units.ms_to_kn(v_ms))
