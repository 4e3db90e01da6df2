"""Pictures for people: scale the agent's small frame up and put it beside the chase view."""

from __future__ import annotations

import numpy as np


def to_rgb(frame: np.ndarray) -> np.ndarray:
    """An (H, W, 1) gray, (H, W, 3) RGB or float depth frame as (H, W, 3) uint8."""
    if frame.dtype != np.uint8:
        d = frame[..., 0].astype(np.float64)
        far = max(float(d.max()), 1e-6)
        g = (255 * (1.0 - np.clip(d / far, 0, 1))).astype(np.uint8)
        return np.repeat(g[..., None], 3, axis=2)
    if frame.shape[-1] == 1:
        return np.repeat(frame, 3, axis=2)
    return frame


def scale_nearest(frame: np.ndarray, height: int) -> np.ndarray:
    """Nearest-neighbour scale of an (H, W, C) frame to ``height`` rows (aspect kept)."""
    h, w = frame.shape[:2]
    width = max(1, round(w * height / h))
    rows = (np.arange(height) * h // height).clip(0, h - 1)
    cols = (np.arange(width) * w // width).clip(0, w - 1)
    return frame[rows][:, cols]


def side_by_side(agent_view: np.ndarray, chase_view: np.ndarray, gap: int = 4) -> np.ndarray:
    """The chase view (H, W, 3) with the agent's own view scaled to height H on its left."""
    h = chase_view.shape[0]
    left = scale_nearest(to_rgb(agent_view), h)
    spacer = np.full((h, gap, 3), 255, dtype=np.uint8)
    return np.concatenate([left, spacer, to_rgb(chase_view)], axis=1)
