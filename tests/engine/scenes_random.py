"""Random scene descriptions and receiver points for the engine's tests (deterministic by seed)."""

import numpy as np

LIGHT_MAKERS = {
    "sphere": lambda rng: {"type": "sphere", "position": _above(rng, 6, 12),
                           "radius": float(rng.choice([0.0, rng.uniform(0.05, 2.0)]))},
    "sun": lambda rng: {"type": "sun", "direction": [*rng.uniform(-0.6, 0.6, 2), -1.0],
                        "angle": float(rng.choice([0.0, rng.uniform(0.01, 0.6)]))},
    "spot": lambda rng: {"type": "spot", "position": _above(rng, 6, 12),
                         "radius": float(rng.uniform(0.0, 1.0)),
                         "direction": [*rng.uniform(-0.5, 0.5, 2), -1.0],
                         "spot_size": float(rng.uniform(0.3, 2.5))},
    "area": lambda rng: {"type": "area", "position": _above(rng, 6, 12),
                         "direction": [*rng.uniform(-0.3, 0.3, 2), -1.0],
                         "shape": str(rng.choice(["SQUARE", "RECTANGLE", "DISK", "ELLIPSE"])),
                         "size": float(rng.uniform(0.1, 2.0)),
                         "size_y": float(rng.uniform(0.1, 2.0))},
}


def _above(rng, lo, hi):
    return [float(rng.uniform(-3, 3)), float(rng.uniform(-3, 3)), float(rng.uniform(lo, hi))]


def _prim(rng, kind):
    def point():
        return [float(rng.uniform(-4, 4)), float(rng.uniform(-4, 4)), float(rng.uniform(0.3, 5))]

    def radius():
        return float(rng.uniform(0.05, 1.0))

    table = {
        "sphere": lambda: {"center": point(), "radius": radius()},
        "segment": lambda: {"p": point(), "q": point(), "radius_p": radius(),
                            "radius_q": radius()},
        "triangle": lambda: {"vertices": [point(), point(), point()],
                             "radii": [radius(), radius(), radius()]},
    }
    return {"type": kind, **table[kind]()}


def random_scene(seed: int, max_prims: int = 6) -> dict:
    """A valid scene: 1-3 lights of any type, 1-max_prims primitives, random groups/combine."""
    rng = np.random.default_rng(seed)
    lights = []
    for i in range(int(rng.integers(1, 4))):
        light = LIGHT_MAKERS[str(rng.choice(sorted(LIGHT_MAKERS)))](rng)
        light["name"] = f"L{i}"
        if rng.random() < 0.1:
            light["energy"] = 0.0
        lights.append(light)
    groups = {"g_sum": {"blend": "sum"}, "g_smooth": {"blend": "smooth"},
              "g_union": {"blend": "union"}}
    prims = []
    for _ in range(int(rng.integers(1, max_prims + 1))):
        prim = _prim(rng, str(rng.choice(["sphere", "segment", "triangle"])))
        group = rng.choice([None, None, "g_sum", "g_smooth", "g_union"])
        if group is not None:
            prim["group"] = str(group)
        prims.append(prim)
    return {"format": "softshadow-scene", "version": 1, "lights": lights, "primitives": prims,
            "groups": groups, "combine": str(rng.choice(["max", "multiply"]))}


def floor_image(height: int = 24, width: int = 32, half: float = 8.0, nan_rows: int = 3,
                seed: int = 0) -> np.ndarray:
    """(height, width, 3) positions of the floor z = 0 over [-half, half]^2, a few NaN pixels."""
    ys, xs = np.meshgrid(np.linspace(-half, half, height), np.linspace(-half, half, width),
                         indexing="ij")
    pts = np.stack([xs, ys, np.zeros_like(xs)], axis=-1)
    rng = np.random.default_rng(seed)
    for _ in range(nan_rows):
        pts[rng.integers(height), rng.integers(width)] = np.nan
    return pts


def scattered_points(n: int = 400, seed: int = 0) -> np.ndarray:
    """(n, 3) random positions in the scene's box (some inside primitives), one inf row."""
    rng = np.random.default_rng(seed)
    pts = rng.uniform([-8, -8, -1], [8, 8, 6], size=(n, 3))
    pts[0] = [np.inf, 0, 0]
    return pts


def random_normals(shape, seed: int = 0) -> np.ndarray:
    """Receiver normals of ``shape`` (..., 3): mostly the floor's +z tilted at random, some
    facing away (-z), some unusable (zero, NaN, inf) and some not of unit length."""
    rng = np.random.default_rng(seed + 7919)
    n = rng.normal(size=shape) * 0.6
    n[..., 2] += 1.0
    flat = n.reshape(-1, 3)
    pick = rng.choice(len(flat), size=min(len(flat), 12), replace=False)
    kinds = ([0.0, 0.0, 0.0], [np.nan, 0.0, 1.0], [0.0, np.inf, 1.0], [0.0, 0.0, -1.0],
             [0.0, 0.0, 1e-200], [1e30, 0.0, 1e30])
    for i, row in enumerate(pick):
        flat[row] = kinds[i % len(kinds)]
    flat *= rng.uniform(0.5, 3.0, size=(len(flat), 1))
    return flat.reshape(shape)


def rays_from_tile(rng, tile, rho, bound, n, far):
    """(x, y) (n, 3) each: points x uniform in the ball (``tile``, ``rho``) and, per point, a
    point y of the light of ``bound`` (planner.LightBound): uniform in its ball, or for a sun
    ``far`` units from x along a direction within its half-angle (the way to the sun where a
    random one falls outside). The segments x -> y are shadow rays."""
    off = rng.normal(size=(n, 3))
    off *= rho * rng.uniform(0, 1, (n, 1)) ** (1 / 3) / np.linalg.norm(off, axis=1,
                                                                       keepdims=True)
    x = tile + off
    if bound.kind == "sun":
        dirs = rng.normal(size=(n, 3))
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        dirs[dirs @ bound.to_light < np.cos(bound.half_angle)] = bound.to_light
        return x, x + far * dirs
    y = rng.normal(size=(n, 3))
    y *= bound.radius * rng.uniform(0, 1, (n, 1)) ** (1 / 3) / np.linalg.norm(
        y, axis=1, keepdims=True)
    return x, y + bound.position
