"""The ``kinegraph`` command line: one module per subcommand under ``kinegraph.commands``.

Each command module defines ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int``. Modules are imported only when their command runs, so ``kinegraph build``
does not pay for the web stack.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from kinegraph.commands import CLIError

#: command name -> module path
COMMANDS: dict[str, str] = {
    "build": "kinegraph.commands.build",
    "bench": "kinegraph.commands.bench",
    "demo": "kinegraph.commands.demo",
    "serve": "kinegraph.commands.serve",
    "render": "kinegraph.commands.render",
    "worker": "kinegraph.commands.worker",
    "export": "kinegraph.commands.export",
}


def _available() -> dict[str, object]:
    mods = {}
    for name, path in COMMANDS.items():
        try:
            mods[name] = importlib.import_module(path)
        except ModuleNotFoundError as exc:  # a command whose module is not installed yet
            if exc.name and path.startswith(exc.name):
                continue
            raise
    return mods


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="kinegraph", description="kinegraph: build interactive motion graphs from depth-camera captures")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    mods = _available()
    for name, mod in mods.items():
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
    args = parser.parse_args(argv)
    if not args.command:
        parser.print_help()
        return 2
    try:
        return int(mods[args.command].run(args) or 0)
    except BrokenPipeError:  # output piped into e.g. `head`, which stopped reading: not an error of ours
        sys.stdout = None  # nothing more can be written; keep the interpreter's exit flush quiet
        return 0
    except (CLIError, ValueError) as exc:
        print(f"kinegraph {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a path the user gave cannot be read or written (missing, a file not a folder ...)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"kinegraph {args.command}: error: {where}{(exc.strerror or str(exc)).lower()}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
