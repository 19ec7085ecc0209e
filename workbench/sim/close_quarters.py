"""Close quarters: the own ship inside a track's zone at a re-plan, and what the loop does then.

A zone is the region the plans keep out of (the risk-scaled ship shape and, under ``colreg``, the Ds circle).
The tracks lag a target that acts (a turn shows in the track a minute or more after it began), so a target that
gives way, or turns at random, can bring the own ship inside her zone. No plan can then start clear of it: the
lattice and the NLP both need a start outside every zone. The loop used to refuse such a re-plan, and the own
ship held the plan that had led her in until she was out again (``ReplanSettings.close_quarters`` = "refuse",
kept as an option).

A mate at close quarters does not hold on: she takes the action that best avoids collision (rules 2(b), 8(e),
17(b)), then returns to her passage plan. With ``close_quarters`` = "vo" (the default) the loop does the same in
two layers, as hybrid collision-avoidance systems do (a passage planner above, a reactive layer below). While the
own ship is inside some track's zone, every re-plan is a decision of the ``vo`` method (issue 18's
velocity-obstacle baseline, called through its ordinary ``decide``: no second planner is written for it). The
autopilot follows its course and speed until the next decision, at least every ``run.REACTIVE_EVERY_S``. The
velocity obstacle keeps the rules where it can and otherwise takes the velocity of largest clearance. The first
re-plan that starts outside every zone is the planner's again, and its plan is taken if it is clear of the
predicted zones, even when its own audit finds a rule broken (``Replanner._accept``): the decision it replaces is
no passage plan. docs/decisions.md item 53 has the measurements.

The episode may also begin before the zone (``ReplanSettings.imminent_s``, 240 s by default; decision 54): a re-plan
whose planner finds no clear plan while the plan to be followed enters some track's zone within that time
(``zones_entered``) is a decision too. The planner's clear plan is never overruled.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..problem import Problem, start_margins

CLOSE_QUARTERS = ("refuse", "vo")
"""``ReplanSettings.close_quarters``: refuse the re-plan (the current plan is kept), or decide with ``vo``."""


def zones_holding_start(problem: Problem) -> list[int]:
    """Ids of the targets whose zone holds the own ship's initial state (judged at her true heading and speed)."""
    if not problem.n_targets:
        return []
    return [int(problem.targets[j].id) for j in np.flatnonzero(start_margins(problem) < 0.0)]


def reactive_layer(name: str) -> Any:
    """The method that decides at close quarters (a registered method with ``decide``), with its defaults."""
    from ..registry import get_method

    method = get_method(name)
    if not callable(getattr(method, "decide", None)):
        raise ValueError(f"close quarters: method {name!r} has no decide(); it cannot be the reactive layer")
    return method


def window_margins(problem: Problem, plan_rel, t_from: float = 0.0, t_to: float = math.inf) -> np.ndarray:
    """Implicit zone margins (n, J) (dimensionless, < 0 inside) of a plan's samples (``workbench.plan.Plan``, times
    relative to the problem's 0) between t_from and t_to against the problem's J targets; (0, J) without samples
    there."""
    if not problem.n_targets or plan_rel.n_samples == 0:
        return np.zeros((0, problem.n_targets))
    sel = (plan_rel.t_s >= t_from - 1e-9) & (plan_rel.t_s <= t_to + 1e-9)
    if not sel.any():
        return np.zeros((0, problem.n_targets))
    return problem.margins(plan_rel.t_s[sel], plan_rel.x_m[sel], plan_rel.y_m[sel], plan_rel.psi_rad[sel],
                           plan_rel.v_m_s[sel])


def zones_entered(problem: Problem, plan_rel, within_s: float) -> list[int]:
    """Ids of the targets whose zone a plan (``workbench.plan.Plan``, times relative to the problem's 0) enters
    between 0 and ``within_s`` seconds."""
    g = window_margins(problem, plan_rel, 0.0, within_s)
    if g.size == 0:
        return []
    return [int(problem.targets[j].id) for j in np.flatnonzero(g.min(axis=0) < 0.0)]


def note(ids: list[int], method: str, decision: str, why: str = "") -> str:
    """The event log's words for a close-quarters decision of ``method``: inside the zones of ``ids``, or ``why``."""
    which = ", ".join(str(i) for i in ids)
    return f"close quarters ({why or f'inside the zone of target {which}'}): {method} decided {decision}"
