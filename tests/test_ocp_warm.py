"""Warm re-plans of the CasADi methods (methods/ocp/warm.py): the shifted course bounds of the colreg policy.

Tolerances: a warm re-solve of the same problem from its own solution stops where the first solve stopped, within
IPOPT's tolerance (tol 1e-7 on the scaled NLP, objective in ks: well under 0.01 s of J; we ask 0.05 s, the
tolerance of the other cross-solve checks in tests/test_ocp_methods.py).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conftest import ROOT
from methods.ocp import transcription
from methods.ocp.planner import Collocation, duty_key
from methods.ocp.warm import shift_course_bounds
from workbench.colreg.planning import CourseBounds
from workbench.plan import PlanStatus
from workbench.problem import compile_problem
from workbench.scenario import load_scenario


@pytest.fixture(scope="module")
def head_on():
    """head_on under the colreg policy: one head-on duty (starboard alteration held until past)."""
    return compile_problem(load_scenario(ROOT / "scenarios" / "head_on.toml"), "ellipse", policy="colreg")


@pytest.fixture(scope="module")
def first_solve(head_on):
    method = Collocation.with_options(n_intervals=40)
    plan, details = method.solve_with_details(head_on)
    assert plan.status is PlanStatus.OPTIMAL and plan.stats["colreg"]["bounds_source"] == "DP plan"
    return method, plan, details


def test_course_bounds_shifted_keep_the_sample_in_force_at_the_new_start():
    lo = np.array([-np.inf, 0.5, 0.5, -0.03])
    cb = CourseBounds(np.array([0.0, 60.0, 120.0, 180.0]), lo, np.full(4, np.inf), np.array([1, 0, 0, 1], bool),
                      np.full(4, -0.03), np.full(4, np.inf))
    s = shift_course_bounds(cb, 90.0)
    np.testing.assert_array_equal(s.t_s, [0.0, 30.0, 90.0])  # the sample at 60 s is in force at 90 s: now at 0
    np.testing.assert_array_equal(s.dev_lo_rad, lo[1:])
    np.testing.assert_array_equal(s.hold_speed, [False, False, True])
    np.testing.assert_array_equal(shift_course_bounds(cb, 0.0).t_s, cb.t_s)
    assert shift_course_bounds(cb, 180.0) is None  # nothing left ahead


def test_a_warm_replan_with_the_same_duties_keeps_the_previous_solves_bounds(head_on, first_solve):
    method, plan, details = first_solve
    assert details.duties == duty_key(head_on) and details.duties  # the head-on duty
    warm = method.warm_start(details, 0.0)
    assert warm.course_bounds is not None and warm.duties == details.duties
    again, _ = method.solve_with_details(head_on, warm=warm)
    info = again.stats["colreg"]
    assert again.status is PlanStatus.OPTIMAL and info["bounds_source"] == "previous solve"
    assert info["dp_status"] == "not solved"  # no DP plan made for the re-plan
    assert again.stats["init"] == "warm" and again.stats["rounds"][0]["warm"]
    assert again.iterations <= 5  # from its own solution (measured 2; 11 and 1.0 s worse before the rescaling)
    assert again.J_s == pytest.approx(plan.J_s, abs=0.05)
    assert again.stats["colreg"]["compliant"]


def test_a_warm_replan_with_other_duties_takes_the_dp_plans_bounds(head_on, first_solve):
    method, _, details = first_solve
    warm = dataclasses.replace(method.warm_start(details, 0.0), duties=())  # made for a problem without duties
    again, _ = method.solve_with_details(head_on, warm=warm)
    assert again.stats["colreg"]["bounds_source"] == "DP plan" and again.status is PlanStatus.OPTIMAL


def test_a_warm_start_that_fails_is_not_retried_with_the_fallback_settings(head_on, first_solve, monkeypatch):
    # the closed loop starts such a re-plan again from the method's own guess (workbench.sim.replan): the fallback
    # solver from the same warm point would only double a failure's latency (measured on Table 1's loop: 2-10 s)
    method, _, details = first_solve
    tr = details.transcription
    # the first solve of a warm start is the re-plan variant (transcription.REPLAN: the warm settings, at most 60
    # iterations); here with no iterations at all
    monkeypatch.setitem(transcription.SOLVER_VARIANTS, "replan", {**transcription.REPLAN, "max_iter": 0})
    monkeypatch.setitem(tr.info, "replan_solver", None)  # built again with the limit, forgotten after the test
    warm = method.warm_start(details, 120.0)
    again, _ = method.solve_with_details(head_on, warm=warm)
    assert [r["fallback"] for r in again.stats["rounds"]] == [False]
    assert again.stats["rounds"][0]["return_status"] == "Maximum_Iterations_Exceeded"
    assert again.status is not PlanStatus.OPTIMAL and again.stats["fallbacks"] == 0


def test_no_refill_or_repair_round_starts_after_ipopts_wall_time_limit(monkeypatch):
    # the closed loop sets ipopt.max_wall_time to its re-plan budget (workbench.sim.cli.method_options): IPOPT stops
    # each call there, and the solve loop starts no further round once the limit is behind it
    from methods.ocp import planner

    problem = compile_problem(load_scenario(ROOT / "scenarios" / "imazu" / "imazu12.toml"), "ellipse", policy="colreg")
    free = Collocation.with_options(n_intervals=40).solve(problem)
    assert len(free.stats["rounds"]) >= 2  # a refill or a repair after the first solve (measured 2 rounds)
    limited = Collocation.with_options(n_intervals=40, **{"ipopt.max_wall_time": 600.0})
    within = limited.solve(problem)  # well within the limit: the same solves, iteration for iteration
    assert [r["iterations"] for r in within.stats["rounds"]] == [r["iterations"] for r in free.stats["rounds"]]
    assert within.J_s == free.J_s
    seen = []
    monkeypatch.setattr(planner, "past", lambda deadline: seen.append(deadline) or deadline is not None)
    plan = limited.solve(problem)
    assert len(plan.stats["rounds"]) == 1 and plan.stats["refills"] == plan.stats["repairs"] == 0
    assert seen and all(d is not None for d in seen)
    assert plan.status in (PlanStatus.OPTIMAL, PlanStatus.INFEASIBLE)  # unrepaired: the verifier decides
