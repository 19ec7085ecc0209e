"""The closed loop (workbench.sim): re-planning against tracks, targets that manoeuvre, determinism, outputs.

The scenarios here are short (6 nm, one target on an exact collision course 9 minutes ahead) so that a run takes
well under a second of simulation; the suite tests are in tests/test_sim_suite.py.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from workbench.registry import get_method
from workbench.scenario import parse_scenario
from workbench.sim import SimSettings, simulate_encounter
from workbench.sim import world as world_module
from workbench.sim.behaviours import Behaviour
from workbench.sim.metrics import encounter_metrics
from workbench.sim.radar import RadarSettings
from workbench.sim.replan import latch_duties, problem_from_tracks, shifted
from workbench.sim.run import no_traffic, target_behaviours
from workbench.sim.tracker import TrackerSettings, TrackEstimate
from workbench.studies.arpa_errors import ArpaErrorModel
from workbench.units import KN_MS, NM_M


def crossing(extra: dict | None = None):
    """Own ship (container, 20 kn, north); a target crossing from starboard at 14 kn west, both at (0, 3 nm) at
    9 min: bearing 35 deg, 3.66 nm; stage line at 6 nm."""
    x0, y0 = 14.0 * 0.15, 3.0
    tgt = {"id": 1, "bearing_deg": math.degrees(math.atan2(x0, y0)), "distance_nm": math.hypot(x0, y0),
           "course_deg": 270.0, "speed_kn": 14.0, "length_m": 180.0, "width_m": 28.0, **(extra or {})}
    own = {"preset": "container", "course_deg": 0.0, "speed_kn": 20.0}
    return parse_scenario({"name": "sim_cross", "own_ship": own,
                           "conditions": {"visibility": "good", "safe_distance_nm": 0.5},
                           "planning": {"horizon_nm": 6.0}, "targets": [tgt]})


EXACT = SimSettings(radar=RadarSettings(errors=ArpaErrorModel(0.0, 0.0, 0.0, 0.0, 0.0)),
                    tracker=TrackerSettings(acquisition_s=6.0),
                    replan=dataclasses.replace(SimSettings().replan, risk_ds=50.0))
"""An error-free radar, a short acquisition and a periodic re-plan every 30 s however far the target passes: the
loop's mechanics without ARPA errors."""

XTE_TOLERANCE_M = 35.0
"""0.2 ship lengths of the container (175 m): the cross-track bound the tracking tests hold every preset's
autopilot to on turning plans (tests/test_tracking_track.py)."""


def true_tracks(sc, t_s: float) -> list[TrackEstimate]:
    """The scenario's straight-moving targets at t_s as exact tracks."""
    out = []
    for tg in sc.targets:
        b, d = math.radians(tg.bearing_deg), tg.distance_nm * NM_M
        v = tg.speed_kn * KN_MS
        c = math.radians(tg.course_deg)
        vx, vy = v * math.sin(c), v * math.cos(c)
        out.append(TrackEstimate(tg.id, t_s, d * math.sin(b) + vx * t_s, d * math.cos(b) + vy * t_s, vx, vy,
                                 np.eye(4)))
    return out


def test_cv_run_reproduces_the_open_loop_plan():
    """With cv targets and an error-free radar, the executed track follows the plan made from the true data at the
    first re-plan that saw the target (the later re-plans take over at its lattice states and, the tracks being
    exact, reproduce its tail): the executed positions stay within the autopilot's tracking tolerance of it."""
    sc = crossing()
    r = simulate_encounter(sc, "dp", behaviour="cv", seed=0, settings=EXACT)
    first = next(x for x in r.replans if x.n_targets)
    t0 = first.t_s
    k0 = int(np.searchsorted(r.t_s, t0))
    pb = problem_from_tracks(sc, r.own[k0], true_tracks(sc, t0), "ellipse", "colreg")
    ref = shifted(get_method("dp").solve(pb), t0)
    later = r.t_s >= t0
    dx = r.own[later, 0] - np.interp(r.t_s[later], ref.t_s, ref.x_m)
    dy = r.own[later, 1] - np.interp(r.t_s[later], ref.t_s, ref.y_m)
    assert ref.status.value == "optimal" and r.reached
    assert np.hypot(dx, dy).max() < XTE_TOLERANCE_M
    assert any(x.start.startswith("node") for x in r.replans)  # periodic re-plans took over at lattice states
    m = encounter_metrics(r)["summary"]
    assert m["ds_entries"] == 0 and m["collisions"] == 0


def one_target(name: str, target: dict):
    """Own ship (container, 20 kn, north), one target (a scenario file's [[targets]] table), good visibility, Ds 0.5
    nm, stage line at 6 nm."""
    return parse_scenario({"name": name, "own_ship": {"preset": "container", "course_deg": 0.0, "speed_kn": 20.0},
                           "conditions": {"visibility": "good", "safe_distance_nm": 0.5},
                           "planning": {"horizon_nm": 6.0}, "targets": [target]})


def every_target_behaves(monkeypatch, cls) -> None:
    """Every target of the next runs gets the behaviour class ``cls`` (whatever her behaviour's name)."""

    def factory(name, course, speed, params, rng, duration):
        return cls(course, speed, params, rng)

    monkeypatch.setattr(world_module, "make_behaviour", factory)


class TurnTowards(Behaviour):
    """A target that holds on, then at ``t_turn`` turns onto a collision course with the own ship as she then moves."""

    name = "turn"
    t_turn = 120.0
    meet_s = 600.0

    def decide(self, s):
        if self.mode == "holding" and s.t_s >= self.t_turn:
            self.mode = "turned"
            # the point where the own ship will be in meet_s at her present velocity, reached then at this speed
            mx, my = s.own_x_m + s.own_vx_ms * self.meet_s, s.own_y_m + s.own_vy_ms * self.meet_s
            return math.atan2(mx - s.x_m, my - s.y_m), math.hypot(mx - s.x_m, my - s.y_m) / self.meet_s
        return None


def test_a_target_turning_towards_the_own_ship_triggers_a_replan_that_keeps_ds(monkeypatch):
    """A target on the starboard bow moving away turns at 2 min onto a collision course (meeting in 10 min): the
    tracker sees the change, the loop re-plans, and the own ship passes her farther than Ds (the true distance);
    with the plan made before the turn kept, they would have met."""
    sc = one_target("sim_turn", {"id": 7, "bearing_deg": 40.0, "distance_nm": 3.0, "course_deg": 60.0,
                                 "speed_kn": 12.0})
    every_target_behaves(monkeypatch, TurnTowards)
    r = simulate_encounter(sc, "dp", behaviour="cv", seed=2)
    reasons = [x.reason for x in r.replans if x.t_s > TurnTowards.t_turn]
    assert any("changed course" in x or x.startswith("zone") for x in reasons), reasons
    after = [x for x in r.replans if x.t_s > TurnTowards.t_turn and x.accepted]
    assert after
    m = encounter_metrics(r)
    assert r.modes[0][-1][1] == "turned"
    assert m["targets"][0]["min_distance_nm"] > 0.5 and m["summary"]["ds_entries"] == 0
    # without the re-plans (a plan made once and kept, no close-quarters decisions) she would have come closer than Ds
    frozen = SimSettings(replan=dataclasses.replace(SimSettings().replan, replan_every_s=1e5, course_change_deg=1e3,
                                                    speed_change_kn=1e3, lookahead_s=1e-3, close_quarters="refuse"))
    r0 = simulate_encounter(sc, "dp", behaviour="cv", seed=2, settings=frozen)
    assert encounter_metrics(r0)["targets"][0]["min_distance_nm"] < 0.5


def _comparable(r):
    return [{k: v for k, v in e.items() if k not in ("latency_ms", "solve_ms", "message")} for e in r.events]


def test_same_seed_same_result_and_another_seed_another():
    sc = crossing()
    a = simulate_encounter(sc, "dp", behaviour="random", seed=11)
    b = simulate_encounter(sc, "dp", behaviour="random", seed=11)
    c = simulate_encounter(sc, "dp", behaviour="random", seed=12)
    assert np.array_equal(a.own, b.own) and np.array_equal(a.targets, b.targets)
    assert a.track_rows == b.track_rows and _comparable(a) == _comparable(b)
    assert not np.array_equal(a.targets, c.targets)


def test_scenario_behaviour_key_and_the_command_line_choice():
    sc = crossing({"behaviour": "colreg"})
    assert target_behaviours(sc, None) == ("colreg",) and target_behaviours(sc, "file") == ("colreg",)
    assert target_behaviours(sc, "late") == ("late",)
    assert target_behaviours(crossing(), None) == ("cv",)
    with pytest.raises(ValueError, match="unknown behaviour 'zigzag'"):
        target_behaviours(sc, "zigzag")
    from workbench.errors import ScenarioError

    with pytest.raises(ScenarioError, match=r"targets\[0\]\.behaviour: Input should be 'cv', 'colreg'"):
        crossing({"behaviour": "zigzag"})
    assert parse_scenario(__import__("tomllib").loads(sc.to_toml())) == sc


def test_problem_of_a_replan_is_in_the_route_frame():
    """The re-plan's Problem: the own ship's true state at time 0, the tracks at their positions, the route's stage
    line and course line (so J still measures the deviation from the scenario's course line)."""
    sc = crossing()
    own = np.array([250.0, 3000.0, math.radians(20.0), 0.001, 10.0, 120.0])
    tracks = true_tracks(sc, 120.0)
    pb = problem_from_tracks(sc, own, tracks, "ellipse", "colreg")
    assert pb.x0 == pytest.approx([250.0, 3000.0, math.radians(20.0), 0.001, 10.0, 0.0])
    assert pb.horizon_m == pytest.approx(6.0 * NM_M) and pb.course0_rad == 0.0
    tx, ty = pb.targets[0].position(0.0)
    assert (tx, ty) == pytest.approx((tracks[0].x_m, tracks[0].y_m), abs=1e-6)
    assert pb.targets[0].vx_ms == pytest.approx(tracks[0].vx_ms, abs=1e-9)
    assert pb.cross_track(250.0, 3000.0) == pytest.approx(250.0)
    assert problem_from_tracks(sc, np.array([0.0, 6.0 * NM_M, 0, 0, 10, 0]), tracks, "ellipse", "colreg") is None


def test_a_dp_replan_at_its_own_lattice_state_reproduces_the_tail():
    """Bellman on the lattice: the DP started at one of its plan's lattice states (stats node_t_s) with the same
    targets plans the rest of that plan again, exactly."""
    sc = crossing()
    pb = problem_from_tracks(sc, np.array([0.0, 0.0, 0.0, 0.0, 20 * KN_MS, 0.0]), true_tracks(sc, 0.0), "ellipse",
                             "colreg")
    dp = get_method("dp")
    plan = dp.solve(pb)
    t_n = plan.stats["node_t_s"][2]
    x_n = np.array([np.interp(t_n, plan.t_s, a) for a in plan.states.T])
    duties = {d.target_id: d for d in pb.duties}  # the same duties (the loop latches them, replan.latch_duties)
    tail = dp.solve(latch_duties(problem_from_tracks(sc, x_n, true_tracks(sc, t_n), "ellipse", "colreg"), duties))
    t = tail.t_s + t_n
    assert tail.J_s + t_n == pytest.approx(plan.J_s, abs=1e-6)
    assert np.interp(t, plan.t_s, plan.x_m) == pytest.approx(tail.x_m, abs=1e-6)


def test_no_traffic_reference_and_time_lost():
    sc = crossing()
    r = simulate_encounter(sc, "dp", behaviour="cv", seed=1)
    ref = simulate_encounter(no_traffic(sc), "dp", seed=1)
    s = encounter_metrics(r, ref)["summary"]
    assert ref.executed.t_opt_s == pytest.approx(6.0 * NM_M / (20.0 * KN_MS), abs=2.0)
    assert s["time_lost_s"] > 0 and s["distance_lost_nm"] > 0
    assert s["replans"] >= 1 and s["latency_p50_ms"] > 0


def test_run_outputs_and_animation(tmp_path):
    from workbench.colreg.audit import audit_plan
    from workbench.plan import load_plan
    from workbench.problem import compile_problem
    from workbench.sim.animation import write_animation
    from workbench.sim.outputs import write_run

    sc = crossing({"behaviour": "colreg"})
    r = simulate_encounter(sc, "dp", seed=3)
    m = encounter_metrics(r)
    write_run(r, m, tmp_path, animate=False)
    names = {p.name for p in tmp_path.iterdir()}
    assert {"trajectory.plan.json", "targets_true.csv", "targets_tracked.csv", "events.csv", "metrics.json",
            "metrics.csv", "figures"} <= names
    plan = load_plan(tmp_path / "trajectory.plan.json")
    assert plan.method == "dp-loop" and plan.n_samples == r.executed.n_samples
    assert audit_plan(plan, compile_problem(sc)).visibility == "good"  # the plan tools read it
    html, gif = write_animation(r, tmp_path / "a.html", tmp_path / "a.gif", frame_s=180.0)
    text = html.read_text()
    assert text.startswith("<!DOCTYPE html>") and "<script" in text and "data:image/png;base64" in text
    assert gif.read_bytes()[:4] == b"GIF8"


def test_a_reactive_method_decides_again_at_risk_or_not_and_a_planner_only_at_risk():
    # a reactive decision is a course held until the next one: without periodic decisions out of the risk band
    # the ship held her last evasive course past the line (imazu12, sbmpc)
    from types import SimpleNamespace

    from workbench.sim.replan import ReplanSettings
    from workbench.sim.run import REACTIVE_EVERY_S, _Events

    settings = ReplanSettings(replan_every_s=120.0)
    # (``deciding``: a reactive method's, or a close-quarters decision, workbench.sim.close_quarters)
    for reactive, t_s, expected in ((True, REACTIVE_EVERY_S, ["periodic"]), (True, REACTIVE_EVERY_S - 1.0, []),
                                    (False, 500.0, [])):  # a planner with no target at risk: no periodic re-plan
        ev = _Events(settings, 926.0)
        assert ev.reasons(t_s, None, [], SimpleNamespace(deciding=reactive, current=None)) == expected


def test_a_replan_that_breaks_rules_is_taken_only_when_the_current_plan_meets_a_predicted_zone():
    """Decision 45: an INFEASIBLE re-plan (its own audit finds a rule broken) clear of every predicted zone is not
    taken over a current plan that is clear too (the ship holds her manoeuvre); it is over one that meets a zone."""
    from workbench.plan import PlanStatus
    from workbench.problem import compile_problem
    from workbench.sim.replan import Replanner

    sc = crossing()
    route = compile_problem(sc, "ellipse", policy="colreg")
    rp = Replanner(get_method("dp"), sc, route, "ellipse", "colreg", None)
    tracks = true_tracks(sc, 0.0)
    pb = rp.problem(route.x0, tracks)
    clear = get_method("dp").solve(pb)
    straight = get_method("straight").solve(pb)  # the exact collision course: through the target's zone
    assert clear.status is PlanStatus.OPTIMAL and straight.status is not PlanStatus.OPTIMAL
    breaks_rules = dataclasses.replace(clear, status=PlanStatus.INFEASIBLE)
    rp.current = clear
    taken, note = rp._accept(pb, breaks_rules, 0.01, 0.0, route.x0, tracks)
    assert not taken and "kept" in note
    rp.current = straight
    taken, note = rp._accept(pb, breaks_rules, 0.01, 0.0, route.x0, tracks)
    assert taken and "meets a predicted zone" in note
    rp.current = None
    assert rp._accept(pb, breaks_rules, 0.01, 0.0, route.x0, tracks)[0]  # no other plan
    assert not rp._accept(pb, clear, 99.0, 0.0, route.x0, tracks)[0]  # over the budget: never


def test_a_replans_problem_plans_the_give_way_stage_a_margin_early():
    """Decision 48: under the colreg policy a re-plan's problem carries the loop's planning params (give-way stage
    ``ReplanSettings.ample_margin_s`` = 60 s before the audit's), none with a margin of 0 or under the paper's
    policy; the audit's defaults are untouched."""
    from workbench.colreg import ColregParams
    from workbench.problem import compile_problem
    from workbench.sim.replan import Replanner, ReplanSettings

    sc = crossing()
    tracks = true_tracks(sc, 0.0)
    for policy, margin, expect in (("colreg", 60.0, 660.0), ("colreg", 0.0, None), ("paper", 60.0, None)):
        route = compile_problem(sc, "ellipse", policy=policy)
        rp = Replanner(get_method("dp"), sc, route, "ellipse", policy, None, ReplanSettings(ample_margin_s=margin))
        pb = rp.problem(route.x0, tracks)
        got = pb.planning_colreg.give_way_tcpa_s if pb.planning_colreg is not None else None
        assert got == expect, (policy, margin)
    assert ColregParams().give_way_tcpa_s == 600.0
    with pytest.raises(ValueError, match="ample_margin_s"):
        ReplanSettings(ample_margin_s=-1.0)


class _SlowFirstBuild:
    """The DP, but each solve takes ``wall_s`` of wall time, ``build_s`` of it reported as a one-off build."""

    name = "dp"

    def __init__(self, wall_s: float, build_s: float):
        self.dp, self.wall_s, self.build_s = get_method("dp"), wall_s, build_s

    def solve(self, problem):
        import time

        start = time.perf_counter()
        plan = self.dp.solve(problem)
        time.sleep(max(0.0, self.wall_s - (time.perf_counter() - start)))
        return dataclasses.replace(plan, build_time_s=self.build_s)


class _CompilesInSolve(_SlowFirstBuild):
    """The DP, then ``wall_s`` of wall time inside a numba compilation event (as numba's first compilation of a
    kernel is: the event ``workbench.jit_timing`` times), so a solve over the budget only by it."""

    def solve(self, problem):
        import time

        from numba.core import event

        plan = self.dp.solve(problem)
        with event.trigger_event("numba:compile", data={}):
            time.sleep(self.wall_s)
        return plan


def test_numbas_first_compilation_does_not_count_against_the_replan_budget():
    """Decision 51: numba's compilation inside a re-plan (the DP's kernels on a fresh install take about 30 s) is a
    one-off build too: a re-plan over the budget only by it is taken, and the log says so."""
    pytest.importorskip("numba.core.event")
    from workbench.problem import compile_problem
    from workbench.sim.replan import Replanner, ReplanSettings

    sc = crossing()
    route = compile_problem(sc, "ellipse", policy="colreg")
    planner = _CompilesInSolve(0.6, 0.0)
    planner.dp.solve(route)  # its kernels loaded and move tables made: the re-plan's own solve is ~0.02 s
    rp = Replanner(planner, sc, route, "ellipse", "colreg", None, ReplanSettings(budget_s=0.3))
    out = rp.replan(0.0, route.x0, true_tracks(sc, 0.0), "periodic")
    assert out.latency_s >= 0.6 and out.accepted, out.message
    assert "one-off build, not counted" in out.message


def test_a_one_off_build_does_not_count_against_the_replan_budget():
    """Decision 50: a re-plan whose wall time is over the budget only by the structure's one-off build (the plan's
    build_time_s: an NLP compiled for a new target count) is taken, and the log says so; over it by its solve, it is
    not. Wall times 0.6 s against a 0.3 s budget: margins of 0.3 s either way, far above the DP's solve (~0.02 s)."""
    from workbench.problem import compile_problem
    from workbench.sim.replan import Replanner, ReplanSettings

    sc = crossing()
    route = compile_problem(sc, "ellipse", policy="colreg")
    tracks = true_tracks(sc, 0.0)
    for build_s, taken in ((0.5, True), (0.0, False)):
        rp = Replanner(_SlowFirstBuild(0.6, build_s), sc, route, "ellipse", "colreg", None,
                       ReplanSettings(budget_s=0.3))
        out = rp.replan(0.0, route.x0, tracks, "periodic")
        assert out.latency_s >= 0.6 and out.accepted is taken, out.message
        assert ("one-off build, not counted" in out.message) is taken
        assert ("over the 0.3 s budget" in out.message) is not taken
