"""Putting a finished file in place: a reader, or a machine that loses power, sees the old file or the new one
whole, never a part of it."""

from __future__ import annotations

import os
import secrets
from pathlib import Path

PARTIAL = ".partial"  # marks a temporary file (left behind only if the process was killed outright)


def temp_path(final: str | Path) -> Path:
    """A fresh temporary name beside ``final`` (``.<stem>-<hex>.partial<suffix>``), hidden and recognisable."""
    final = Path(final)
    stem, suffix = os.path.splitext(final.name)
    return final.parent / f".{stem}-{secrets.token_hex(4)}{PARTIAL}{suffix}"


def create_new(path: str | Path) -> int:
    """Create the file ``path`` (it must not exist) and return its descriptor for writing. Its mode is what
    open() gives, 0666 less the umask (tempfile.mkstemp's 0600 would make every output private)."""
    return os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)


def replace_durably(tmp: str | Path, final: str | Path) -> None:
    """Rename the complete file ``tmp`` (in ``final``'s folder) to ``final``, after its data reached the disk.

    Without the fsync, a crash soon after the rename can leave ``final`` empty on some file systems: the rename
    is journalled before the data. The folder is synced after, so the rename itself survives too.
    """
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, final)
    try:
        fd = os.open(Path(final).parent, os.O_RDONLY)
    except OSError:  # a folder that cannot be opened (some platforms): the rename is still atomic
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
