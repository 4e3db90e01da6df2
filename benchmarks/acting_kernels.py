"""The acting side's per-step array work, against a baseline: frame stacks and map edges.

Every vector step of every training and evaluation pushes the newest frame onto each
sub-env's stack (:class:`uavdqn.envs.rollout.FrameStacker`) and, with ``visible_bounds``
(every shipped config), draws the map's edge walls and ceiling into the depth image
(:meth:`uavdqn.render.camera.Renderer.bounds_depth`). This times both through their public
calls, at the shipped 42x42 frames, a stack of 4 and N sub-envs, on this tree and on
``--baseline REV`` (a git revision in a temporary worktree), each in a fresh interpreter,
alternating, and prints medians and the median ratio of each pair. The outputs of both trees
are hashed too: a speed-up must not change a single value. Usage:

    python benchmarks/acting_kernels.py --baseline HEAD~1 [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from env_speed import ROOT, baseline_src, run_child

_CHILD = r"""
import hashlib, json, sys, time
import numpy as np
from uavdqn.envs.rollout import FrameStacker
from uavdqn.render import CameraConfig, Renderer
from uavdqn.runtime import configure_threads
from uavdqn.world import SceneBatch, generate_city
configure_threads(1)
n, calls = int(sys.argv[1]), int(sys.argv[2])
rng = np.random.default_rng(0)
stacker = FrameStacker(n, 4, (42, 42))
envs = np.flatnonzero(rng.random(n) < 0.95)  # a few sub-envs reset in a step
frames = rng.integers(0, 256, size=(len(envs), 42, 42, 1), dtype=np.uint8)[..., 0]
city = generate_city("medium", seed=1)
scene = SceneBatch.from_city(city)
renderer = Renderer(CameraConfig(width=42, height=42, fov_deg=180, projection="cylindrical"))
pos = rng.uniform([1, 1, 1], [city.size[0] - 1, city.size[1] - 1, 20], size=(n, 3))
yaw = rng.uniform(-np.pi, np.pi, n)
walls = renderer.bounds_depth(scene, pos, yaw)  # compiled and checked before timing
stacker.push(envs, frames)
out = {"hash": hashlib.sha1(walls.tobytes() + stacker.frames.tobytes()).hexdigest()}
for name, call in (("push", lambda: stacker.push(envs, frames)),
                   ("bounds", lambda: renderer.bounds_depth(scene, pos, yaw))):
    t = time.perf_counter()
    for _ in range(calls):
        call()
    out[name] = (time.perf_counter() - t) / calls * 1e3
print(json.dumps(out))
"""


def measure(src: Path, n: int, calls: int) -> dict:
    """Milliseconds per call of each part, and the outputs' hash, on the package in ``src``."""
    return run_child(src, _CHILD, n, calls)


def main() -> None:
    """Time both parts on this tree and the baseline, alternating; print medians and ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", required=True, help="a git revision to compare against")
    parser.add_argument("--envs", default="32,64", help="sub-env counts (paper-pqn: 32)")
    parser.add_argument("--calls", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    with baseline_src(args.baseline) as base:
        trees = {"this tree": ROOT / "src", f"baseline {args.baseline}": base}
        for n in (int(v) for v in args.envs.split(",")):
            runs: dict[str, list[dict]] = {name: [] for name in trees}
            for r in range(args.repeats):
                for name, src in list(trees.items())[:: 1 if r % 2 == 0 else -1]:
                    runs[name].append(measure(src, n, args.calls))
            new, old = runs.values()
            same = {run["hash"] for run in new} == {run["hash"] for run in old}
            for part in ("push", "bounds"):
                ratio = statistics.median(o[part] / w[part] for o, w in zip(old, new))
                print(f"N={n:3d} {part:6s}  this tree {statistics.median(w[part] for w in new):.3f}"
                      f" ms  baseline {statistics.median(o[part] for o in old):.3f} ms  "
                      f"{ratio:.1f}x faster (median of {args.repeats} pairs)")
            print(f"N={n:3d} outputs {'identical' if same else 'DIFFERENT'} on both trees")


if __name__ == "__main__":
    main()
