"""The exact union of several balls' caps over a light: ``physical``'s combine (docs/method.md).

Seen from a receiver x, the light is a cap L (axis z, angular radius a) and each ball an
occluder cap O_i. Where several O_i overlap L at x, the occluded part of the light is
R = L & H & (O_1 | O_2 | ...), H the receiver's horizon (with normals only), and

- without normals: F = |R| / |L|, the solid-angle fraction, |L| = 2 pi (1 - cos a);
- with unit normals n: F = n . Phi(R) / n . Phi(L & H), Phi the vector irradiance of
  irradiance.py (the cosine-weighted fraction).

Both are boundary integrals over the boundary of R, counter-clockwise seen from outside with R
on the left. That boundary is made of arcs of circles: the pieces of L's circle inside H and
inside some O_i; of H's circle inside L and inside some O_i; of each O_i's circle inside L and
H and outside every other O_j (a ball given twice counts once). Each circle is cut at its
crossings with every other circle in play (``_pair``: irradiance._crossings' arithmetic), and
a piece is kept by testing two points on it (``_inside``: against each cap's angular window on
the circle, so no cosine or sine per piece). Per piece [t0, t1] of the circle
w(t) = cos b c + sin b (cos t u + sin t v):

- Phi: the closed form of irradiance.py;
- solid angle: by Stokes with the 1-form (1 - z . w) dphi about the light's axis z (no
  singularity in R: R lies in L, a <= pi/2, and the form is singular only at -z), whose value
  on the circle is z . (w x w') / (1 + z . w) dt = -cos b dt + (z.c + cos b) dt / (A + B
  cos(t - psi)), A = 1 + cos b z.c, B = sin b |z_perp|; so the piece gives
  -cos b (t1 - t0) + (z.c + cos b) 2 Theta / sqrt(A^2 - B^2), Theta the angle swept from
  (cos x0, k sin x0) to (cos x1, k sin x1), x = (t - psi) / 2, k = sqrt((A - B) / (A + B)).

A ball counts in the union only where its own density is the plain cap picture: x outside
it and its depth weight g (physical.depth_weight) exactly 1. The others (x inside a ball,
a ball straddling the light's depth) keep their own densities and fold in by max.
Area lights with normals (their true emitter, area.py) are not cut here: their balls fold by
max as before.
"""

from __future__ import annotations

import numpy as np

from ..vectors import dot, dot_of
from . import area
from .irradiance import INSIDE_TOL, horizon_cap, light_above, weighted_area

TWO_PI = 2.0 * np.pi


def _network(n: int):
    """Comparator pairs (i, j), i < j, of Batcher's odd-even merge sort of ``n`` inputs (those
    of the next power of two that touch only indices below n: the rest would compare +inf)."""
    size = 1
    while size < n:
        size *= 2
    pairs = []
    p = 1
    while p < size:
        k = p
        while k >= 1:
            for j in range(k % p, size - k, 2 * k):
                for i in range(min(k, size - j - k)):
                    if (i + j) // (2 * p) == (i + j + k) // (2 * p) and i + j + k < n:
                        pairs.append((i + j, i + j + k))
            k //= 2
        p *= 2
    return pairs


def _sort_columns(cols):
    """The columns (N,) each sorted across, row by row (+inf last), by a sorting network of
    np.minimum / np.maximum on whole columns: for a few columns many times faster than np.sort
    along a short axis, and the same values."""
    cols = list(cols)
    for i, j in _network(len(cols)):
        lo = np.minimum(cols[i], cols[j])
        np.maximum(cols[i], cols[j], out=cols[j])
        cols[i] = lo
    return cols


def _pieces(crossings):
    """(t0, t1) (N, P): the pieces of circle k cut at its ``crossings`` ((t-, t+, present (N,)
    bool) per other circle, NaN where they do not cross; ``_pair``); empty pieces have
    t0 == t1. No crossing: one piece, the whole circle from t = 0."""
    breaks = []
    for lo, hi, present in crossings:
        for t in (lo, hi):
            # t in [-pi, 2 pi] (phi -/+ half): np.mod(t, 2 pi) exactly (fmod is exact there and
            # a negative remainder gets 2 pi added), without np.mod's cost
            t = np.array(t, dtype=np.float64)
            t[t < 0.0] += TWO_PI
            t[t >= TWO_PI] -= TWO_PI
            t[~(present & np.isfinite(t))] = np.inf        # not crossing: sorted last
            breaks.append(t)
    ts = _sort_columns(breaks)
    start = np.where(np.isfinite(ts[0]), ts[0], 0.0)
    end = start + TWO_PI
    body = [np.where(np.isfinite(t), t, end) for t in ts[1:]]
    return np.stack([start] + body, axis=1), np.stack(body + [end], axis=1)


def _cols(a):
    """The three contiguous columns (N,) of (N, 3) vectors: arithmetic on them is several
    times faster than on strided (N, 3) views, with the same results."""
    return tuple(np.ascontiguousarray(a[..., i]) for i in range(3))


def _frame(c):
    """(u, v) column triples with (u, v, c) right-handed orthonormal, for unit c (a column
    triple): irradiance's frame (the same helper axis and arithmetic)."""
    c0, c1, c2 = c
    hx = (np.abs(c0) < 0.9).astype(np.float64)       # helper (1, 0, 0), else (0, 1, 0)
    hy = 1.0 - hx
    u0 = hy * c2 - 0.0 * c1
    u1 = 0.0 * c0 - hx * c2
    u2 = hx * c1 - hy * c0
    norm = np.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
    u0 /= norm
    u1 /= norm
    u2 /= norm
    return (u0, u1, u2), (c1 * u2 - c2 * u1, c2 * u0 - c0 * u2, c0 * u1 - c1 * u0)


def _shared(ck, cj):
    """(1 - ck . cj by the half squared chord, ck . cj) (N,) of two axes (column triples): the
    same numbers either way round, so each pair of circles computes them once."""
    diff = (cj[0] - ck[0], cj[1] - ck[1], cj[2] - ck[2])
    return 0.5 * dot_of(diff, diff), dot_of(cj, ck)


def _pair(ck, cosk, sk, ok, u, v, cj, omc_j, shared=None):
    """Circle k (axis ck, cos, sin, 1 - cos ok, frame u, v) against cap j: (t-, t+, phi, hw)
    (N,) each. t-, t+: where the circles cross, NaN where they do not (irradiance._crossings,
    the same arithmetic). phi, hw: circle k's points w(t) lie in cap j (to INSIDE_TOL in
    cosine) where t is within hw of phi (hw 4 > pi: everywhere, -1: nowhere); w(t) . cj =
    cosk (ck . cj) + sk rho cos(t - phi), rho and phi the polar form of cj in (u, v), so the
    test at a probe is angular arithmetic, no trigonometry per piece. ``shared``: the pair's
    ``_shared`` (computed here when None)."""
    p, q = dot_of(cj, u), dot_of(cj, v)
    rho = np.hypot(p, q)
    one_minus_d, dot_jk = _shared(ck, cj) if shared is None else shared
    d = 1.0 - one_minus_d
    num = one_minus_d - omc_j + ok * d              # cos a_j - cos a_k d
    den = sk * rho
    base = cosk * dot_jk
    lim = (1.0 - omc_j) - INSIDE_TOL
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = num / den
        r = (lim - base) / den
    phi = np.arctan2(q, p)
    half = np.arccos(np.clip(ratio, -1.0, 1.0))
    half[~((den > 0) & (np.abs(ratio) < 1.0))] = np.nan    # not crossing: t-, t+ NaN
    hw = np.arccos(np.clip(r, -1.0, 1.0))
    hw[r <= -1.0] = 4.0
    hw[r > 1.0] = -1.0
    flat = ~(den > 0)
    if flat.any():
        hw = np.where(flat, np.where(base >= lim, 4.0, -1.0), hw)
    return phi - half, phi + half, phi, hw


def _inside(window, probes, row=None):
    """(N, P) bool: the piece slots of circle k lie in cap j (its ``_pair``), tested at both
    ``probes`` (angles (N, P) each; or (M,) pieces on rows ``row`` (M,)), a third and two
    thirds along the piece: a piece lies wholly inside or wholly outside every other circle,
    except at a point where they touch, and one probe there cannot decide alone (a piece of A
    touching B at its middle, as when A and B touch on the light's axis, is outside B)."""
    if row is None:
        phi, hw = window[2][:, None], window[3][:, None]
    else:
        phi, hw = window[2][row], window[3][row]
    out = None
    for t in probes:
        d = t - phi
        turns = np.rint(d / TWO_PI)     # |t - phi| wrapped to pi, in place (no temporaries)
        turns *= TWO_PI
        d -= turns
        ins = np.abs(d, out=d) <= hw
        out = ins if out is None else np.logical_and(out, ins, out=out)
    return out


def _terms(ck, sk, cosk, u, v, n, z):
    """Circle k's per-row factors of ``_measure`` (N,) each, computed once per circle and
    gathered per piece: n . ck, n . u, n . v and sin^2, cos sin (n given), or -cos b, psi, k
    and the 2 (z.c + cos b) / sqrt(A^2 - B^2) of the 1-form (n None)."""
    if n is not None:
        return sk * sk, dot_of(n, ck), cosk * sk, dot_of(n, u), dot_of(n, v)
    zc = dot_of(z, ck)
    p, q = dot_of(z, u), dot_of(z, v)
    big_a = 1.0 + cosk * zc
    big_b = sk * np.hypot(p, q)
    k = np.sqrt(np.maximum(big_a - big_b, 0.0) / np.maximum(big_a + big_b, 1e-300))
    root = np.sqrt(np.maximum((big_a - big_b) * (big_a + big_b), 1e-300))
    return -cosk, np.arctan2(q, p), k, (zc + cosk) * 2.0 / root


def _measure(t0, t1, terms, weighted):
    """(M,) per piece [t0, t1] (M,): n . (integral of w x dw) / 2 (``weighted``) or the solid
    angle by the 1-form about z; ``terms``: ``_terms`` gathered at the pieces' rows (module
    docstring)."""
    half = 0.5 * (t1 - t0)
    mid = 0.5 * (t0 + t1)
    if weighted:
        ss, nc, cs, nu, nv = terms
        two_sin = 2.0 * np.sin(half)
        return 0.5 * (ss * (t1 - t0) * nc - cs * two_sin * (np.cos(mid) * nu + np.sin(mid) * nv))
    neg_cos, psi, kk, coef = terms
    # cos x0 cos x1 + k^2 sin x0 sin x1, x = (t - psi) / 2, by the product-to-sum identities:
    # ((1 + k^2) cos(half) + (1 - k^2) cos(mid - psi)) / 2 (three sines and cosines, not five)
    k2 = kk * kk
    theta = np.arctan2(kk * np.sin(half),
                       0.5 * ((1.0 + k2) * np.cos(half) + (1.0 - k2) * np.cos(mid - psi)))
    return neg_cos * (t1 - t0) + coef * theta


def union_measure(light, occ, present, n=None, horizon=True):
    """The measure (N,) of L & H & (union of the present ``occ``) (module docstring): the solid
    angle (n None) or n . Phi (unit n (N, 3); the horizon H of n then cuts the region).
    ``light``: (axis (N, 3), sin a, 1 - cos a); ``occ``: (axes (N, K, 3), sin (N, K), 1 - cos
    (N, K)); ``present`` (N, K) bool."""
    lz, ls, lo = light
    oc, osn, oo = occ
    kk = oc.shape[1]
    lz = _cols(lz)                  # every axis as contiguous columns: faster arithmetic
    ncol = None if n is None else _cols(n)
    big = [(lz, ls, lo, np.ones(len(ls), bool))]
    if n is not None and horizon:
        _axis, hs, ho = horizon_cap(n)      # its axis is n itself (ncol)
        big.append((ncol, np.broadcast_to(hs, lo.shape), np.broadcast_to(ho, lo.shape),
                    np.ones(len(ls), bool)))
    circles = big + [(_cols(oc[:, i]),) + tuple(np.ascontiguousarray(a[:, i])
                                                for a in (osn, oo, present))
                     for i in range(kk)]
    same = {}
    for i in range(kk):
        for j in range(i):
            ci, cj = circles[len(big) + i][0], circles[len(big) + j][0]
            diff = (ci[0] - cj[0], ci[1] - cj[1], ci[2] - cj[2])
            same[i, j] = same[j, i] = (
                (0.5 * dot_of(diff, diff) <= 1e-12) & (np.abs(oo[:, i] - oo[:, j]) <= 1e-12))
    same = {key: val for key, val in same.items() if val.any()}   # a ball given twice: rare
    everywhere = [bool(c[3].all()) for c in circles]            # present on every row
    nb = len(big)
    total = np.zeros(len(ls))
    pairs = {}          # (j, k) -> _shared of circles j and k
    for k, (ck, sk, ok, live) in enumerate(circles):
        u, v = _frame(ck)
        cosk = 1.0 - ok
        win = {}
        for j, c in enumerate(circles):
            if j != k:
                key = (min(j, k), max(j, k))
                if key not in pairs:
                    pairs[key] = _shared(ck, c[0])
                win[j] = _pair(ck, cosk, sk, ok, u, v, c[0], c[2], pairs[key])
        t0, t1 = _pieces([(win[j][0], win[j][1], c[3])
                          for j, c in enumerate(circles) if j != k])
        # every piece slot (N, P) at once against L and H (no gathers per piece; an empty
        # slot has t0 == t1), then the slots left, gathered, against the occluders
        keep = (t1 > t0) & (live & (sk > 0))[:, None]
        if not keep.any():
            continue
        probes = ((2 * t0 + t1) / 3, (t0 + 2 * t1) / 3)
        for j in range(nb):                 # inside L and H (but not its own circle)
            if j != k:
                keep &= _inside(win[j], probes)
        row, col = np.nonzero(keep)
        if row.size == 0:
            continue
        probes = tuple(p[row, col] for p in probes)
        keep = np.ones(row.size, bool)
        if k < nb:                          # L or H: inside some occluder
            anyo = np.zeros(keep.shape, bool)
            for i in range(kk):
                ins = _inside(win[nb + i], probes, row)
                anyo |= ins if everywhere[nb + i] else present[row, i] & ins
            keep &= anyo
        else:                               # an occluder: outside every other one
            i = k - nb
            for j in range(kk):
                if j == i:
                    continue
                if j < i and (i, j) in same:
                    keep &= ~same[i, j][row]            # a ball given twice: the first counts
                ins = _inside(win[nb + j], probes, row)
                if j > i and (i, j) in same:
                    ins &= ~same[i, j][row]
                keep &= ~ins if everywhere[nb + j] else ~(present[row, j] & ins)
        if not keep.any():
            continue
        row, col = row[keep], col[keep]                 # the kept pieces only
        terms = [t[row] for t in _terms(ck, sk, cosk, u, v, ncol, lz)]
        part = _measure(t0[row, col], t1[row, col], terms, n is not None)
        total += np.bincount(row, weights=part, minlength=len(total))
    return total


def union_fraction(light, occ, present, n=None, tiny=0.0):
    """Occluded fraction (N,) in [0, 1] of the light by the union of the present occluder caps:
    the solid-angle fraction where n is None or a row of n is zero, else the cosine-weighted
    one (rows whose light is below ``tiny`` radians, sin a < tiny, and wholly above the
    horizon take the solid-angle fraction, as physical does)."""
    lz, ls, lo = light
    out = np.zeros(len(lz))
    if n is None:
        cosine = np.zeros(len(lz), bool)
    else:
        above = light_above(n, lz, ls)
        cosine = (dot(n, n) > 0) & ~((ls < tiny) & above)
    for sel, with_n in ((np.flatnonzero(~cosine), False), (np.flatnonzero(cosine), True)):
        if sel.size == 0:
            continue
        lc = (lz[sel], ls[sel], lo[sel])
        oc = tuple(a[sel] for a in occ)
        if with_n:
            ns = n[sel]
            up = light_above(ns, lc[0], lc[1])
            num = np.zeros(len(sel))
            for rows, cut in ((np.flatnonzero(up), False), (np.flatnonzero(~up), True)):
                if rows.size:
                    num[rows] = union_measure(tuple(a[rows] for a in lc),
                                              tuple(a[rows] for a in oc), present[sel][rows],
                                              ns[rows], horizon=cut)
            den = np.where(up, np.pi * lc[1] ** 2 * dot(ns, lc[0]), 0.0)
            if not np.all(up):
                low = np.flatnonzero(~up)
                den[low] = weighted_area(ns[low], [(lc[0][low], lc[1][low], lc[2][low]),
                                                   horizon_cap(ns[low])])
        else:
            num = union_measure(lc, oc, present[sel])
            den = 2.0 * np.pi * lc[2]
        with np.errstate(divide="ignore", invalid="ignore"):
            out[sel] = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
    return np.clip(np.nan_to_num(out, nan=0.0), 0.0, 1.0)


def is_cut(light, normals) -> bool:
    """Whether balls under ``light`` are combined by the exact union here (not an area light's
    true emitter, which is used with normals)."""
    return not (normals is not None and area.is_emitter(light))


def sphere_union(centers, radii, light, x, members, fvals, normals=None, tiny=0.0):
    """``physical``'s union (M,) at x (M, 3) of the balls ``members`` (M, K) (indices into
    ``centers`` (B, 3) and ``radii`` (B,), -1: no ball) whose own densities there are
    ``fvals`` (M, K): the exact union of those whose density is the plain cap picture
    (module docstring), folded by max with the others' densities. ``normals``: unit or zero
    rows (M, 3), or None."""
    from .physical import light_cap

    fvals = np.where(members >= 0, fvals, 0.0)
    out = fvals.max(axis=1)
    if not is_cut(light, normals) or len(x) == 0:
        return out
    axis, a, omc_a, sx, rs = light_cap(light, x)
    b_idx = np.maximum(members, 0)
    centers = np.asarray(centers, dtype=np.float64)
    # (M, K) per coordinate, contiguous: faster than (M, K, 3) strided arithmetic, the same
    # operations in the same order
    rel = [centers[:, i][b_idx] - x[:, i, None] for i in range(3)]
    r = np.asarray(radii, dtype=np.float64)[b_idx]
    lp = np.sqrt(rel[0] * rel[0] + rel[1] * rel[1] + rel[2] * rel[2])
    ok = (members >= 0) & (lp > r) & (fvals > 0.0) & (fvals < 1.0)
    if sx is not None:
        ls = np.sqrt(dot(sx, sx))[:, None]
        g1 = ((ls + rs) - (lp - r)) / np.maximum(2.0 * (rs + r), 1e-300)
        dd = [sx[:, i, None] - rel[i] for i in range(3)]
        dsp = np.sqrt(dd[0] * dd[0] + dd[1] * dd[1] + dd[2] * dd[2])
        g2 = (r - dsp) / max(rs, 1e-300)
        ok &= (g1 >= 1.0) | (g2 >= 1.0)
    count = ok.sum(axis=1)
    safe = np.where(lp > 0, lp, 1.0)
    kb = np.minimum(r / safe, 1.0)
    occ_axis = np.stack([c / safe for c in rel], axis=-1)
    from .caps import one_minus_cos

    for k in np.unique(count[count >= 2]):         # rows of k balls each: no padding
        rows = np.flatnonzero(count == k)
        slots = np.argsort(~ok[rows], axis=1, kind="stable")[:, :k]   # the k balls first
        pick = (rows[:, None], slots)
        kr = kb[pick]
        occ = (occ_axis[pick], kr, one_minus_cos(kr))
        lc = (axis[rows], np.sin(a[rows]), omc_a[rows])
        u = union_fraction(lc, occ, np.ones((len(rows), int(k)), bool),
                           None if normals is None else normals[rows], tiny)
        out[rows] = np.maximum(u, out[rows])
    return out
