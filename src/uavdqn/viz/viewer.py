"""An interactive 3D view of a city and flights, as one self-contained HTML page.

Plotly draws it: every building is part of one ``Mesh3d`` coloured by height, trunks and crowns
are two more meshes (low-poly cylinders, spheres and cones), and the start, destination, the
planner's path and recorded flights (coloured by outcome, with hover text per step) are
``Scatter3d`` traces. Merging all solids into a handful of meshes keeps large cities smooth to
turn. plotly.js is embedded in the page, so it opens without a network.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from uavdqn.fileio import atomic_write_text
from uavdqn.sim.actions import ACTION_NAMES
from uavdqn.viz.topdown import OUTCOME_COLOURS
from uavdqn.world.city import Building, City
from uavdqn.world.polygon import triangulate


class _Mesh:
    """Accumulates triangles of many solids into one vertex/face list."""

    def __init__(self) -> None:
        self.verts: list[np.ndarray] = []
        self.faces: list[np.ndarray] = []
        self.values: list[np.ndarray] = []
        self.count = 0

    def add(self, verts: np.ndarray, faces: np.ndarray, value: float = 0.0) -> None:
        self.verts.append(verts)
        self.faces.append(faces + self.count)
        self.values.append(np.full(len(verts), value))
        self.count += len(verts)

    def arrays(self):
        v = np.concatenate(self.verts) if self.verts else np.zeros((0, 3))
        f = np.concatenate(self.faces) if self.faces else np.zeros((0, 3), int)
        c = np.concatenate(self.values) if self.values else np.zeros(0)
        return v, f, c


def building_mesh(b: Building) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of a building: walls round its footprint (a box's four corners
    or a polygon's) and a roof over the footprint's triangulation."""
    ring = list(b.corners)
    n = len(ring)
    verts = np.array([[x, y, 0.0] for x, y in ring] + [[x, y, b.height] for x, y in ring])
    faces = []
    for k in range(n):
        a, c = k, (k + 1) % n
        faces += [[a, c, c + n], [a, c + n, a + n]]
    index = {p: k for k, p in enumerate(ring)}
    faces += [[index[p] + n for p in tri] for tri in triangulate(ring)]
    return verts, np.array(faces)


def _revolution(cx, cy, profile, sides=10) -> tuple[np.ndarray, np.ndarray]:
    """A surface of revolution around the vertical axis through (cx, cy): profile is a list of
    (radius, z) rings from bottom to top."""
    ang = np.linspace(0, 2 * math.pi, sides, endpoint=False)
    verts = [[cx + r * math.cos(a), cy + r * math.sin(a), z] for r, z in profile for a in ang]
    faces = []
    for ring in range(len(profile) - 1):
        for k in range(sides):
            a, b = ring * sides + k, ring * sides + (k + 1) % sides
            c, d = a + sides, b + sides
            faces += [[a, b, d], [a, d, c]]
    return np.array(verts), np.array(faces)


def city_figure(city: City, path: np.ndarray | None = None,
                flights: Sequence[dict] = (), title: str | None = None):
    """A plotly figure of ``city`` with an optional planner path and flights.

    Args:
        path: (M, 3) planner waypoints.
        flights: dicts with ``positions`` (list of [x, y, z]), ``outcome`` and optionally
            ``actions`` and ``rewards`` (for the hover text).
    """
    import plotly.graph_objects as go

    sx, sy, _ = city.size
    traces = [go.Mesh3d(x=[0, sx, sx, 0], y=[0, 0, sy, sy], z=[0, 0, 0, 0], i=[0, 0],
                        j=[1, 2], k=[2, 3], color="#9aa39a", opacity=1.0, name="ground",
                        hoverinfo="skip")]
    blocks = _Mesh()
    for b in city.buildings:
        blocks.add(*building_mesh(b), b.height)
    v, f, c = blocks.arrays()
    if len(f):
        traces.append(go.Mesh3d(
            x=v[:, 0], y=v[:, 1], z=v[:, 2], i=f[:, 0], j=f[:, 1], k=f[:, 2], intensity=c,
            colorscale="Magma", reversescale=True, cmin=0, cmax=max(1.0, c.max()),
            colorbar={"title": {"text": "height (m)"}, "len": 0.6}, flatshading=True,
            name="buildings", hovertemplate="building %{z:.0f} m<extra></extra>",
            lighting={"ambient": 0.55, "diffuse": 0.8}))
    trunks, crowns = _Mesh(), _Mesh()
    for t in city.trees:
        x, y = t.position
        trunks.add(*_revolution(x, y, [(t.trunk_radius, 0.0), (t.trunk_radius, t.trunk_height)],
                                6))
        cr = t.crown
        if cr.shape == "sphere":
            rings = [(cr.radius * math.cos(a), cr.center_z + cr.radius * math.sin(a))
                     for a in np.linspace(-math.pi / 2, math.pi / 2, 6)]
        else:
            rings = [(0.0, cr.base_z), (cr.radius, cr.base_z), (0.0, cr.top_z)]
        crowns.add(*_revolution(x, y, rings, 8))
    for mesh, colour, name in ((trunks, "#6d4c2f", "trunks"), (crowns, "#2e7d32", "crowns")):
        v, f, _ = mesh.arrays()
        if len(f):
            traces.append(go.Mesh3d(x=v[:, 0], y=v[:, 1], z=v[:, 2], i=f[:, 0], j=f[:, 1],
                                    k=f[:, 2], color=colour, flatshading=True, name=name,
                                    hoverinfo="skip"))
    s, d = city.start, city.destination
    traces.append(go.Scatter3d(x=[s.position[0]], y=[s.position[1]], z=[s.position[2]],
                               mode="markers", marker={"size": 6, "color": "#2166ac"},
                               name="start"))
    traces.append(go.Scatter3d(x=[d.position[0]], y=[d.position[1]], z=[d.position[2]],
                               mode="markers", marker={"size": 9, "color": "#ffd600",
                                                       "symbol": "diamond"},
                               name=f"destination (r = {d.radius:g} m)"))
    if path is not None and len(path):
        traces.append(go.Scatter3d(x=path[:, 0], y=path[:, 1], z=path[:, 2], mode="lines",
                                   line={"color": "#1f78b4", "width": 5, "dash": "dash"},
                                   name="planner path"))
    for n, fl in enumerate(flights):
        p = np.asarray(fl["positions"], dtype=float)
        acts = list(fl.get("actions", []))
        rews = list(fl.get("rewards", []))
        text = [f"step {k}" + (f", {ACTION_NAMES[acts[k - 1]]}, reward {rews[k - 1]:+.0f}"
                               if 0 < k <= len(acts) and k <= len(rews) else "")
                for k in range(len(p))]
        outcome = fl.get("outcome")
        traces.append(go.Scatter3d(
            x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="lines", text=text,
            hovertemplate="%{text}<br>(%{x:.1f}, %{y:.1f}, %{z:.1f})<extra></extra>",
            line={"color": OUTCOME_COLOURS.get(outcome, "#4575b4"), "width": 4},
            name=f"flight {n + 1}: {outcome}"))
    fig = go.Figure(traces)
    fig.update_layout(
        title=title or f"{city.name}: {len(city.buildings)} buildings, {len(city.trees)} trees",
        scene={"aspectmode": "data", "xaxis_title": "x (m)", "yaxis_title": "y (m)",
               "zaxis_title": "z (m)", "camera": {"eye": {"x": -1.2, "y": -1.4, "z": 0.9}}},
        margin={"l": 0, "r": 0, "t": 40, "b": 0}, legend={"x": 0, "y": 1})
    return fig


def write_viewer(fig, out: str | Path) -> Path:
    """Save a figure as a self-contained HTML page (plotly.js embedded), atomically."""
    out = Path(out)
    atomic_write_text(out, fig.to_html(include_plotlyjs=True, full_html=True))
    return out
