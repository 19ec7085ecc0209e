"""The registered planner ``sbmpc``: scenario-based MPC after Johansen, Perez & Cristofaro (2016).

Every decision (``Sbmpc.decide``): the encounters are classified and held (``workbench.colav.EncounterBook``);
each behaviour of the finite set (course offsets x propulsion commands, ``behaviours.py``) is predicted
with the workbench's heading autopilot steering the shared model (``workbench.tracking.batch``: every
behaviour in one batched simulation) against the targets predicted straight; the behaviour of least cost
(``cost.py``) is the course and rpm command until the next decision. ``solve`` rolls the decisions out on
the model (``workbench.colav.rollout``) from the initial state to the stage line.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from workbench.colav import Decision, rollout, rollout_plan
from workbench.colreg.params import ColregParams
from workbench.options import OptionError, configure
from workbench.plan import Plan
from workbench.registry import register
from workbench.tracking.batch import autopilot_for, simulate_closed_loop

from .behaviours import SbmpcMemory, Situation, prepare
from .cost import COLUMNS, total_costs
from .options import Behaviours, Colreg, Deviation, Hazard, Loop, Prediction, Transition

COLREG_PARAMS = ColregParams()
"""The audit's thresholds, used for the classes, the stand-on stage, the bow-crossing distance, the dead band."""


@register
@dataclass(frozen=True)
class Sbmpc:
    """Scenario-based MPC: the least-cost behaviour of a finite set, re-chosen every decision (docs/baselines.md).

    Rolls out its decisions on the model with the autopilot; status FEASIBLE when the rollout reaches the
    stage line (the verifier judges its safety), INFEASIBLE otherwise, and under the colreg policy INFEASIBLE
    when the COLREG audit finds a rule broken (``workbench.colav.rollout_plan``, docs/decisions.md item 47).
    """

    name = "sbmpc"
    behaviours: Behaviours = field(default_factory=Behaviours)
    prediction: Prediction = field(default_factory=Prediction)
    hazard: Hazard = field(default_factory=Hazard)
    colreg: Colreg = field(default_factory=Colreg)
    deviation: Deviation = field(default_factory=Deviation)
    transition: Transition = field(default_factory=Transition)
    loop: Loop = field(default_factory=Loop)

    def __post_init__(self) -> None:
        for what, total, step in (("prediction.horizon_s", self.prediction.horizon_s, self.prediction.step_s),
                                  ("loop.decision_interval_s", self.loop.decision_interval_s,
                                   self.loop.autopilot_dt_s)):
            n = round(total / step)
            if n < 1 or abs(n * step - total) > 1e-9 * total:
                raise OptionError(f"{what} = {total:g} s must be a whole number of steps of {step:g} s")

    @classmethod
    def with_options(cls, **options) -> Sbmpc:
        """A planner with flat options (``kappa=5`` or ``**{"colreg.kappa": 5}``), see ``configure``."""
        return configure(cls, options)

    @property
    def n_steps(self) -> int:
        """Prediction steps N = T / h."""
        return int(round(self.prediction.horizon_s / self.prediction.step_s))

    # ------------------------------------------------------------------ one decision
    def situation(self, problem, own_state, t_s: float, memory: SbmpcMemory | None = None) -> Situation:
        """The prepared situation of a decision (for tests and the benchmark)."""
        return prepare(problem, own_state, t_s, memory, self, COLREG_PARAMS)

    def predict(self, problem, sit: Situation, backend: str = "casadi") -> np.ndarray:
        """Predicted states (N + 1, B, 6) of every behaviour of ``sit``: one batched closed-loop simulation."""
        beh = sit.behaviours
        ap = autopilot_for(problem.ship, self.prediction.step_s)
        x0 = np.broadcast_to(sit.own_state, (beh.n, 6))
        q0 = ap.initial_state(np.full(beh.n, sit.own_state[2]))
        return simulate_closed_loop(problem.ship, ap, x0, q0, sit.psi_ref_rad, beh.rpm, self.n_steps,
                                    backend=backend).states

    def costs(self, problem, sit: Situation, backend: str = "casadi") -> dict:
        """Every cost term (B,) of every behaviour (``cost.COLUMNS``)."""
        states = self.predict(problem, sit, backend) if sit.targets.n else np.broadcast_to(
            sit.own_state, (1, sit.behaviours.n, 6))
        return total_costs(sit, states, self, COLREG_PARAMS)

    def decide(self, problem, own_state, t_s: float, memory: SbmpcMemory | None = None) -> Decision:
        """The behaviour to follow from ``own_state`` (6,) at ``t_s`` (s): a ``Decision`` whose ``memory`` goes
        into the next call. ``problem``: a Problem, or a ``workbench.colav.ProblemLike`` with tracked targets."""
        sit = self.situation(problem, own_state, t_s, memory)
        costs = self.costs(problem, sit)
        beh = sit.behaviours
        i = int(np.argmin(costs["total"]))
        table = {"offset_deg": np.degrees(beh.offset_rad), "speed_ms": beh.speed_ms, "rpm": beh.rpm,
                 **{k: costs[k] for k in COLUMNS}}
        return Decision(float(sit.psi_ref_rad[i]), float(beh.speed_ms[i]), float(beh.rpm[i]), beh.labels[i], i, table,
                        SbmpcMemory(sit.book, float(beh.offset_rad[i]), float(beh.fraction[i])))

    # ------------------------------------------------------------------ the method
    def solve(self, problem) -> Plan:
        start = time.perf_counter()
        ap = autopilot_for(problem.ship, self.loop.autopilot_dt_s)
        run = rollout(problem, self.decide, decision_interval_s=self.loop.decision_interval_s, autopilot=ap)
        used = list(dict.fromkeys(run.behaviours))
        msg = (f"{run.n_decisions} decisions every {self.loop.decision_interval_s:g} s (horizon "
               f"{self.prediction.horizon_s:g} s), {len(used)} behaviours used")
        return rollout_plan(problem, self.name, run, time.perf_counter() - start, stats={"behaviours_used": used},
                            message=msg)
