"""The textbook encounters, planned by a reactive baseline (sbmpc, vo) and judged by the pipeline's verifier and
COLREG audit: the checks tests/test_sbmpc.py and tests/test_vo.py share.

Each check asserts the qualitative behaviour the rules ask for and that the audit has no finding under the
rule of that encounter. Accepted findings, and why: rule 8(b) "action not readily apparent" only. Both
baselines alter by as much as clears their safety distance and no more (SB-MPC by the least offset of its
set, VO by the edge of the cone); the audit's "readily apparent" is a course change of at least 30 deg
(``ColregParams.apparent_course_deg``), which neither method has as a goal. No other finding is accepted:
not rule 8's timing (late action), not a passage inside Ds.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from conftest import ROOT
from workbench import units
from workbench.colreg import ColregParams, Encounter, PassSide
from workbench.colreg.geometry import cpa_tcpa
from workbench.pipeline import solve_and_verify
from workbench.plan import PlanStatus
from workbench.problem import compile_problem
from workbench.registry import get_method
from workbench.scenario import load_scenario

ACCEPTED = ("action not readily apparent",)
"""The reasons of rule-8 findings the textbook checks accept (see the module docstring)."""
PARAMS = ColregParams()


@cache
def planned(method: str, scenario: str, shape: str = "ellipse", maneuver: str | None = None):
    """(problem, verified plan) of ``method`` on ``scenarios/<scenario>.toml`` (cached for the session)."""
    problem = compile_problem(load_scenario(ROOT / "scenarios" / f"{scenario}.toml"), shape, maneuver=maneuver)
    return problem, solve_and_verify(problem, get_method(method))


def _verdict(plan, encounter: Encounter):
    v = plan.verification
    audit = v.colreg
    (e,) = audit.encounters
    assert e.judged_as is encounter
    other = [f for f in e.findings if not (f.rule == "8" and f.reason.startswith(ACCEPTED))]
    assert not other, [(f.rule, f.reason) for f in other]
    # under the colreg policy an accepted finding still makes the plan INFEASIBLE under the rules (the audit has the
    # last word, workbench.colav.rollout_plan); everything else holds
    if e.findings:
        assert plan.status is PlanStatus.INFEASIBLE and "infeasible under the rules: rule 8" in plan.message
    else:
        assert plan.status is PlanStatus.FEASIBLE, plan.message
    assert v.safe and v.feasible and v.reaches_stage_line and v.sampling_ok, v.summary_lines()
    assert not e.closer_than_ds
    return e


def _deviation_deg(plan, until_s: float):
    """Heading minus initial heading (deg, + to starboard) of the samples up to ``until_s``."""
    keep = plan.t_s <= until_s
    return np.degrees(units.wrap_pi(plan.psi_rad[keep] - plan.psi_rad[0]))


def check_head_on(plan) -> None:
    """Rule 14: a starboard turn, no heading to port before the closest approach, a port-to-port pass."""
    e = _verdict(plan, Encounter.HEAD_ON)
    dev = _deviation_deg(plan, e.t_min_distance_s)
    assert dev.max() >= 10.0 and dev.min() >= -PARAMS.course_deadband_deg
    assert e.pass_side is PassSide.PORT


def check_crossing_give_way(plan) -> None:
    """Rules 15-16: a starboard turn, none to port, passing astern (never crossing her course line ahead)."""
    e = _verdict(plan, Encounter.CROSSING_GIVE_WAY)
    dev = _deviation_deg(plan, e.t_min_distance_s)
    assert dev.max() >= 10.0 and dev.min() >= -PARAMS.course_deadband_deg
    assert e.crossed_ahead is False and e.pass_side is PassSide.PORT


def check_crossing_stand_on(plan, problem) -> None:
    """Rule 17: course and speed held until the stand-on stage (range 5.8 Ds or TCPA 6 min), then, as the target
    keeps her course (a straight-line target never gives way), an alteration to starboard, none to port."""
    e = _verdict(plan, Encounter.CROSSING_STAND_ON)
    tg = problem.targets[0]
    tx, ty = tg.position(plan.t_s)
    dx, dy = tx - plan.x_m, ty - plan.y_m
    ovx, ovy = plan.v_m_s * np.sin(plan.psi_rad), plan.v_m_s * np.cos(plan.psi_rad)
    _, tcpa = cpa_tcpa(dx, dy, tg.vx_ms - ovx, tg.vy_ms - ovy)
    near = np.hypot(dx, dy) <= PARAMS.stand_on_range_ds * problem.ds_m
    stage = near | ((tcpa > 0) & (tcpa <= PARAMS.stand_on_tcpa_s))
    t_stage = plan.t_s[np.argmax(stage)]
    before = plan.t_s < t_stage
    held = np.abs(np.degrees(units.wrap_pi(plan.psi_rad[before] - plan.psi_rad[0])))
    assert stage.any() and held.max() <= PARAMS.course_deadband_deg
    assert np.abs(plan.v_m_s[before] / plan.v_m_s[0] - 1.0).max() <= PARAMS.speed_deadband_fraction
    dev = _deviation_deg(plan, e.t_min_distance_s)
    assert dev.max() >= 10.0 and dev.min() >= -PARAMS.course_deadband_deg


def check_overtaking(plan) -> None:
    """Rule 13: the overtaking ship keeps out of the way: passes clear of Ds, no rule-13 finding."""
    e = _verdict(plan, Encounter.OVERTAKING)
    assert e.pass_side in (PassSide.PORT, PassSide.STARBOARD)
    assert np.abs(_deviation_deg(plan, e.t_min_distance_s)).max() >= 5.0  # she did alter to get by
