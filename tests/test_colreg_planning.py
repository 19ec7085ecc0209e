"""Planning under the colreg policy: Ds from every ship, the duties in the DP, the relaxation that names the rule,
and the robust growth of the zones (``--robust a823``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import ROOT
from methods.dp import DynamicProgramming
from workbench import units
from workbench.arpa import Z95, ArpaErrorModel
from workbench.colreg.encounters import Encounter
from workbench.colreg.geometry import PassSide
from workbench.colreg.planning import PRIORITY, Restriction, duties, forbidden_states
from workbench.errors import ScenarioError
from workbench.plan import PlanStatus, load_plan
from workbench.problem import Policy, compile_problem, split_variant, unit_scale, variant_label
from workbench.robust import K95, Robust
from workbench.scenario import load_scenario
from workbench.verify import verify

FAST = dict(mesh_nm=2.0)
"""A coarser mesh than the default (1 nm) where a test needs only the qualitative answer: 4x fewer stage pulls."""


def _scenario(name):
    return load_scenario(ROOT / "scenarios" / f"{name}.toml")


def _plan(name, shape="ellipse", policy="colreg", **opts):
    problem = compile_problem(_scenario(name), shape, policy=policy)
    plan = DynamicProgramming.with_options(**opts).solve(problem)
    return problem, plan.with_verification(verify(plan, problem))


def _deviation_deg(plan, until_s: float = math.inf) -> np.ndarray:
    """Heading deviation from the initial course (deg, + starboard) at the plan's samples up to ``until_s``."""
    dev = np.degrees(np.asarray(plan.psi_rad) - plan.psi_rad[0])
    return dev[np.asarray(plan.t_s) <= until_s]


# ------------------------------------------------------------------ the policy itself
def test_the_colreg_policy_puts_ds_round_every_ship_shape():
    sc = _scenario("table1")
    paper, colreg = (compile_problem(sc, "ellipse", policy=p) for p in ("paper", "colreg"))
    for tp, tc in zip(paper.targets, colreg.targets, strict=True):
        assert tp.zone.ring_m == 0.0
        assert tc.zone.ring_m == (colreg.ds_m if tc.shape.value != "circle" else 0.0)
        # every direction: the colreg zone reaches at least Ds (a circle's radius is Ds itself)
        ang = np.linspace(0, 2 * np.pi, 72, endpoint=False)
        pts = 0.999 * colreg.ds_m * np.column_stack([np.sin(ang), np.cos(ang)])
        assert (tc.zone.margin(pts[:, 0], pts[:, 1], 1.0) < 0.0).all()
    assert paper.duties == () and {d.target_id: d.encounter for d in colreg.duties} == {
        1: Encounter.HEAD_ON, 4: Encounter.CROSSING_STAND_ON}


def test_policy_labels_round_trip_and_bad_labels_are_named():
    assert split_variant("colreg+a823") == (Policy.COLREG, Robust.A823)
    assert variant_label(Policy.PAPER) == "paper" and variant_label("colreg", "a823") == "colreg+a823"
    with pytest.raises(ScenarioError, match="unknown policy 'navigator'"):
        split_variant("navigator")
    with pytest.raises(ScenarioError, match="unknown robust model 'a999'"):
        split_variant("colreg+a999")


# ------------------------------------------------------------------ the textbook encounters (DP)
def test_head_on_turns_to_starboard_and_passes_port_to_port_beyond_ds():
    """The issue's acceptance case: scenarios/head_on.toml, good visibility, default DP."""
    problem, plan = _plan("head_on")
    assert plan.status is PlanStatus.OPTIMAL and plan.verification.safe
    audit = plan.verification.colreg
    enc = audit.encounters[0]
    assert audit.compliant, audit.findings
    dev = _deviation_deg(plan, enc.t_min_distance_s)
    assert dev.max() >= 30.0 and dev.min() > -2.0  # to starboard, readily apparent (rule 8(b)); never to port
    assert enc.pass_side is PassSide.PORT
    assert enc.min_distance_m >= problem.ds_m


def test_crossing_give_way_passes_astern_without_turning_to_port():
    problem, plan = _plan("crossing_give_way")
    enc = plan.verification.colreg.encounters[0]
    assert plan.status is PlanStatus.OPTIMAL and plan.verification.colreg.compliant
    dev = _deviation_deg(plan, enc.t_min_distance_s)
    assert enc.crossed_ahead is False and dev.max() >= 30.0 and dev.min() > -2.0
    assert enc.min_distance_m >= problem.ds_m


def test_stand_on_holds_course_and_speed_until_her_stage():
    problem, plan = _plan("crossing_stand_on")
    assert plan.status is PlanStatus.OPTIMAL and plan.verification.colreg.compliant
    dev = np.abs(np.degrees(np.asarray(plan.psi_rad) - plan.psi_rad[0]))
    t_first = float(plan.t_s[np.flatnonzero(dev > 2.0)[0]]) if (dev > 2.0).any() else math.inf
    tg = problem.targets[0]
    # at her stage the no-action range is at most stand_on_range_ds Ds or the TCPA at most 6 min
    x, y = np.interp(t_first, plan.t_s, plan.x_m), np.interp(t_first, plan.t_s, plan.y_m)
    tx, ty = tg.position(t_first)
    rng = math.hypot(tx - x, ty - y)
    from workbench.colreg.audit import DEFAULT_PARAMS as P

    rel = np.array([tx - x, ty - y])
    vrel = np.array([tg.vx_ms, tg.vy_ms]) - problem.speed0_ms * np.array([math.sin(problem.course0_rad),
                                                                          math.cos(problem.course0_rad)])
    tcpa = -float(rel @ vrel) / float(vrel @ vrel)
    assert rng <= P.stand_on_range_ds * problem.ds_m + 1.0 or tcpa <= P.stand_on_tcpa_s + 1.0


def test_overtaking_keeps_ds():
    problem, plan = _plan("overtaking")
    assert plan.status is PlanStatus.OPTIMAL and plan.verification.safe and plan.verification.colreg.compliant
    assert plan.verification.colreg.encounters[0].min_distance_m >= problem.ds_m


@pytest.mark.parametrize("shape", ["ellipse", "hexagon", "parabola", "circle"])
def test_table1_under_colreg_is_compliant_safe_and_ds_clear(shape):
    problem, plan = _plan("table1", shape)
    v = plan.verification
    assert plan.status is PlanStatus.OPTIMAL and v.safe and v.colreg.compliant
    assert min(e.min_distance_m for e in v.colreg.encounters) >= problem.ds_m
    assert plan.stats["colreg_not_kept"] == [] and plan.policy == "colreg"


def test_paper_plans_of_table1_break_the_rules_the_colreg_ones_keep():
    """The cost of compliance, measured: the paper's least-time plan breaks rules the colreg plan keeps, at a
    higher J."""
    _, paper = _plan("table1", policy="paper")
    _, colreg = _plan("table1")
    assert not paper.verification.colreg.compliant and colreg.verification.colreg.compliant
    assert colreg.J_s > paper.J_s


# ------------------------------------------------------------------ conflicts: the wider search, then the priority
def test_restricted_table1_needs_the_wider_lattice_and_says_so():
    """Table 1 in restricted visibility: no path on the default lattice keeps every duty (rule 19(d) for six
    targets); the same duties on the wider lattice of ``lattice.duty_band_nm`` are kept, and the message says so.
    Without the second search the planner drops restrictions in PRIORITY order and the audit decides."""
    problem, plan = _plan("table1_restricted")
    assert plan.stats["lattice_widened"] and "searched again on a lattice 8 nm wide" in plan.message
    assert plan.status is PlanStatus.OPTIMAL and plan.verification.colreg.compliant
    _, narrow = _plan("table1_restricted", duty_band_nm=4.0, duty_max_heading_deg=60.0)
    assert not narrow.stats["lattice_widened"] and narrow.stats["colreg_not_kept"]
    not_kept = [Restriction(r) for r in narrow.stats["colreg_not_kept"]]
    assert not_kept == list(PRIORITY[len(PRIORITY) - len(not_kept):])  # dropped from the lowest priority up
    if narrow.status is PlanStatus.INFEASIBLE:  # the audit names the broken rule with its target
        assert "infeasible under the rules: rule" in narrow.message
    else:
        assert narrow.verification.colreg.compliant


def test_forbidden_states_of_a_head_on_duty():
    """Right after the start of head_on: a port deviation and a small starboard one are forbidden, holding course
    and a readily apparent starboard deviation are allowed (rule 8(b), rule 14)."""
    problem = compile_problem(_scenario("head_on"), "ellipse", policy="colreg")
    ds = duties(problem)
    assert [(d.encounter, d.no_port, d.give_way) for d in ds] == [(Encounter.HEAD_ON, True, True)]
    dev = np.radians([0.0, 10.0, 35.0, -35.0])
    t = np.full(4, 60.0)
    v = np.full(4, problem.speed0_ms)
    y = v * 60.0
    bad = forbidden_states(problem, ds, t, np.zeros(4), y, problem.course0_rad + dev, v)
    assert bad.tolist() == [False, True, False, True]


def test_the_loops_planning_params_begin_the_give_way_stage_a_margin_earlier():
    """Holding the initial course and speed towards a give-way target becomes forbidden (rule 16, ample time) when
    the no-action TCPA drops below 10 min under the audit's params, and 60 s earlier (TCPA 11 min) under the closed
    loop's (``workbench.sim.replan.loop_planning_params``), which a re-plan's problem carries."""
    import dataclasses

    from workbench.sim.replan import loop_planning_params

    problem = compile_problem(_scenario("crossing_give_way"), "ellipse", policy="colreg")
    loop = dataclasses.replace(problem, planning_colreg=loop_planning_params(60.0))
    assert loop_planning_params(60.0).give_way_tcpa_s == 660.0
    t = np.arange(0.0, 1500.0, 1.0)
    c0, v = problem.course0_rad, np.full(t.size, problem.speed0_ms)
    x, y = v * t * np.sin(c0), v * t * np.cos(c0)
    psi = np.full(t.size, c0)

    def first_forbidden(pb):
        bad = forbidden_states(pb, pb.duties, t, x, y, psi, v)
        assert bad.any()
        return float(t[np.argmax(bad)])

    tg = problem.targets[0]
    rvx, rvy = tg.vx_ms - v[0] * np.sin(c0), tg.vy_ms - v[0] * np.cos(c0)
    tcpa0 = -((tg.x0_m * rvx) + (tg.y0_m * rvy)) / (rvx**2 + rvy**2)  # no-action TCPA at t = 0
    assert first_forbidden(problem) == pytest.approx(tcpa0 - 600.0, abs=1.0)
    assert first_forbidden(loop) == pytest.approx(tcpa0 - 660.0, abs=1.0)


# ------------------------------------------------------------------ robust to ARPA errors
def test_growth_formula_matches_the_error_model():
    """r_j(t) = k sqrt(p^2 + q^2 t^2) with p, q from the A.823 bounds (sigma = bound / 1.96), k = sqrt(-2 ln 0.05);
    target 1 of Table 1: 7.5 nm, 16 kn."""
    sc = _scenario("table1")
    pr = compile_problem(sc, "ellipse", policy="colreg", robust="a823")
    assert pr.robust is Robust.A823 and pr.growth is not None
    e = ArpaErrorModel()
    d, v = units.nm_to_m(7.5), units.kn_to_ms(16.0)
    p = max(max(e.range_min_m, e.range_fraction * d), d * math.radians(e.bearing_deg)) / Z95
    q = max(e.speed_kn * units.KN_MS, v * math.radians(e.course_deg)) / Z95
    assert K95 == pytest.approx(2.4477, abs=1e-4)
    assert pr.growth.p_m[0] == pytest.approx(p, rel=1e-12) and pr.growth.q_ms[0] == pytest.approx(q, rel=1e-12)
    assert pr.growth.radius_m(600.0, 0) == pytest.approx(K95 * math.hypot(p, 600.0 * q), rel=1e-12)
    # held beyond t_cap = horizon / lowest speed
    t_cap = pr.horizon_m / pr.speed_min_ms
    assert pr.growth.radius_m(2 * t_cap, 0) == pytest.approx(pr.growth.radius_m(t_cap, 0), rel=1e-12)


def test_grown_zone_contains_the_ring_grown_by_r():
    """The scale term r / Ds on a ring zone adds exactly r to the ring's radius: a point at Ds s + r - 1 m from the
    target is inside, one at Ds s + r + 1 m outside (along her beam, where the ring is the zone's boundary)."""
    grown = compile_problem(_scenario("head_on"), "ellipse", policy="colreg", robust="a823", scale=unit_scale)
    tg, t = grown.targets[0], 300.0
    r = float(grown.growth.radius_m(t, 0))
    tx, ty = tg.position(t)
    for extra, inside in ((-1.0, True), (1.0, False)):
        d = grown.ds_m + r + extra  # abeam of her (her course is 180 deg: her beam is east-west)
        g = grown.margins(t, tx + d, ty, grown.course0_rad, grown.speed0_ms)[0]
        assert bool(g < 0.0) == inside, (extra, g)


def test_robust_plan_records_its_model_and_round_trips(tmp_path):
    problem = compile_problem(_scenario("head_on"), "circle", policy="colreg", robust="a823")
    plan = DynamicProgramming.with_options(**FAST).solve(problem)
    assert plan.robust == "a823" and plan.variant == "colreg+a823"
    path = tmp_path / "p.json"
    plan.save(path)
    assert load_plan(path).variant == "colreg+a823"
    # and it keeps more water than the plan without growth
    base = DynamicProgramming.with_options(**FAST).solve(compile_problem(_scenario("head_on"), "circle"))
    assert verify(plan, problem).min_distance_m > verify(base, problem).min_distance_m


def test_robust_monte_carlo_keeps_out_of_the_true_zones():
    """A few Table 1 samples with A.823 errors: every colreg+a823 plan is verified safe against the true traffic
    (the committed 1,000-sample study, reports/montecarlo_table1_robust, measures the rate)."""
    from workbench.studies.montecarlo import build_tasks, run_montecarlo_task

    tasks = build_tasks(_scenario("table1"), 3, 7, ["dp"], ["ellipse"], policy="colreg+a823")
    rows = [r for t in tasks for r in run_montecarlo_task(t)["rows"]]
    assert [r["status"] for r in rows] == ["ok"] * 3
    assert not any(r["entered"] for r in rows)
