"""Arguments shared by the subcommands that take a scenario, the one check of output paths and the
one check of numeric flags.

Every command that writes a file or folder at the end of its work checks it here first
(``output_file``, ``output_dir``), so a bad path is one line before any mission runs, never a
traceback after them. Every numeric flag is parsed by a ``number(...)`` ``type=``, so NaN, inf, a
negative timeout or a domain out of range is refused while the command line is parsed, worded as a
scenario's bound is (``cpt_ros.fields``), before anything starts.
"""

from __future__ import annotations

import argparse
import os
import stat
from collections.abc import Callable
from pathlib import Path

from cpt_mission.errors import CptError
from cpt_ros.fields import FieldError, FieldSpec, validate_value

#: what matplotlib writes for cpt's figures (``--plot``)
FIGURE_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg")


def number(lo: float | None = None, hi: float | None = None, *, strict: bool = False, unit: str = "",
           integer: bool = False) -> Callable[[str], float | int]:
    """An argparse ``type=``: the flag's text as a finite number (an integer with ``integer``) in
    ``lo`` .. ``hi`` (``strict``: > lo), refused as argparse refuses a bad value, with the bounds."""
    fs = FieldSpec("int" if integer else "float", lo=lo, hi=hi, strict=strict, unit=unit)

    def parse(text: str) -> float | int:
        try:
            value: float | int = int(text) if integer else float(text)
        except ValueError:
            try:
                value = float(text)  # an integer flag given 2.5 is "not an integer", not "invalid"
            except ValueError:
                raise argparse.ArgumentTypeError(f"{text[:40]!r} is not a number; allowed {fs.allowed()}") from None
        try:
            return validate_value("", value, fs)
        except FieldError as exc:
            raise argparse.ArgumentTypeError(exc.body) from None

    parse.__name__ = "integer" if integer else "number"  # argparse's name of the kind
    return parse


#: a wait, a timeout or a duration: > 0 s, at most 11.6 days (a bound rclpy's ns timers hold)
SECONDS = number(0.0, 1e6, strict=True, unit="s")
#: ROS_DOMAIN_ID: 0 .. 232, the domains whose Fast DDS ports exist (port base 7400 + 250 x domain)
DOMAIN = number(0, 232, integer=True)


def add_scenario_arguments(p, seed_default: int = 1) -> None:
    p.add_argument("--scenario", default="paper", metavar="NAME|FILE",
                   help="built-in scenario name or a YAML file merged over `paper` (default paper)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override one scenario key, e.g. --set declare.eps_t=4 (repeatable)")
    p.add_argument("--seed", type=int, default=seed_default, help=f"random seed (default {seed_default})")


def scenario_from_args(args) -> dict:
    from cpt_mission.scenario import ScenarioError, load_scenario

    try:
        return load_scenario(args.scenario, args.sets)
    except ScenarioError as exc:
        raise CptError(str(exc)) from None


def check_seed(seed: int) -> int:
    if not 0 <= seed < 2**32:
        raise CptError(f"--seed {seed}: expected an integer in 0 .. 4294967295")
    return seed


def _probe(folder: Path, what: str) -> None:
    """Create and remove a file in ``folder``: the only test that holds for root, /proc and
    read-only mounts alike (``os.access`` says yes to root everywhere)."""
    probe = folder / f".cpt-write-test-{os.getpid()}"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise CptError(f"{what}: cannot write in {folder} ({exc.strerror or exc})") from None


def output_file(flag: str, path: str | os.PathLike, suffixes: tuple[str, ...] = ()) -> Path:
    """A file written at the end of the work, checked now: a known extension, an existing writable
    folder, and not itself a folder, a device or a FIFO. Nothing is created."""
    p = Path(path)
    what = f"{flag} {p}"
    if suffixes and p.suffix.lower() not in suffixes:
        raise CptError(f"{what}: expected a {' / '.join(suffixes)} file name")
    if p.name in ("", ".", ".."):
        raise CptError(f"{what}: expected a file name")
    folder = p.parent
    if not folder.is_dir():
        raise CptError(f"{what}: folder {folder} does not exist")
    if p.exists():
        mode = os.stat(p).st_mode
        if not stat.S_ISREG(mode):
            raise CptError(f"{what}: exists and is not a regular file")
        if not os.access(p, os.W_OK):
            raise CptError(f"{what}: exists and is not writable")
    _probe(folder, what)
    return p


def output_dir(flag: str, path: str | os.PathLike) -> Path:
    """A folder written into at the end of the work, checked now: a writable folder, or one that
    can be created in the nearest existing folder above it. Nothing is created."""
    p = Path(path)
    what = f"{flag} {p}"
    probe_in = p
    while not probe_in.exists():
        if probe_in.is_symlink():
            raise CptError(f"{what}: {probe_in} is a broken link")
        probe_in = probe_in.parent
    if not probe_in.is_dir():
        raise CptError(f"{what}: {probe_in} exists and is not a folder")
    _probe(probe_in, what)
    return p


def check_dpi(dpi: int) -> int:
    """A figure's resolution: 10 .. 600 dpi (a 7-inch figure at 600 dpi is 4200 px wide)."""
    if not 10 <= dpi <= 600:
        raise CptError(f"--dpi {dpi}: expected 10 .. 600")
    return dpi


def check_launch_outputs(args) -> None:
    """``cpt launch``: --record (a .mcap file) and --run-dir (a folder), before the graph starts."""
    if getattr(args, "record", None):
        output_file("--record", args.record, (".mcap",))
    if getattr(args, "run_dir", None):
        output_dir("--run-dir", args.run_dir)
