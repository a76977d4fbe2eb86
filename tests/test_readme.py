"""Every code block of README.md runs as written, so that a snippet that breaks fails the suite.

The blocks are found by a Markdown parser (fenced and indented blocks alike); a block added later runs
automatically, by its language:

- shell (``bash``, ``sh``, ``console``, or an indented block of commands): run by ``bash -e`` in a temporary
  folder holding a copy of the repository's example files, with ``omniadapt`` and ``python`` on the PATH meaning
  this interpreter and this checkout's package. Square-bracketed options (``[--overwrite]``) are the README's
  notation for optional arguments and are left out. A ``pip install`` is not re-run: it is the set-up of the very
  environment the suite runs in (installing again would change it mid-run, and needs the network); the rest of
  its line runs. Campaign files are shrunk in the copy (1-s runs; fewer draws, except on a grid) so that a
  campaign block runs every command as written in seconds instead of minutes; the draws kept are enough for
  every ``--draw`` the block names.
- python (``python``, or an indented block that parses as Python): run by this interpreter in the same kind of
  folder.
- C (``c``): compiled with the flags the README promises, against the header exported for the proposed law, with
  the firmware's own I/O functions declared.

A command or block that cannot run as written is listed in SKIP with the reason, matched by a text it contains
(a shell line is left out of its block, the other lines still run; a block of another language is skipped whole).
Any other block without a runnable language fails here, so a new one is never skipped silently.
"""

from __future__ import annotations

import ast
import os
import re
import shlex
import shutil
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest
import tomli_w
from markdown_it import MarkdownIt

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
TIMEOUT = 900  # s per block: a bound on a hung command (a block takes seconds), not a speed check

# A text that occurs in a shell line (or in a block of another language) -> why it does not run here.
SKIP = {
    "python -m pytest -q": "the test suite itself (after its pip install, which is never re-run): running it from "
                           "inside the suite would recurse",
    "--executor dask [--scheduler": "a template: CAMPAIGN.toml and DIR are placeholders for the user's files, and "
                                    "the scheduler address is the user's cluster; the Dask executor is tested in "
                                    "tests/test_campaign_dask.py",
    "src/omniadapt/": "not code: the layout of the source tree",
    "python -m sphinx": "the documentation site's build: CI runs exactly this command after the suite (.ci/run), "
                        "with warnings as errors",
}
SHELL_LANGS, PYTHON_LANGS = {"bash", "sh", "shell", "console"}, {"python", "py", "python3"}
SHELL_COMMANDS = {"omniadapt", "python", "pip", "cd", "ls", "cc", "export"}
C_PRELUDE = """#include "oa_controller.h"
void read_pose_and_velocity(double x[6]);
void trajectory(double t, double ref[9]);
void set_motor_voltages(const double u[3]);
void wait_for_tick(void);
void control_loop(double T);
void control_loop(double T)
{
    long k;
"""
C_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-fsyntax-only"]  # the README's promise


@dataclass(frozen=True)
class Block:
    line: int  # first line of the block in README.md
    lang: str  # "shell", "python", "c", or the fence's own word
    text: str

    @property
    def id(self) -> str:
        first = next((ln.strip() for ln in self.text.splitlines() if ln.strip()), "")
        return f"line{self.line}-{self.lang or 'text'}-{first[:40]}"


def _language(info: str, text: str) -> str:
    word = info.split()[0].lower() if info.strip() else ""
    if word in SHELL_LANGS:
        return "shell"
    if word in PYTHON_LANGS:
        return "python"
    if word or not text.strip():
        return word
    commands = [ln.split()[0] for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if commands and all(c in SHELL_COMMANDS for c in commands):
        return "shell"
    try:
        ast.parse(text)
        return "python"
    except SyntaxError:
        pass
    if re.search(r";\s*(/\*.*\*/)?\s*$", text, flags=re.M) and "{" in text:  # statements and braces
        return "c"
    return ""


def readme_blocks() -> list[Block]:
    tokens = MarkdownIt("commonmark").parse(README.read_text())
    return [Block(line=t.map[0] + 1, lang=_language(t.info if t.type == "fence" else "", t.content), text=t.content)
            for t in tokens if t.type in ("fence", "code_block")]


BLOCKS = readme_blocks()


def _skip_reason(block: Block) -> str | None:
    """Why the whole block does not run (a shell block: when none of its commands is left to run)."""
    if block.lang == "shell":
        left = [ln for ln in _shell_lines(block.text) if ln.strip() and not ln.lstrip().startswith("#")]
        if left:
            return None
    return next((why for key, why in SKIP.items() if key in block.text), None)


def test_shrunk_campaign_files_are_still_valid(tmp_path):
    """Every campaign file the README's blocks may name parses after shrinking (a grid keeps its points)."""
    from omniadapt.campaign import load_campaign

    work, _ = _workspace(tmp_path, Block(line=0, lang="shell", text="--draw 17"))
    for path in sorted((work / "examples" / "campaigns").glob("*.toml")):
        campaign = load_campaign(path)
        assert campaign.normalized["simulation"]["t_final"] <= 1.0 and campaign.n_runs <= 400, path.name


def test_the_readme_has_the_blocks_it_had_and_every_skip_is_used():
    """The parser sees the README's blocks (shell, python, C and the layout), and every SKIP entry still names a
    block (a stale entry would hide nothing, but would mislead)."""
    langs = {b.lang for b in BLOCKS}
    assert {"shell", "python", "c"} <= langs and len(BLOCKS) >= 10
    for key in SKIP:
        assert any(key in b.text for b in BLOCKS), f"SKIP entry {key!r} matches no README block"


def _workspace(tmp_path: Path, block: Block) -> tuple[Path, dict]:
    """A folder with a copy of examples/ (campaigns shrunk) and an environment whose omniadapt and python are
    this interpreter with this checkout's package."""
    from omniadapt.campaign import load_campaign

    work = tmp_path / "work"
    shutil.copytree(ROOT / "examples", work / "examples")
    draws = [int(d) for d in re.findall(r"--draw\s+(\d+)", block.text)]
    for path in (work / "examples" / "campaigns").glob("*.toml"):
        spec = tomllib.loads(path.read_text())
        if "runs" in spec:  # a grid campaign has as many runs as grid points: its grid is kept
            spec["runs"] = min(spec["runs"], max([*draws, 1]) + 1)
            if spec.get("sampling", {}).get("method") == "saltelli":  # N x (D + 2) runs: N = 2 base points
                dims = len(load_campaign(path).parameters) + 2
                spec["runs"] = dims * max(2, -(-spec["runs"] // dims))
        sim = spec.setdefault("simulation", {})
        sim["t_final"] = min(float(sim.get("t_final", 60.0)), 1.0)
        if "tune" in spec:  # a gain search: three candidates
            spec["tune"]["trials"] = min(spec["tune"]["trials"], 3)
        path.write_text(tomli_w.dumps(spec))
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for name, exe in (("omniadapt", f"{shlex.quote(sys.executable)} -m omniadapt"),
                      ("python", shlex.quote(sys.executable))):
        (bin_dir / name).write_text(f'#!/bin/sh\nexec {exe} "$@"\n')
        (bin_dir / name).chmod(0o755)
    env = dict(os.environ, PATH=f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}", MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join([str(ROOT / "src"), *filter(None, [os.environ.get("PYTHONPATH")])]))
    return work, env


def _shell_lines(text: str) -> list[str]:
    """The block's commands without the pip set-up, the SKIP lines and the optional [--arguments]."""
    lines = []
    for line in text.splitlines():
        parts = [p for p in line.split("&&") if not re.match(r"\s*(python\s+-m\s+)?pip\s+install\b", p)]
        line = "&&".join(parts)
        if any(key in line for key in SKIP):
            continue
        lines.append(re.sub(r"\s\[-[^\]]*\]", "", line))
    return lines


def _run(cmd: list[str], work: Path, env: dict, what: Block) -> None:
    proc = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, (f"README block at line {what.line} exits {proc.returncode}:\n{what.text}\n"
                                  f"stderr: {proc.stderr[-3000:]}")


@pytest.mark.parametrize("block", BLOCKS, ids=lambda b: b.id)
def test_readme_block_runs_as_written(block, tmp_path):
    why = _skip_reason(block)
    if why is not None:
        pytest.skip(why)
    assert block.lang in ("shell", "python", "c"), (
        f"README block at line {block.line} has no runnable language ({block.lang or 'none'}): tag its fence "
        "(bash, python, c) or list it in SKIP with the reason")
    work, env = _workspace(tmp_path, block)
    if block.lang == "shell":
        (work / "block.sh").write_text("\n".join(_shell_lines(block.text)) + "\n")
        _run(["bash", "-e", "block.sh"], work, env, block)
    elif block.lang == "python":
        (work / "block.py").write_text(block.text)
        _run([sys.executable, "block.py"], work, env, block)
    else:
        cc = shutil.which("cc")
        if cc is None:
            pytest.skip("no C compiler (cc) on this machine")
        from omniadapt import paper_controller
        from omniadapt.export import export_c

        export_c(paper_controller(), work / "firmware")
        body = "\n".join("    " + ln for ln in block.text.splitlines())
        (work / "firmware" / "readme_block.c").write_text(C_PRELUDE + body + "\n}\n")
        _run([cc, *C_FLAGS, "readme_block.c"], work / "firmware", env, block)
