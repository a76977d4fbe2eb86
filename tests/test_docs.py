"""The documentation site's promises that a test can check without building it: every public module has its API
page, and every public docstring's parameters agree with the signature (numpydoc validation). The build itself,
with warnings as errors, runs in CI after the suite (.ci/run)."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import runpy
from pathlib import Path

import pytest

numpydoc_validate = pytest.importorskip("numpydoc.validate", reason="the docs extra (numpydoc) is not installed")

import omniadapt  # noqa: E402

CONF = runpy.run_path(str(Path(__file__).resolve().parents[1] / "docs" / "conf.py"), run_name="conf")
PUBLIC_MODULES = CONF["PUBLIC_MODULES"]
public_names = CONF["public_names"]

# Subpackages with an __all__ that get no page of their own, and why.
NOT_DOCUMENTED = {
    "omniadapt.analysis": "the studies' helpers (Theorem 1 pointwise, the sensitivity study): used by studies/",
    "omniadapt.interop": "a namespace: its one module, omniadapt.interop.control, has the page",
    "omniadapt.cli": "the command line: `omniadapt --help` and the tutorials document it, not an API",
}

# The numpydoc checks that compare a docstring with its signature.
SIGNATURE_CHECKS = {"PR01", "PR02", "PR03", "PR10"}

# Public names whose docstrings knowingly depart from a check, and why.
EXCEPTIONS: dict[tuple[str, str], str] = {
    ("omniadapt.simulation.Stop", "PR01"): "an IntEnum: its signature is the Enum functional API's (value, names, "
                                           "module, qualname, type, start, boundary), not a constructor to document",
}


def _subpackages() -> list[str]:
    return [f"omniadapt.{info.name}" for info in pkgutil.iter_modules(omniadapt.__path__)
            if info.ispkg and not info.name.startswith("_")]


def test_every_public_subpackage_has_an_api_page_or_a_stated_reason() -> None:
    missing = [name for name in _subpackages()
               if name not in NOT_DOCUMENTED and not any(m == name or m.startswith(name + ".") for m in PUBLIC_MODULES)]
    assert not missing, f"give these an API page (PUBLIC_MODULES in docs/conf.py) or a reason here: {missing}"


def test_every_public_module_declares_what_it_exports() -> None:
    for module_name in PUBLIC_MODULES:
        module = importlib.import_module(module_name)
        assert hasattr(module, "__all__"), f"{module_name} has no __all__: its API page would be empty"
        for name in module.__all__:
            assert hasattr(module, name), f"{module_name}.__all__ names {name!r}, which it does not define"


def _documented() -> list[str]:
    out = []
    for module_name in PUBLIC_MODULES:
        module = importlib.import_module(module_name)
        for name in public_names(module_name):
            obj = getattr(module, name)
            if inspect.isclass(obj) or inspect.isfunction(obj):
                out.append(f"{module_name}.{name}")
    return out


@pytest.mark.parametrize("qualname", _documented())
def test_docstring_parameters_agree_with_the_signature(qualname: str) -> None:
    result = numpydoc_validate.validate(qualname)
    errors = [f"{code}: {message}" for code, message in result["errors"]
              if code in SIGNATURE_CHECKS and (qualname, code) not in EXCEPTIONS]
    assert not errors, f"{qualname}: " + "; ".join(errors)
