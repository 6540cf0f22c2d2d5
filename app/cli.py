"""The ``kickcap`` command line.

Each subcommand lives in its own module under :mod:`app.commands` and exposes
``register(subparsers)``, which adds its parser and sets ``func`` (called with the
parsed arguments; returns the exit status). Modules are imported lazily only for the
command that runs, so ``kickcap --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

import app.commands


def _command_modules() -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules(app.commands.__path__))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="kickcap",
        description="Markerless multi-camera motion capture driving an avatar that kicks a ball.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _command_modules():
        module = importlib.import_module(f"app.commands.{name}")
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (ValueError, OSError) as err:
        # Input errors (rig, body, recording, take files) carry a message that names
        # the file and field; show it without a traceback.
        if getattr(args, "traceback", False):
            raise
        print(f"kickcap {args.command}: error: {err}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
