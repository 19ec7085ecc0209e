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
    problem = compile_problem(table1, shape)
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
    assert method.checker(compile_problem(table1, "ellipse")).kernel is not None
    unit = method.checker(compile_problem(table1, "ellipse", scale=unit_scale))
    assert unit.kernel is not None and unit.kernel.exact  # max_scale 1: the bounds are exact

    class Hook:  # an unknown hook: the numpy path
        max_scale = 1.5

        def __call__(self, dx, dy, dvx, dvy, ds_m):
            return 1.0 + 0.0 * dx

    assert method.checker(compile_problem(table1, "ellipse", scale=Hook())).kernel is None
    assert DynamicProgramming(kernel="numpy").checker(compile_problem(table1, "ellipse")).kernel is None
    with pytest.raises(ValueError, match="kernel"):
        DynamicProgramming(kernel="cuda")


def _same_plan(a, b):
    assert a.status is b.status
    assert a.J_s == pytest.approx(b.J_s, rel=1e-12)
    assert a.stats["J_dp_s"] == pytest.approx(b.stats["J_dp_s"], rel=1e-12)
    for name in ("t_s", "x_m", "y_m", "psi_rad", "rudder_rad", "rpm"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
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
def test_kernel_and_numpy_give_the_same_plan(path, shape, strict):
    problem = compile_problem(load_scenario(path), shape)
    kw = dict(strict=strict)
    _same_plan(DynamicProgramming(**kw).solve(problem), DynamicProgramming(kernel="numpy", **kw).solve(problem))


@pytest.mark.slow
@pytest.mark.parametrize(("path", "shape", "strict"), list(_cases(every=True)))
def test_kernel_and_numpy_give_the_same_plan_everywhere(path, shape, strict):
    """Every bundled scenario x shape x mode at Delta-x = 1 and 2 nm (about a minute)."""
    problem = compile_problem(load_scenario(path), shape)
    for mesh in (1.0, 2.0):
        kw = dict(mesh_nm=mesh, strict=strict)
        _same_plan(DynamicProgramming(**kw).solve(problem), DynamicProgramming(kernel="numpy", **kw).solve(problem))


def test_kernel_and_numpy_agree_with_speed_changes():
    path = next(p for p in SCENARIOS if p.stem == "table1_restricted")
    problem = compile_problem(load_scenario(path), "ellipse")
    kw = dict(mesh_nm=2.0, maneuver="course+speed")
    _same_plan(DynamicProgramming(**kw).solve(problem), DynamicProgramming(kernel="numpy", **kw).solve(problem))
