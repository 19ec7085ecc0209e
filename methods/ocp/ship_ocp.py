"""The ship's planning problem as an ``OcpModel``: scenario data as NLP parameters.

State x = (X, Y, psi, r, V, t) and control u = (rudder, rpm) of ``workbench.model``; the
dynamics are ``workbench.model.dynamics`` itself, called with a namespace whose ship
parameters are CasADi symbols. One extra variable e = (s,), the slack of the final deviation.

    minimise   J = t(t_f) + s / V0                 (s >= +-cross_track(x(t_f)): s = |d| at the optimum)
    subject to along_track(x(t_f)) = horizon       (the final stage line)
               [psi(t_f) = course0]                (option final_course)
               c_j(x) = g_j(x) - b_j(x) |grad g_j(x)| >= 0   full zone constraint of a slot
               smin_r (|p - p_r(t)| - R_r) >= 0              cheap row (containing circles)

               smin(c_shape_j, c_ring_j) >= 0                full constraint of a union zone (ring models)

where g_j is the smooth conservative margin of target j's risk-scaled zone (``smooth_zones``;
the zone's scale comes from ``Problem.scale``, the risk network when it is installed there) and
the back-off (m) b_j = backoff_j + lipschitz x dtau x t_ref x |v_rel|: a constant plus an
optional fraction of the relative motion to the neighbouring points. The state and control
bounds (rudder, rpm, yaw rate, speed) are numeric solver bounds, not constraints.

Parameters. Global p (GLOBAL_FIELDS): the ship's seven model coefficients, course0, horizon,
V0, Ds (the risk network's input), the zone centre offset F/Ld, the corner smoothing delta (m),
t_ref (s) and the Lipschitz fraction. Each slot holds a target's TARGET_FIELDS (track, course,
Ld, Wd, radius, one-hot shape, back-off, containing-circle radius; in a ring model also the ring radius,
RING_FIELDS); each cheap-row entry her BALL_FIELDS. The structural key is (target count, slot counts,
final_course, the scale hook, jit mode, ring): one built solver serves every scenario with the same grid,
target count and risk hook.

Rings. Under the ``colreg`` policy a ship-shaped zone is the union of the shape and the target's Ds circle
(``Zone.ring_m`` > 0). A problem with such a zone gets a ring model (``ship_model(..., ring=True)``): its slot
constraint is smin(c_shape, c_ring) for a target with a ring (``smooth_zones.smooth_min``; c_ring the back-off
constraint of the ring circle at the same risk scale and back-off) and c_shape, as before, for one without. A
problem without rings (every ``paper`` problem) gets the model it always had: the same functions, parameters,
compiled library and NLP.
"""

from __future__ import annotations

from types import SimpleNamespace

import casadi as ca
import numpy as np

from workbench.domains import Shape
from workbench.jit import compiled_or_interpreted
from workbench.model import SHIP_COEFFICIENTS, dynamics

from .smooth_zones import margin_function, one_hot, ring_margin_function, smooth_min
from .transcription import Bounds, OcpModel

GLOBAL_FIELDS = SHIP_COEFFICIENTS + ("course0_rad", "horizon_m", "speed0_ms", "ds_m", "centre_offset", "delta_m",
                               "t_ref_s", "lipschitz")
TARGET_FIELDS = ("x0_m", "y0_m", "vx_ms", "vy_ms", "course_rad", "ld_m", "wd_m", "radius_m",
                 "w_circle", "w_ellipse", "w_hexagon", "w_parabola", "backoff_m", "ball_m")
"""Per-target parameters; ``ball_m`` is the radius of the circle about the target that contains her zone at
the largest risk scale, smoothing included (the cheap tier's bound, before the back-off)."""
RING_FIELDS = TARGET_FIELDS + ("ring_m",)
"""Per-target parameters of a ring model: also the radius (m, unscaled) of her ring circle (0: none)."""
GROWTH_FIELDS = RING_FIELDS + ("growth_p2_m2", "growth_q2_m2s2", "growth_gain_per_m", "growth_t_cap_s")
"""Per-target parameters of a robust model (``Problem.growth``, ``workbench.robust``): a ring model's and the
growth term c(t) = gain sqrt(p^2 + q^2 min(t, t_cap)^2) added to her risk scale (gain 0: none)."""
BALL_FIELDS = ("x0_m", "y0_m", "vx_ms", "vy_ms", "speed_ms", "radius_m")
"""Per-target data of the aggregated cheap row: track, speed and the containing circle's radius plus back-off."""
T_MAX_FACTOR = 4.0
"""Largest final time, in units of the straight run's horizon / V0 (2 made shooting's cold starts worse: 228
against 93 iterations on many34_ds03, and Table 1 still failed)."""
REST_KAPPA_KM = 0.2
REST_DUMMY_KM = 20.0
X_SCALE = (1e4, 1e4, 1.0, 1e-2, 10.0, 1e3)
"""Typical state magnitudes (m, m, rad, rad/s, m/s, s): decision variables are x / X_SCALE."""
U_SCALE = (0.5, 100.0)
E_SCALE = (1e3,)
T_SCALE = 1e3
J_SCALE = 1e3
REL_SPEED_FLOOR_MS = 1e-3
"""Added in quadrature to |v_rel| (m/s) so that it stays differentiable when own ship and target move alike."""


def gidx(name: str) -> int:
    """Index of a global parameter in p."""
    return GLOBAL_FIELDS.index(name)


def tidx(name: str) -> int:
    """Index of a per-target parameter in q (the same in TARGET_FIELDS, RING_FIELDS and GROWTH_FIELDS)."""
    return GROWTH_FIELDS.index(name)


def ship_model(n_targets: int, scale_hook, final_course: bool = False, n_slots: int = 3, n_rest: int = 4,
               jit: str = "off", ring: bool = False, course_rows: bool = False, grow: bool = False) -> OcpModel:
    """The ship's OcpModel for ``n_targets`` targets whose zones are scaled by ``scale_hook``: ``n_slots``
    full zone constraints and ``n_rest`` cheap circle bounds per path point (at most n_targets each).
    ``jit``: the full zone constraint compiled to C, "on", "auto" (interpreted if that fails) or "off"
    (``jit.compiled_or_interpreted``: compiled once per machine, cached; loaded once per process); what
    happened is in the model's ``jit_info``. ``ring``: the slots know union zones (RING_FIELDS; the module
    docstring), for problems whose zones have rings (``has_rings``). ``course_rows``: the course may be bounded at
    the path points that are not decision variables too (``OcpModel.inner_rows``; the colreg policy's duties).
    ``grow``: the zones grow by the robust term (GROWTH_FIELDS, ``Problem.growth``); a ring model as well."""
    ring = ring or grow
    p = ca.SX.sym("p", len(GLOBAL_FIELDS))
    x = ca.SX.sym("x", 6)
    u = ca.SX.sym("u", 2)
    e = ca.SX.sym("e", 1)
    fields = GROWTH_FIELDS if grow else RING_FIELDS if ring else TARGET_FIELDS
    q = ca.SX.sym("q", len(fields))
    dtau = ca.SX.sym("dtau")
    G = {name: p[gidx(name)] for name in GLOBAL_FIELDS}
    ship = SimpleNamespace(**{k: G[k] for k in SHIP_COEFFICIENTS})
    f = ca.Function("ship_dynamics", [x, u, p], [dynamics(x, u, ship)], ["x", "u", "p"], ["xdot"])

    c0 = G["course0_rad"]
    along = x[0] * ca.sin(c0) + x[1] * ca.cos(c0)
    cross = x[0] * ca.cos(c0) - x[1] * ca.sin(c0)
    objective = ca.Function("J", [x, e, p], [x[5] + e[0] / G["speed0_ms"]], ["xf", "e", "p"], ["J"])
    teq = [along - G["horizon_m"]]
    tscale = [1e3]
    if final_course:
        teq.append(x[2] - c0)
        tscale.append(1.0)
    terminal_eq = ca.Function("h", [x, e, p], [ca.vertcat(*teq)], ["xf", "e", "p"], ["h"])
    terminal_ineq = ca.Function("q", [x, e, p], [ca.vertcat(e[0] - cross, e[0] + cross)], ["xf", "e", "p"], ["q"])

    T = {name: q[tidx(name)] for name in fields}
    X, Y, psi, V, t = x[0], x[1], x[2], x[4], x[5]
    vox, voy = V * ca.sin(psi), V * ca.cos(psi)
    tx, ty = T["x0_m"] + T["vx_ms"] * t, T["y0_m"] + T["vy_ms"] * t
    s = scale_hook(tx - X, ty - Y, T["vx_ms"] - vox, T["vy_ms"] - voy, G["ds_m"])
    if grow:  # workbench.robust.ZoneGrowth.term at the point's time
        tc = ca.fmin(t, T["growth_t_cap_s"])
        s = s + T["growth_gain_per_m"] * ca.sqrt(T["growth_p2_m2"] + T["growth_q2_m2s2"] * tc * tc)
    zq = ca.vertcat(T["course_rad"], T["ld_m"], T["wd_m"], T["radius_m"], s, G["centre_offset"], G["delta_m"],
                    T["w_circle"], T["w_ellipse"], T["w_hexagon"], T["w_parabola"])
    g, gn = margin_function()(X - tx, Y - ty, zq)
    vrel = ca.sqrt((vox - T["vx_ms"]) ** 2 + (voy - T["vy_ms"]) ** 2 + REL_SPEED_FLOOR_MS**2)
    lip = G["lipschitz"] * dtau * G["t_ref_s"]
    b = T["backoff_m"] + lip * vrel
    c = g - b * gn
    name = "zone_grow" if grow else "zone_full"
    if ring:  # the union of the shape and the ring circle: outside both (smooth_zones)
        has = T["ring_m"] > 0.0
        gr, gnr = ring_margin_function()(X - tx, Y - ty, ca.if_else(has, T["ring_m"], 1.0) * s)
        c = ca.if_else(has, smooth_min(c, gr - b * gnr), c)
        name = "zone_grow" if grow else "zone_ring"
    path_slot = ca.Function(name, [x, q, p, dtau], [c], ["x", "q", "p", "dtau"], ["c"])
    jit_info = {"route": "interpreted", "compiled_now": False, "compile_time_s": 0.0, "time_s": 0.0}
    if n_targets:
        path_slot, jit_info = compiled_or_interpreted(path_slot, jit, (name, _hook_key(scale_hook)),
                                                      "zone constraints of the CasADi planners")
    n_slots = min(int(n_slots), int(n_targets))
    n_rest = min(int(n_rest), int(n_targets))
    path_rest = rest_row(x, p, dtau, n_rest) if n_rest else None
    return OcpModel(
        name="ship", nx=6, nu=2, ne=1, n_params=len(GLOBAL_FIELDS), f=f, objective=objective,
        terminal_eq=terminal_eq, terminal_ineq=terminal_ineq,
        n_slots=n_slots, nq=len(fields), path_slot=path_slot if n_slots else None,
        n_rest=n_rest, nb=len(BALL_FIELDS), path_rest=path_rest,
        x_scale=X_SCALE, u_scale=U_SCALE, e_scale=E_SCALE, T_scale=T_SCALE, J_scale=J_SCALE,
        terminal_scale=tuple(tscale), inner_rows=(2,) if course_rows else (),
        key=ship_model_key(n_targets, scale_hook, final_course, n_slots, n_rest, jit, ring, course_rows, grow),
        jit_info=jit_info,
    )


def rest_row(x: ca.SX, p: ca.SX, dtau: ca.SX, n_rest: int) -> ca.Function:
    """The aggregated cheap row of one state point over ``n_rest`` targets (data Qb (nb, n_rest)):
    a smooth minimum of c_r = (|p - p_r(t)| - R_r) / 1 km, R_r the containing circle plus the largest
    back-off, smin = -kappa log(exp(-C/kappa) + sum_r exp(-c_r / kappa)) <= min_r c_r (kappa = 0.2
    km; the dummy term C = 20 km keeps it and its derivatives finite when every entry is empty). smin >= 0 implies every
    listed circle is clear: a conservative bound. An empty entry has R = 0 and lies 1e8 m away."""
    Qb = ca.SX.sym("Qb", len(BALL_FIELDS), n_rest)
    X, Y, V, t = x[0], x[1], x[4], x[5]
    lip = p[gidx("lipschitz")] * dtau * p[gidx("t_ref_s")]
    terms = [ca.exp(-REST_DUMMY_KM / REST_KAPPA_KM)]
    for r in range(n_rest):
        qx, qy, vx, vy, spd, r0 = (Qb[i, r] for i in range(len(BALL_FIELDS)))
        dist = ca.sqrt((X - qx - vx * t) ** 2 + (Y - qy - vy * t) ** 2 + 1.0)
        c = (dist - r0 - lip * (spd + V)) / 1000.0
        terms.append(ca.exp(-c / REST_KAPPA_KM))
    smin = -REST_KAPPA_KM * ca.log(sum(terms))
    return ca.Function("zones_rest", [x, Qb, p, dtau], [smin], ["x", "Qb", "p", "dtau"], ["c"])


EMPTY_BALL = (1e8, 1e8, 0.0, 0.0, 0.0, 0.0)
"""Cheap-row entry of an unused place: a zero circle 1e8 m away (its term underflows to 0)."""


def ship_model_key(n_targets: int, scale_hook, final_course: bool = False, n_slots: int = 3, n_rest: int = 4,
                   jit: str = "off", ring: bool = False, course_rows: bool = False, grow: bool = False) -> tuple:
    """``ship_model(...).key`` (the same arguments) without building the model."""
    n_slots, n_rest = min(int(n_slots), int(n_targets)), min(int(n_rest), int(n_targets))
    return (("ship", int(n_targets), n_slots, n_rest, bool(final_course), _hook_key(scale_hook), jit,
             bool(ring or grow), bool(course_rows)) + (("grow",) if grow else ()))


def _hook_key(scale_hook):
    """Identity of a scale hook for the solver cache: its own ``cache_key`` if it has one, else itself."""
    key = getattr(scale_hook, "cache_key", None)
    if key is not None:
        return key
    try:
        hash(scale_hook)
        return scale_hook
    except TypeError:
        return id(scale_hook)


def global_parameters(problem, delta_m: float, t_ref_s: float, lipschitz: float) -> np.ndarray:
    """The global parameter vector p (len(GLOBAL_FIELDS),) of ``problem``."""
    p = np.zeros(len(GLOBAL_FIELDS))
    for name in SHIP_COEFFICIENTS:
        p[gidx(name)] = float(getattr(problem.ship, name))
    values = {"course0_rad": problem.course0_rad, "horizon_m": problem.horizon_m, "speed0_ms": problem.speed0_ms,
              "ds_m": problem.ds_m, "centre_offset": problem.domain_params.centre_offset, "delta_m": delta_m,
              "t_ref_s": t_ref_s, "lipschitz": lipschitz}
    for name, v in values.items():
        p[gidx(name)] = float(v)
    return p


def has_rings(problem) -> bool:
    """Whether some target's zone is a union with a ring circle (the ``colreg`` policy's ship shapes): the problem
    needs a ring model."""
    return any(tg.zone.has_ring for tg in problem.targets)


def zone_extent_m(problem, j: int, delta_m: float) -> float:
    """Radius (m) of a circle about target j's reference point containing her smoothed zone at every risk
    scale up to the largest: max_scale x outline extent x 1.01 + the smoothing's growth bound at that
    scale (``Zone.smoothing_growth_m``). ``Zone.extent`` covers a ring (the ring circle is not smoothed, so the
    growth bound of the shape covers the union)."""
    zone = problem.targets[j].zone
    s = problem.max_scale
    if zone.shape is Shape.CIRCLE:
        return s * zone.extent()
    return s * zone.extent() + max(zone.smoothing_growth_m(delta_m, k) for k in (1.0, s))


def target_parameters(problem, backoff_m, delta_m: float, ring: bool = False, grow: bool = False) -> np.ndarray:
    """Per-target slot parameters q (n_targets, len(TARGET_FIELDS)), or (n_targets, len(RING_FIELDS)) for a ring
    model (``ring``), (n_targets, len(GROWTH_FIELDS)) for a robust one (``grow``); backoff_m float or
    (n_targets,) metres."""
    ring = ring or grow
    fields = GROWTH_FIELDS if grow else RING_FIELDS if ring else TARGET_FIELDS
    table = problem.growth.table() if grow else None
    q = np.zeros((problem.n_targets, len(fields)))
    back = np.broadcast_to(np.asarray(backoff_m, float), (problem.n_targets,))
    for j, tg in enumerate(problem.targets):
        row = dict(x0_m=tg.x0_m, y0_m=tg.y0_m, vx_ms=tg.vx_ms, vy_ms=tg.vy_ms, course_rad=tg.zone.course_rad,
                   ld_m=tg.zone.ld_m, wd_m=tg.zone.wd_m, radius_m=tg.zone.radius_m, backoff_m=back[j],
                   ball_m=zone_extent_m(problem, j, delta_m))
        if ring:
            row["ring_m"] = float(tg.zone.ring_m) if tg.zone.has_ring else 0.0
        if grow:
            row.update(growth_p2_m2=table[j, 0], growth_q2_m2s2=table[j, 1], growth_gain_per_m=table[j, 2],
                       growth_t_cap_s=problem.growth.t_cap_s)
        row.update(zip(("w_circle", "w_ellipse", "w_hexagon", "w_parabola"), one_hot(tg.shape), strict=True))
        for name, v in row.items():
            q[j, tidx(name)] = float(v)
    return q


def remaining_m(problem) -> float:
    """Along-track distance (m) from the problem's initial state to the final stage line: the horizon for a
    problem that starts at the origin, less for a re-plan that starts on the way (``workbench.sim``)."""
    return problem.horizon_m - float(problem.along_track(problem.x0[0], problem.x0[1]))


def bounds(problem, T_guess_s: float | None = None) -> Bounds:
    """Numeric bounds of the ship's NLP: rudder, the rpm range of the problem's control set
    (``Problem.rpm_range``: held at the initial rpm for "course"), yaw rate and speed limits at every state
    point, the fixed initial state, and a generous final-time box
    [0.5 R / V_max, max(T_MAX_FACTOR R / V0, 1.5 T_guess)], R the distance left to the stage line (``remaining_m``)."""
    b = problem.bounds
    inf = np.inf
    rpm_lo, rpm_hi = problem.rpm_range
    left = remaining_m(problem)
    t_min = 0.5 * left / b.speed_max_ms
    t_max = T_MAX_FACTOR * left / problem.speed0_ms
    if T_guess_s is not None and np.isfinite(T_guess_s):
        t_max = max(t_max, 1.5 * T_guess_s)
    return Bounds(
        x0=np.asarray(problem.x0, float),
        x_lb=np.array([-inf, -inf, -inf, -b.yaw_rate_max_rad_s, b.speed_min_ms, 0.0]),
        x_ub=np.array([inf, inf, inf, b.yaw_rate_max_rad_s, b.speed_max_ms, inf]),
        u_lb=np.array([-b.rudder_max_rad, rpm_lo]), u_ub=np.array([b.rudder_max_rad, rpm_hi]),
        T_lb=t_min, T_ub=t_max, e_lb=np.array([0.0]), e_ub=np.array([inf]),
    )


def ball_parameters(q: np.ndarray) -> np.ndarray:
    """The aggregated row's data Qb (n_targets, len(BALL_FIELDS)) from the slot parameters q (n_targets, nq)."""
    q = np.atleast_2d(np.asarray(q, float))
    out = np.zeros((q.shape[0], len(BALL_FIELDS)))
    for i, name in enumerate(("x0_m", "y0_m", "vx_ms", "vy_ms")):
        out[:, i] = q[:, tidx(name)]
    out[:, 4] = np.hypot(q[:, tidx("vx_ms")], q[:, tidx("vy_ms")])
    out[:, 5] = q[:, tidx("ball_m")] + q[:, tidx("backoff_m")]
    return out
