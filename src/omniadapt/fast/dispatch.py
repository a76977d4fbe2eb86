"""How the compiled drivers reach a declared law or reference (omniadapt.lawspec) without naming it.

A *family* is a constant string that lists declarations by name, with a digest of the modules that define their
compiled functions: ``"law_a,law_b,...#3f2a..."``. A driver (a loop, ControllerStep, an SoA
stage) is made by a factory for one family, which it holds as a closure constant; Numba sees the constant as a
string literal, and the functions below are Numba overloads that turn it, at compile time, into calls of the
declared functions: :func:`law_eval` and :func:`law_project` dispatch on the law's position in its family, which
the runs pass at run time, so the laws of one family share one compiled loop; :func:`ref_eval` does the same for
references. The if-chain over a family is one dispatcher per family (compiled once per process for every
driver, each inlined by LLVM), because Numba compiles an
overload's implementation again for each caller's compile flags. Numba keys a cached driver by its closure
constants, so each family has its own cache entries, and an edit of a declaring module changes the digest and so
recompiles its drivers.

The package's own declarations form one family (one set of loops compiled for all of them); a declaration from
outside the package forms its own.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib
import inspect
from pathlib import Path

from numba import njit, types
from numba.core import errors
from numba.extending import overload

from .. import _numba_cache
from .kernels import Q_N
from .wide import inline_into_callers

_SPECS: dict[str, object] = {}  # name -> LawSpec or ReferenceSpec of every family made
_N_STATES: dict[str, int] = {}  # law name -> its state count (the class's STATE_NAMES)
INLINE = dict(inline="always", error_model="numpy")


def compiled(spec, attr: str):
    """The function that ``spec.<attr>`` names in ``spec.module``, or None when the declaration has none."""
    name = getattr(spec, attr)
    return None if name is None else getattr(importlib.import_module(spec.module), name)


@functools.cache
def _module_digest(module: str) -> str:
    """A hash of the declaring module's source and of every omniadapt source it depends on (a law's form that
    imports the shared tracking form changes its family's digest when that changes too)."""
    path = Path(inspect.getsourcefile(importlib.import_module(module))).resolve()
    return _numba_cache.key(_numba_cache.dependencies(path))


def _stable_repr(spec) -> str:
    """The declaration's fields as text that is the same in every process (a callable by its qualified name, not
    by the address its repr shows): the family literal is a cache key of the drivers, read again by the next
    process."""
    def text(value):
        if callable(value):
            return f"{getattr(value, '__module__', '')}.{getattr(value, '__qualname__', repr(value))}"
        return repr(value)

    return type(spec).__name__ + "(" + ", ".join(f"{f.name}={text(getattr(spec, f.name))}"
                                                 for f in dataclasses.fields(spec)) + ")"


def family(specs, n_states: dict[str, int] | None = None) -> str:
    """The family literal of ``specs`` (in order), registering them for the overloads below. Its laws all run
    three wheels in the form (9), or all any wheels (``LawSpec.any_wheels``): that decides the plant of its loops."""
    if len({getattr(s, "any_wheels", False) for s in specs}) > 1:
        raise ValueError(f"a family's laws run three wheels or any wheels, not both: {[s.name for s in specs]}")
    digest = hashlib.sha256()
    for spec in specs:
        known = _SPECS.get(spec.name)
        if known is not None and known != spec:
            raise ValueError(f"two compiled declarations are named {spec.name!r}: {known} and {spec}")
        _SPECS[spec.name] = spec
        digest.update(_stable_repr(spec).encode() + _module_digest(spec.module).encode())
    if n_states:
        _N_STATES.update(n_states)
    return ",".join(s.name for s in specs) + "#" + digest.hexdigest()[:16]


def members(literal: str) -> list:
    """The declarations of a family (or of a single law's literal ``name#digest``)."""
    return [_SPECS[name] for name in literal.split("#")[0].split(",")]


def any_wheels(literal: str) -> bool:
    """Whether the laws of a family run any number of wheels (on the plant in rows form, kernels.ROWS)."""
    return bool(getattr(members(literal)[0], "any_wheels", False))


def n_states(name: str) -> int:
    return _N_STATES[name]


def literal(ty, what: str) -> str:
    """The value of a string-literal type, or a TypingError: the drivers pass families as constants."""
    if not isinstance(ty, types.StringLiteral):
        raise errors.TypingError(f"{what} must be a constant string (a family literal of omniadapt.fast.dispatch)")
    return ty.literal_value


def generic(fn):
    """``fn`` as a Numba overload, compiled once per literal value of its family arguments (and argument types).

    A driver's body written once, whose calls of :func:`law_eval` and friends take the family arguments it was
    given: a factory's closure calls it with its constants."""

    def stub(*args):
        raise NotImplementedError(f"{fn.__name__} runs inside compiled code only")

    def typer(*args):
        return fn

    typer.__signature__ = stub.__signature__ = inspect.signature(fn)
    stub.__name__, stub.__qualname__, stub.__doc__ = fn.__name__, fn.__qualname__, fn.__doc__
    overload(stub, prefer_literal=True, jit_options=dict(error_model="numpy"))(typer)
    return stub


MAX_FAMILY = 8  # declarations per family: the dispatch is one flat if-chain of this many branches


def _padded(fns, missing):
    """``fns`` padded to MAX_FAMILY with ``missing``: a flat chain inlines each branch once (a nested chain would
    inline each level into the one above, and Numba's inlining is superlinear in the size it inlines into)."""
    if len(fns) > MAX_FAMILY:
        raise ValueError(f"a family holds at most {MAX_FAMILY} declarations, got {len(fns)}")
    return [f if f is not None else missing for f in fns] + [missing] * (MAX_FAMILY - len(fns))


@njit(**INLINE)
def _unknown_law(C, t, x, xc, ref, u, dxc, diag, w):
    raise ValueError("unknown controller index for this family")


@functools.cache
def _law_chain(family: str):
    """The dispatch of ``family``'s laws as one compiled function, made once per family and inlined by LLVM into
    each caller: a Numba overload's implementation is compiled again for every set of caller flags (its cache key
    holds them), so an implementation holding the laws themselves (Numba's inline="always") was compiled anew for
    ControllerStep and each loop (measured: 100 s of cold compile against 59 s), where a dispatcher compiles once
    per signature for all of them. LLVM's inlining saves the call, but not the reference counts of its eight array
    arguments, which Numba's inlining avoided: a Section IV sampled run takes about 10 % longer than with the laws
    inlined by Numba."""
    fns = [compiled(s, "law") for s in members(family)]
    f0, f1, f2, f3, f4, f5, f6, f7 = _padded(fns, _unknown_law)

    def ev(i, C, t, x, xc, ref, u, dxc, diag, w):
        inline_into_callers()
        if i == 0:
            f0(C, t, x, xc, ref, u, dxc, diag, w)
        elif i == 1:
            f1(C, t, x, xc, ref, u, dxc, diag, w)
        elif i == 2:
            f2(C, t, x, xc, ref, u, dxc, diag, w)
        elif i == 3:
            f3(C, t, x, xc, ref, u, dxc, diag, w)
        elif i == 4:
            f4(C, t, x, xc, ref, u, dxc, diag, w)
        elif i == 5:
            f5(C, t, x, xc, ref, u, dxc, diag, w)
        elif i == 6:
            f6(C, t, x, xc, ref, u, dxc, diag, w)
        elif i == 7:
            f7(C, t, x, xc, ref, u, dxc, diag, w)
        else:
            raise ValueError("unknown controller index for this family")

    return njit(error_model="numpy", fastmath=False)(ev)  # fastmath set: a caller's flags are not inherited


@njit(**INLINE)
def _no_projection(C, xc):
    pass


@functools.cache
def _project_chain(family: str):
    """As :func:`_law_chain`, but marked for LLVM to inline it into each caller (the loops call it every sample)."""
    f0, f1, f2, f3, f4, f5, f6, f7 = _padded([compiled(s, "project") for s in members(family)], _no_projection)

    def pr(i, C, xc):
        inline_into_callers()
        if i == 0:
            f0(C, xc)
        elif i == 1:
            f1(C, xc)
        elif i == 2:
            f2(C, xc)
        elif i == 3:
            f3(C, xc)
        elif i == 4:
            f4(C, xc)
        elif i == 5:
            f5(C, xc)
        elif i == 6:
            f6(C, xc)
        elif i == 7:
            f7(C, xc)

    return njit(error_model="numpy", fastmath=False)(pr)


@njit(**INLINE)
def _unknown_reference(R, t, ref):
    raise ValueError("unknown reference index for this family")


@functools.cache
def _ref_chain(family: str):
    """As :func:`_project_chain`, for references."""
    f0, f1, f2, f3, f4, f5, f6, f7 = _padded([compiled(s, "evaluate") for s in members(family)],
                                             _unknown_reference)

    def ev(i, R, t, ref):
        inline_into_callers()
        if i == 0:
            f0(R, t, ref)
        elif i == 1:
            f1(R, t, ref)
        elif i == 2:
            f2(R, t, ref)
        elif i == 3:
            f3(R, t, ref)
        elif i == 4:
            f4(R, t, ref)
        elif i == 5:
            f5(R, t, ref)
        elif i == 6:
            f6(R, t, ref)
        elif i == 7:
            f7(R, t, ref)
        else:
            raise ValueError("unknown reference index for this family")

    return njit(error_model="numpy", fastmath=False)(ev)


def law_eval(family, i, C, t, x, xc, ref, u, dxc, diag, w):
    """u, dxc and diag of law ``i`` of ``family``, as its class's ``evaluate`` (compiled code only)."""
    raise NotImplementedError("law_eval runs inside compiled code only")


@overload(law_eval, prefer_literal=True, jit_options=dict(error_model="numpy"))
def _law_eval(family, i, C, t, x, xc, ref, u, dxc, diag, w):
    chain = _law_chain(literal(family, "family"))

    def impl(family, i, C, t, x, xc, ref, u, dxc, diag, w):
        chain(i, C, t, x, xc, ref, u, dxc, diag, w)

    return impl


def law_project(family, i, C, xc):
    """The projection of law ``i`` of ``family`` after the sampled mode's Euler step (its class's
    ``project_state``; nothing for a law without one)."""
    raise NotImplementedError("law_project runs inside compiled code only")


@overload(law_project, prefer_literal=True, inline="always", jit_options=dict(error_model="numpy"))
def _law_project(family, i, C, xc):
    chain = _project_chain(literal(family, "family"))

    def impl(family, i, C, xc):
        chain(i, C, xc)

    return impl


def ref_eval(family, i, R, t, ref):
    """ref (9) = [xi_d, xi_d_dot, xi_d_ddot] at t of reference ``i`` of ``family`` (compiled code only)."""
    raise NotImplementedError("ref_eval runs inside compiled code only")


@overload(ref_eval, prefer_literal=True, inline="always", jit_options=dict(error_model="numpy"))
def _ref_eval(family, i, R, t, ref):
    chain = _ref_chain(literal(family, "family"))

    def impl(family, i, R, t, ref):
        for k in range(9):
            ref[k] = 0.0
        chain(i, R, t, ref)

    return impl


def rows_form(family):
    """Whether the laws of ``family`` run on the plant in rows form (kernels.plant_rhs_rows: any N, any layout),
    not in the form (9) of three wheels (kernels.plant_rhs): a constant of the compiled code, so that the loops'
    branch between the two folds away (compiled code only)."""
    raise NotImplementedError("rows_form runs inside compiled code only")


@overload(rows_form, prefer_literal=True, inline="always", jit_options=dict(error_model="numpy"))
def _rows_form(family):
    if any_wheels(literal(family, "family")):
        def impl(family):
            return True
    else:
        def impl(family):
            return False
    return impl


def n_inputs(family, P):
    """N, the number of wheel voltages of the plant P for ``family``'s laws (compiled code only): the constant 3
    for a three-wheel family (its loops unroll), P's own count for an any-wheel one."""
    raise NotImplementedError("n_inputs runs inside compiled code only")


@overload(n_inputs, prefer_literal=True, inline="always", jit_options=dict(error_model="numpy"))
def _n_inputs(family, P):
    if any_wheels(literal(family, "family")):
        def impl(family, P):
            return int(P[Q_N])
    else:
        def impl(family, P):
            return 3
    return impl
