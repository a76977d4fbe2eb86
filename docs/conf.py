"""Sphinx configuration of omniadapt's documentation site.

Build it with ``python -m sphinx -W --keep-going -n -b html docs docs/_build/html`` (the test extra has what it
needs). The API pages are generated at every build from each public module's ``__all__``, so a new public name gets
its page without anyone editing a list.
"""

from __future__ import annotations

import importlib
import os
import pkgutil
import re
import sys
import types
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT / "src"))
os.environ.setdefault("MPLBACKEND", "Agg")

import omniadapt  # noqa: E402

project = "omniadapt"
author = "the omniadapt developers"
copyright = "2026, the omniadapt developers"
release = omniadapt.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
templates_path = ["_templates"]
exclude_patterns = ["_build", "figures", "gallery/*.ipynb", "gallery/*.py", "gallery/*.zip", "gallery/*.json"]
nitpicky = True

# The public modules and what the API reference shows of each: every name of its __all__.
PUBLIC_MODULES = {
    "omniadapt": "Robots, controllers, references and simulation",
    "omniadapt.model": "The robot of Section II: kinematics, dynamics, motors, the regressor",
    "omniadapt.controllers": "The laws of Section III and the baselines",
    "omniadapt.simulation": "Simulation: options, results, metrics",
    "omniadapt.plants": "Plants: the analytic model and the contact-rich MuJoCo robot",
    "omniadapt.campaign": "Campaigns: uncertainty studies with a resumable store and a report",
    "omniadapt.export": "C99 export of a controller",
    "omniadapt.interop.control": "python-control systems",
    "omniadapt.fast": "The compiled real-time step",
}


def public_names(module_name: str) -> list[str]:
    """The names a module's page documents: its ``__all__``, less dunders and, below the top level, less what
    ``omniadapt`` itself exports (documented once, under its shortest name)."""
    module = importlib.import_module(module_name)
    top = set() if module_name == "omniadapt" else set(omniadapt.__all__)
    return [name for name in module.__all__ if not name.startswith("__") and name not in top]


def _write_api_pages(app=None, config=None) -> None:
    """docs/api/: one page per public module, listing every public name for autosummary to document."""
    api = DOCS / "api"
    api.mkdir(exist_ok=True)
    index = ["API reference", "=============", "", ".. toctree::", "   :maxdepth: 1", ""]
    for module_name, title in PUBLIC_MODULES.items():
        index.append(f"   {module_name}")
        lines = [f"``{module_name}``: {title}", "=" * (len(module_name) + len(title) + 6), "",
                 f".. automodule:: {module_name}", "   :no-members:", "",
                 f".. currentmodule:: {module_name}", "", ".. autosummary::", "   :toctree: generated",
                 "   :nosignatures:", ""]
        names = public_names(module_name)
        module = importlib.import_module(module_name)
        aliases = [name for name in names if isinstance(getattr(module, name), types.GenericAlias)]
        lines += [f"   {name}" for name in names if name not in aliases]
        for name in aliases:  # a type alias: autosummary cannot sign it, so it is declared here with its #: comment
            where = getattr(module, name).__origin__.__module__
            doc = _attribute_doc(module_name, name) or [f"Alias of ``{getattr(module, name)!r}`` ({where})."]
            lines += ["", f".. py:data:: {name}", f"   :value: {getattr(module, name)!r}", ""] + [f"   {d}" for d in doc]
        text = "\n".join(lines) + "\n"
        page = api / f"{module_name}.rst"
        if not page.exists() or page.read_text() != text:  # unchanged pages keep their mtime: no rebuild
            page.write_text(text)
    text = "\n".join(index) + "\n"
    if not (api / "index.rst").exists() or (api / "index.rst").read_text() != text:
        (api / "index.rst").write_text(text)


autosummary_generate = True
autosummary_imported_members = True
autodoc_typehints = "none"  # the numpydoc sections carry the types; annotations would need every library's inventory
autodoc_default_options = {"members": False}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3

html_theme = "pydata_sphinx_theme"
html_title = f"omniadapt {release}"
html_theme_options = {"navigation_depth": 2, "show_toc_level": 2}

sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples" / "gallery"),
    "gallery_dirs": "gallery",
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "show_memory": False,
    "abort_on_example_error": True,
}

# Equation numbers and errata items in docstrings become links: "(28)" to the notation page, "ERRATA 7" to its item.
_ERRATA = re.compile(r"(?<![`<\w])ERRATA (\d+)")
# An equation number only after words that introduce one ("of (25)", "(26)-(30)"): "theta_hat (7)" is a count.
_EQUATION = re.compile(r"(?:(?<=\bof )|(?<=\bin )|(?<=\bby )|(?<=\bsee )|(?<=\band )|(?<=\bto )|(?<=\bEq\. )|(?<=[-\u2013,] )|(?<=[-\u2013])|(?<=^))\((\d{1,2})\)(?![\w`])")


def _attribute_doc(module_name: str, name: str) -> list[str] | None:
    """The ``#:`` comment of ``name`` where it is assigned: in the module or one of its package's submodules."""
    from sphinx.pycode import ModuleAnalyzer

    module = importlib.import_module(module_name)
    candidates = [module_name] + [f"{module_name}.{info.name}" for info in pkgutil.iter_modules(
        getattr(module, "__path__", []))]
    for candidate in candidates:
        docs = ModuleAnalyzer.for_module(candidate).find_attr_docs()
        if ("", name) in docs:
            return [line for line in docs[("", name)] if line]
    return None


def _data_docstring(name: str) -> list[str] | None:
    """The ``#:`` comment of a public constant where it is defined (autodoc would show its type's docstring:
    the package re-exports it, so the comment is not in the module autodoc reads)."""
    from sphinx.pycode import ModuleAnalyzer

    short = name.rsplit(".", 1)[-1]
    module = getattr(omniadapt, "_MODULE_OF", {}).get(short)
    if module is None:
        return None
    docs = ModuleAnalyzer.for_module(f"omniadapt.{module}").find_attr_docs()
    return list(docs.get(("", short), [])) or None


def _resolve_short_names(app, env, node, contnode):
    """``Robot`` or ``SimResult`` in a subpackage's docstring: the object is documented once, under ``omniadapt``."""
    target = node.get("reftarget", "")
    short = target.rsplit(".", 1)[-1]
    if node.get("refdomain") != "py" or short not in omniadapt.__all__ or target == f"omniadapt.{short}":
        return None
    domain = env.get_domain("py")
    return domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], f"omniadapt.{short}", node,
                               contnode)


def _link_paper_references(app, what, name, obj, options, lines) -> None:
    if what == "data":
        own = _data_docstring(name)
        if own is not None:
            lines[:] = own
    for i, line in enumerate(lines):
        line = _ERRATA.sub(lambda m: f":ref:`ERRATA {m.group(1)} <errata-{m.group(1)}>`", line)
        line = _EQUATION.sub(lambda m: f":ref:`({m.group(1)}) <notation>`", line)
        lines[i] = line


def setup(app) -> None:
    app.connect("config-inited", _write_api_pages)  # before Sphinx looks for sources and autosummary for stubs
    app.connect("autodoc-process-docstring", _link_paper_references, priority=600)
    app.connect("missing-reference", _resolve_short_names)
