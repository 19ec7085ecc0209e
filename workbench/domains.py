"""Forbidden zones around target ships (paper eqs. 9-13) and the COLREG shape policy.

Coordinates. For own-ship position minus target position (dX, dY) (m, east/north) and target
course psi_j, the target frame is

    a = dX sin psi_j + dY cos psi_j     along her course, + ahead of her bow
    c = dX cos psi_j - dY sin psi_j     across, + to her starboard

Sizes. Dynamic length and width (Kijima & Furukawa's blocking area, paper eqs. 10-11):
Ld = 1.1 L (1 + 0.345 V^1.6), Wd = 1.1 (W + 0.767 L V^0.4), V in m/s by default. Every ship
shape spans a in [F - Ld/2, F + Ld/2] and c in [-Wd/2, Wd/2], centred F = 0.25 Ld ahead of the
target's reference point, so that more water is kept clear ahead of her bow than astern:

- ellipse: semi-axes Ld/2 along, Wd/2 across, centre (F, 0);
- hexagon: vertices (F +- Ld/2, 0) and (F +- Ld/4, +- Wd/2), pointed ahead and astern;
- parabola: vertex at a = F - Ld/2 behind the stern, opening ahead along her course, closed
  by a cap at a = F + Ld/2; arms span S = Ld / (Wd/2)^2, so the open end is Wd wide;
- circle: radius Ds around the target.

Every size (Ld, Wd, F, Ds) is multiplied by the risk scale s >= 1 of the moment.

Margins. ``margin`` is a sign-exact implicit function, dimensionless, g >= 0 outside the zone
(safe) and g < 0 inside, written once for numpy arrays and CasADi symbols. The hexagon and
parabola margins are maxima of smooth pieces (not differentiable on their corners); the smooth
NLP methods use their own conservative smoothing. ``signed_distance`` gives the metric margin
(m, + outside) that the verifier reports: exact for the circle and the hexagon, and for the
ellipse and parabola a polygon of the outline with a stated bound on its error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from functools import lru_cache

import numpy as np

from .model import _ops
from .units import KN_MS


class Shape(StrEnum):
    """Shape of a target's forbidden zone."""

    CIRCLE = "circle"
    HEXAGON = "hexagon"
    ELLIPSE = "ellipse"
    PARABOLA = "parabola"


SHIP_SHAPES = (Shape.HEXAGON, Shape.ELLIPSE, Shape.PARABOLA)


@dataclass(frozen=True)
class DomainParams:
    """Settings of the domain geometry and the COLREG policy (each with its default's reason)."""

    size_speed_unit: str = "m/s"
    """Speed unit in Ld and Wd: "m/s" (sizes of the order of the paper's Ds) or "kn" (3x larger)."""
    centre_offset: float = 0.25
    """F / Ld: how far ahead of the target's reference point the ship shapes are centred."""
    stationary_speed_ms: float = 0.1 * KN_MS
    """Targets slower than this (0.1 kn, below ARPA speed resolution) are stationary: circle."""

    def __post_init__(self) -> None:
        if self.size_speed_unit not in ("m/s", "kn"):
            raise ValueError(f"size_speed_unit must be 'm/s' or 'kn', not {self.size_speed_unit!r}")
        if not 0.0 <= self.centre_offset < 0.5:
            raise ValueError("centre_offset must be in [0, 0.5) so the target stays inside her zone")


def dynamic_size(length_m, width_m, speed_ms, params: DomainParams = DomainParams()):
    """Dynamic length and width (Ld, Wd) in metres (paper eqs. 10-11); arrays broadcast."""
    v = np.asarray(speed_ms, dtype=float)
    if params.size_speed_unit == "kn":
        v = v / KN_MS
    ld = 1.1 * np.asarray(length_m) * (1.0 + 0.345 * v**1.6)
    wd = 1.1 * (np.asarray(width_m) + 0.767 * np.asarray(length_m) * v**0.4)
    return ld, wd


def assign_shape(chosen: Shape, visibility: str, relative_bearing_rad: float, stationary: bool) -> Shape:
    """COLREG shape policy (paper section 2.2).

    Good visibility: a moving target on the own ship's starboard side, relative bearing in
    [0, 180) deg (she must give way), gets the chosen shape; a target on the port side and a
    stationary one get the circle. Restricted visibility (Rule 19): every target gets the circle.
    """
    chosen = Shape(chosen)
    if visibility == "restricted" or stationary or chosen is Shape.CIRCLE:
        return Shape.CIRCLE
    rel = math.fmod(relative_bearing_rad, 2.0 * math.pi)
    rel = rel + 2.0 * math.pi if rel < 0 else rel
    return chosen if rel < math.pi else Shape.CIRCLE


def to_target_frame(dx, dy, course_rad):
    """(a, c) of own-ship-minus-target offsets (dx, dy) in the frame of a target on ``course_rad``."""
    o = _ops(dx, dy, course_rad)
    s, c = o.sin(course_rad), o.cos(course_rad)
    return dx * s + dy * c, dx * c - dy * s


def from_target_frame(a, c, course_rad):
    """Inverse of ``to_target_frame``: (dx, dy) east/north offsets."""
    s, co = np.sin(course_rad), np.cos(course_rad)
    return a * s + c * co, a * co - c * s


def margin(shape: Shape, dx, dy, course_rad, ld_m, wd_m, radius_m, scale=1.0, centre_offset=0.25):
    """Sign-exact implicit margin g (dimensionless): g >= 0 outside the zone, g < 0 inside.

    Parameters
    ----------
    shape : Shape
    dx, dy : array (...) or casadi
        Own-ship position minus target position (m, east/north).
    course_rad : float or array (...)
        Target course.
    ld_m, wd_m, radius_m : float or array (...)
        Unscaled dynamic length, width and circle radius (m).
    scale : float, array (...) or casadi
        Risk scale s >= 1 multiplying every size.
    """
    o = _ops(dx, dy, scale)
    shape = Shape(shape)
    if shape is Shape.CIRCLE:
        r = radius_m * scale
        return (dx * dx + dy * dy) / (r * r) - 1.0
    a, c = to_target_frame(dx, dy, course_rad)
    ld, wd = ld_m * scale, wd_m * scale
    qa = a - centre_offset * ld
    hw = 0.5 * wd
    if shape is Shape.ELLIPSE:
        return (qa / (0.5 * ld)) ** 2 + (c / hw) ** 2 - 1.0
    if shape is Shape.PARABOLA:
        ap = (qa + 0.5 * ld) / ld  # 0 at the vertex, 1 at the cap
        return o.fmax((c / hw) ** 2 - ap, ap - 1.0)
    if shape is Shape.HEXAGON:
        norm = (hw * hw + (0.25 * ld) ** 2) ** 0.5
        slanted = (o.fabs(qa) * hw + o.fabs(c) * 0.25 * ld - hw * 0.5 * ld) / norm
        return o.fmax(slanted, o.fabs(c) - hw) / hw
    raise ValueError(f"unknown shape {shape!r}")


def outline(shape: Shape, ld_m: float, wd_m: float, radius_m: float, n: int = 256, centre_offset=0.25):
    """Closed convex outline of a zone in the target frame: array (m, 2) of (a, c) in metres.

    The first vertex is not repeated. Hexagon: its 6 exact vertices. Circle, ellipse, parabola:
    ``n`` vertices on the curve (an inscribed polygon; see ``outline_error``).
    """
    shape = Shape(shape)
    if shape is Shape.CIRCLE:
        th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        return np.column_stack([radius_m * np.cos(th), radius_m * np.sin(th)])
    f = centre_offset * ld_m
    hl, hw = 0.5 * ld_m, 0.5 * wd_m
    if shape is Shape.ELLIPSE:
        th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        return np.column_stack([f + hl * np.cos(th), hw * np.sin(th)])
    if shape is Shape.HEXAGON:
        q = 0.5 * hl
        return np.array([[f + hl, 0.0], [f + q, hw], [f - q, hw], [f - hl, 0.0], [f - q, -hw], [f + q, -hw]])
    if shape is Shape.PARABOLA:
        c = np.linspace(-hw, hw, n)
        a = f - hl + ld_m * (c / hw) ** 2
        return np.column_stack([a, c])
    raise ValueError(f"unknown shape {shape!r}")


def outline_error(shape: Shape, ld_m: float, wd_m: float, radius_m: float, n: int = 256, centre_offset=0.25):
    """Bound (m) on the distance between a zone's curve and its inscribed ``outline`` polygon.

    For each edge, the arc it cuts off has curvature at most kappa (the larger of its values at
    the edge's ends, or at an extremum inside the edge), so it stays within the circular arc of
    radius 1/kappa on the same chord c (Schur's comparison theorem): its sagitta is at most
    1/kappa - sqrt(1/kappa^2 - c^2/4). The largest over the edges is returned (0 for the hexagon).
    The true shape contains the polygon, so its signed distance lies in [sd_polygon - error, sd_polygon].
    """
    shape = Shape(shape)
    if shape is Shape.HEXAGON:
        return 0.0
    poly = outline(shape, ld_m, wd_m, radius_m, n=n, centre_offset=centre_offset)
    hl, hw = 0.5 * ld_m, 0.5 * wd_m
    if shape is Shape.CIRCLE:
        kappa = np.full(n, 1.0 / radius_m)
        edges = np.roll(poly, -1, axis=0) - poly
    elif shape is Shape.ELLIPSE:
        th = np.linspace(0.0, 2.0 * np.pi, n + 1)
        k = hl * hw / (hl**2 * np.sin(th) ** 2 + hw**2 * np.cos(th) ** 2) ** 1.5
        kappa = np.maximum(k[:-1], k[1:])
        if n % 4:  # an edge may straddle a vertex of the ellipse, where curvature peaks
            kappa[:] = hl / hw**2
        edges = np.roll(poly, -1, axis=0) - poly
    else:  # parabola a(c) = a0 + Ld (c/hw)^2: curvature falls with |c|; the cap edge is straight
        c = poly[:, 1]
        a2 = 2.0 * ld_m / hw**2
        k = a2 / (1.0 + (a2 * c) ** 2) ** 1.5
        kappa = np.maximum(k[:-1], k[1:])
        kappa = np.where(c[:-1] * c[1:] < 0, a2, kappa)
        edges = poly[1:] - poly[:-1]
    chord = np.hypot(edges[:, 0], edges[:, 1])
    rho = 1.0 / kappa
    half = np.minimum(0.5 * chord, rho)
    return float((rho - np.sqrt(rho**2 - half**2)).max())


def _polygon_signed_distance(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Signed distance (m) of points (m, 2) to a convex polygon (k, 2), + outside; chunked.

    Written on (m, k) component arrays (no (m, k, 2) temporaries): 3 times faster than the
    einsum/norm form at k = 256, bit-identical (the verifier spends most of its time here).
    """
    sx, sy = poly[:, 0], poly[:, 1]
    ex, ey = np.roll(sx, -1) - sx, np.roll(sy, -1) - sy
    elen2 = ex * ex + ey * ey
    orient = np.sign(np.sum(sx * np.roll(sy, -1) - np.roll(sx, -1) * sy))  # +1 counter-clockwise
    out = np.empty(points.shape[0])
    chunk = max(1, 1_000_000 // max(1, poly.shape[0]))
    for i in range(0, points.shape[0], chunk):
        rx, ry = points[i : i + chunk, 0:1] - sx, points[i : i + chunk, 1:2] - sy
        t = np.clip((rx * ex + ry * ey) / elen2, 0.0, 1.0)
        qx, qy = rx - t * ex, ry - t * ey
        d = np.sqrt((qx * qx + qy * qy).min(axis=1))
        inside = (orient * (ex * ry - ey * rx) >= 0.0).all(axis=1)
        out[i : i + chunk] = np.where(inside, -d, d)
    return out


@lru_cache(maxsize=1024)
def _polygon(shape: Shape, ld_m: float, wd_m: float, radius_m: float, n: int, centre_offset: float):
    """Cached outline polygon and its error bound for one zone geometry."""
    return (outline(shape, ld_m, wd_m, radius_m, n=n, centre_offset=centre_offset),
            outline_error(shape, ld_m, wd_m, radius_m, n=n, centre_offset=centre_offset))


def signed_distance(shape: Shape, dx, dy, course_rad, ld_m, wd_m, radius_m, scale=1.0, centre_offset=0.25,
                    n: int = 256):
    """Metric margin (m): signed distance from the own ship to the zone's boundary, + outside.

    dx, dy : array (m,) own-ship minus target position (m); scale : float or array (m,), the
    risk scale of each point. A zone scaled by s about the target is s times the unscaled one,
    so sd_s(q) = s sd_1(q / s) and one polygon serves every size. Returns (sd, err): the distance
    to the outline polygon, array (m,), and the bound err (m) on its error at the largest scale,
    so the true signed distance lies in [sd - err, sd].
    """
    dx, dy = np.atleast_1d(np.asarray(dx, float)), np.atleast_1d(np.asarray(dy, float))
    scale = np.asarray(scale, dtype=float)
    shape = Shape(shape)
    if shape is Shape.CIRCLE:
        return np.hypot(dx, dy) - radius_m * scale, 0.0
    a, c = to_target_frame(dx / scale, dy / scale, course_rad)
    poly, err = _polygon(shape, float(ld_m), float(wd_m), float(radius_m), n, float(centre_offset))
    return scale * _polygon_signed_distance(np.column_stack([a, c]), poly), err * float(scale.max())


def outline_xy(shape: Shape, target_xy_m, course_rad, ld_m, wd_m, radius_m, scale=1.0, n=256,
               centre_offset=0.25):
    """A zone's outline in world coordinates, array (m, 2) of (x east, y north) metres, for plotting."""
    ac = outline(shape, ld_m * scale, wd_m * scale, radius_m * scale, n=n, centre_offset=centre_offset)
    dx, dy = from_target_frame(ac[:, 0], ac[:, 1], course_rad)
    return np.column_stack([target_xy_m[0] + dx, target_xy_m[1] + dy])
