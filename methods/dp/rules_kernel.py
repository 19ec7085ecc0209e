"""Compiled (numba) twin of ``workbench.colreg.planning.forbidden_states`` for the DP's rule mask.

A stage's mask evaluates the rules at a few hundred states; in numpy that is some hundred small array operations
per stage, about 1 ms of fixed cost (Table 1: 16 stages, 20 ms, more than the rest of the search). Here the same
tests run as loops over (state, target), in the order and with the arithmetic of the numpy functions
(``_Relative.tcpa``, ``dcpa``, ``clear``, ``_flags``, ``_forbidden_candidates``), so the verdicts are the same
(``tests/test_dp_rules.py`` checks them against ``forbidden_states`` on random states of several encounters, for
every subset of the restrictions). Two steps need numpy in between: the targets the own ship had no duty to at the
start get the duty of their class once a risk appears, and their class comes from ``workbench.colreg.classify``
(the audit's own), evaluated at the few (state, target) pairs the first kernel finds at risk.
"""

from __future__ import annotations

import math

import numpy as np

from workbench import units
from workbench.colreg.encounters import Encounter, classify
from workbench.colreg.planning import PRIORITY, RETURN_FAN_DEG, _Relative, restricted_sides

from .kernel import njit
from .rules import keep_bits as bits_of

B_RISK, B_GIVE_WAY, B_STAND_ON, B_NO_PORT, B_NO_STARBOARD = 1, 2, 4, 8, 16
"""Bits of a (state, target) duty: at risk (a duty applies), give way, stand on, no port turn, no starboard turn."""


@njit
def _wrap(a):
    """``units.wrap_pi`` of one angle: Python's float remainder, numpy's (fmod, then the divisor's sign)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit
def _tcpa(dx, dy, dvx, dvy):
    w2 = dvx * dvx + dvy * dvy
    if w2 > 1e-12:
        return -(dx * dvx + dy * dvy) / max(w2, 1e-12)
    return 0.0


@njit
def _front(t, psi, v, o_psi, o_v, c0, v0, band, big, sdb, asf, keep_bits):
    """Per state: (flags (S,) int8: 1 held, 2 onset held, 4 port, 8 starboard, 16 unapparent or small; candidate
    (S,) bool), ``forbidden_states``' own-course tests."""
    n = t.shape[0]
    flags = np.zeros(n, dtype=np.int8)
    cand = np.zeros(n, dtype=np.bool_)
    for k in range(n):
        dev = _wrap(psi[k] - c0)
        dev_o = _wrap(o_psi[k] - c0)
        slow = 1.0 - v[k] / v0
        on_course = abs(dev) <= band
        at_speed = slow <= sdb
        held = on_course and at_speed
        onset_held = (abs(dev_o) <= band) and (1.0 - o_v[k] / v0 <= sdb)
        change = abs(_wrap(psi[k] - o_psi[k]))
        speed_change = abs(v[k] - o_v[k]) / v0
        bigdev = abs(dev) >= big
        unapparent = not ((on_course or bigdev) and (at_speed or (slow >= asf - 1e-9) or bigdev))
        small = ((change > band) and (change < big)) or ((speed_change > sdb) and (speed_change < asf - 1e-9)
                                                          and not bigdev)
        port = (dev < -band) or (dev_o < -band)
        starboard = (dev > band) or (dev_o > band)
        f = 0
        if held:
            f |= 1
        if onset_held:
            f |= 2
        if port:
            f |= 4
        if starboard:
            f |= 8
        if unapparent or small:
            f |= 16
        flags[k] = f
        c = False
        if keep_bits & 1:
            c = c or port or starboard
        if keep_bits & 4:
            c = c or held
        if keep_bits & 8:
            c = c or ((not held) and onset_held)
        if keep_bits & 2:
            c = c or unapparent or small
        cand[k] = c
    return flags, cand


@njit
def velocities(v, psi):
    """(v sin psi, v cos psi) of arrays (S,): east and north velocity (m/s) of speeds v on courses psi (rad), as the
    kernels below had them (``math.sin``: the lattice's masks compute them once per (speed, heading) group)."""
    vx = np.empty(v.shape[0])
    vy = np.empty(v.shape[0])
    for k in range(v.shape[0]):
        vx[k] = v[k] * math.sin(psi[k])
        vy[k] = v[k] * math.cos(psi[k])
    return vx, vy


@njit
def _risky_pairs(t, x, y, vx, vy, tx0, ty0, tvx, tvy, others, tcpa_risk, dcpa_lim):
    """(state, column of ``others``) pairs at risk on the current heading (``_flags``' screen): int64 arrays.
    ``vx``, ``vy``: the states' velocities (``velocities``)."""
    n, m = t.shape[0], others.shape[0]
    ks = np.empty(n * m, dtype=np.int64)
    cs = np.empty(n * m, dtype=np.int64)
    p = 0
    for k in range(n):
        ovx, ovy = vx[k], vy[k]
        for c in range(m):
            j = others[c]
            dx = tx0[j] + tvx[j] * t[k] - x[k]
            dy = ty0[j] + tvy[j] * t[k] - y[k]
            dvx, dvy = tvx[j] - ovx, tvy[j] - ovy
            tc = _tcpa(dx, dy, dvx, dvy)
            tt = max(tc, 0.0)
            if (tc > 0.0) and (tc <= tcpa_risk) and (math.hypot(dx + dvx * tt, dy + dvy * tt) <= dcpa_lim):
                ks[p] = k
                cs[p] = c
                p += 1
    return ks[:p], cs[:p]


@njit
def _candidates(t, x, y, psi, v, vx, vy, o_t, o_x, o_y, o_psi, o_v, o_vx, o_vy, c0, v0, band, big, sdb, asf,
                keep_bits, tx0, ty0, tvx, tvy, others, tcpa_risk, dcpa_lim):
    """``_front`` and ``_risky_pairs`` in one call: the candidates' indices k (C,) int64 and their states (every
    input array taken at k, in the order of the inputs, then their flags), with the (candidate, column of
    ``others``) pairs at risk (int64 arrays)."""
    flags, cand = _front(t, psi, v, o_psi, o_v, c0, v0, band, big, sdb, asf, keep_bits)
    k = np.flatnonzero(cand)
    ct, cx, cy, cvx, cvy = t[k], x[k], y[k], vx[k], vy[k]
    if others.shape[0]:
        ks, cs = _risky_pairs(ct, cx, cy, cvx, cvy, tx0, ty0, tvx, tvy, others, tcpa_risk, dcpa_lim)
    else:
        ks, cs = np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    return (k, ct, cx, cy, psi[k], v[k], cvx, cvy, o_t[k], o_x[k], o_y[k], o_psi[k], o_v[k], o_vx[k], o_vy[k],
            flags[k], ks, cs)


@njit
def lattice_states(n, flat, pos, src_stage, src_i, src_g, t_src, times_flat, n_lat, along, cross, sin0, cos0, g_psi,
                   g_v, g_vx, g_vy):
    """The states ``flat[pos]`` of stage n (flat (G I) indices) and the starts of the moves that reach them
    (stage, node, group, time (K,)): (t, x, y, psi, v, vx, vy) of each and of its start, rows of a (14, K) array
    (s, m, rad, m/s). ``along`` (stages,) and ``cross`` (I,): ``Grid.along_m`` of every stage and ``Grid.cross_m`` of
    every node; positions by ``Grid.to_world``'s arithmetic (``sin0``, ``cos0`` of the initial course); courses,
    speeds and velocities from the (speed, heading) groups' ``g_*`` (G,)."""
    m = pos.shape[0]
    out = np.empty((14, m))
    for k in range(m):
        f = flat[pos[k]]
        g, i = f // n_lat, f % n_lat
        sg, s_along, s_cross = src_g[k], along[src_stage[k]], cross[src_i[k]]
        out[0, k] = times_flat[f]
        out[1, k] = along[n] * sin0 + cross[i] * cos0
        out[2, k] = along[n] * cos0 - cross[i] * sin0
        out[3, k], out[4, k], out[5, k], out[6, k] = g_psi[g], g_v[g], g_vx[g], g_vy[g]
        out[7, k] = t_src[k]
        out[8, k] = s_along * sin0 + s_cross * cos0
        out[9, k] = s_along * cos0 - s_cross * sin0
        out[10, k], out[11, k], out[12, k], out[13, k] = g_psi[sg], g_v[sg], g_vx[sg], g_vy[sg]
    return out


@njit
def _clear(dx, dy, tvx, tvy, tcpa_now, v, c0, half):
    """``_Relative.clear`` for one pair (before the CPA it is never clear: the bearing is not needed then)."""
    if tcpa_now > 0.0:
        return False
    rng = math.hypot(dx, dy)
    off = abs(_wrap(math.atan2(dx, dy) - c0))
    cmax = 1.0 if off <= half else math.cos(off - half)
    return dx * tvx + dy * tvy >= v * rng * cmax


@njit
def _verdicts(t, x, y, vx, vy, v, o_t, o_x, o_y, o_vx, o_vy, o_v, flags, bits, tx0, ty0, tvx, tvy, c0, v0, ds,
              keep_bits, any_stand_on, half, gw_range, gw_tcpa, dcpa_risk, so_range, so_tcpa):
    """``_forbidden_candidates`` per restriction: the rule bits (S,) int8 of each candidate state (``rules.KEEP_BITS``:
    1 turn side, 2 apparent, 4 ample time, 8 stand on; only those in ``keep_bits`` are judged), with its duty bits
    (S, J); ``vx``, ``vy`` and ``o_vx``, ``o_vy``: the velocities of the states and of their onsets (``velocities``)."""
    n, n_j = t.shape[0], tx0.shape[0]
    bad = np.zeros(n, dtype=np.int8)
    ovx0, ovy0 = v0 * math.sin(c0), v0 * math.cos(c0)
    for k in range(n):
        ovx, ovy = vx[k], vy[k]
        oovx, oovy = o_vx[k], o_vy[k]
        f = flags[k]
        # which restrictions the state's own course and speed leave open (the verdicts below read nothing else):
        # the pair tests of the others are skipped, their results unread
        need_port = (keep_bits & 1) != 0 and (f & 4) != 0
        need_starboard = (keep_bits & 1) != 0 and (f & 8) != 0
        need_late = (keep_bits & 4) != 0 and (f & 1) != 0
        need_early = any_stand_on and (keep_bits & 8) != 0 and (f & 2) != 0 and (f & 1) == 0
        need_apparent = (keep_bits & 2) != 0 and (f & 16) != 0
        no_port = no_starboard = late = early = gw_any = active_any = False
        for j in range(n_j):
            bj = bits[k, j]
            if not (bj & B_RISK):
                continue
            # a pair is tested only if a verdict still open reads it (the verdicts are those of testing them all)
            want_port = need_port and not no_port and (bj & B_NO_PORT) != 0
            want_starboard = need_starboard and not no_starboard and (bj & B_NO_STARBOARD) != 0
            may_give_way = (bj & B_GIVE_WAY) != 0
            want_gw = may_give_way and ((need_late and not late) or (need_early and not gw_any))
            want_early = need_early and not early and (bj & B_STAND_ON) != 0
            if not (want_port or want_starboard or want_gw or want_early or (need_apparent and not active_any)):
                continue
            dx = tx0[j] + tvx[j] * t[k] - x[k]
            dy = ty0[j] + tvy[j] * t[k] - y[k]
            tc = _tcpa(dx, dy, tvx[j] - ovx, tvy[j] - ovy)
            active = not _clear(dx, dy, tvx[j], tvy[j], tc, v[k], c0, half)
            gw = active and may_give_way
            gw_any = gw_any or gw
            active_any = active_any or active
            want_early = want_early and active
            if want_port or want_starboard or want_early:
                odx = tx0[j] + tvx[j] * o_t[k] - o_x[k]
                ody = ty0[j] + tvy[j] * o_t[k] - o_y[k]
            if want_port or want_starboard:
                turning = active
                if not turning:
                    toc = _tcpa(odx, ody, tvx[j] - oovx, tvy[j] - oovy)
                    turning = not _clear(odx, ody, tvx[j], tvy[j], toc, o_v[k], c0, half)
                if turning and want_port:
                    no_port = True
                if turning and want_starboard:
                    no_starboard = True
            if need_late and gw and not late:
                t0 = _tcpa(dx, dy, tvx[j] - ovx0, tvy[j] - ovy0)
                tt = max(t0, 0.0)
                if (math.hypot(dx, dy) < gw_range) and (t0 < gw_tcpa) and \
                        (math.hypot(dx + (tvx[j] - ovx0) * tt, dy + (tvy[j] - ovy0) * tt) <= dcpa_risk):
                    late = True
            if want_early:
                if (math.hypot(odx, ody) > so_range) and (_tcpa(odx, ody, tvx[j] - ovx0, tvy[j] - ovy0) > so_tcpa):
                    early = True
        b = 0
        if (keep_bits & 1) and ((no_port and (f & 4) != 0) or (no_starboard and (f & 8) != 0)):
            b |= 1
        if (keep_bits & 4) and late and (f & 1) != 0:
            b |= 4
        if any_stand_on and (keep_bits & 8) and early and (f & 2) != 0 and not gw_any and (f & 1) == 0:
            b |= 8
        if (keep_bits & 2) and active_any and (f & 16) != 0:
            b |= 2
        bad[k] = b
    return bad


@njit
def stage_todo(n, times, pred, time_all, span_max, slot_q, span, dk, src_group, n_lat, memo_t, memo_slot, memo_src,
               memo_known, need):
    """``rules.RuleMask.forbidden``'s keys of stage n in one pass: for the finite states of ``times`` (G, I) (s,
    +inf where unreachable), arrived at by the slots ``pred`` (G, I) from the start times in ``time_all`` (the
    recursion's (rows, S + 1) array, rows offset by ``span_max``): their flat indices (L,) int64 and, for those
    the memo (``memo_t``, ``memo_slot``, ``memo_src`` (S,): the last arrival judged, ``memo_known``: for the
    restriction bits in it) does not hold with every bit of ``need``, their positions
    in that list (K,), slots, moves' start stages, nodes and groups (int64) and start times (s). ``src_group`` (Q,):
    the (speed, heading) group each move starts in."""
    g_n, i_n = times.shape
    count = 0
    for g in range(g_n):
        for i in range(i_n):
            if math.isfinite(times[g, i]):
                count += 1
    flat = np.empty(count, dtype=np.int64)
    pos = np.empty(count, dtype=np.int64)
    slots = np.empty(count, dtype=np.int64)
    s_stage = np.empty(count, dtype=np.int64)
    s_node = np.empty(count, dtype=np.int64)
    s_group = np.empty(count, dtype=np.int64)
    t_src = np.empty(count, dtype=np.float64)
    p = 0
    k = 0
    for g in range(g_n):
        for i in range(i_n):
            t = times[g, i]
            if not math.isfinite(t):
                continue
            f = g * n_lat + i
            slot = pred[g, i]
            q = slot_q[g, slot]
            st, node, sg = n - span[q], i - dk[q], src_group[q]
            ts = time_all[span_max + st, sg * n_lat + node]
            flat[p] = f
            if not (memo_t[f] == t and memo_slot[f] == slot and memo_src[f] == ts and (memo_known[f] & need) == need):
                pos[k] = p
                slots[k] = slot
                s_stage[k] = st
                s_node[k] = node
                s_group[k] = sg
                t_src[k] = ts
                k += 1
            p += 1
    return flat, pos[:k], slots[:k], s_stage[:k], s_node[:k], s_group[:k], t_src[:k]


@njit
def stage_verdicts(flat, pos, slots, t_src, bits, times_flat, memo_t, memo_slot, memo_src, memo_bits, memo_known,
                   keep_bits, out_flat, seen):
    """Store the rule bits ``bits`` (K,) judged for the states ``flat[pos]`` in the memo, then set ``out_flat``
    (G I,) bool to each finite state's verdict under ``keep_bits`` and mark the values of (bits & keep_bits) met
    in ``seen`` (16,)."""
    for k in range(pos.shape[0]):
        f = flat[pos[k]]
        memo_t[f] = times_flat[f]
        memo_slot[f] = slots[k]
        memo_src[f] = t_src[k]
        memo_bits[f] = bits[k]
        memo_known[f] = keep_bits
    for p in range(flat.shape[0]):
        b = memo_bits[flat[p]] & keep_bits
        seen[b] = True
        out_flat[flat[p]] = b != 0


class CompiledRules:
    """``forbidden_states(problem, problem.duties, ..., keep=keep)`` compiled, for one problem and set of
    restrictions; ``bits`` gives each restriction's verdict (``rules.rule_bits``)."""

    def __init__(self, problem, keep, params=None):
        from workbench.colreg.planning import planning_params

        self.problem, self.params = problem, params or planning_params(problem)
        p = self.params
        self.keep_bits = bits_of(keep)
        a = problem.target_arrays()
        self.tx0, self.ty0, self.tvx, self.tvy = (np.ascontiguousarray(a[k]) for k in ("x0_m", "y0_m", "vx_ms",
                                                                                            "vy_ms"))
        n_j = problem.n_targets
        self.duty_bits = np.zeros(n_j, dtype=np.int8)
        for d in problem.duties:
            b = B_RISK | (B_GIVE_WAY * d.give_way) | (B_STAND_ON * d.stand_on) | (B_NO_PORT * d.no_port) \
                | (B_NO_STARBOARD * d.no_starboard)
            self.duty_bits[d.index] = b
        by_index = {d.index for d in problem.duties}
        self.others = np.array([j for j in range(n_j) if j not in by_index and not problem.targets[j].stationary],
                               dtype=np.int64)
        self.any_stand_on = any(d.stand_on for d in problem.duties)
        self.all_stationary = all(tg.stationary for tg in problem.targets)
        self.restricted = problem.scenario.conditions.visibility == "restricted"
        ds = problem.ds_m
        self.c0, self.v0, self.ds = float(problem.course0_rad), float(problem.speed0_ms), float(ds)
        self.band = float(units.deg_to_rad(p.course_deadband_deg))
        self.big = float(units.deg_to_rad(p.apparent_course_deg) - 1e-9)
        self.half = float(units.deg_to_rad(RETURN_FAN_DEG))
        self.gw_range, self.gw_tcpa = float(p.give_way_range_ds * ds), float(p.give_way_tcpa_s)
        self.dcpa_risk = float(p.dcpa_risk_ds * ds)
        self.so_range, self.so_tcpa = float(p.stand_on_range_ds * ds), float(p.stand_on_tcpa_s)

    def forbidden(self, t, x, y, psi, v, onset) -> np.ndarray:
        """Boolean (S,) for own-ship states (arrays (S,)) reached from ``onset`` (t, x, y, psi, v arrays (S,))."""
        return self._bits(t, x, y, psi, v, onset, self.keep_bits) != 0

    def bits(self, t, x, y, psi, v, onset, vel=None, keep_bits: int | None = None) -> np.ndarray:
        """int8 (S,): the bit of every restriction in ``keep_bits`` (``rules.KEEP_BITS``; None: all four) that
        forbids the state on its own, whatever the restrictions this object keeps (``rules.rule_bits`` compiled).
        ``vel``: (vx, vy, onset vx, onset vy) arrays (S,) m/s as ``velocities`` gives them, when the caller has
        them."""
        return self._bits(t, x, y, psi, v, onset, bits_of(PRIORITY) if keep_bits is None else keep_bits, vel)

    def _bits(self, t, x, y, psi, v, onset, keep_bits: int, vel=None) -> np.ndarray:
        t, x, y, psi, v = (np.ascontiguousarray(a, dtype=float).reshape(-1) for a in (t, x, y, psi, v))
        o_t, o_x, o_y, o_psi, o_v = (np.ascontiguousarray(np.broadcast_to(np.asarray(a, float).reshape(-1),
                                                                          t.shape)) for a in onset)
        vx, vy, o_vx, o_vy = vel if vel is not None else (*velocities(v, psi), *velocities(o_v, o_psi))
        return self.judge(t, x, y, psi, v, vx, vy, o_t, o_x, o_y, o_psi, o_v, o_vx, o_vy, keep_bits)

    def judge(self, t, x, y, psi, v, vx, vy, o_t, o_x, o_y, o_psi, o_v, o_vx, o_vy, keep_bits: int) -> np.ndarray:
        """``bits`` of states given as contiguous float arrays (S,): (t, x, y, psi, v, vx, vy) of each and of its
        onset (``lattice_states`` gives them for the lattice's masks)."""
        out = np.zeros(t.shape, dtype=np.int8)
        if self.all_stationary or t.size == 0:
            return out
        p = self.params
        (k, ct, cx, cy, cpsi, cv, cvx, cvy, c_ot, c_ox, c_oy, _, c_ov, c_ovx, c_ovy, flags, ks, cs) = _candidates(
            t, x, y, psi, v, vx, vy, o_t, o_x, o_y, o_psi, o_v, o_vx, o_vy, self.c0, self.v0, self.band, self.big,
            float(p.speed_deadband_fraction), float(p.apparent_speed_fraction), keep_bits, self.tx0, self.ty0,
            self.tvx, self.tvy, self.others, float(p.tcpa_risk_s), float(p.dcpa_risk_ds * self.ds * (1.0 + 1e-6)))
        if k.size == 0:
            return out
        bits = np.repeat(self.duty_bits[None, :], k.size, axis=0)
        if ks.size:
            bits[ks, self.others[cs]] = self._pair_bits(ct[ks], cx[ks], cy[ks], cpsi[ks], cv[ks], self.others[cs])
        if self.restricted:  # rule 19(d) by the sector at the state (numpy: the audit's bearings, rounded as there)
            rel = _Relative(self.tx0 + self.tvx * ct[:, None] - cx[:, None], self.ty0 + self.tvy * ct[:, None]
                            - cy[:, None], self.tvx, self.tvy)
            no_port, no_starboard = restricted_sides(rel, cpsi[:, None], p)
            risk = (bits & B_RISK) != 0
            sides_off = bits & ~np.int8(B_NO_PORT | B_NO_STARBOARD)
            bits = np.where(risk, sides_off | (B_NO_PORT * no_port) | (B_NO_STARBOARD * no_starboard),
                            bits).astype(np.int8)
        out[k] = _verdicts(ct, cx, cy, cvx, cvy, cv, c_ot, c_ox, c_oy, c_ovx, c_ovy, c_ov, flags, bits,
                           self.tx0, self.ty0, self.tvx, self.tvy, self.c0, self.v0, self.ds, keep_bits,
                           self.any_stand_on, self.half, self.gw_range, self.gw_tcpa, self.dcpa_risk, self.so_range,
                           self.so_tcpa)
        return out

    def _pair_bits(self, t, x, y, psi, v, j) -> np.ndarray:
        """Duty bits of targets j at states (arrays (n,)) at risk: ``_flags``' class-to-duty table."""
        dx = self.tx0[j] + self.tvx[j] * t - x
        dy = self.ty0[j] + self.tvy[j] * t - y
        codes = classify(x, y, v * np.sin(psi), v * np.cos(psi), x + dx, y + dy, self.tvx[j], self.tvy[j],
                         ds_m=self.ds, visibility=self.problem.scenario.conditions.visibility, params=self.params,
                         own_heading_rad=psi, stationary=False)
        c = {e: codes == e.code for e in Encounter}
        starboard = np.asarray(units.wrap_pi(np.arctan2(dx, dy) - psi)) > 0.0
        side = c[Encounter.ABEAM] | c[Encounter.ABAFT_BEAM]
        give_way = (c[Encounter.HEAD_ON] | c[Encounter.OVERTAKING] | c[Encounter.CROSSING_GIVE_WAY]
                    | c[Encounter.FORWARD_OF_BEAM] | side)
        no_port = (c[Encounter.HEAD_ON] | c[Encounter.CROSSING_GIVE_WAY] | c[Encounter.CROSSING_STAND_ON]
                   | c[Encounter.FORWARD_OF_BEAM] | (side & ~starboard))
        at_risk = ~(c[Encounter.NO_RISK] | c[Encounter.STATIONARY])
        return (B_RISK * at_risk + B_GIVE_WAY * give_way + B_NO_PORT * no_port
                + B_NO_STARBOARD * (side & starboard)).astype(np.int8)
