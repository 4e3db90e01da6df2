"""Q-networks: the Nature-DQN convolutional network, a dueling head, and an image + goal net."""

from __future__ import annotations

import torch
from torch import nn

#: Scale applied to the goal vector (distance m, sin, cos, height difference m) before the MLP;
#: entries beyond these four (the env's ``action_memory`` one-hot codes) pass unscaled.
GOAL_SCALE = (0.01, 1.0, 1.0, 0.05)


#: The trunk's convolutions as (out channels, kernel, stride), first to last (Mnih et al. 2015).
TRUNK = ((32, 8, 4), (64, 4, 2), (64, 3, 1))


def read_extent(size: int) -> int:
    """How many leading pixels of a frame side of ``size`` the unpadded trunk reads.

    The convolutions have no padding, so pixels past the last full stride of each layer are
    never read: of 42 only the first 36 are, while 36, 44, 52, ..., 84 are read whole. 0 when
    the frame is too small to convolve.
    """
    n = size
    for _, kernel, stride in TRUNK:
        n = (n - kernel) // stride + 1
        if n < 1:
            return 0
    for _, kernel, stride in reversed(TRUNK):
        n = (n - 1) * stride + kernel
    return n


def whole_padding(frame: tuple[int, int]) -> tuple[int, int, int, int]:
    """Zero padding (left, right, top, bottom) that makes the trunk read every pixel of (H, W)
    frames: each side grows to the next size the trunk reads whole, split evenly (the odd pixel
    right or below). (0, 0, 0, 0) for sizes it already reads whole, such as 84."""
    pads = []
    for size in (frame[1], frame[0]):
        whole = next(s for s in range(max(size, 36), 8 * size + 36) if read_extent(s) == s)
        extra = whole - size
        pads += [extra // 2, extra - extra // 2]
    return (pads[0], pads[1], pads[2], pads[3])


def bf16_is_fast(device: torch.device | str = "cpu") -> bool:
    """Whether bfloat16 convolutions are accelerated here (AMX/AVX512-BF16 CPU, or a GPU with
    native bfloat16)."""
    device = torch.device(device)
    if device.type == "cuda":
        return torch.cuda.is_available() and torch.cuda.is_bf16_supported()
    try:
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):
        return False


class QNetwork(nn.Module):
    """Q(s, .) for stacked uint8 frames (B, stack, H, W), optionally with a goal vector.

    The trunk is Mnih et al. (2015): conv 32x8x8/4, 64x4x4/2, 64x3x3/1 (:data:`TRUNK`), then
    a fully connected layer. ``pad`` (left, right, top, bottom) zero-pads the frames first, so
    that the strided convolutions read every pixel (:func:`whole_padding`; a 42x42 frame is
    read as 44x44). Agents that predate the padding load with ``pad=(0, 0, 0, 0)`` and fly as
    they were trained, reading only the first :func:`read_extent` rows and columns. With
    ``goal_dim`` > 0 a small MLP embeds the goal vector and joins the image features (the
    multi-input network for ``RandomCity-v0``). ``dueling`` splits the head into a state value
    and action advantages (Wang et al., 2016).

    ``norm`` normalises every layer (a one-group GroupNorm after each convolution, LayerNorm
    after each hidden fully connected layer), as PQN needs (Gallici et al., 2024).

    ``bf16_convs`` runs the convolutions in bfloat16 (autocast; weights stay float32) and the
    fully connected head in float32, so Q-values keep full precision: on CPUs with AMX or
    AVX512-BF16 this halves the cost of a learning step (``benchmarks/train_speed.py``).
    """

    def __init__(self, n_actions: int, stack: int = 4, frame: tuple[int, int] = (84, 84),
                 goal_dim: int = 0, dueling: bool = False, hidden: int = 512,
                 bf16_convs: bool = False, pad: tuple[int, int, int, int] = (0, 0, 0, 0),
                 norm: bool = False) -> None:
        super().__init__()
        self.bf16_convs = bf16_convs
        self.pad = tuple(int(p) for p in pad)
        layers: list[nn.Module] = []
        c_in = stack
        for c_out, kernel, stride in TRUNK:
            layers += [nn.Conv2d(c_in, c_out, kernel, stride=stride),
                       *([nn.GroupNorm(1, c_out)] if norm else []), nn.ReLU()]
            c_in = c_out

        def hidden_layer(n_in: int, n_out: int) -> list[nn.Module]:
            return [nn.Linear(n_in, n_out), *([nn.LayerNorm(n_out)] if norm else []), nn.ReLU()]

        self.conv = nn.Sequential(*layers, nn.Flatten())
        with torch.no_grad():
            n_flat = self.conv(self._padded(torch.zeros(1, stack, *frame))).shape[1]
        self.goal_dim = goal_dim
        if goal_dim:
            self.goal_mlp = nn.Sequential(*hidden_layer(goal_dim, 64))
            self.register_buffer("goal_scale", torch.tensor(
                (GOAL_SCALE + (1.0,) * goal_dim)[:goal_dim]))
            n_flat += 64
        self.dueling = dueling
        if dueling:
            self.value = nn.Sequential(*hidden_layer(n_flat, hidden), nn.Linear(hidden, 1))
            self.advantage = nn.Sequential(*hidden_layer(n_flat, hidden),
                                           nn.Linear(hidden, n_actions))
        else:
            self.head = nn.Sequential(*hidden_layer(n_flat, hidden), nn.Linear(hidden, n_actions))

    def _padded(self, x: torch.Tensor) -> torch.Tensor:
        return nn.functional.pad(x, self.pad) if any(self.pad) else x

    def forward(self, frames: torch.Tensor, goal: torch.Tensor | None = None) -> torch.Tensor:
        """Q-values (B, n_actions) of uint8 frame stacks (B, stack, H, W)."""
        if self.bf16_convs:
            # uint8 -> bfloat16 is exact (0..255), so one conversion replaces the float32 copy,
            # the division and autocast's cast to bfloat16
            with torch.autocast(frames.device.type, dtype=torch.bfloat16):
                x = self.conv(self._padded(frames).to(torch.bfloat16).mul_(1.0 / 255.0)).float()
        else:  # bytes padded, then one float copy divided in place: the same values
            x = self._padded(frames)
            x = x.float().div_(255.0) if x.dtype == torch.uint8 else x.float() / 255.0
            x = self.conv(x)
        if self.goal_dim:
            if goal is None:
                raise ValueError("this network needs the goal vector")
            x = torch.cat([x, self.goal_mlp(goal * self.goal_scale)], dim=1)
        if self.dueling:
            adv = self.advantage(x)
            return self.value(x) + adv - adv.mean(dim=1, keepdim=True)
        return self.head(x)
