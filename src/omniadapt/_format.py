"""One way to print a value in the tables the tool writes (terminal, Markdown)."""

from __future__ import annotations


def fmt(v) -> str:
    """None as "-", floats to 3 significant digits, lists joined by "/"."""
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.3g}"
    if isinstance(v, (list, tuple)):
        return "/".join("-" if x is None else f"{x:.2g}" for x in v)
    return str(v)
