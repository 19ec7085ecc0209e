"""Zone checks of the moves leaving one stage, vectorised over states, moves, targets and samples.

When stage n is final, each of its reachable states is screened against every target: the box
of everything the moves from the state can reach (along x across) must meet the box swept by
the target's zone reach over the moves' longest duration; the surviving (state, target) pairs
are screened again with the boxes of four subgroups of the state's moves (``Layout.sub_box``:
one-stage and longer moves, to port or straight on and to starboard). Surviving pairs are
expanded to (move, target) pairs, and each move's relative path is bounded by its chord (straight
at constant velocity between the move's ends; the samples are at most ``Layout.dev_m`` from the
chord point of their time): the time interval in which the chord is inside the zone's bounding
box (target frame, grown by ``dev_m``) selects the samples to evaluate. Of those, the target's
check samples (``check_samples``: every k-th sample and the arrival node, k the target's check
stride) inside her bounding box are tested at their own times, in two rounds (every 8th first;
the rest only for moves not yet found inside, since one sample inside a zone is enough). Every
screen is conservative: a sample it skips is outside the zone's bounding box at any risk scale,
so the result is that of testing every check sample.

All targets at once. At the default mesh a stage has a few hundred (state, target) pairs and the
cost is mostly per numpy call, so the pairs of all targets go through the screens together and
each round's samples through one ``ZoneChecker.classify`` call (the constant-scale risk bounds)
and one ``ZoneChecker.risk_inside`` call (the risk network, only at the samples the bounds leave
undecided, on moves not yet known to enter some zone). On the numpy path a stage with more than
``BATCH_PAIRS`` pairs (finer meshes, the colreg duties' wide lattice) is checked one target at a time
instead (``_check_target``, with ``ZoneChecker.inside``): there the arrays are large and the
target's data as scalars beat gathering it per move and sample. Both give the same penalised moves
(tested). With the compiled kernel (``checker.kernel``) every stage is checked all at once, the
screens, the expansions and the samples in numba (``kernel.near_states``, ``kernel.stage_entries``,
``kernel.check_entries``); the numpy functions here are their reference (the same entries, tested).

Check stride. Between two check samples the relative path (length l) can dip into a smooth
convex zone by at most about l^2 / (8 rho), rho the smallest curvature radius of its boundary;
k is the largest number of sample intervals with l^2 / (8 rho) <= clearance / 2, so circles are
checked every 1-5 samples and the ship shapes (with corners, or the ellipse's sharp ends) at every
sample. The planner's fine re-check of the chosen path catches what the samples miss.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .grid import Grid
from .kernel import GEO_COLUMNS, check_entries, near_states, stage_entries
from .layout import SUBS, edge_id
from .moves import MoveTable
from .zones import INSIDE, UNDECIDED

ROUND_STRIDES = (8, 1)
"""Check rounds: the first checks every 8th check sample of a move's interval and its arrival node, the
next the rest of the moves that the first did not penalise (a move needs only one sample inside a zone)."""
TARGET_ROUND_STRIDE = 4
"""The first round's stride of the one-target-at-a-time path (every 4th, then the rest)."""
BATCH_PAIRS = 600
"""On the numpy path, stages with at most this many (state, target) pairs after the first screen check all
targets at once (the per-call overhead of numpy and the risk network dominates there: the default mesh); larger
stages (finer meshes, the wide lattice of the colreg duties) one target at a time, where scalar target data beat
gathering it per move and sample. The compiled kernel checks every stage all at once: its entries and samples are
loops, not gathered arrays (a robust Monte Carlo sample of Table 1, whose wide lattice has stages of thousands of
pairs, went from 7.8 to 2.0 s median, 95.6 to 15.6 s for 7 samples, with the same plans: docs/decisions.md item
42)."""


class TargetGeometry:
    """Per-solve target data for the screens: frames, bounding boxes, velocities in the lattice frame."""

    def __init__(self, grid: Grid, checker, sample_dt: float):
        c0 = grid.course0_rad
        self.sin0, self.cos0 = math.sin(c0), math.cos(c0)
        # target motion in (along, cross): along = x sin c0 + y cos c0, cross = x cos c0 - y sin c0
        self.a0 = checker.x0 * self.sin0 + checker.y0 * self.cos0
        self.c0 = checker.x0 * self.cos0 - checker.y0 * self.sin0
        self.va = checker.vx * self.sin0 + checker.vy * self.cos0
        self.vc = checker.vx * self.cos0 - checker.vy * self.sin0
        self.reach = checker.reach_m
        # target frame (a', c') of an (along, cross) offset: a' = d . e_course, c' = d . e_starboard
        rel = checker.course_rad - c0
        self.ea = np.column_stack([np.cos(rel), np.sin(rel)])  # target course direction in (along, cross)
        self.ec = np.column_stack([-np.sin(rel), np.cos(rel)])  # her starboard
        self.box = checker.box_m  # (J, 4): a_lo, a_hi, c_lo, c_hi
        # the same as contiguous columns (J,), for gathers per entry and sample
        self.ea0, self.ea1 = self.ea[:, 0].copy(), self.ea[:, 1].copy()
        self.ec0, self.ec1 = self.ec[:, 0].copy(), self.ec[:, 1].copy()
        self.b_alo, self.b_ahi, self.b_clo, self.b_chi = (self.box[:, i].copy() for i in range(4))
        # check stride per target: a chord between checked samples (relative motion l) dips at most
        # l^2 / (8 rho) into a zone whose boundary curvature radius is >= rho; keep that below half the
        # clearance, l <= sqrt(4 rho C), with l = (V_own + V_j) k dt
        l_max = np.sqrt(4.0 * checker.curvature_m * checker.clearance_m)
        rel = (max(grid.speeds_ms) + checker.speed) * sample_dt
        self.stride = np.maximum(1, np.floor(l_max / rel)).astype(np.int64)
        # the same per target as one (J, 12) array for the compiled kernel (``kernel.check_entries``)
        self.table = np.ascontiguousarray(np.column_stack([getattr(self, name) for name in GEO_COLUMNS])
                                          .reshape(-1, len(GEO_COLUMNS)))
        """(J, 12), the columns ``kernel.GEO_COLUMNS``."""


def _slab(a, b, lo, hi, tmax):
    """Interval [enter, exit] of tau in [0, tmax] with lo <= a + b tau <= hi (arrays); empty if enter > exit."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo - a) / b
        t2 = (hi - a) / b
    still = b == 0
    inside = (a >= lo) & (a <= hi)
    enter = np.where(still, np.where(inside, 0.0, np.inf), np.minimum(t1, t2))
    leave = np.where(still, np.where(inside, tmax, -np.inf), np.maximum(t1, t2))
    return np.maximum(enter, 0.0), np.minimum(leave, tmax)


@dataclass
class CheckCache:
    """Check results of one solve, reused by its later passes (branch-and-bound passes, repairs).

    A move's check depends only on its start state and the time the path is there; a state kept
    by a pass has the same least-cost arrival in every later pass with a larger bound (a better
    arrival would come through a state whose cost plus bound already exceeded the smaller bound),
    so its checks are looked up by (stage, state, arrival time) instead of repeated.
    """

    entries: dict = field(default_factory=dict)
    """stage -> (checked states (sorted), their arrival times, penalised owner states, dest stages, edge ids)."""


def check_from_stage(n, grid, table, lay, checker, geo, c_row, t_row, pending, counters, cache=None) -> None:
    """Check every move leaving the reachable states of stage n against every target (see module doc)."""
    fin = np.flatnonzero(np.isfinite(c_row))
    entry = cache.entries.get(n) if cache is not None else None
    if entry is not None and fin.size and entry[0].size:
        done, done_t, owner, dest, eid = entry
        pos = np.minimum(np.searchsorted(done, fin), done.size - 1)
        known = (done[pos] == fin) & (done_t[pos] == t_row[fin])
        member = np.zeros(c_row.size, dtype=bool)  # set membership over the stage's states (np.isin's answer)
        member[fin[known]] = True
        reuse = member[owner]
        for st in np.unique(dest[reuse]):
            pending.setdefault(int(st), []).append(eid[reuse & (dest == st)])
        fin = fin[~known]
    found = ([], [], [])
    if fin.size:
        _check_states(n, fin, grid, table, lay, checker, geo, t_row, counters, found)
    owner, dest, eid = (np.concatenate(f) if f else np.zeros(0, dtype=np.int64) for f in found)
    for st in (np.unique(dest) if dest.size else ()):
        pending.setdefault(int(st), []).append(eid[dest == st])
    if cache is not None:
        if entry is not None:  # states re-checked at another time replace their old results
            old_done, old_t, old_owner, old_dest, old_eid = entry
            member = np.zeros(c_row.size, dtype=bool)
            member[fin] = True
            keep_old, keep_pen = ~member[old_done], ~member[old_owner]
            done = np.concatenate([old_done[keep_old], fin])
            order = np.argsort(done, kind="stable")
            entry = (done[order], np.concatenate([old_t[keep_old], t_row[fin]])[order],
                     np.concatenate([old_owner[keep_pen], owner]), np.concatenate([old_dest[keep_pen], dest]),
                     np.concatenate([old_eid[keep_pen], eid]))
        else:
            entry = (fin, t_row[fin], owner, dest, eid)
        cache.entries[n] = entry


def _check_states(n, fin, grid, table, lay, checker, geo, t_row, counters, found) -> None:
    """Check the moves leaving states ``fin`` of stage n against every target; append (owner state, dest
    stage, edge id) of the penalised moves (each once) to the three lists of ``found``.

    All targets at once: the (state, target) pairs that pass the reach-box screen are expanded to
    (move, target) entries, screened by the move's chord, expanded to the check samples in the chord's
    window, and the samples inside a target's bounding box are classified with the risk bounds in one
    ``ZoneChecker.classify`` call; the risk network is evaluated (``ZoneChecker.risk_inside``, two rounds)
    only at undecided samples of moves not yet known to enter some zone. With the compiled kernel
    (``checker.kernel``) the screens and expansions are ``kernel.near_states`` / ``kernel.stage_entries``
    and the samples ``kernel.check_entries``, the same steps in the same order.
    """
    n_lat = grid.n_lateral
    km, i_s = fin // n_lat, fin % n_lat
    t_s = t_row[fin]
    along = grid.along_m(n)
    cross = grid.cross_m(i_s)
    if checker.kernel is not None:
        near = near_states(km, t_s, cross, float(along), lay.km_box, geo.table, geo.reach)
    else:
        near = _near_states(km, t_s, cross, along, lay, geo)
    n_near = int(np.count_nonzero(near))
    if n_near == 0:
        return
    if n_near > BATCH_PAIRS and checker.kernel is None:  # a large stage: one target at a time (numpy path)
        counters["state_target_pairs"] += n_near
        for j in np.flatnonzero(near.any(axis=0)):
            res = _check_target(int(j), n, grid, table, lay, checker, geo, np.flatnonzero(near[:, j]), km, i_s,
                                t_s, along, cross, counters)
            if res is not None:
                found[0].append(fin[res[0]])
                found[1].append(res[1])
                found[2].append(res[2])
        return
    _check_batched(n, fin, near, km, i_s, t_s, cross, along, grid, table, lay, checker, geo, counters, found)


def _check_batched(n, fin, near, km, i_s, t_s, cross, along, grid, table, lay, checker, geo, counters, found):
    """``_check_states`` for a stage of at most ``BATCH_PAIRS`` near (state, target) pairs (``near`` (F, J)):
    all targets at once, from the subgroup screen to the penalised moves (appended to ``found``)."""
    n_lat = grid.n_lateral
    kd = checker.kernel
    if kd is not None:
        *entries, n_pairs = stage_entries(n, near, km, i_s, t_s, cross, float(along), n_lat, grid.n_stages,
                                          lay.sub_box, lay.sub_start, lay.sub_moves, table.dk, table.span,
                                          lay.chord_ms, lay.dev_m, table.duration_s, geo.table, geo.reach)
        counters["state_target_pairs"] += int(n_pairs)
    else:
        entries = _stage_entries(n, near, km, i_s, t_s, cross, along, grid, table, lay, geo, counters)
    if entries is None:
        return
    q, f_e, j_e, e_sm, lo, hi, sm_f, sm_q, sm_dest = entries
    if q.size == 0:
        return
    counters["move_target_checks"] += int(q.size)
    if kd is not None:  # the compiled kernel: the same samples and tests per entry, stopping at the first inside
        bad, counts = check_entries(
            q, f_e, j_e, e_sm, lo, hi, sm_q.size, lay.key, float(lay.key_stride), table.start, table.tau_s,
            table.along_m, table.cross_m, table.psi_rad, table.v_ms, geo.stride, t_s, cross, float(along), geo.sin0,
            geo.cos0, float(grid.course0_rad), geo.table, kd.tgt, kd.shape_code, kd.s_max, kd.exact, kd.use_risk,
            kd.gamma, kd.ds, kd.centre_offset, kd.fp, kd.w, kd.b, kd.dims, kd.acts)
        counters["margin_evaluations"] += int(counts[0])
        checker.evaluations["bound"] += int(counts[1])
        checker.evaluations["risk"] += int(counts[2])
    else:
        bad = _check_rounds(grid, table, lay, checker, geo, q, f_e, j_e, e_sm, lo, hi, sm_q.size, t_s, along,
                            cross, counters)
    bad = np.flatnonzero(bad)
    if bad.size == 0:
        return
    counters["penalised_moves"] += int(bad.size)
    found[0].append(fin[sm_f[bad]])
    found[1].append(n + table.span[sm_q[bad]])
    found[2].append(edge_id(lay, sm_q[bad], sm_dest[bad]))


def _near_states(km, t_s, cross, along, lay, geo) -> np.ndarray:
    """(F, J) bool: the reach box of the moves leaving state f (``Layout.km_box``, at along-track ``along`` (m),
    cross-track ``cross`` (F,) m, from time ``t_s`` (F,) s) meets the box swept by target j's zone reach."""
    box = lay.km_box[km]
    t_end = t_s + box[:, 3]
    ta1 = geo.a0[None, :] + geo.va[None, :] * t_s[:, None]
    ta2 = geo.a0[None, :] + geo.va[None, :] * t_end[:, None]
    tc1 = geo.c0[None, :] + geo.vc[None, :] * t_s[:, None]
    tc2 = geo.c0[None, :] + geo.vc[None, :] * t_end[:, None]
    r = geo.reach[None, :]
    return ((np.maximum(ta1, ta2) + r > along) & (np.minimum(ta1, ta2) - r < along + box[:, 0:1])
            & (np.maximum(tc1, tc2) + r > (cross + box[:, 1])[:, None])
            & (np.minimum(tc1, tc2) - r < (cross + box[:, 2])[:, None]))


def _stage_entries(n, near, km, i_s, t_s, cross, along, grid, table, lay, geo, counters):
    """The numpy path of ``kernel.stage_entries`` (its reference): from the near (state, target) pairs (``near``
    (F, J)) to the (move, target) entries (q, f_e, j_e, e_sm, lo, hi) and the state-moves (sm_f, sm_q, sm_dest);
    None when no pair passes the subgroup screen."""
    n_lat = grid.n_lateral
    pf, pj = np.nonzero(near)
    # the same for the near pairs with the reach box of each subgroup of the state's moves (``Layout.sub_box``)
    subs = km[pf][:, None] * SUBS + np.arange(SUBS)  # (P, SUBS)
    sb = lay.sub_box[subs]
    ts = t_s[pf][:, None]
    t_end = ts + sb[..., 3]
    a0, va, c0, vc = geo.a0[pj][:, None], geo.va[pj][:, None], geo.c0[pj][:, None], geo.vc[pj][:, None]
    ta1, ta2, tc1, tc2 = a0 + va * ts, a0 + va * t_end, c0 + vc * ts, c0 + vc * t_end
    r = geo.reach[pj][:, None]
    xc = cross[pf][:, None]
    near = ((np.maximum(ta1, ta2) + r > along) & (np.minimum(ta1, ta2) - r < along + sb[..., 0])
            & (np.maximum(tc1, tc2) + r > xc + sb[..., 1]) & (np.minimum(tc1, tc2) - r < xc + sb[..., 2])
            & (lay.sub_start[subs + 1] > lay.sub_start[subs]))
    p_i, s_i = np.nonzero(near)
    if p_i.size == 0:
        return None
    pc_, pj = pf[p_i] * SUBS + s_i, pj[p_i]  # (state x subgroup, target) pairs
    counters["state_target_pairs"] += int(pc_.size)
    # the moves of the (state, subgroup) combinations with a near target, kept when they end on the
    # lattice: "state-moves"
    mark = np.zeros(km.size * SUBS, dtype=bool)
    mark[pc_] = True
    combos = np.flatnonzero(mark)
    fs = combos // SUBS
    sid = km[fs] * SUBS + combos % SUBS
    k0 = lay.sub_start[sid]
    cnt = lay.sub_start[sid + 1] - k0
    pos = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    sm_f = np.repeat(fs, cnt)
    sm_c = np.repeat(combos, cnt)
    sm_q = lay.sub_moves[np.repeat(k0, cnt) + pos]
    sm_dest = i_s[sm_f] + table.dk[sm_q]
    keep = (sm_dest >= 0) & (sm_dest < n_lat) & (n + table.span[sm_q] <= grid.n_stages)
    sm_f, sm_q, sm_dest, sm_c = sm_f[keep], sm_q[keep], sm_dest[keep], sm_c[keep]
    sm_cnt = np.bincount(sm_c, minlength=km.size * SUBS)
    sm_start = np.cumsum(sm_cnt) - sm_cnt
    # (move, target) entries: every pair's state-moves
    cnt = sm_cnt[pc_]
    e_sm = np.repeat(sm_start[pc_] - (np.cumsum(cnt) - cnt), cnt) + np.arange(int(cnt.sum()))
    j_e = np.repeat(pj, cnt)
    q, f_e = sm_q[e_sm], sm_f[e_sm]
    # each move's chord relative to the target, in her frame, against her box grown by the move's dev
    # (what depends on the pair only is computed per pair and repeated over its moves)
    f_p = pc_ // SUBS
    ts = t_s[f_p]
    va, vc = geo.va[pj], geo.vc[pj]
    da = along - (geo.a0[pj] + va * ts)
    dc = cross[f_p] - (geo.c0[pj] + vc * ts)
    ea0, ea1, ec0, ec1 = geo.ea0[pj], geo.ea1[pj], geo.ec0[pj], geo.ec1[pj]
    p1, p2 = np.repeat(da * ea0 + dc * ea1, cnt), np.repeat(da * ec0 + dc * ec1, cnt)
    va, vc, ea0, ea1, ec0, ec1 = (np.repeat(a, cnt) for a in (va, vc, ea0, ea1, ec0, ec1))
    wa = lay.chord_ms[q, 0] - va
    wc = lay.chord_ms[q, 1] - vc
    dev = lay.dev_m[q]
    dur = table.duration_s[q]
    bx = [np.repeat(geo.box[pj, i], cnt) for i in range(4)]
    lo1, hi1 = _slab(p1, wa * ea0 + wc * ea1, bx[0] - dev, bx[1] + dev, dur)
    lo2, hi2 = _slab(p2, wa * ec0 + wc * ec1, bx[2] - dev, bx[3] + dev, dur)
    lo, hi = np.maximum(lo1, lo2), np.minimum(hi1, hi2)
    hit = np.flatnonzero(lo <= hi)
    return q[hit], f_e[hit], j_e[hit], e_sm[hit], lo[hit], hi[hit], sm_f, sm_q, sm_dest


def _sample_comb(lay, table, q, lo, hi, k):
    """Which check samples of moves q (n,) fall in their time windows [lo, hi] (n,), seconds.

    The samples (never the start) of move q whose times fall in [lo, hi] are [s_lo, s_hi); target j's
    check samples (``check_samples``) among them are b + l k for l = l_lo..l_hi (b = the move's first
    sample after its start, k (scalar or (n,)) the target's stride), plus the move's last sample (its
    arrival node) where ``extra``: it is in the window but off that comb. Returns (b, l_lo, l_hi, last,
    extra), arrays (n,).
    """
    off = q * lay.key_stride
    s_lo = np.maximum(np.searchsorted(lay.key, off + lo, side="left"), table.start[q] + 1)
    n_smp = np.maximum(np.searchsorted(lay.key, off + hi, side="right") - s_lo, 0)
    b = table.start[q] + 1
    s_hi = s_lo + n_smp
    l_lo = -((b - s_lo) // k)  # ceil((s_lo - b) / k)
    l_hi = (s_hi - 1 - b) // k
    last = table.start[q + 1] - 1
    extra = (last >= s_lo) & (last < s_hi) & ((last - b) % k != 0)
    return b, l_lo, l_hi, last, extra


def _check_rounds(grid, table, lay, checker, geo, q, f_e, j_e, e_sm, lo, hi, n_sm, t_s, along, cross, counters):
    """The numpy path of ``_check_states``' last step (the reference of ``kernel.check_entries``): the check
    samples of (move, target) entries in their chord windows, in two rounds; returns the penalised state-moves
    (bool (n_sm,))."""
    # two rounds: l % 8 == 0 and the arrival first, then the others only for moves not yet penalised
    k = geo.stride[j_e]
    b, l_lo, l_hi, last, extra = _sample_comb(lay, table, q, lo, hi, k)
    cross_e, ts_e = cross[f_e], t_s[f_e]
    bad = np.zeros(n_sm, dtype=bool)
    for rnd, stride in enumerate(ROUND_STRIDES):
        if rnd == 0:  # l = stride * u, u = ceil(l_lo / stride) .. floor(l_hi / stride), then the arrival
            u_lo = -((-l_lo) // stride)
            n_comb = np.maximum(l_hi // stride - u_lo + 1, 0)
            m_p = n_comb + extra
            e = np.repeat(np.arange(q.size), m_p)
            u = np.arange(e.size) - np.repeat(np.cumsum(m_p) - m_p, m_p)
            ell = (u_lo[e] + u) * stride
        else:  # the next comb's l, of the entries whose move is not yet penalised
            live = np.flatnonzero(~bad[e_sm])
            m_p = np.maximum(l_hi[live] - l_lo[live] + 1, 0)
            e = np.repeat(live, m_p)
            ell = l_lo[e] + np.arange(e.size) - np.repeat(np.cumsum(m_p) - m_p, m_p)
            new = (ell % stride == 0) & (ell % ROUND_STRIDES[rnd - 1] != 0)
            e, ell = e[new], ell[new]
        if e.size == 0:
            continue
        si = np.where(ell > l_hi[e], last[e], b[e] + ell * k[e]) if rnd == 0 else b[e] + ell * k[e]
        # the samples inside the target's bounding box (her frame) at the largest scale
        jp = j_e[e]
        t = ts_e[e] + table.tau_s.take(si)
        pa = along + table.along_m.take(si)
        pc = cross_e[e] + table.cross_m.take(si)
        da = pa - (geo.a0.take(jp) + geo.va.take(jp) * t)
        dc = pc - (geo.c0.take(jp) + geo.vc.take(jp) * t)
        a = da * geo.ea0.take(jp) + dc * geo.ea1.take(jp)
        c = da * geo.ec0.take(jp) + dc * geo.ec1.take(jp)
        inb = np.flatnonzero((a >= geo.b_alo.take(jp)) & (a <= geo.b_ahi.take(jp))
                             & (c >= geo.b_clo.take(jp)) & (c <= geo.b_chi.take(jp)))
        counters["margin_evaluations"] += int(inb.size)
        if inb.size == 0:
            continue
        si, jp, t, smp = si[inb], jp[inb], t[inb], e_sm[e[inb]]
        x_p, y_p = grid.to_world(pa[inb], pc[inb])
        psi = grid.course0_rad + table.psi_rad.take(si)
        v = table.v_ms.take(si)
        code = checker.classify(jp, t, x_p, y_p, psi, v)
        bad[smp[code == INSIDE]] = True  # inside at any risk scale
        # the risk network only where the bounds do not decide, on moves not yet known to enter a zone
        sel = np.flatnonzero((code == UNDECIDED) & ~bad[smp])
        if sel.size:
            bad[smp[sel[checker.risk_inside(jp[sel], t[sel], x_p[sel], y_p[sel], psi[sel], v[sel])]]] = True
    return bad


def _check_target(j, n, grid, table, lay, checker, geo, f_idx, km, i_s, t_s, along, cross, counters):
    """Check the moves leaving states ``f_idx`` (indices into the stage's states being checked) against
    target j alone, with ``ZoneChecker.inside``: the path of large stages (see ``BATCH_PAIRS``). Returns
    (state index into ``f_idx``'s array, destination stage, edge id) of the moves that enter her zone, or
    None."""
    n_lat = grid.n_lateral
    k0 = lay.km_start[km[f_idx]]
    cnt = lay.km_start[km[f_idx] + 1] - k0
    rep = np.repeat(np.arange(f_idx.size), cnt)
    q = lay.km_moves[np.repeat(k0 - np.cumsum(cnt) + cnt, cnt) + np.arange(rep.size)]
    f_e = f_idx[rep]
    i_dest = i_s[f_e] + table.dk[q]
    keep = (i_dest >= 0) & (i_dest < n_lat) & (n + table.span[q] <= grid.n_stages)
    q, f_e, i_dest = q[keep], f_e[keep], i_dest[keep]
    # each move's chord relative to the target, in her frame, against her box grown by the move's dev
    da = along - (geo.a0[j] + geo.va[j] * t_s[f_e])
    dc = cross[f_e] - (geo.c0[j] + geo.vc[j] * t_s[f_e])
    wa = lay.chord_ms[q, 0] - geo.va[j]
    wc = lay.chord_ms[q, 1] - geo.vc[j]
    (ea0, ea1), (ec0, ec1) = geo.ea[j], geo.ec[j]
    dev = lay.dev_m[q]
    bx = geo.box[j]
    dur = table.duration_s[q]
    lo1, hi1 = _slab(da * ea0 + dc * ea1, wa * ea0 + wc * ea1, bx[0] - dev, bx[1] + dev, dur)
    lo2, hi2 = _slab(da * ec0 + dc * ec1, wa * ec0 + wc * ec1, bx[2] - dev, bx[3] + dev, dur)
    lo, hi = np.maximum(lo1, lo2), np.minimum(hi1, hi2)
    hit = lo <= hi
    q, f_e, i_dest, lo, hi = q[hit], f_e[hit], i_dest[hit], lo[hit], hi[hit]
    if q.size == 0:
        return None
    counters["move_target_checks"] += int(q.size)
    # two rounds: l % 4 == 0 and the arrival first, then the others only for moves not yet penalised
    k = int(geo.stride[j])
    b, l_lo, l_hi, last, extra = _sample_comb(lay, table, q, lo, hi, k)
    m_p = np.maximum(l_hi - l_lo + 1, 0) + extra
    pair_of = np.repeat(np.arange(q.size), m_p)
    ell = l_lo[pair_of] + np.arange(pair_of.size) - np.repeat(np.cumsum(m_p) - m_p, m_p)
    is_extra = extra[pair_of] & (ell > l_hi[pair_of])
    sample_all = np.where(is_extra, last[pair_of], b[pair_of] + ell * k)
    first = is_extra | (ell % TARGET_ROUND_STRIDE == 0)
    bad = np.zeros(q.size, dtype=bool)
    for rnd in (0, 1):
        sel = np.flatnonzero(first) if rnd == 0 else np.flatnonzero(~first & ~bad[pair_of])
        if sel.size == 0:
            continue
        prep = pair_of[sel]
        si = sample_all[sel]
        fp = f_e[prep]
        t = t_s[fp] + table.tau_s[si]
        pa = along + table.along_m[si]
        pc = cross[fp] + table.cross_m[si]
        da = pa - (geo.a0[j] + geo.va[j] * t)
        dc = pc - (geo.c0[j] + geo.vc[j] * t)
        a = da * ea0 + dc * ea1
        c = da * ec0 + dc * ec1
        inb = np.flatnonzero((a >= bx[0]) & (a <= bx[1]) & (c >= bx[2]) & (c <= bx[3]))
        counters["margin_evaluations"] += int(inb.size)
        if inb.size == 0:
            continue
        si = si[inb]
        x_p, y_p = grid.to_world(pa[inb], pc[inb])
        hit = checker.inside(j, t[inb], x_p, y_p, grid.course0_rad + table.psi_rad[si], table.v_ms[si])
        bad[prep[inb[hit]]] = True
    bad = np.flatnonzero(bad)
    if bad.size == 0:
        return None
    counters["penalised_moves"] += int(bad.size)
    return f_e[bad], n + table.span[q[bad]], edge_id(lay, q[bad], i_dest[bad])



def check_samples(table: MoveTable, q: int, stride: int) -> np.ndarray:
    """Indices (into the table's flat sample arrays) of the samples of move q checked against a target
    whose check stride is ``stride``: every stride-th sample after the start, and the arrival node."""
    b, last = int(table.start[q]) + 1, int(table.start[q + 1]) - 1
    comb = np.arange(b, last + 1, stride)
    return comb if comb[-1] == last else np.append(comb, last)
