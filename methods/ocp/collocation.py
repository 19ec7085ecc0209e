"""Direct collocation: Lagrange polynomials of degree d on Legendre or Radau points, N intervals.

On interval k (normalised length 1/N, physical length h_k = t_f / N) the state is the
polynomial through X_k0 (the interval start) and X_k1..X_kd at the collocation points
tau_1..tau_d of ``casadi.collocation_points(d, scheme)``; the control U_k is constant on the
interval. Decision variables: the states of every point (n_points = N (d+1) + 1, time order),
U_k, the interval lengths h_k (tied by h_k+1 = h_k) and the extras e.

    collocation   h_k f(X_kj, U_k, p) - sum_r C[r, j] X_kr = 0          j = 1..d
    continuity    sum_r D[r] X_kr - X_k+1,0 = 0                         (D[r] = l_r(1))

with C[r, j] = l_r'(tau_j) and D[r] = l_r(1). Legendre (Gauss) points give order 2d at the mesh points,
Radau IIA order 2d - 1 with
the last point on the interval end. Path constraints hold at every collocation point and every
mesh point after the first (Radau: the last collocation point is the mesh point, so the
interval starts are not repeated). Multipliers: with CasADi's Lagrangian J + nu^T g, the
collocation equations' multipliers approximate w_j lambda(t_kj) (w_j the quadrature weights of
the collocation points: the quadrature of int lambda^T (f - dx/dt) dt) and the continuity
multipliers lambda(t_k+1).
"""

from __future__ import annotations

import time
from typing import Any

import casadi as ca
import numpy as np

from .transcription import NlpBuilder, OcpModel, Transcription

SCHEMES = ("legendre", "radau")


def quadrature_weights(tau_c: np.ndarray) -> np.ndarray:
    """Weights w (d,) of the interpolatory quadrature on the collocation points tau_c (d,) over [0, 1]
    (Gauss-Legendre or Radau: exact for degree 2d - 1, resp. 2d - 2)."""
    d = tau_c.size
    w = np.zeros(d)
    for j in range(d):
        basis = np.poly1d([1.0])
        for s in range(d):
            if s != j:
                basis *= np.poly1d([1.0, -tau_c[s]]) / (tau_c[j] - tau_c[s])
        w[j] = np.polyint(basis)(1.0)
    return w


def collocation_coefficients(degree: int, scheme: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(tau (d+1,), C (d+1, d+1), D (d+1,), B (d+1,)) of the Lagrange basis on [0, tau_1..tau_d].

    C[r, j] = l_r'(tau_j), D[r] = l_r(1), B[r] = int_0^1 l_r(s) ds (entry 0 belongs to the start;
    B[0] = 0 and B[1:] are the quadrature weights, except for Radau with d = 1).
    """
    if scheme not in SCHEMES:
        raise ValueError(f"scheme must be one of {SCHEMES}, not {scheme!r}")
    if degree < 1:
        raise ValueError("degree must be >= 1")
    tau = np.concatenate([[0.0], np.asarray(ca.collocation_points(degree, scheme), float)])
    n = degree + 1
    C = np.zeros((n, n))
    D = np.zeros(n)
    B = np.zeros(n)
    for r in range(n):
        basis = np.poly1d([1.0])
        for s in range(n):
            if s != r:
                basis *= np.poly1d([1.0, -tau[s]]) / (tau[r] - tau[s])
        D[r] = basis(1.0)
        C[r] = np.polyder(basis)(tau)
        B[r] = np.polyint(basis)(1.0)
    return tau, C, D, B


def build_collocation(model: OcpModel, n_intervals: int, degree: int = 3, scheme: str = "legendre",
                      ipopt_options: dict[str, Any] | None = None) -> Transcription:
    """Transcribe ``model`` by direct collocation and build its IPOPT solver (mapped SX functions in MX)."""
    start = time.perf_counter()
    N, d = int(n_intervals), int(degree)
    if N < 1:
        raise ValueError("n_intervals must be >= 1")
    tau_c, C, D, B = collocation_coefficients(d, scheme)
    nx, nu, ne = model.nx, model.nu, model.ne
    xs, us, _ = model.scales()
    xs_dm, us_dm = ca.DM(xs), ca.DM(us)

    # one interval: scaled points (nx, d+1), scaled control, scaled length -> scaled residuals, end state
    Zk = ca.SX.sym("Z", nx, d + 1)
    Uk = ca.SX.sym("U", nu)
    hk = ca.SX.sym("h")
    pk = ca.SX.sym("p", model.n_params)
    h = hk * model.T_scale / N
    res = []
    for j in range(1, d + 1):
        slope = sum(C[r, j] * Zk[:, r] for r in range(d + 1))
        res.append(h * model.f(Zk[:, j] * xs_dm, Uk * us_dm, pk) / xs_dm - slope)
    end = sum(D[r] * Zk[:, r] for r in range(d + 1))
    interval = ca.Function("collocation_interval", [Zk, Uk, hk, pk], [ca.horzcat(*res), end])

    nb = NlpBuilder(model, N)
    n_points = N * (d + 1) + 1
    Z, iz = nb.var("Z", nx, n_points)
    U, iu = nb.var("U", nu, N)
    H, ih = nb.var("h", 1, N)
    E, ie = nb.var("e", ne, 1)
    P = nb.P_global
    R, END = interval.map(N)(Z[:, : N * (d + 1)], U, H, P)
    nb.constraint("collocation", R, "dyn", 0.0, 0.0, xs)
    nb.constraint("continuity", END - Z[:, d + 1 :: d + 1], "dyn", 0.0, 0.0, xs)
    if N > 1:
        nb.constraint("equal_intervals", H[:, 1:] - H[:, :-1], "link", 0.0, 0.0, model.T_scale / N)
    tau_points = np.concatenate([(k + tau_c) / N for k in range(N)] + [np.array([1.0])])
    cols = np.arange(1, n_points)
    if scheme == "radau":
        cols = cols[(cols % (d + 1)) != 0]  # the interval starts repeat the previous interval's last point
    path_tau = tau_points[cols]
    X_pp = Z[:, cols.tolist()] * xs_dm
    opts = dict(ipopt_options or {})
    nlp, lbg, ubg, rs, solver, slot_rows, rest_rows = nb.close(X_pp, path_tau, Z[:, -1] * xs_dm, E, opts)
    w_sym = nlp["x"]
    tr = Transcription(
        kind="collocation", model=model, n_intervals=N, settings={"degree": d, "scheme": scheme},
        nlp=nlp, ix_points=iz, tau_points=tau_points, mesh=np.arange(0, n_points, d + 1),
        iu=iu, ih=ih.reshape(-1), ie=ie.reshape(-1), g_blocks=nb.blocks, lbg=lbg, ubg=ubg, g_row_scale=rs,
        path_tau=path_tau, slot_rows=slot_rows, rest_rows=rest_rows,
        path_point_states=ca.Function("path_points", [w_sym, nb.P_global], [X_pp]), solver=solver, solver_options=opts,
    )
    tr.info.update(quad_weights=quadrature_weights(tau_c[1:]), coll_tau=tau_c)
    tr.build_time_s = time.perf_counter() - start
    return tr


def collocation_costates(tr: Transcription, lam_g_phys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Costate estimates at the collocation points: (point rows (N d,), lambda (N d, nx)), objective units.

    lambda(t_kj) = nu_kj / w_j, nu the physical multipliers of the collocation equations, w the quadrature
    weights of the collocation points (module doc).
    """
    w = tr.info["quad_weights"]
    d = tr.settings["degree"]
    N = tr.n_intervals
    sl, _ = tr.g_blocks["collocation"]
    nu = lam_g_phys[sl].reshape(N * d, tr.model.nx)
    k = np.repeat(np.arange(N), d)
    j = np.tile(np.arange(1, d + 1), N)
    return k * (d + 1) + j, nu / w[j - 1][:, None]
