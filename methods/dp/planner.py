"""The grid dynamic-programming planner ``dp``, the workbench's reference method (paper section 3)."""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from workbench import units
from workbench.colreg.planning import PRIORITY
from workbench.colreg.verdict import judge_plan, verdict_status
from workbench.options import Settings, configure, opt
from workbench.plan import Plan, PlanStatus, trajectory_plan
from workbench.problem import Maneuver
from workbench.registry import register

from .checks import CheckCache
from .first_compile import note_first_compile
from .grid import build_grid
from .kernel import KernelData
from .kernel import available as kernel_available
from .layout import edge_id, layout
from .moves import SPEED, move_table
from .recursion import final_state, forward, furthest_reachable, traceback
from .rules import RuleMask, RuleMemo
from .trajectory import fine_violations, steps_at, stitch
from .zones import ZoneChecker

KERNELS = ("numba", "numpy")
FINE_SPACING_M = 2.0
"""Relative motion (m) between the points of the final re-check of the chosen path."""
BOUND_SLACKS = tuple(0.005 * 2**k for k in range(8))
"""Branch-and-bound passes: keep states that can still give J <= (1 + slack) x horizon / V0, with the
slack doubling from 0.5 % to 64 % until a path is found; then one pass without a bound."""
SHORTCUTS = True
"""Decision 51's shortcuts through the restriction levels of a colreg solve: rule bits shared by the levels of a
lattice (``rules.RuleMemo``), a level that would repeat the last failed search not searched
(``RuleMask.same_search``), and the unbounded pass of a level before the last forbidding zone entries (``search``'s
``report_failure``), after only its first bounded pass (decision 52). Each leaves every plan as it was;
tests/test_dp_rules.py turns them off to check that."""

DUTY_SLACK = 0.16
"""First slack when the problem has COLREG duties (the colreg policy): an alteration of 30 deg or more for a few
minutes, and the way back, cost several per cent of the straight run, so the tighter passes would only prune every
path. Measured (CPU time, median of 5, default mesh): Table 1 (J 14 % above the straight run) 57 ms from 4 %
(3 passes), 26 ms from 8 %, 20 ms from 16 % (1 pass), 32 ms from 32 %; over Table 1, head_on, crossing_give_way,
imazu06 and imazu10, 16 % is the fastest start (393 ms against 404, 505 and 693 ms). The plans are the same
from every start (branch and bound only prunes). Every restriction level starts here, also one that has dropped
"readily apparent" (decision 51 tried 0.5 % there: faster on imazu19's re-plans, slower where the plan is found at
16 %, as in two paper reports' colreg rows)."""


HINT_SLACK = 0.03
"""A warm re-plan's first bound: the J its hint expects (``BoundHint``) plus 3 %; when no path is within it the passes
go on with the slacks' bounds above it. A re-plan's J differs from the previous plan's by 1-10 % (new tracks, a
level kept or dropped). Measured on the loop's re-plans (median wall time, min of 5, seed 1; decision 52): on
Table 1 with cv targets 1 %, 3 % and 5 % gave 28.3, 22.2 and 24.3 ms against 28.5 ms without a hint, and 3 % was
faster than 5 % on Table 1 with colreg targets, imazu19 cv and imazu12 random too."""


@dataclass(frozen=True)
class BoundHint:
    """A DP warm start (the closed loop's, ``DynamicProgramming.warm_start``): the J (s) the re-plan is expected to
    find, the previous plan's lattice J less the time since it was made. It only sets the first branch-and-bound
    pass (``HINT_SLACK``): bounds only prune, so a hint, right or wrong, leaves the plan as it is and changes the
    solve's time."""

    j_s: float


@dataclass(frozen=True)
class Lattice(Settings):
    """The grid of the Bellman recursion: stages across the initial course line and nodes on each stage."""

    mesh_nm: float = opt(1.0, "nm", "Delta-x, the mesh density: spacing of the stages along the initial course line "
                         "(rounded so that a whole number of stages fits the horizon)", lo=0.05, hi=20.0)
    heading_step_deg: float = opt(5.0, "deg", "first lattice heading; the lateral node spacing is mesh x tan(step), so "
                                  "the lattice headings are the same at every mesh", lo=0.5, hi=30.0)
    band_nm: float = opt(4.0, "nm", "half-width of the band of lateral nodes about the initial course line",
                         lo=0.0, hi=20.0, lo_open=True)
    max_heading_deg: float = opt(60.0, "deg", "largest heading deviation from the initial course", lo=0.0, hi=90.0,
                                 lo_open=True)
    speed_levels: int = opt(3, "", "speed levels when the problem's manoeuvre is course+speed, evenly spaced from V0 "
                            "down to the problem's lowest speed", lo=1, hi=9)
    duty_band_nm: float = opt(8.0, "nm", "under the colreg policy, when no path keeps every COLREG duty: the band "
                              "half-width of a second search, before any duty is dropped (none if it is no wider)",
                              lo=0.0, hi=20.0, lo_open=True)
    duty_max_heading_deg: float = opt(80.0, "deg", "the largest heading deviation of that second search",
                                      lo=0.0, hi=90.0, lo_open=True)

    def for_duties(self) -> Lattice | None:
        """The wider lattice of the second search under the rules, or None when it would be no wider."""
        band, heading = max(self.band_nm, self.duty_band_nm), max(self.max_heading_deg, self.duty_max_heading_deg)
        if band == self.band_nm and heading == self.max_heading_deg:
            return None
        return dataclasses.replace(self, band_nm=band, max_heading_deg=heading)


@dataclass(frozen=True)
class Moves(Settings):
    """The manoeuvres between stages, simulated on the ship model once per ship, speed and lattice."""

    max_turn_deg: float = opt(45.0, "deg", "largest course change within one move", lo=0.0, hi=180.0, lo_open=True)
    max_span: int = opt(8, "stages", "most stages one move may take (a turn that needs more is not in the table)",
                        lo=1, hi=32)
    rudder_deg: float = opt(20.0, "deg", "rudder angle of every turn and counter-turn (a firm helm order within the "
                            "ship's limit)", lo=0.0, hi=35.0, lo_open=True)
    sample_dt_s: float = opt(5.0, "s", "largest interval between a move's samples: the zone-check points and the "
                             "plan's samples (the plan contract asks for at most 10 s)", lo=0.1, hi=10.0)


@dataclass(frozen=True)
class ZoneHandling(Settings):
    """How the recursion treats the targets' zones."""

    clearance_m: float = opt(12.0, "m", "water kept clear outside every zone at the check points (the final re-check "
                             "asks for half of it between samples)", lo=0.0, hi=1000.0)
    penalty_s: float = opt(1e6, "s", "time penalty of a move that enters a zone (the paper's 10^6 s)", lo=1.0,
                           hi=1e9)
    strict: bool = opt(False, "", "forbid moves that enter a zone instead of penalising them")


@dataclass(frozen=True)
class Repair(Settings):
    """The re-check of the chosen path between its check points, and the repairs it triggers."""

    max_repairs: int = opt(10, "", "most re-runs after the final re-check finds the chosen path clipping a zone "
                           "between check points", lo=0, hi=100)


@dataclass
class _Outcome:
    """One search-and-repair run of the planner (under one set of COLREG restrictions)."""

    status: PlanStatus
    message: str
    steps: list
    states: np.ndarray
    controls: np.ndarray
    stage: int
    state: int
    fw: object
    j_dp: float
    complete: bool
    repairs: int
    passes: int
    n_pen: int
    search_s: float


@register
@dataclass(frozen=True)
class DynamicProgramming:
    """Bellman's recursion on a lattice of stages across the initial course line (see docs/dp.md).

    Moves between stages are manoeuvres of the ship model (turns with bounded rudder, speed
    changes with the speed equation), tabulated once per ship, speed and lattice. Every target's
    time-varying zone is checked at each move's arrival node and along the move, at the times the
    ship is there, through ``Problem.margins``; a move that enters a zone costs ``zones.penalty_s`` (or
    is forbidden when ``zones.strict``). The least-J path is traced back, stitched from the moves'
    simulated samples, and re-checked finely; a move that fails that re-check is penalised and
    the recursion is run again (at most ``repair.max_repairs`` times). The stage checks run compiled
    (numba, ``kernel.py``) when numba imports; ``using_kernel("numpy")`` gives the vectorised reference
    (the same plans, tested).
    """

    name = "dp"
    warm_exact = True
    """A warm start (``BoundHint``) changes the solve's time, never its plan: the closed loop does not solve a re-plan
    that failed with one again without it."""
    lattice: Lattice = field(default_factory=Lattice)
    moves: Moves = field(default_factory=Moves)
    zones: ZoneHandling = field(default_factory=ZoneHandling)
    repair: Repair = field(default_factory=Repair)
    kernel: str = field(default="numba", init=False, repr=False, compare=False)
    """Implementation detail, not an option: "numba" (compiled checks where they apply) or "numpy"."""

    @classmethod
    def with_options(cls, **options) -> DynamicProgramming:
        """A planner with flat options (``mesh_nm=2.0`` or ``**{"lattice.mesh_nm": 2.0}``), see ``configure``."""
        return configure(cls, options)

    def using_kernel(self, kernel: str) -> DynamicProgramming:
        """A copy that checks its stages with ``kernel``: "numba" or "numpy" (for tests and benchmarks)."""
        if kernel not in KERNELS:
            raise ValueError(f"kernel must be one of {KERNELS}, not {kernel!r}")
        other = replace(self)
        object.__setattr__(other, "kernel", kernel)
        return other

    @property
    def compiled(self) -> bool:
        """Whether the recursion's stage steps run compiled (numba: ``recursion.pull_stage``)."""
        return self.kernel == "numba" and kernel_available()

    # ------------------------------------------------------------------ pieces, for tests and benchmarks
    def speed_fractions(self, problem) -> tuple[float, ...]:
        """Speed levels of ``problem``'s control set as fractions of V0 (level 0 = 1.0)."""
        levels = self.lattice.speed_levels
        if problem.maneuver is Maneuver.COURSE or levels == 1:
            return (1.0,)
        low = problem.speed_min_ms / problem.speed0_ms
        return tuple(float(f) for f in np.linspace(1.0, low, levels))

    def build_lattice(self, problem):
        """(grid, move table, layout) of this planner for ``problem`` (the table and layout are cached)."""
        lat, mv = self.lattice, self.moves
        rudder = units.deg_to_rad(mv.rudder_deg)
        if rudder > problem.bounds.rudder_max_rad:
            raise ValueError(f"moves.rudder_deg {mv.rudder_deg} exceeds the ship's rudder limit")
        grid = build_grid(problem, lat.mesh_nm, lat.heading_step_deg, lat.band_nm, lat.max_heading_deg,
                          self.speed_fractions(problem))
        table = move_table(problem.ship, grid.dx_m, grid.dy_m, grid.m_max, grid.speeds_ms, rudder,
                           units.deg_to_rad(mv.max_turn_deg), mv.max_span, float(mv.sample_dt_s))
        return grid, table, layout(table, grid.n_lateral, grid.n_headings, grid.n_speeds)

    def checker(self, problem, clearance_m: float | None = None) -> ZoneChecker:
        """The zone checker of the recursion (zones enlarged by ``clearance_m``, default the option's), with the
        compiled kernel's data when it applies."""
        checker = ZoneChecker(problem, self.zones.clearance_m if clearance_m is None else clearance_m)
        checker.kernel = KernelData.make(checker) if self.kernel == "numba" else None
        return checker

    # ------------------------------------------------------------------ the method
    def forward_pass(self, grid, table, lay, checker, penalty, forbidden, bound, speed0_ms, cache, mask=None):
        """One Bellman recursion over the grid (``recursion.forward``); benchmarks/dp_loop_baseline.py
        replaces it with its plain-Python loop and keeps the rest of the search."""
        return forward(grid, table, lay, checker, penalty, forbidden, bound=bound, speed0_ms=speed0_ms, cache=cache,
                       compiled=self.compiled, mask=mask)

    def search(self, problem, grid, table, lay, checker, forbidden, totals, cache=None, mask=None,
               report_failure: bool = True, hint_s: float | None = None) -> tuple:
        """Branch and bound: recursions with growing bounds on J, then one without a bound.

        The bounded passes forbid zone-entering moves: while a penalty-free path exists its J is
        below ``penalty_s``, and every state's least-cost arrival is a penalty-free one when it has
        any, so these passes give the penalty recursion's answer. The last pass, unbounded, uses
        the penalty (or forbids, when ``strict``). With ``report_failure`` False (a restriction level
        the planner leaves for the next one when it finds no penalty-free path, ``solve``) it forbids
        too: by the same argument it gives the penalty pass's path when there is a penalty-free one,
        and otherwise the level fails either way; forbidding, the mask and the zones leave few states
        alive, where the penalty pass judges every state of the lattice (Table 1's re-plans: about 1
        ms against 15-30 ms, decision 51). Such a level also skips the bounded passes after the first: a level
        that fails, fails every one of them, and the unbounded pass forbidding entries gives the least-J
        zone-free path the bounded passes would have found (a bound only prunes states that cannot be on a path
        within it; decision 52). ``hint_s`` (a warm re-plan's ``BoundHint``): the first pass is bounded by it plus
        ``HINT_SLACK``, before the first slack's bound when that is tighter, instead of the slacks' bounds below
        the hint when the hint is above the first (passes that would prune the path it expects). Returns (forward
        result, stage, state, J, passes).
        """
        # the straight run from the start to the last stage (from a start off the route: the stages left plus the
        # way back to the course line, a guide for the bound passes only)
        reach = problem.horizon_m if not (grid.along0_m or grid.cross0_m) else float(grid.along_m(grid.n_stages))
        straight_s = (reach - grid.along0_m + abs(grid.cross0_m)) / problem.speed0_ms
        penalty = math.inf if self.zones.strict else float(self.zones.penalty_s)
        passes = 0
        slacks = [x for x in BOUND_SLACKS if x >= DUTY_SLACK] if mask is not None else list(BOUND_SLACKS)
        bounds = [straight_s * (1.0 + x) for x in slacks]
        if hint_s is not None and math.isfinite(hint_s):  # a warm re-plan: from the J the hint expects
            start = hint_s * (1.0 + HINT_SLACK)
            if start < bounds[0]:
                bounds.insert(0, start)
            elif hint_s > bounds[0]:  # not within the first slack's bound: the bounds below it would fail
                bounds = [start] + [b for b in bounds if b > start]
        early_level = mask is not None and not report_failure  # a restriction level before the last
        if early_level:
            bounds = bounds[:1]  # then straight to the unbounded pass, forbidding: the same optimum (decision 52)
        last = math.inf if early_level else penalty
        for bound in (*bounds, math.inf):
            fw = self.forward_pass(grid, table, lay, checker, math.inf if math.isfinite(bound) else last, forbidden,
                                   bound=bound, speed0_ms=problem.speed0_ms, cache=cache, mask=mask)
            passes += 1
            for key in totals:
                totals[key] += fw.stats[key]
            stage, state, j_dp = final_state(fw, grid, problem.speed0_ms)
            if state >= 0 and j_dp <= bound:
                break
        return fw, stage, state, j_dp, passes

    def _colreg_verdict(self, problem, states, controls, status, msg, dropped):
        """(status, message, audit) of a plan under the colreg policy. With every restriction kept the plan keeps
        the duties (audit "kept"). With some dropped (no lattice path kept them all), the COLREG audit judges the
        plan: compliant (the restrictions are conservative), it keeps its status ("compliant"); otherwise it is
        INFEASIBLE under the rules it breaks, named with the target and the reason ("broken": a path clear of
        every zone that breaks rules; "unjudged" if the audit could not judge it). "" when the path is not
        optimal for the zones."""
        duties = ", ".join(f"{d.target_id}: {d.encounter.value}" for d in problem.duties)
        if not dropped:
            return status, f"{msg}; keeps every COLREG duty ({duties})", "kept"
        not_kept = ", ".join(f"{r.value} (rule {r.rule})" for r in dropped)
        msg = f"{msg}; no lattice path keeps every COLREG duty ({duties}): not kept {not_kept}"
        if status is not PlanStatus.OPTIMAL or len(states) < 2:
            return status, msg, ""
        plan = trajectory_plan(problem, self.name, states, controls[:-1] if len(controls) > 1 else controls, status,
                               0.0)
        # judged from the state the lattice starts in (a start off the route snaps to a lattice heading and level)
        verdict = judge_plan(plan, replace(problem, x0=states[0].copy()))
        status, note = verdict_status(verdict, status)
        if verdict.compliant:
            return status, f"{msg}; {note} all the same", "compliant"
        return status, f"{msg}; {note}", "unjudged" if verdict.error else "broken"

    def _search_and_repair(self, problem, grid, table, lay, checker, fine, totals, cache, mask,
                           report_failure: bool = True, hint_s: float | None = None) -> _Outcome:
        """Branch and bound, then the fine re-check of the chosen path and its repairs (see the class doc).
        ``report_failure``, ``hint_s``: as ``search``'s (False: the outcome is read only if it is OPTIMAL)."""
        forbidden: dict[int, list[np.ndarray]] = {}
        repairs = passes = n_pen = 0
        search_s = 0.0
        clipped: list[int] = []
        while True:
            clock = time.perf_counter()
            fw, stage, state, j_dp, n_pass = self.search(problem, grid, table, lay, checker, forbidden, totals, cache,
                                                         mask, report_failure, hint_s)
            search_s += time.perf_counter() - clock
            passes += n_pass
            complete = state >= 0
            if not complete:  # strict and blocked: show the path to the furthest stage reached
                stage, state, _ = final_state(fw, grid, problem.speed0_ms, furthest_reachable(fw))
            steps = traceback(fw, grid, table, lay, stage, state)
            states, controls = stitch(problem, grid, table, steps)
            if complete and not self.zones.strict:
                n_pen = int(round((float(fw.cost[stage, state]) - float(fw.time[stage, state])) / self.zones.penalty_s))
            if not complete or n_pen:
                break
            # re-check the chosen path between its check points; penalise the moves that clip a zone
            clip_t, clip_j = fine_violations(fine, states, FINE_SPACING_M)
            bad = steps_at(steps, clip_t)
            clipped = sorted({problem.targets[j].id for j in clip_j})
            if not bad or repairs >= self.repair.max_repairs:
                break
            repairs += 1
            for k in bad:
                forbidden.setdefault(steps[k].dest_stage, []).append(
                    np.atleast_1d(edge_id(lay, steps[k].q, steps[k].dest_node)))
        if not complete:
            status = PlanStatus.INFEASIBLE
            why = "clear of every zone" if mask is None else "clear of every zone and keeping the COLREG duties"
            msg = (f"strict: no move sequence {why} reaches the final stage line; the path shown reaches stage "
                   f"{stage} of {grid.n_stages}")
        elif n_pen:
            status = PlanStatus.INFEASIBLE
            msg = f"no penalty-free path on the lattice: the best path has {n_pen} penalised move(s)"
        elif clipped:
            status = PlanStatus.INFEASIBLE
            msg = f"after {repairs} repairs the path still comes within the clearance of targets {clipped}"
        else:
            status, msg = PlanStatus.OPTIMAL, "least-J path on the lattice, clear of every zone"
        return _Outcome(status, msg, steps, states, controls, stage, state, fw, j_dp, complete, repairs, passes,
                        n_pen, search_s)

    def warm_start(self, details: BoundHint | None, dt_s: float) -> BoundHint | None:
        """The warm start of a re-plan ``dt_s`` seconds after the solve whose ``details`` these are (the closed loop,
        ``workbench.sim.replan``): the J that solve found less ``dt_s``, or None."""
        if details is None or not math.isfinite(details.j_s) or details.j_s - dt_s <= 0.0:
            return None
        return BoundHint(details.j_s - dt_s)

    def solve(self, problem) -> Plan:
        return self.solve_with_details(problem)[0]

    def solve_with_details(self, problem, warm: BoundHint | None = None) -> tuple[Plan, BoundHint | None]:
        """(plan, its lattice J as the next re-plan's warm start (``warm_start``), None without a complete path);
        ``warm``: this re-plan's ``BoundHint`` (it sets only the first bound of every search: the same plan)."""
        hint_s = warm.j_s if warm is not None else None
        if self.compiled:
            note_first_compile()  # one line on stderr when numba's cache is empty (a first run after install)
        start = time.perf_counter()
        tables_before = move_table.cache_info().misses
        grid, table, lay = self.build_lattice(problem)
        built = move_table.cache_info().misses > tables_before
        checker = self.checker(problem)
        fine = self.checker(problem, 0.5 * self.zones.clearance_m)  # the final re-check's
        setup_s = time.perf_counter() - start
        totals = {"move_target_checks": 0, "margin_evaluations": 0, "state_target_pairs": 0}
        rule_evaluations = 0
        cache = CheckCache()
        # the COLREG duties (policy colreg): all restrictions first; while no plan clear of every zone keeps them, drop
        # the lowest in workbench.colreg.planning.PRIORITY, and let the audit judge the plan found; if it is not
        # compliant, every duty on the wider lattice of Lattice.for_duties. The first compliant plan is the answer;
        # otherwise the first zone-free one, INFEASIBLE under the rules it breaks
        lattices = [(grid, table, lay)]
        wide = self.lattice.for_duties() if problem.duties else None
        if wide is not None:
            lattices.append(None)  # built only if needed
        levels = [PRIORITY[:k] for k in range(len(PRIORITY), -1, -1)] if problem.duties else [None]
        fallback = None
        widened = False
        skipped = 0
        for li in range(len(lattices)):
            if lattices[li] is None:
                widened = True
                lattices[li] = replace(self, lattice=wide).build_lattice(problem)
                cache = CheckCache()  # keyed by this grid's states
            grid, table, lay = lattices[li]
            memo = RuleMemo(grid.states_per_stage)  # the rule bits of this lattice's states, for all its levels
            mask = None
            tried = levels if li == 0 else levels[:1]  # the wider lattice: every duty kept, or nothing new
            for keep in tried:
                # the last level's outcome is the lattice's answer even when it fails (its message and path are
                # reported); an earlier level's is read only when it is OPTIMAL (search's report_failure)
                final = keep is tried[-1] or not SHORTCUTS
                if mask is not None and not final and mask.same_search(keep):  # the last search again: failed again
                    skipped += 1
                    continue
                if not SHORTCUTS:
                    rule_evaluations += memo.evaluated
                    memo = RuleMemo(grid.states_per_stage)
                mask = RuleMask(problem, grid, table, lay, keep, self.compiled, memo) if keep is not None else None
                out = self._search_and_repair(problem, grid, table, lay, checker, fine, totals, cache, mask, final,
                                              hint_s)
                if out.status is PlanStatus.OPTIMAL:
                    break
            rule_evaluations += memo.evaluated
            status, msg, audit = out.status, out.message, ""
            dropped = PRIORITY[len(keep):] if keep is not None else ()
            if widened:
                msg += (f"; searched again on a lattice {wide.band_nm:g} nm wide each side with headings to "
                        f"{wide.max_heading_deg:g} deg (lattice.duty_band_nm, duty_max_heading_deg): the configured "
                        f"one had no compliant path")
            if keep is not None:
                status, msg, audit = self._colreg_verdict(problem, out.states, out.controls, status, msg, dropped)
            attempt = (out, status, msg, audit, keep, dropped, grid, table, lay)
            if keep is None or status is PlanStatus.OPTIMAL:
                fallback = attempt
                break
            if fallback is None or (fallback[0].status is not PlanStatus.OPTIMAL and out.status is PlanStatus.OPTIMAL):
                fallback = attempt  # the first zone-free plan (INFEASIBLE under the rules), if any
        out, status, msg, audit, keep, dropped, grid, table, lay = fallback
        steps, states, controls = out.steps, out.states, out.controls
        j_dp, complete = out.j_dp, out.complete
        repairs, passes, n_pen, search_s = out.repairs, out.passes, out.n_pen, out.search_s
        if steps and max(abs(st.dest_node - grid.centre) for st in steps) >= grid.centre:
            msg += "; the path reaches the edge of the band (widen band_nm)"
        stats = dict(grid.sizes())
        stats.update(
            moves=table.n_moves, move_samples=int(table.n_samples.sum()), slots_per_group=lay.q_max,
            edges=lay.n_edges * grid.n_stages, passes=passes, repairs=repairs, penalised_moves_on_path=n_pen,
            J_dp_s=j_dp if complete else math.nan, path_moves=len(steps),
            speed_changes=int(sum(table.kind[st.q] == SPEED for st in steps)),
            bound_evaluations=checker.evaluations["bound"], risk_evaluations=checker.evaluations["risk"],
            recheck_evaluations=fine.evaluations["bound"] + fine.evaluations["risk"],
            move_table_built=built and table.source == "built", move_table_source=table.source if built else "memory",
            move_table_build_time_s=table.build_time_s if built else 0.0,
            setup_time_s=setup_s, search_time_s=search_s, **totals,
            # the path's lattice states in time (each move's start, then the last arrival): where a re-plan on the
            # same lattice may take over exactly (workbench.sim)
            node_t_s=[st.t_s for st in steps] + ([float(states[-1, 5])] if steps else []),
        )
        if keep is not None:
            stats.update(colreg_kept=[r.value for r in keep], colreg_not_kept=[r.value for r in dropped],
                         rule_evaluations=rule_evaluations, colreg_levels_skipped=skipped,
                         lattice_widened=widened, colreg_audit=audit,
                         colreg_duties={str(d.target_id): d.encounter.value for d in problem.duties})
        if warm is not None:
            stats.update(warm_bound_s=hint_s)
        plan = trajectory_plan(problem, self.name, states, controls[:-1] if len(controls) > 1 else controls, status,
                               time.perf_counter() - start, message=msg, stats=stats, iterations=passes)
        return plan, (BoundHint(float(j_dp)) if complete and math.isfinite(j_dp) else None)
