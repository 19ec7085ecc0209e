"""vo: the textbook encounters judged by the verifier and the COLREG audit, the obstacle and half-plane geometry,
the reachable window, the per-decision API with tracked targets, and the control set."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from baseline_encounters import (
    check_crossing_give_way,
    check_crossing_stand_on,
    check_head_on,
    check_overtaking,
    planned,
)

from conftest import ROOT
from methods.vo import VelocityObstacles
from methods.vo.obstacles import closest_approach, starboard_pass
from methods.vo.overshoot import lowest_heading
from workbench import units
from workbench.colav import rollout, rollout_plan
from workbench.problem import compile_problem
from workbench.scenario import load_scenario
from workbench.ships import get_preset
from workbench.testing import check_method
from workbench.tracking.batch import autopilot_for


def test_head_on_turns_to_starboard_and_passes_port_to_port():
    check_head_on(planned("vo", "head_on")[1])


def test_crossing_give_way_passes_astern_without_a_port_turn():
    check_crossing_give_way(planned("vo", "crossing_give_way")[1])


def test_crossing_stand_on_holds_then_acts_late_to_starboard():
    problem, plan = planned("vo", "crossing_stand_on")
    check_crossing_stand_on(plan, problem)


def test_overtaking_keeps_clear():
    check_overtaking(planned("vo", "overtaking")[1])


def _velocity(course_deg: float, speed: float = 10.0) -> np.ndarray:
    c = math.radians(course_deg)
    return np.array([[speed * math.sin(c), speed * math.cos(c)]])


def test_half_plane_forbids_the_starboard_to_starboard_and_the_bow_crossing():
    """Head-on (target dead ahead on the reciprocal course): 20 deg to starboard passes port to port, 20 deg to
    port starboard to starboard. Crossing from starboard (the crossing_give_way geometry): 60 deg to starboard
    passes astern of her, 30 deg to port ahead of her bow."""
    p, vt = np.array([[0.0, 10_000.0]]), np.array([[0.0, -7.7]])
    assert not starboard_pass(p, vt, _velocity(20.0))[0, 0]
    assert starboard_pass(p, vt, _velocity(-20.0))[0, 0]
    p, vt = np.array([[4.5, 6.0]]) * 1852.0, np.array([[-7.7, 0.0]])
    assert not starboard_pass(p, vt, _velocity(60.0))[0, 0]
    assert starboard_pass(p, vt, _velocity(-30.0))[0, 0]


def test_velocity_obstacle_is_the_truncated_collision_cone():
    """A target 10 km ahead, closing at 20 m/s: straight on hits her disc (d_min 0) after 500 s; with a 400 s
    horizon the same velocity is outside the obstacle (d_min = the range left, 2 km); opening, d_min = range."""
    p, vt = np.array([[0.0, 10_000.0]]), np.array([[0.0, -10.0]])
    d, approaching = closest_approach(p, vt, _velocity(0.0), 600.0)
    assert d[0, 0] == pytest.approx(0.0, abs=1e-9) and approaching[0, 0]
    d, _ = closest_approach(p, vt, _velocity(0.0), 400.0)
    assert d[0, 0] == pytest.approx(2_000.0, rel=1e-12)
    d, approaching = closest_approach(p, np.array([[0.0, 20.0]]), _velocity(0.0), 600.0)
    assert d[0, 0] == pytest.approx(10_000.0) and not approaching[0, 0]


def test_candidates_are_what_the_ship_can_turn_through_in_one_interval():
    problem, m = _problem("head_on"), VelocityObstacles()
    heads, speeds = m.candidate_set(problem, problem.x0)
    reach = problem.bounds.yaw_rate_max_rad_s * m.loop.decision_interval_s
    assert np.abs(heads - problem.x0[2]).max() <= reach + 1e-12
    assert np.abs(heads - problem.x0[2]).max() >= reach - units.deg_to_rad(m.candidates.heading_step_deg)
    assert np.all(speeds == problem.speed0_ms)  # course control set: the nominal speed only
    _, speeds = m.candidate_set(_problem("head_on", "course+speed"), problem.x0)
    assert np.unique(speeds).size == m.candidates.speed_levels and speeds.max() <= problem.speed0_ms


def test_the_autopilot_swing_model_matches_a_simulation():
    """The tabulated lowest heading against a direct batched run of the same autopilot from a turning state."""
    from workbench.tracking.batch import Autopilot, simulate_closed_loop

    ship = get_preset("container")
    ap = autopilot_for(ship, 1.0)
    psi, r = 0.2, math.radians(-0.6)
    cmds = 0.2 + np.radians([-40.0, -10.0, 0.0, 7.5, 25.0])
    x0 = np.tile([0.0, 0.0, psi, r, ship.service_speed_ms, 0.0], (cmds.size, 1))
    run = simulate_closed_loop(ship, ap, x0, Autopilot.initial_state(np.full(cmds.size, psi)), cmds, ship.service_rpm,
                               450)
    # grid 5 deg x 0.5 deg/s, bilinear: within 1 deg of the simulation
    assert np.abs(np.degrees(lowest_heading(ship, 1.0, psi, r, cmds) - run.states[:, :, 2].min(axis=0))).max() < 1.0


def _problem(name: str, maneuver: str | None = None):
    return compile_problem(load_scenario(ROOT / "scenarios" / f"{name}.toml"), "ellipse", maneuver=maneuver)


def test_decide_is_what_solve_rolls_out():
    problem, m = _problem("crossing_give_way"), VelocityObstacles()
    run = rollout(problem, m.decide, decision_interval_s=m.loop.decision_interval_s,
                  autopilot=autopilot_for(problem.ship, m.loop.autopilot_dt_s))
    plan = m.solve(problem)
    again = rollout_plan(problem, m.name, run, 0.0)
    assert np.array_equal(again.x_m, plan.x_m) and again.iterations == plan.iterations


def test_decide_reads_tracked_targets_through_their_positions():
    """decide reads the targets only from the problem it is given, as a closed loop gives its tracks: the same
    motion (positions rebuilt from the time of the decision) gives the same decision, other positions another."""
    problem, m = _problem("table1"), VelocityObstacles()
    t = 300.0
    x = np.array(problem.x0, dtype=float)
    x[1], x[5] = problem.speed0_ms * t, t
    tracks = tuple(replace(tg, x0_m=tg.position(t)[0] - tg.vx_ms * t + 0.0, y0_m=tg.position(t)[1] - tg.vy_ms * t)
                   for tg in problem.targets)
    a = m.decide(problem, x, t)
    b = m.decide(replace(problem, targets=tracks), x, t)
    assert a.behaviour == b.behaviour and a.course_rad == pytest.approx(b.course_rad, abs=1e-12)
    moved = tuple(replace(tg, x0_m=tg.x0_m + 3000.0) for tg in problem.targets)  # the decision does read them
    elsewhere = m.decide(replace(problem, targets=moved), x, t)
    assert elsewhere.table["in_obstacle"].tolist() != a.table["in_obstacle"].tolist()


def test_course_plus_speed_stays_in_the_control_set():
    problem, plan = planned("vo", "table1", maneuver="course+speed")
    lo, hi = problem.rpm_range
    assert lo - 1e-9 <= plan.rpm.min() < hi and plan.rpm.max() <= hi + 1e-9  # she does slow down, within the set


@pytest.mark.slow  # kept out of the default run (under 10 min on 2 cores, README); run with -m slow
def test_passes_check_method_in_circle_shapes():
    """tests/test_method_contract.py runs every planner with ellipse zones; this adds the circle shape."""
    assert len(check_method(VelocityObstacles, shapes=("circle",))) == len(list((ROOT / "scenarios").glob("*.toml")))


def test_under_the_colreg_policy_the_audit_has_the_last_word():
    """A rollout that breaks a rule is INFEASIBLE under the colreg policy, naming the rule (as the DP's and the CasADi
    methods' plans are), and FEASIBLE under the paper's; a compliant one stays FEASIBLE. imazu01 (head-on): vo alters
    28.4 deg, short of rule 8's 30 deg; Table 1: compliant."""
    sc = load_scenario(ROOT / "scenarios" / "imazu" / "imazu01.toml")
    m = VelocityObstacles()
    paper = m.solve(compile_problem(sc, "ellipse", policy="paper"))
    colreg = m.solve(compile_problem(sc, "ellipse", policy="colreg"))
    assert paper.status.value == "feasible"
    assert colreg.status.value == "infeasible"
    assert "infeasible under the rules: rule 8, target 1" in colreg.message
    assert np.array_equal(paper.x_m, colreg.x_m)  # the same rollout: only the verdict differs
    table1 = m.solve(compile_problem(load_scenario(ROOT / "scenarios" / "table1.toml"), "ellipse", policy="colreg"))
    assert table1.status.value == "feasible" and "the COLREG audit finds the plan compliant" in table1.message
