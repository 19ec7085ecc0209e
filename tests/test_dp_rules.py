"""The DP's compiled rule mask (methods/dp/rules_kernel.py) against colreg.planning.forbidden_states."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest

from conftest import ROOT
from methods.dp import DynamicProgramming
from methods.dp import kernel as K
from methods.dp.rules import KEEP_BITS, keep_bits, rule_bits
from methods.dp.rules_kernel import CompiledRules
from workbench.colreg.planning import PRIORITY, Restriction, forbidden_states
from workbench.problem import compile_problem
from workbench.scenario import load_scenario

pytestmark = pytest.mark.skipif(not K.available(), reason="numba is not installed")

CASES = ["table1", "table1_restricted", "head_on", "crossing_stand_on", "overtaking", "imazu/imazu12",
         "imazu/imazu19"]
KEEPS = [PRIORITY[:k] for k in range(len(PRIORITY), 0, -1)] + [tuple(c) for c in itertools.combinations(PRIORITY, 2)]


def _states(problem, n=4000, seed=0):
    """Own-ship states near the route at random times, and onsets: deviations from the lattice's headings and the
    rule thresholds (0, the 2 deg deadband, 30 deg) as well as random ones, speeds at and below V0."""
    rng = np.random.default_rng(seed)
    c0, v0 = problem.course0_rad, problem.speed0_ms
    t = rng.uniform(0.0, 3000.0, n)
    along = rng.uniform(0.0, problem.horizon_m, n)
    cross = rng.uniform(-6000.0, 6000.0, n)
    x = along * np.sin(c0) + cross * np.cos(c0)
    y = along * np.cos(c0) - cross * np.sin(c0)
    special = np.radians([0.0, 2.0, -2.0, 29.999999, 30.0, -30.0, 35.0, -35.0, 60.0, 5.0, 10.0])
    dev = np.where(rng.random(n) < 0.6, rng.choice(special, n), rng.uniform(-1.4, 1.4, n))
    dev_o = np.where(rng.random(n) < 0.5, dev, np.where(rng.random(n) < 0.6, rng.choice(special, n),
                                                        rng.uniform(-1.4, 1.4, n)))
    speeds = v0 * np.array([1.0, 1.0, 0.75, 0.5, 0.97])
    v, v_o = rng.choice(speeds, n), rng.choice(speeds, n)
    t_o = t - rng.uniform(0.0, 300.0, n)
    return (t, x, y, c0 + dev, v), (t_o, x - 300.0 * np.sin(c0), y - 300.0 * np.cos(c0), c0 + dev_o, v_o)


@pytest.mark.parametrize("name", CASES)
def test_compiled_rules_equal_forbidden_states(name):
    problem = compile_problem(load_scenario(ROOT / "scenarios" / f"{name}.toml"), "ellipse", policy="colreg")
    assert problem.duties
    state, onset = _states(problem)
    for keep in KEEPS:
        ref = forbidden_states(problem, problem.duties, *state, keep=keep, onset=onset)
        got = CompiledRules(problem, keep).forbidden(*state, onset)
        if keep == PRIORITY:
            assert ref.any() and not ref.all()  # the states test both verdicts
        np.testing.assert_array_equal(got, ref, err_msg=f"{name} keep={[r.value for r in keep]}")


def test_compiled_rules_read_the_problems_planning_params():
    """A problem with its own planning ColregParams (the closed loop's, give-way stage 60 s earlier): the compiled
    mask equals forbidden_states with them, and differs from the audit's defaults somewhere."""
    from workbench.sim.replan import loop_planning_params

    base = compile_problem(load_scenario(ROOT / "scenarios" / "imazu/imazu05.toml"), "ellipse", policy="colreg")
    problem = replace(base, planning_colreg=loop_planning_params(60.0))
    state, onset = _states(problem, n=20000, seed=3)
    ref = forbidden_states(problem, problem.duties, *state, onset=onset)
    np.testing.assert_array_equal(CompiledRules(problem, PRIORITY).forbidden(*state, onset), ref)
    assert (ref != forbidden_states(base, base.duties, *state, onset=onset)).any()


@pytest.mark.parametrize("name", ["table1", "table1_restricted", "imazu/imazu12"])
def test_the_plans_are_the_same_with_either_mask(name):
    problem = compile_problem(load_scenario(ROOT / "scenarios" / f"{name}.toml"), "ellipse", policy="colreg")
    a, b = (DynamicProgramming().using_kernel(k).solve(problem) for k in ("numba", "numpy"))
    assert a.status is b.status and a.J_s == pytest.approx(b.J_s, rel=1e-12)
    np.testing.assert_array_equal(a.psi_rad, b.psi_rad)
    assert a.stats["colreg_kept"] == b.stats["colreg_kept"]


@pytest.mark.parametrize("name", ["table1", "table1_restricted", "crossing_stand_on", "imazu/imazu19"])
def test_rule_bits_or_to_every_levels_verdict(name):
    """A state's verdict under any set of restrictions is the OR of its per-restriction bits (what lets one
    evaluation serve every level of a solve, rules.RuleMemo), for the numpy reference and the compiled bits."""
    problem = compile_problem(load_scenario(ROOT / "scenarios" / f"{name}.toml"), "ellipse", policy="colreg")
    state, onset = _states(problem, n=3000, seed=5)
    ref_bits = rule_bits(problem, *state, onset)
    np.testing.assert_array_equal(CompiledRules(problem, ()).bits(*state, onset), ref_bits)
    seen = {r for r, bit in KEEP_BITS.items() if (ref_bits & bit).any()}
    assert len(seen) >= 2, f"{name}: restrictions that forbid some state: {seen}"  # an OR of more than one bit
    if not any(d.stand_on for d in problem.duties):  # no target she stands on for: the rule forbids nothing
        assert Restriction.STAND_ON not in seen
    compiled = CompiledRules(problem, ())
    for keep in KEEPS + [()]:
        ref = forbidden_states(problem, problem.duties, *state, keep=keep, onset=onset)
        np.testing.assert_array_equal((ref_bits & keep_bits(keep)) != 0, ref, err_msg=f"{name} {keep}")
        # a level judges only the bits it keeps (rules.RuleMemo): the same bits as all four, masked
        part = ref_bits & np.int8(keep_bits(keep))
        np.testing.assert_array_equal(rule_bits(problem, *state, onset, keep), part)
        np.testing.assert_array_equal(compiled.bits(*state, onset, keep_bits=keep_bits(keep)), part)


@pytest.mark.parametrize("name", ["imazu/imazu11", "imazu/imazu14", "imazu/imazu18", "table1_restricted"])
def test_the_level_shortcuts_change_no_plan(name, monkeypatch):
    """Decision 51's shortcuts (planner.SHORTCUTS) against the levels searched one by one as before: the same plan,
    status, message and kept restrictions. The cases drop restrictions (imazu14, imazu18: a plan keeping the turn
    side only), fail at every level (imazu11: the fallback, whose message the last level's penalty pass gives) and
    widen the lattice (table1_restricted); in each the shortcuts skip a level."""
    from methods.dp import planner

    problem = compile_problem(load_scenario(ROOT / "scenarios" / f"{name}.toml"), "ellipse", policy="colreg")
    fast = DynamicProgramming().solve(problem)
    monkeypatch.setattr(planner, "SHORTCUTS", False)
    slow = DynamicProgramming().solve(problem)
    assert fast.stats["colreg_levels_skipped"] >= 1 and slow.stats["colreg_levels_skipped"] == 0
    assert fast.stats["rule_evaluations"] < slow.stats["rule_evaluations"]
    assert (fast.status, fast.message, fast.stats["colreg_kept"]) == (slow.status, slow.message,
                                                                     slow.stats["colreg_kept"])
    np.testing.assert_array_equal(fast.psi_rad, slow.psi_rad)
    np.testing.assert_array_equal(fast.x_m, slow.x_m)
    assert fast.J_s == slow.J_s
