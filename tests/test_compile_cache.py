"""The Numba cache is keyed by each compiled module's own dependencies (omniadapt._numba_cache): an edit of a source
a kernel does not depend on keeps its cached machine code, an edit of one it depends on (another module's kernels,
a dataclass whose fields define a layout) recompiles it. Checked on a copy of the package, nothing compiled."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from omniadapt import _numba_cache
from omniadapt.fast import kernels, loops

COMPILED = ("fast/kernels.py", "fast/loops.py", "fast/soa.py", "fast/soa_step.py", "fast/vecmath.py")


@pytest.fixture
def package(tmp_path) -> Path:
    """A copy of the package's sources, to edit."""
    root = tmp_path / "omniadapt"
    shutil.copytree(_numba_cache.PACKAGE, root, ignore=shutil.ignore_patterns("__pycache__", "*.so"))
    return root


def keys(root: Path, modules=COMPILED) -> dict[str, str]:
    return {m: _numba_cache.key(_numba_cache.dependencies(root / m, root), root) for m in modules}


def edit(path: Path) -> None:
    path.write_text(path.read_text() + "\n# an edit\n")


def test_an_edit_of_one_controller_keeps_the_kernels_cache(package):
    """pid.py: no compiled module depends on it (the kernels import the adaptive laws' dataclasses, not the PID's),
    so none recompiles; the modules that do import it (the registry, ControllerStep) change key."""
    before = keys(package, (*COMPILED, "fast/registry.py", "fast/step.py"))
    edit(package / "controllers" / "pid.py")
    after = keys(package, (*COMPILED, "fast/registry.py", "fast/step.py"))
    assert {m: after[m] for m in COMPILED} == {m: before[m] for m in COMPILED}
    assert after["fast/registry.py"] != before["fast/registry.py"] and after["fast/step.py"] != before["fast/step.py"]


@pytest.mark.parametrize(("edited", "recompiled", "kept"), [
    # the trap of Numba's own per-file check: loops.py's machine code inlines kernels.py's functions
    ("fast/kernels.py", {"fast/kernels.py", "fast/loops.py", "fast/soa.py", "fast/soa_step.py"}, {"fast/vecmath.py"}),
    # AdaptiveGains' fields define the adaptive layout (kernels.ADAPTIVE), followed through controllers/__init__
    ("controllers/gains.py", {"fast/kernels.py", "fast/loops.py"}, {"fast/vecmath.py"}),
    ("model/robot.py", {"fast/kernels.py", "fast/soa.py"}, {"fast/vecmath.py"}),
    ("fast/vecmath.py", {"fast/vecmath.py", "fast/soa_step.py", "fast/soa.py"}, {"fast/kernels.py", "fast/loops.py"}),
])
def test_an_edit_of_a_dependency_recompiles_what_depends_on_it(package, edited, recompiled, kept):
    before = keys(package)
    edit(package / edited)
    after = keys(package)
    assert all(after[m] != before[m] for m in recompiled), {m: after[m] == before[m] for m in recompiled}
    assert all(after[m] == before[m] for m in kept)


def test_the_kernels_are_cached_under_their_own_key():
    """The locator is installed: a kernel's cache folder is named after its module's dependency key."""
    for module, fn in ((kernels, kernels.plant_rhs), (loops, loops.sampled_chunk)):
        folder = Path(fn._cache._cache_path).parent
        deps = _numba_cache.dependencies(Path(module.__file__))
        assert folder == _numba_cache.cache_base() / f"omniadapt-{_numba_cache.key(deps)}"


def test_a_generated_function_depends_on_what_it_closes_over(tmp_path):
    """A driver made by a factory (a closure over compiled functions) depends on their modules as well as on its
    own; a function that neither lies in omniadapt nor uses it is left to Numba's own locators."""
    def factory(inner):
        def driver(x):
            return inner(x)
        return driver

    driver = factory(kernels.plant_rhs)
    assert Path(kernels.__file__).resolve() in _numba_cache._function_files(driver)
    assert _numba_cache.cache_path(driver, __file__) is not None
    foreign = tmp_path / "foreign.py"
    foreign.write_text("import math\n\ndef f(x):\n    return math.sin(x)\n")
    assert _numba_cache.cache_path(factory(len), str(foreign)) is None
