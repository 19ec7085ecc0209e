"""The CasADi methods under the colreg policy (issue 16): union zones in the NLP, the duties from the DP plan, the
audit's verdict; and the paper policy's NLP unchanged.

Tolerances. Ds is kept within the verifier's tolerance: a plan the verifier calls safe has a certified margin of at
least -``verify.DEFAULT_TOLERANCE_M`` (1 m) from every zone, and every colreg zone contains the target's Ds circle at
a risk scale >= 1, so the closest approach is at least Ds - 1 m. The paper-policy J is compared with the golden
file's value within the golden suite's own tolerance (0.5 s: IPOPT noise, tests/test_golden.py). The ring
constraint's guarantee (c >= 0 keeps a point at least the back-off b outside the union) is a theorem checked on
random points, with the outline polygon's error bound (``signed_distance``'s err) subtracted and 1e-6 m slack.
Solves use 30 intervals with interpreted zone constraints (no compiler needed; about 1 s each): the coarsest grid at
which both methods keep the DP manoeuvre's shape on all four scenarios (at 20 intervals, 147 s each, collocation
cannot follow the DP's 135-s alterations on head_on and crossing_give_way, and the audit then says INFEASIBLE).
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from conftest import ROOT
from methods.ocp.duties import dp_course_bounds, point_bounds
from methods.ocp.guess import dp_plan
from methods.ocp.planner import Collocation, Shooting
from methods.ocp.ship_ocp import (
    RING_FIELDS,
    TARGET_FIELDS,
    global_parameters,
    has_rings,
    ship_model,
    ship_model_key,
    target_parameters,
    tidx,
    zone_extent_m,
)
from workbench import units
from workbench.colreg.planning import CourseBounds
from workbench.pipeline import solve_and_verify
from workbench.plan import PlanStatus
from workbench.problem import compile_problem
from workbench.scenario import load_scenario
from workbench.verify import DEFAULT_TOLERANCE_M

COARSE = {"n_intervals": 30, "jit": "off"}
SCENARIOS = ("table1", "head_on", "crossing_give_way", "overtaking")
METHODS = {"collocation": Collocation, "shooting": Shooting}
_PROBLEMS: dict[tuple[str, str, str], object] = {}


def _problem(stem: str, policy: str = "colreg", shape: str = "ellipse"):
    """One Problem per (scenario, policy, shape) for the module: the DP plan is cached per Problem object."""
    key = (stem, policy, shape)
    if key not in _PROBLEMS:
        _PROBLEMS[key] = compile_problem(load_scenario(ROOT / "scenarios" / f"{stem}.toml"), shape, policy=policy)
    return _PROBLEMS[key]


# ------------------------------------------------------------------------------------------ the ring in the NLP
@pytest.mark.parametrize("args", [(1, False, 3, 4, "off", False, False, False),
                                  (3, True, 1, 0, "off", True, True, False),
                                  (2, False, 3, 4, "off", False, True, True),
                                  (5, False, 3, 4, "off", False, True, False)])
def test_ship_model_key_is_the_built_models_key(args):
    # the jit="nlp" route looks its cached NLP up by this key without building the model
    problem = _problem("head_on", "colreg", "ellipse")
    n, final, slots, rest, mode, ring, rows, grow = args
    built = ship_model(n, problem.scale, final, slots, rest, mode, ring=ring, course_rows=rows, grow=grow)
    assert ship_model_key(n, problem.scale, final, slots, rest, mode, ring, rows, grow) == built.key


def _slot_values(problem, ring: bool, states: np.ndarray, j: int, backoff: float = 5.0) -> np.ndarray:
    """The slot constraint c of target j at own-ship states (n, 6), interpreted."""
    model = ship_model(problem.n_targets, problem.scale, n_slots=1, n_rest=0, jit="off", ring=ring)
    q = target_parameters(problem, backoff, 4.0, ring=ring)[j]
    p = global_parameters(problem, 4.0, 1000.0, 0.0)
    f = model.path_slot.map(states.shape[0])
    return np.asarray(f(states.T, ca.repmat(ca.DM(q), 1, states.shape[0]), p, 0.0)).reshape(-1)


def _states_around(problem, j: int, n: int, t_s: float, rng) -> np.ndarray:
    """n own-ship states at time t_s, in a box of 1.6 x the target's extent around her (course and speed random)."""
    tg = problem.targets[j]
    tx, ty = tg.position(t_s)
    r = 1.6 * zone_extent_m(problem, j, 4.0)
    x = np.column_stack([tx + rng.uniform(-r, r, n), ty + rng.uniform(-r, r, n), rng.uniform(-np.pi, np.pi, n),
                         np.zeros(n), rng.uniform(5.0, 11.0, n), np.full(n, t_s)])
    return x


def test_ring_constraint_keeps_points_the_backoff_outside_the_union():
    problem = _problem("table1")
    j = next(i for i, tg in enumerate(problem.targets) if tg.zone.has_ring)
    rng = np.random.default_rng(16)
    X = _states_around(problem, j, 20_000, 300.0, rng)
    c = _slot_values(problem, True, X, j)
    sd, err = problem.signed_distances(j, X[:, 5], X[:, 0], X[:, 1], X[:, 2], X[:, 4])  # the union's
    ok = c >= 0.0
    assert ok.sum() > 2000 and (~ok).sum() > 2000
    assert np.all(sd[ok] - err >= 5.0 - 1e-6)  # c >= 0: at least b = 5 m outside the union
    # the ring is in: points outside the shape (its own constraint satisfied) but inside the Ds circle are refused
    shape_only = _slot_values(problem, False, X, j)
    in_ring = np.hypot(X[:, 0] - problem.targets[j].position(300.0)[0],
                       X[:, 1] - problem.targets[j].position(300.0)[1]) < problem.ds_m
    assert (in_ring & (shape_only > 0)).sum() > 100
    assert not np.any(ok & in_ring)
    assert np.all(c <= shape_only + 1e-12)  # smin is a lower bound of the shape's constraint


def test_a_target_without_a_ring_keeps_its_constraint_in_a_ring_model():
    problem = _problem("table1")
    j = next(i for i, tg in enumerate(problem.targets) if not tg.zone.has_ring)
    X = _states_around(problem, j, 2000, 200.0, np.random.default_rng(3))
    assert np.array_equal(_slot_values(problem, True, X, j), _slot_values(problem, False, X, j))


def test_paper_problems_get_the_model_they_always_had():
    paper, colreg = _problem("table1", "paper"), _problem("table1")
    assert not has_rings(paper) and has_rings(colreg)
    tr, _ = Collocation.with_options(**COARSE).transcription(paper)
    assert tr.model.nq == len(TARGET_FIELDS) and tr.model.inner_rows == ()
    assert tr.model.path_slot.name() == "zone_full"
    tr_c, _ = Collocation.with_options(**COARSE).transcription(colreg)
    assert tr_c.model.nq == len(RING_FIELDS) and tr_c.model.path_slot.name() == "zone_ring"
    assert tidx("ring_m") == len(TARGET_FIELDS)
    # the cheap rows' containing circles cover the ring: at least the risk-scaled Ds
    for j, tg in enumerate(colreg.targets):
        assert zone_extent_m(colreg, j, 4.0) >= colreg.max_scale * colreg.ds_m
        if not tg.zone.has_ring:
            assert zone_extent_m(colreg, j, 4.0) == zone_extent_m(paper, j, 4.0)


@pytest.mark.parametrize("name", list(METHODS))
def test_paper_policy_j_is_the_golden_one(name):
    golden = json.loads((ROOT / "tests" / "golden" / "coarse" / f"table1__{name}.json").read_text())
    want = golden["results"]["ellipse"]
    options = golden["options"]
    plan = solve_and_verify(_problem("table1", "paper"), METHODS[name].with_options(**options))
    assert plan.status.value == want["status"]
    assert abs(plan.J_s - want["J_s"]) <= golden["tolerances"]["J_s"]["abs"]
    assert "COLREG" not in plan.message and "colreg" not in plan.stats


# ------------------------------------------------------------------------------------------ bounds from the DP plan
def _bounds(t, lo, hi, hold, side_lo, side_hi) -> CourseBounds:
    return CourseBounds(*(np.asarray(a, dtype=float) for a in (t, lo, hi)), np.asarray(hold, bool),
                        *(np.asarray(a, dtype=float) for a in (side_lo, side_hi)))


def test_point_bounds_delay_the_start_of_a_window_keep_its_end_and_the_side():
    band, big = units.deg_to_rad(2.0), units.deg_to_rad(30.0)
    t = np.arange(0.0, 1001.0, 5.0)
    lo, hi = np.full(t.size, -band), np.full(t.size, np.inf)
    hold = np.zeros(t.size, dtype=bool)
    hold_win, app_win, short = (t <= 100), (t >= 140) & (t <= 400), (t >= 600) & (t <= 640)
    hi[hold_win], hold[hold_win] = band, True
    lo[app_win] = lo[short] = big
    side_lo, side_hi = np.where(t <= 700, -band, -np.inf), np.full(t.size, np.inf)
    lo[t > 700] = -np.inf
    cb = _bounds(t, lo, hi, hold, side_lo, side_hi)
    tp = np.arange(0.0, 1000.0, 7.0)
    pb = point_bounds(cb, tp, 60.0, 100, tp / 1000.0)
    at = dict(zip(tp.round(6), zip(pb.lo_rad, pb.hi_rad, pb.hold, strict=True), strict=True))
    assert all(at[x][2] and at[x][1] == band for x in tp if x <= 98)  # the first window is not delayed
    assert not at[105][2] and at[105][1] == np.inf  # and ends with the DP's
    assert all(at[x][0] == -band for x in tp if 100 < x < 200)  # the DP's turn, then 60 s more: the side bound
    assert all(at[x][0] == big for x in tp if 200 <= x <= 399)  # from 140 + 60 s to the window's end
    assert at[406][0] == -band
    assert all(at[x][0] == big for x in tp if 620 <= x <= 637)  # a 40-s window keeps its second half
    assert all(at[x][0] == -band for x in tp if 600 < x < 619)
    assert all(at[x][0] == -np.inf for x in tp if x > 706)  # the duty's end
    assert pb.hold_interval[:10].all() and not pb.hold_interval[15:].any()


def test_no_bounds_from_a_dp_plan_that_does_not_keep_the_duties():
    problem = _problem("head_on")
    plan, _, _ = dp_plan(problem)
    cb, note, lifted = dp_course_bounds(problem, plan)
    assert cb is not None and note == "" and lifted == 0
    for status in (PlanStatus.INFEASIBLE, PlanStatus.FAILED):  # not clear of the zones, or no plan
        cb, note, _ = dp_course_bounds(problem, replace(plan, status=status))
        assert cb is None and status.value in note and "not imposed" in note
    assert dp_course_bounds(problem, None)[0] is None
    # clear of the zones but breaking rules: the bounds it meets, said
    broken = replace(plan, status=PlanStatus.INFEASIBLE, stats={**plan.stats, "colreg_audit": "broken"})
    cb, note, lifted = dp_course_bounds(problem, broken)
    assert cb is not None and lifted == 0 and "breaks COLREG rules" in note and "only the duty bounds it meets" in note


@pytest.mark.parametrize("name", list(METHODS))
def test_bounds_from_a_rule_breaking_dp_plan_leave_the_verdict_to_the_audit_on_imazu13(name):
    # Imazu 13: no lattice path keeps every duty, so the DP plan is clear of the zones but breaks rules (its
    # status infeasible, named); the NLP keeps the duty bounds that plan meets and the audit decides the status.
    # (Table 1 in restricted visibility was such a case until the DP's wider-lattice search found it compliant.)
    problem = _problem("imazu/imazu13")
    dp, _, _ = dp_plan(problem)
    assert dp.status is PlanStatus.INFEASIBLE and dp.stats["colreg_audit"] == "broken"
    plan = solve_and_verify(problem, METHODS[name].with_options(**COARSE))
    assert "breaks COLREG rules (infeasible): the NLP keeps only the duty bounds it meets" in plan.message
    assert plan.verification.safe
    verdict = plan.verification.colreg
    assert (plan.status is PlanStatus.OPTIMAL) == verdict.compliant, plan.message
    if not verdict.compliant:
        broken = sorted({f.rule for f in verdict.findings})
        assert "infeasible under the rules" in plan.message and all(f"rule {r}" in plan.message for r in broken)


def test_dp_samples_that_break_their_bounds_have_them_lifted():
    problem = _problem("head_on")
    plan, _, _ = dp_plan(problem)
    # the DP plan turned to port for a moment while the head-on duty held (as if the audit had let it pass)
    psi = plan.psi_rad.copy()
    k = np.flatnonzero((plan.t_s > 5.0) & (plan.t_s < 25.0))
    psi[k] = problem.course0_rad - units.deg_to_rad(5.0)
    cb, _, lifted = dp_course_bounds(problem, replace(plan, psi_rad=psi))
    assert lifted == k.size
    assert np.all(np.isinf(cb.dev_lo_rad[k])) and not cb.hold_speed[k].any()


def test_an_infeasible_dp_plan_gives_no_bounds_and_the_message_says_so(monkeypatch):
    problem = _problem("head_on")
    plan, elapsed, _ = dp_plan(problem)
    monkeypatch.setattr("methods.ocp.planner.dp_plan", lambda pb: (replace(plan, status=PlanStatus.INFEASIBLE),
                                                                    elapsed, True))
    out = Collocation.with_options(**COARSE).solve(problem)
    assert "the DP plan is infeasible (it does not keep the COLREG duties): they are not imposed" in out.message
    assert out.stats["colreg"]["bounds_from_dp"] is False


def test_the_audit_decides_the_status_and_names_rule_and_target():
    # a cold start under colreg has no duty bounds (they come from the DP plan); its least-time plan on head_on
    # alters too little and too late, and the audit makes it INFEASIBLE
    problem = _problem("head_on")
    plan = solve_and_verify(problem, Collocation.with_options(init="straight", **COARSE))
    assert plan.status is PlanStatus.INFEASIBLE
    assert "not imposed in the NLP without it" in plan.message
    assert "infeasible under the rules: rule" in plan.message and "target 1:" in plan.message
    assert not plan.verification.colreg.compliant
    for rule in plan.verification.colreg.rules_broken:
        assert f"rule {rule}, target" in plan.message


# ------------------------------------------------------------------------------------------ the scenarios
def _check_compliant(plan, problem):
    assert plan.status is PlanStatus.OPTIMAL, plan.message
    assert plan.verification.safe, plan.verification.issues
    audit = plan.verification.colreg
    assert audit is not None and audit.compliant, [f.reason for f in audit.findings]
    assert "the COLREG audit finds the plan compliant" in plan.message
    assert plan.stats["colreg"]["bounds_from_dp"] and plan.stats["colreg"]["lifted_samples"] == 0
    d_min = min(e.min_distance_m for e in audit.encounters)
    assert d_min >= problem.ds_m - DEFAULT_TOLERANCE_M


@pytest.mark.parametrize("name", list(METHODS))
@pytest.mark.parametrize("stem", SCENARIOS)
def test_colreg_plans_are_optimal_safe_compliant_and_keep_ds(stem, name):
    problem = _problem(stem)
    plan = solve_and_verify(problem, METHODS[name].with_options(**COARSE))
    _check_compliant(plan, problem)


@pytest.mark.parametrize("name", list(METHODS))
def test_head_on_turns_to_starboard_and_passes_port_to_port(name):
    problem = _problem("head_on")
    plan = solve_and_verify(problem, METHODS[name].with_options(**COARSE))
    _check_compliant(plan, problem)
    verdict = plan.verification.colreg.encounters[0]
    assert verdict.judged_as.value == "head-on" and verdict.pass_side.value == "port"
    dev = np.degrees(np.asarray(units.wrap_pi(plan.psi_rad - problem.course0_rad)))
    before = plan.t_s <= verdict.t_min_distance_s
    assert dev[before].max() >= 30.0 and dev[before].min() >= -2.0  # a readily apparent starboard turn, no port
    first = int(np.flatnonzero(np.abs(dev) > 2.0)[0])
    assert dev[first] > 0.0


@pytest.mark.parametrize("name", list(METHODS))
def test_robust_zones_are_in_the_nlp(name):
    """colreg+a823: the slot adds the growth term (``Problem.growth``) to the risk scale, so the plan is verified
    safe against the grown zones, compliant, and passes farther than the colreg plan (head_on: the grown Ds circle
    is about 2 x Ds at the closest approach)."""
    problem = _problem("head_on", "colreg+a823")
    assert problem.growth is not None
    plan = solve_and_verify(problem, METHODS[name].with_options(**COARSE))
    _check_compliant(plan, problem)
    plain = solve_and_verify(_problem("head_on"), METHODS[name].with_options(**COARSE))
    assert plan.verification.min_distance_m > plain.verification.min_distance_m + 0.5 * problem.ds_m
    assert plan.robust == "a823"


@pytest.mark.slow
@pytest.mark.parametrize("name", list(METHODS))
def test_default_settings_on_table1(name):
    problem = _problem("table1")
    plan = solve_and_verify(problem, METHODS[name]())
    _check_compliant(plan, problem)
    assert plan.stats["n_intervals"] == 100 and math.isfinite(plan.J_s)


@pytest.mark.parametrize("name", list(METHODS))
def test_a_colreg_problem_without_duties_is_planned_as_before(name):
    from conftest import scenario_dict
    from workbench.scenario import parse_scenario

    problem = compile_problem(parse_scenario(scenario_dict()), "ellipse", policy="colreg")
    paper = compile_problem(parse_scenario(scenario_dict()), "ellipse", policy="paper")
    plan = METHODS[name].with_options(n_intervals=20, jit="off").solve(problem)
    assert plan.status is PlanStatus.OPTIMAL
    assert "no COLREG duty along the DP plan bounds the course" in plan.message
    assert "the COLREG audit finds the plan compliant" in plan.message
    assert plan.J_s == pytest.approx(METHODS[name].with_options(n_intervals=20, jit="off").solve(paper).J_s, abs=1e-6)
