"""The rollout of a reactive planner: its decisions, followed by the autopilot on the ship model, as a Plan.

From the problem's initial state: every ``decision_interval_s`` the planner's ``decide`` gives a course and an
rpm, and the workbench's heading autopilot (``workbench.tracking.batch``, the Ziegler-Nichols PID of the
tracking loop) steers ``workbench.model.dynamics`` towards that course with that rpm, sampled every
``autopilot.dt_s``; the rudder command is held over each sample, as every plan's controls are. The targets
are the problem's straight lines. The run ends at the first decision on or past the final stage line
(``trajectory_plan`` cuts the plan there) or, unfinished, after ``max_time_factor`` x the straight run's
time + 600 s (as the tracking loop). The state of the controller carries over from one decision to the next.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..plan import Plan, PlanStatus, failed_plan, trajectory_plan
from ..problem import Policy
from ..tracking.batch import Autopilot, simulate_closed_loop
from .decision import Decision

DecideFn = Callable[..., Decision]
"""decide(problem_like, own_state (6,), t_s, memory) -> Decision."""


@dataclass(frozen=True)
class Rollout:
    """A run of decisions: the ship's samples and the decisions that made them (SI units)."""

    states: np.ndarray
    """(n, 6) model states every autopilot sample, from the initial state."""
    controls: np.ndarray
    """(n - 1, 2) rudder (rad) and rpm held from sample k to k + 1."""
    decision_t_s: np.ndarray
    """(m,) times of the decisions."""
    course_cmd_rad: np.ndarray
    rpm_cmd: np.ndarray
    behaviours: tuple[str, ...]
    decide_time_s: np.ndarray
    """(m,) wall time of each ``decide`` call (s)."""
    reached: bool
    """The stage line was reached."""
    notes: tuple[str, ...] = field(default=())

    @property
    def n_decisions(self) -> int:
        return int(self.decision_t_s.size)

    def changes(self) -> int:
        """How many decisions chose a behaviour other than the one before."""
        return int(sum(a != b for a, b in zip(self.behaviours[1:], self.behaviours[:-1], strict=True)))

    def stats(self) -> dict:
        """Summary figures for ``Plan.stats`` (times in ms)."""
        dt = self.decide_time_s * 1e3
        return {"decisions": self.n_decisions, "behaviour_changes": self.changes(),
                "decision_ms_median": float(np.median(dt)) if dt.size else math.nan,
                "decision_ms_max": float(dt.max()) if dt.size else math.nan,
                "notes": sorted(set(self.notes))}


def rollout(problem, decide: DecideFn, *, decision_interval_s: float, autopilot: Autopilot,
            max_time_factor: float = 2.0) -> Rollout:
    """Run ``decide`` every ``decision_interval_s`` (s, a whole number of autopilot samples) from ``problem.x0``."""
    steps = int(round(decision_interval_s / autopilot.dt_s))
    if steps < 1 or abs(steps * autopilot.dt_s - decision_interval_s) > 1e-9:
        raise ValueError(f"decision interval {decision_interval_s} s is not a whole number of autopilot samples "
                         f"({autopilot.dt_s} s)")
    t_end = float(problem.x0[5]) + max_time_factor * problem.horizon_m / problem.speed0_ms + 600.0
    x = np.array(problem.x0, dtype=float)
    q = Autopilot.initial_state(x[2], float(problem.u0[0]))
    states, controls = [x[None, :]], []
    times, courses, rpms, labels, clocks, notes = [], [], [], [], [], []
    memory, reached = None, False
    while True:
        if problem.along_track(x[0], x[1]) >= problem.horizon_m:
            reached = True
            break
        if x[5] > t_end or not np.all(np.isfinite(x)):
            break
        clock = time.perf_counter()
        decision = decide(problem, x, float(x[5]), memory)
        clocks.append(time.perf_counter() - clock)
        memory = decision.memory
        times.append(float(x[5]))
        courses.append(decision.course_rad)
        rpms.append(decision.rpm)
        labels.append(decision.behaviour)
        if decision.note:
            notes.append(decision.note)
        run = simulate_closed_loop(problem.ship, autopilot, x[None, :], q[None, :], decision.course_rad, decision.rpm,
                                   steps)
        states.append(run.states[1:, 0])
        controls.append(np.column_stack([run.rudder_rad[:, 0], np.full(steps, decision.rpm)]))
        x, q = run.states[-1, 0], run.pid[-1, 0]
    return Rollout(np.vstack(states), np.vstack(controls) if controls else np.zeros((0, 2)), np.array(times),
                   np.array(courses), np.array(rpms), tuple(labels), np.array(clocks), reached, tuple(notes))


def rollout_plan(problem, method: str, run: Rollout, solve_time_s: float, stats: dict | None = None,
                 message: str = "") -> Plan:
    """The rollout as a Plan: FEASIBLE when it reached the stage line (the verifier judges its safety),
    INFEASIBLE when it did not, FAILED when it has no finite trajectory. Under the colreg policy the COLREG audit
    has the last word, as for the other planners (``colreg.verdict.rules_status``): a rollout with findings is
    INFEASIBLE under the rules, its message naming each rule, target and reason."""
    if run.states.shape[0] < 2 or not np.all(np.isfinite(run.states)):
        return failed_plan(problem, method, message or "the rollout has no finite trajectory", solve_time_s)
    status = PlanStatus.FEASIBLE if run.reached else PlanStatus.INFEASIBLE
    if not run.reached:
        message = (message + "; " if message else "") + f"stage line not reached by t = {run.states[-1, 5]:.0f} s"
    plan = trajectory_plan(problem, method, run.states, run.controls, status, solve_time_s, message=message,
                           iterations=run.n_decisions, stats={**run.stats(), **(stats or {})})
    if status is PlanStatus.FEASIBLE and getattr(problem, "policy", None) is Policy.COLREG:
        from ..colreg.verdict import rules_status

        status, note = rules_status(plan, problem)
        plan = dataclasses.replace(plan, status=status, message=f"{plan.message}; {note}" if plan.message else note)
    return plan
