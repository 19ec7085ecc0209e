"""The NLP pieces both transcriptions share: the continuous problem, the layout, the solve.

The continuous problem (``OcpModel``) is in Mayer form with free final time, for any dynamics
(the ship, and the analytic validation problems of the tests):

    minimise   phi(x(t_f), e, p)
    subject to dx/dt = f(x, u, p),  x(0) = x0,  x_lb <= x <= x_ub,  u_lb <= u <= u_ub,
               c_j(x, q_j, p, dtau) >= 0 for every target j at every state point,
               h(x(t_f), e, p) = 0,  q(x(t_f), e, p) >= 0,  T_lb <= t_f <= T_ub,

where ``e`` are extra decision variables (the ship's slack on the final deviation), ``p`` the
global NLP parameters, ``q_j`` the parameters of target j, and ``dtau`` the largest gap (a
fraction of t_f) from a state point to its neighbours, which a path function may use for a
back-off. Time is scaled: N intervals of equal length h = t_f / N. Each interval carries its own
length variable h_k, tied by h_k+1 = h_k: a single t_f variable would couple every collocation
equation and make MUMPS's factorisation dense (measured: 5-10 s per iteration at N = 100 against
0.05 s with the chained lengths).

Path constraints in slots. Each path point has ``n_slots`` slots for FULL path constraints (for
the ship: the risk-scaled smooth zone with its back-off, about 2,400 SX instructions because of
the risk network) and ``n_rest`` cheap conservative bounds aggregated into one row (the ship: a
smooth minimum over circles that contain each zone at its largest risk scale). A slot is a CasADi
``Function.conditional`` (a Switch: only the chosen branch is evaluated, derivatives included;
an empty slot costs a dispatch). Which targets the slots hold, whether they are on, and which
targets the cheap row covers are PARAMETERS, so one built solver serves every scenario with the
same grid, target count and slot counts. The planner fills the slots from the guess (the nearest
targets at each point) and refills them when a solution moves close to a target that had none.
Measured on Table 1 at N = 100 (docs/ocp.md): a full constraint for every (point, target) pair
cost 90 ms per Hessian evaluation, a Switch per pair 27 ms in dispatch alone.

The NLP is CasADi MX built from mapped SX functions (dynamics per interval, path pairs), with no
Python callbacks; decision variables are scaled by fixed constants (``x_scale``, ``u_scale``,
``T_scale``, ``e_scale``) and the objective by ``J_scale``. ``Transcription.physical_multipliers``
undoes the scaling for the optimality certificate. Built transcriptions are cached in ``_CACHE``
by their structural key; a repeated solve only pays IPOPT's time.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

IPOPT_DEFAULTS: dict[str, Any] = {
    "print_level": 0,
    "sb": "yes",
    "mu_strategy": "adaptive",
    "linear_solver": "mumps",
    "mumps_permuting_scaling": 0,
    "mumps_scaling": 0,
    "alpha_for_y": "full",
}
"""IPOPT settings of every solve: silent, MUMPS, adaptive barrier update (mu_strategy=adaptive cut a
100-interval cold solve of Table 1 from about 900 to about 40 iterations in the issue's measurement).
MUMPS's own scaling is switched off: with it (IPOPT's defaults 7 and 77) the factorisation of the ship's
KKT systems took 5-20 s per iteration at N = 100 (MUMPS kept asking for more workspace) against
about 0.02 s without; IPOPT's gradient-based NLP scaling stays on. ``alpha_for_y=full``: the multipliers
of the equality constraints (the collocation and continuity equations: the costates) take full Newton
steps instead of the primal step, which the fraction-to-the-boundary rule cuts to about 0.6 near the
end of a solve while they lag behind. With the tolerance tightened from 1e-6 to 1e-7 (see the planner's
``tol``) that took Table 1 from DP from 26 to 20 iterations and the 32 bundled scenario/shape cases from
1,166 to 952 in all (most 94 -> 67), J the same within 0.01 s, every plan verified safe (docs/ocp.md)."""


@dataclass(frozen=True)
class OcpModel:
    """A free-final-time optimal control problem in Mayer form (see the module docstring).

    CasADi functions, column vectors in PHYSICAL units:
    f(x (nx,1), u (nu,1), p (n_params,1)) -> dx/dt (nx,1);
    objective(xf, e (ne,1), p) -> scalar (objective units: seconds for the ship);
    terminal_eq(xf, e, p) -> (n_eq,1) = 0; terminal_ineq(xf, e, p) -> (n_ineq,1) >= 0;
    path_slot(x, q (nq,1), p, dtau) -> scalar >= 0, the full constraint of the target whose
    parameters q a slot holds; path_rest(x, Qb (nb, n_rest), p, dtau) -> scalar >= 0, one aggregated,
    conservative row for the n_rest targets whose data Qb the point holds.
    """

    name: str
    nx: int
    nu: int
    ne: int
    n_params: int
    f: ca.Function
    objective: ca.Function
    terminal_eq: ca.Function | None = None
    terminal_ineq: ca.Function | None = None
    n_slots: int = 0
    """Full path constraints per path point (slots); a slot holds one target's parameters q (nq,)."""
    nq: int = 0
    path_slot: ca.Function | None = None
    n_rest: int = 0
    """Cheap bounds per path point, aggregated into one row (``path_rest``)."""
    nb: int = 0
    path_rest: ca.Function | None = None
    x_scale: tuple[float, ...] = ()
    """Typical magnitude of each state: decision variables are x / x_scale (default 1)."""
    u_scale: tuple[float, ...] = ()
    e_scale: tuple[float, ...] = ()
    T_scale: float = 1.0
    J_scale: float = 1.0
    path_scale: float = 1.0
    """Path constraints enter the NLP divided by this."""
    terminal_scale: tuple[float, ...] = ()
    """Per-row divisor of the terminal equalities (default 1)."""
    inner_rows: tuple[int, ...] = ()
    """State components that also get bounds at the path points that are not decision variables (shooting's
    inner RK4 states; collocation has none): constraint rows whose bounds each solve sets (``Bounds.inner_lb``,
    ``inner_ub``; free by default). The ship under the colreg policy bounds its course there."""
    key: tuple = ()
    """Structural identity for the solver cache (everything that changes the NLP's expressions)."""
    jit_info: dict[str, Any] = field(default_factory=dict, compare=False)
    """How the path functions are evaluated (``jit.compiled_or_interpreted``'s record: route, library,
    compiled_now, compile_time_s, a fallback's reason); empty for models that compile nothing."""

    def scales(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x_scale (nx,), u_scale (nu,), e_scale (ne,)) as arrays, ones where not given."""
        def arr(v, n):
            return np.asarray(v, float) if len(v) else np.ones(n)
        return arr(self.x_scale, self.nx), arr(self.u_scale, self.nu), arr(self.e_scale, self.ne)


@dataclass(frozen=True)
class Bounds:
    """Numeric bounds of one solve (physical units); they are solver arguments, not parameters.

    The state bounds are uniform, (nx,), or per state point, (n_points, nx) in the order of
    ``Transcription.ix_points``; the control bounds uniform, (nu,), or per interval, (N, nu)."""

    x0: np.ndarray
    """Initial state (nx,), fixed."""
    x_lb: np.ndarray
    x_ub: np.ndarray
    u_lb: np.ndarray
    u_ub: np.ndarray
    T_lb: float
    T_ub: float
    e_lb: np.ndarray = field(default_factory=lambda: np.zeros(0))
    e_ub: np.ndarray = field(default_factory=lambda: np.zeros(0))
    inner_lb: np.ndarray | None = None
    """Bounds (n_inner, len(OcpModel.inner_rows)) of the model's ``inner_rows`` at the transcription's inner
    points (``Transcription.inner_tau``); None: free."""
    inner_ub: np.ndarray | None = None


@dataclass(frozen=True)
class TrajectoryGuess:
    """An initial guess as a trajectory: samples (M,) of times (s), states (M, nx), held controls (M, nu)."""

    t_s: np.ndarray
    states: np.ndarray
    controls: np.ndarray
    T_s: float
    e: np.ndarray = field(default_factory=lambda: np.zeros(0))
    source: str = ""


@dataclass(frozen=True)
class NlpResult:
    """IPOPT's answer: scaled w (n_w,), constraint values g (n_g,), multipliers, status and counts."""

    w: np.ndarray
    g: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    f: float
    return_status: str
    iterations: int
    wall_time_s: float
    stats: dict[str, Any]
    error: str = ""

    @property
    def finite(self) -> bool:
        return bool(np.all(np.isfinite(self.w)) and np.all(np.isfinite(self.g)))


@dataclass
class Transcription:
    """A transcribed, built NLP with its IPOPT solver and index maps (``collocation``, ``shooting``).

    Index maps into the decision vector w: ``ix_points`` (n_points, nx), the state variables of
    every state point in time order (shooting: the nodes); ``iu`` (N, nu); ``ih`` (N,) the interval
    lengths; ``ie`` (ne,). ``tau_points`` (n_points,) their normalised times; ``mesh`` (N+1,) the
    rows of ``ix_points`` on interval boundaries. Path points: ``path_tau`` (n_pp,) the normalised
    times of the points carrying path constraints; slot s of point i is constraint row
    ``slot_rows[i, s]``, the aggregated row of point i is ``rest_rows[i]``. Constraint blocks:
    ``g_blocks`` maps a name to (slice, kind), kind in {"dyn", "link", "path", "teq", "tineq"}.
    """

    kind: str
    model: OcpModel
    n_intervals: int
    settings: dict[str, Any]
    nlp: dict[str, ca.MX]
    ix_points: np.ndarray
    tau_points: np.ndarray
    mesh: np.ndarray
    iu: np.ndarray
    ih: np.ndarray
    ie: np.ndarray
    g_blocks: dict[str, tuple[slice, str]]
    lbg: np.ndarray
    ubg: np.ndarray
    g_row_scale: np.ndarray
    """Divisor applied to each constraint row (physical residual = scaled residual x row scale)."""
    path_tau: np.ndarray
    slot_rows: np.ndarray
    rest_rows: np.ndarray
    path_point_states: ca.Function | None = None
    """Function (w (n_w,), p (n_params,)) -> states (nx, n_pp) of the path points (physical)."""
    inner_tau: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """Normalised times (n_inner,) of the path points that are not decision variables and carry the rows of
    ``OcpModel.inner_rows``."""
    inner_g: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=int))
    """Constraint rows (n_inner, len(inner_rows)) of those bounds."""
    build_time_s: float = 0.0
    solver: ca.Function | None = None
    solver_options: dict[str, Any] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)
    library: str | None = None
    """The compiled library of this NLP (``workbench.jit.compiled_nlp``) its solvers load, or None: built from
    ``nlp``, their functions interpreted by CasADi (``attach_library``)."""

    def attach_library(self, library: str) -> None:
        """Solve from now on with the compiled NLP ``library`` (the same NLP: ``workbench.jit.compiled_nlp``)."""
        self.library = library
        self.solver = make_solver(library, self.solver_options)
        for name in [k for k in self.info if k.endswith("_solver")]:
            del self.info[name]

    @property
    def n_w(self) -> int:
        return int(self.nlp["x"].numel())

    @property
    def n_g(self) -> int:
        return int(self.nlp["g"].numel())

    @property
    def n_path_points(self) -> int:
        return int(self.path_tau.size)

    # ------------------------------------------------------------------ parameters
    def parameter_vector(self, p: np.ndarray, slot_q: np.ndarray | None = None, slot_on: np.ndarray | None = None,
                         rest_q: np.ndarray | None = None) -> np.ndarray:
        """The NLP parameter vector.

        p (n_params,) global; slot_q (n_pp, n_slots, nq) the target parameters each slot holds; slot_on
        (n_pp, n_slots) 1 where the slot is used; rest_q (n_pp, n_rest, nb) the cheap-row data of each
        path point. Missing arrays are zeros.
        """
        m = self.model
        n_pp = self.n_path_points
        parts = [np.asarray(p, float).reshape(-1)]
        if m.n_slots:
            sq = np.zeros((n_pp, m.n_slots, m.nq)) if slot_q is None else np.asarray(slot_q, float)
            so = np.zeros((n_pp, m.n_slots)) if slot_on is None else np.asarray(slot_on, float)
            # slots outer, points inner, parameters fastest (the nested maps' order)
            parts += [sq.reshape(n_pp, m.n_slots, m.nq).transpose(1, 0, 2).reshape(-1),
                      so.reshape(n_pp, m.n_slots).T.reshape(-1)]
        if m.n_rest:
            rq = np.zeros((n_pp, m.n_rest, m.nb)) if rest_q is None else np.asarray(rest_q, float)
            parts.append(rq.reshape(-1))  # points outer, entries inner, data fastest
        return np.concatenate(parts)

    # ------------------------------------------------------------------ packing
    def lbx_ubx(self, b: Bounds) -> tuple[np.ndarray, np.ndarray]:
        """Scaled variable bounds (n_w,) from physical ``Bounds``; the initial state is fixed."""
        xs, us, es = self.model.scales()
        N = self.n_intervals
        lbx = np.full(self.n_w, -np.inf)
        ubx = np.full(self.n_w, np.inf)
        lbx[self.ix_points] = np.asarray(b.x_lb, float) / xs
        ubx[self.ix_points] = np.asarray(b.x_ub, float) / xs
        lbx[self.ix_points[0]] = ubx[self.ix_points[0]] = np.asarray(b.x0, float) / xs
        lbx[self.iu] = np.asarray(b.u_lb, float) / us
        ubx[self.iu] = np.asarray(b.u_ub, float) / us
        hs = self.model.T_scale / N
        lbx[self.ih], ubx[self.ih] = b.T_lb / N / hs, b.T_ub / N / hs
        if self.ie.size:
            lbx[self.ie] = np.asarray(b.e_lb, float) / es
            ubx[self.ie] = np.asarray(b.e_ub, float) / es
        return lbx, ubx

    def lbg_ubg(self, b: Bounds) -> tuple[np.ndarray, np.ndarray]:
        """Scaled constraint bounds (n_g,): the built ones, with the inner points' rows from ``b`` when given."""
        if b.inner_lb is None or not self.inner_g.size:
            return self.lbg, self.ubg
        lbg, ubg = self.lbg.copy(), self.ubg.copy()
        rs = self.g_row_scale[self.inner_g]
        lbg[self.inner_g] = np.asarray(b.inner_lb, float).reshape(self.inner_g.shape) / rs
        ubg[self.inner_g] = np.asarray(b.inner_ub, float).reshape(self.inner_g.shape) / rs
        return lbg, ubg

    def pack(self, guess: TrajectoryGuess, b: Bounds) -> np.ndarray:
        """Scaled decision vector (n_w,) from a trajectory guess, interpolated at the state points.

        Every state component is interpolated linearly in time at tau_points x T; the control of
        each interval is the time average of the guess's held controls over the interval. The guess
        is clipped to the bounds.
        """
        xs, us, es = self.model.scales()
        N = self.n_intervals
        w = np.zeros(self.n_w)
        T = float(np.clip(guess.T_s, b.T_lb, b.T_ub))
        t = np.asarray(guess.t_s, float)
        tp = self.tau_points * T
        X = np.column_stack([np.interp(tp, t, guess.states[:, i]) for i in range(self.model.nx)])
        X[0] = b.x0
        X = np.clip(X, b.x_lb, b.x_ub)
        w[self.ix_points] = X / xs
        U = interval_average(t, guess.controls, np.linspace(0.0, T, N + 1))
        w[self.iu] = np.clip(U, b.u_lb, b.u_ub) / us
        w[self.ih] = (T / N) / (self.model.T_scale / N)
        if self.ie.size:
            w[self.ie] = np.clip(np.asarray(guess.e, float), b.e_lb, b.e_ub) / es
        return w

    def unpack(self, w: np.ndarray) -> dict[str, Any]:
        """Physical pieces of a scaled decision vector: X (n_points, nx), U (N, nu), h (N,), T, e, X_mesh."""
        xs, us, es = self.model.scales()
        w = np.asarray(w, float).reshape(-1)
        h = w[self.ih] * self.model.T_scale / self.n_intervals
        return {
            "X": w[self.ix_points] * xs,
            "U": w[self.iu] * us,
            "h": h,
            "T": float(h.sum()),
            "e": w[self.ie] * es if self.ie.size else np.zeros(0),
            "tau": self.tau_points,
            "X_mesh": w[self.ix_points[self.mesh]] * xs,
        }

    def physical_multipliers(self, lam_g: np.ndarray) -> np.ndarray:
        """Constraint multipliers (n_g,) in objective units per physical constraint unit.

        The NLP minimises J / J_scale subject to residual / row_scale = 0, so with CasADi's Lagrangian
        J + lam^T g kept, lam_phys = lam x J_scale / row_scale.
        """
        return np.asarray(lam_g, float).reshape(-1) * self.model.J_scale / self.g_row_scale

    def path_states(self, w: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Physical states (n_pp, nx) of the path points of a scaled decision vector (p: global parameters)."""
        if self.path_point_states is None:
            return np.zeros((0, self.model.nx))
        return np.asarray(self.path_point_states(np.asarray(w, float), np.asarray(p, float))).T

    # ------------------------------------------------------------------ reporting
    def violations(self, g: np.ndarray, tol: float = 1e-6) -> dict[str, float]:
        """Largest violation of each constraint block in PHYSICAL units (above ``tol`` only)."""
        g = np.asarray(g, float).reshape(-1)
        viol = (np.maximum(self.lbg - g, 0.0) + np.maximum(g - self.ubg, 0.0)) * self.g_row_scale
        out = {}
        for name, (sl, _kind) in self.g_blocks.items():
            v = float(viol[sl].max()) if viol[sl].size else 0.0
            if v > tol:
                out[name] = v
        return out

    # ------------------------------------------------------------------ solving
    def variant_solver(self, kind: str) -> ca.Function:
        """The IPOPT solver of this NLP with the settings of ``SOLVER_VARIANTS[kind]`` ("warm": from a previous
        primal-dual point with a small barrier parameter; "fallback": IPOPT's own conservative step for the
        equality multipliers), built on first use from the same NLP."""
        if self.info.get(f"{kind}_solver") is None:
            start = time.perf_counter()
            opts = dict(self.solver_options)
            opts.update(SOLVER_VARIANTS[kind])
            self.info[f"{kind}_solver"] = make_solver(self.library or self.nlp, opts)
            self.info[f"{kind}_build_time_s"] = time.perf_counter() - start
        return self.info[f"{kind}_solver"]

    def solve(self, w0: np.ndarray, P: np.ndarray, b: Bounds, lam_g0: np.ndarray | None = None,
              lam_x0: np.ndarray | None = None, warm: bool = False, fallback: bool = False,
              replan: bool = False) -> NlpResult:
        """Run IPOPT from the scaled guess ``w0`` with the parameter vector ``P`` and ``Bounds`` b
        (``warm``: with the warm-start solver and the multipliers lam_g0, lam_x0; ``replan``: the same with the
        re-plan's iteration limit, ``REPLAN``; ``fallback``: with the fallback solver)."""
        lbx, ubx = self.lbx_ubx(b)
        w0 = np.clip(np.asarray(w0, float), lbx, ubx)
        lbg, ubg = self.lbg_ubg(b)
        args = dict(x0=w0, p=np.asarray(P, float), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        if lam_g0 is not None:
            args["lam_g0"] = lam_g0
        if lam_x0 is not None:
            args["lam_x0"] = lam_x0
        kind = "replan" if warm and replan else "warm" if warm else "fallback" if fallback else None
        solver = self.variant_solver(kind) if kind else self.solver
        start = time.perf_counter()
        error = ""
        try:
            sol = solver(**args)
        except RuntimeError as exc:  # an evaluation error IPOPT could not recover from
            sol, error = None, str(exc).splitlines()[-1][:300]
        wall = time.perf_counter() - start
        st = dict(solver.stats())
        if sol is None:
            return NlpResult(np.full(self.n_w, np.nan), np.full(self.n_g, np.nan), np.full(self.n_g, np.nan),
                             np.full(self.n_w, np.nan), math.nan, "Exception", int(st.get("iter_count", 0)), wall,
                             st, error)
        return NlpResult(
            w=np.asarray(sol["x"]).reshape(-1), g=np.asarray(sol["g"]).reshape(-1),
            lam_g=np.asarray(sol["lam_g"]).reshape(-1), lam_x=np.asarray(sol["lam_x"]).reshape(-1),
            f=float(sol["f"]), return_status=str(st.get("return_status", "unknown")),
            iterations=int(st.get("iter_count", -1)), wall_time_s=wall, stats=st, error=error,
        )


class NlpBuilder:
    """Collects scaled decision variables and constraint blocks of one MX NLP (used by both transcriptions)."""

    def __init__(self, model: OcpModel, n_intervals: int):
        self.model = model
        self.N = int(n_intervals)
        self.w_parts: list[ca.MX] = []
        self.n_w = 0
        self.g_parts: list[ca.MX] = []
        self.blocks: dict[str, tuple[slice, str]] = {}
        self.lbg: list[np.ndarray] = []
        self.ubg: list[np.ndarray] = []
        self.rs: list[np.ndarray] = []
        self.n_g = 0
        self.P_global = ca.MX.sym("p", model.n_params)

    def var(self, name: str, rows: int, cols: int = 1) -> tuple[ca.MX, np.ndarray]:
        """A new variable matrix (rows, cols) and the indices (cols, rows) of its entries in w (column-major)."""
        v = ca.MX.sym(name, rows, cols)
        self.w_parts.append(ca.vec(v))
        idx = (self.n_w + np.arange(rows * cols)).reshape(cols, rows)
        self.n_w += rows * cols
        return v, idx

    def constraint(self, name: str, expr: ca.MX, kind: str, lb: float, ub: float, row_scale) -> slice:
        """Add the rows vec(expr) with bounds [lb, ub]; ``row_scale`` (scalar or repeating pattern) documents
        the divisor already applied, so that physical = scaled x row_scale."""
        expr = ca.vec(expr)
        n = int(expr.numel())
        sl = slice(self.n_g, self.n_g + n)
        if n == 0:
            return sl
        self.g_parts.append(expr)
        self.blocks[name] = (sl, kind)
        self.lbg.append(np.full(n, lb))
        self.ubg.append(np.full(n, ub))
        sc = np.asarray(row_scale, float).reshape(-1)
        self.rs.append(np.full(n, float(sc[0])) if sc.size == 1 else np.tile(sc, n // sc.size))
        self.n_g += n
        return sl

    def path(self, X_pp: ca.MX, dtau: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[ca.MX]]:
        """Slots and aggregated rows at the n_pp points X_pp (nx, n_pp, physical).

        Returns (slot_rows (n_pp, n_slots), rest_rows (n_pp,), the parameter symbols to append to p).
        """
        m = self.model
        n_pp = int(X_pp.shape[1])
        extra: list[ca.MX] = []
        slot_rows = np.zeros((n_pp, 0), dtype=int)
        rest_rows = np.zeros(0, dtype=int)
        dt_row = ca.DM(dtau).T
        if m.n_slots:
            x_, q_, p_, d_ = (ca.SX.sym("x", m.nx), ca.SX.sym("q", m.nq), ca.SX.sym("p", m.n_params), ca.SX.sym("d"))
            empty = ca.Function("slot_empty", [x_, q_, p_, d_], [ca.SX(1.0)])
            slot = ca.Function.conditional("slot", [empty], m.path_slot)
            Qs = ca.MX.sym("slot_q", m.nq, n_pp * m.n_slots)
            on = ca.MX.sym("slot_on", 1, n_pp * m.n_slots)
            # one flat map over (slot, point): slots outer, points inner
            c = slot.map(n_pp * m.n_slots)(on, ca.repmat(X_pp, 1, m.n_slots), Qs, self.P_global,
                                           ca.repmat(dt_row, 1, m.n_slots))
            row0 = self.n_g
            self.constraint("path_slots", c / m.path_scale, "path", 0.0, np.inf, m.path_scale)
            slot_rows = row0 + np.arange(n_pp * m.n_slots).reshape(m.n_slots, n_pp).T
            extra += [ca.vec(Qs), ca.vec(on)]
        if m.n_rest:
            Qr = ca.MX.sym("rest_q", m.nb, n_pp * m.n_rest)
            c = m.path_rest.map(n_pp)(X_pp, Qr, self.P_global, dt_row)
            row0 = self.n_g
            self.constraint("path_rest", c / m.path_scale, "path", 0.0, np.inf, m.path_scale)
            rest_rows = row0 + np.arange(n_pp)
            extra.append(ca.vec(Qr))
        return slot_rows, rest_rows, extra

    def close(self, X_pp: ca.MX, path_tau: np.ndarray, X_N: ca.MX, E: ca.MX, options: dict[str, Any]) -> tuple:
        """The part both transcriptions end with: the zone constraints at the path points X_pp (nx, n_pp,
        physical; times path_tau, fractions of t_f), the terminal conditions at X_N (physical) with the
        scaled extra variables E, the scaled objective, and the solver.

        Returns (nlp, lbg, ubg, row scales, solver, slot_rows, rest_rows).
        """
        m = self.model
        slot_rows, rest_rows, extra = self.path(X_pp, point_gaps(path_tau))
        e_phys = E * ca.DM(m.scales()[2]) if m.ne else E
        self.terminal(X_N, e_phys)
        J = m.objective(X_N, e_phys, self.P_global) / m.J_scale
        return (*self.finish(J, extra, options), slot_rows, rest_rows)

    def finish(self, J: ca.MX, extra_params: list[ca.MX], options: dict[str, Any]):
        """(nlp dict, lbg, ubg, row scales, solver)."""
        nlp = {"x": ca.vertcat(*self.w_parts), "p": ca.vertcat(self.P_global, *extra_params), "f": J,
               "g": ca.vertcat(*self.g_parts)}
        solver = make_solver(nlp, options)
        return nlp, np.concatenate(self.lbg), np.concatenate(self.ubg), np.concatenate(self.rs), solver

    def terminal(self, X_N: ca.MX, e_phys: ca.MX) -> None:
        """Terminal equalities and inequalities of the model at the final state (physical)."""
        m = self.model
        p = self.P_global
        if m.terminal_eq is not None:
            h_val = m.terminal_eq(X_N, e_phys, p)
            n = int(h_val.numel())
            sc = np.asarray(m.terminal_scale, float) if len(m.terminal_scale) else np.ones(n)
            self.constraint("terminal", h_val / ca.DM(sc), "teq", 0.0, 0.0, sc)
        if m.terminal_ineq is not None:
            self.constraint("terminal_ineq", m.terminal_ineq(X_N, e_phys, p) / m.J_scale, "tineq", 0.0, np.inf,
                            m.J_scale)


def interval_average(t: np.ndarray, u: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Time averages (len(edges)-1, nu) over [edges_k, edges_k+1] of controls ``u`` (M, nu) held from t_k.

    The last control is held after the last sample; before the first sample, the first one.
    """
    t = np.asarray(t, float)
    u = np.asarray(u, float)
    if u.ndim == 1:
        u = u[:, None]
    dt = np.diff(t)
    cum = np.vstack([np.zeros((1, u.shape[1])), np.cumsum(u[:-1] * dt[:, None], axis=0)])

    def integral(s):
        s = np.asarray(s, float)
        k = np.clip(np.searchsorted(t, s, side="right") - 1, 0, t.size - 1)
        return cum[k] + u[k] * (s - t[k])[:, None]

    lo, hi = edges[:-1], edges[1:]
    width = np.maximum(hi - lo, 1e-12)[:, None]
    return (integral(hi) - integral(lo)) / width


CACHE_SIZE = 24
"""Most built transcriptions kept (least recently used dropped first)."""
_CACHE: OrderedDict[tuple, Transcription] = OrderedDict()
"""Built transcriptions (with their IPOPT solvers) by structural key."""


def cached(key: tuple, build: Callable[[], Transcription]) -> tuple[Transcription, bool]:
    """The transcription for ``key``, building it on first use. Returns (transcription, built_now)."""
    tr = _CACHE.get(key)
    if tr is not None:
        _CACHE.move_to_end(key)
        return tr, False
    tr = build()
    _CACHE[key] = tr
    while len(_CACHE) > CACHE_SIZE:
        _CACHE.popitem(last=False)
    return tr, True


def clear_cache() -> None:
    """Forget every built solver (tests use it to measure build times)."""
    _CACHE.clear()


WARM_START: dict[str, Any] = {
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-6,
    "warm_start_bound_frac": 1e-6,
    "warm_start_slack_bound_push": 1e-6,
    "warm_start_slack_bound_frac": 1e-6,
    "warm_start_mult_bound_push": 1e-6,
    "mu_init": 1e-4,
}
"""IPOPT settings of a re-solve from a previous primal-dual solution (slot refills, repairs)."""

FALLBACK: dict[str, Any] = {"alpha_for_y": "primal"}
"""IPOPT settings of the second try after a first solve from the guess failed: the equality multipliers take
the primal step (IPOPT's default). The full steps of IPOPT_DEFAULTS save about 20 % of the iterations on the
bundled scenarios but can throw a coarse, badly scaled NLP off (measured: shooting at 20 intervals on
head_on with the ellipse ended in Restoration_Failed after NaN trial points; with the primal step it
solves in 30 iterations)."""

REPLAN: dict[str, Any] = {**WARM_START, "max_iter": 60, "mumps_pivot_order": 6, "tol": 1e-6}
"""IPOPT settings of a closed-loop re-plan's first solve from the shifted previous solution (methods/ocp/warm.py):
the warm start's, at most 60 iterations. A warm start that needs more is not one: on Table 1's and imazu19's loops
the warm solves that converged took 11-72 iterations (median about 20), those that ended locally infeasible
101-335 (3-10 s); the loop then solves again from the method's own guess (``workbench.sim.replan``). MUMPS's fill-in
ordering QAMD (``mumps_pivot_order`` 6) instead of its automatic choice (7): on 12 of Table 1's loop re-plans at 40
intervals the warm solve's median fell from 301-336 to 207-209 ms with the same iterations (AMD 214-234, PORD
221-235, METIS 231-243, AMF 224-235 ms; docs/decisions.md item 50). The tolerance 1e-6, not the planners' 1e-7 (1e-6
stopped 0.03-0.06 s of passage time above the optimum of the no-target problem): on the same re-plans 307 iterations
against 365, the median 162-176 against 192-203 ms (1e-5: 295 iterations; mu_init 1e-5 or 1e-3: no change; IPOPT's
monotone barrier: 447). A re-plan is made again 30 s later."""

SOLVER_VARIANTS: dict[str, dict[str, Any]] = {"warm": WARM_START, "fallback": FALLBACK, "replan": REPLAN}


def make_solver(nlp: dict | str, options: dict[str, Any]) -> ca.Function:
    """An IPOPT nlpsol for ``nlp`` (an NLP dict, or the path of its compiled library) with IPOPT_DEFAULTS updated
    by ``options`` (IPOPT option names)."""
    ipopt = dict(IPOPT_DEFAULTS)
    ipopt.update(options)
    return ca.nlpsol("ocp", "ipopt", nlp, {"ipopt": ipopt, "print_time": False, "error_on_fail": False})


def point_gaps(tau: np.ndarray) -> np.ndarray:
    """Largest gap (fraction of t_f) from each point of the sorted ``tau`` (n,) to its neighbours: (n,).

    Coincident points (zero gaps) take the gap to the next distinct point.
    """
    tau = np.asarray(tau, float)
    if tau.size < 2:
        return np.zeros_like(tau)
    uniq, inv = np.unique(tau, return_inverse=True)
    d = np.diff(uniq)
    left = np.concatenate([[0.0], d])
    right = np.concatenate([d, [0.0]])
    return np.maximum(left, right)[inv]
