"""Close quarters in the closed loop (workbench.sim.close_quarters): a re-plan that starts inside a track's zone.

"vo" (the default) lets the velocity-obstacle method decide until the own ship is out of every zone, then hands
back to the planner; "refuse" keeps the current plan, as the loop did before. The scenarios are the short ones of
tests/test_sim_loop.py.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from test_sim_loop import crossing, every_target_behaves, one_target, true_tracks

from workbench.colreg.geometry import cpa_tcpa
from workbench.plan import Plan, PlanStatus
from workbench.problem import compile_problem
from workbench.registry import get_method
from workbench.sim import SimSettings, simulate_encounter
from workbench.sim.behaviours import Behaviour
from workbench.sim.close_quarters import zones_entered, zones_holding_start
from workbench.sim.metrics import encounter_metrics
from workbench.sim.replan import Replanner, ReplanSettings, straight_plan
from workbench.sim.tracker import TrackEstimate
from workbench.units import KN_MS, NM_M


def _close_track(range_nm: float = 0.35) -> TrackEstimate:
    """A target dead ahead of the crossing scenario's own ship (north at 20 kn from the origin), heading south at
    14 kn: inside her zone (Ds 0.5 nm, the Ds ring of the colreg policy) at the start."""
    v = 14.0 * KN_MS
    return TrackEstimate(1, 0.0, 0.0, range_nm * NM_M, 0.0, -v, np.eye(4))


def _replanner(mode: str):
    sc = crossing()
    route = compile_problem(sc, "ellipse", policy="colreg")
    return sc, route, Replanner(get_method("dp"), sc, route, "ellipse", "colreg", None,
                                ReplanSettings(close_quarters=mode))


def test_refuse_keeps_the_current_plan_inside_a_zone():
    """"refuse": a re-plan that starts inside a zone is refused (no problem can start there), as before."""
    _, route, rp = _replanner("refuse")
    res = rp.replan(0.0, route.x0, [_close_track()], "zone")
    assert res.status == "refused" and not res.accepted and res.plan is None
    assert "inside this target's" in res.message and not rp.deciding


def test_vo_decides_inside_a_zone_and_opens_the_closest_approach():
    """With "vo", the same re-plan is a decision of the vo method, taken as a straight plan from the own ship, and
    its velocity passes the target farther than holding her course and speed does (the head-on target: DCPA 0)."""
    _, route, rp = _replanner("vo")
    tr = _close_track()
    assert zones_holding_start(rp.problem(route.x0, [tr])) == [1]
    res = rp.replan(0.0, route.x0, [tr], "zone")
    assert res.accepted and res.status == "decided" and res.start == "decision"
    assert res.message.startswith("close quarters (inside the zone of target 1): vo decided")
    assert rp.in_close_quarters and rp.deciding and rp.current is res.plan
    assert res.plan.stats["close_quarters"] == [1]
    held = cpa_tcpa(tr.x_m, tr.y_m, tr.vx_ms - 0.0, tr.vy_ms - route.speed0_ms)[0]
    psi, v = res.plan.psi_rad[0], res.plan.v_m_s[0]
    decided = cpa_tcpa(tr.x_m, tr.y_m, tr.vx_ms - v * math.sin(psi), tr.vy_ms - v * math.cos(psi))[0]
    assert held < 1.0 and decided > 100.0  # metres: the decision turns off the collision course


def test_the_planner_takes_over_again_once_the_own_ship_is_out():
    """After a close-quarters decision, the first re-plan from outside every zone is the planner's: a plan clear of
    the predicted zones is taken even when its own audit finds a rule broken (the decision it replaces is no
    passage plan), and the episode ends; without the episode the same plan is not taken over a clear current plan
    (decision 45)."""
    sc, route, rp = _replanner("vo")
    rp.replan(0.0, route.x0, [_close_track()], "zone")
    tracks = true_tracks(sc, 0.0)  # the crossing target, far off: outside her zone
    pb = rp.problem(route.x0, tracks)
    assert zones_holding_start(pb) == []
    clear = get_method("dp").solve(pb)
    assert clear.status is PlanStatus.OPTIMAL
    breaks_rules = dataclasses.replace(clear, status=PlanStatus.INFEASIBLE)
    taken, note = rp._accept(pb, breaks_rules, 0.01, 0.0, route.x0, tracks)
    assert taken and "replaces a close-quarters decision" in note
    res = rp.replan(0.0, route.x0, tracks, "periodic")
    assert res.accepted and res.start != "decision" and not rp.in_close_quarters and not rp.deciding
    rp.current = clear  # a clear passage plan: the rule-breaking plan is not taken over it
    assert not rp._accept(pb, breaks_rules, 0.01, 0.0, route.x0, tracks)[0]


def test_close_quarters_setting_is_checked():
    assert ReplanSettings().close_quarters == "vo" and ReplanSettings().imminent_s == 240.0
    with pytest.raises(ValueError, match="close_quarters"):
        ReplanSettings(close_quarters="scale")
    with pytest.raises(ValueError, match="imminent_s"):
        ReplanSettings(imminent_s=-1.0)


def _held(route, x0) -> Plan:
    """The own ship holding her course and speed from x0: a plan the planner calls infeasible (no clear plan)."""
    plan = straight_plan(route, "dp", x0, route.course0_rad, route.speed0_ms, float(route.u0[1]), "", {})
    return dataclasses.replace(plan, status=PlanStatus.INFEASIBLE)


def test_zones_entered_names_the_zone_a_plan_meets_within_the_window():
    """The head-on target 1.5 nm ahead closes at 34 kn: holding on, the own ship meets her zone (the risk-scaled
    ellipse, larger than the 0.5 nm Ds ring at this risk) between 60 and 70 s (the plan's 10 s samples; measured when
    written), so within 120 s and not within 30 s."""
    _, route, rp = _replanner("vo")
    pb = rp.problem(route.x0, [_close_track(1.5)])
    held = _held(route, route.x0)
    assert zones_holding_start(pb) == []
    assert zones_entered(pb, held, 120.0) == [1] and zones_entered(pb, held, 30.0) == []


def test_no_clear_plan_with_a_zone_ahead_is_a_close_quarters_decision(monkeypatch):
    """A re-plan whose planner finds no clear plan while the plan to be followed enters a zone within
    ``imminent_s`` is decided by vo, with the reason in the log; with ``imminent_s`` = 0 the planner's plan is
    handled as before (taken: there is no other plan), and so is a zone farther ahead than the window. A plan the
    planner calls optimal is never overruled, even one that meets a zone (made up here: the held course)."""
    sc, route, _ = _replanner("vo")
    tr = _close_track(1.5)
    for imminent, status, decided in ((120.0, PlanStatus.INFEASIBLE, True), (0.0, PlanStatus.INFEASIBLE, False),
                                      (30.0, PlanStatus.INFEASIBLE, False), (120.0, PlanStatus.OPTIMAL, False)):
        rp = Replanner(get_method("dp"), sc, route, "ellipse", "colreg", None,
                       ReplanSettings(close_quarters="vo", imminent_s=imminent))
        monkeypatch.setattr(rp, "_solve", lambda pb, t0, st=status: (
            dataclasses.replace(_held(route, pb.x0), status=st), False))
        res = rp.replan(0.0, route.x0, [tr], "zone")
        assert res.accepted
        if decided:
            assert res.start == "decision" and rp.in_close_quarters
            assert res.message.startswith("close quarters (no clear plan (infeasible) and the zone of target 1 "
                                          "within 120 s): vo decided")
        else:
            assert res.start == "now" and res.status == status.value and not rp.in_close_quarters


class TurnAtClose(Behaviour):
    """A target crossing ahead from starboard who, at 2 nm, turns onto a collision course meeting the own ship in
    1.5 min (a late, wrong action, which the tracks show only after her turn)."""

    name = "turn"
    range_m = 2.0 * NM_M
    meet_s = 90.0

    def decide(self, s):
        if self.mode == "holding" and math.hypot(s.own_x_m - s.x_m, s.own_y_m - s.y_m) < self.range_m:
            self.mode = "turned"
            mx, my = s.own_x_m + s.own_vx_ms * self.meet_s, s.own_y_m + s.own_vy_ms * self.meet_s
            return math.atan2(mx - s.x_m, my - s.y_m), math.hypot(mx - s.x_m, my - s.y_m) / self.meet_s
        return None


def test_a_late_turn_at_close_quarters_is_answered_by_the_reactive_layer(monkeypatch):
    """A target on the starboard bow turns onto a collision course at 2 nm. The tracks show it after the own ship is
    inside her zone: with "refuse" every re-plan from there is refused, and the next taken is the planner's once she
    is out; with "vo" the loop decides with vo while inside (no re-plan refused), hands back to the planner sooner
    (its first plan after the close quarters began is taken earlier) and passes her no closer than the refusing
    loop (0.552 against 0.550 nm when written: this encounter leaves little to gain, the test guards the hand-over)."""
    sc = one_target("sim_late", {"id": 3, "bearing_deg": 30.0, "distance_nm": 3.0, "course_deg": 300.0,
                                 "speed_kn": 12.0})
    every_target_behaves(monkeypatch, TurnAtClose)
    runs = {}
    for mode in ("refuse", "vo"):
        settings = SimSettings(replan=dataclasses.replace(SimSettings().replan, close_quarters=mode))
        runs[mode] = simulate_encounter(sc, "dp", behaviour="cv", seed=3, settings=settings)
    refused = [x for x in runs["refuse"].replans if x.status == "refused"]
    decided = [x for x in runs["vo"].replans if x.message.startswith("close quarters")]
    assert refused and decided
    assert not [x for x in runs["vo"].replans if x.status == "refused"]
    last = max(x.t_s for x in decided)
    back = {m: min(x.t_s for x in r.replans if x.accepted and x.start != "decision" and x.t_s > first.t_s)
            for m, r, first in (("refuse", runs["refuse"], refused[0]), ("vo", runs["vo"], decided[0]))}
    assert last < back["vo"] < back["refuse"], back
    d = {m: encounter_metrics(r)["targets"][0]["min_distance_nm"] for m, r in runs.items()}
    assert d["vo"] >= d["refuse"], d
    counted = {m: encounter_metrics(r)["summary"]["replans_close_quarters"] for m, r in runs.items()}
    assert counted == {"refuse": 0, "vo": len(decided)}
