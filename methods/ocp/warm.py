"""Warm starts of the CasADi planners: the previous solve's primal-dual point, shifted in time.

A closed-loop simulation (``workbench.sim``) re-plans every few tens of seconds from the own ship's state at
that moment. The NLP of the re-plan has the structure of the previous one (same transcription, grid, target
count and slots: the solver ``transcription.cached`` built is reused), and its solution is close to the
previous solution's remainder. ``shifted_start(details, dt_s)`` turns the previous solve
(``SolveDetails``) into a ``WarmStart`` for a problem that starts ``dt_s`` seconds later:

- the guess: the previous NLP's state points at their times minus ``dt_s`` (those still ahead), with their
  interval controls, final time T - dt_s and the same slack e (``Transcription.pack`` interpolates it onto the
  new points and puts the new initial state first);
- the multipliers: each per-time block mapped from the new grid onto the old one, new normalised time tau ->
  old (dt_s + tau T_new) / T_old, and interpolated linearly per channel: the state, control and interval-length
  bound multipliers, the collocation / continuity equations' (the costates) and the equal-interval links;
  the zone slots' and cheap rows' multipliers from the nearest old path point (the slots are refilled from the
  guess, nearest targets first, so a slot mostly holds the same target as before; where it does not, the
  multiplier is only a poorer start); the terminal rows unchanged;
- under the colreg policy, the previous solve's course bounds (the duties along the DP plan it started from,
  ``duties.dp_course_bounds``) at their times minus ``dt_s``, with the duties they were made for: a re-plan
  with the same duties keeps the manoeuvre the previous solve kept (its side, its alteration and hold
  windows) instead of the bounds of a new DP plan, which the shifted solution need not meet (measured on
  Table 1's closed loop: 20-30 IPOPT iterations a warm re-plan and 6 of 28 locally infeasible with the new
  DP plan's bounds; docs/decisions.md item 44).

``_OcpMethod.solve_with_details(problem, start=...)`` takes it: the guess replaces the DP / straight guess
and, with multipliers of the right sizes, the first IPOPT solve is the warm variant (``SOLVER_VARIANTS``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.colreg.planning import CourseBounds

from .transcription import TrajectoryGuess


@dataclass(frozen=True)
class WarmStart:
    """A start for ``solve_with_details``: a trajectory guess and, optionally, multipliers (lam_g (n_g,), lam_x
    (n_w,)) of a solve with the same structure (used only when their sizes are the new NLP's)."""

    guess: TrajectoryGuess
    lam_g: np.ndarray | None = None
    lam_x: np.ndarray | None = None
    source: str = "shifted previous solution"
    course_bounds: CourseBounds | None = None
    """The previous solve's course bounds shifted to the new start (None: none were imposed)."""
    duties: tuple = ()
    """((target id, encounter value), ...) the course bounds were made for: used only for a problem with these."""


def _interp_rows(values: np.ndarray, tau_old: np.ndarray, tau_new: np.ndarray) -> np.ndarray:
    """Rows (n, ...) given at increasing tau_old (n,) interpolated at tau_new (m,) per channel (clamped at the ends)."""
    v = values.reshape(values.shape[0], -1)
    out = np.column_stack([np.interp(tau_new, tau_old, v[:, c]) for c in range(v.shape[1])]) if v.size else v
    return out.reshape((tau_new.size,) + values.shape[1:])


def shifted_start(details, dt_s: float) -> WarmStart | None:
    """The ``WarmStart`` of a problem starting ``dt_s`` (s, >= 0) after the one ``details`` (``SolveDetails``) solved;
    None when that solve has no finite solution or nothing of it is left after ``dt_s``."""
    tr, res = details.transcription, details.result
    if res is None or not res.finite:
        return None
    sol = tr.unpack(res.w)
    T_old = float(sol["T"])
    T_new = T_old - float(dt_s)
    if not T_new > 0.05 * T_old:
        return None
    N = tr.n_intervals
    t_pts = tr.tau_points * T_old - dt_s
    ahead = t_pts > 0.0
    X = sol["X"][ahead].copy()
    X[:, 5] = t_pts[ahead]
    k = np.minimum((tr.tau_points[ahead] * N).astype(int), N - 1)  # the interval each point lies in
    guess = TrajectoryGuess(t_pts[ahead], X, sol["U"][k], T_new, sol["e"], "shifted")

    def old_tau(tau):  # the old normalised time of a new normalised time
        return (dt_s + np.asarray(tau) * T_new) / T_old

    mid = (np.arange(N) + 0.5) / N
    lam_x = np.asarray(res.lam_x, float).copy()
    lam_x[tr.ix_points] = _interp_rows(res.lam_x[tr.ix_points], tr.tau_points, old_tau(tr.tau_points))
    lam_x[tr.ix_points[0]] = 0.0  # the fixed initial state: its bound multipliers are the new solve's own
    lam_x[tr.iu] = _interp_rows(res.lam_x[tr.iu], mid, old_tau(mid))
    lam_x[tr.ih] = _interp_rows(res.lam_x[tr.ih], mid, old_tau(mid))
    lam_g = np.asarray(res.lam_g, float).copy()
    for name, (sl, _kind) in tr.g_blocks.items():
        rows = res.lam_g[sl]
        if name == "collocation":
            d = int(tr.settings["degree"])
            pts = (np.arange(N)[:, None] * (d + 1) + np.arange(1, d + 1)[None, :]).reshape(-1)
            tau = tr.tau_points[pts]
            lam_g[sl] = _interp_rows(res.lam_g[sl].reshape(N * d, -1), tau, old_tau(tau)).reshape(-1)
        elif name == "continuity":
            tau = (np.arange(N) + 1.0) / N
            lam_g[sl] = _interp_rows(res.lam_g[sl].reshape(N, -1), tau, old_tau(tau)).reshape(-1)
        elif name == "equal_intervals":
            tau = (np.arange(N - 1) + 1.0) / N
            lam_g[sl] = _interp_rows(rows, tau, old_tau(tau))
    _shift_path(tr, res, lam_g, old_tau)
    cb = details.course_bounds
    return WarmStart(guess, lam_g, lam_x, course_bounds=shift_course_bounds(cb, dt_s) if cb is not None else None,
                     duties=details.duties)


def shift_course_bounds(cb: CourseBounds, dt_s: float) -> CourseBounds | None:
    """``cb`` seen from ``dt_s`` (s, >= 0) later: the samples from the last one at or before ``dt_s`` on, their times
    minus ``dt_s`` (the first at 0); None when no sample is left after ``dt_s``."""
    t = np.asarray(cb.t_s, float) - float(dt_s)
    if t.size == 0 or t[-1] <= 0.0:
        return None
    first = max(int(np.searchsorted(t, 0.0, side="right")) - 1, 0)
    keep = slice(first, None)
    t = t[keep].copy()
    t[0] = max(t[0], 0.0)
    return CourseBounds(t, cb.dev_lo_rad[keep], cb.dev_hi_rad[keep], cb.hold_speed[keep], cb.side_lo_rad[keep],
                        cb.side_hi_rad[keep])


def _nearest_old_point(tr, old_tau) -> np.ndarray:
    """For each path point of the new grid, the nearest path point of the old one (indices (n_pp,))."""
    tau_old = tr.path_tau
    pos = np.clip(np.searchsorted(tau_old, old_tau(tau_old)), 1, tau_old.size - 1)
    left = tau_old[pos - 1]
    return np.where(np.abs(old_tau(tau_old) - left) <= np.abs(tau_old[pos] - old_tau(tau_old)), pos - 1, pos)


def _shift_path(tr, res, lam_g, old_tau) -> None:
    """The zone rows' multipliers of the new path points: the nearest old point's."""
    if tr.n_path_points == 0:
        return
    near = _nearest_old_point(tr, old_tau)
    old = np.asarray(res.lam_g, float)
    if tr.slot_rows.size:
        lam_g[tr.slot_rows] = old[tr.slot_rows][near]
    if tr.rest_rows.size:
        lam_g[tr.rest_rows] = old[tr.rest_rows][near]
