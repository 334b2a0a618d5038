"""The one check of an input file a user names (a scenario, a bag, an image, a run's store).

A path may be anything: a folder, a FIFO (``open`` would block until a writer comes), ``/dev/zero``
(endless bytes). ``open_regular`` opens it without blocking and keeps it only if it is a regular
file, so each reader turns the refusal into its own one-line message instead of a traceback or a hang.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import IO


class NotAFile(ValueError):
    """``path`` exists but is not a regular file; ``kind`` says what it is ("a folder", "a FIFO", ...)."""

    def __init__(self, path: str | os.PathLike, kind: str):
        super().__init__(f"{path} is {kind}, not a regular file")
        self.path, self.kind = Path(path), kind


def kind_of(mode: int) -> str:
    """What a non-regular file is, as a message names it."""
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def open_regular(path: str | os.PathLike) -> IO[bytes]:
    """``path`` opened for binary reading if it is a regular file, else NotAFile (without blocking
    on a FIFO: O_NONBLOCK); OSError as ``os.open`` raises it (missing, no permission)."""
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        raise NotAFile(path, kind_of(mode))
    return os.fdopen(fd, "rb")
