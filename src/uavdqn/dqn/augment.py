"""Random-shift augmentation of sampled frame stacks (DrQ; Kostrikov, Yarats and Fergus, 2020).

Each stack of a replay batch is moved by a random whole number of pixels, up to ``pad`` in
each direction, with the edge pixels repeated into the uncovered border (the same as padding by
replication and cropping back to size). All frames of one stack move together, so the motion
between them is kept. The learner shifts the states and the next states of a batch
independently: the Q-network is fitted on slightly different views of each state, which makes
it less sensitive to the small changes of pose it meets in greedy flights. On a 42-pixel frame
with a 120-degree camera one pixel is about 3 degrees of yaw.

The shifts are drawn from torch's global generator, which checkpoints save and ``--resume``
restores.
"""

from __future__ import annotations

import torch


def random_shift(stacks: torch.Tensor, pad: int) -> torch.Tensor:
    """Shift each stack (B, C, H, W) by up to ``pad`` pixels in x and y, repeating edges.

    ``pad = 0`` returns ``stacks`` itself. The result has the input's shape and dtype.
    """
    if pad < 0:
        raise ValueError(f"the shift must be >= 0 pixels, got {pad}")
    if pad == 0:
        return stacks
    b, _, h, w = stacks.shape
    shift = torch.randint(-pad, pad + 1, (b, 2), device=stacks.device)
    rows = (torch.arange(h, device=stacks.device) + shift[:, :1]).clamp_(0, h - 1)  # (B, H)
    cols = (torch.arange(w, device=stacks.device) + shift[:, 1:]).clamp_(0, w - 1)  # (B, W)
    batch = torch.arange(b, device=stacks.device)[:, None, None]
    # advanced indices around the channel slice put their dimensions first: (B, H, W, C)
    return stacks[batch, :, rows[:, :, None], cols[:, None, :]].permute(0, 3, 1, 2)
