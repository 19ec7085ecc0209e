"""The registered methods ``collocation`` and ``shooting``: options, the solve loop, the plan.

Solve loop (both methods):

1. get the built transcription for the structure (cached: grid, target count, slots, options);
2. the initial guess: ``init="straight"`` (cold) or ``init="dp"`` (the DP plan; falls back to the
   straight guess, and says so, if the DP gives no trajectory);
3. fill the zone slots from the guess (``slots``) and solve with IPOPT; if that solve fails, solve again
   from the same guess with the fallback settings (``transcription.FALLBACK``, ``fallbacks`` in stats);
4. refill the slots if the solution came near a target that had none, and re-solve warm from the
   solution and its multipliers (``Transcription.solve(..., warm=True)``);
5. simulate the model with the optimal piecewise-constant controls on a grid of at most
   ``sample_dt_s`` that refines the control intervals (the Plan; the NLP's states are compared with
   it in ``stats``), and check it with the verifier; if a zone is entered between the NLP's points,
   raise that target's back-off at the points within one interval of the entry, by the certified depth
   plus ``repair_margin_m``, and re-solve warm from the solution and its multipliers (at most
   ``max_rounds`` solves in all, the fallback and refills included);
6. the status from IPOPT's return status (``status``), downgraded to INFEASIBLE if the verifier still
   finds a zone entered; costates and the Hamiltonian from the multipliers (``certificate``).

With ``ipopt.max_wall_time`` set (the closed loop sets it to its re-plan budget) no refill or repair round starts
after that long. A warm re-plan (``solve_with_details(problem, warm=...)``, methods/ocp/warm.py) solves first with
the re-plan variant (``transcription.REPLAN``: at most 60 iterations) and stops there if that does not converge.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import MISSING, dataclass, field, fields, replace
from typing import Any, ClassVar

import numpy as np

from workbench.colreg.verdict import RulesVerdict, judge_plan, verdict_status
from workbench.errors import CacheError
from workbench.jit import LOG as JIT_LOG
from workbench.jit import JitError, compiled_nlp
from workbench.jit import available as jit_available
from workbench.model import simulate
from workbench.options import OptionError, Settings, check_value, configure, opt
from workbench.plan import Plan, PlanStatus, failed_plan, trajectory_plan
from workbench.problem import Policy
from workbench.registry import has_method, register
from workbench.verify import ZoneEntry, verify

from .certificate import active_path_times, hamiltonian
from .collocation import SCHEMES, build_collocation
from .duties import SETTLE_INTERVALS, dp_course_bounds, duty_bounds, point_bounds
from .guess import dp_guess, dp_plan, straight_guess
from .ship_ocp import (
    ball_parameters,
    bounds,
    global_parameters,
    has_rings,
    ship_model,
    ship_model_key,
    target_parameters,
)
from .shooting import build_shooting
from .slots import assign_slots, refill
from .status import dynamics_defects, plan_status, status_note, violation_message, zone_penetrations
from .transcription import Bounds, cached
from .warm import WarmStart, shifted_start

INITS = ("straight", "dp")
JIT_MODES = ("auto", "on", "off", "nlp")
_NLP_FAILED: dict[tuple, str] = {}
"""Transcription keys whose whole-NLP compilation failed in this process (jit="nlp" takes auto's route for them)."""
RESIM_STEP_S = 1.0
"""Largest RK4 step (s) of the re-simulation that produces the plan's samples."""


@dataclass(frozen=True)
class SolveDetails:
    """The last NLP solve behind a plan: the transcription, IPOPT's result, the parameter vector P, the
    global parameters p (n_params,) and the slot assignment (None without targets)."""

    transcription: Any
    result: Any
    P: np.ndarray
    p: np.ndarray
    assignment: Any
    course_bounds: Any = None
    """Under the colreg policy: the ``CourseBounds`` the solve imposed (None: none), for a warm re-plan."""
    duties: tuple = ()
    """((target id, encounter value), ...) of the problem the course bounds were made for."""


@dataclass(frozen=True)
class Grid(Settings):
    """The time grid: control intervals of the NLP and the plan's output sampling."""

    n_intervals: int = opt(100, "", "control intervals N (equal length t_f / N; the control is constant on each)",
                           lo=2, hi=2000)
    sample_dt_s: float = opt(10.0, "s", "largest interval between the plan's samples (re-simulated with the optimal "
                             "controls; the plan contract asks for at most 10 s)", lo=0.1, hi=10.0)


@dataclass(frozen=True)
class CollocationGrid(Grid):
    """The time grid and the collocation polynomial of each interval."""

    degree: int = opt(3, "", "degree d of the collocation polynomial (d points per interval)", lo=1, hi=9)
    scheme: str = opt("legendre", "", "collocation points: legendre (Gauss, order 2d) or radau (Radau IIA, order "
                      "2d - 1)", choices=SCHEMES)


@dataclass(frozen=True)
class ShootingGrid(Grid):
    """The time grid and the integrator of each interval."""

    rk4_steps: int = opt(4, "", "classical RK4 steps per control interval (their intermediate states carry path "
                         "constraints too)", lo=1, hi=50)


NEAR_M_DOC = "a target gets a slot at a point if the guess passes within this distance of her containing circle"
"""The description of ``zones.near_m`` (``ZoneModel`` and collocation's ``CollocationZoneModel``)."""


@dataclass(frozen=True)
class ZoneModel(Settings):
    """How the targets' zones enter the NLP (see smooth_zones and slots)."""

    backoff_m: float = opt(5.0, "m", "metric back-off of every zone constraint at the NLP's points (g >= b |grad g|): "
                           "room for the path between points", lo=0.0, hi=1000.0)
    lipschitz: float = opt(0.0, "", "extra back-off per metre of relative motion to the neighbouring points (0.5 makes "
                           "straight relative segments provably clear; 0 relies on the repairs)", lo=0.0, hi=10.0)
    corner_smoothing_m: float = opt(4.0, "m", "delta of the conservative corner smoothing of the hexagon and the "
                                    "parabola (the smoothed zone is up to 3.5 delta larger at the hexagon's tips)",
                                    lo=0.0, hi=100.0, lo_open=True)
    slots: int = opt(2, "", "full zone constraints per path point (its nearest targets)", lo=1, hi=16)
    cheap_slots: int = opt(2, "", "cheap conservative bounds (containing circles) per path point for the next-nearest "
                           "targets", lo=0, hi=16)
    near_m: float = opt(3000.0, "m", NEAR_M_DOC, lo=0.0, hi=1e5, lo_open=True)


@dataclass(frozen=True)
class CollocationZoneModel(ZoneModel):
    """``ZoneModel`` with collocation's slot distance: 2,000 m, measured on every bundled scenario and shape
    (docs/decisions.md item 43); shooting keeps 3,000 m (not measured there: one coarse 34-target case moved to
    another local optimum)."""

    near_m: float = opt(2000.0, "m", NEAR_M_DOC, lo=0.0, hi=1e5, lo_open=True)


@dataclass(frozen=True)
class RepairLoop(Settings):
    """The solve loop around IPOPT: fallback, slot refills and verifier-driven back-off repairs."""

    max_rounds: int = opt(4, "", "most IPOPT solves per plan: the first, its fallback, slot refills and back-off "
                          "repairs", lo=1, hi=20)
    repair_margin_m: float = opt(2.0, "m", "added to a target's back-off beyond the depth by which the verifier found "
                                 "her zone entered", lo=0.0, hi=100.0)


IPOPT_OPTIONS = {"max_iter": 500, "tol": 1e-7}
"""The IPOPT settings a method passes on by default, on top of ``transcription.IPOPT_DEFAULTS``. tol 1e-7 on the
scaled NLP (objective in ks, states scaled to order 1): with the multipliers' full steps 1e-6 stopped 0.03-0.06 s
above the analytic optimum of the no-target problem; 1e-7 stops within 5 ms of it (docs/decisions.md)."""


@dataclass(frozen=True)
class _OcpMethod:
    """Options shared by the CasADi transcriptions (see docs/ocp.md)."""

    name: ClassVar[str] = ""
    grid: Grid = field(default_factory=Grid)
    zones: ZoneModel = field(default_factory=ZoneModel)
    repair: RepairLoop = field(default_factory=RepairLoop)
    init: str = field(default="dp", metadata={"unit": "", "doc": "initial guess: dp (the DP plan, which also fixes the "
                      "side on which each target is passed) or straight (hold course and speed; cold start)",
                                               "choices": INITS})
    final_course: bool = field(default=False, metadata={"unit": "", "doc": "also require the initial course at the "
                                                        "final stage line"})
    jit: str = field(default="auto", metadata={"unit": "", "doc": "compile the full zone constraint to C, once per "
                     "machine, cached in the user's cache folder: auto (if a C compiler is on PATH; interpret with a "
                     "warning if compiling fails), on (a failure gives a FAILED plan naming it), off (interpret, "
                     "4-6x slower per iteration) or nlp (the whole NLP with its derivatives compiled, once per machine "
                     "and NLP structure: about 15 s at 40 intervals, then about 1.7x faster per iteration than auto; "
                     "for the closed loop, which solves one structure many times; auto's route if it fails)",
                     "choices": JIT_MODES})
    ipopt: Mapping[str, Any] = field(default_factory=lambda: dict(IPOPT_OPTIONS), metadata={
        "unit": "", "doc": "IPOPT settings passed on (ipopt.NAME=VALUE), over transcription.IPOPT_DEFAULTS"})

    @classmethod
    def with_options(cls, **options):
        """A planner with flat options (``n_intervals=20`` or ``**{"grid.n_intervals": 20}``), see ``configure``."""
        return configure(cls, options)

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.default is not MISSING and f.metadata:  # the method-level options (the groups check themselves)
                check_value(f.name, getattr(self, f.name), f.default, f.metadata)
        for key, value in self.ipopt.items():
            if isinstance(value, float) and not math.isfinite(value):
                raise OptionError(f"ipopt.{key}: must be a finite number, not {value!r}")

    # ------------------------------------------------------------------ structure
    def ipopt_options(self) -> dict[str, Any]:
        """IPOPT options of this method (added to transcription.IPOPT_DEFAULTS)."""
        return dict(self.ipopt)

    def _settings(self) -> tuple:
        raise NotImplementedError

    def _build(self, model):
        raise NotImplementedError

    def transcription(self, problem):
        """(transcription, built_now) for ``problem``'s structure, from the module cache."""
        return self._transcription(problem)[:2]

    def _transcription(self, problem):
        """(transcription, built_now, this call's jit record: compiled_now only where it compiled)."""
        fallback = ""
        if self.jit == "nlp":
            out = self._nlp_transcription(problem)
            if isinstance(out, tuple):
                return out
            fallback = out
        jit = "auto" if self.jit == "nlp" else self.jit
        jit = "off" if jit == "auto" and not jit_available() else jit
        model = self._model(problem, jit)
        tr, built = cached(self._key(model.key), lambda: self._build(model))
        return tr, built, dict(model.jit_info, **({"nlp_fallback": fallback} if fallback else {}))

    def _model_args(self, problem, jit: str) -> tuple:
        zm = self.zones
        return (problem.n_targets, problem.scale, self.final_course, zm.slots, zm.cheap_slots, jit, has_rings(problem),
                problem.policy is Policy.COLREG, problem.growth is not None)

    def _model(self, problem, jit: str):
        return ship_model(*self._model_args(problem, jit))

    def _key(self, model_key: tuple) -> tuple:
        return (self.name, self._settings(), self.grid.n_intervals, model_key,
                tuple(sorted(self.ipopt_options().items())))

    def _nlp_transcription(self, problem):
        """jit="nlp": (transcription, built_now, record) with the whole NLP compiled (``workbench.jit.compiled_nlp``;
        the zone constraint inlined, interpreted nowhere), or the reason it could not be (auto's route follows)."""
        if not jit_available():
            return "no C compiler (cc, gcc or clang) on PATH"
        key = (*self._key(ship_model_key(*self._model_args(problem, "off"))), "nlp")
        if key in _NLP_FAILED:
            return _NLP_FAILED[key]

        def build():  # the model is built only with the NLP (a re-plan on the cached NLP builds nothing)
            tr = self._build(self._model(problem, "off"))
            n = problem.n_targets
            label = f"{self.name} NLP ({self.grid.n_intervals} intervals, {n} target{'' if n == 1 else 's'})"
            library, record = compiled_nlp(tr.nlp, tr.solver, label)
            tr.attach_library(library)
            tr.info["nlp_jit"] = record
            return tr

        try:
            tr, built = cached(key, build)
        except (JitError, CacheError, OSError, RuntimeError) as exc:
            reason = (str(exc).strip().splitlines() or [type(exc).__name__])[-1][:300]
            if not isinstance(exc, CacheError):
                _NLP_FAILED[key] = reason
            JIT_LOG.warning("could not compile the %s NLP (%s); compiling its zone constraint only", self.name, reason)
            return reason
        record = dict(tr.info["nlp_jit"])
        if not built:
            record.update(compiled_now=False, compile_time_s=0.0, time_s=0.0)
        return tr, built, record

    # ------------------------------------------------------------------ the method
    def solve(self, problem) -> Plan:
        """Plan for ``problem`` (see the module docstring); never raises for a valid problem."""
        return self.solve_with_details(problem)[0]

    def warm_start(self, details: SolveDetails | None, dt_s: float) -> WarmStart | None:
        """The start of a re-plan ``dt_s`` seconds after the solve ``details`` describes (``warm.shifted_start``), or
        None; the closed loop (``workbench.sim``) passes it to ``solve_with_details(problem, warm=...)``."""
        return shifted_start(details, dt_s) if details is not None else None

    def _start(self, problem, tr, warm: WarmStart | None, stats: dict[str, Any]) -> tuple[Any, str, Bounds, Any]:
        """(initial guess, its note, the bounds, the course bounds placed: ``_duty_bounds``): the method's own guess or
        a warm re-plan's (warm.py), and under the colreg policy the duty bounds from the DP plan (duties.py)."""
        if warm is None:
            guess, init_note = self._guess(problem, stats)
        else:  # a warm re-plan (warm.py)
            guess, init_note = warm.guess, ""
            stats.update(init="warm", init_source=warm.source, init_time_s=0.0)
        b = bounds(problem, guess.T_s)
        placed = None
        if problem.policy is Policy.COLREG:
            b, duty_note, placed = self._duty_bounds(problem, tr, guess, b, stats, warm)
            init_note = "; ".join(n for n in (init_note, duty_note) if n)
        return guess, init_note, b, placed

    def solve_with_details(self, problem, warm: WarmStart | None = None) -> tuple[Plan, SolveDetails | None]:
        """(plan, the last NLP solve's internals, or None when no NLP was solved), for tests, benchmarks and warm
        re-plans: ``warm`` (``warm.WarmStart``, e.g. ``warm.shifted_start`` of the previous solve's details) replaces
        the initial guess, and its multipliers, when their sizes are this NLP's, start the first solve warm."""
        start = time.perf_counter()
        try:
            tr, built, jit_info = self._transcription(problem)
        except Exception as exc:  # noqa: BLE001 - a build failure is a FAILED plan, not a crash
            return failed_plan(problem, self.name, f"could not build the NLP: {type(exc).__name__}: {exc}",
                               time.perf_counter() - start), None
        # the NLP's build and the zone constraint's code generation, checks, compilation and loading (jit.py)
        build_time = (tr.build_time_s if built else 0.0) + float(jit_info.get("time_s", 0.0))
        stats: dict[str, Any] = {
            "transcription": tr.kind, "settings": dict(tr.settings), "n_intervals": tr.n_intervals,
            "n_variables": tr.n_w, "n_constraints": tr.n_g, "n_path_points": tr.n_path_points,
            "solver_built": built, "transcription_build_time_s": tr.build_time_s, "maneuver": problem.maneuver.value,
            "jit": jit_info,
        }
        guess, init_note, b, placed = self._start(problem, tr, warm, stats)
        p = global_parameters(problem, self.zones.corner_smoothing_m, guess.T_s, self.zones.lipschitz)
        backoff = np.full(problem.n_targets, float(self.zones.backoff_m))
        q = target_parameters(problem, backoff, self.zones.corner_smoothing_m, ring=has_rings(problem),
                              grow=problem.growth is not None)
        extra = np.zeros((tr.n_path_points, problem.n_targets))  # local repairs (m), per path point and target
        w = tr.pack(guess, b)
        assign = self._assign(tr, w, p, q, extra=extra) if problem.n_targets else None
        rounds: list[dict[str, Any]] = []
        res = plan = plan_res = None
        lam = _warm_multipliers(warm, tr)
        repairs = refills = fallbacks = 0
        internal_safe = None
        violated_ids: list[int] = []
        wall = self.ipopt.get("max_wall_time")  # IPOPT's limit per call; the solve loop starts no round after it
        deadline = start + float(wall) if isinstance(wall, int | float) and not isinstance(wall, bool) else None
        while True:
            P = self._parameters(tr, p, q, assign)
            res = tr.solve(w, P, b, *(lam or (None, None)), warm=lam is not None,
                           replan=warm is not None and not rounds)
            rounds.append(_round(res, lam is not None, False, assign))
            if lam is None and len(rounds) == 1 and not _converged(res) and len(rounds) < self.repair.max_rounds:
                # the first solve from the guess failed: again from the same guess with the fallback settings (not
                # after a warm start: its caller starts again from the method's own guess, workbench.sim.replan)
                res = tr.solve(w, P, b, fallback=True)
                rounds.append(_round(res, False, True, assign))
                fallbacks += 1
            if not res.finite or (warm is not None and len(rounds) == 1 and not _converged(res)):
                break  # (a warm start that did not converge: its caller starts again from the method's own guess)
            w, lam = res.w, (res.lam_g, res.lam_x)
            if assign is not None and len(rounds) < self.repair.max_rounds:
                new = refill(assign, tr.path_states(w, p), q, ball_parameters(q), tr.model.n_slots,
                             tr.model.n_rest, self.zones.near_m, extra)
                if new is not None and not past(deadline):
                    assign = new
                    refills += 1
                    continue
            status = plan_status(res.return_status)
            if status not in (PlanStatus.OPTIMAL, PlanStatus.FEASIBLE):
                break
            plan = self._plan(problem, tr, res, status, 0.0, build_time, "", stats)
            plan_res = res
            ver = verify(plan, problem, audit=False)
            internal_safe = ver.safe
            violated_ids = ver.violated_ids
            if ver.safe or len(rounds) >= self.repair.max_rounds or not problem.n_targets or past(deadline):
                break
            self._repair(tr, res, problem, ver, extra)
            repairs += 1
            assign = self._assign(tr, w, p, q, keep=assign.slotted, extra=extra)
        ipopt_time = float(sum(r["ipopt_time_s"] for r in rounds))
        iterations = int(sum(r["iterations"] for r in rounds))
        stats.update(rounds=rounds, refills=refills, repairs=repairs, fallbacks=fallbacks, backoff_m=backoff.tolist(),
                     repair_backoff_max_m={str(tg.id): float(extra[:, j].max()) for j, tg in enumerate(problem.targets)
                                           if extra.size and extra[:, j].max() > 0},
                     ipopt_return_status=res.return_status, ipopt_iterations=iterations, ipopt_time_s=ipopt_time)
        if assign is not None:
            stats.update(slots_used=assign.n_used, slot_overflow_points=assign.overflow)
        if not res.finite:
            msg = f"IPOPT failed ({res.return_status}{': ' + res.error if res.error else ''}); no finite iterate"
            stats["wall_time_s"] = time.perf_counter() - start
            return failed_plan(problem, self.name, msg, ipopt_time, build_time_s=build_time, iterations=iterations,
                               stats=stats), SolveDetails(tr, res, P, p, assign, placed[0] if placed else None,
                                                          duty_key(problem))
        status = plan_status(res.return_status)
        message = status_note(res.return_status)
        if init_note:
            message += "; " + init_note
        if status is not PlanStatus.OPTIMAL or internal_safe is False:
            viol = tr.violations(res.g, 1e-6)
            defects = dynamics_defects(tr, res.g)
            pen = zone_penetrations(problem, tr.path_states(res.w, p))
            stats["violations"] = {"blocks": viol, "dynamics_defect": defects,
                                   "zone_depth_m": {str(k): v for k, v in pen.items()}}
            message += "; " + violation_message(viol, defects, pen)
        if internal_safe is False and status in (PlanStatus.OPTIMAL, PlanStatus.FEASIBLE):
            status = PlanStatus.INFEASIBLE
            message += (f"; the verifier finds the zones of targets {violated_ids} entered between the NLP's points "
                        f"after {repairs} back-off repairs")
        if repairs:
            message += f"; {repairs} back-off repair(s)"
        stats.update(self._certificate(tr, res, p))
        if plan is not None and plan_res is res:  # the verified plan of the last solve: reuse its samples
            stats.update({k: v for k, v in plan.stats.items() if k.startswith(("nlp_", "resim_", "controls_"))})
            stats["wall_time_s"] = time.perf_counter() - start
            plan = replace(plan, status=status, solve_time_s=ipopt_time, build_time_s=build_time, iterations=iterations,
                           message=message, stats=stats)
        else:
            stats["wall_time_s"] = time.perf_counter() - start
            plan = self._plan(problem, tr, res, status, ipopt_time, build_time, message, stats, iterations)
        if problem.policy is Policy.COLREG:
            plan = self._colreg_status(problem, plan, start)
        return plan, SolveDetails(tr, res, P, p, assign, _on_solution_time(placed, tr, res), duty_key(problem))

    # ------------------------------------------------------------------ pieces
    def _guess(self, problem, stats):
        note = ""
        if self.init == "dp":
            if not has_method("dp"):
                guess, note = straight_guess(problem), "the DP planner is not registered: straight initial guess"
                stats.update(init="straight", init_fallback=True)
                return guess, note
            guess, info = dp_guess(problem)
            stats.update(info)
            if guess is None:
                note = f"the DP gave no trajectory ({info['dp_status']}): straight initial guess"
                stats.update(init="straight", init_fallback=True)
                return straight_guess(problem), note
            stats.update(init="dp", init_fallback=False)
            return guess, note
        stats.update(init="straight", init_time_s=0.0)
        return straight_guess(problem), note

    def _duty_bounds(self, problem, tr, guess, b, stats, warm: WarmStart | None = None) -> tuple[Bounds, str, Any]:
        """Under the colreg policy with the DP start or a warm start: (``b`` with the duties along the DP plan (of this
        problem, cached) as per-point bounds (``duties``), a note for the message when they are not imposed, and the
        ``CourseBounds`` imposed with the final time T_g that placed them at the points, (cb, T_g), or None); what was
        done in stats["colreg"]. A warm start that carries the
        previous solve's course bounds for the same duties (``warm.shifted_start``) takes those instead of this
        problem's DP plan's: the re-plan keeps the manoeuvre the previous solve kept (docs/decisions.md item 44)."""
        info: dict[str, Any] = {"duties": {str(d.target_id): d.encounter.value for d in problem.duties},
                                "bounds_from_dp": False}
        stats["colreg"] = info
        if stats.get("init") not in ("dp", "warm"):
            info["reason"] = "no DP start"
            return b, "the COLREG duties come from the DP plan and are not imposed in the NLP without it (the audit " \
                      "decides)", None
        if warm is not None and warm.course_bounds is not None and warm.duties == duty_key(problem):
            cb, note, lifted, source = warm.course_bounds, "", 0, "previous solve"
            dp_status = "not solved"
        else:
            plan, _, _ = dp_plan(problem)  # cached: the guess's plan
            cb, note, lifted = dp_course_bounds(problem, plan)
            source, dp_status = "DP plan", plan.status.value if plan is not None else "none"
            if cb is None:
                info["reason"] = note
                return b, note, None
        T = float(np.clip(guess.T_s, b.T_lb, b.T_ub))
        window = SETTLE_INTERVALS * T / tr.n_intervals
        t_points = tr.tau_points * T
        pb = point_bounds(cb, t_points, window, tr.n_intervals, tr.tau_points)
        psi_guess = np.interp(t_points, guess.t_s, guess.states[:, 2])
        info.update(bounds_from_dp=True, bounds_source=source, dp_status=dp_status, lifted_samples=lifted, T_guess_s=T,
                    **pb.stats)
        inner = None
        if tr.inner_tau.size:  # shooting's inner RK4 states: the course bounded there as at the nodes
            t_inner = tr.inner_tau * T
            inner = (point_bounds(cb, t_inner, window, tr.n_intervals, tr.inner_tau),
                     np.interp(t_inner, guess.t_s, guess.states[:, 2]))
            info["inner_points"] = int(t_inner.size)
        return duty_bounds(problem, b, pb, psi_guess, inner), note, (cb, T)

    def _colreg_status(self, problem, plan: Plan, start: float) -> Plan:
        """Under the colreg policy the COLREG audit has the last word on a plan the NLP and the verifier accepted:
        compliant, it keeps its status; otherwise INFEASIBLE, naming each rule, target and reason."""
        stats = dict(plan.stats)
        info = dict(stats.get("colreg", {}))
        if info.get("bounds_from_dp"):
            T = info.get("T_guess_s", math.nan)
            info["T_nlp_minus_guess_s"] = float(stats.get("nlp_t_f_s", math.nan)) - T
        message = plan.message
        if info.get("bounds_from_dp") and not info.get("side_points"):
            message += "; no COLREG duty along the DP plan bounds the course"
        elif info.get("bounds_from_dp"):
            message += (f"; the COLREG duties along the DP plan bound the course at {info['side_points']} of "
                        f"{info['points']} state points (an alteration of at least 30 deg at "
                        f"{info['apparent_points']}, the course held at {info['hold_points']})")
        status = plan.status
        if status in (PlanStatus.OPTIMAL, PlanStatus.FEASIBLE) and plan.n_samples >= 2:
            clock = time.perf_counter()
            try:
                verdict = judge_plan(plan, problem)
            except Exception as exc:  # noqa: BLE001 - an audit that breaks must not lose the plan: unjudged
                verdict = RulesVerdict(False, (), "", f"{type(exc).__name__}: {exc}")
            info.update(audit_time_s=time.perf_counter() - clock, compliant=verdict.compliant,
                        rules_broken=list(verdict.rules_broken))
            status, note = verdict_status(verdict, status)
            message += f"; {note}"
        stats["colreg"] = info
        stats["wall_time_s"] = time.perf_counter() - start
        return replace(plan, status=status, message=message, stats=stats)

    def _assign(self, tr, w, p, q, keep=None, extra=None):
        return assign_slots(tr.path_states(w, p), q, ball_parameters(q), tr.model.n_slots, tr.model.n_rest,
                            self.zones.near_m, keep=keep, extra_backoff=extra)

    def _repair(self, tr, res, problem, ver, extra) -> None:
        """Raise the back-off of each violated target at the path points within one interval of every time
        window in which the verifier found her zone entered, by the certified depth + repair_margin_m."""
        T = tr.unpack(res.w)["T"]
        t_pp = tr.path_tau * T
        h = T / tr.n_intervals
        for f in ver.targets:
            if not f.violated:
                continue
            j = next(i for i, tg in enumerate(problem.targets) if tg.id == f.id)
            windows = f.violations or (ZoneEntry(f.t_min_margin_s, f.t_min_margin_s, -f.min_margin_lower_m),)
            for v in windows:
                near = (t_pp >= v.t_start_s - h) & (t_pp <= v.t_end_s + h)
                extra[near, j] += float(v.depth_m) + self.repair.repair_margin_m

    def _parameters(self, tr, p, q, assign):
        if assign is None:
            return tr.parameter_vector(p)
        return tr.parameter_vector(p, assign.slot_q, assign.slot_on, assign.rest_q)

    def _certificate(self, tr, res, p) -> dict[str, Any]:
        try:
            cert = hamiltonian(tr, res, p)
            active = active_path_times(tr, res)
        except Exception as exc:  # noqa: BLE001 - a missing certificate must not lose the plan
            return {"hamiltonian_error": f"{type(exc).__name__}: {exc}"}
        out: dict[str, Any] = dict(cert.summary(active, guard_s=tr.unpack(res.w)["T"] / tr.n_intervals))
        out["hamiltonian_series"] = {"t_s": cert.t_s.tolist(), "H": cert.H.tolist()}
        return out

    def _plan(self, problem, tr, res, status, solve_time, build_time, message, stats, iterations=None) -> Plan:
        sol = tr.unpack(res.w)
        b = problem.bounds
        rpm_lo, rpm_hi = problem.rpm_range
        lo, hi = np.array([-b.rudder_max_rad, rpm_lo]), np.array([b.rudder_max_rad, rpm_hi])
        U = np.clip(sol["U"], lo, hi)  # IPOPT may relax a bound by ~1e-8 of its scale: the control set holds
        states, controls, k_mesh = resimulate(problem, U, sol["h"], self.grid.sample_dt_s)
        diff = states[k_mesh] - sol["X_mesh"]
        stats = dict(stats)
        stats.update(
            nlp_t_f_s=sol["T"], nlp_J_s=float(res.f * tr.model.J_scale), nlp_deviation_m=float(sol["e"][0]),
            resim_max_position_error_m=float(np.hypot(diff[:, 0], diff[:, 1]).max()),
            resim_max_course_error_rad=float(np.abs(diff[:, 2]).max()),
            resim_max_speed_error_ms=float(np.abs(diff[:, 4]).max()),
            controls_clipped_by=float(np.abs(U - sol["U"]).max()),
        )
        return trajectory_plan(problem, self.name, states, controls, status, solve_time, build_time_s=build_time,
                               iterations=iterations, message=message, stats=stats)


def past(deadline: float | None) -> bool:
    """Whether the ``time.perf_counter()`` clock is past ``deadline`` (never when None)."""
    return deadline is not None and time.perf_counter() > deadline


def duty_key(problem) -> tuple:
    """((target id, encounter value), ...) of ``problem``'s duties (what a warm start's course bounds were made for)."""
    return tuple((int(d.target_id), d.encounter.value) for d in problem.duties)


def _on_solution_time(placed, tr, res) -> Any:
    """The course bounds a solve imposed, ``placed`` = (cb, T_g) of ``_duty_bounds`` or None, on the time of its
    solution: the bounds hold at the state points, placed with the guess's final time T_g, so the solution (final
    time T) met the bounds of sample time t at t T / T_g. A warm re-plan that places them with its own guess (the
    shifted solution) imposes the same bounds where the solution met them (a re-solve from the solution with the
    samples as they were ended 1.0 s worse on head_on, in 11 iterations instead of 2)."""
    if placed is None:
        return None
    cb, T_g = placed
    if not res.finite:
        return cb
    return replace(cb, t_s=np.asarray(cb.t_s, float) * (float(tr.unpack(res.w)["T"]) / float(T_g)))


def _converged(res) -> bool:
    """Whether an NLP solve ended with a finite iterate that IPOPT calls optimal or acceptable."""
    return res.finite and plan_status(res.return_status) in (PlanStatus.OPTIMAL, PlanStatus.FEASIBLE)


def _round(res, warm: bool, fallback: bool, assign) -> dict[str, Any]:
    """The stats record of one IPOPT solve of the solve loop."""
    return {"return_status": res.return_status, "iterations": res.iterations, "ipopt_time_s": res.wall_time_s,
            "warm": warm, "fallback": fallback, "slots_used": assign.n_used if assign else 0}


def resimulate(problem, U: np.ndarray, h: np.ndarray, sample_dt_s: float):
    """Simulate the model with the NLP's piecewise-constant controls U (N, 2) on intervals h (N,) (s).

    Each interval is cut into ceil(h / sample_dt_s) equal samples (RK4 steps of at most 1 s); after the
    last interval the last control is held until the final stage line is crossed (a few seconds at most,
    because the NLP ends on the line). Returns (states (M, 6), controls (M - 1, 2), indices (N + 1,) of
    the samples on the interval boundaries).
    """
    N = U.shape[0]
    h_mean = float(np.mean(h))
    m = max(1, int(math.ceil(h_mean / sample_dt_s - 1e-9)))
    dt = h_mean / m
    u_rep = np.repeat(U, m, axis=0)
    sub = max(1, int(math.ceil(dt / RESIM_STEP_S - 1e-9)))
    states = simulate(problem.ship, problem.x0, u_rep, dt, sub)
    k_mesh = np.arange(N + 1) * m
    controls = u_rep
    along = problem.along_track(states[-1, 0], states[-1, 1])
    if along < problem.horizon_m:
        speed = max(float(states[-1, 4]), 0.1)
        n_ext = int(math.ceil((problem.horizon_m - along) / (speed * dt))) + 1
        ext_u = np.repeat(U[-1:], min(n_ext, 1000), axis=0)
        ext = simulate(problem.ship, states[-1], ext_u, dt, sub)
        states = np.vstack([states, ext[1:]])
        controls = np.vstack([controls, ext_u])
    return states, controls, k_mesh


@register
@dataclass(frozen=True)
class Collocation(_OcpMethod):
    """Direct collocation (Legendre or Radau points) solved by IPOPT; see docs/ocp.md."""

    name: ClassVar[str] = "collocation"
    grid: CollocationGrid = field(default_factory=CollocationGrid)
    zones: ZoneModel = field(default_factory=CollocationZoneModel)

    def _settings(self) -> tuple:
        return ("degree", self.grid.degree, "scheme", self.grid.scheme)

    def _build(self, model):
        return build_collocation(model, self.grid.n_intervals, self.grid.degree, self.grid.scheme,
                                 self.ipopt_options())


@register
@dataclass(frozen=True)
class Shooting(_OcpMethod):
    """Direct multiple shooting (RK4 steps per interval) solved by IPOPT; see docs/ocp.md."""

    name: ClassVar[str] = "shooting"
    grid: ShootingGrid = field(default_factory=ShootingGrid)

    def _settings(self) -> tuple:
        return ("rk4_steps", self.grid.rk4_steps)

    def _build(self, model):
        return build_shooting(model, self.grid.n_intervals, self.grid.rk4_steps, self.ipopt_options())


def _warm_multipliers(warm: WarmStart | None, tr) -> tuple[np.ndarray, np.ndarray] | None:
    """A warm re-plan's (lam_g, lam_x) when their sizes are this NLP's (n_g,), (n_w,), else None (a cold start)."""
    if warm is None or warm.lam_g is None or warm.lam_x is None:
        return None
    if warm.lam_g.size != tr.n_g or warm.lam_x.size != tr.n_w:
        return None
    return warm.lam_g, warm.lam_x
