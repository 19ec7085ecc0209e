"""The paper's Table 1 (good visibility): target 1 (bearing 11 deg, course 200 deg, 16 kn) is nearly head-on.

A hand-made large starboard turn passes her port to port without crossing ahead; the least-time
plans' small port turn, crossing ahead of her bow, is flagged (port turn, starboard-to-starboard pass
after crossing ahead, not readily apparent), and so is the committed DP, collocation and shooting plans.
"""

from __future__ import annotations

import pytest
from colreg_paths import audit, hold, problem_of, sail, turn

from conftest import ROOT
from workbench.colreg import Encounter, PassSide, Role
from workbench.units import m_to_nm


@pytest.fixture(scope="module")
def table1():
    return problem_of("table1")


def test_initial_classification_of_table1(table1):
    a = audit(table1, sail([hold(2700)]))
    start = {e.target_id: e.encounter for e in a.encounters}
    assert start == {1: Encounter.HEAD_ON, 2: Encounter.STATIONARY, 3: Encounter.NO_RISK,
                     4: Encounter.CROSSING_STAND_ON, 5: Encounter.STATIONARY, 6: Encounter.NO_RISK}
    t1 = a.encounter(1)
    assert m_to_nm(t1.no_action_cpa_m) == pytest.approx(0.278, abs=5e-4)  # the ARPA CPA, own ship holding on
    assert t1.no_action_tcpa_s / 60 == pytest.approx(12.7, abs=0.05)


def test_large_starboard_turn_passing_target1_port_to_port_is_compliant(table1):
    a = audit(table1, sail([hold(30), turn(60), hold(1500), turn(-60), hold(1200)]))
    t1 = a.encounter(1)
    assert t1.role is Role.GIVE_WAY and t1.pass_side is PassSide.PORT
    assert t1.crossed_ahead is not True and t1.min_distance_m > table1.ds_m
    assert t1.findings == () and t1.compliant
    t4 = a.encounter(4)  # the stand-on target: a starboard turn made as the give-way vessel to target 1
    assert not any("port" in f.reason for f in t4.findings)


@pytest.mark.parametrize("legs", [
    [hold(30), turn(-6), hold(2700)],
    [hold(120), turn(-4, 0.1), hold(60), turn(-6, 0.1), hold(2700)],  # 4 deg then 6 deg more, slowly
], ids=["port6", "port4+6"])
def test_small_port_turn_crossing_ahead_of_target1_is_flagged(table1, legs):
    a = audit(table1, sail(legs))
    t1 = a.encounter(1)
    assert t1.crossed_ahead is True and t1.pass_side is PassSide.STARBOARD
    reasons = " | ".join(f.reason for f in t1.findings)
    assert {"8", "14"} <= {f.rule for f in t1.findings}
    assert "to port" in reasons and "crossing ahead of her bow" in reasons and "not readily apparent" in reasons
    assert not t1.compliant and not a.compliant
    # and the port turn is one for a vessel crossing from port (target 4): rule 17(c)
    assert any(f.rule == "17" and "17(c)" in f.reason for f in a.encounter(4).findings)


COARSE = {"dp": {}, "collocation": {"n_intervals": 20, "jit": "off"}, "shooting": {"n_intervals": 20, "jit": "off"}}
"""The planners as reports/table1_good runs them (the CasADi methods at 20 intervals, interpreted: the same least-time
homotopy, a fraction of the work; the committed report keeps the tables, not the plan files)."""


@pytest.mark.parametrize("shape", ["hexagon", "parabola", "ellipse", "circle"])
@pytest.mark.parametrize("method", sorted(COARSE))
def test_the_papers_least_time_plans_are_flagged_for_target1(method, shape):
    from workbench.pipeline import solve_and_verify
    from workbench.problem import compile_problem
    from workbench.registry import get_method
    from workbench.scenario import load_scenario

    problem = compile_problem(load_scenario(ROOT / "scenarios" / "table1.toml"), shape, policy="paper")
    plan = solve_and_verify(problem, get_method(method, **COARSE[method]))
    assert plan.verification.safe  # safe by the paper's zones ...
    t1 = plan.verification.colreg.encounter(1)  # ... and the audit the pipeline attached flags target 1
    reasons = " | ".join(f.reason for f in t1.findings)
    assert t1.crossed_ahead is True and t1.pass_side is PassSide.STARBOARD
    assert "to port" in reasons and "crossing ahead" in reasons and "not readily apparent" in reasons


@pytest.mark.parametrize("visibility", ["good", "restricted"])
def test_every_target_is_judged_as_when_audited_alone(table1, visibility):
    """The audit classifies all targets in one call (audit.py): each target's encounter, classes over time, closest
    approach and pass are the ones an audit against that target alone gives (findings may differ: a give-way duty
    to one target changes what is asked of the own ship towards another)."""
    from colreg_paths import TargetMotion

    path = sail([hold(30), turn(60), hold(1500), turn(-60), hold(1200)])
    targets = [TargetMotion.straight(tr, path[0]) for tr in table1.targets]
    together = audit(table1, path, targets, visibility=visibility)
    for tg in targets:
        a, b = together.encounter(tg.id), audit(table1, path, [tg], visibility=visibility).encounter(tg.id)
        assert (a.encounter, a.judged_as, a.role, a.changes, a.pass_side, a.crossed_ahead) == \
            (b.encounter, b.judged_as, b.role, b.changes, b.pass_side, b.crossed_ahead)
        assert (a.min_distance_m, a.t_min_distance_s, a.no_action_cpa_m, a.no_action_tcpa_s) == \
            (b.min_distance_m, b.t_min_distance_s, b.no_action_cpa_m, b.no_action_tcpa_s)
    assert len({e.judged_as for e in together.encounters}) >= 3  # the targets are not all alike
