"""The Collision Regulations as planning constraints: what the rules ask of the own ship, per target and per state.

A planner under the ``colreg`` policy (``workbench.problem.Policy``) asks two questions, answered here with the
same thresholds the audit judges by (``ColregParams``), so that a plan the constraints allow is one the audit
passes:

1. ``duties(problem)``: per target, from her encounter class at the start (``classify`` on the ARPA data, the
   own ship on her initial course and speed), the own ship's duties: give way (rules 13, 14, 15, 16 in good
   visibility; rule 19 in restricted visibility), stand on (rule 17), no alteration to port (14, 15, 17(c),
   19(d)(i)) or to starboard (19(d)(ii), a vessel abeam or abaft the beam on the starboard side).
2. ``forbidden_states(problem, duties, t, x, y, psi, v)``: which own-ship states (arrays, broadcast) a plan must
   not pass through while a duty holds. A duty holds until the target is *past and clear*: were the own ship
   to hold on or turn back towards her course line (any heading within ``RETURN_FAN_DEG`` of it), the range
   would open. While any duty holds, a state is forbidden if

   - its course deviation is neither zero (within ``course_deadband_deg``) nor readily apparent (at least
     ``apparent_course_deg``): rule 8(b), "either no alteration or a substantial one";
   - it deviates to port (starboard) while a duty forbids it;
   - its speed reduction is neither negligible (``speed_deadband_fraction``) nor readily apparent
     (``apparent_speed_fraction``), unless its course alteration is;
   - it was reached by a small change of course or speed (below those thresholds, above the deadbands) from the
     state it was reached from: no succession of small alterations;
   - (give way) it is on the initial course and speed, on a collision course (no-action DCPA within
     ``dcpa_risk_ds`` Ds), although the give-way stage has passed (range below ``give_way_range_ds`` Ds and TCPA
     below ``give_way_tcpa_s``): action must have begun in ample time (rules 8(a), 16);
   - (stand on) it has left the initial course or speed before the stand-on stage (range above
     ``stand_on_range_ds`` Ds and TCPA above ``stand_on_tcpa_s``), unless the own ship is then also the give-way
     vessel to another target at risk (rule 17(a)(i), and the audit's excuse).

Each restriction is one ``Restriction`` member, so a planner that finds no plan under all of them can drop the
lowest in ``PRIORITY`` and say which rule it could not keep (``Restriction.rule``).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from .. import units
from .encounters import Encounter, Role, classify, encounters, restricted_sector, role_of
from .geometry import relative_bearing_deg
from .params import ColregParams

DEFAULT_PARAMS = ColregParams()


class Restriction(StrEnum):
    """The kinds of state restriction, each with the rule it keeps."""

    TURN_SIDE = "turn side"
    APPARENT = "readily apparent"
    AMPLE_TIME = "ample time"
    STAND_ON = "stand on"

    @property
    def rule(self) -> str:
        return {"turn side": "14/15/17(c)/19(d)", "readily apparent": "8(b)", "ample time": "8(a)/16",
                "stand on": "17(a)"}[self.value]


PRIORITY = (Restriction.TURN_SIDE, Restriction.APPARENT, Restriction.AMPLE_TIME, Restriction.STAND_ON)
"""Kept first to last: when no plan keeps them all, the last is dropped first. The side of a turn decides on which
side ships pass (the rules that avert a collision course between two vessels that both act); the size of an
alteration is what makes it readable on the other's radar; its timing matters less for large ships that can still
pass at Ds; standing on is the duty the rules themselves release (17(a)(ii), 17(b))."""


@dataclass(frozen=True)
class Duty:
    """What the rules ask of the own ship for one target (from her class at the start)."""

    index: int
    target_id: int
    encounter: Encounter
    role: Role
    give_way: bool
    """The own ship must keep out of her way, acting in ample time (13, 14, 15, 16; 19 in restricted visibility)."""
    stand_on: bool
    """The own ship keeps course and speed until the stand-on stage (17(a))."""
    no_port: bool
    """No alteration to port for her (14, 15, 17(c), 19(d)(i))."""
    no_starboard: bool
    """No alteration to starboard for her (19(d)(ii): she is abeam or abaft the beam on the starboard side)."""


def duties(problem, params: ColregParams = DEFAULT_PARAMS) -> tuple[Duty, ...]:
    """The own ship's duty to each target at risk, from the classification at the start (empty tuple if none)."""
    if not problem.targets:
        return ()
    visibility = problem.scenario.conditions.visibility
    v0, c0 = problem.speed0_ms, problem.course0_rad
    tx = np.array([t.x0_m for t in problem.targets])
    ty = np.array([t.y0_m for t in problem.targets])
    tvx = np.array([t.vx_ms for t in problem.targets])
    tvy = np.array([t.vy_ms for t in problem.targets])
    codes = classify(0.0, 0.0, v0 * np.sin(c0), v0 * np.cos(c0), tx, ty, tvx, tvy, ds_m=problem.ds_m,
                     visibility=visibility, params=params, own_heading_rad=c0,
                     stationary=np.array([t.stationary for t in problem.targets]))
    out = []
    for j, (tg, enc) in enumerate(zip(problem.targets, encounters(codes), strict=True)):
        role = role_of(enc, visibility)
        if role is Role.NONE:
            continue
        starboard = float(units.wrap_pi(np.arctan2(tg.x0_m, tg.y0_m) - c0)) > 0.0
        give_way = role in (Role.GIVE_WAY, Role.RULE_19)
        no_port = enc in (Encounter.HEAD_ON, Encounter.CROSSING_GIVE_WAY, Encounter.CROSSING_STAND_ON,
                          Encounter.FORWARD_OF_BEAM)
        no_starboard = enc in (Encounter.ABEAM, Encounter.ABAFT_BEAM) and starboard
        no_port = no_port or (enc in (Encounter.ABEAM, Encounter.ABAFT_BEAM) and not starboard)
        out.append(Duty(j, tg.id, enc, role, give_way, role is Role.STAND_ON, no_port, no_starboard))
    return tuple(out)


RETURN_FAN_DEG = 60.0
"""Half-width (deg) of the arc of headings about the initial course a ship may take on her way back to the course
line: a target is clear only once the range opens on every heading of that arc (and on the current one)."""


@dataclass
class _Relative:
    """Targets relative to own-ship states, arrays (S, J): offsets (target minus own ship, m) and target velocity."""

    dx: np.ndarray
    dy: np.ndarray
    tvx: np.ndarray
    tvy: np.ndarray
    _range: np.ndarray | None = None

    @classmethod
    def of(cls, problem, t, x, y) -> _Relative:
        a = problem.target_arrays() if not hasattr(problem, "_arrays") else problem._arrays
        x0, y0, tvx, tvy = a["x0_m"], a["y0_m"], a["vx_ms"], a["vy_ms"]
        return cls(x0 + tvx * t[:, None] - x[:, None], y0 + tvy * t[:, None] - y[:, None], tvx, tvy)

    def range(self) -> np.ndarray:
        """|offset| (m), computed once."""
        if self._range is None:
            self._range = np.hypot(self.dx, self.dy)
        return self._range

    def tcpa(self, ovx, ovy) -> np.ndarray:
        """TCPA (s) with the own ship moving at (ovx, ovy) (arrays (S, 1) or (S, J)); 0 without relative motion."""
        dvx, dvy = self.tvx - ovx, self.tvy - ovy
        w2 = dvx * dvx + dvy * dvy
        return np.where(w2 > 1e-12, -(self.dx * dvx + self.dy * dvy) / np.maximum(w2, 1e-12), 0.0)

    def dcpa(self, ovx, ovy, tcpa) -> np.ndarray:
        tt = np.maximum(tcpa, 0.0)
        return np.hypot(self.dx + (self.tvx - ovx) * tt, self.dy + (self.tvy - ovy) * tt)

    def clear(self, course0_rad: float, psi, v, tcpa=None) -> np.ndarray:
        """Past and clear (S, J): the range opens on the current heading psi (S, 1) and on every heading of the arc
        ``RETURN_FAN_DEG`` about the initial course at speed v (S, 1). The range opens on heading h when
        d . (v_t - v u(h)) >= 0, i.e. d . v_t >= v |d| cos(h - theta), theta the target's bearing: over the arc the
        largest cos(h - theta) is 1 if theta is within it, else the cosine of theta's distance to the nearer end.
        The audit judges a target on the manoeuvres up to the closest approach; from such a state the closest
        approach is behind the ship whatever she does next, holding on or turning back towards her course line.
        ``tcpa``: the TCPA on the current heading when the caller has it."""
        opening_now = (self.tcpa(v * np.sin(psi), v * np.cos(psi)) if tcpa is None else tcpa) <= 0.0
        rng = self.range()
        theta = np.arctan2(self.dx, self.dy)
        off = np.abs(np.asarray(units.wrap_pi(theta - course0_rad)))
        half = units.deg_to_rad(RETURN_FAN_DEG)
        cmax = np.where(off <= half, 1.0, np.cos(off - half))
        return opening_now & (self.dx * self.tvx + self.dy * self.tvy >= v * rng * cmax)


def _flags(problem, duty_set, rel: _Relative, x, y, psi, v, params, tcpa=None) -> dict[str, np.ndarray]:
    """Duty flags (S, J) of every target: her duty from the start (``duty_set``), or, for a moving one the own ship
    had no duty to then, the duty of her class at each state (own heading psi, speed v) once a risk of collision
    appears (a manoeuvre can create one); "at_risk" marks where a flag applies (never for a stationary target).
    ``tcpa``: (S, J) TCPA on the current heading when the caller has it."""
    n_s, n_j = rel.dx.shape
    flags = {k: np.zeros((n_s, n_j), dtype=bool) for k in ("give_way", "stand_on", "no_port", "no_starboard")}
    at_risk = np.zeros((n_s, n_j), dtype=bool)
    by_index = {d.index: d for d in duty_set}
    others = [j for j in range(n_j) if j not in by_index and not problem.targets[j].stationary]
    for j, d in by_index.items():
        at_risk[:, j] = True
        for k in flags:
            flags[k][:, j] = getattr(d, k)
    if others:
        # classify only the (state, target) pairs with a risk of collision on the current heading (the others are
        # NO_RISK whatever their sector): most pairs of a stage have none
        cols = np.array(others)
        ovx, ovy = v * np.sin(psi), v * np.cos(psi)
        sub = _Relative(rel.dx[:, cols], rel.dy[:, cols], rel.tvx[cols], rel.tvy[cols])
        tcpa = sub.tcpa(ovx, ovy) if tcpa is None else tcpa[:, cols]
        risky = (tcpa > 0.0) & (tcpa <= params.tcpa_risk_s) & \
            (sub.dcpa(ovx, ovy, tcpa) <= params.dcpa_risk_ds * problem.ds_m * (1.0 + 1e-6))
        s_i, c_i = np.nonzero(risky)
        if s_i.size:
            ps, vs = np.broadcast_to(psi, risky.shape)[s_i, c_i], np.broadcast_to(v, risky.shape)[s_i, c_i]
            dx, dy = sub.dx[s_i, c_i], sub.dy[s_i, c_i]
            codes = classify(x[s_i], y[s_i], vs * np.sin(ps), vs * np.cos(ps), x[s_i] + dx, y[s_i] + dy,
                             sub.tvx[c_i], sub.tvy[c_i], ds_m=problem.ds_m,
                             visibility=problem.scenario.conditions.visibility, params=params, own_heading_rad=ps,
                             stationary=False)
            c = {e: codes == e.code for e in Encounter}
            starboard = np.asarray(units.wrap_pi(np.arctan2(dx, dy) - ps)) > 0.0
            side = c[Encounter.ABEAM] | c[Encounter.ABAFT_BEAM]
            j = cols[c_i]
            flags["give_way"][s_i, j] = (c[Encounter.HEAD_ON] | c[Encounter.OVERTAKING]
                                         | c[Encounter.CROSSING_GIVE_WAY] | c[Encounter.FORWARD_OF_BEAM] | side)
            # a new stand-on duty would forbid the manoeuvre already made: not imposed
            flags["no_port"][s_i, j] = (c[Encounter.HEAD_ON] | c[Encounter.CROSSING_GIVE_WAY]
                                        | c[Encounter.CROSSING_STAND_ON] | c[Encounter.FORWARD_OF_BEAM]
                                        | (side & ~starboard))
            flags["no_starboard"][s_i, j] = side & starboard
            at_risk[s_i, j] = ~(c[Encounter.NO_RISK] | c[Encounter.STATIONARY])
    if problem.scenario.conditions.visibility == "restricted":
        # rule 19(d) by the target's sector at the state (the audit takes it at the alteration's start): no turn to
        # port for a vessel forward of the beam not being overtaken, none towards a vessel abeam or abaft the beam
        no_port, no_starboard = restricted_sides(rel, psi, params)
        flags["no_port"] = np.where(at_risk, no_port, flags["no_port"])
        flags["no_starboard"] = np.where(at_risk, no_starboard, flags["no_starboard"])
    flags["at_risk"] = at_risk
    return flags


def restricted_sides(rel, psi, params) -> tuple[np.ndarray, np.ndarray]:
    """Rule 19(d)'s forbidden turn sides (no_port, no_starboard), bool (S, J), for targets at offsets ``rel``
    (``_Relative``: target minus own ship, (S, J)) of an own ship heading ``psi`` (S, 1): the audit's
    ``rules.rule19`` sectors (``restricted_sector`` of the relative bearing; overtaken when the own ship bears more
    than ``overtaking_angle_deg`` from the target's bow)."""
    beta = relative_bearing_deg(rel.dx, rel.dy, psi)
    alpha = relative_bearing_deg(-rel.dx, -rel.dy, np.arctan2(rel.tvx, rel.tvy))
    oa = params.overtaking_angle_deg
    overtaken = (oa < alpha) & (alpha < 360.0 - oa)
    sector = restricted_sector(beta, params)
    side = (sector == Encounter.ABEAM.code) | (sector == Encounter.ABAFT_BEAM.code)
    no_port = ((sector == Encounter.FORWARD_OF_BEAM.code) & ~overtaken) | (side & (beta >= 180.0))
    return no_port, side & (beta < 180.0)


def planning_params(problem) -> ColregParams:
    """The ``ColregParams`` a planner's restrictions use for ``problem``: its ``planning_colreg`` if it has one (the
    closed loop's), else the audit's defaults."""
    return getattr(problem, "planning_colreg", None) or DEFAULT_PARAMS


def forbidden_states(problem, duty_set, t, x, y, psi, v, params: ColregParams | None = None,
                     keep: tuple[Restriction, ...] = PRIORITY, onset=None) -> np.ndarray:
    """Boolean array (broadcast shape of the states): which own-ship states (time t s, position x, y m, course psi
    rad, speed v m/s) the rules forbid while a duty holds (see the module docstring). ``keep``: the restrictions
    applied (``PRIORITY`` all). ``onset``: (t, x, y, psi, v) of the state each one was reached from (the start of
    the move that ends in it: a course or speed change begins there), default the states themselves. Targets the
    own ship has no duty to at the start (not in ``duty_set``) get the duty of their class at each state once a
    risk of collision appears.

    Only the states some restriction could forbid by their own course and speed (a turn to a side, a hold past
    the give-way stage, a change from a held course, a small or unapparent alteration) are related to the
    targets: the others are allowed whatever the traffic. ``params``: default ``planning_params(problem)``."""
    params = params or planning_params(problem)
    t, x, y, psi, v = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (t, x, y, psi, v)))
    shape = t.shape
    bad = np.zeros(t.size, dtype=bool)
    if all(tg.stationary for tg in problem.targets):
        return bad.reshape(shape)
    t, x, y, psi, v = (a.reshape(-1) for a in (t, x, y, psi, v))
    o_t, o_x, o_y, o_psi, o_v = (np.broadcast_to(np.asarray(a, float).reshape(-1), t.shape)
                                 for a in (onset or (t, x, y, psi, v)))
    c0, v0 = problem.course0_rad, problem.speed0_ms
    band, big = units.deg_to_rad(params.course_deadband_deg), units.deg_to_rad(params.apparent_course_deg) - 1e-9
    dev, dev_o = np.asarray(units.wrap_pi(psi - c0)), np.asarray(units.wrap_pi(o_psi - c0))
    slow = 1.0 - v / v0
    on_course, at_speed = np.abs(dev) <= band, slow <= params.speed_deadband_fraction
    held = on_course & at_speed
    onset_held = (np.abs(dev_o) <= band) & (1.0 - o_v / v0 <= params.speed_deadband_fraction)
    change = np.abs(np.asarray(units.wrap_pi(psi - o_psi)))
    speed_change = np.abs(v - o_v) / v0
    unapparent = ~((on_course | (np.abs(dev) >= big))
                   & (at_speed | (slow >= params.apparent_speed_fraction - 1e-9) | (np.abs(dev) >= big)))
    small = ((change > band) & (change < big)) | ((speed_change > params.speed_deadband_fraction)
                                                  & (speed_change < params.apparent_speed_fraction - 1e-9)
                                                  & ~(np.abs(dev) >= big))
    port, starboard = (dev < -band) | (dev_o < -band), (dev > band) | (dev_o > band)
    candidate = np.zeros(t.size, dtype=bool)
    if Restriction.TURN_SIDE in keep:
        candidate |= port | starboard
    if Restriction.AMPLE_TIME in keep:
        candidate |= held
    if Restriction.STAND_ON in keep:
        candidate |= ~held & onset_held
    if Restriction.APPARENT in keep:
        candidate |= unapparent | small
    k = np.flatnonzero(candidate)
    if k.size:
        bad[k] = _forbidden_candidates(problem, duty_set, params, keep, t[k], x[k], y[k], psi[k], v[k],
                                       (o_t[k], o_x[k], o_y[k], o_psi[k], o_v[k]), held[k], onset_held[k],
                                       port[k], starboard[k], unapparent[k] | small[k])
    return bad.reshape(shape)


def _forbidden_candidates(problem, duty_set, params, keep, t, x, y, psi, v, onset, held, onset_held, port, starboard,
                          unapparent) -> np.ndarray:
    """``forbidden_states`` of the candidate states (arrays (S,)), with their own-course flags."""
    o_t, o_x, o_y, o_psi, o_v = onset
    c0, v0, ds = problem.course0_rad, problem.speed0_ms, problem.ds_m
    rel = _Relative.of(problem, t, x, y)
    col = (slice(None), None)
    psi_c, v_c = psi[col], v[col]
    tcpa_now = rel.tcpa(v_c * np.sin(psi_c), v_c * np.cos(psi_c))  # on the current heading: flags and clear
    flags = _flags(problem, duty_set, rel, x, y, psi_c, v_c, params, tcpa=tcpa_now)
    active = ~rel.clear(c0, psi_c, v_c, tcpa=tcpa_now) & flags["at_risk"]
    bad = np.zeros(t.shape, dtype=bool)
    need_onset = Restriction.TURN_SIDE in keep or (Restriction.STAND_ON in keep and flags["stand_on"].any())
    rel_o = _Relative.of(problem, o_t, o_x, o_y) if need_onset else rel
    if Restriction.TURN_SIDE in keep:
        turning_active = active | (~rel_o.clear(c0, o_psi[col], o_v[col]) & flags["at_risk"])
        bad |= (turning_active & flags["no_port"]).any(axis=1) & port
        bad |= (turning_active & flags["no_starboard"]).any(axis=1) & starboard
    gw = active & flags["give_way"]
    give_way_active = gw.any(axis=1)
    ovx, ovy = v0 * np.sin(c0), v0 * np.cos(c0)
    if Restriction.AMPLE_TIME in keep:
        # on her initial course and speed past the give-way stage, still on a collision course: she has not acted
        # in time (a ship back on her course after an alteration that opened the CPA has)
        tcpa0 = rel.tcpa(ovx, ovy)
        late = (rel.range() < params.give_way_range_ds * ds) & (tcpa0 < params.give_way_tcpa_s)
        late &= rel.dcpa(ovx, ovy, tcpa0) <= params.dcpa_risk_ds * ds
        bad |= (gw & late).any(axis=1) & held
    if Restriction.STAND_ON in keep and flags["stand_on"].any():
        early = (rel_o.range() > params.stand_on_range_ds * ds) & (rel_o.tcpa(ovx, ovy) > params.stand_on_tcpa_s)
        stand_on_early = (active & flags["stand_on"] & early).any(axis=1) & onset_held
        bad |= stand_on_early & ~give_way_active & ~held
    if Restriction.APPARENT in keep:
        # an alteration is nil or readily apparent, and no small alteration on top of one made (a succession of
        # small alterations, rule 8(b)); likewise for speed
        bad |= active.any(axis=1) & unapparent
    return bad


@dataclass(frozen=True)
class CourseBounds:
    """Bounds on the course deviation (rad, + to starboard of the initial course) and the speed along a plan that
    keeps the duties: what a smooth planner started from that plan keeps (``course_bounds``). Arrays (N,)."""

    t_s: np.ndarray
    dev_lo_rad: np.ndarray
    """Lowest deviation allowed (-inf where free)."""
    dev_hi_rad: np.ndarray
    """Highest deviation allowed (+inf where free)."""
    hold_speed: np.ndarray
    """Keep the initial speed (the stand-on vessel before she may act, or the plan's speed held on course)."""
    side_lo_rad: np.ndarray
    """The turn-side part of ``dev_lo_rad`` alone: -deadband where a duty forbids a deviation to port, else -inf."""
    side_hi_rad: np.ndarray
    """The turn-side part of ``dev_hi_rad`` alone: +deadband where a duty forbids a deviation to starboard, else
    +inf."""


def course_bounds(problem, plan, params: ColregParams | None = None) -> CourseBounds:
    """The duties along ``plan`` (a plan that keeps them, e.g. the DP's under the colreg policy) as bounds: while a
    duty holds at a sample, no deviation to a side a duty forbids; where the plan holds an alteration of at least
    ``apparent_course_deg``, at least that much to the same side; where it holds its initial course and speed
    (before acting, or standing on), that course and speed (within the deadbands). Between (the plan's turns) only
    the side bounds apply. So a smooth planner started from the plan keeps its manoeuvre's shape: the same side,
    the same stand-on and alteration windows, nothing small. ``side_lo_rad`` and ``side_hi_rad`` hold the side bounds
    alone (what is left where a planner relaxes the others, e.g. at the plan's turns). ``params``: default
    ``planning_params(problem)``."""
    params = params or planning_params(problem)
    t, x, y, psi, v = plan.t_s, plan.x_m, plan.y_m, plan.psi_rad, plan.v_m_s
    n = t.size
    lo, hi = np.full(n, -np.inf), np.full(n, np.inf)
    hold = np.zeros(n, dtype=bool)
    if n == 0 or not problem.duties and all(tg.stationary for tg in problem.targets):
        return CourseBounds(t, lo, hi, hold, lo.copy(), hi.copy())
    c0 = problem.course0_rad
    band, big = units.deg_to_rad(params.course_deadband_deg), units.deg_to_rad(params.apparent_course_deg)
    rel = _Relative.of(problem, t, x, y)
    col = (slice(None), None)
    flags = _flags(problem, problem.duties, rel, x, y, psi[col], v[col], params)
    active = ~rel.clear(c0, psi[col], v[col]) & flags["at_risk"]
    any_active = active.any(axis=1)
    lo[(active & flags["no_port"]).any(axis=1)] = -band
    hi[(active & flags["no_starboard"]).any(axis=1)] = band
    side_lo, side_hi = lo.copy(), hi.copy()
    dev = np.asarray(units.wrap_pi(psi - c0))
    held_course = np.abs(dev) <= band
    at_speed = 1.0 - v / problem.speed0_ms <= params.speed_deadband_fraction
    starboard, port = any_active & (dev >= big - 1e-9), any_active & (dev <= -big + 1e-9)
    lo[starboard] = np.maximum(lo[starboard], big)
    hi[port] = np.minimum(hi[port], -big)
    keep = any_active & held_course & at_speed
    lo[keep], hi[keep] = np.maximum(lo[keep], -band), np.minimum(hi[keep], band)
    hold[keep] = True
    return CourseBounds(t, lo, hi, hold, side_lo, side_hi)
