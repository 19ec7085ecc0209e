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
from workbench.colreg.planning import RETURN_FAN_DEG, Restriction, _Relative, restricted_sides

from .kernel import njit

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
def _risky_pairs(t, x, y, psi, v, tx0, ty0, tvx, tvy, others, tcpa_risk, dcpa_lim):
    """(state, column of ``others``) pairs at risk on the current heading (``_flags``' screen): int64 arrays."""
    n, m = t.shape[0], others.shape[0]
    ks = np.empty(n * m, dtype=np.int64)
    cs = np.empty(n * m, dtype=np.int64)
    p = 0
    for k in range(n):
        ovx, ovy = v[k] * math.sin(psi[k]), v[k] * math.cos(psi[k])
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
def _clear(dx, dy, tvx, tvy, tcpa_now, v, c0, half):
    """``_Relative.clear`` for one pair."""
    rng = math.hypot(dx, dy)
    off = abs(_wrap(math.atan2(dx, dy) - c0))
    cmax = 1.0 if off <= half else math.cos(off - half)
    return (tcpa_now <= 0.0) and (dx * tvx + dy * tvy >= v * rng * cmax)


@njit
def _verdicts(t, x, y, psi, v, o_t, o_x, o_y, o_psi, o_v, flags, bits, tx0, ty0, tvx, tvy, c0, v0, ds, keep_bits,
              any_stand_on, half, gw_range, gw_tcpa, dcpa_risk, so_range, so_tcpa):
    """``_forbidden_candidates``: the verdict (S,) of each candidate state, with its duty bits (S, J)."""
    n, n_j = t.shape[0], tx0.shape[0]
    bad = np.zeros(n, dtype=np.bool_)
    ovx0, ovy0 = v0 * math.sin(c0), v0 * math.cos(c0)
    for k in range(n):
        ovx, ovy = v[k] * math.sin(psi[k]), v[k] * math.cos(psi[k])
        oovx, oovy = o_v[k] * math.sin(o_psi[k]), o_v[k] * math.cos(o_psi[k])
        no_port = no_starboard = late = early = gw_any = active_any = False
        for j in range(n_j):
            bj = bits[k, j]
            if not (bj & B_RISK):
                continue
            dx = tx0[j] + tvx[j] * t[k] - x[k]
            dy = ty0[j] + tvy[j] * t[k] - y[k]
            tc = _tcpa(dx, dy, tvx[j] - ovx, tvy[j] - ovy)
            active = not _clear(dx, dy, tvx[j], tvy[j], tc, v[k], c0, half)
            gw = active and (bj & B_GIVE_WAY) != 0
            gw_any = gw_any or gw
            active_any = active_any or active
            need_onset = (keep_bits & 1) or (any_stand_on and (keep_bits & 8))
            if need_onset:
                odx = tx0[j] + tvx[j] * o_t[k] - o_x[k]
                ody = ty0[j] + tvy[j] * o_t[k] - o_y[k]
            if keep_bits & 1:
                toc = _tcpa(odx, ody, tvx[j] - oovx, tvy[j] - oovy)
                turning = active or not _clear(odx, ody, tvx[j], tvy[j], toc, o_v[k], c0, half)
                if turning and (bj & B_NO_PORT):
                    no_port = True
                if turning and (bj & B_NO_STARBOARD):
                    no_starboard = True
            if (keep_bits & 4) and gw:
                t0 = _tcpa(dx, dy, tvx[j] - ovx0, tvy[j] - ovy0)
                tt = max(t0, 0.0)
                if (math.hypot(dx, dy) < gw_range) and (t0 < gw_tcpa) and \
                        (math.hypot(dx + (tvx[j] - ovx0) * tt, dy + (tvy[j] - ovy0) * tt) <= dcpa_risk):
                    late = True
            if any_stand_on and (keep_bits & 8) and active and (bj & B_STAND_ON):
                if (math.hypot(odx, ody) > so_range) and (_tcpa(odx, ody, tvx[j] - ovx0, tvy[j] - ovy0) > so_tcpa):
                    early = True
        f = flags[k]
        b = False
        if keep_bits & 1:
            b = b or (no_port and (f & 4) != 0) or (no_starboard and (f & 8) != 0)
        if keep_bits & 4:
            b = b or (late and (f & 1) != 0)
        if any_stand_on and (keep_bits & 8):
            b = b or (early and (f & 2) != 0 and not gw_any and (f & 1) == 0)
        if keep_bits & 2:
            b = b or (active_any and (f & 16) != 0)
        bad[k] = b
    return bad


KEEP_BITS = {Restriction.TURN_SIDE: 1, Restriction.APPARENT: 2, Restriction.AMPLE_TIME: 4, Restriction.STAND_ON: 8}


class CompiledRules:
    """``forbidden_states(problem, problem.duties, ..., keep=keep)`` compiled, for one problem and set of
    restrictions."""

    def __init__(self, problem, keep, params=None):
        from workbench.colreg.planning import planning_params

        self.problem, self.params = problem, params or planning_params(problem)
        p = self.params
        self.keep_bits = sum(KEEP_BITS[r] for r in keep)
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
        t, x, y, psi, v = (np.ascontiguousarray(a, dtype=float).reshape(-1) for a in (t, x, y, psi, v))
        o_t, o_x, o_y, o_psi, o_v = (np.ascontiguousarray(np.broadcast_to(np.asarray(a, float).reshape(-1),
                                                                          t.shape)) for a in onset)
        out = np.zeros(t.shape, dtype=bool)
        if self.all_stationary or t.size == 0:
            return out
        p = self.params
        flags, cand = _front(t, psi, v, o_psi, o_v, self.c0, self.v0, self.band, self.big,
                             float(p.speed_deadband_fraction), float(p.apparent_speed_fraction), self.keep_bits)
        k = np.flatnonzero(cand)
        if k.size == 0:
            return out
        ct, cx, cy, cpsi, cv = t[k], x[k], y[k], psi[k], v[k]
        bits = np.repeat(self.duty_bits[None, :], k.size, axis=0)
        if self.others.size:
            ks, cs = _risky_pairs(ct, cx, cy, cpsi, cv, self.tx0, self.ty0, self.tvx, self.tvy, self.others,
                                  float(p.tcpa_risk_s), float(p.dcpa_risk_ds * self.ds * (1.0 + 1e-6)))
            if ks.size:
                bits[ks, self.others[cs]] = self._pair_bits(ct[ks], cx[ks], cy[ks], cpsi[ks], cv[ks], self.others[cs])
        if self.restricted:  # rule 19(d) by the sector at the state (numpy: the audit's bearings, rounded as there)
            rel = _Relative(self.tx0 + self.tvx * ct[:, None] - cx[:, None], self.ty0 + self.tvy * ct[:, None]
                            - cy[:, None], self.tvx, self.tvy)
            no_port, no_starboard = restricted_sides(rel, cpsi[:, None], p)
            risk = (bits & B_RISK) != 0
            keep_bits = bits & ~np.int8(B_NO_PORT | B_NO_STARBOARD)
            bits = np.where(risk, keep_bits | (B_NO_PORT * no_port) | (B_NO_STARBOARD * no_starboard),
                            bits).astype(np.int8)
        out[k] = _verdicts(ct, cx, cy, cpsi, cv, o_t[k], o_x[k], o_y[k], o_psi[k], o_v[k], flags[k], bits,
                           self.tx0, self.ty0, self.tvx, self.tvy, self.c0, self.v0, self.ds, self.keep_bits,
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
