"""The method-free planning problem compiled from a scenario.

A ``Problem`` holds the own-ship model and its initial state, the straight-line motion of every
target with its COLREG-assigned, risk-scaled forbidden zone, the final stage line and the
objective J = t_f + d / V0 (time to the stage line plus the final deviation from the initial
course line expressed as time at the initial speed). It knows no planning method: DP, the
CasADi transcriptions, the verifier and the tracking loop all ask it the same questions.
Everything inside is SI (m, s, rad).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from . import units
from .backend import ops
from .domains import DomainParams, Shape, Zone, assign_shape, dynamic_size
from .errors import ScenarioError
from .model import initial_state, rpm_for_speed, yaw_rate_limit
from .robust import Robust, ZoneGrowth, zone_growth
from .scenario import Scenario
from .ships import ShipParams, get_preset


@dataclass(frozen=True)
class ZoneBatch(Zone):
    """Zones of one shape with their sizes and courses as arrays (k,), evaluated in one call (the Problem's
    targets grouped by shape); ``taken`` picks zones by position, repeats allowed."""

    @classmethod
    def of(cls, zones) -> ZoneBatch:
        z0 = zones[0]
        names = ("ld_m", "wd_m", "radius_m", "course_rad", "ring_m")
        cols = {n: np.array([getattr(z, n) for z in zones], dtype=float) for n in names}
        return cls(z0.shape, centre_offset=z0.centre_offset, **cols)

    def taken(self, idx) -> ZoneBatch:
        return ZoneBatch(self.shape, self.ld_m.take(idx), self.wd_m.take(idx), self.radius_m.take(idx),
                         self.course_rad.take(idx), self.centre_offset, self.ring_m.take(idx))

DomainScale = Callable[..., object]
"""scale(dx, dy, dvx, dvy, ds_m) -> s >= 1: the size multiplier of a zone at one moment.

dx, dy: target minus own-ship position (m); dvx, dvy: target minus own-ship velocity (m/s);
numpy arrays (broadcast) or CasADi expressions. The risk network fills this hook."""


def unit_scale(dx, dy, dvx, dvy, ds_m):
    """The identity scale hook: every zone keeps its nominal size (s = 1)."""
    return 1.0 + 0.0 * dx


unit_scale.max_scale = 1.0  # type: ignore[attr-defined]  # the scale-hook protocol's bound


@dataclass(frozen=True)
class TargetTrack:
    """One target ship moving straight, with her forbidden zone (SI units)."""

    id: int
    index: int
    x0_m: float
    y0_m: float
    vx_ms: float
    vy_ms: float
    course_rad: float
    speed_ms: float
    length_m: float
    width_m: float
    relative_bearing_rad: float
    stationary: bool
    zone: Zone
    """Her forbidden zone (unscaled; the problem's risk scale sizes it at each moment)."""

    @property
    def shape(self) -> Shape:
        """The shape of her zone (the COLREG shape policy's choice)."""
        return self.zone.shape

    def position(self, t):
        """Position (x, y) in metres at time(s) t (s): tuple of arrays shaped like t."""
        return self.x0_m + self.vx_ms * t, self.y0_m + self.vy_ms * t


@dataclass(frozen=True)
class ShipLimits:
    """Limits of the own-ship model that every method and the verifier respect."""

    rudder_max_rad: float
    rpm_min: float
    rpm_max: float
    yaw_rate_max_rad_s: float
    speed_min_ms: float
    speed_max_ms: float


class Maneuver(StrEnum):
    """The control set of a plan: what the own ship may change."""

    COURSE = "course"
    """Course changes at the initial speed (the rpm is held)."""
    COURSE_SPEED = "course+speed"
    """Course changes and speed reductions down to the problem's lowest speed (the paper's Fig. 8b)."""


class Policy(StrEnum):
    """How the Collision Regulations enter the problem."""

    PAPER = "paper"
    """The paper's: the rules only through the zone shapes (a ship shape for a moving target on the starboard side
    in good visibility, circles otherwise); reproduces the paper."""
    COLREG = "colreg"
    """The navigator's (the default): every ship shape is the union of the shape and the target's Ds circle (Ds
    from every ship), and the planners keep the own ship's duties to each target at risk (``duties``, from
    ``workbench.colreg.planning``: turn side, readily apparent alterations, action in ample time, standing on)."""


def variant_label(policy: Policy | str, robust: Robust | str = Robust.NONE) -> str:
    """"paper", "colreg", "colreg+a823": a policy with its robust model (none is left out)."""
    p, r = Policy(policy), Robust(robust)
    return p.value if r is Robust.NONE else f"{p.value}+{r.value}"


def split_variant(label: str) -> tuple[Policy, Robust]:
    """(policy, robust) of a label POLICY[+ROBUST] (``variant_label``'s); ScenarioError naming what is wrong."""
    head, _, tail = str(label).strip().partition("+")
    try:
        policy = Policy(head)
    except ValueError:
        from .options import did_you_mean

        hint = did_you_mean(head, [p.value for p in Policy])
        raise ScenarioError(f"unknown policy {head!r} in {label!r}{hint} (choose one of "
                            f"{', '.join(p.value for p in Policy)}, optionally +{Robust.A823.value})") from None
    try:
        robust = Robust(tail) if tail else Robust.NONE
    except ValueError:
        raise ScenarioError(f"unknown robust model {tail!r} in {label!r}; choose one of "
                            f"{', '.join(r.value for r in Robust if r is not Robust.NONE)}") from None
    return policy, robust


DEFAULT_POLICY = Policy.COLREG
"""The policy of every command unless ``--policy paper`` is given (the paper-reproduction reports give it)."""


DEFAULT_MIN_SPEED_FRACTION = 0.5
"""Lowest speed of a "course+speed" plan as a fraction of the initial speed when the scenario gives none
(``[planning] min_speed_kn``): a substantial reduction (rule 8), within what a merchant ship's engine
answers in a few minutes."""


@dataclass(frozen=True)
class Problem:
    """Model + moving constraints + objective, compiled from a Scenario; method-free."""

    scenario: Scenario
    shape: Shape
    """The chosen ship shape (the COLREG policy decides which targets get it)."""
    ship: ShipParams
    x0: np.ndarray
    """Initial state (6,): origin, initial course and speed, zero yaw rate, t = 0."""
    u0: np.ndarray
    """Control (2,) that holds the initial state: zero rudder, steady rpm."""
    course0_rad: float
    speed0_ms: float
    horizon_m: float
    ds_m: float
    targets: tuple[TargetTrack, ...]
    bounds: ShipLimits
    domain_params: DomainParams = field(default_factory=DomainParams)
    scale: DomainScale = unit_scale
    maneuver: Maneuver = Maneuver.COURSE
    """The control set every method plans with (set from ``[planning] maneuver`` or ``--maneuver``)."""
    speed_min_ms: float = math.nan
    """Lowest speed (m/s) the plan may order: the initial speed for "course", down to it for "course+speed"
    (NaN: the initial speed)."""
    policy: Policy = Policy.PAPER
    """How the rules enter (``Policy``); ``compile_problem`` defaults to ``DEFAULT_POLICY``."""
    duties: tuple = ()
    """Under ``colreg``: the own ship's duty to each target at risk (``workbench.colreg.planning.Duty``)."""
    robust: Robust = Robust.NONE
    """How the zones allow for ARPA errors (``workbench.robust``); ``growth`` holds the growth under ``a823``."""
    growth: ZoneGrowth | None = None
    """None, or the term c_j(t) each target's risk scale gains (``workbench.robust.ZoneGrowth``)."""
    planning_colreg: Any = None
    """None, or the ``workbench.colreg.ColregParams`` the planners' COLREG restrictions use instead of the audit's
    (``colreg.planning.planning_params``): the closed loop plans its give-way action a margin before the audit's
    stage (``workbench.sim.replan.ReplanSettings.ample_margin_s``). The audit always judges with its own."""

    def __post_init__(self) -> None:
        if math.isnan(self.speed_min_ms):
            object.__setattr__(self, "speed_min_ms", self.speed0_ms)
        if self.maneuver is Maneuver.COURSE and self.speed_min_ms != self.speed0_ms:
            raise ValueError("a course manoeuvre keeps the initial speed: speed_min_ms must equal speed0_ms")

    # ----------------------------------------------------------------- the control set
    @property
    def speed_range_ms(self) -> tuple[float, float]:
        """(lowest, highest) speed (m/s) the plan may order; the highest is the initial speed."""
        return self.speed_min_ms, self.speed0_ms

    @property
    def rpm_range(self) -> tuple[float, float]:
        """(lowest, highest) propeller rpm of the control set: the steady rpm of each end of ``speed_range_ms``
        (both the initial rpm ``u0[1]`` for "course")."""
        if self.maneuver is Maneuver.COURSE:
            return float(self.u0[1]), float(self.u0[1])
        return float(rpm_for_speed(self.ship, self.speed_min_ms)), float(self.u0[1])

    # ----------------------------------------------------------------- geometry of the route
    def along_track(self, x, y):
        """Distance (m) along the initial course line from the start."""
        return x * math.sin(self.course0_rad) + y * math.cos(self.course0_rad)

    def cross_track(self, x, y):
        """Signed distance (m) from the initial course line, + to starboard."""
        return x * math.cos(self.course0_rad) - y * math.sin(self.course0_rad)

    def objective(self, t_final_s, deviation_m):
        """J = t_f + d / V0 (s)."""
        return t_final_s + abs(deviation_m) / self.speed0_ms

    # ----------------------------------------------------------------- targets, vectorised
    @property
    def max_scale(self) -> float:
        """Upper bound of every zone's scale: the risk scale hook's (1 for the identity; 1 + gamma for the risk
        network) plus, under ``robust``, the largest growth term."""
        if self.growth is None:
            return self.risk_max_scale
        return self.risk_max_scale + float(self.growth.max_term.max(initial=0.0))

    @property
    def risk_max_scale(self) -> float:
        """Upper bound of the risk scale hook alone."""
        return float(getattr(self.scale, "max_scale", 1.0))

    @property
    def n_targets(self) -> int:
        return len(self.targets)

    def target_arrays(self) -> dict[str, np.ndarray]:
        """Target motion as arrays of shape (J,), SI units: x0_m, y0_m, vx_ms, vy_ms, course_rad."""
        names = ("x0_m", "y0_m", "vx_ms", "vy_ms", "course_rad")
        return {n: np.array([getattr(t, n) for t in self.targets], dtype=float) for n in names}

    def scale_factors(self, t, x, y, psi, v, index=None):
        """Scale s of the zones for own-ship states (arrays (...)) at times t (s): the risk scale, plus the
        growth term under ``robust``.

        Returns (..., J), or (...) for the single target ``index`` when it is given.
        """
        ta = self._arrays
        sel = slice(None) if index is None else index
        t, x, y, psi, v = (np.asarray(a, float) for a in (t, x, y, psi, v))
        t_in = t
        if index is None:
            t, x, y, psi, v = (a[..., None] for a in (t, x, y, psi, v))
        dx = ta["x0_m"][sel] + ta["vx_ms"][sel] * t - x
        dy = ta["y0_m"][sel] + ta["vy_ms"][sel] * t - y
        dvx = ta["vx_ms"][sel] - v * np.sin(psi)
        dvy = ta["vy_ms"][sel] - v * np.cos(psi)
        s = np.broadcast_to(np.asarray(self.scale(dx, dy, dvx, dvy, self.ds_m), float), dx.shape)
        if self.growth is not None:
            s = s + self.growth.term(t_in, index)
        return s

    def margins(self, t, x, y, psi, v) -> np.ndarray:
        """Implicit margins g (..., J) (dimensionless, >= 0 safe) for own-ship states at times t.

        t, x, y, psi, v : arrays (...) broadcast together (s, m, m, rad, m/s).
        """
        ta = self._arrays
        s = self.scale_factors(t, x, y, psi, v)
        t, x, y = (np.asarray(a, float)[..., None] for a in (t, x, y))
        dx = x - (ta["x0_m"] + ta["vx_ms"] * t)
        dy = y - (ta["y0_m"] + ta["vy_ms"] * t)
        out = np.empty(np.broadcast_shapes(dx.shape, dy.shape))
        for zones, cols in self._zone_groups:
            out[..., cols] = zones.margin(dx[..., cols], dy[..., cols], s[..., cols])
        return out

    def pair_margins(self, index, t, x, y, psi, v, scale=None, factor=None) -> np.ndarray:
        """Implicit margins g (n,) of many (own-ship state, target) pairs at once: target ``index[k]`` at state k.

        index : int array (n,) of target indices; t, x, y, psi, v : arrays (n,) (s, m, m, rad, m/s).
        scale : None (the problem's scale hook at each pair's relative state) or fixed risk scales, (n,) or a float.
        factor : None or (n,) (or a float) multiplying the scale.

        The zone's scale is (risk scale + growth term) x factor (no growth term without ``robust``).

        The same arithmetic, element by element, as ``margins`` (``margins(t, x, y, psi, v)[k, index[k]]``
        when ``scale`` and ``factor`` are None), without computing the other targets' columns: one call
        for the states of many targets, as the DP's zone checks need.
        """
        ta = self._arrays
        index = np.asarray(index, dtype=np.intp).reshape(-1)
        t, x, y, psi, v = (np.asarray(a, float).reshape(-1) for a in (t, x, y, psi, v))
        out = np.empty(index.shape)
        if index.size == 0:
            return out
        x0, y0 = ta["x0_m"].take(index), ta["y0_m"].take(index)
        vx, vy = ta["vx_ms"].take(index), ta["vy_ms"].take(index)
        if scale is None:
            s = self.scale(x0 + vx * t - x, y0 + vy * t - y, vx - v * np.sin(psi), vy - v * np.cos(psi), self.ds_m)
            s = np.broadcast_to(np.asarray(s, float), index.shape)
        else:
            s = np.broadcast_to(np.asarray(scale, float), index.shape)
        if self.growth is not None:
            s = s + self.growth.term(t, index)
        if factor is not None:
            s = s * factor
        dx = x - (x0 + vx * t)
        dy = y - (y0 + vy * t)
        groups, code = self._zone_groups, self._group_codes
        if len(groups) == 1:  # one shape: every pair at once
            zones, cols = groups[0]
            out[:] = zones.taken(np.searchsorted(cols, index)).margin(dx, dy, s)
            return out
        for c, (zones, cols) in enumerate(groups):
            sel = np.flatnonzero(code[index] == c)
            if sel.size:
                out[sel] = zones.taken(np.searchsorted(cols, index[sel])).margin(dx[sel], dy[sel], s[sel])
        return out

    def margin_expr(self, j: int, t, x, y, psi, v):
        """CasADi (or numpy scalar) expression of target j's implicit margin at one state."""
        tg = self.targets[j]
        o = ops(t, x, y, psi, v)
        tx, ty = tg.position(t)
        s = self.scale(tx - x, ty - y, tg.vx_ms - v * o.sin(psi), tg.vy_ms - v * o.cos(psi), self.ds_m)
        if self.growth is not None:
            s = s + self.growth.term(t, j)
        return tg.zone.margin(x - tx, y - ty, s)

    def signed_distances(self, j: int, t, x, y, psi, v):
        """Metric margins (m) of target j at own-ship states (arrays (m,)): (sd, err bound), see ``Zone``."""
        tg = self.targets[j]
        t, x, y, psi, v = (np.atleast_1d(np.asarray(a, float)) for a in (t, x, y, psi, v))
        s = self.scale_factors(t, x, y, psi, v, index=j)
        tx, ty = tg.position(t)
        return tg.zone.signed_distance(x - tx, y - ty, s)

    @property
    def _arrays(self) -> dict[str, np.ndarray]:
        cached = self.__dict__.get("_arrays_cache")
        if cached is None:
            cached = self.target_arrays()
            object.__setattr__(self, "_arrays_cache", cached)
        return cached

    @property
    def _zone_groups(self) -> tuple[tuple[ZoneBatch, np.ndarray], ...]:
        """The targets' zones grouped by shape: (zones of one shape as arrays, their target indices (k,)), cached."""
        cached = self.__dict__.get("_groups_cache")
        if cached is None:
            cached = tuple((ZoneBatch.of([self.targets[i].zone for i in cols]), cols)
                           for cols in (np.array([t.index for t in self.targets if t.shape is shape], dtype=int)
                                        for shape in Shape) if cols.size)
            object.__setattr__(self, "_groups_cache", cached)
        return cached

    @property
    def _group_codes(self) -> np.ndarray:
        """(J,) position of each target's group in ``_zone_groups``, cached."""
        cached = self.__dict__.get("_codes_cache")
        if cached is None:
            cached = np.zeros(self.n_targets, dtype=np.intp)
            for c, (_, cols) in enumerate(self._zone_groups):
                cached[cols] = c
            object.__setattr__(self, "_codes_cache", cached)
        return cached


def compile_problem(
    scenario: Scenario,
    shape: Shape | str = Shape.ELLIPSE,
    domain_params: DomainParams | None = None,
    scale: DomainScale | None = None,
    ship: ShipParams | None = None,
    maneuver: Maneuver | str | None = None,
    policy: Policy | str | None = None,
    robust: Robust | str | None = None,
    errors=None,
    check_start: bool = True,
) -> Problem:
    """Compile a Scenario into a Problem for the chosen ship shape.

    Converts the ARPA data to SI target tracks, applies the COLREG shape policy, and rejects
    (ScenarioError) an own ship that starts inside a target's zone. ``scale`` is the zone-size
    hook; None gives the risk network's ``RiskScale()`` (gamma 0.5), ``unit_scale`` fixed sizes.
    ``maneuver`` overrides the scenario's ``[planning] maneuver`` (the control set); ``policy`` (default
    ``DEFAULT_POLICY``) is how the Collision Regulations enter (``Policy``; a label "colreg+a823" gives the robust
    model too, ``split_variant``); ``robust`` ("none" or "a823")
    grows every zone by her target's position uncertainty (``workbench.robust``; ``errors`` an
    ``ArpaErrorModel``, default A.823's bounds). ``check_start`` False leaves out the start check (the closed loop
    checks its re-plans' problems from the own ship's true state, ``workbench.sim.close_quarters``).
    """
    try:
        shape = Shape(shape)
    except ValueError:
        raise ScenarioError(f"unknown shape {shape!r}; choose one of {', '.join(s.value for s in Shape)}") from None
    if isinstance(policy, str) and "+" in policy:  # a variant label "colreg+a823"
        policy, label_robust = split_variant(policy)
        if robust is not None and Robust(robust) is not label_robust:
            raise ScenarioError(f"policy {variant_label(policy, label_robust)!r} and robust {robust!r} disagree")
        robust = label_robust
    try:
        policy = Policy(policy if policy is not None else DEFAULT_POLICY)
    except ValueError:
        raise ScenarioError(f"unknown policy {policy!r}; choose one of {', '.join(p.value for p in Policy)}") from None
    try:
        maneuver = Maneuver(maneuver if maneuver is not None else scenario.planning.maneuver)
    except ValueError:
        raise ScenarioError(f"unknown manoeuvre {maneuver!r}; choose one of "
                            f"{', '.join(m.value for m in Maneuver)}") from None
    try:
        robust = Robust(robust if robust is not None else Robust.NONE)
    except ValueError:
        raise ScenarioError(f"unknown robust model {robust!r}; choose one of "
                            f"{', '.join(r.value for r in Robust)}") from None
    params = domain_params or DomainParams()
    if scale is None:
        from .risk.scale import RiskScale

        scale = RiskScale()
    ship = ship or get_preset(scenario.own_ship.preset)
    course0 = units.deg_to_rad(scenario.own_ship.course_deg)
    v0 = units.kn_to_ms(scenario.own_ship.speed_kn)
    ds = units.nm_to_m(scenario.conditions.safe_distance_nm)
    if v0 > ship.speed_max_ms:
        raise ScenarioError(
            f"own_ship.speed_kn: {scenario.own_ship.speed_kn} kn exceeds the {ship.name} preset's maximum "
            f"{units.ms_to_kn(ship.speed_max_ms):.1f} kn"
        )
    tracks = []
    for i, tg in enumerate(scenario.targets):
        bearing = units.deg_to_rad(tg.bearing_deg)
        course = units.deg_to_rad(tg.course_deg)
        dist = units.nm_to_m(tg.distance_nm)
        speed = units.kn_to_ms(tg.speed_kn)
        stationary = speed < params.stationary_speed_ms
        tshape = assign_shape(shape, scenario.conditions.visibility, bearing - course0, stationary)
        ld, wd = dynamic_size(tg.length_m, tg.width_m, speed, params)
        tracks.append(
            TargetTrack(
                id=tg.id, index=i, x0_m=dist * math.sin(bearing), y0_m=dist * math.cos(bearing),
                vx_ms=speed * math.sin(course), vy_ms=speed * math.cos(course), course_rad=course,
                speed_ms=speed, length_m=tg.length_m, width_m=tg.width_m,
                relative_bearing_rad=float(units.wrap_pi(bearing - course0)) % (2 * math.pi),
                stationary=stationary,
                zone=Zone(tshape, float(ld), float(wd), ds, course, params.centre_offset,
                          ring_m=ds if policy is Policy.COLREG and tshape is not Shape.CIRCLE else 0.0),
            )
        )
    bounds = ShipLimits(
        rudder_max_rad=ship.rudder_max_rad, rpm_min=ship.rpm_min, rpm_max=ship.rpm_max,
        yaw_rate_max_rad_s=yaw_rate_limit(ship), speed_min_ms=ship.k2_ms_per_rpm * ship.rpm_min,
        speed_max_ms=ship.speed_max_ms,
    )
    x0 = initial_state(v0, course0)
    v_min = v0
    if maneuver is Maneuver.COURSE_SPEED:
        low_kn = scenario.planning.min_speed_kn
        v_min = DEFAULT_MIN_SPEED_FRACTION * v0 if low_kn is None else units.kn_to_ms(low_kn)
        if not bounds.speed_min_ms <= v_min < v0:
            raise ScenarioError(f"planning.min_speed_kn: {units.ms_to_kn(v_min):g} kn must be below the initial "
                                f"speed and at least the {ship.name} preset's minimum "
                                f"{units.ms_to_kn(bounds.speed_min_ms):g} kn")
    problem = Problem(
        scenario=scenario, shape=shape, ship=ship, x0=x0, u0=np.array([0.0, float(rpm_for_speed(ship, v0))]),
        course0_rad=course0, speed0_ms=v0, horizon_m=units.nm_to_m(scenario.planning.horizon_nm), ds_m=ds,
        targets=tuple(tracks), bounds=bounds, domain_params=params, scale=scale, maneuver=maneuver,
        speed_min_ms=v_min, policy=policy,
    )
    if robust is not Robust.NONE and tracks:
        t_cap = problem.horizon_m / problem.speed_min_ms
        problem = dataclasses.replace(problem, robust=robust, growth=zone_growth(problem.targets, t_cap, errors))
    elif robust is not Robust.NONE:
        problem = dataclasses.replace(problem, robust=robust)
    if policy is Policy.COLREG:
        from .colreg.planning import duties

        problem = dataclasses.replace(problem, duties=duties(problem))
    if tracks and check_start:
        g0 = start_margins(problem)
        for j in np.flatnonzero(g0 < 0.0):
            track = tracks[j]
            grown = "" if problem.growth is None else f", grown for ARPA errors (robust {robust.value})"
            raise ScenarioError(
                f"targets[{j}] (id {track.id}): own ship starts inside this target's {track.shape.value} zone"
                f"{grown} (range {scenario.targets[j].distance_nm} nm); no safe plan can start there"
            )
    return problem


def start_margins(problem: Problem) -> np.ndarray:
    """Margins (J,) of the own ship's initial state ``x0`` (at time 0) against every target's zone (< 0: she starts
    inside it)."""
    x = problem.x0
    return np.asarray(problem.margins(0.0, x[0], x[1], x[2], x[4]), float).reshape(-1)
