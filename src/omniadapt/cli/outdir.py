"""The output folder of a command: checked before any work, written atomically, rolled back on failure.

Each file is written to a temporary name in the same folder (``.<stem>-<hex>.partial<suffix>``) and renamed into
place with :func:`os.replace`, so a reader never sees a half-written file; ``summary.json`` comes last, so its
presence marks a complete run. If the command fails or is interrupted part-way, the files it already wrote are
removed again: the folder holds a whole run or none of it. A folder that holds an earlier run is refused unless
``overwrite``, which first removes omniadapt's own files (and nothing else) so that no stale file survives.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from pathlib import Path

from .._files import PARTIAL, create_new, replace_durably, temp_path
from .._interrupt import checkpoint, held

FIGURE_EXTS = ("png", "pdf")


def figure_files(*stems: str) -> tuple[str, ...]:
    return tuple(f"{stem}.{ext}" for stem in stems for ext in FIGURE_EXTS)


#: What each command writes. reproduce's CSVs are named after the keys of reproduce.section4_controllers.
SIMULATE_FILES = ("run.csv", *figure_files("errors", "voltages", "path"), "run.gif", "summary.json")
SECTION4_NAMES = ("proposed", "pure_adaptive", "certainty_equivalence", "oracle", "pid")
REPRODUCE_FILES = (*(f"{name}.csv" for name in SECTION4_NAMES), *figure_files("fig3", "fig4", "fig5", "path",
                                                                              "comparison"),
                   "proposed.gif", "summary.json")
#: reproduce --plant mujoco: the runs of reproduce.reproduce_mujoco, one CSV each, and plants.png/pdf.
MUJOCO_RUNS = ("mujoco_proposed", "mujoco_pure_adaptive", "analytic_proposed")
REPRODUCE_MUJOCO_FILES = (*(f"{name}.csv" for name in MUJOCO_RUNS), *figure_files("fig3", "fig4", "fig5", "path",
                                                                                 "plants"),
                          "proposed.gif", "summary.json")
#: omniadapt's own files: the only ones --overwrite removes (a folder may hold a run of either command).
OWN_FILES = tuple(dict.fromkeys((*SIMULATE_FILES, *REPRODUCE_FILES, *REPRODUCE_MUJOCO_FILES)))


class OutputError(Exception):
    """An output folder or file that cannot be used: the message names it (exit status 2)."""


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


_opened: list[OutputFolder] = []  # every folder of this process, oldest first: see roll_back_since


def folders_opened() -> int:
    """How many output folders this process has opened: a mark for :func:`roll_back_since`."""
    return len(_opened)


def roll_back_since(mark: int) -> None:
    """Take back the runs of the folders opened since ``mark``, also those that closed whole: a command
    interrupted after its last file (while it prints its table) leaves no file either, as its message says."""
    for folder in reversed(_opened[mark:]):
        folder.rollback()
    del _opened[mark:]


def check_out(out: str | os.PathLike) -> Path:
    """``out`` as a Path, if it can be an output folder: not empty, not a file, not a dangling symbolic link."""
    if str(out) == "":
        raise OutputError("--out '': give a folder name (--out . is the current folder)")
    path = Path(out)
    if path.is_symlink() and not path.exists():
        raise OutputError(f"--out {path}: is a symbolic link to {os.readlink(path)}, which does not exist; create "
                          "that folder, remove the link, or choose another folder")
    if path.exists() and not path.is_dir():
        raise OutputError(f"--out {path}: is a file, not a folder")
    return path


def check_writable(folder: Path) -> None:
    """OutputError unless a file can be created in the existing ``folder``: the only reliable test (os.access
    says yes to root on a read-only mount). The message names the folder, not the probe."""
    probe = temp_path(folder / "omniadapt-probe")
    try:
        try:
            os.close(create_new(probe))
        finally:
            try:
                probe.unlink(missing_ok=True)
            except OSError:  # a read-only file system refuses even to remove what is not there
                pass
    except OSError as exc:
        raise OutputError(f"--out {folder}: cannot write there ({_reason(exc)})") from None


class OutputFolder:
    """Use as ``with OutputFolder(out, overwrite=...) as folder: ... folder.write(name, writer)``.

    The constructor does every check that needs no result (``out`` empty, a file, not creatable, not writable, an
    earlier run without ``overwrite``), so that a bad ``--out`` is reported before the simulation starts.
    """

    def __init__(self, out: str | os.PathLike, *, overwrite: bool = False, own: Iterable[str] = OWN_FILES) -> None:
        self.path = check_out(out)
        self.overwrite = overwrite
        self.own = tuple(own)
        self.written: list[Path] = []
        self.created = False
        self._cleared = False
        self._temps: set[Path] = set()  # named before they are created, so no interrupt can orphan one
        earlier = self.earlier_run()
        if earlier and not overwrite:
            shown = ", ".join(earlier[:3]) + (", ..." if len(earlier) > 3 else "")
            raise OutputError(f"--out {self.path}: holds an earlier run ({shown}); pass --overwrite to replace it, "
                              "or choose another folder")
        _opened.append(self)  # from here an interrupt, even one after the `with`, takes back what was made
        if not self.path.exists():
            self.created = True  # before mkdir: an interrupt right after it still removes the folder
            try:
                self.path.mkdir(parents=True)
            except OSError as exc:
                self.created = False
                raise OutputError(f"--out {self.path}: cannot create the folder ({_reason(exc)})") from None
        try:
            check_writable(self.path)
        except BaseException:  # also Ctrl-C, before the caller's `with` could roll anything back
            self._remove_if_created()
            raise

    def earlier_run(self) -> list[str]:
        """Names of omniadapt's files (and left-over temporary files) already in the folder."""
        if not self.path.is_dir():
            return []
        found = [name for name in self.own if (self.path / name).is_file()]
        return found + sorted(p.name for p in self.path.glob(f".*{PARTIAL}*") if p.is_file())

    def clear_earlier_run(self) -> None:
        """With ``overwrite``, remove the earlier run's files (only omniadapt's own) before the first new one."""
        if self._cleared:
            return
        self._cleared = True
        for name in self.earlier_run():
            try:
                (self.path / name).unlink()
            except FileNotFoundError:
                pass
            except OSError as exc:
                raise OutputError(f"cannot remove {self.path / name} of the earlier run ({_reason(exc)})") from None

    def write(self, name: str, writer: Callable[[Path], object]) -> Path | None:
        """``writer(tmp)`` writes the file at a temporary path; it is then renamed to ``name`` (unless the writer
        returns False: nothing to keep, and None is returned). On any failure the temporary file is removed; an
        OSError (a full disk, ...) becomes an OutputError naming the file."""
        checkpoint()  # a Ctrl-C swallowed by a callback during the work before this file stops the run here
        self.clear_earlier_run()
        final = self.path / name
        tmp = temp_path(final)
        self._temps.add(tmp)
        try:
            os.close(create_new(tmp))
            if writer(tmp) is False:
                return None
            self.written.append(final)  # before the rename: an interrupt right after it still rolls it back
            replace_durably(tmp, final)
        except OSError as exc:
            raise OutputError(f"cannot write {final}: {_reason(exc)}") from None
        finally:
            tmp.unlink(missing_ok=True)  # gone already if renamed
            self._temps.discard(tmp)
        return final

    def rollback(self) -> None:
        """Remove what this run wrote (and the folder, if this run created it and it is empty)."""
        for path in [*reversed(self.written), *self._temps]:
            path.unlink(missing_ok=True)
        self.written.clear()
        self._temps.clear()
        self._remove_if_created()

    def _remove_if_created(self) -> None:
        if self.created:
            try:
                self.path.rmdir()  # only if empty: never removes anything else
            except OSError:
                pass

    def __enter__(self) -> OutputFolder:
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is None:
            return False
        with held():  # a second Ctrl-C must not cut the clean-up short
            self.rollback()
        return False
