"""Simple polygons: the footprints of buildings that are not axis-aligned boxes.

A footprint is a list of (x, y) points in metres, a simple polygon (its edges meet only at
shared corners), convex or concave, in either orientation. :func:`check_footprint` validates
one and returns it counter-clockwise without a repeated closing point; :func:`triangulate`
cuts it into triangles (ear clipping), each of which the kernels treat as a triangular prism
(:data:`uavdqn.world.geometry.PRISM`). A union of prisms over a triangulation is exactly the
polygon's prism, so distances and ray hits over the triangles are exact for the building.

Plain Python and NumPy: this runs once per city, when it is loaded, never in a kernel.
"""

from __future__ import annotations

from collections.abc import Sequence

Point = tuple[float, float]

#: A footprint with less area than this (m^2) is degenerate.
MIN_AREA = 1e-4


def signed_area(points: Sequence[Point]) -> float:
    """Shoelace area: positive when the points run counter-clockwise."""
    s = 0.0
    n = len(points)
    for i in range(n):
        x0, y0 = points[i]
        x1, y1 = points[(i + 1) % n]
        s += x0 * y1 - x1 * y0
    return 0.5 * s


def _cross(o: Point, a: Point, b: Point) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _on_segment(p: Point, a: Point, b: Point) -> bool:
    return (min(a[0], b[0]) <= p[0] <= max(a[0], b[0])
            and min(a[1], b[1]) <= p[1] <= max(a[1], b[1]))


def segments_intersect(a: Point, b: Point, c: Point, d: Point) -> bool:
    """Whether the closed segments ab and cd share a point (touching counts)."""
    d1, d2 = _cross(c, d, a), _cross(c, d, b)
    d3, d4 = _cross(a, b, c), _cross(a, b, d)
    if ((d1 > 0) != (d2 > 0)) and d1 != 0 and d2 != 0 \
            and ((d3 > 0) != (d4 > 0)) and d3 != 0 and d4 != 0:
        return True
    return ((d1 == 0 and _on_segment(a, c, d)) or (d2 == 0 and _on_segment(b, c, d))
            or (d3 == 0 and _on_segment(c, a, b)) or (d4 == 0 and _on_segment(d, a, b)))


def check_footprint(points: Sequence[Point]) -> list[Point]:
    """Validate a footprint and return it counter-clockwise, without a closing duplicate.

    Raises:
        ValueError: fewer than 3 distinct points, a repeated consecutive point, an area under
            :data:`MIN_AREA`, or edges that cross or touch away from their shared corner (a
            self-intersecting polygon). The message says which and how to fix it.
    """
    pts = [(float(x), float(y)) for x, y in points]
    if len(pts) > 1 and pts[0] == pts[-1]:
        pts = pts[:-1]  # a closed ring, as GeoJSON and OSM write it
    if len(pts) < 3:
        raise ValueError(f"needs at least 3 distinct points, got {len(pts)}")
    n = len(pts)
    for i in range(n):
        if pts[i] == pts[(i + 1) % n]:
            raise ValueError(f"point {i} repeats point {(i + 1) % n}; remove one of them")
    for i in range(n):
        a, b = pts[i], pts[(i + 1) % n]
        for j in range(i + 1, n):
            if j == i or (j + 1) % n == i or j == (i + 1) % n:
                continue  # adjacent edges share a corner
            if segments_intersect(a, b, pts[j], pts[(j + 1) % n]):
                raise ValueError(f"is self-intersecting (edge {i}-{(i + 1) % n} meets edge "
                                 f"{j}-{(j + 1) % n}); give a simple polygon")
    area = signed_area(pts)
    if abs(area) < MIN_AREA:
        raise ValueError(f"is degenerate (area {abs(area):.3g} m^2: its points are on one "
                         "line); give it an area")
    for i in range(n):
        a, b = pts[i], pts[(i + 1) % n]
        # adjacent edges folding back onto each other overlap along a stretch
        c = pts[(i + 2) % n]
        back = (c[0] - b[0]) * (a[0] - b[0]) + (c[1] - b[1]) * (a[1] - b[1]) > 0
        if _cross(a, b, c) == 0 and back:
            raise ValueError(f"is self-intersecting (edges {i}-{(i + 1) % n} and "
                             f"{(i + 1) % n}-{(i + 2) % n} fold back onto each other); "
                             "give a simple polygon")
    return pts if area > 0 else [pts[0], *pts[:0:-1]]


def _inside_triangle(p: Point, a: Point, b: Point, c: Point) -> bool:
    return _cross(a, b, p) >= 0 and _cross(b, c, p) >= 0 and _cross(c, a, p) >= 0


def triangulate(points: Sequence[Point]) -> list[tuple[Point, Point, Point]]:
    """Cut a counter-clockwise simple polygon (as :func:`check_footprint` returns it) into
    ``len(points) - 2`` counter-clockwise triangles, by ear clipping (O(n^2) to O(n^3), fine
    for building footprints of a few hundred corners).

    Collinear corners are dropped first: they add no area, only zero-area ears.
    """
    pts = list(points)
    changed = True
    while changed and len(pts) > 3:
        changed = False
        for i in range(len(pts)):
            if _cross(pts[i - 1], pts[i], pts[(i + 1) % len(pts)]) == 0:
                del pts[i]
                changed = True
                break
    idx = list(range(len(pts)))
    out: list[tuple[Point, Point, Point]] = []
    guard = 0
    while len(idx) > 3:
        guard += 1
        if guard > 4 * len(points) ** 2 + 16:
            raise ValueError("could not be triangulated (is it simple and counter-clockwise?)")
        m = len(idx)
        for k in range(m):
            a, b, c = pts[idx[k - 1]], pts[idx[k]], pts[idx[(k + 1) % m]]
            if _cross(a, b, c) <= 0:
                continue  # reflex or straight corner: not an ear
            if any(_inside_triangle(pts[j], a, b, c) for j in idx
                   if j not in (idx[k - 1], idx[k], idx[(k + 1) % m])):
                continue
            out.append((a, b, c))
            del idx[k]
            break
    out.append((pts[idx[0]], pts[idx[1]], pts[idx[2]]))
    return out


def point_in_polygon(p: Point, points: Sequence[Point]) -> bool:
    """Even-odd rule: whether ``p`` lies inside the polygon (boundary points may go either
    way)."""
    x, y = p
    inside = False
    n = len(points)
    for i in range(n):
        x0, y0 = points[i]
        x1, y1 = points[(i + 1) % n]
        if (y0 > y) != (y1 > y):
            xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
            if xc > x:
                inside = not inside
    return inside


def bounding_box(points: Sequence[Point]) -> tuple[float, float, float, float]:
    """(xmin, ymin, xmax, ymax) of the points."""
    xs = [p[0] for p in points]
    ys = [p[1] for p in points]
    return min(xs), min(ys), max(xs), max(ys)

