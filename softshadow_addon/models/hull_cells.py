"""The light cut into quadrature cells, for ``physical``'s segments and triangles (docs/method.md).

Seen from a receiver x, the light is cut into cells that tile it; each cell is a small
parallelogram of directions: its centre direction w (unit), and two half-axis vectors A, B
perpendicular to w (radians: a direction of the cell is w + s A + t B, s, t in [-1, 1], to
first order). The cells' weights sum to 1.

- Sphere light or sun (the cap of angular radius a about the light's axis): equal-solid-angle
  polar cells, ``RINGS`` cells per ring from the centre out (1 + 6 + 12 + 13 = 32). Ring k runs
  from relative radius t_k = sqrt(n_<k / m) to t_k+1 (t the equal-area radius, the angle
  rho = 2 asin(t sin(a / 2))); its cells are its n_k equal sectors, turned by k golden angles.
  A cell's centre is at the ring's area-median radius, A is half its radial extent along the
  meridian, B half its arc (sin rho pi / n_k) along the parallel; the centre cell is the square
  of its solid angle. The cells' azimuth 0 is the light's own fixed frame (a sun: the
  perpendicular basis of its direction; a sphere light: world X across the axis, world Y where
  the axis is within 1e-6 of X), the same for every primitive, so their coverages combine cell
  by cell (hull_cover.py's union).
- Area light with normals (its true emitter, area.py): the cells of ``area.cells``: a grid of
  rectangles on a rectangle, a sunflower of squares on an ellipse, each cell's half-axes on the
  emitter projected across w and divided by the distance.

Weights: without normals each cell's solid angle over the light's; with unit normals n, its
solid angle times the mean of max(0, n . w') over it (``cell_cosine``), over their sum, so a
cell the horizon cuts weighs by its part above it. ``lit`` is False where no cell is above the
horizon (the light is wholly below it: density 0).
"""

from __future__ import annotations

import numpy as np

from ..vectors import perpendicular_basis
from . import area
from .caps import edge_fraction

#: cells per ring of the cap, centre first (their sum is the number of cells)
RINGS = (1, 6, 12, 13)
QUAD_POINTS = sum(RINGS)
_GOLDEN = np.pi * (3.0 - np.sqrt(5.0))


class Cells:
    """The cells of one light at n receivers, m cells each: ``w``, ``a``, ``b`` are (3,) tuples
    of (m, n) coordinate rows (centre direction, half-axes; cells first, so that per-receiver
    quantities (n,) broadcast along the long contiguous axis); ``h`` (m, n) the angular radius
    of a disk of the cell's solid angle; ``weight`` (m, n) summing to 1 along m where ``lit``;
    ``lit`` (n,) bool; ``sx`` (n, 3) the light's centre relative to x (None for a sun) and
    ``rs`` its radius, for the depth weight; ``cap``: the polar cells of a cap (``cap_cells``:
    h = 2 sin(a/2) / sqrt(m), the same in every cell of a receiver).

    Cap cells keep their directions in each receiver's frame (``frame``: the axis and e1, e2
    across it, (n,) coordinate columns each, and per cell the (m, n) factors of w, A, B on
    them): ``dots`` and ``along`` take a vector's three components in that frame and combine
    them per cell (12 and 6 (m, n) operations, against 15 and 5 on the world rows plus the 42
    that build them); ``w``, ``a``, ``b`` are built only when asked for."""

    __slots__ = ("_w", "_a", "_b", "h", "weight", "lit", "sx", "rs", "cap", "frame")

    def __init__(self, w, a, b, h, weight, lit, sx, rs, cap=False, frame=None):
        self._w, self._a, self._b = w, a, b
        self.h, self.weight, self.lit, self.sx, self.rs = h, weight, lit, sx, rs
        self.cap, self.frame = cap, frame

    def _world(self):
        """w, a, b as world rows, from the frame (module docstring's formulas)."""
        axis, e1, e2, (cr, sr, crh, srh, tcp, tsp) = self.frame
        cp, sp = _COLUMNS[3], _COLUMNS[4]
        w, a, b = [], [], []
        for i in range(3):
            radial = cp * e1[i] + sp * e2[i]
            w.append(cr * axis[i] + sr * radial)
            a.append(crh * radial - srh * axis[i])
            b.append(tcp * e2[i] - tsp * e1[i])
        self._w, self._a, self._b = tuple(w), tuple(a), tuple(b)

    @property
    def w(self):
        if self._w is None:
            self._world()
        return self._w

    @property
    def a(self):
        if self._a is None:
            self._world()
        return self._a

    @property
    def b(self):
        if self._b is None:
            self._world()
        return self._b

    def _local(self, v):
        """v (3,) or (n, 3) as its components (n,) or floats along the frame's axis, e1, e2."""
        axis, e1, e2, _t = self.frame
        v = np.asarray(v, dtype=np.float64)
        if v.ndim == 1:
            return tuple(v[0] * f[0] + v[1] * f[1] + v[2] * f[2] for f in (axis, e1, e2))
        v0, v1, v2 = v[:, 0], v[:, 1], v[:, 2]
        return tuple(v0 * f[0] + v1 * f[1] + v2 * f[2] for f in (axis, e1, e2))

    def along(self, v):
        """w . v (m, n) for v (3,) or (n, 3)."""
        if self.frame is None:
            v = np.asarray(v, dtype=np.float64)
            if v.ndim == 1:
                return sum(self.w[i] * v[i] for i in range(3))
            return sum(self.w[i] * v[:, i] for i in range(3))
        va, v1, v2 = self._local(v)
        cr, sr = self.frame[3][:2]
        cp, sp = _COLUMNS[3], _COLUMNS[4]
        rad = cp * v1
        rad += sp * v2
        rad *= sr
        rad += cr * va
        return rad

    def dots(self, c):
        """(c . w, c . A, c . B) (m, n) each for c (n, 3)."""
        if self.frame is None:
            return tuple(sum(col[i] * c[:, i] for i in range(3))
                         for col in (self.w, self.a, self.b))
        va, v1, v2 = self._local(c)
        cr, sr, crh, srh, tcp, tsp = self.frame[3]
        cp, sp = _COLUMNS[3], _COLUMNS[4]
        rad = cp * v1
        rad += sp * v2
        cw = sr * rad
        cw += cr * va
        ca = crh * rad
        ca -= np.multiply(srh, va, out=rad)
        cb = tcp * v2
        cb -= np.multiply(tsp, v1, out=rad)
        return cw, ca, cb

    def rows(self, rows):
        """The cells of the receivers ``rows`` only."""
        sx = None if self.sx is None else self.sx[rows]
        if self.frame is not None:
            axis, e1, e2, tables = self.frame
            frame = (tuple(v[rows] for v in axis), tuple(v[rows] for v in e1),
                     tuple(v[rows] for v in e2), tuple(t[:, rows] for t in tables))
            return Cells(None, None, None, self.h[:, rows], self.weight[:, rows],
                         self.lit[rows], sx, self.rs, self.cap, frame)
        return Cells(*(tuple(a[:, rows] for a in part) for part in (self.w, self.a, self.b)),
                     self.h[:, rows], self.weight[:, rows], self.lit[rows], sx, self.rs,
                     self.cap)

    def _replace(self, **kw):
        fields = {"w": self._w, "a": self._a, "b": self._b, "h": self.h, "weight": self.weight,
                  "lit": self.lit, "sx": self.sx, "rs": self.rs, "cap": self.cap,
                  "frame": self.frame}
        fields.update(kw)
        return Cells(**fields)


def _ring_table(rings=RINGS):
    """Per cell (m,) of the unit cap pattern: inner and outer equal-area radii t, azimuth,
    sectors of its ring (0 for the centre cell)."""
    m = sum(rings)
    t_in, t_out, phi, count = [], [], [], []
    done = 0
    for k, n in enumerate(rings):
        lo, hi = np.sqrt(done / m), np.sqrt((done + n) / m)
        for i in range(n):
            t_in.append(lo)
            t_out.append(hi)
            phi.append(k * _GOLDEN + 2.0 * np.pi * (i + 0.5) / n)
            count.append(0 if k == 0 else n)
        done += n
    return tuple(np.array(v, dtype=np.float64) for v in (t_in, t_out, phi, count))


_TABLE = _ring_table()
#: the table as cap_cells reads it: t_in, t_out, the area-median t (0 for the centre cell),
#: cos and sin of the azimuth, the sectors of the ring
_COLUMNS = tuple(v[:, None] for v in (
    _TABLE[0], _TABLE[1],
    np.where(_TABLE[3] > 0, np.sqrt(0.5 * (_TABLE[0] ** 2 + _TABLE[1] ** 2)), 0.0),
    np.cos(_TABLE[2]), np.sin(_TABLE[2]), _TABLE[3]))
#: the ring of each cell, and the table's radial columns (t_in, t_out, t_mid, sectors) once
#: per ring (R, 1): what depends on the radius only is computed per ring, then spread
_RING_OF = np.repeat(np.arange(len(RINGS)), RINGS)
_RING_COLUMNS = tuple(v[np.cumsum((0,) + RINGS[:-1])] for v in (
    _COLUMNS[0], _COLUMNS[1], _COLUMNS[2], _COLUMNS[5]))


def _cap_frame(light, axis):
    """Unit (e1, e2) across the unit ``axis``, fixed per light (module docstring): (n,)
    coordinate columns (3-tuples), as ``axis`` is given."""
    if light.kind == "sun":
        u, _v = perpendicular_basis(-np.asarray(light.direction, dtype=np.float64))
        hint = tuple(float(v) for v in u)
    else:
        hint = (1.0, 0.0, 0.0)
    ax, ay, az = axis
    dot = hint[0] * ax + hint[1] * ay + hint[2] * az
    e1 = [hint[i] - dot * axis[i] for i in range(3)]
    n1 = np.sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2])
    small = n1 <= 1e-6
    if np.any(small):
        alt = [-ay[small] * ax[small], 1.0 - ay[small] * ay[small], -ay[small] * az[small]]
        for i in range(3):
            e1[i][small] = alt[i]
        n1[small] = np.sqrt(alt[0] * alt[0] + alt[1] * alt[1] + alt[2] * alt[2])
    e1 = [v / n1 for v in e1]
    e2 = (ay * e1[2] - az * e1[1], az * e1[0] - ax * e1[2], ax * e1[1] - ay * e1[0])
    return tuple(e1), e2


def cap_cells(light, x):
    """Cells of a sphere light or a sun seen from x (n, 3) (module docstring), uniform weights."""
    n = len(x)
    if light.kind == "sun":
        d = -np.asarray(light.direction, dtype=np.float64)
        axis = tuple(np.full(n, float(v)) for v in d)
        sin_half = np.full(n, np.sin(0.5 * float(light.theta)))
        sx, rs = None, 0.0
    else:
        sx = np.asarray(light.center, dtype=np.float64) - x
        s0, s1, s2 = sx[:, 0], sx[:, 1], sx[:, 2]
        ls = np.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
        rs = float(light.radius)
        k = np.where(ls > rs, rs / np.where(ls > 0, ls, 1.0), 1.0)
        # sin(a/2) from sin a = k without acos: sin^2(a/2) = (1 - cos a) / 2
        sin_half = np.sqrt(0.5 * k * k / (1.0 + np.sqrt(np.maximum(1.0 - k * k, 0.0))))
        pos = ls > 0
        inv = 1.0 / np.where(pos, ls, 1.0)
        axis = (np.where(pos, s0 * inv, 0.0), np.where(pos, s1 * inv, 0.0),
                np.where(pos, s2 * inv, 1.0))
    e1, e2 = _cap_frame(light, axis)
    cp, sp = _COLUMNS[3], _COLUMNS[4]
    t_in, t_out, t_mid, count = _RING_COLUMNS                     # per ring (R, 1)
    m = QUAD_POINTS
    sh = sin_half[None, :]
    # rho = 2 asin(t sh): cos rho = 1 - 2 (t sh)^2, sin rho = 2 t sh sqrt(1 - (t sh)^2), and
    # half the radial extent asin(t_out sh) - asin(t_in sh) as one asin (no other trig); all
    # per ring, then spread to its cells
    u = t_mid * sh                                                # 0 for the centre cell
    cr = 1.0 - 2.0 * u * u
    sr = 2.0 * u * np.sqrt(np.maximum(1.0 - u * u, 0.0))
    uo, ui = np.minimum(t_out * sh, 1.0), t_in * sh
    diff = uo * np.sqrt(np.maximum(1.0 - ui * ui, 0.0)) - ui * np.sqrt(1.0 - uo * uo)
    solid = 4.0 * np.pi * sh * sh / m                             # 2 pi (1 - cos a) / m
    centre_half = 0.5 * np.sqrt(solid)                            # the centre cell's square
    half_r = np.where(count > 0, np.arcsin(np.clip(diff, 0.0, 1.0)), centre_half)
    half_t = np.where(count > 0, sr * (np.pi / np.maximum(count, 1)), centre_half)
    # w = cr axis + sr radial, A = half_r (cr radial - sr axis), B = half_t (cp e2 - sp e1),
    # radial = cp e1 + sp e2: the frame's factors per cell (Cells.dots)
    tables = tuple(np.take(v, _RING_OF, axis=0) for v in (
        cr, sr, cr * half_r, sr * half_r))
    half_t = np.take(half_t, _RING_OF, axis=0)
    tables += (half_t * cp, half_t * sp)
    h = np.broadcast_to(np.sqrt(solid / np.pi), (m, n))
    weight = np.full((m, n), 1.0 / m)
    return Cells(None, None, None, h, weight, np.ones(n, bool), sx, rs, True,
                 (axis, e1, e2, tables))


def emitter_cells(light, x):
    """Cells laid on an area light's true emitter seen from x (n, 3) (area.cells), weighted by
    their solid angles (0 seen edge-on or from behind)."""
    dirs, h, solid, half_axes = area.cells(light, x, with_axes=True)
    rel = np.asarray(light.center, dtype=np.float64) + area.cell_offsets(light)[None] - x[:, None]
    dist = np.sqrt(np.sum(rel * rel, axis=2))
    inv = 1.0 / np.where(dist > 0, dist, np.inf)
    out = []
    for axis in half_axes:                                   # (m, 3) on the emitter, world units
        along = np.sum(dirs * axis[None], axis=2)
        across = (axis[None] - along[..., None] * dirs) * inv[..., None]
        out.append(tuple(np.ascontiguousarray(across[..., i].T) for i in range(3)))
    w = tuple(np.ascontiguousarray(dirs[..., i].T) for i in range(3))
    tot = solid.sum(axis=1)
    weight = np.ascontiguousarray((solid / np.where(tot > 0, tot, 1.0)[:, None]).T)
    sx = np.asarray(light.center, dtype=np.float64) - x
    return Cells(w, out[0], out[1], np.ascontiguousarray(h.T), weight, tot > 0, sx,
                 float(light.radius))


def cell_cosine(e, h):
    """The mean of max(0, n . w) over a cell disk of angular radius h whose centre has
    n . w = e (flat disk, the cosine linear across it): e F(u0) + 2 h / (3 pi) (1 - u0^2)^1.5,
    u0 = clip(-e / h, -1, 1), F the straight-edge coverage. It is e for e >= h, 0 for e <= -h,
    smooth in between, so cells the horizon cuts weigh by the part of them above it."""
    hs = np.maximum(h, 1e-300)
    u0 = np.clip(-e / hs, -1.0, 1.0)
    soft = e * edge_fraction(u0) + (2.0 / (3.0 * np.pi)) * hs * (1.0 - u0 * u0) ** 1.5
    return np.where(h > 0, np.maximum(soft, 0.0), np.maximum(e, 0.0))


def light_cells(light, x, normals=None) -> Cells:
    """The cells of ``light`` at x (n, 3), weighted by the receivers' unit ``normals`` (n, 3)
    when given (module docstring)."""
    emitter = normals is not None and area.is_emitter(light)
    cells = emitter_cells(light, x) if emitter else cap_cells(light, x)
    if normals is None:
        return cells
    e = cells.along(normals)
    wt = cells.weight * cell_cosine(e, cells.h)
    tot = wt.sum(axis=0)
    # a zero row (an unusable normal, evaluate._as_normals) keeps the solid-angle weights exactly
    usable = np.any(normals != 0.0, axis=1)
    lit = cells.lit & ((tot > 0) | ~usable)
    wt = np.where(usable, wt / np.where(lit & usable, tot, 1.0), cells.weight)
    return cells._replace(weight=wt, lit=lit)
