"""The registered planner ``vo``: velocity obstacles with COLREG constraints after Kuwata et al. (2014).

Every decision (``VelocityObstacles.decide``), from the own ship's present state:

1. the encounters are classified and held (``workbench.colav.EncounterBook``, the audit's classes);
2. the candidates: headings within what the ship can turn through in one decision interval at her steady
   yaw-rate limit (``Problem.bounds.yaw_rate_max_rad_s``), at most ``candidates.max_turn_deg``, every
   ``heading_step_deg``, plus the desired heading if it is inside; speeds: the nominal one for a ``course``
   problem, else ``speed_levels`` commands across what the speed equation reaches in one interval with the
   control set's lowest and highest rpm (T2 dV/dt = k2 n - V);
3. a candidate is admissible when it is outside every target's velocity obstacle (``obstacles.py``), outside
   the COLREG half-plane of every target to be passed on the own ship's port side (``keep_port``), and, for a
   target with ``no_port_turn``, not a heading to port of the initial course that brings her within her
   closest range so far plus a margin: the command, and the heading the autopilot will sail to it (its
   overshoot and the turn in hand, ``overshoot.py``), must stay to starboard of the initial course, or, if no
   candidate can keep the sailed heading there, within 0.5 deg of the most starboard one. A stand-on target
   before her stage has no obstacle (rule 17(a): hold course and speed); after it her obstacle applies, and
   the no-port-turn rule (17(c));
4. the admissible candidate closest to the desired velocity (the nominal speed along the course back to the
   course line, ``workbench.colav.guidance``) is the command. If none is admissible the COLREG constraints are
   dropped (safety first: the closest velocity outside every obstacle); if every candidate is in an obstacle,
   the one with the largest clearance min_i d_min / R_i. (Keeping the rules while the entry into an obstacle
   is still minutes ahead was tried: Table 1 in restricted visibility then entered three zones.)

``solve`` rolls the decisions out on the model with the autopilot (``workbench.colav.rollout``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from workbench import units
from workbench.colav import Decision, EncounterBook, TargetSnapshot, rollout, rollout_plan
from workbench.colav.guidance import nominal_course, speed_rpm
from workbench.colreg.params import ColregParams
from workbench.options import OptionError, configure
from workbench.plan import Plan
from workbench.problem import Maneuver
from workbench.registry import register
from workbench.tracking.batch import autopilot_for

from .obstacles import closest_approach, starboard_pass
from .options import Candidates, Colreg, Loop, Obstacles
from .overshoot import lowest_heading

COLREG_PARAMS = ColregParams()
"""The audit's thresholds (classes, stand-on stage, dead band)."""
SWING_TOLERANCE_DEG = 0.5
"""When every candidate's sailed heading goes to port of the initial course (a swing already in hand), the ones
within this of the most starboard are allowed."""


@dataclass(frozen=True)
class VoMemory:
    """What one decision passes to the next: the encounter book."""

    book: EncounterBook = field(default_factory=EncounterBook)


def _offsets(half_width: float, step: float) -> np.ndarray:
    """0, +step, -step, ... up to +-half_width (rad)."""
    n = int(math.floor(half_width / step + 1e-9))
    out = [0.0]
    for k in range(1, n + 1):
        out += [k * step, -k * step]
    return np.array(out)


@register
@dataclass(frozen=True)
class VelocityObstacles:
    """Velocity obstacles with COLREG constraints: the reachable velocity closest to the desired one outside every
    obstacle and forbidden half-plane, re-chosen every decision (docs/baselines.md).

    Rolls out its decisions on the model with the autopilot; status FEASIBLE when the rollout reaches the
    stage line (the verifier judges its safety), INFEASIBLE otherwise, and under the colreg policy INFEASIBLE
    when the COLREG audit finds a rule broken (``workbench.colav.rollout_plan``, docs/decisions.md item 47).
    """

    name = "vo"
    candidates: Candidates = field(default_factory=Candidates)
    obstacles: Obstacles = field(default_factory=Obstacles)
    colreg: Colreg = field(default_factory=Colreg)
    loop: Loop = field(default_factory=Loop)

    def __post_init__(self) -> None:
        n = round(self.loop.decision_interval_s / self.loop.autopilot_dt_s)
        if n < 1 or abs(n * self.loop.autopilot_dt_s - self.loop.decision_interval_s) > 1e-9:
            raise OptionError(f"loop.decision_interval_s = {self.loop.decision_interval_s:g} s must be a whole number "
                              f"of autopilot samples of {self.loop.autopilot_dt_s:g} s")

    @classmethod
    def with_options(cls, **options) -> VelocityObstacles:
        """A planner with flat options (``time_horizon_s=600`` or ``**{"obstacles.time_horizon_s": 600}``)."""
        return configure(cls, options)

    # ------------------------------------------------------------------ one decision
    def candidate_set(self, problem, own_state) -> tuple[np.ndarray, np.ndarray]:
        """(headings (K,) rad, speeds (K,) m/s) reachable from ``own_state`` in one decision interval."""
        psi, v = float(own_state[2]), float(own_state[4])
        dt = self.loop.decision_interval_s
        half = min(units.deg_to_rad(self.candidates.max_turn_deg), problem.bounds.yaw_rate_max_rad_s * dt)
        heads = psi + _offsets(half, units.deg_to_rad(self.candidates.heading_step_deg))
        lo, hi = problem.speed_range_ms
        if problem.maneuver is Maneuver.COURSE or self.candidates.speed_levels == 1:
            speeds = np.array([problem.speed0_ms])
        else:
            reach = 1.0 - math.exp(-dt / problem.ship.T2_s)
            speeds = np.linspace(min(hi, max(lo, v + (hi - v) * reach)), max(lo, v + (lo - v) * reach),
                                 self.candidates.speed_levels)
        h, s = np.meshgrid(heads, speeds, indexing="ij")
        return h.reshape(-1), s.reshape(-1)

    def decide(self, problem, own_state, t_s: float, memory: VoMemory | None = None) -> Decision:
        """The velocity to follow from ``own_state`` (6,) at ``t_s`` (s): a ``Decision`` whose ``memory`` goes into
        the next call. ``problem``: a Problem, or a ``workbench.colav.ProblemLike`` with tracked targets."""
        memory = memory or VoMemory()
        x = np.asarray(own_state, dtype=float)
        tg = TargetSnapshot.of(problem, t_s, self.obstacles.radius_factor)
        book = memory.book.update(tg, x, ds_m=problem.ds_m, visibility=problem.scenario.conditions.visibility,
                                  params=COLREG_PARAMS)
        chi_d = nominal_course(problem, x[0], x[1], units.nm_to_m(self.loop.lookahead_nm))
        heads, speeds = self.candidate_set(problem, x)
        chi_d_near = x[2] + float(units.wrap_pi(chi_d - x[2]))
        if abs(chi_d_near - x[2]) <= abs(heads - x[2]).max():  # the desired heading itself, if reachable
            heads, speeds = np.append(heads, np.full(np.unique(speeds).size, chi_d_near)), np.append(
                speeds, np.unique(speeds)[::-1])
        v = np.column_stack([speeds * np.sin(heads), speeds * np.cos(heads)])
        v_des = problem.speed0_ms * np.array([math.sin(chi_d), math.cos(chi_d)])
        cost = np.hypot(v[:, 0] - v_des[0], v[:, 1] - v_des[1])
        table = self._assess(problem, tg, book, x, heads, v)
        i, note = self._choose(cost, table)
        table.update(heading_deg=np.degrees(heads), speed_ms=speeds, cost_ms=cost)
        rpm = float(speed_rpm(problem, speeds[i]))
        label = f"{np.degrees(units.wrap_pi(heads[i] - problem.course0_rad)):+.0f} deg, {speeds[i]:.2f} m/s"
        return Decision(float(heads[i]), float(speeds[i]), rpm, label, i, table, VoMemory(book), note)

    def _assess(self, problem, tg: TargetSnapshot, book: EncounterBook, x, heads, v) -> dict:
        """Per candidate (K,): in an obstacle, forbidden by a COLREG rule, and the smallest d_min / R."""
        k = heads.size
        if tg.n == 0:
            none = np.zeros(k, dtype=bool)
            return {"in_obstacle": none, "colreg_forbidden": none.copy(), "clearance": np.full(k, np.inf)}
        p = np.column_stack([tg.x_m - x[0], tg.y_m - x[1]])
        vt = np.column_stack([tg.vx_ms, tg.vy_ms])
        d_min, approaching = closest_approach(p, vt, v, self.obstacles.time_horizon_s)
        ratio = np.where(book.standing_on, np.inf, d_min / tg.radius_m)
        in_vo = (ratio < 1.0).any(axis=1)
        forbidden = np.zeros(k, dtype=bool)
        if self.colreg.rules:
            side = approaching & starboard_pass(p, vt, v) & book.keep_port
            port = self._port_headings(problem, x, heads)
            closer = d_min < book.closest_m + self.colreg.closer_margin_ds * problem.ds_m
            forbidden = (side | (port[:, None] & closer & book.no_port_turn)).any(axis=1)
        return {"in_obstacle": in_vo, "colreg_forbidden": forbidden, "clearance": ratio.min(axis=1)}

    def _port_headings(self, problem, x, heads) -> np.ndarray:
        """Bool (K,): the candidate heads to port of the initial course, or the heading the autopilot sails to it
        does, by more than the most starboard candidate's (the audit's 2 deg dead band is the margin)."""
        sailed = lowest_heading(problem.ship, self.loop.autopilot_dt_s, float(x[2]), float(x[3]), heads)
        low = units.wrap_pi(sailed - problem.course0_rad)
        bound = min(0.0, float(low.max()) - units.deg_to_rad(SWING_TOLERANCE_DEG))
        return (units.wrap_pi(heads - problem.course0_rad) < 0.0) | (low < bound)

    @staticmethod
    def _choose(cost: np.ndarray, table: dict) -> tuple[int, str]:
        """The chosen candidate and a note on any fallback taken: (1) admissible, closest to the desired velocity;
        (2) the rules dropped (safety first): outside every obstacle, closest to the desired velocity; (3) the
        largest clearance min_i d_min / R_i, the closest to the desired velocity among equals."""
        ok = ~table["in_obstacle"] & ~table["colreg_forbidden"]
        if ok.any():
            return int(np.argmin(np.where(ok, cost, np.inf))), ""
        safe = ~table["in_obstacle"]
        if safe.any():
            return int(np.argmin(np.where(safe, cost, np.inf))), "COLREG constraints dropped: no admissible velocity"
        clearance = table["clearance"]
        near = clearance >= clearance.max() * (1.0 - 1e-9)
        return int(np.argmin(np.where(near, cost, np.inf))), "no velocity outside the obstacles: largest clearance"

    # ------------------------------------------------------------------ the method
    def solve(self, problem) -> Plan:
        start = time.perf_counter()
        ap = autopilot_for(problem.ship, self.loop.autopilot_dt_s)
        run = rollout(problem, self.decide, decision_interval_s=self.loop.decision_interval_s, autopilot=ap)
        notes = sorted(set(run.notes))
        msg = (f"{run.n_decisions} decisions every {self.loop.decision_interval_s:g} s (obstacle horizon "
               f"{self.obstacles.time_horizon_s:g} s)" + (f"; {'; '.join(notes)}" if notes else ""))
        return rollout_plan(problem, self.name, run, time.perf_counter() - start, message=msg)
