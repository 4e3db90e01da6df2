"""Top-down map of a city: buildings shaded by height, trees, start, destination, paths."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from uavdqn.world.city import City

#: Colours of flight outcomes in pictures.
OUTCOME_COLOURS = {"destination": "#1a9850", "collision": "#d73027", "timeout": "#fc8d59",
                   None: "#4575b4"}


def plot_city(city: City, path: np.ndarray | None = None,
              trajectories: Sequence[tuple[np.ndarray, str | None]] = (), ax=None,
              title: str | None = None):
    """Draw ``city`` from above on a matplotlib axis (a new figure when ``ax`` is None).

    Args:
        path: (M, 3) planner waypoints, drawn dashed.
        trajectories: (positions (T, 3), outcome) pairs, coloured by outcome.

    Returns:
        The matplotlib figure.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle, Polygon, Rectangle

    if ax is None:
        fig, ax = plt.subplots(figsize=(7.2, 6.4), dpi=110)
    else:
        fig = ax.figure
    sx, sy, sz = city.size
    ax.add_patch(Rectangle((0, 0), sx, sy, facecolor="#e9e9e4", edgecolor="#555555", lw=1.2))
    norm = matplotlib.colors.Normalize(vmin=0, vmax=max([b.height for b in city.buildings] + [1]))
    cmap = plt.get_cmap("magma_r")
    rects = [Polygon(b.corners, closed=True) for b in city.buildings]
    coll = PatchCollection(rects, cmap=cmap, norm=norm, edgecolor="#333333", linewidth=0.4)
    coll.set_array(np.array([b.height for b in city.buildings]))
    ax.add_collection(coll)
    cb = fig.colorbar(coll, ax=ax, fraction=0.046, pad=0.02)
    cb.set_label("building height (m)")
    crowns = [Circle(t.position, t.crown.radius) for t in city.trees]
    ax.add_collection(PatchCollection(
        crowns, facecolor=["#2e7d32" if t.crown.shape == "cone" else "#66bb6a" for t in city.trees],
        edgecolor="#1b5e20", linewidth=0.3, alpha=0.85))
    if path is not None and len(path):
        ax.plot(path[:, 0], path[:, 1], "--", color="#1f78b4", lw=1.6, label="planner path")
    for positions, outcome in trajectories:
        ax.plot(positions[:, 0], positions[:, 1], "-", lw=1.3,
                color=OUTCOME_COLOURS.get(outcome, "#4575b4"),
                label=f"flight ({outcome})" if outcome else "flight")
    s, d = city.start, city.destination
    ax.plot(*s.position[:2], marker="o", ms=9, color="#2166ac", mec="white", label="start",
            ls="none")
    ax.add_patch(Circle(d.position[:2], d.radius, facecolor="#ffd600", edgecolor="#b8860b", lw=1))
    ax.plot(*d.position[:2], marker="*", ms=14, color="#ffd600", mec="#8a6d00",
            label="destination", ls="none")
    ax.set_xlim(-2, sx + 2)
    ax.set_ylim(-2, sy + 2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"{city.name}: {len(city.buildings)} buildings, {len(city.trees)} trees,"
                 f" ceiling {sz:g} m", fontsize=10)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.85)
    return fig
