"""`sitl` command line: one dispatcher, each area registers its own subcommands.

Start-up must stay well under a second, so nothing heavy (numba, torch, the
simulation kernel) is imported here: each area's ``register`` only builds its
argparse subparser, and the handler imports what it needs when it runs.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys

from sitl.errors import SitlError, stdout_closed

# Areas that contribute subcommands; each module exposes register(subparsers).
_AREAS = (
    "sitl.aero.cli",
    "sitl.sim.cli",
    "sitl.acoustics.cli",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        allow_abbrev=False,  # subcommands have short options (bemt --v) that must not match ours
        prog="sitl",
        description="Quadrotor software-in-the-loop vehicle: simulation core, rotor and acoustic models, MAVLink server.",
    )
    from sitl.mavlink.cli import add_arguments as add_server_arguments

    add_server_arguments(parser)  # `sitl --udp PORT ...` runs the MAVLink vehicle
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _AREAS:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name and name.startswith(exc.name):
                continue
            raise
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    from sitl.process_env import one_blas_thread

    one_blas_thread()  # before any handler imports NumPy
    parser = build_parser()
    args = parser.parse_args(argv)
    func = getattr(args, "func", None)
    if func is None and args.udp is not None:
        from sitl.mavlink.cli import run as func
    if func is None:
        parser.print_help()
        return 0
    try:
        return int(func(args) or 0)
    except SitlError as exc:
        print(f"sitl: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError as exc:
        if stdout_closed():  # output piped into `head` and the like: nothing more to say
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return 0
        print(f"sitl: error: broken pipe: {exc}", file=sys.stderr)  # a socket or child, not our output
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
