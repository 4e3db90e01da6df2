"""Copy a run's kept agent into the package as ``pretrained:NAME`` (``src/uavdqn/pretrained``).

The copy holds what flying needs: the online network's weights (``model.safetensors``) and
``state.json`` of a checkpoint, or an ensemble folder with its members; the target network and
the optimizer state are left behind. A
``pretrained.json`` beside it records where it came from and how it was judged. Usage:

    python scripts/make_pretrained.py RUN NAME [--judged JSON] [--flies-with KEY=VALUE ...]

RUN is a run folder (its kept agent, named in ``selection.json``) or an agent folder; JSON is
the output of ``uavdqn evaluate RUN --json`` on the judged episodes. ``--flies-with`` records
env options the shipped agent flies with wherever it is loaded by name (for
instance ``collision_prevention=1.5``); ``--set KEY=VALUE`` overrides them, as any option.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

from safetensors.torch import load_file, save_file

from uavdqn.cli.common import parse_env_options
from uavdqn.dqn.checkpoint import FORMAT
from uavdqn.dqn.config import check_env_options
from uavdqn.dqn.ensemble import MEMBER_FILES, is_ensemble
from uavdqn.dqn.loading import kept_agent, load_agent
from uavdqn.errors import UserError
from uavdqn.fileio import replace_dir, staging_dir

ROOT = Path(__file__).resolve().parent.parent / "src" / "uavdqn" / "pretrained"


def portable(path: Path | str) -> str:
    """``path`` relative to the working directory when it lies inside it, else its last three
    parts: a record that names the run without this machine's folders."""
    path = Path(path).resolve()
    try:
        return str(path.relative_to(Path.cwd()))
    except ValueError:
        return str(Path(*path.parts[-3:]))


def main() -> None:
    """Check everything, copy, then load the copy back to prove it flies."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", help="run folder or agent folder")
    parser.add_argument("name", help="the name after pretrained:")
    parser.add_argument("--judged", help="uavdqn evaluate --json output to record")
    parser.add_argument("--flies-with", action="append", default=[], metavar="KEY=VALUE",
                        help="an env option the shipped agent flies with (repeatable)")
    args = parser.parse_args()
    try:
        ship(args)
    except (UserError, OSError, ValueError) as exc:
        raise SystemExit(f"make_pretrained: {exc}") from None


def ship(args: argparse.Namespace) -> None:
    """Refuse a bad run, option or record before the package is touched; then stage the copy
    beside the shipped agents and swap it in."""
    flies_with = parse_env_options(args.flies_with)
    source = Path(kept_agent(args.run))
    _, cfg, _ = load_agent(source)
    if flies_with:
        check_env_options(cfg.env_id, {**cfg.env_kwargs, **flies_with}, "--flies-with")
    provenance = {"source": portable(source), "ensemble": is_ensemble(source)}
    if flies_with:
        provenance["flies_with"] = flies_with
    if args.judged:
        judged = json.loads(Path(args.judged).read_text())
        if not isinstance(judged, dict):
            raise ValueError(f"{args.judged} is not an evaluation record (uavdqn evaluate --json)")
        if isinstance(judged.get("checkpoint"), str):
            judged["checkpoint"] = portable(judged["checkpoint"])
        provenance["judged"] = judged
    ROOT.mkdir(parents=True, exist_ok=True)
    tmp = staging_dir(ROOT, f".{args.name}.")
    try:
        out = tmp / args.name
        if is_ensemble(source):
            shutil.copytree(source, out)
        else:
            out.mkdir()
            for name in MEMBER_FILES:
                shutil.copy2(source / name, out / name)
        for model in out.rglob("model.safetensors"):
            online = {k: v for k, v in load_file(model).items() if k.startswith("q.")}
            save_file(online, model, metadata={"format": FORMAT})
        (out / "pretrained.json").write_text(json.dumps(provenance, indent=1))
        load_agent(out)  # refuses anything that does not load
        replace_dir(out, ROOT / args.name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    size = sum(p.stat().st_size for p in (ROOT / args.name).rglob("*") if p.is_file())
    print(f"pretrained:{args.name} <- {source} ({size / 1e6:.2f} MB)")


if __name__ == "__main__":
    main()
