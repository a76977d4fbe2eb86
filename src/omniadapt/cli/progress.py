"""Progress of a command's stages on stderr (tqdm): drawn only on a terminal, and only once a job has run a second."""

from __future__ import annotations

import sys

from tqdm import tqdm


def stages(total: int, *, file=None, delay: float = 1.0) -> tqdm:
    """A bar of ``total`` stages; ``bar.set_postfix_str(label); bar.update()`` after each. ``disable=None`` is
    tqdm's "only on a TTY": nothing is written to a pipe or a file."""
    return tqdm(total=total, file=file if file is not None else sys.stderr, disable=None, delay=delay, leave=False,
                unit="stage", dynamic_ncols=True, bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} {postfix}")


def advance(bar: tqdm, label: str) -> None:
    bar.set_postfix_str(label, refresh=False)
    bar.update()
