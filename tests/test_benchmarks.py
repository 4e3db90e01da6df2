"""The prepared GPU check (``benchmarks/gpu_speed.py``) keeps working where no GPU is: it runs
unattended when a device is lent, so a break must show here first."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "benchmarks" / "gpu_speed.py"


def test_the_shipped_network_takes_gradient_steps_on_random_batches(monkeypatch):
    monkeypatch.syspath_prepend(str(SCRIPT.parent))  # the benchmarks import each other
    rate = importlib.import_module("gpu_speed").updates_per_s("cpu", 8, 0.2)
    assert rate > 0


def test_the_gpu_check_runs_every_part_and_writes_its_json(tmp_path):
    out = tmp_path / "gpu_speed.json"
    subprocess.run([sys.executable, str(SCRIPT), "--device", "cpu", "--quick", "--cpu-threads",
                    "1", "--env-threads", "1", "--out", str(out)], check=True, cwd=ROOT,
                   capture_output=True, text=True, timeout=300)
    result = json.loads(out.read_text())
    assert result["device"] == "cpu"
    assert result["updates_per_s"]["cpu batch 64"] > 0
    training = result["training"]["cpu"]
    assert training["env_steps_per_s"] > 0 and training["updates_per_s"] > 0
    assert set(result["env_steps_per_s"]) == {"uavdqn/RandomCity-v0 threads 1",
                                              "uavdqn/PaperCity-v0 threads 1"}
