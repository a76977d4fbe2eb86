"""The Numba cache is keyed by each compiled module's own dependencies (omniadapt._numba_cache), and the drivers
also by their family's digest (fast/dispatch: the declaring modules of its laws and references, with what those
import): an edit of a source a kernel does not depend on keeps its cached machine code, an edit of one it depends
on (another module's kernels, a dataclass whose fields define a layout, a law the drivers inline) recompiles it.
Checked on a copy of the package, nothing compiled."""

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


# The modules whose dependency closures make the package family's digest (dispatch._module_digest): every
# declaring module of a law or reference with a compiled form.
DECLARING = ("controllers/adaptive_kernels.py", "controllers/oracle_kernels.py", "controllers/pid_kernels.py",
             "reference_kernels.py")


def keys(root: Path, modules=COMPILED) -> dict[str, str]:
    return {m: _numba_cache.key(_numba_cache.dependencies(root / m, root), root) for m in modules}


def family_digest(root: Path) -> str:
    """What the package family's literal hashes, from the sources at ``root``: a change recompiles every driver."""
    return "".join(keys(root, DECLARING).values())


def edit(path: Path) -> None:
    path.write_text(path.read_text() + "\n# an edit\n")


def test_an_edit_of_one_law_keeps_the_plant_kernels_and_recompiles_the_drivers(package):
    """pid.py: the plant's kernels and vecmath do not depend on it, so they keep their cache; its compiled form
    (pid_kernels.py, which reads pid_layout) does, so the package family's digest changes and the drivers, which
    inline every law of the family, recompile (the price of one set of loops for all the package's laws: about a
    minute of CPU, where an edit of one law recompiling only that law would need a set of loops per law)."""
    before, digest = keys(package, (*COMPILED, "fast/registry.py", "fast/step.py")), family_digest(package)
    edit(package / "controllers" / "pid.py")
    after = keys(package, (*COMPILED, "fast/registry.py", "fast/step.py"))
    assert {m: after[m] for m in ("fast/kernels.py", "fast/vecmath.py")} == {
        m: before[m] for m in ("fast/kernels.py", "fast/vecmath.py")}
    assert family_digest(package) != digest
    assert after["fast/registry.py"] != before["fast/registry.py"]


def test_an_edit_outside_the_compiled_path_keeps_every_key(package):
    """A module no kernel, driver or law's compiled form depends on (the presentation layer) keeps them all."""
    before, digest = keys(package, (*COMPILED, "fast/registry.py", "fast/step.py")), family_digest(package)
    edit(package / "plots.py")
    assert keys(package, (*COMPILED, "fast/registry.py", "fast/step.py")) == before
    assert family_digest(package) == digest


@pytest.mark.parametrize(("edited", "recompiled", "kept"), [
    # the trap of Numba's own per-file check: loops.py's machine code inlines kernels.py's functions
    ("fast/kernels.py", {"fast/kernels.py", "fast/loops.py", "fast/soa.py", "fast/soa_step.py"}, {"fast/vecmath.py"}),
    # AdaptiveGains' fields define the adaptive layout (adaptive_kernels.LAYOUT), which sizes the SoA rows
    # (soa_layout reads the declarations); the scalar loops see it through the family digest (test above)
    ("controllers/gains.py", {"fast/soa.py", "fast/soa_step.py"}, {"fast/vecmath.py", "fast/kernels.py"}),
    ("model/robot.py", {"fast/kernels.py", "fast/soa.py"}, {"fast/vecmath.py"}),
    ("fast/vecmath.py", {"fast/vecmath.py", "fast/soa_step.py", "fast/soa.py"}, {"fast/kernels.py", "fast/loops.py"}),
])
def test_an_edit_of_a_dependency_recompiles_what_depends_on_it(package, edited, recompiled, kept):
    before, digest = keys(package), family_digest(package)
    edit(package / edited)
    after = keys(package)
    assert all(after[m] != before[m] for m in recompiled), {m: after[m] == before[m] for m in recompiled}
    assert all(after[m] == before[m] for m in kept)
    if edited == "controllers/gains.py":  # the adaptive laws' compiled form reads the layout: the drivers recompile
        assert family_digest(package) != digest


def test_the_kernels_are_cached_under_their_own_key():
    """The locator is installed: a kernel's cache folder is named after its module's dependency key."""
    from omniadapt import paper_controller, paper_reference
    from omniadapt.fast.registry import controller_kernel, reference_kernel

    family = controller_kernel(paper_controller())[0].family, reference_kernel(paper_reference())[0].family
    for module, fn in ((kernels, kernels.plant_rhs), (loops, loops.loops_for(*family).sampled_chunk)):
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
