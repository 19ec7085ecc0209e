"""The shared ship model: IMO turning bound, spiral curve, numpy/CasADi parity, RK4."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from workbench.errors import UnknownNameError
from workbench.model import (
    SIM_CHUNK,
    dynamics,
    initial_state,
    rk4_step,
    rpm_for_speed,
    simulate,
    spiral_rudder,
    steady_yaw_rate,
    turning_circle,
    yaw_rate_limit,
)
from workbench.ships import PRESETS, get_preset

PRESET_NAMES = list(PRESETS)


@pytest.mark.parametrize("name", PRESET_NAMES)
def test_turning_circle_within_imo_bounds(name):
    """IMO MSC.137(76): tactical diameter <= 5 L and advance <= 4.5 L at full rudder, service speed.

    The model has no speed loss in turns; the presets' a3 is set for a 4.5 L steady diameter
    (ships.py), so the transient adds only a little: the tactical diameter must stay below 5 L.
    """
    p = PRESETS[name]
    advance_m, tactical_m, s = turning_circle(p)
    tactical = tactical_m / p.length_m
    advance = advance_m / p.length_m
    assert 4.0 < tactical < 5.0
    assert advance < 4.5
    # the steady turn's diameter is the design value 4.5 L (a3 from ships.cubic_for_turning_diameter)
    r_ss = s[-1, 3]
    assert 2 * p.service_speed_ms / r_ss / p.length_m == pytest.approx(4.5, rel=1e-6)


@pytest.mark.parametrize("name", PRESET_NAMES)
def test_steady_yaw_rate_equals_spiral_curve(name):
    p = PRESETS[name]
    alpha = np.radians([-35.0, -12.0, 3.0, 10.0, 20.0, 35.0])
    x0 = np.tile(initial_state(p.service_speed_ms, 0.0), (alpha.size, 1))
    dt, t_end = 2.0, 30.0 * abs(p.T1_s)
    u = np.broadcast_to(np.column_stack([alpha, np.full(alpha.size, p.service_rpm)]), (int(t_end / dt), alpha.size, 2))
    r_sim = simulate(p, x0, u, dt)[-1, :, 3]
    r_curve = steady_yaw_rate(p, alpha)
    # 30 time constants of first-order-like convergence leave < 1e-9 relative error; an
    # equilibrium of the ODE is a fixed point of the RK4 map, so the step size adds none
    np.testing.assert_allclose(r_sim, r_curve, rtol=1e-8)
    np.testing.assert_allclose(spiral_rudder(p, r_curve), alpha, rtol=1e-12)


def test_tanker_is_course_unstable_with_hysteresis():
    p = PRESETS["tanker"]
    assert not p.course_stable
    # at zero rudder a small initial yaw rate grows: the straight course is unstable
    x0 = initial_state(p.service_speed_ms, 0.0)
    x0[3] = 1e-4
    u = np.tile([0.0, rpm_for_speed(p, p.service_speed_ms)], (2000, 1))
    assert simulate(p, x0, u, 1.0)[-1, 3] > 10 * 1e-4
    # a small rudder to port still leaves a starboard steady turn reachable: two stable branches
    alpha = np.radians(-0.5)  # inside the loop, which spans about +-0.9 deg
    r = np.linspace(-yaw_rate_limit(p), yaw_rate_limit(p), 20001)
    f = spiral_rudder(p, r) - alpha
    assert np.count_nonzero(np.sign(f[1:]) != np.sign(f[:-1])) == 3


def test_yaw_rate_limits_match_model_notes():
    """model-notes.md: r_max about 1.50, 1.22 and 0.69 deg/s."""
    got = {n: np.degrees(yaw_rate_limit(p)) for n, p in PRESETS.items()}
    assert got["container"] == pytest.approx(1.50, abs=0.005)
    assert got["bulk_carrier"] == pytest.approx(1.22, abs=0.005)
    assert got["tanker"] == pytest.approx(0.69, abs=0.005)


@pytest.mark.parametrize("name", PRESET_NAMES)
def test_numpy_and_casadi_agree(name):
    p = PRESETS[name]
    rng = np.random.default_rng(1)
    xs = ca.SX.sym("x", 6)
    us = ca.SX.sym("u", 2)
    dt = ca.SX.sym("dt")
    f = ca.Function("f", [xs, us], [dynamics(xs, us, p)])
    step = ca.Function("step", [xs, us, dt], [rk4_step(xs, us, dt, p)])
    for _ in range(50):
        x = np.array([*rng.uniform(-5e3, 5e3, 2), rng.uniform(-7, 7), rng.uniform(-0.03, 0.03),
                      rng.uniform(0, 12), rng.uniform(0, 3e3)])
        u = np.array([rng.uniform(-0.6, 0.6), rng.uniform(0, 110)])
        np.testing.assert_allclose(np.array(f(x, u)).ravel(), dynamics(x, u, p), rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.array(step(x, u, 7.5)).ravel(), rk4_step(x, u, 7.5, p), rtol=1e-15,
                                   atol=1e-12 * max(1.0, np.abs(x).max()))


def test_batched_dynamics_equal_single():
    p = PRESETS["container"]
    rng = np.random.default_rng(2)
    x = rng.uniform(-1, 1, (4, 3, 6))
    u = rng.uniform(-0.5, 0.5, (4, 3, 2))
    batch = dynamics(x, u, p)
    for i in range(4):
        for j in range(3):
            np.testing.assert_array_equal(batch[i, j], dynamics(x[i, j], u[i, j], p))


def _numpy_loop(p, x0, u_seq, dt, substeps):
    """The reference ``simulate`` replaces: rk4_step on numpy arrays, one Python iteration per step."""
    x = np.asarray(x0, float)
    out = [x]
    for u in u_seq:
        for _ in range(substeps):
            x = rk4_step(x, u, dt / substeps, p)
        out.append(x)
    return np.stack(out)


@pytest.mark.parametrize("name", PRESET_NAMES)
@pytest.mark.parametrize("batch", [(), (3,), (2, 2)])
def test_simulate_equals_the_numpy_step_loop_bit_for_bit(name, batch):
    # simulate evaluates the traced rk4_step in CasADi chunks of SIM_CHUNK steps: the same operations,
    # so the same floats; 0, 1 and 2 * 256 + 1 steps cover empty input, one chunk and a padded last chunk
    p = PRESETS[name]
    rng = np.random.default_rng(7)
    for n, substeps in ((0, 1), (1, 3), (2 * SIM_CHUNK + 1, 2)):
        x0 = initial_state(p.service_speed_ms, 0.4) + rng.normal(0.0, 0.01, batch + (6,))
        u = np.stack([rng.uniform(-0.6, 0.6, (n,) + batch), rng.uniform(0.0, 1.2 * p.service_rpm, (n,) + batch)], -1)
        got = simulate(p, x0, u, 2.5, substeps)
        assert got.shape == (n + 1,) + batch + (6,)
        np.testing.assert_array_equal(got, _numpy_loop(p, x0, u, 2.5, substeps))
    # one control sequence (N, 2) held by every state of a batch, as numpy broadcasting allowed
    x0 = np.tile(initial_state(p.service_speed_ms, 0.0), (4, 1))
    u = np.tile([0.1, p.service_rpm], (5, 1))
    np.testing.assert_array_equal(simulate(p, x0, u, 1.0), _numpy_loop(p, x0, u, 1.0, 1))


def test_rk4_is_fourth_order_against_scipy():
    p = PRESETS["bulk_carrier"]
    x0 = initial_state(p.service_speed_ms, 0.2)
    u = np.array([np.radians(20.0), 60.0])
    ref = solve_ivp(lambda t, x: dynamics(x, u, p), (0, 200), x0, rtol=1e-13, atol=1e-11, method="DOP853").y[:, -1]
    errs = []
    for dt in (5.0, 2.5):
        s = simulate(p, x0, np.tile(u, (int(200 / dt), 1)), dt)
        errs.append(np.abs(s[-1, :2] - ref[:2]).max())
    # halving the step divides the error by 2^4 = 16 in the asymptotic regime (measured 16.8 here;
    # accept 14-19, which excludes a third-order (8) or fifth-order (32) scheme)
    assert 14 < errs[0] / errs[1] < 19
    assert errs[0] < 0.01  # metres after 200 s at 5 s steps


def test_unknown_preset_is_rejected_with_the_choices():
    with pytest.raises(UnknownNameError, match="container, bulk_carrier, tanker"):
        get_preset("yacht")
