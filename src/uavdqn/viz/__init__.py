"""Pictures for people: top-down maps (and, later, videos and a 3D viewer)."""

from uavdqn.fileio import save_figure
from uavdqn.viz.topdown import plot_city

__all__ = ["plot_city", "save_figure"]
