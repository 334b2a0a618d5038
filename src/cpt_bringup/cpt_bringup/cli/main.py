"""Entry point of the `cpt` console script: discovers subcommands and maps errors to exit codes."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import signal
import sys
import threading

import cpt_bringup
from cpt_bringup import cli as cli_pkg
from cpt_mission.errors import CptError
from cpt_ros.plugins import PluginError


def _subcommand_modules():
    for info in sorted(pkgutil.iter_modules(cli_pkg.__path__), key=lambda i: i.name):
        if info.name in ("main",) or info.name.startswith("_"):
            continue
        mod = importlib.import_module(f"{cli_pkg.__name__}.{info.name}")
        if hasattr(mod, "COMMAND") and hasattr(mod, "run"):
            yield mod


class _UsageError(CptError):
    """A bad command line, said by ``prog``'s parser."""

    def __init__(self, message: str, prog: str):
        super().__init__(message)
        self.prog = prog


class _Parser(argparse.ArgumentParser):
    """argparse saying a bad command line in one line (what is wrong, where the help is), as cpt says
    every other bad input, instead of the usage block first; ``main`` returns 2 for it. The
    subcommands' parsers are of this class too."""

    def error(self, message: str):
        text = " ".join(message.split())
        raise _UsageError(f"{text if len(text) <= 230 else text[:225] + ' ...'} (see {self.prog} --help)", self.prog)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="cpt",
        description="cpt: chemical plume tracing for an AUV on ROS 2 Jazzy "
        "(Li et al., subsumption behaviors + SIZ_T source declaration).",
    )
    parser.add_argument("--version", action="version", version=f"cpt {cpt_bringup.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for mod in _subcommand_modules():
        p = sub.add_parser(mod.COMMAND, help=mod.HELP, description=getattr(mod, "DESCRIPTION", mod.HELP))
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def stop_signals_interrupt() -> None:
    """SIGINT and SIGTERM raise KeyboardInterrupt: Ctrl-C, ``kill`` (systemd, ``timeout``) and ``kill
    -INT`` all take the commands' clean path (the abort with the arbiter's hand-back, partial results
    kept). Also when SIGINT came in ignored: a background job of a non-interactive shell (CI, a batch
    script's ``&``) starts with SIGINT ignored, and Python then installs no handler of its own. Only
    the main thread may install handlers (``main`` called from another thread keeps the process's)."""
    if threading.current_thread() is not threading.main_thread():
        return
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)


def main(argv: list[str] | None = None) -> int:
    """``argv`` None: the process's own command line (the ``cpt`` script), which a command using ROS
    ends without destroying its DDS participant (``cpt_ros.node.ros_session``)."""
    try:
        parser = build_parser()  # imports the registries: a broken plugin is one line, as bad input is
    except PluginError as exc:
        print(f"cpt: error: {exc}", file=sys.stderr)
        return 2
    try:
        args = parser.parse_args(argv)
    except _UsageError as exc:
        print(f"{exc.prog}: error: {exc}", file=sys.stderr)
        return exc.code
    if not getattr(args, "_run", None):
        parser.print_help()
        return 0
    if argv is None:
        from cpt_ros.node_options import own_command_line

        own_command_line(True)
    return _end(_dispatch(args))


def _dispatch(args) -> int:
    stop_signals_interrupt()
    try:
        return int(args._run(args) or 0)
    except CptError as exc:
        print(f"cpt {args.command}: error: {exc}", file=sys.stderr)
        return exc.code
    except PluginError as exc:  # a registry first imported by the command
        print(f"cpt {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"cpt {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


def _end(code: int) -> int:
    if "cpt_ros.node" in sys.modules:  # a command that used ROS
        from cpt_ros.node import end_command

        return end_command(code)
    return code


if __name__ == "__main__":
    sys.exit(main())
