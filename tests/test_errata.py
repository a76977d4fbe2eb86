"""docs/errata.md, the project's own list of where the code departs from the printed paper: every "ERRATA n"
cited in the repository is an item there, every test it names exists, and no file points to an errata outside the
repository. Also the items that no other test file checks."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ERRATA = ROOT / "docs" / "errata.md"
CITING = ("src", "docs", "tests", "studies", "benchmarks", "examples", "README.md")


def _items() -> dict[int, str]:
    """Item number -> its text (from its bold heading to the next)."""
    text = ERRATA.read_text()
    heads = list(re.finditer(r"^\*\*ERRATA (\d+)\.", text, flags=re.M))
    return {int(m.group(1)): text[m.start():(heads[i + 1].start() if i + 1 < len(heads) else len(text))]
            for i, m in enumerate(heads)}


def _files():
    for name in CITING:
        path = ROOT / name
        for f in [path] if path.is_file() else sorted(path.rglob("*")):
            if f.is_file() and f.suffix in (".py", ".md", ".toml", ".c", ".h") and "__pycache__" not in f.parts:
                yield f


def test_items_are_numbered_1_to_n_with_a_test_line():
    items = _items()
    assert list(items) == list(range(1, len(items) + 1)) and len(items) >= 16
    for n, text in items.items():
        assert "Tests:" in text, f"ERRATA {n} names no test (say 'none' and why)"


def test_every_cited_item_exists():
    items = _items()
    for f in _files():
        for m in re.finditer(r"\bERRATA (\d+)((?:\s*(?:,|and)\s*\d+)*)", f.read_text(errors="replace")):
            for n in [m.group(1), *re.findall(r"\d+", m.group(2))]:
                assert int(n) in items, f"{f.relative_to(ROOT)} cites ERRATA {n}, which docs/errata.md lacks"
    notation = (ROOT / "docs" / "notation.md").read_text()
    for n in re.findall(r"\bE(\d+)\b", notation):
        assert int(n) in items, f"docs/notation.md cites E{n}"


def test_no_file_points_outside_the_repository_for_the_errata():
    for f in _files():
        if f == Path(__file__):
            continue
        assert "shared/paper/ERRATA" not in f.read_text(errors="replace"), f.relative_to(ROOT)


def test_every_test_named_by_the_errata_exists():
    named = re.findall(r"`(test_\w+\.py)::(test_\w+)`", ERRATA.read_text())
    assert len(named) > 30
    defined: dict[str, set[str]] = {}
    for file, test in named:
        if file not in defined:
            tree = ast.parse((ROOT / "tests" / file).read_text())
            defined[file] = {node.name for node in tree.body if isinstance(node, ast.FunctionDef)}
        assert test in defined[file], f"docs/errata.md names {file}::{test}, which does not exist"


def test_section4_switching_width_is_0_1():
    """ERRATA 11: Section IV's garbled "delta = 0.08m 0.1" is delta = 0.1, in the gains and in the paper's
    scenario file."""
    from omniadapt import paper_controller, paper_gains
    from omniadapt.scenario import load_scenario

    assert paper_gains().delta == 0.1 and paper_controller().gains.delta == 0.1
    assert load_scenario(ROOT / "examples" / "paper.toml").controller.gains.delta == 0.1
