"""The COLREG duties on the lattice: which states of a stage a plan under the ``colreg`` policy may not pass through.

``RuleMask`` evaluates ``workbench.colreg.planning.forbidden_states`` (the rules as state restrictions, with the
audit's thresholds) at every state of a stage, at the time the recursion's least-cost path arrives there: the
state's position (stage and node), its lattice heading and speed level. The recursion sets the cost of a
forbidden state to +inf right after the stage's pull, before its moves are checked, so no path passes through
it: an alteration is either none or readily apparent, to the side the rules allow, begun in ample time, and
the stand-on ship keeps her course and speed until the rules let her act. As everywhere in the recursion, a
state keeps only its least-cost arrival (docs/dp.md).

A state's verdict is the OR of one verdict per restriction kept (``forbidden_states`` tests each on its own), so a
mask judges the restrictions it keeps one bit each (``rule_bits``, ``KEEP_BITS``) and ``RuleMemo`` keeps the bits
per state of a lattice for the whole solve: the restriction levels the planner tries one after another (each
keeping fewer), and the
branch-and-bound passes of each, look up every state that arrives as it did before (same move, same times)
instead of judging it again. A level whose restrictions judge every state a failed search met as that search's
did would repeat it (``RuleMask.same_search``), and is not searched (decision 51).
"""

from __future__ import annotations

import math

import numpy as np

from workbench.colreg.planning import PRIORITY, Restriction, forbidden_states

from .grid import Grid

KEEP_BITS = {Restriction.TURN_SIDE: 1, Restriction.APPARENT: 2, Restriction.AMPLE_TIME: 4, Restriction.STAND_ON: 8}
"""The bit of each restriction in a state's rule bits (``rule_bits``; ``rules_kernel`` uses the same)."""


def keep_bits(keep) -> int:
    """The bits of the restrictions in ``keep``: a state is forbidden under ``keep`` when its rule bits have one."""
    return sum(KEEP_BITS[r] for r in keep)


def rule_bits(problem, t, x, y, psi, v, onset, keep=PRIORITY) -> np.ndarray:
    """int8 (S,): for own-ship states (arrays (S,), units as ``forbidden_states``) reached from ``onset``, the bit
    ``KEEP_BITS[r]`` set where restriction r (of those in ``keep``; the others' bits stay 0) alone forbids the
    state. ``forbidden_states(..., keep=K)`` is the OR over r in K (tests/test_dp_rules.py); the numpy reference
    of ``CompiledRules.bits``."""
    out = np.zeros(np.shape(t), dtype=np.int8)
    for r in keep:
        out |= np.int8(KEEP_BITS[r]) * forbidden_states(problem, problem.duties, t, x, y, psi, v, keep=(r,),
                                                        onset=onset)
    return out


class RuleMemo:
    """The rule bits of one lattice's states over one solve, shared by its masks: per stage, arrays over the stage's
    states (G x I, flat) of the last arrival judged (its time (s), chosen slot and the move's start time (s)), its
    bits and which bits were judged (a level judges only the restrictions it keeps: a restriction's bit does not
    depend on the others). A state that arrives the same way again (every one of the three equal) has the same
    position, course, speed and onset, so the same bits."""

    def __init__(self, states_per_stage: int) -> None:
        self.size = states_per_stage
        self.stages: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
        self.evaluated = 0
        """States judged (not looked up), over the solve."""

    def stage(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(arrival time, slot, start time, bits, judged bits) arrays (S,) of stage n; times NaN where none is
        known."""
        if n not in self.stages:
            self.stages[n] = (np.full(self.size, np.nan), np.full(self.size, -1, dtype=np.int64),
                              np.full(self.size, np.nan), np.zeros(self.size, dtype=np.int8),
                              np.zeros(self.size, dtype=np.int8))
        return self.stages[n]


class RuleMask:
    """The states of each stage forbidden by the problem's duties, for the restrictions in ``keep``."""

    def __init__(self, problem, grid: Grid, table, lay, keep: tuple[Restriction, ...] = PRIORITY,
                 compiled: bool = False, memo: RuleMemo | None = None):
        self.problem, self.grid, self.table, self.lay, self.keep = problem, grid, table, lay, tuple(keep)
        self.bits = keep_bits(self.keep)
        self.seen = np.zeros(16, dtype=bool)
        """Which values of (rule bits & ``bits``) the states judged so far had (``same_search``)."""
        self.memo = memo if memo is not None else RuleMemo(grid.states_per_stage)
        """Rule bits judged so far on this lattice (shared with the other levels' masks of the solve)."""
        self.compiled = None
        """``rules_kernel.CompiledRules`` (the same bits as ``rule_bits``, compiled) when ``compiled``."""
        if compiled:
            from .rules_kernel import CompiledRules

            self.compiled = CompiledRules(problem, PRIORITY)
        groups = np.arange(grid.n_speeds * grid.n_headings)
        k, m_idx = np.divmod(groups, grid.n_headings)
        self.psi = (grid.course0_rad + grid.heading_rad(m_idx - grid.m_max))[:, None]
        """(G, 1) course (rad) of each (speed, heading) group."""
        self.v = np.asarray(grid.speeds_ms)[k][:, None]
        """(G, 1) speed (m/s) of each group."""
        self.cross = grid.cross_m(np.arange(grid.n_lateral))[None, :]
        """(1, I) cross-track position (m) of each node."""
        self.along = grid.along_m(np.arange(grid.n_stages + 1))
        """(stages,) along-track position (m) of each stage."""
        self.sin0, self.cos0 = math.sin(grid.course0_rad), math.cos(grid.course0_rad)
        """sin and cos of the initial course (``Grid.to_world``'s)."""
        self.groups = self.src_group = None
        """For the compiled mask: (course rad, speed m/s, vx, vy m/s) arrays (G,) of each group (velocities from
        ``rules_kernel.velocities``), and the group (speed, heading) each move (Q,) starts in."""
        if self.compiled is not None:
            from .rules_kernel import velocities

            g_psi, g_v = np.ascontiguousarray(self.psi[:, 0]), np.ascontiguousarray(self.v[:, 0])
            self.groups = (g_psi, g_v, *velocities(g_v, g_psi))
            self.src_group = table.k_from * grid.n_headings + table.m_from

    def forbidden(self, n: int, times: np.ndarray, pred: np.ndarray, time_all: np.ndarray, span_max: int) -> np.ndarray:
        """Boolean (G, I): the finite states of stage n (arrival times ``times`` (G, I), +inf where unreachable)
        that the duties forbid. ``pred`` (G, I): the chosen slot of each state's arrival, ``time_all`` the
        recursion's time array (rows offset by ``span_max``): the move's start state is where a course or
        speed change begins (the onset the stand-on rule is judged at)."""
        out = np.zeros(times.shape, dtype=bool)
        if self.compiled is not None:
            return self._forbidden_compiled(n, times, pred, time_all, span_max, out)
        live = np.isfinite(times)
        if not live.any():
            return out
        grid, table = self.grid, self.table
        g, i = np.nonzero(live)
        flat, t_live, slots = g * grid.n_lateral + i, times[g, i], pred[g, i].astype(np.int64)
        q = self.lay.slot_q[g, slots]
        src_stage, src_i = n - table.span[q], i - table.dk[q]
        src_g = table.k_from[q] * grid.n_headings + table.m_from[q]
        t_src = time_all[span_max + src_stage, src_g * grid.n_lateral + src_i]
        k_t, k_slot, k_src, k_bits, k_known = self.memo.stage(n)
        todo = ~((k_t[flat] == t_live) & (k_slot[flat] == slots) & (k_src[flat] == t_src)
                 & ((k_known[flat] & self.bits) == self.bits))
        if todo.any():
            j = np.flatnonzero(todo)
            k_bits[flat[j]] = self._evaluate(n, g[j], i[j], t_live[j], src_stage[j], src_i[j], src_g[j], t_src[j])
            k_t[flat[j]], k_slot[flat[j]], k_src[flat[j]] = t_live[j], slots[j], t_src[j]
            k_known[flat[j]] = self.bits
            self.memo.evaluated += j.size
        kept = k_bits[flat] & np.int8(self.bits)
        self.seen[kept] = True
        out[g, i] = kept != 0
        return out

    def _forbidden_compiled(self, n, times, pred, time_all, span_max, out) -> np.ndarray:
        """``forbidden`` with its keys, memo look-ups and stores in two compiled calls (``rules_kernel.stage_todo``,
        ``stage_verdicts``): the same verdicts, without some twenty array operations a stage."""
        from .rules_kernel import lattice_states, stage_todo, stage_verdicts

        grid, lay = self.grid, self.lay
        k_t, k_slot, k_src, k_bits, k_known = self.memo.stage(n)
        times = np.ascontiguousarray(times)
        flat, pos, slots, src_stage, src_i, src_g, t_src = stage_todo(
            n, times, np.ascontiguousarray(pred), time_all, span_max, lay.slot_q, self.table.span, self.table.dk,
            self.src_group, grid.n_lateral, k_t, k_slot, k_src, k_known, self.bits)
        if flat.size == 0:
            return out
        bits = np.zeros(0, dtype=np.int8)
        if pos.size:  # the states and their onsets in one compiled call, then the rules (``_evaluate``'s)
            states = lattice_states(n, flat, pos, src_stage, src_i, src_g, t_src, times.reshape(-1), grid.n_lateral,
                                    self.along, self.cross[0], self.sin0, self.cos0, *self.groups)
            bits = self.compiled.judge(*states, self.bits)
            self.memo.evaluated += pos.size
        stage_verdicts(flat, pos, slots, t_src, bits, times.reshape(-1), k_t, k_slot, k_src, k_bits, k_known,
                       self.bits, out.reshape(-1), self.seen)
        return out

    def same_search(self, keep) -> bool:
        """Whether a search under ``keep`` would give every state this mask has judged the verdict it gave: then
        that search, which meets only those states (it is deterministic, and its every step follows from the
        verdicts before it), is this one's, with the same result."""
        bits = keep_bits(keep)
        return all(((v & bits) != 0) == (v != 0) for v in np.flatnonzero(self.seen))

    def _evaluate(self, n, g, i, t_arr, src_stage, src_i, src_g, t_src) -> np.ndarray:
        """The rule bits (``rule_bits``) of the restrictions kept, for states (g, i) of stage n arriving at
        ``t_arr`` by moves that start at (``src_stage``, ``src_i``, group ``src_g``) at ``t_src`` (the numpy path;
        the compiled one is ``rules_kernel.lattice_states`` and ``CompiledRules.judge``)."""
        grid = self.grid
        x, y = grid.to_world(grid.along_m(n), self.cross[0, i])
        xs, ys = grid.to_world(grid.along_m(src_stage), self.cross[0, src_i])
        onset = (t_src, xs, ys, self.psi[src_g, 0], self.v[src_g, 0])
        return rule_bits(self.problem, t_arr, x, y, self.psi[g, 0], self.v[g, 0], onset, self.keep)
