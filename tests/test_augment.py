"""Random-shift augmentation against a pad-and-crop reference (its use in a learning step is
in test_dqn.py)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from uavdqn.dqn.augment import random_shift


def _reference_crops(stack: np.ndarray, pad: int) -> dict[tuple[int, int], np.ndarray]:
    """Every shift of one stack (C, H, W): edge padding by ``pad``, then a crop back to size."""
    _, h, w = stack.shape
    padded = np.pad(stack, ((0, 0), (pad, pad), (pad, pad)), mode="edge")
    return {(dy, dx): padded[:, pad + dy:pad + dy + h, pad + dx:pad + dx + w]
            for dy in range(-pad, pad + 1) for dx in range(-pad, pad + 1)}


def test_each_stack_is_one_pad_and_crop_of_itself_with_all_frames_moved_together():
    torch.manual_seed(0)
    stacks = torch.randint(0, 256, (300, 4, 11, 13), dtype=torch.uint8)
    out = random_shift(stacks, 2)
    assert out.shape == stacks.shape and out.dtype == torch.uint8
    seen = set()
    for before, after in zip(stacks.numpy(), out.numpy(), strict=True):
        matches = [s for s, crop in _reference_crops(before, 2).items()
                   if np.array_equal(crop, after)]
        assert len(matches) == 1  # random frames: exactly one shift explains the output
        seen.add(matches[0])
    assert len(seen) == 25  # 300 draws cover every shift in [-2, 2] x [-2, 2]


def test_no_shift_is_the_identity_and_the_draw_follows_torch_seed():
    stacks = torch.randint(0, 256, (8, 4, 42, 42), dtype=torch.uint8)
    assert random_shift(stacks, 0) is stacks
    torch.manual_seed(5)
    first = random_shift(stacks, 3)
    torch.manual_seed(5)
    assert torch.equal(first, random_shift(stacks, 3))
    with pytest.raises(ValueError, match="shift"):
        random_shift(stacks, -1)

