"""The CasADi methods ``collocation`` and ``shooting``: rockit-style cross-method checks, statuses, reuse.

Tolerances (stated where used):

- No targets, rpm held: the straight run at V0 is optimal, t_f = horizon / V0 exactly; both
  transcriptions integrate a constant-speed straight line exactly, so 1e-3 s. With rpm free the
  optimum is full rpm from the start: V(t) = Vm + (V0 - Vm) exp(-t / T2), t_f from the distance
  equation; the held-control discretisation of the first interval costs at most a few 1e-3 s (we
  ask 0.05 s).
- Collocation against DP (same control set: rpm held, DP's default "course" manoeuvres): the DP
  plan is a point of the collocation NLP except for the NLP's extra conservatism, the back-off b
  (5 m) and the hexagon's smoothing growth (< 3.5 delta = 14 m), which can cost at most the time
  to sail that much farther: eps_s = (b + 3.5 delta) / V0 = 1.8 s, i.e. eps = 6e-4 of J. The DP's
  own grid (1 nm stages, 5 deg headings) leaves it 2-7 s above the collocation optimum (measured).
- Collocation against shooting: the two discretise the same piecewise-constant controls; each
  differs from the exact model trajectory by its re-simulation error e (stats), so their J may
  differ by the time to sail e_c + e_s at V0, plus 0.05 s of IPOPT tolerance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import ROOT
from methods.ocp import transcription
from methods.ocp.guess import plan_sides
from methods.ocp.planner import Collocation, Shooting
from methods.ocp.status import IPOPT_STATUS, plan_status
from workbench.pipeline import solve_and_verify
from workbench.plan import PlanStatus
from workbench.problem import compile_problem
from workbench.registry import available_methods, get_method
from workbench.scenario import load_scenario

METHODS = ["collocation", "shooting"]


def _problem(stem, shape="ellipse"):
    return compile_problem(load_scenario(ROOT / "scenarios" / f"{stem}.toml"), shape, policy="paper")


def test_methods_are_registered():
    assert {"collocation", "shooting"} <= set(available_methods())


@pytest.mark.parametrize("bad", [dict(init="cold"), dict(n_intervals=1), dict(jit="maybe"),
                                 dict(sample_dt_s=12.0), dict(backoff_m=-1.0), dict(slots=0)])
def test_invalid_options_are_refused(bad):
    with pytest.raises(ValueError):
        Collocation.with_options(**bad)
    with pytest.raises(ValueError):
        Collocation.with_options(scheme="chebyshev")
    with pytest.raises(ValueError):
        Shooting.with_options(rk4_steps=0)


def test_ipopt_statuses_map_onto_plan_statuses():
    assert plan_status("Solve_Succeeded") is PlanStatus.OPTIMAL
    assert plan_status("Solved_To_Acceptable_Level") is PlanStatus.FEASIBLE
    assert plan_status("Infeasible_Problem_Detected") is PlanStatus.INFEASIBLE
    for other in ("Maximum_Iterations_Exceeded", "Restoration_Failed", "Invalid_Number_Detected", "Exception"):
        assert plan_status(other) is PlanStatus.FAILED
    assert set(IPOPT_STATUS.values()) <= set(PlanStatus)


@pytest.mark.parametrize("name", METHODS)
def test_no_targets_gives_the_straight_line(name, make_problem):
    """With no target the optimum is the straight line at the initial speed, whatever the control set: "course"
    holds the rpm, and "course+speed" may only slow down, which costs time."""
    problem = make_problem(targets=())
    hold = solve_and_verify(problem, get_method(name, init="straight"))
    assert hold.status is PlanStatus.OPTIMAL and hold.verification.ok
    assert hold.t_opt_s == pytest.approx(problem.horizon_m / problem.speed0_ms, abs=1e-3)
    assert hold.deviation_m < 0.01 and np.abs(hold.rudder_rad).max() < 1e-6 and np.abs(hold.x_m).max() < 0.01
    both = compile_problem(problem.scenario, problem.shape, maneuver="course+speed", policy="paper")
    free = solve_and_verify(both, get_method(name, init="straight"))
    assert free.status is PlanStatus.OPTIMAL and free.verification.ok
    # an interior-point solve ends inside its bounds by up to its complementarity tolerance: at tol 1e-7 the
    # rpm stays up to 0.001 rpm (1e-5 relative) under its upper limit, the initial rpm, which costs at most 5 ms
    assert free.rpm.min() == pytest.approx(problem.u0[1], rel=1e-5) and free.rpm.max() <= problem.u0[1] * (1 + 1e-9)
    assert free.t_opt_s == pytest.approx(hold.t_opt_s, abs=5e-3)
    assert free.deviation_m < 0.01


def _cross_check(stem, shape):
    problem = _problem(stem, shape)
    dp = solve_and_verify(problem, get_method("dp"))
    coll = solve_and_verify(problem, get_method("collocation"))
    shoot = solve_and_verify(problem, get_method("shooting"))
    for plan in (dp, coll, shoot):
        assert plan.verification.ok, (plan.method, plan.verification.issues)
    assert coll.status is PlanStatus.OPTIMAL and shoot.status is PlanStatus.OPTIMAL
    # the DP start fixes the side on which each target is passed (docs/ocp.md), so all three pass every target
    # on the same side; a different side would be a different local optimum and fails the test
    sides = [plan_sides(problem, p).tolist() for p in (dp, coll, shoot)]
    assert sides[0] == sides[1] == sides[2], sides
    zones = Collocation().zones
    eps_s = (zones.backoff_m + 3.5 * zones.corner_smoothing_m) / problem.speed0_ms
    assert coll.J_s <= dp.J_s + eps_s
    tol = (coll.stats["resim_max_position_error_m"] + shoot.stats["resim_max_position_error_m"]) \
        / problem.speed0_ms + 0.05
    assert coll.J_s == pytest.approx(shoot.J_s, abs=tol)
    return dp, coll, shoot


@pytest.mark.parametrize("stem,shape", [("head_on", "ellipse"), ("crossing_give_way", "hexagon"),
                                        ("table1", "ellipse")])
def test_cross_method_agreement(stem, shape):
    _cross_check(stem, shape)


@pytest.mark.slow
@pytest.mark.parametrize("stem", ["crossing_stand_on", "overtaking", "table1_restricted", "many34_ds03"])
@pytest.mark.parametrize("shape", ["circle", "parabola"])
def test_cross_method_agreement_everywhere(stem, shape):
    _cross_check(stem, shape)


def test_built_solver_is_reused_across_solves_and_scenarios():
    method = Collocation.with_options(init="straight", n_intervals=40)
    first = method.solve(_problem("table1"))
    again = method.solve(_problem("table1"))
    other = method.solve(_problem("table1_restricted", "circle"))  # 6 targets too: the same NLP structure
    assert again.build_time_s == 0.0 and not again.stats["solver_built"]
    assert other.build_time_s == 0.0 and not other.stats["solver_built"]
    assert again.J_s == pytest.approx(first.J_s, abs=1e-9)  # deterministic
    assert first.iterations == again.iterations and first.iterations > 0
    assert first.solve_time_s > 0 and first.stats["ipopt_time_s"] == pytest.approx(first.solve_time_s)


@pytest.mark.parametrize("name", METHODS)
def test_plan_follows_the_model_and_reports_its_figures(name):
    problem = _problem("table1")
    plan = solve_and_verify(problem, get_method(name))
    assert plan.status is PlanStatus.OPTIMAL and plan.verification.ok
    assert np.diff(plan.t_s).max() <= 10.0 + 1e-9
    assert plan.verification.max_defect_m < 0.1  # re-simulated with the held controls
    s = plan.stats
    assert s["resim_max_position_error_m"] < 1.0  # NLP states against the re-simulation (measured 0.16 m)
    assert plan.t_opt_s == pytest.approx(s["nlp_t_f_s"], abs=0.2)
    assert math.isfinite(s["hamiltonian_spread"]) and len(s["hamiltonian_series"]["H"]) > 0
    assert s["init"] == "dp" and s["ipopt_return_status"] == "Solve_Succeeded"
    assert plan.iterations == sum(r["iterations"] for r in s["rounds"])


def test_dp_start_needs_fewer_iterations_than_the_cold_start():
    problem = _problem("head_on")
    cold = Collocation(init="straight").solve(problem)
    warm = Collocation(init="dp").solve(problem)
    assert cold.status is PlanStatus.OPTIMAL and warm.status is PlanStatus.OPTIMAL
    assert warm.iterations < cold.iterations  # measured 27 against 164
    assert warm.J_s == pytest.approx(cold.J_s, abs=0.05)


@pytest.fixture
def fresh_solvers():
    """No cached solver before or after the test (it changes how solvers are built)."""
    transcription.clear_cache()
    yield
    transcription.clear_cache()


def test_a_failed_first_solve_is_retried_from_the_guess_with_the_fallback_settings(make_problem, monkeypatch,
                                                                                   fresh_solvers):
    # the first solve stops at its 3-iteration limit; the fallback solver (given room here: its own
    # iteration limit) starts again from the same guess, and the plan shows both rounds
    monkeypatch.setitem(transcription.SOLVER_VARIANTS, "fallback", {**transcription.FALLBACK, "max_iter": 200})
    problem = make_problem(targets=(), planning={"horizon_nm": 16.0, "maneuver": "course+speed"})
    plan = solve_and_verify(problem, get_method("collocation", init="straight", n_intervals=20, jit="off",
                                                **{"ipopt.max_iter": 3}))
    first, second = plan.stats["rounds"]
    assert first["return_status"] == "Maximum_Iterations_Exceeded" and not first["fallback"]
    assert second["fallback"] and not second["warm"] and second["return_status"] == "Solve_Succeeded"
    assert plan.stats["fallbacks"] == 1 and plan.iterations == 3 + second["iterations"]
    assert plan.status is PlanStatus.OPTIMAL and plan.verification.ok
    assert plan.t_opt_s == pytest.approx(problem.horizon_m / problem.speed0_ms, abs=5e-3)  # see the no-target test


def test_final_course_option_ends_on_the_initial_course():
    problem = _problem("crossing_give_way", "ellipse")
    plan = solve_and_verify(problem, get_method("collocation", final_course=True))
    assert plan.status is PlanStatus.OPTIMAL and plan.verification.ok
    assert plan.psi_rad[-1] == pytest.approx(problem.course0_rad, abs=1e-3)


def test_iteration_limit_is_failed_with_the_violations_named():
    problem = _problem("table1")
    plan = solve_and_verify(problem, get_method("collocation", init="straight", **{"ipopt.max_iter": 3}))
    assert plan.status is PlanStatus.FAILED
    assert "Maximum_Iterations_Exceeded" in plan.message and "violated" in plan.message
    assert plan.n_samples > 0  # the last iterate is shown...
    assert plan.verification is not None  # ...and only the verifier says whether it is safe
    assert "violations" in plan.stats


@pytest.mark.slow
def test_unavoidable_target_is_infeasible(make_problem):
    problem = make_problem(targets=[{"id": 1, "bearing_deg": 0.0, "distance_nm": 0.8, "course_deg": 0.0,
                                     "speed_kn": 0.0}], shape="circle")
    plan = solve_and_verify(problem, get_method("shooting", init="straight"))
    assert plan.status in (PlanStatus.INFEASIBLE, PlanStatus.FAILED)
    assert "violated" in plan.message and not plan.verification.ok


def test_collocation_slots_only_near_targets_and_keeps_the_plan(table1):
    """Decision 43: collocation's default slot distance (2,000 m; shooting keeps 3,000 m) fills fewer slots on Table
    1 under colreg than 3,000 m and gives the same plan. Tolerance 0.05 s on J: over the 68 bundled collocation cases
    the two distances' plans differed by at most 0.004 s (IPOPT tol 1e-7 on the scaled NLP), with room for another
    machine's rounding."""
    from workbench.problem import compile_problem

    assert get_method("collocation").zones.near_m == 2000.0
    assert get_method("shooting").zones.near_m == 3000.0
    problem = compile_problem(table1, "ellipse", policy="colreg")
    near, far = (get_method("collocation", **({} if d is None else {"zones.near_m": d})).solve(problem)
                 for d in (None, 3000.0))
    for plan in (near, far):
        assert plan.status is PlanStatus.OPTIMAL, plan.message
    assert near.J_s == pytest.approx(far.J_s, abs=0.05)
    used = [plan.stats["rounds"][0]["slots_used"] for plan in (near, far)]
    assert used[0] < used[1], used
