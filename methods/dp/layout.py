"""The move table arranged for the dense recursion and the checks on one lattice.

Layout. Moves are grouped by destination (k, m); each group has ``Qmax`` slots (padded). For
every stage the candidates form one array (G, I, Qmax): gathered source costs plus move times
(plus the penalties found for this stage), reduced by ``argmin`` over the slot axis. The costs of
all stages live in one flat array with ``Lmax`` leading rows of +inf, so each candidate's source
is a fixed offset from the destination stage's row; a candidate whose source is off the band
points at a cell that is always +inf.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .moves import MoveTable

SUBS = 4
"""Subgroups of the moves leaving one (speed, heading), each with its own reach box for the zone checks'
first screen: one-stage moves to port or straight on, one-stage moves to starboard, and the same for
the moves over more stages."""


@dataclass(frozen=True, eq=False)
class Layout:
    """The move table arranged for the dense recursion and the checks on a lattice (see module docstring)."""

    n_groups: int
    q_max: int
    n_lateral: int
    span_max: int
    slot_q: np.ndarray
    """(G, Qmax) move of each slot, -1 for padding."""
    rel: np.ndarray
    """(G, I, Qmax) offset of each candidate's source cell from the start of row n - Lmax (padded rows)."""
    dur: np.ndarray
    """(G, 1, Qmax) move duration (s), +inf on padding."""
    group_of_q: np.ndarray
    """(Q,) destination group g of each move."""
    slot_of_q: np.ndarray
    """(Q,) slot j of each move within its group."""
    km_start: np.ndarray
    """(K M + 1,) CSR offsets of the moves leaving each (speed, heading)."""
    km_moves: np.ndarray
    """Moves sorted by their origin (speed, heading)."""
    km_box: np.ndarray
    """(K M, 4): along max, cross min, cross max (m) of all samples of the moves leaving it, longest duration (s)."""
    chord_ms: np.ndarray
    """(Q, 2) chord velocity (along, cross) in m/s: end offset / duration."""
    dev_m: np.ndarray
    """(Q,) largest distance of a sample from the chord point of the same time (m)."""
    key: np.ndarray
    """(S,) sample times made globally increasing: tau + q x key_stride (for searchsorted)."""
    key_stride: float
    n_edges: int
    """Valid (slot, node) candidates per stage."""
    sub_start: np.ndarray
    """(K M SUBS + 1,) CSR offsets of the moves leaving each (speed, heading) by subgroup (``SUBS`` per origin:
    one-stage moves to port or straight, one-stage to starboard, longer ones to port or straight, to starboard)."""
    sub_moves: np.ndarray
    """Moves sorted by origin (speed, heading), then subgroup."""
    sub_box: np.ndarray
    """(K M SUBS, 4): ``km_box`` of each subgroup's moves (zeros for an empty subgroup)."""
    slot_src: np.ndarray
    """(G, Qmax) origin group (k M + m) of each slot's move (0 on padding)."""
    slot_span: np.ndarray
    """(G, Qmax) stages of each slot's move (0 on padding)."""


@functools.lru_cache(maxsize=32)
def layout(table: MoveTable, n_lateral: int, n_headings: int, n_speeds: int) -> Layout:
    """The layout of ``table`` on a lattice of ``n_lateral`` nodes (cached per table object)."""
    n_groups = n_speeds * n_headings
    dest = table.k_to * n_headings + table.m_to
    counts = np.bincount(dest, minlength=n_groups)
    q_max = int(counts.max())
    order = np.argsort(dest, kind="stable")
    slot_q = np.full((n_groups, q_max), -1, dtype=np.int64)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    pos = np.arange(order.size) - np.repeat(first, counts)
    slot_q[dest[order], pos] = order
    slot_of_q = np.empty(table.n_moves, dtype=np.int64)
    slot_of_q[order] = pos
    span_max = int(table.span.max())
    s_cells = n_groups * n_lateral + 1  # one row: every state plus a cell that stays +inf
    i = np.arange(n_lateral)
    q = np.where(slot_q >= 0, slot_q, 0)[:, None, :]  # (G, 1, Qmax)
    src_i = i[None, :, None] - table.dk[q]
    src_km = table.k_from[q] * n_headings + table.m_from[q]
    invalid = (slot_q[:, None, :] < 0) | (src_i < 0) | (src_i >= n_lateral)
    rel = (span_max - table.span[q]) * s_cells + src_km * n_lateral + src_i
    spare = span_max * s_cells + s_cells - 1  # the destination row's +inf cell
    rel = np.where(invalid, spare, rel).astype(np.intp)
    dur = np.where(slot_q >= 0, table.duration_s[np.where(slot_q >= 0, slot_q, 0)], np.inf)[:, None, :]
    src_group = table.k_from * n_headings + table.m_from
    km_order = np.argsort(src_group, kind="stable")
    km_start = np.concatenate([[0], np.cumsum(np.bincount(src_group, minlength=n_groups))])
    km_box = np.zeros((n_groups, 4))
    for km in range(n_groups):
        for qq in km_order[km_start[km]:km_start[km + 1]]:
            sl = slice(table.start[qq], table.start[qq + 1])
            km_box[km, 0] = max(km_box[km, 0], table.along_m[sl].max())
            km_box[km, 1] = min(km_box[km, 1], table.cross_m[sl].min())
            km_box[km, 2] = max(km_box[km, 2], table.cross_m[sl].max())
            km_box[km, 3] = max(km_box[km, 3], table.duration_s[qq])
    # the same boxes by subgroup: a tighter screen of the targets near each state's moves
    sub = src_group * SUBS + 2 * (table.span > 1) + (table.m_to > table.m_from)
    sub_order = np.argsort(sub, kind="stable")
    sub_start = np.concatenate([[0], np.cumsum(np.bincount(sub, minlength=n_groups * SUBS))])
    sub_box = np.zeros((n_groups * SUBS, 4))
    for qq in range(table.n_moves):
        sl = slice(table.start[qq], table.start[qq + 1])
        bx = sub_box[sub[qq]]
        bx[0] = max(bx[0], table.along_m[sl].max())
        bx[1] = min(bx[1], table.cross_m[sl].min())
        bx[2] = max(bx[2], table.cross_m[sl].max())
        bx[3] = max(bx[3], table.duration_s[qq])
    last = table.start[1:] - 1
    chord = np.column_stack([table.along_m[last], table.cross_m[last]]) / table.duration_s[:, None]
    qs = np.repeat(np.arange(table.n_moves), table.n_samples)
    dev = np.hypot(table.along_m - chord[qs, 0] * table.tau_s, table.cross_m - chord[qs, 1] * table.tau_s)
    dev_m = np.maximum.reduceat(dev, table.start[:-1])
    stride = float(table.duration_s.max()) + 10.0
    return Layout(n_groups, q_max, n_lateral, span_max, slot_q, rel, dur, dest, slot_of_q, km_start, km_order, km_box,
                  chord, dev_m, table.tau_s + qs * stride, stride, int((~invalid).sum()), sub_start, sub_order,
                  sub_box, np.where(slot_q >= 0, src_km[:, 0, :], 0), np.where(slot_q >= 0, table.span[q[:, 0, :]], 0))


def edge_id(lay: Layout, q, i_dest):
    """Flat index of the candidate (move q into node i_dest) in a stage's (G, I, Qmax) candidate array."""
    return (lay.group_of_q[q] * lay.n_lateral + i_dest) * lay.q_max + lay.slot_of_q[q]
