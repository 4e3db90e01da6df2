"""Checkpoints: weights in safetensors, everything else in plain JSON; written atomically.

A checkpoint is a folder ``checkpoints/step-NNNNNNNNN`` of a run, holding

- ``model.safetensors``: the online (``q.*``) and target (``target.*``) network weights;
- ``optimizer.safetensors``: Adam's moment tensors; ``state.json``: format tag, step counters,
  the config, the network's shape (``network``: actions, frame size, goal size), Adam's
  hyper-parameters, and the NumPy and torch RNG states.

It is written into a temporary folder that is renamed into place, and ``checkpoints/latest``
(a one-line text file) is replaced atomically afterwards, so a crash never leaves a
half-written checkpoint that ``--resume`` would pick up. Loading never unpickles anything: a
file that is not what it claims is refused with :class:`CheckpointError`.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from uavdqn.errors import UserError
from uavdqn.fileio import atomic_write_text, file_mode, replace_dir, staging_dir, stand_in

FORMAT = "uavdqn.checkpoint/1"


class TrainingDivergedError(UserError, RuntimeError):
    """The loss or the weights became NaN or infinite; nothing non-finite is saved."""


def check_finite(agent, step: int) -> None:
    """Raise :class:`TrainingDivergedError` if any of ``agent``'s weights is NaN or infinite."""
    for prefix, net in _networks(agent):
        for k, v in net.state_dict().items():
            if v.is_floating_point() and not bool(torch.isfinite(v).all()):
                raise TrainingDivergedError(
                    f"training diverged at step {step:,}: {prefix}{k} became NaN or infinite; "
                    "the last checkpoint is finite and was kept; lower lr (or raise adam_eps) "
                    "and train again")


class CheckpointError(UserError, ValueError):
    """A checkpoint is missing, damaged, or does not fit the network it is loaded into."""


def _optimizer_split(opt: torch.optim.Optimizer) -> tuple[dict[str, torch.Tensor], dict]:
    sd = opt.state_dict()
    tensors, scalars = {}, {}
    for idx, state in sd["state"].items():
        for key, value in state.items():
            if torch.is_tensor(value):
                tensors[f"state.{idx}.{key}"] = value.detach().cpu().contiguous()
            else:
                scalars[f"{idx}.{key}"] = value
    groups = [{k: (list(v) if isinstance(v, tuple) else v) for k, v in g.items()}
              for g in sd["param_groups"]]
    return tensors, {"param_groups": groups, "scalars": scalars}


def _optimizer_join(tensors: dict[str, torch.Tensor], meta: dict) -> dict:
    state: dict[int, dict[str, Any]] = {}
    for name, value in tensors.items():
        _, idx, key = name.split(".", 2)
        state.setdefault(int(idx), {})[key] = value
    for name, value in meta.get("scalars", {}).items():
        idx, key = name.split(".", 1)
        state.setdefault(int(idx), {})[key] = value
    groups = []
    for g in meta["param_groups"]:
        g = dict(g)
        if "betas" in g:
            g["betas"] = tuple(g["betas"])
        groups.append(g)
    return {"state": state, "param_groups": groups}


def save_checkpoint(run_dir: Path, agent, counters: dict[str, Any], config: dict,
                    rng: np.random.Generator, name: str | None = None,
                    extra: dict[str, Any] | None = None) -> Path:
    """Write a checkpoint of ``agent`` and the training counters; returns its folder.

    By default it is named after the step and becomes ``checkpoints/latest``; a given ``name``
    (such as ``best``) replaces that folder and leaves ``latest`` alone. ``extra`` adds
    JSON-ready entries to ``state.json`` (for instance the evaluation that made it the best).
    """
    check_finite(agent, int(counters["global_step"]))
    ckpt_root = Path(run_dir) / "checkpoints"
    ckpt_root.mkdir(parents=True, exist_ok=True)
    named = name is not None
    name = name or f"step-{int(counters['global_step']):09d}"
    final = ckpt_root / name
    with stand_in(final):
        tmp = staging_dir(ckpt_root, f".{name}.")
        try:
            weights = {f"{prefix}{k}": v.detach().cpu().contiguous()
                       for prefix, net in _networks(agent) for k, v in net.state_dict().items()}
            _save_tensors(weights, tmp / "model.safetensors")
            opt_tensors, opt_meta = _optimizer_split(agent.optimizer)
            _save_tensors(opt_tensors, tmp / "optimizer.safetensors")
            state = {
                "format": FORMAT,
                **counters,
                "updates": agent.updates,
                "config": config,
                "network": {"n_actions": agent.n_actions, "frame": list(agent.frame),
                            "goal_dim": agent.goal_dim, "pad": list(agent.pad)},
                "optimizer": opt_meta,
                "numpy_rng": rng.bit_generator.state,
                "torch_rng": torch.get_rng_state().tolist(),
                **(extra or {}),
            }
            (tmp / "state.json").write_text(json.dumps(state, indent=1, default=_json_default))
            replace_dir(tmp, final)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
    if not named:
        atomic_write_text(ckpt_root / "latest", name + "\n")
    return final


class CheckpointWriter:
    """Saves one run's agent: the run folder, the agent, its config and the trainer's RNG,
    given once, so that each save names only what changes (the counters, a name, extras)."""

    def __init__(self, run_dir: Path, agent, config: dict, rng: np.random.Generator) -> None:
        self.run_dir = Path(run_dir)
        self.agent = agent
        self.config = config
        self.rng = rng

    def save(self, counters: dict[str, Any], name: str | None = None,
             extra: dict[str, Any] | None = None) -> Path:
        """:func:`save_checkpoint` of this run's agent."""
        return save_checkpoint(self.run_dir, self.agent, counters, self.config, self.rng, name,
                               extra)


def _json_default(o):
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def resolve_checkpoint(path: str | Path) -> Path:
    """The checkpoint folder for a run folder (its latest checkpoint) or a checkpoint folder."""
    path = Path(path)
    if (path / "state.json").exists():
        return path
    latest = path / "checkpoints" / "latest"
    if latest.exists():
        _regular_file(latest)
        ckpt = path / "checkpoints" / latest.read_text().strip()
        if (ckpt / "state.json").exists():
            return ckpt
        raise CheckpointError(f"{latest} points to {ckpt.name}, which is missing or incomplete")
    raise CheckpointError(f"{path} is neither a run folder with checkpoints nor a checkpoint "
                          "folder (expected state.json or checkpoints/latest)")


def _save_tensors(tensors: dict[str, torch.Tensor], path: Path) -> None:
    """``safetensors``' ``save_file`` with the usual file permissions, its write errors (a full
    disk) raised as the ``OSError`` they are, so the command prints one line."""
    try:
        save_file(tensors, str(path), metadata={"format": FORMAT})
        os.chmod(path, file_mode())  # safetensors writes 0600
    except SafetensorError as exc:
        full = "code: 28" in str(exc) or "No space left" in str(exc)
        raise OSError(errno.ENOSPC if full else errno.EIO,
                      "No space left on device" if full else f"could not write ({exc})",
                      str(path)) from None


def read_state(ckpt: Path) -> dict[str, Any]:
    """The checkpoint's ``state.json``, checked for the format tag."""
    _regular_file(ckpt / "state.json")
    try:
        state = json.loads((ckpt / "state.json").read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise CheckpointError(f"{ckpt / 'state.json'}: unreadable ({exc})") from None
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        found = state.get("format") if isinstance(state, dict) else None
        raise CheckpointError(f"{ckpt / 'state.json'}: not a {FORMAT} checkpoint "
                              f"(format {found!r})")
    _check_counters(state, ckpt / "state.json")
    _check_records(state, ckpt / "state.json")
    return state


def _check_records(state: dict[str, Any], where: Path) -> None:
    """Refuse the records a resume or a load reads that do not have their shape (the random
    generators' states, the best evaluation's key, the network's shape), naming the field."""
    def bad(field: str, what: str) -> CheckpointError:
        return CheckpointError(f"{where}: {field} must be {what}, got "
                               f"{_short(state.get(field))}: the "
                               "checkpoint is damaged")

    if "numpy_rng" in state and not (isinstance(state["numpy_rng"], dict)
                                     and isinstance(state["numpy_rng"].get("bit_generator"),
                                                    str)):
        raise bad("numpy_rng", "a NumPy bit generator state (a mapping)")
    if "torch_rng" in state and not (
            isinstance(state["torch_rng"], list) and state["torch_rng"]
            and all(isinstance(b, int) and not isinstance(b, bool) and 0 <= b < 256
                    for b in state["torch_rng"])):
        raise bad("torch_rng", "torch's RNG state (a list of bytes)")
    if "best_key" in state and not (isinstance(state["best_key"], list) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in state["best_key"])):
        raise bad("best_key", "a list of numbers")
    net = state.get("network")
    if net is None:
        return

    def whole(v: Any, low: int) -> bool:
        return isinstance(v, int) and not isinstance(v, bool) and v >= low

    ok = (isinstance(net, dict) and whole(net.get("n_actions"), 1)
          and isinstance(net.get("frame"), list) and len(net["frame"]) == 2
          and all(whole(v, 1) for v in net["frame"]) and whole(net.get("goal_dim", 0), 0)
          and (isinstance(net.get("pad", []), list) and len(net.get("pad", [0] * 4)) == 4
               and all(whole(v, 0) for v in net.get("pad", []))))
    if not ok:
        raise bad("network", "{n_actions, frame: [height, width], goal_dim, pad} of whole "
                  "numbers")


def _short(value: Any) -> str:
    """A value for an error line, cut short."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


#: Counters a checkpoint's state must hold (the optional ones are checked when present).
_COUNTERS = {"global_step": True, "episodes": False, "seed_offset": False, "updates": False}


def _check_counters(state: dict[str, Any], where: Path) -> None:
    """Refuse counters that are not whole numbers >= 0 (or a wall time that is not a finite
    number >= 0), naming the field."""
    for key, required in _COUNTERS.items():
        if key not in state:
            if required:
                raise CheckpointError(f"{where}: {key} is missing: the checkpoint is damaged")
            continue
        v = state[key]
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise CheckpointError(f"{where}: {key} must be a whole number >= 0, got {v!r}: "
                                  "the checkpoint is damaged")
    wall = state.get("wall_time", 0.0)
    if isinstance(wall, bool) or not isinstance(wall, (int, float)) or not 0 <= wall < 1e12:
        raise CheckpointError(f"{where}: wall_time must be a number of seconds >= 0, got "
                              f"{wall!r}: the checkpoint is damaged")


def _regular_file(path: Path) -> None:
    """Refuse a path that is not a regular file (a FIFO would block the read forever)."""
    if not path.exists():
        raise CheckpointError(f"{path} is missing")
    if not path.is_file():
        raise CheckpointError(f"{path} is not a regular file; a checkpoint holds plain files")


def _load_tensors(path: Path) -> dict[str, torch.Tensor]:
    _regular_file(path)
    try:
        return load_file(str(path))
    except (SafetensorError, OSError, ValueError) as exc:
        raise CheckpointError(f"{path} is not a valid safetensors file ({exc})") from None


def _networks(agent) -> list[tuple[str, torch.nn.Module]]:
    """The agent's networks by tensor-name prefix: online and target. (Checkpoints of older
    versions may also hold a weight average, ``averaged.*``, which is not read.)"""
    return [("q.", agent.q), ("target.", agent.target)]


def load_weights(agent, ckpt: Path, optimizer: bool = True) -> None:
    """Load a checkpoint's weights (and optimizer state) into ``agent``, checking that every
    tensor name and shape matches the network."""
    tensors = _load_tensors(ckpt / "model.safetensors")
    if not optimizer and not any(k.startswith("target.") for k in tensors):
        # a shipped agent (scripts/make_pretrained.py) keeps only the online network, which
        # is all that flying needs
        tensors = {**tensors, **{"target." + k[2:]: v for k, v in tensors.items()
                                 if k.startswith("q.")}}
    for prefix, net in _networks(agent):
        expected = net.state_dict()
        got = {k[len(prefix):]: v for k, v in tensors.items() if k.startswith(prefix)}
        if set(got) != set(expected):
            raise CheckpointError(f"{ckpt}: the network's tensors do not match this config "
                                  f"(missing {sorted(set(expected) - set(got))[:3]}, unexpected "
                                  f"{sorted(set(got) - set(expected))[:3]})")
        for k, v in expected.items():
            if got[k].shape != v.shape:
                raise CheckpointError(f"{ckpt}: tensor {prefix}{k} has shape "
                                      f"{tuple(got[k].shape)}, the network expects "
                                      f"{tuple(v.shape)}")
            if got[k].dtype != v.dtype:
                raise CheckpointError(f"{ckpt}: tensor {prefix}{k} is stored as "
                                      f"{got[k].dtype}, the network holds {v.dtype}: the "
                                      "checkpoint is damaged or not uavdqn's")
            if got[k].is_floating_point() and not bool(torch.isfinite(got[k]).all()):
                raise CheckpointError(f"{ckpt}: tensor {prefix}{k} holds NaN or infinite "
                                      "values: the checkpoint is damaged")
        net.load_state_dict(got)
    if optimizer:
        state = read_state(ckpt)
        opt = _load_tensors(ckpt / "optimizer.safetensors")
        agent.optimizer.load_state_dict(_optimizer_join(opt, state["optimizer"]))
        agent.updates = int(state.get("updates", 0))


def restore_rngs(state: dict[str, Any], rng: np.random.Generator) -> None:
    """Put the NumPy generator and torch's global RNG back where the checkpoint left them."""
    rng.bit_generator.state = state["numpy_rng"]
    torch.set_rng_state(torch.tensor(state["torch_rng"], dtype=torch.uint8))
