"""One way to print a value in the tables and messages the tool writes (terminal, Markdown)."""

from __future__ import annotations

import math

LONG_INT_BITS = 64  # an integer beyond this (about 20 digits) is shown by its length, not spelled out


def fmt(v) -> str:
    """None as "-", floats to 3 significant digits, lists joined by "/"."""
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.3g}"
    if isinstance(v, (list, tuple)):
        return "/".join("-" if x is None else f"{x:.2g}" for x in v)
    return str(v)


def short_int(value: int) -> str:
    """``value`` in decimal, or "<an integer of N digits>" when it is longer than about 20 digits (a 400-digit
    number must not fill the terminal; str() of a huge one may even be refused)."""
    if value.bit_length() <= LONG_INT_BITS:
        return str(value)
    digits = int((value.bit_length() - 1) * math.log10(2)) + 1
    digits += abs(value) >= 10**digits
    return f"{'-' if value < 0 else ''}<an integer of {digits} digits>"


def printable(text: str) -> str:
    """``text`` with every character a terminal would act on or hide (newlines, escapes, other controls, bidi
    overrides, lone surrogates of undecodable bytes) written as its Python escape: a path that holds them is
    shown as it is, on one line, and cannot recolour or rewrite the terminal."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)
