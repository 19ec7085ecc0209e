"""The compiled check kernel (``methods/dp/kernel.py``) against the numpy reference path."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import SCENARIOS
from methods.dp import DynamicProgramming
from methods.dp import kernel as K
from workbench.domains import Shape
from workbench.problem import compile_problem, unit_scale
from workbench.scenario import load_scenario

pytestmark = pytest.mark.skipif(not K.available(), reason="numba is not installed")

SHAPES = [s.value for s in Shape]


def _points(problem, n=3000, seed=0):
    """Own-ship states around every target at random times: target indices and arrays (n,)."""
    rng = np.random.default_rng(seed)
    j = rng.integers(problem.n_targets, size=n)
    t = rng.uniform(0.0, 3000.0, n)
    pos = np.array([problem.targets[k].position(tt) for k, tt in zip(j, t, strict=True)])
    r = rng.uniform(0.0, 3000.0, n)
    th = rng.uniform(0.0, 2 * np.pi, n)
    return (j, t, pos[:, 0] + r * np.sin(th), pos[:, 1] + r * np.cos(th), rng.uniform(-1.0, 1.0, n),
            rng.uniform(5.0, 11.0, n))


@pytest.mark.parametrize("shape", SHAPES)
def test_kernel_margins_equal_numpys(table1, shape):
    """The kernel's margins at the three levels (scale f s_max, f, risk scale x f) equal ``Problem.pair_margins``
    to 1e-12 (relative), and so its inside / outside decisions."""
    problem = compile_problem(table1, shape, policy="paper")
    checker = DynamicProgramming().checker(problem)
    kd = checker.kernel
    assert kd is not None and kd.use_risk
    j, t, x, y, psi, v = _points(problem)
    f = checker.factor[j]
    refs = (problem.pair_margins(j, t, x, y, psi, v, scale=f * checker._s_max),
            problem.pair_margins(j, t, x, y, psi, v, scale=f),
            problem.pair_margins(j, t, x, y, psi, v, factor=f))
    for level, ref in enumerate(refs):
        g = kd.pair_margins(level, j, t, x, y, psi, v)
        np.testing.assert_allclose(g, ref, rtol=1e-12, atol=1e-12)
        assert np.array_equal(g < 0.0, ref < 0.0)


def test_fast_tanh_matches_numpy():
    z = np.concatenate([np.random.default_rng(1).normal(0.0, 5.0, 20000), [0.0, -0.0, 1e-300, 19.9, 25.0, -40.0]])
    out = z.copy()
    K._tanh_all(out, out.size, np.zeros(out.size, dtype=np.int64))
    np.testing.assert_allclose(out, np.tanh(z), rtol=0, atol=3e-16)


def test_kernel_applies_only_to_known_scale_hooks(table1):
    method = DynamicProgramming()
    assert method.checker(compile_problem(table1, "ellipse", policy="paper")).kernel is not None
    unit = method.checker(compile_problem(table1, "ellipse", scale=unit_scale, policy="paper"))
    assert unit.kernel is not None and unit.kernel.exact  # max_scale 1: the bounds are exact

    class Hook:  # an unknown hook: the numpy path
        max_scale = 1.5

        def __call__(self, dx, dy, dvx, dvy, ds_m):
            return 1.0 + 0.0 * dx

    assert method.checker(compile_problem(table1, "ellipse", scale=Hook(), policy="paper")).kernel is None
    problem = compile_problem(table1, "ellipse", policy="paper")
    assert DynamicProgramming().using_kernel("numpy").checker(problem).kernel is None
    with pytest.raises(ValueError, match="kernel"):
        DynamicProgramming().using_kernel("cuda")


@pytest.mark.parametrize("shape", ["ellipse", "hexagon", "circle"])
def test_kernel_margins_equal_numpys_with_growth(table1, shape):
    """Under ``robust`` the kernel's three levels, (s_max + c) f, (1 + c) f and (risk + c) f with c the growth term
    at each sample's time, equal ``Problem.pair_margins`` (which adds the growth term itself) to 1e-12."""
    problem = compile_problem(table1, shape, policy="colreg", robust="a823")
    checker = DynamicProgramming().checker(problem)
    kd = checker.kernel
    assert kd is not None and kd.use_risk and problem.growth is not None
    j, t, x, y, psi, v = _points(problem)
    f = checker.factor[j]
    refs = (problem.pair_margins(j, t, x, y, psi, v, scale=checker._risk_max, factor=f),
            problem.pair_margins(j, t, x, y, psi, v, scale=1.0, factor=f),
            problem.pair_margins(j, t, x, y, psi, v, factor=f))
    plain = compile_problem(table1, shape, policy="colreg").pair_margins(j, t, x, y, psi, v, factor=f)
    assert (refs[2] < plain).mean() > 0.5  # the growth is there: most margins shrink
    for level, ref in enumerate(refs):
        g = kd.pair_margins(level, j, t, x, y, psi, v)
        np.testing.assert_allclose(g, ref, rtol=1e-12, atol=1e-12)
        assert np.array_equal(g < 0.0, ref < 0.0)


def test_kernel_and_numpy_give_the_same_plan_with_growth(table1, monkeypatch):
    """The grown zones of the robust policy (whose wide duty lattice has large stages)."""
    problem = compile_problem(table1, "ellipse", policy="colreg", robust="a823")
    _kernel_and_numpy(DynamicProgramming.with_options(mesh_nm=2.0), problem, monkeypatch)


def _kernel_and_numpy(method, problem, monkeypatch):
    """The kernel's plan against the numpy path's, that path with every stage checked at once (the kernel's steps:
    the same work counters too) and as it runs by default (large stages one target at a time: the same plan)."""
    import methods.dp.checks as checks

    compiled = method.using_kernel("numba").solve(problem)
    _same_plan(compiled, method.using_kernel("numpy").solve(problem), same_work=False)
    with monkeypatch.context() as mp:
        mp.setattr(checks, "BATCH_PAIRS", 10**9)
        _same_plan(compiled, method.using_kernel("numpy").solve(problem))


def _same_plan(a, b, same_work: bool = True):
    assert a.status is b.status
    assert a.J_s == pytest.approx(b.J_s, rel=1e-12)
    assert a.stats["J_dp_s"] == pytest.approx(b.stats["J_dp_s"], rel=1e-12)
    for name in ("t_s", "x_m", "y_m", "psi_rad", "rudder_rad", "rpm"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    if same_work:
        assert a.stats["move_target_checks"] == b.stats["move_target_checks"]


def _cases(every: bool):
    for path in SCENARIOS:
        for shape in SHAPES:
            for strict in (False, True):
                quick = path.stem in ("table1", "many34_ds03", "head_on") and shape in ("ellipse", "hexagon")
                if every or quick:
                    mode = "strict" if strict else "penalty"
                    yield pytest.param(path, shape, strict, id=f"{path.stem}-{shape}-{mode}")


@pytest.mark.parametrize(("path", "shape", "strict"), list(_cases(every=False)))
def test_kernel_and_numpy_give_the_same_plan(path, shape, strict, monkeypatch):
    problem = compile_problem(load_scenario(path), shape, policy="paper")
    _kernel_and_numpy(DynamicProgramming.with_options(strict=strict), problem, monkeypatch)


@pytest.mark.slow
@pytest.mark.parametrize(("path", "shape", "strict"), list(_cases(every=True)))
def test_kernel_and_numpy_give_the_same_plan_everywhere(path, shape, strict, monkeypatch):
    """Every bundled scenario x shape x mode at Delta-x = 1 and 2 nm (about two minutes)."""
    problem = compile_problem(load_scenario(path), shape, policy="paper")
    for mesh in (1.0, 2.0):
        _kernel_and_numpy(DynamicProgramming.with_options(mesh_nm=mesh, strict=strict), problem, monkeypatch)


def test_kernel_and_numpy_agree_with_speed_changes(monkeypatch):
    path = next(p for p in SCENARIOS if p.stem == "table1_restricted")
    problem = compile_problem(load_scenario(path), "ellipse", maneuver="course+speed", policy="paper")
    _kernel_and_numpy(DynamicProgramming.with_options(mesh_nm=2.0), problem, monkeypatch)


def _stage_states(problem, method, fw, n):
    """Stage n's finite states of a forward pass: (km, i_s, t_s, cross, along) as ``checks._check_states`` has them."""
    grid = method.build_lattice(problem)[0]
    fin = np.flatnonzero(np.isfinite(fw.cost[n]))
    i_s = fin % grid.n_lateral
    return fin // grid.n_lateral, i_s, fw.time[n][fin], grid.cross_m(i_s), n * grid.dx_m


@pytest.mark.parametrize(("name", "shape"), [("table1", "ellipse"), ("many34_ds03", "circle"), ("head_on", "hexagon")])
def test_compiled_screens_give_numpys_entries(name, shape):
    """``kernel.near_states`` / ``kernel.stage_entries`` give the (state, target) pairs, state-moves and (move,
    target) entries with their chord windows of the numpy screens (``checks._near_states`` / ``_stage_entries``),
    bit for bit and in the same order, on every stage of a pass without a bound."""
    from methods.dp.checks import TargetGeometry, _near_states, _stage_entries
    from methods.dp.recursion import forward

    problem = compile_problem(load_scenario(next(p for p in SCENARIOS if p.stem == name)), shape, policy="paper")
    method = DynamicProgramming()
    grid, table, lay = method.build_lattice(problem)
    checker = method.checker(problem)
    geo = TargetGeometry(grid, checker, table.sample_dt_s)
    fw = forward(grid, table, lay, checker, method.zones.penalty_s, speed0_ms=problem.speed0_ms, compiled=True)
    n_entries = 0
    for n in range(grid.n_stages):
        km, i_s, t_s, cross, along = _stage_states(problem, method, fw, n)
        near = K.near_states(km, t_s, cross, along, lay.km_box, geo.table, geo.reach)
        np.testing.assert_array_equal(near, _near_states(km, t_s, cross, along, lay, geo))
        if not near.any():
            continue
        counters = {"state_target_pairs": 0}
        ref = _stage_entries(n, near, km, i_s, t_s, cross, along, grid, table, lay, geo, counters)
        *got, n_pairs = K.stage_entries(n, near, km, i_s, t_s, cross, along, grid.n_lateral, grid.n_stages,
                                        lay.sub_box, lay.sub_start, lay.sub_moves, table.dk, table.span, lay.chord_ms,
                                        lay.dev_m, table.duration_s, geo.table, geo.reach)
        assert n_pairs == counters["state_target_pairs"]
        if ref is None:
            assert got[0].size == 0
            continue
        for a, b in zip(got, ref, strict=True):
            np.testing.assert_array_equal(a, b)
        n_entries += ref[0].size
    assert n_entries > 1000


@pytest.mark.parametrize("strict", [False, True])
@pytest.mark.parametrize(("name", "maneuver"), [("table1", "course"), ("table1_restricted", "course+speed")])
def test_compiled_pull_gives_numpys_recursion(name, maneuver, strict):
    """``recursion.pull_stage`` gives the numpy pull's costs, times and chosen slots bit for bit, with and
    without a bound, with forbidden edges."""
    from methods.dp.recursion import forward

    problem = compile_problem(load_scenario(next(p for p in SCENARIOS if p.stem == name)), "ellipse",
                              maneuver=maneuver, policy="paper")
    method = DynamicProgramming.with_options(mesh_nm=2.0)
    grid, table, lay = method.build_lattice(problem)
    checker = method.checker(problem)
    penalty = np.inf if strict else method.zones.penalty_s
    forbidden = {3: [np.arange(0, lay.n_edges, 7)]}
    for bound in (np.inf, 1.01 * problem.horizon_m / problem.speed0_ms):
        a, b = (forward(grid, table, lay, checker, penalty, forbidden, bound=bound, speed0_ms=problem.speed0_ms,
                        compiled=c) for c in (False, True))
        for key in ("cost", "time", "pred"):
            np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
        assert a.stats == b.stats


@pytest.mark.parametrize("clearance_m", [6.0, 500.0])
@pytest.mark.parametrize(("name", "shape"), [("table1", "ellipse"), ("many34_ds03", "parabola")])
def test_compiled_recheck_gives_numpys(name, shape, clearance_m):
    """The final re-check compiled: ``trajectory.near_intervals`` gives ``_near_intervals``' intervals, and
    ``kernel.inside_pairs`` the numpy ``ZoneChecker.inside_pairs``' decisions and evaluation counts."""
    from methods.dp.trajectory import _fine_points, _near_intervals, near_intervals

    problem = compile_problem(load_scenario(next(p for p in SCENARIOS if p.stem == name)), shape, policy="paper")
    method = DynamicProgramming()
    states = method.solve(problem).states
    checker = method.checker(problem, clearance_m)
    got = near_intervals(states, np.sin(states[:, 2]), np.cos(states[:, 2]), checker.x0, checker.y0, checker.vx,
                         checker.vy, checker.speed, checker.reach_m, np.sin(checker.course_rad),
                         np.cos(checker.course_rad), checker.box_m)
    ref = _near_intervals(checker, states)
    for a, b in zip(got, ref, strict=True):
        np.testing.assert_array_equal(a, b)
    j, seg, ends = ref
    pts, of = _fine_points(states, seg, 2.0 / (float(states[:, 4].max()) + checker.speed[j]), ends)
    args = (j[of], pts[:, 5], pts[:, 0], pts[:, 1], pts[:, 2], pts[:, 4])
    inside = checker.inside_pairs(*args)
    counts = dict(checker.evaluations)
    checker.kernel, checker.evaluations = None, {"bound": 0, "risk": 0}
    np.testing.assert_array_equal(inside, checker.inside_pairs(*args))
    assert counts == checker.evaluations and counts["risk"] > 0
