"""Contenders as curves of error against time, and the time each needs to reach an error.

``rows`` are compare.json rows: ``method`` ("cycles", "eevee" or "bake"), ``seconds`` (wall
clock) and the error named by ``key`` (shadow density, or relative image RMSE). A Cycles row is
a point of the curve "Cycles" (by spp), an EEVEE row of EEVEE's (by TAA samples); a bake row
is a point of the curve named by its ``curve`` field (model, aa and the lights' form; one point
per render sample count), or of its ``setting`` when it has none (a run without a sweep).
Between two measured points a curve is interpolated log-log (a power law in time), as the
equal-error tables do.
"""

from __future__ import annotations

import math

#: the image errors (relative image RMSE) whose time-to-reach report.md lists per curve
IMAGE_TARGETS = (0.02, 0.01, 0.005)
CYCLES = "Cycles"


def _pos(v, floor: float = 1e-6) -> float:
    v = float(v) if v is not None and math.isfinite(float(v)) else floor
    return max(v, floor)


def eevee_label(rows) -> str:
    """The curve name (and plot legend) of EEVEE rows: 'EEVEE (TAA)', with their device when it
    is not a GPU (e.g. 'EEVEE (TAA, CPU-emulated)')."""
    devices = sorted({r.get("device") for r in rows if r.get("device") not in (None, "GPU")})
    return "EEVEE (TAA" + "".join(f", {d}" for d in devices) + ")"


def curve_name(row: dict) -> str:
    """The curve ``row`` is a point of: "Cycles", EEVEE's (``eevee_label``), or the bake row's
    ``curve`` (else setting)."""
    if row["method"] == "cycles":
        return CYCLES
    if row["method"] == "eevee":
        return eevee_label([row])
    return row.get("curve") or row["setting"]


def is_eevee(name: str) -> bool:
    """Is ``name`` (a ``curve_name``) EEVEE's curve?"""
    return name.startswith("EEVEE (")


def _order(row: dict):
    """A curve's points go by their sample count (Cycles' spp, a bake's render samples), then
    by seconds: on a loaded machine a point with more samples can come out faster."""
    n = {"cycles": row.get("spp"), "eevee": row.get("taa")}.get(row["method"],
                                                               row.get("render_samples"))
    return (0 if n is None else int(n), float(row["seconds"]))


def curves(rows) -> dict[str, list[dict]]:
    """``{curve name: its rows by increasing sample count (then seconds)}`` in the order the
    curves first appear (Cycles first when present)."""
    out: dict[str, list[dict]] = {}
    for r in rows:
        out.setdefault(curve_name(r), []).append(r)
    return {name: sorted(pts, key=_order) for name, pts in out.items()}


def time_to_error(points, target: float, key: str) -> dict:
    """When a curve (``points``: rows in its order, ``curves``) first reaches ``key`` <=
    ``target``.

    Returns ``{"seconds": s or None, "how": ...}``: "measured" (a point at exactly the target),
    "interpolated" (log-log between the last point above the target and the first at or below
    it), "at its first point" (its first point, the fewest samples, is already at or below
    the target: the seconds are that point's, an upper bound) or "not reached" (seconds None)."""
    target = float(target)
    prev = None
    for r in points:
        err = _pos(r[key])
        if err <= target:
            if prev is None:
                return {"seconds": float(r["seconds"]), "how": "at its first point"}
            ea, eb = _pos(prev[key]), err
            if eb == target:
                return {"seconds": float(r["seconds"]), "how": "measured"}
            t = (math.log(target) - math.log(ea)) / (math.log(eb) - math.log(ea))
            sa, sb = _pos(prev["seconds"]), _pos(r["seconds"])
            return {"seconds": math.exp(math.log(sa) + t * (math.log(sb) - math.log(sa))),
                    "how": "interpolated"}
        prev = r
    return {"seconds": None, "how": "not reached"}


def times_to_error(rows, targets=IMAGE_TARGETS, key: str = "image_rmse") -> list[dict]:
    """Per curve: ``{"curve", "points", "best" (lowest error), "times": {target: time_to_error}}``
    with, per target, ``"cycles_ratio"``: Cycles' seconds over the curve's (None where either
    has no time)."""
    by_curve = curves(rows)
    cycles = by_curve.get(CYCLES, [])
    cyc = {float(x): time_to_error(cycles, x, key) for x in targets}
    out = []
    for name, pts in by_curve.items():
        times = {}
        for x in targets:
            t = time_to_error(pts, x, key)
            c = cyc[float(x)]["seconds"]
            t["cycles_ratio"] = (c / t["seconds"] if c is not None and t["seconds"]
                                 else None)
            times[float(x)] = t
        out.append({"curve": name, "points": len(pts),
                    "best": min(_pos(r[key]) for r in pts), "times": times})
    return out


def time_lines(entries, targets=IMAGE_TARGETS, what: str = "image RMSE") -> list[str]:
    """One printable line per curve: the time to reach each target (``times_to_error``)."""
    lines = []
    for e in entries:
        parts = []
        for x in targets:
            t = e["times"][float(x)]
            if t["seconds"] is None:
                parts.append(f"{what} {x:g}: not reached")
                continue
            mark = "<= " if t["how"] == "at its first point" else ""
            ratio = ("" if e["curve"] == CYCLES or t["cycles_ratio"] is None
                     else f" (Cycles / this {t['cycles_ratio']:.2f}x)")
            parts.append(f"{what} {x:g}: {mark}{t['seconds']:.3g} s{ratio}")
        lines.append(f"time to {what}: {e['curve']}: " + "; ".join(parts)
                     + f"; best {e['best']:.4f}")
    return lines


def time_table(entries, targets=IMAGE_TARGETS, what: str = "image RMSE") -> list[str]:
    """Markdown lines (ending with a blank) of the time-to-error table: one row per curve, one
    column per target ("s (Cycles / curve)", "<= s" at its first point, "not reached")."""
    head = ["curve", "points", f"best {what}"] + [f"s to {what} {x:g}" for x in targets]
    lines = ["| " + " | ".join(head) + " |", "| " + " | ".join("---" for _ in head) + " |"]
    for e in entries:
        cells = [e["curve"], str(e["points"]), f"{e['best']:.4f}"]
        for x in targets:
            t = e["times"][float(x)]
            if t["seconds"] is None:
                cells.append("not reached")
                continue
            mark = "<= " if t["how"] == "at its first point" else ""
            ratio = ("" if e["curve"] == CYCLES or t["cycles_ratio"] is None
                     else f" ({t['cycles_ratio']:.2f}x)")
            cells.append(f"{mark}{t['seconds']:.3g}{ratio}")
        lines.append("| " + " | ".join(cells) + " |")
    return lines + [""]
