"""The ``uavdqn`` command.

Subcommands:
    train          train a DQN agent (default: the paper's task)
    evaluate       greedy evaluation of a trained agent or a baseline (planner, random)
    select         pick a run's kept agent again on a second, larger evaluation
    ensemble       keep a run's best checkpoints as one kept agent (mean Q-values)
    report         the paper's Figures 4 and 5 and learning curves of a run (or a sweep)
    sweep          many seeds and settings as Ray Tune trials, with IQM and bootstrap CIs
    map generate   generate a city (preset or random difficulty) and save it as JSON
    map show       draw a city from above with the planner's shortest path
    demo           fly the planner-driven autopilot through a city and save pictures
    fly            record a video of a trained agent, the planner or random actions
    view           an interactive 3D view of a city and flights (one HTML file)
    envs           list the registered environments and their options
"""

from __future__ import annotations

import sys
import warnings

from uavdqn.cli.parser import build_parser
from uavdqn.errors import UserError


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Show a warning as one line (``uavdqn: note: ...``), without the source line."""
    print(f"uavdqn: note: {message}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``uavdqn`` command."""
    from gymnasium import error as gym_error

    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse printed its usage and one error line (or --help)
        return int(exc.code or 0)
    if getattr(args, "command", None) == "fly" and args.policy is None:
        args.policy = "agent" if args.run else "planner"
    try:
        from uavdqn.runtime import configure_threads

        configure_threads()  # UAVDQN_THREADS or all usable cores; train applies its own
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warning
            return int(args.func(args) or 0)
    except (UserError, ValueError, OSError, MemoryError, gym_error.Error) as exc:
        # bad input, a missing or unwritable path, a full disk: one line; anything else (a
        # KeyError, a RuntimeError that is not a UserError) is a bug and keeps its traceback
        message = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        if isinstance(exc, gym_error.NameNotFound | gym_error.VersionNotFound
                      | gym_error.NamespaceNotFound):
            from uavdqn.envs import ENV_IDS

            message = f"{message.rstrip('.')}; uavdqn's environments are {list(ENV_IDS)}"
        message = message or f"{type(exc).__name__} with no message (please report it)"
        message = " ".join(part.strip() for part in message.splitlines())  # one line, always
        where = f" ({exc.filename})" if isinstance(exc, OSError) and exc.filename else ""
        print(f"uavdqn: error: {message}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C outside the training loop (which saves and stops)
        resume = " (uavdqn train --out RUN --resume continues a run)" \
            if getattr(args, "command", None) == "train" else ""
        print(f"uavdqn: interrupted{resume}", file=sys.stderr)
        return 130


__all__ = ["build_parser", "main"]
