"""The grid dynamic-programming planner ``dp``: contract, straight line, head-on, infeasible encounters."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import scenario_dict
from methods.dp import DynamicProgramming
from workbench.options import describe
from workbench.pipeline import solve_and_verify
from workbench.plan import PlanStatus
from workbench.problem import compile_problem
from workbench.registry import get_method
from workbench.scenario import parse_scenario


def test_registered_with_documented_options():
    """Every option is in a group, has a description and a CLI-settable scalar default; the kernel is not one."""
    method = get_method("dp")
    assert isinstance(method, DynamicProgramming)
    infos = describe(DynamicProgramming)
    assert {i.group for i in infos} == {"lattice", "moves", "zones", "repair"}
    for i in infos:
        assert i.doc and type(i.default).__name__ in ("int", "float", "str", "bool"), i.path
    assert "kernel" not in {i.name for i in infos}
    assert get_method("dp", **{"lattice.mesh_nm": 2.0}) == get_method("dp", mesh_nm="2") != method


@pytest.mark.parametrize("bad", [{"mesh_nm": 0.0}, {"sample_dt_s": 20.0}, {"speed_levels": 0}, {"max_span": 0}])
def test_invalid_options_are_refused(bad):
    with pytest.raises(ValueError):
        DynamicProgramming.with_options(**bad)


def test_no_targets_gives_the_straight_line(make_problem):
    """d = 0 and t = horizon / V0. Tolerances: 1e-6 m and 1e-6 s. The straight moves are tabulated
    by the model with zero yaw rate and steady rpm, where RK4 is exact up to rounding (1e-9 of
    16 nm and 2880 s); any other path is at least one 5-deg heading step longer (seconds)."""
    problem = make_problem()
    plan = solve_and_verify(problem, DynamicProgramming())
    assert plan.status is PlanStatus.OPTIMAL
    assert plan.deviation_m == pytest.approx(0.0, abs=1e-6)
    assert plan.t_opt_s == pytest.approx(problem.horizon_m / problem.speed0_ms, abs=1e-6)
    assert np.abs(plan.psi_rad - problem.course0_rad).max() < 1e-12
    assert plan.verification.ok


def test_no_targets_on_another_course(make_problem):
    """The lattice is laid along the initial course line, whatever it is (here 123 deg)."""
    problem = make_problem(own_ship={"preset": "bulk_carrier", "course_deg": 123.0, "speed_kn": 14.0})
    plan = solve_and_verify(problem, DynamicProgramming())
    assert plan.deviation_m == pytest.approx(0.0, abs=1e-6)
    assert plan.t_opt_s == pytest.approx(problem.horizon_m / problem.speed0_ms, abs=1e-6)
    assert plan.verification.ok


def _head_on(shape):
    doc = scenario_dict([{"id": 7, "bearing_deg": 0.0, "distance_nm": 8.0, "course_deg": 180.0, "speed_kn": 16.0}])
    return compile_problem(parse_scenario(doc), shape, policy="paper")


@pytest.mark.parametrize("shape", ["circle", "ellipse"])
def test_head_on_target_is_passed_to_starboard(shape):
    """Dead ahead on the reciprocal course: the own ship alters to starboard and passes port to port
    (the target stays on her port side at the closest approach), and the verifier calls it safe."""
    problem = _head_on(shape)
    plan = solve_and_verify(problem, DynamicProgramming())
    assert plan.status is PlanStatus.OPTIMAL
    assert plan.verification.safe and plan.verification.ok
    tg = problem.targets[0]
    tx, ty = tg.position(plan.t_s)
    k = int(np.argmin(np.hypot(plan.x_m - tx, plan.y_m - ty)))
    own_cross = problem.cross_track(plan.x_m[k], plan.y_m[k])
    target_cross = problem.cross_track(tx[k], ty[k])
    # she is to our port at the closest point, by more than her zone's smallest half-width (160 m)
    assert own_cross > target_cross + 100.0
    assert problem.cross_track(plan.x_m, plan.y_m).min() > -1e-6  # never to port of the course line


def _blocked(**over):
    """A stationary target on the course line whose zone fills a 1-nm band: no safe path exists."""
    doc = scenario_dict([{"id": 3, "bearing_deg": 0.0, "distance_nm": 5.0, "course_deg": 0.0, "speed_kn": 0.0}],
                        conditions={"visibility": "good", "safe_distance_nm": 2.0}, **over)
    return compile_problem(parse_scenario(doc), "circle", policy="paper")


def test_no_safe_path_is_infeasible_and_flagged():
    problem = _blocked()
    plan = solve_and_verify(problem, DynamicProgramming.with_options(band_nm=1.0))
    assert plan.status is PlanStatus.INFEASIBLE
    assert "penalised" in plan.message
    assert plan.verification.reaches_stage_line  # the least-penalty path is shown, through the zone
    assert not plan.verification.safe and plan.verification.violated_ids == [3]


def test_strict_mode_forbids_zone_moves():
    problem = _blocked()
    plan = solve_and_verify(problem, DynamicProgramming.with_options(band_nm=1.0, strict=True))
    assert plan.status is PlanStatus.INFEASIBLE and "strict" in plan.message
    assert not plan.verification.reaches_stage_line and not plan.verification.ok
    assert plan.verification.safe  # what it does plan stays clear: it stops before the zone


def test_plan_follows_the_model_and_records_its_grid(table1_problem):
    plan = solve_and_verify(table1_problem, DynamicProgramming())
    v = plan.verification
    assert plan.status is PlanStatus.OPTIMAL and v.ok
    assert v.max_defect_m < 1e-3  # samples re-integrated with their controls (limit 5 m)
    assert np.diff(plan.t_s).max() <= 5.0 + 1e-9
    s = plan.stats
    for key in ("stages", "lateral_nodes", "headings", "moves", "edges", "move_target_checks",
                "margin_evaluations", "risk_evaluations", "passes", "repairs"):
        assert key in s
    assert s["stages"] == 16 and s["move_target_checks"] > 0
    assert plan.J_s == pytest.approx(s["J_dp_s"], abs=1e-6)  # the stitched plan is the DP's path


def test_branch_and_bound_finds_the_unbounded_optimum(table1_problem):
    """The bounded passes drop states that cannot beat the bound; the answer is the one pass without a
    bound gives (same J to 1e-9 s, same path), for far less checking."""
    from methods.dp.checks import CheckCache
    from methods.dp.recursion import final_state, forward, traceback

    method = DynamicProgramming()
    grid, table, lay = method.build_lattice(table1_problem)
    checker = method.checker(table1_problem)
    totals = {"move_target_checks": 0, "margin_evaluations": 0, "state_target_pairs": 0}
    fw_b, st_b, s_b, j_b, _ = method.search(table1_problem, grid, table, lay, checker, {}, totals, CheckCache())
    full = forward(grid, table, lay, checker, method.zones.penalty_s, speed0_ms=table1_problem.speed0_ms)
    st_f, s_f, j_f = final_state(full, grid, table1_problem.speed0_ms)
    assert j_b == pytest.approx(j_f, abs=1e-9)
    assert [s.q for s in traceback(fw_b, grid, table, lay, st_b, s_b)] == \
        [s.q for s in traceback(full, grid, table, lay, st_f, s_f)]
    assert totals["move_target_checks"] < 0.2 * full.stats["move_target_checks"]


def test_a_move_that_fails_the_final_recheck_is_replaced(table1_problem, monkeypatch):
    """The repair loop: when the fine re-check reports a clip during one move, that move is penalised
    and the search repeated; the new path avoids it and costs at least as much."""
    import methods.dp.planner as planner

    first = DynamicProgramming().solve(table1_problem)
    t_clip = 0.5 * (first.t_s[0] + first.t_opt_s)  # somewhere mid-route
    calls = []
    real = planner.fine_violations

    def fake(checker, states, spacing):
        calls.append(1)
        if len(calls) == 1:
            return np.array([t_clip]), np.array([0])
        return real(checker, states, spacing)

    monkeypatch.setattr(planner, "fine_violations", fake)
    second = DynamicProgramming().solve(table1_problem)
    assert second.stats["repairs"] == 1 and len(calls) == 2
    assert second.status is PlanStatus.OPTIMAL
    assert second.J_s >= first.J_s - 1e-9
    k = int(np.searchsorted(first.t_s, t_clip))
    assert not np.allclose(second.x_m[: k + 1], first.x_m[: k + 1], atol=1.0)  # the path changed by then


def test_batched_fine_recheck_equals_the_per_target_recheck(table1_problem):
    """``fine_violations`` fills the near intervals of every target and checks all their points in one call:
    the same clipped times and targets as filling and checking target by target (``fine_points``,
    ``ZoneChecker.inside``), here with clearances large enough for the chosen path to clip zones."""
    from methods.dp.trajectory import fine_points, fine_violations
    from methods.dp.zones import ZoneChecker

    states = DynamicProgramming().solve(table1_problem).states
    for clearance in (6.0, 300.0):
        checker = ZoneChecker(table1_problem, clearance)
        t = states[:, 5]
        want = []
        for j in range(checker.n_targets):
            d = checker.distance(j, t, states[:, 0], states[:, 1])
            rel = (np.maximum(states[:-1, 4], states[1:, 4]) + checker.speed[j]) * np.diff(t)
            near = np.flatnonzero(0.5 * (d[:-1] + d[1:] - rel) < checker.reach_m[j])
            if near.size:
                pts = fine_points(states, 2.0 / float(states[:, 4].max() + checker.speed[j]), near)
                hit = checker.inside(j, pts[:, 5], pts[:, 0], pts[:, 1], pts[:, 2], pts[:, 4])
                want += [(float(tt), j) for tt in pts[hit, 5]]
        times, targets = fine_violations(checker, states, 2.0)
        assert sorted(zip(times.tolist(), targets.tolist(), strict=True)) == sorted(want)
        assert (len(want) > 0) == (clearance > 100.0)


def test_subgroup_boxes_contain_their_moves(table1_problem):
    """The checks' first screen uses one reach box per (speed, heading) and subgroup of moves: each box holds
    all samples of its moves, their longest duration, and the subgroups partition the moves of the origin."""
    from workbench.problem import compile_problem

    problem = compile_problem(table1_problem.scenario, table1_problem.shape, maneuver="course+speed", policy="paper")
    _, table, lay = DynamicProgramming().build_lattice(problem)
    from methods.dp.layout import SUBS

    assert np.array_equal(np.sort(lay.sub_moves), np.arange(table.n_moves))
    for sid in range(lay.n_groups * SUBS):
        for q in lay.sub_moves[lay.sub_start[sid]:lay.sub_start[sid + 1]]:
            assert table.k_from[q] * (lay.n_groups // (table.k_from.max() + 1)) + table.m_from[q] == sid // SUBS
            sl = slice(table.start[q], table.start[q + 1])
            box = lay.sub_box[sid]
            assert table.along_m[sl].max() <= box[0] and table.duration_s[q] <= box[3]
            assert box[1] <= table.cross_m[sl].min() and table.cross_m[sl].max() <= box[2]


def _many34():
    from conftest import ROOT
    from workbench.scenario import load_scenario

    return compile_problem(load_scenario(ROOT / "scenarios" / "many34_ds03.toml"), "ellipse", policy="paper")


@pytest.mark.parametrize("case", ["table1", "table1_strict", "many34", "blocked"])
def test_all_targets_at_once_equals_one_target_at_a_time(case, table1_problem, make_problem, monkeypatch):
    """On the numpy path a stage's checks run over all targets at once (small stages) or target by target (large
    stages, ``checks.BATCH_PAIRS``); forced either way, the recursion penalises the same moves: the same J (to
    1e-9 s), path and status, including where penalties decide. The compiled kernel checks every stage at once
    (the limit does not apply to it) and gives the numpy paths' plan."""
    import methods.dp.checks as checks
    from methods.dp.kernel import available as kernel_available

    if case == "blocked":
        problem = make_problem([{"id": 3, "bearing_deg": 0.0, "distance_nm": 5.0, "course_deg": 0.0,
                                 "speed_kn": 0.0}], conditions={"visibility": "good", "safe_distance_nm": 2.0})
    else:
        problem = _many34() if case == "many34" else table1_problem
    opts = {"many34": dict(mesh_nm=2.0), "blocked": dict(mesh_nm=2.0, heading_step_deg=10.0, band_nm=2.0)}
    method = DynamicProgramming.with_options(strict=case == "table1_strict", **opts.get(case, {}))
    plans = []
    for limit in (10**9, 0):
        monkeypatch.setattr(checks, "BATCH_PAIRS", limit)
        plans.append(method.using_kernel("numpy").solve(problem))
    batched, single = plans
    if kernel_available():  # limit 0: every stage is "large", which the kernel still checks at once
        compiled = method.using_kernel("numba").solve(problem)
        assert compiled.stats["J_dp_s"] == pytest.approx(single.stats["J_dp_s"], abs=1e-9)
        assert compiled.status is single.status
        np.testing.assert_array_equal(compiled.x_m, single.x_m)
    assert batched.stats["move_target_checks"] > 0
    assert batched.stats["J_dp_s"] == pytest.approx(single.stats["J_dp_s"], abs=1e-9)
    assert batched.status is single.status
    np.testing.assert_array_equal(batched.x_m, single.x_m)
    np.testing.assert_array_equal(batched.t_s, single.t_s)
    if case == "blocked":
        assert batched.stats["penalised_moves_on_path"] >= 1
