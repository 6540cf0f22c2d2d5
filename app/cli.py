"""The ``kickcap`` command line.

Each subcommand lives in its own module under :mod:`app.commands`, named as the
command, and exposes ``register(subparsers)``, which adds its parser and sets ``func``
(called with the parsed arguments; returns the exit status). Only the module of the
command that runs is imported (``kickcap replay`` does not pay for scipy or the engine
that other commands import); ``kickcap --help``, or anything that is not a command's
name, imports them all to list them.

Errors: an :class:`~mocap.errors.InputError` (a file, field or argument that is not
what was expected) or an ``OSError`` (a file or device that cannot be used) is printed
as ``kickcap CMD: error: ...``, exit status 1. Anything else is a bug in kickcap: one
line says so and where the traceback was written (:func:`write_crash_log`), exit
status 70.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import time
from pathlib import Path

import app.commands
from mocap.errors import InputError


def _command_modules() -> list[str]:
    """The modules in :mod:`app.commands` (``NAME.py`` or a package; read from the
    folder, as pkgutil.iter_modules would, without importing pkgutil: ~5 ms of every
    command's start)."""
    names = set()
    for folder in app.commands.__path__:
        for entry in os.scandir(folder):
            name, ext = os.path.splitext(entry.name)
            if ext == ".py" and name.isidentifier() and name != "__init__":
                names.add(name)
            elif entry.is_dir() and entry.name.isidentifier() and os.path.isfile(
                    os.path.join(entry.path, "__init__.py")):  # a package
                names.add(entry.name)
    return sorted(names)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The command line's parser: with every command, or with ``command`` alone when it
    names one (its arguments, help and errors are the same either way)."""
    parser = argparse.ArgumentParser(
        prog="kickcap",
        description="Markerless multi-camera motion capture driving an avatar that kicks a ball.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    names = _command_modules()
    for name in [command] if command in names else names:
        module = importlib.import_module(f"app.commands.{name}")
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    words = sys.argv[1:] if argv is None else argv
    parser = build_parser(words[0] if words else None)
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (InputError, OSError) as err:
        # the user's input (a file, a field, an argument, a device): the message names
        # it and what was expected; no traceback
        if getattr(args, "traceback", False):
            raise
        print(f"kickcap {args.command}: error: {err}", file=sys.stderr)
        return 1
    except Exception as err:  # a bug in kickcap, not the user's fault
        if getattr(args, "traceback", False):
            raise
        log = write_crash_log(args.command, argv)
        print(f"kickcap {args.command}: internal error (a bug in kickcap, not in your "
              f"input): {type(err).__name__}: {err}\n  the traceback is in {log}; please "
              f"report it with that file", file=sys.stderr)
        return 70  # EX_SOFTWARE


def crash_dir() -> Path:
    """Where internal errors leave their tracebacks: ``$KICKCAP_LOG_DIR``, else
    ``$XDG_STATE_HOME/kickcap`` (``~/.local/state/kickcap``)."""
    if os.environ.get("KICKCAP_LOG_DIR"):
        return Path(os.environ["KICKCAP_LOG_DIR"])
    state = os.environ.get("XDG_STATE_HOME") or Path.home() / ".local" / "state"
    return Path(state) / "kickcap"


def write_crash_log(command: str, argv: list[str] | None) -> Path:
    """The current exception's traceback, the command line and the versions, in a new
    file under :func:`crash_dir` (the system's temporary folder if that cannot be
    written); returns its path."""
    import platform  # (only here: every command's start would pay for them)
    import tempfile
    import traceback

    stamp = time.strftime("%Y%m%d-%H%M%S")
    text = (f"kickcap {command} internal error at {time.strftime('%Y-%m-%d %H:%M:%S')}\n"
            f"command line: {' '.join(sys.argv if argv is None else ['kickcap', *argv])}\n"
            f"python {sys.version.split()[0]} on {platform.platform()}\n\n"
            + traceback.format_exc())
    for folder in (crash_dir(), Path(tempfile.gettempdir())):
        try:
            folder.mkdir(parents=True, exist_ok=True)
            path = folder / f"kickcap-{command}-{stamp}-{os.getpid()}.log"
            path.write_text(text, encoding="utf-8")
            return path
        except OSError:
            continue
    sys.stderr.write(text)
    return Path("<stderr>")

if __name__ == "__main__":
    sys.exit(main())
