"""The DP's warm start in the closed loop (methods/dp/planner.py ``BoundHint``, decision 52): a bound from the previous
plan's J sets only the first branch-and-bound pass, so every plan is the one solved without it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import ROOT
from methods.dp import DynamicProgramming
from methods.dp.planner import HINT_SLACK, BoundHint
from workbench.problem import compile_problem
from workbench.scenario import load_scenario
from workbench.sim import simulate_encounter


def _same(a, b) -> None:
    assert (a.status, a.message, a.stats.get("colreg_kept")) == (b.status, b.message, b.stats.get("colreg_kept"))
    np.testing.assert_array_equal(a.psi_rad, b.psi_rad)
    np.testing.assert_array_equal(a.x_m, b.x_m)
    assert a.J_s == b.J_s


def test_warm_start_is_the_last_J_less_the_time_since():
    dp = DynamicProgramming()
    assert dp.warm_start(BoundHint(3000.0), 120.0) == BoundHint(2880.0)
    assert dp.warm_start(None, 30.0) is None
    assert dp.warm_start(BoundHint(100.0), 120.0) is None  # past it: no hint
    assert dp.warm_start(BoundHint(math.nan), 0.0) is None


@pytest.mark.parametrize("name,policy", [("table1", "colreg"), ("imazu/imazu12", "colreg"),
                                         ("table1_restricted", "colreg"), ("head_on", "paper")])
def test_any_hint_gives_the_plan_without_one(name, policy):
    """Hints below the plan's J (a hint pass that fails, then the usual passes), at it and above it: the plan,
    status and message of the solve without a hint, and the same J for the next warm start."""
    problem = compile_problem(load_scenario(ROOT / "scenarios" / f"{name}.toml"), "ellipse", policy=policy)
    dp = DynamicProgramming()
    cold, details = dp.solve_with_details(problem)
    assert details is not None and details.j_s == cold.stats["J_dp_s"]
    for factor in (0.5, 0.9, 0.99, 1.0, 1.2, 2.0):
        warm, again = dp.solve_with_details(problem, warm=BoundHint(details.j_s * factor))
        _same(warm, cold)
        assert warm.stats["warm_bound_s"] == details.j_s * factor
        assert again == details
    low, _ = dp.solve_with_details(problem, warm=BoundHint(details.j_s * 0.5))
    assert low.stats["passes"] == cold.stats["passes"] + 1  # the hint's pass, which finds nothing, then as cold


def test_a_hint_above_the_first_slack_skips_its_passes():
    """imazu12's first plan is more than 32 % above the straight run: the passes at 16 % and 32 % find nothing;
    with its J as the hint one pass within 3 % of it finds the plan, and prunes more (fewer zone evaluations)."""
    problem = compile_problem(load_scenario(ROOT / "scenarios" / "imazu" / "imazu12.toml"), "ellipse",
                              policy="colreg")
    dp = DynamicProgramming()
    cold, details = dp.solve_with_details(problem)
    warm, _ = dp.solve_with_details(problem, warm=details)
    assert (cold.stats["passes"], warm.stats["passes"]) == (3, 1)
    assert warm.stats["bound_evaluations"] < cold.stats["bound_evaluations"]
    _same(warm, cold)
    assert HINT_SLACK == pytest.approx(0.03)


def test_the_loops_warm_dp_replans_are_its_cold_ones():
    """Table 1 in the loop (cv targets, seed 1): the DP's re-plans are warm (it takes a warm start) and each solved
    again without its hint gives the same plan; the loop does not solve a re-plan again when its warm start did not
    help (``warm_exact``)."""
    record: list = []
    dp = DynamicProgramming()
    run = simulate_encounter(load_scenario(ROOT / "scenarios" / "table1.toml"), "dp", behaviour="cv", seed=1,
                             method_object=dp, record=record, policy="colreg")
    hinted = [(pb, ws) for pb, ws in record if ws is not None]
    assert len(hinted) >= 5 and sum(r.warm for r in run.replans) == len(hinted)
    assert not any("warm start failed" in r.message for r in run.replans)
    fewer = 0
    for pb, ws in hinted:
        warm, cold = dp.solve_with_details(pb, warm=ws)[0], dp.solve(pb)
        _same(warm, cold)
        fewer += warm.stats["rule_evaluations"] < cold.stats["rule_evaluations"]
    assert fewer >= 2  # the hints pruned some re-plans (on this run: the ones after the first)


@pytest.mark.parametrize("exact", [True, False])
def test_a_failed_warm_dp_replan_is_not_solved_again(exact, monkeypatch):
    """The loop solves a re-plan whose warm start did not give an optimal or feasible plan again from the method's
    own start (decision 45's retry, for the CasADi methods), except for a method whose warm start cannot change the
    plan (``warm_exact``, the DP): here every hinted DP plan is made INFEASIBLE, and the loop's solve calls are
    counted with the flag as it is and turned off."""
    import dataclasses

    from workbench.plan import PlanStatus

    dp = DynamicProgramming()
    calls = {"hinted": 0, "plain": 0}
    solve = DynamicProgramming.solve_with_details

    def failing(self, problem, warm=None):
        plan, details = solve(self, problem, warm)
        calls["hinted" if warm is not None else "plain"] += 1
        return (dataclasses.replace(plan, status=PlanStatus.INFEASIBLE) if warm is not None else plan), details

    monkeypatch.setattr(DynamicProgramming, "solve_with_details", failing)
    monkeypatch.setattr(DynamicProgramming, "warm_exact", exact)
    run = simulate_encounter(load_scenario(ROOT / "scenarios" / "table1.toml"), "dp", behaviour="cv", seed=1,
                             method_object=dp, policy="colreg")
    retried = sum("warm start failed" in r.message for r in run.replans)
    assert calls["hinted"] >= 1
    if exact:
        assert retried == 0 and calls["plain"] == sum(not r.warm for r in run.replans if r.status != "past the line")
    else:
        assert retried == calls["hinted"] >= 1
