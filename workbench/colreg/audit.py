"""Entry points: audit any own-ship trajectory against sampled target motions, or a Plan against its Problem."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .. import units
from .encounters import ENCOUNTERS, Role, check_visibility, classify, role_of
from .errors import AuditError
from .geometry import closest_approach, cpa_tcpa, first_bow_crossing, pass_side
from .manoeuvres import detect_manoeuvres
from .params import ColregParams
from .results import Audit, EncounterVerdict, encounter_score
from .rules import Context, EncounterGeometry, judge
from .targets import TargetMotion

START_POSITION_TOLERANCE_M = 1.0
"""A plan must start within 1 m of its problem's initial position ..."""
START_COURSE_TOLERANCE_RAD = units.deg_to_rad(1.0)
"""... on its initial course within 1 deg ..."""
START_SPEED_TOLERANCE_MS = units.kn_to_ms(0.1)
"""... and at its initial speed within 0.1 kn; otherwise it is a plan of another encounter."""
DEFAULT_PARAMS = ColregParams()
"""The default settings (frozen, so one shared instance is safe)."""
_AT_RISK = np.array([e.at_risk for e in ENCOUNTERS], dtype=bool)
"""Whether the class of each code (``ENCOUNTERS[code]``) is one at risk of collision."""


def _own_arrays(t_s, x_m, y_m, psi_rad, v_m_s) -> tuple[np.ndarray, ...]:
    arrays = []
    for name, values in (("t_s", t_s), ("x_m", x_m), ("y_m", y_m), ("psi_rad", psi_rad), ("v_m_s", v_m_s)):
        arr = np.asarray(values, dtype=float)
        if arr.ndim != 1:
            raise AuditError(f"{name}: expected a 1-D array of samples, got shape {arr.shape}")
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise AuditError(f"{name}[{int(bad[0])}]: not a finite number")
        arrays.append(arr)
    n = arrays[0].size
    if n < 2:
        raise AuditError(f"t_s: a trajectory needs at least 2 samples, got {n}")
    for name, arr in zip(("x_m", "y_m", "psi_rad", "v_m_s"), arrays[1:], strict=True):
        if arr.size != n:
            raise AuditError(f"{name}: {arr.size} samples, t_s has {n}")
    back = np.flatnonzero(np.diff(arrays[0]) <= 0)
    if back.size:
        raise AuditError(f"t_s[{int(back[0]) + 1}]: times must increase strictly")
    if arrays[4][0] <= 0:
        raise AuditError(f"v_m_s[0]: the own ship must be under way at the start (got {arrays[4][0]!r} m/s)")
    return tuple(arrays)


def _positive(name: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
        raise AuditError(f"{name}: must be a positive number, not {v!r}")
    return float(v)


def audit_trajectory(t_s, x_m, y_m, psi_rad, v_m_s, targets: Sequence[TargetMotion], *, visibility: str,
                     ds_m: float, own_length_m: float, own_beam_m: float,
                     params: ColregParams = DEFAULT_PARAMS,
                     reference: tuple[float, float] | None = None) -> Audit:
    """Judge an own-ship trajectory against every target by COLREG rules 8, 13-17 and 19(d).

    t_s, x_m, y_m, psi_rad, v_m_s : (N,) arrays of the own ship (s, m east, m north, heading rad, speed
    m/s), N >= 2, times strictly increasing; targets : TargetMotion sampled at the same times (a target
    that manoeuvres is given by her samples); visibility : "good" or "restricted"; ds_m : the safe
    passing distance Ds (m); own_length_m, own_beam_m : own hull (m; the collision distance uses the
    lengths' bounding circles, the beam is checked but not used by that bound). The first sample is
    the initial (ARPA) situation: the no-action CPA and the reference course and speed of the
    manoeuvre detection come from it, unless ``reference`` (course rad, speed m/s) gives the latter (a
    re-plan's trajectory, judged against the route's initial course and speed).
    """
    t, x, y, psi, v = _own_arrays(t_s, x_m, y_m, psi_rad, v_m_s)
    try:
        check_visibility(visibility)
    except ValueError as exc:
        raise AuditError(str(exc)) from None
    ds = _positive("ds_m", ds_m)
    own_length = _positive("own_length_m", own_length_m)
    _positive("own_beam_m", own_beam_m)
    if not isinstance(params, ColregParams):
        raise AuditError(f"params: expected a ColregParams, not {type(params).__name__}")
    seen: dict[int, int] = {}
    for i, tg in enumerate(targets):
        if not isinstance(tg, TargetMotion):
            raise AuditError(f"targets[{i}]: expected a TargetMotion, not {type(tg).__name__}")
        if tg.id in seen:
            raise AuditError(f"targets[{i}].id: duplicate target id {tg.id} (also targets[{seen[tg.id]}])")
        seen[tg.id] = i
        if tg.n_samples != t.size:
            raise AuditError(f"targets[{i}] (id {tg.id}).t_s: {tg.n_samples} samples, the own ship has {t.size}")
        if not (np.array_equal(tg.t_s, t) or np.allclose(tg.t_s, t, rtol=0.0, atol=1e-6)):
            k = int(np.flatnonzero(~np.isclose(tg.t_s, t, rtol=0.0, atol=1e-6))[0])
            raise AuditError(f"targets[{i}] (id {tg.id}).t_s[{k}]: {tg.t_s[k]!r} s, the own ship's sample is at "
                             f"{t[k]!r} s (sample the targets at the own ship's times)")

    psi = np.unwrap(psi)
    ovx, ovy = v * np.sin(psi), v * np.cos(psi)
    ctx = Context(t_s=t, psi_rad=psi, manoeuvres=detect_manoeuvres(t, psi, v, params, reference), visibility=visibility,
                  ds_m=ds, params=params)
    geoms, starts, changes, no_action = [], [], [], []
    # every target at once: (J, N) arrays, a target's row contiguous (elementwise the arithmetic of one at a time)
    rows = {name: np.stack([getattr(tg, name) for tg in targets]) if targets else np.zeros((0, t.size))
            for name in ("x_m", "y_m", "vx_ms", "vy_ms")}
    all_codes = classify(x, y, ovx, ovy, rows["x_m"], rows["y_m"], rows["vx_ms"], rows["vy_ms"], ds_m=ds,
                         visibility=visibility, params=params, own_heading_rad=psi,
                         stationary=np.array([tg.stationary for tg in targets], dtype=bool)[:, None])
    all_dx, all_dy = rows["x_m"] - x, rows["y_m"] - y
    _, all_tcpa = cpa_tcpa(all_dx, all_dy, rows["vx_ms"] - ovx, rows["vy_ms"] - ovy)
    for j, tg in enumerate(targets):
        codes = all_codes[j]
        at_risk = _AT_RISK[codes]
        first = int(np.flatnonzero(at_risk)[0]) if at_risk.any() else None
        judged = ENCOUNTERS[int(codes[first if first is not None else 0])]
        dx, dy, tcpa = all_dx[j], all_dy[j], all_tcpa[j]
        ca = closest_approach(t, dx, dy)
        k = min(ca.index + 1, t.size - 1)
        psi_ca = float(psi[ca.index] + ca.fraction * (psi[k] - psi[ca.index]))
        course = tg.course_rad
        crossing = None if tg.stationary else first_bow_crossing(t, x, y, tg.x_m, tg.y_m, course)
        collision_m = params.collision_factor * 0.5 * (own_length + tg.length_m)
        geoms.append(EncounterGeometry(
            target_id=tg.id, judged_as=judged, role=role_of(judged, visibility),
            t_risk_s=float(t[first]) if first is not None else math.nan, closest=ca,
            pass_side=pass_side(ca.dx_m, ca.dy_m, psi_ca, ca.distance_m), bow_crossing=crossing,
            range_m=np.hypot(dx, dy), tcpa_s=tcpa, dx_m=dx, dy_m=dy, target_course_rad=course,
            collision_m=collision_m, near_miss_m=params.near_miss_factor * collision_m))
        starts.append(ENCOUNTERS[int(codes[0])])
        flips = np.flatnonzero(np.diff(codes) != 0) + 1
        changes.append(tuple((float(t[i]), ENCOUNTERS[int(codes[i])]) for i in flips))
        # no action: the own ship holds her first sample's course and speed
        no_action.append(cpa_tcpa(dx[0], dy[0], tg.vx_ms[0] - ovx[0], tg.vy_ms[0] - ovy[0]))

    give_way = [(g.target_id, g.t_risk_s, g.closest.t_s) for g in geoms if g.role is Role.GIVE_WAY]
    verdicts = []
    for g, start, ch, (cpa0, tcpa0) in zip(geoms, starts, changes, no_action, strict=True):
        findings = tuple(judge(g, ctx, give_way))
        d = g.closest.distance_m
        verdicts.append(EncounterVerdict(
            target_id=g.target_id, encounter=start, judged_as=g.judged_as, role=g.role, changes=ch,
            no_action_cpa_m=float(cpa0), no_action_tcpa_s=float(tcpa0), min_distance_m=d,
            t_min_distance_s=g.closest.t_s, pass_side=g.pass_side,
            crossed_ahead=None if g.bow_crossing is None else g.bow_crossing.ahead,
            bow_crossing_m=None if g.bow_crossing is None else g.bow_crossing.along_m,
            closer_than_ds=d < ds, near_miss=d < g.near_miss_m, collision=d < g.collision_m, findings=findings,
            score=encounter_score(findings), compliant=not findings))
    return Audit.of(verdicts, visibility, ds)


def audit_plan(plan, problem, params: ColregParams | None = None) -> Audit:
    """Audit a ``workbench.plan.Plan`` against the straight-moving targets of its ``Problem``.

    Uses plan.t_s, x_m, y_m, psi_rad, v_m_s; problem.targets, ds_m, scenario.conditions.visibility and
    problem.ship.length_m / beam_m. AuditError for a plan of another scenario (name, or a start that is
    not the problem's initial state) or one without a trajectory.
    """
    name = problem.scenario.name
    if plan.scenario != name:
        raise AuditError(f"plan.scenario: the plan is for scenario {plan.scenario!r}, not {name!r}")
    if plan.n_samples < 2:
        raise AuditError(f"plan: no trajectory to audit ({plan.n_samples} samples, status {plan.status.value})")
    x0, y0, psi0, v0 = (float(plan.x_m[0]), float(plan.y_m[0]), float(plan.psi_rad[0]), float(plan.v_m_s[0]))
    if math.hypot(x0 - problem.x0[0], y0 - problem.x0[1]) > START_POSITION_TOLERANCE_M:
        raise AuditError(f"plan.trajectory: starts at ({x0:.1f}, {y0:.1f}) m, not at scenario {name!r}'s initial "
                         f"position; a plan of another scenario?")
    # against the problem's initial state: a scenario's starts on the initial course and speed, a re-plan's
    # (workbench.sim) wherever the own ship then is
    if abs(float(units.wrap_pi(psi0 - problem.x0[2]))) > START_COURSE_TOLERANCE_RAD:
        raise AuditError(f"plan.trajectory.course_deg[0]: {units.course_to_deg(psi0):.1f} deg, scenario {name!r} "
                         f"starts on {units.course_to_deg(float(problem.x0[2])):.1f} deg")
    if abs(v0 - problem.x0[4]) > START_SPEED_TOLERANCE_MS:
        raise AuditError(f"plan.trajectory.speed_kn[0]: {units.ms_to_kn(v0):.2f} kn, scenario {name!r} starts at "
                         f"{units.ms_to_kn(float(problem.x0[4])):.2f} kn")
    targets = [TargetMotion.straight(tr, plan.t_s) for tr in problem.targets]
    return audit_trajectory(plan.t_s, plan.x_m, plan.y_m, plan.psi_rad, plan.v_m_s, targets,
                            visibility=problem.scenario.conditions.visibility, ds_m=problem.ds_m,
                            own_length_m=problem.ship.length_m, own_beam_m=problem.ship.beam_m,
                            params=params or DEFAULT_PARAMS, reference=_route_reference(problem))


def _route_reference(problem) -> tuple[float, float] | None:
    """(course rad, speed m/s) of the route's start when the problem starts elsewhere (a re-plan on the way,
    workbench.sim): its plan is judged against the route's initial course and speed, so an alteration already
    made counts and resuming the route is not an alteration to port. None for a scenario's own start."""
    course0, speed0 = float(problem.course0_rad), float(problem.speed0_ms)
    if abs(float(units.wrap_pi(problem.x0[2] - course0))) <= 1e-9 and abs(problem.x0[4] - speed0) <= 1e-9:
        return None
    return course0, speed0

