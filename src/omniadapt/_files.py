"""Putting a finished file in place: a reader, or a machine that loses power, sees the old file or the new one
whole, never a part of it."""

from __future__ import annotations

import os
from pathlib import Path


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
