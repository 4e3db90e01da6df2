"""Render speed under Numba's threading layers: the fork-safe choice against OpenMP, one run.

``import uavdqn`` makes Numba pick ``forksafe`` (TBB where installed, else ``workqueue``)
unless the user chose a layer, because GNU OpenMP kills children forked after its first
parallel kernel (Gymnasium's async vector env, SB3's ``SubprocVecEnv``). This times what that
choice costs: one batched first-person render of ``--cameras`` UAVs in the ``paper`` city
(poses along the planner's path, 84x84), each layer in a fresh interpreter (Numba fixes the
layer at its first parallel kernel), alternating, with ``--threads`` threads. Medians over
``--repeats`` runs and the median of the per-pair ratios are printed. Usage:

    python benchmarks/threading_layer.py [--layers omp,forksafe] [--repeats 5] [--cameras 64]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

_CHILD = r"""
import json, statistics, sys, time
sys.path.insert(0, sys.argv[3])
import numba, uavdqn
from render import camera_poses
from uavdqn.render import CameraConfig, Renderer
from uavdqn.world import SceneBatch, resolve_city
uavdqn.configure_threads(int(sys.argv[2]))
city = resolve_city("paper")
scene = SceneBatch.from_city(city)
pos, yaw = camera_poses(city, int(sys.argv[1]))
renderer = Renderer(CameraConfig())
out = renderer.first_person(scene, pos, yaw)
times = []
for _ in range(30):
    t = time.perf_counter()
    renderer.first_person(scene, pos, yaw, out=out)
    times.append(time.perf_counter() - t)
print(json.dumps({"layer": numba.threading_layer(),
                  "fps": len(pos) / statistics.median(times)}))
"""


def measure(layer: str, cameras: int, threads: int) -> tuple[str, float]:
    """(the layer Numba ran, frames/s) in a fresh interpreter with ``layer`` requested."""
    env = {**os.environ, "NUMBA_THREADING_LAYER": layer}
    out = subprocess.run([sys.executable, "-c", _CHILD, str(cameras), str(threads),
                          str(Path(__file__).resolve().parent)], env=env, check=True,
                         capture_output=True, text=True).stdout
    row = json.loads(out.strip().splitlines()[-1])
    return row["layer"], float(row["fps"])


def main() -> None:
    """Alternate the layers and print medians and the ratio to the first."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--layers", default="omp,forksafe")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--cameras", type=int, default=64)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    layers = args.layers.split(",")
    fps: dict[str, list[float]] = {name: [] for name in layers}
    ran: dict[str, str] = {}
    for r in range(args.repeats):
        for name in layers if r % 2 == 0 else layers[::-1]:
            ran[name], rate = measure(name, args.cameras, args.threads)
            fps[name].append(rate)
    print(f"{args.cameras} cameras, 84x84, paper city, {args.threads} threads, "
          f"median of {args.repeats} runs")
    for name in layers:
        ratios = [a / b for a, b in zip(fps[name], fps[layers[0]])]
        print(f"{name:>10} (ran {ran[name]}): {statistics.median(fps[name]):8.0f} frames/s, "
              f"{statistics.median(ratios):.2f}x {layers[0]}")


if __name__ == "__main__":
    main()
