"""The per-cell closed forms of physical's segments and triangles (hull_cover.py's module
docstring has the method): the box fraction of a cell below a straight edge, a ball's near and
far silhouette angles and antialiasing half-widths, the ball of a cone-sphere closest to a
cell's ray, the depth weight. Arrays are (m, n) cells x receivers (hull_cells.Cells) or any
shape that broadcasts with them; angles in the monotone sine reading, radians for widths.
"""

from __future__ import annotations

import numpy as np

_TINY = 1e-300


def box_fraction(s, p1, p2):
    """P(X + Y <= s) (...) for X, Y uniform on [-p1, p1], [-p2, p2] (p1, p2 >= 0): the part of a
    cell of half-axes p1, p2 (along the edge's normal) below an edge at offset s; the hard step
    s >= 0 where the cell has no size."""
    s = np.asarray(s, dtype=np.float64)
    box = _Box(np.asarray(p1, dtype=np.float64), np.asarray(p2, dtype=np.float64))
    return box.below(s)


class _Box:
    """The parts of box_fraction shared by every offset of one cell's half-axes p1, p2."""

    def __init__(self, p1, p2):
        big = np.maximum(p1, p2)
        floor = big * 1e-4
        self.p1 = np.maximum(p1, floor)
        self.p2 = np.maximum(p2, floor, out=floor)
        self.hi = self.p1 + self.p2
        den = self.p1 * self.p2
        den *= 8.0
        with np.errstate(divide="ignore"):
            self.inv = np.divide(1.0, den, out=den)
        self.flat = None if big.all() else ~(big > 0)    # cells of no size: the hard step

    def below(self, s):
        """box_fraction(s, p1, p2): exactly 0 and 1 outside the cell; inside it (computed only
        on those cells) on u = s + hi in [0, 2 hi], where every term is O(hi^2), so nothing
        cancels however small the cell."""
        s = np.asarray(s, dtype=np.float64)
        shape = np.broadcast_shapes(s.shape, self.hi.shape)
        hi, sf = _flat(self.hi, shape), _flat(s, shape)
        g = (sf >= hi).astype(np.float64)
        idx = np.flatnonzero(np.abs(sf) < hi)
        if idx.size:
            hs, u = hi[idx], sf[idx]
            u += hs                                        # in (0, 2 hi)
            p1, p2 = _flat(self.p1, shape)[idx], _flat(self.p2, shape)[idx]
            part = u * u
            t = np.empty_like(u)
            for off, sign in ((p2, -1.0), (p1, -1.0), (hs, 1.0)):
                np.subtract(u, off, out=t)
                t -= off
                np.maximum(t, 0.0, out=t)
                t *= t
                if sign > 0:
                    part += t
                else:
                    part -= t
            part *= _flat(self.inv, shape)[idx]
            np.maximum(part, 0.0, out=part)
            g[idx] = np.minimum(part, 1.0, out=part)
        if self.flat is not None:
            flat = _flat(self.flat, shape)
            np.copyto(g, (sf >= 0).astype(np.float64), where=flat)
        return g.reshape(shape)


def _flat(a, shape):
    """``a`` broadcast to ``shape``, raveled (a view where it already has that shape)."""
    if a.shape == shape:
        return a.reshape(-1)
    return np.broadcast_to(a, shape).ravel()


def strip(near, far, p1, p2):
    """box_fraction(-near, p1, p2) - box_fraction(-far, p1, p2): the part of a cell between a
    ball's near and far silhouette (near <= far), its shared terms computed once."""
    box = _Box(p1, p2)
    out = box.below(np.negative(near))
    out -= box.below(np.negative(far))
    return out


def _mono(sin_x, cos_x):
    """The monotone reading of an angle x in [-pi/2, pi]: sin x, or 2 - sin x past pi/2 (in
    place on ``sin_x``, returned)."""
    np.subtract(2.0, sin_x, out=sin_x, where=cos_x < 0)
    return sin_x


def _ball(cw, ca, cb, c2, dp2, rb, h2, theta=True):
    """Per cell: (near, far, theta, p1, p2) of a ball seen from x: cw, ca, cb its centre's dot
    products with w, A, B; c2 = |c|^2, dp2 = |c|^2 - cw^2 (the squared distance of the centre
    from the ray), rb its radius, h2 the cell's squared angular radius (module docstring);
    theta None unless asked for. Where the ray passes within a cell of the centre (eps = h |c|)
    the gradient's direction is blended into the mean over directions (p^2 = pi h^2 / 8):
    continuous where the ray goes through the centre itself."""
    c2 = np.maximum(c2, _TINY)
    dp2 = np.maximum(dp2, 0.0)
    dp = np.sqrt(dp2)
    ct = np.subtract(c2, rb * rb)
    np.maximum(ct, 0.0, out=ct)
    np.sqrt(ct, out=ct)                                   # |c| cos(beta)
    inv = np.divide(1.0, c2)
    a1 = dp * ct
    a2 = cw * rb
    b1 = cw * ct
    b2 = dp * rb
    near = np.subtract(a1, a2)
    near *= inv
    far = np.add(a1, a2, out=a1)
    far *= inv
    _mono(near, np.add(b1, b2, out=a2))
    _mono(far, np.subtract(b1, b2, out=b1))
    th = None
    if theta:
        th = _mono(np.multiply(dp, np.sqrt(inv, out=b2), out=b2), cw)
    eps2 = h2 * c2
    mean = eps2 * (np.pi / 8.0)
    mean *= h2
    across = np.add(dp2, eps2, out=dp)
    across += _TINY
    np.divide(1.0, across, out=across)
    p1 = np.multiply(ca, ca)
    p1 += mean
    p1 *= across
    np.sqrt(p1, out=p1)
    p2 = cb * cb
    p2 += mean
    p2 *= across
    np.sqrt(p2, out=p2)
    return near, far, th, p1, p2


def _capsule(p0, p1w, a0, a1, b0, b1, c00, c01, c11, r0, r1, h2, theta=True):
    """Per cell: the ball of the cone-sphere (c0, c1; r0, r1) closest to the ray w, from the
    vertices' dot products with w (p), A (a), B (b) and |c0|^2, c0 . c1, |c1|^2 (hull.capsule_min,
    on scalars). Returns (_ball's tuple, t, its rb)."""
    args, t = _closest(p0, p1w, a0, a1, b0, b1, c00, c01, c11, r0, r1)
    return _ball(*args, h2, theta), t, args[5]


def _closest(p0, p1w, a0, a1, b0, b1, c00, c01, c11, r0, r1):
    """_capsule's closest ball: ((cw, ca, cb, c2, dp2, rb) as _ball takes them, t)."""
    q = p1w - p0
    big_a = c11 - 2.0 * c01 + c00                 # |v|^2, v = c1 - c0
    big_b = c01 - c00                             # c0 . v
    dr = r1 - r0
    aa = big_a - q * q
    bb = p0 * q
    np.subtract(big_b, bb, out=bb)
    cc = c00 - p0 * p0
    ok = aa > _TINY
    a_safe = np.where(ok, aa, 1.0)
    t0 = np.divide(bb, a_safe)
    np.negative(t0, out=t0)
    t0[~ok] = 0.0
    m2 = np.multiply(bb, t0, out=bb)              # -b^2 / a where ok, else 0
    m2 += cc
    np.maximum(m2, 0.0, out=m2)
    if dr == 0.0:                                 # equal radii: the closest centre, clipped
        t = np.clip(t0, 0.0, 1.0)
        if not ok.all():
            t[~ok] = 0.0
    else:
        steep = aa <= dr * dr * (1.0 + 1e-12)
        den = np.where(steep | ~ok, 1.0, a_safe * (a_safe - dr * dr))
        tau = np.where(steep | ~ok, 0.0, dr * np.sqrt(m2) / np.sqrt(np.maximum(den, _TINY)))
        t = np.where(steep, 1.0 if dr > 0 else 0.0, np.clip(t0 + tau, 0.0, 1.0))
    cw = t * q
    cw += p0
    c2 = 2.0 * big_b + t * big_a
    c2 *= t
    c2 += c00
    dt = t - t0
    dt *= dt
    dt *= aa
    dp2 = np.add(m2, dt, out=dt)
    if not ok.all():
        np.copyto(dp2, cc, where=~ok)
    rb = r0 + t * dr
    ca = a1 - a0
    ca *= t
    ca += a0
    cb = b1 - b0
    cb *= t
    cb += b0
    return (cw, ca, cb, c2, dp2, rb), t


def _h2(cells):
    """The cells' squared angular radius: (1, n) where it is one per receiver (cap cells)."""
    h = cells.h
    if h.ndim == 2 and h.strides[0] == 0:
        h = h[:1]
    return h * h


def _dots(cells, c):
    """(c . w, c . A, c . B) (m, n) each for c (n, 3)."""
    return cells.dots(c)


def _depth(cells, c2, rb, sc):
    """Per cell the depth weight g (physical.depth_weight) of a ball with |c|^2 = c2, radius rb
    and sx . c = sc; None where every ball is wholly nearer than the light (g = 1)."""
    if cells.sx is None:
        return None
    ls2 = np.sum(cells.sx * cells.sx, axis=1)
    ls = np.sqrt(ls2)
    rs = cells.rs
    lp = np.sqrt(np.maximum(c2, 0.0))
    g1 = np.clip(((ls + rs) - (lp - rb)) / np.maximum(2.0 * (rs + rb), _TINY), 0.0, 1.0)
    dsp = np.sqrt(np.maximum(ls2 - 2.0 * sc + c2, 0.0))
    g2 = np.clip((rb - dsp) / np.maximum(rs, 1e-12 * np.abs(rb) + _TINY), 0.0, 1.0)
    return np.maximum(g1, g2)


def _needs_depth(cells, c, r) -> bool:
    """Whether some receiver may see a ball of the hull (vertices c (k, n, 3), radii r) not
    wholly nearer than the light's nearest point (then g < 1 somewhere)."""
    if cells.sx is None:
        return False
    ls = np.sqrt(np.sum(cells.sx * cells.sx, axis=1))
    far = np.max([np.sqrt(np.sum(c[i] * c[i], axis=1)) + r[i] for i in range(len(r))], axis=0)
    return bool(np.any(far > ls - cells.rs))


def _sx_dot(cells, c):
    return np.sum(cells.sx * c, axis=1)
