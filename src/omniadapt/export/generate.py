"""Render an adaptive controller into ``<prefix>_controller.h/.c``, ``example_main.c`` and ``README.md``."""

from __future__ import annotations

import dataclasses
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import registry
from .._files import create_new, replace_durably, temp_path
from .._interrupt import held
from ..controllers import (
    CertaintyEquivalenceAdaptive,
    PureAdaptiveLinearizing,
    SingularityFreeAdaptive,
    SingularityFreeN,
    robust,
)
from ..controllers.gains import AdaptiveGains
from . import c_source as src


@dataclass(frozen=True)
class Field:
    """One member of ``oa_params``: its name, the values exported for it, and its comment (meaning, units).

    Parameters
    ----------
    name : str
        The member's name.
    values : tuple of float
        The values exported for it.
    doc : str
        Its comment in the C header (meaning, units).
    row : int
        Values per line in the initialiser (0: all on one line).
    unbounded : bool
        A bound: +-inf is written as +-INFINITY (math.h), "no bound".
    """

    name: str
    values: tuple[float, ...]
    doc: str
    row: int = 0  # values per line in the initialiser (0: all on one line)
    unbounded: bool = False  # a bound: +-inf is written as +-INFINITY (math.h), "no bound"

    @property
    def size(self) -> int:
        return len(self.values)


@dataclass(frozen=True)
class Law:
    """How one controller class becomes C: the gain fields it reads, its body and its discrete projection."""

    cls: type  # the controller class, exactly
    gains: tuple[str, ...]  # oa_params members taken from the gains, in struct order
    body: str
    helpers: str = ""
    projection: str = ""
    projection_doc: str = "none for this law"
    extra: tuple[str, ...] = ()  # controller attributes exported as members, after the gains
    # The robust options' law-specific parts: the leakage of a_hat (the law's Gamma_a member) and a_hat's floor.
    a_leak: str = src.ROBUST_A_LEAK_FULL
    a_floor: str = src.ROBUST_A_FLOOR
    a_floor_doc: str = "a_lower[i] (-INFINITY: no box)."

    @property
    def name(self) -> str:
        return self.cls.__name__

    @property
    def kind(self) -> str:
        """The scenario kind of the class (omniadapt.registry)."""
        return next(e.name for e in registry.CONTROLLERS.values() if e.cls is self.cls)


_COMMON_HEAD = ("Lam", "k_s")
_COMMON_TAIL = ("Gamma_theta", "theta_hat0", "a_hat0")

_LAWS: dict[type, Law] = {law.cls: law for law in (
    Law(
        SingularityFreeAdaptive, (*_COMMON_HEAD, "delta", "lam0", "eps", "Gamma_a", *_COMMON_TAIL),
        src.SINGULARITY_FREE, helpers=src.SINGULARITY_FREE_HELPERS),
    Law(
        PureAdaptiveLinearizing, (*_COMMON_HEAD, "Gamma_a", *_COMMON_TAIL), src.PURE_ADAPTIVE),
    Law(
        CertaintyEquivalenceAdaptive, (*_COMMON_HEAD, "Gamma_a_diag", *_COMMON_TAIL),
        src.CERTAINTY_EQUIVALENCE, helpers=src.CERTAINTY_EQUIVALENCE_HELPERS,
        projection=src.FLOOR_PROJECTION,
        projection_doc="a_hat_i = max(a_hat_i, a_min) (CertaintyEquivalenceAdaptive.project_state)",
        extra=("a_min",), a_leak=src.ROBUST_A_LEAK_DIAG, a_floor=src.ROBUST_A_FLOOR_CE,
        a_floor_doc="max(a_lower[i], a_min): the law's own a_min is the floor of the a_hat box."),
    Law(
        SingularityFreeN, (*_COMMON_HEAD, "delta", "lam0", "eps", "Gamma_a_diag", *_COMMON_TAIL),
        src.SINGULARITY_FREE_N, helpers=src.SINGULARITY_FREE_HELPERS,
        projection=src.FLOOR_PROJECTION,
        projection_doc="a_hat_i = max(a_hat_i, a_min) (SingularityFreeN.project_state)",
        extra=("a_min",), a_leak=src.ROBUST_A_LEAK_DIAG, a_floor=src.ROBUST_A_FLOOR_CE,
        a_floor_doc="max(a_lower[i], a_min): the law's own a_min is the floor of the a_hat box."),
)}

#: Scenario kinds that can be exported.
SUPPORTED_KINDS = tuple(law.kind for law in _LAWS.values())

# Texts with @N@ (the wheels) and @NTH@ (4 + N) are filled in per export.
_DOCS = {
    "Lam": "Lambda of the sliding surface (22), row-major 3 x 3 [1/s]",
    "k_s": "feedback gain k_s of (28)",
    "delta": "transition width delta of rho (26) (ERRATA 11)",
    "lam0": "lambda_0 of (25), as assumed by u_r of (28) (ERRATA 8)",
    "eps": "Remark 2 boundary layer: H S / max(||S||, eps); 0 is the exact law (ERRATA 9)",
    "Gamma_a": "adaptation gain Gamma_a of a_hat (30), row-major @N@ x @N@",
    "Gamma_a_diag": "diagonal of the adaptation gain Gamma_a of a_hat (the projection needs it diagonal)",
    "Gamma_theta": "adaptation gain Gamma_theta of theta_hat (30), row-major @NTH@ x @NTH@",
    "theta_hat0": "initial theta_hat: [m, J + m d^2, m d cos(phi), m d sin(phi), b_1, ..., b_@N@] (23)",
    "a_hat0": "initial a_hat: motor torque-per-volt constants a_i (18) [N m / V]",
    "a_min": "lower bound that the projection keeps a_hat_i above [N m / V]",
    "r": "wheel radius [m] (of a general layout: the reference radius that (8) divides by)",
    "l": "distance from the centre P to each wheel [m]",
    "cos_alpha": "cos(alpha_i): direction of wheel i from the body x-axis (ERRATA 2)",
    "sin_alpha": "sin(alpha_i)",
    "H0": "H(0), row-major @N@ x 3: row i = (r / r_i) [k_ix, k_iy, x_i k_iy - y_i k_ix] (docs/wheels.md)",
    # the robust adaptation options (ERRATA 15; omniadapt.controllers.robust), present when the controller uses one
    "eps_deadzone": "boundary layer of the dead zone [same units as S]",
    "deadzone": "1: adapt with S_Delta = S - eps sat(S/eps) (estimates frozen while ||S|| <= eps); 0: off",
    "sigma": "leakage: rates - sigma Gamma (x_hat - x_hat0), towards the initial estimates; 0: off",
    "theta_lower": "lower bounds of the theta_hat box (projection); -INFINITY: no box",
    "theta_upper": "upper bounds of the theta_hat box; INFINITY: no box",
    "a_lower": "lower bounds of the a_hat box [N m / V]; -INFINITY: no box",
    "a_upper": "upper bounds of the a_hat box [N m / V]; INFINITY: no box",
}

# Options of the adaptive laws the generator knows, with the members that carry them. An option it does not know
# (e.g. one added to the laws later) is refused when set away from its default, never silently dropped.
_KNOWN_GAINS = ("Lam", "k_s", "delta", "lam0", "eps", "Gamma_a", "Gamma_theta", "theta_hat0", "a_hat0")
_KNOWN_ATTRIBUTES = ("geometry", "gains", "a_min", *robust.OPTION_NAMES)

_PREFIX = re.compile(r"[a-z][a-z0-9]*(_[a-z0-9]+)*")


def law_of(controller) -> Law:
    """The ``Law`` that exports ``controller``; ValueError naming the supported laws otherwise.

    Parameters
    ----------
    controller : SingularityFreeAdaptive, PureAdaptiveLinearizing, CertaintyEquivalenceAdaptive or SingularityFreeN
        Exactly one of these classes (a subclass may change the law and is refused).

    Returns
    -------
    Law
        The gain fields it reads, its C body and its discrete projection.

    Raises
    ------
    ValueError
        For any other class, or an option the C export does not support set away from its default.
    """
    law = _LAWS.get(type(controller))
    if law is None:
        names = ", ".join(f"{law.name} ({law.kind!r})" for law in _LAWS.values())
        what = type(controller).__name__
        hint = (" (a subclass may change the law, so only these exact classes are exported)"
                if isinstance(controller, tuple(_LAWS)) else "")
        raise ValueError(f"cannot export {what} to C: supported are the adaptive laws {names}{hint}")
    _refuse_unknown_options(controller)
    return law


def check_prefix(prefix: str) -> str:
    """A prefix for the C names: lower-case letters, digits and single underscores, starting with a letter.

    Parameters
    ----------
    prefix : str
        The prefix to check, at most 31 characters.

    Returns
    -------
    str
        ``prefix``, unchanged.

    Raises
    ------
    ValueError
        If it is not such a C identifier.
    """
    if not isinstance(prefix, str) or not _PREFIX.fullmatch(prefix) or len(prefix) > 31:
        raise ValueError(f"prefix = {prefix!r}: must be a lower-case C identifier of at most 31 characters "
                         "(letters, digits, single underscores, starting with a letter), e.g. 'oa'")
    return prefix


def _refuse_unknown_options(controller) -> None:
    for owner, known in ((controller, _KNOWN_ATTRIBUTES), (controller.gains, _KNOWN_GAINS)):
        for f in dataclasses.fields(owner):
            if f.name in known or not f.init:
                continue
            default = f.default if f.default is not dataclasses.MISSING else (
                f.default_factory() if f.default_factory is not dataclasses.MISSING else dataclasses.MISSING)
            value = getattr(owner, f.name)
            if default is dataclasses.MISSING or not _equal(value, default):
                raise ValueError(f"cannot export {type(controller).__name__} to C: option {f.name} = {value!r} "
                                 "is not supported by the C export yet (leave it at its default)")


def _equal(a, b) -> bool:
    try:
        return bool(np.array_equal(np.asarray(a, dtype=object), np.asarray(b, dtype=object)))
    except Exception:  # noqa: BLE001 -- an option whose values cannot be compared counts as set
        return False


def state_names(controller) -> tuple[str, ...]:
    """Names of the controller states, in the order of ``xc`` (the contract's ``STATE_NAMES``)."""
    return tuple(controller.STATE_NAMES)


def fields(controller) -> list[Field]:
    """The members of ``oa_params`` for ``controller``, with the values it was built with.

    Parameters
    ----------
    controller : SingularityFreeAdaptive, PureAdaptiveLinearizing, CertaintyEquivalenceAdaptive or SingularityFreeN
        Exactly one of these classes (a subclass may change the law and is refused).

    Returns
    -------
    list of Field
    """
    law = law_of(controller)
    g: AdaptiveGains = controller.gains
    geo = controller.geometry
    n = geo.n_wheels
    values = {
        "Lam": (g.Lam.ravel(), 3),
        "k_s": ([g.k_s], 0),
        "delta": ([g.delta], 0),
        "lam0": ([g.lam0], 0),
        "eps": ([g.eps], 0),
        "Gamma_a": (g.Gamma_a.ravel(), n),
        "Gamma_a_diag": (np.diag(g.Gamma_a), 0),
        "Gamma_theta": (g.Gamma_theta.ravel(), 4 + n),
        "theta_hat0": (g.theta_hat0, 0),
        "a_hat0": (g.a_hat0, 0),
    }
    out = [Field(name, tuple(float(v) for v in values[name][0]), _doc(name, n), values[name][1])
           for name in law.gains]
    out += [Field(name, (float(getattr(controller, name)),), _doc(name, n)) for name in law.extra]
    if uses_robust_options(controller):
        out += _robust_fields(controller, law)
    out.append(Field("r", (geo.r,), _doc("r", n)))
    if geo.layout is not None:  # a general layout: H(0)'s rows, turned by theta in the C (model.wheel_matrix)
        out.append(Field("H0", tuple(float(v) for v in geo.body_rows().ravel()), _doc("H0", n), row=3))
    else:
        al = np.asarray(geo.alpha, dtype=float)
        out += [Field("l", (geo.l,), _DOCS["l"]),
                Field("cos_alpha", tuple(np.cos(al).tolist()), _DOCS["cos_alpha"]),
                Field("sin_alpha", tuple(np.sin(al).tolist()), _DOCS["sin_alpha"])]
    return out


def _doc(name: str, n: int) -> str:
    """The comment of member ``name`` for ``n`` wheels."""
    return _DOCS[name].replace("@NTH@", str(4 + n)).replace("@N@", str(n))


# Row i of H(theta), in the tracking step: from r, l and alpha (the form (9)) by the addition formulas, in the
# operation order of the compiled kernel; or H(0)'s rows of a general layout turned by theta (model.wheel_matrix).
_H_ROW_ALPHA = """\
        h[0] = s * p->cos_alpha[i] + c * p->sin_alpha[i];    /* sin(theta + alpha_i) */
        h[1] = -(c * p->cos_alpha[i] - s * p->sin_alpha[i]); /* -cos(theta + alpha_i) */
        h[2] = -p->l;"""
_H_ROW_LAYOUT = """\
        h[0] = c * p->H0[3 * i] - s * p->H0[3 * i + 1]; /* R(theta) k_i: H(0)'s row turned by theta */
        h[1] = s * p->H0[3 * i] + c * p->H0[3 * i + 1];
        h[2] = p->H0[3 * i + 2];"""


def _h_row(geometry) -> tuple[str, str]:
    """(the C of row i of H(theta), its comment) for ``geometry``."""
    if geometry.layout is not None:
        return _H_ROW_LAYOUT, "row i = [R(theta) k_i, c_i x k_i], H(0) of the layout turned by theta"
    return _H_ROW_ALPHA, "row i = [sin(theta + alpha_i), -cos(theta + alpha_i), -l] (9), ERRATA 2"


def uses_robust_options(controller) -> bool:
    """True if any robust adaptation option is on: only then does the export carry the options' members and code,
    so a paper controller's export is exactly what it was before the options existed."""
    return bool(controller.modified)


def _robust_fields(controller, law: Law) -> list[Field]:
    """deadzone, sigma and the two boxes (+-inf where there is none), and eps for a law that has no own member."""
    inf = math.inf
    out = [] if "eps" in law.gains else [Field("eps", (float(controller.gains.eps),), _DOCS["eps_deadzone"])]
    out += [Field("deadzone", (1.0 if controller.deadzone else 0.0,), _DOCS["deadzone"]),
            Field("sigma", (float(controller.sigma),), _DOCS["sigma"])]
    nu = controller.geometry.n_wheels
    for name, bounds, n in (("theta", controller.theta_bounds, 4 + nu), ("a", controller.a_bounds, nu)):
        lower, upper = bounds if bounds is not None else ((-inf,) * n, (inf,) * n)
        out += [Field(f"{name}_{side}", tuple(map(float, values)), _DOCS[f"{name}_{side}"], row=4, unbounded=True)
                for side, values in (("lower", lower), ("upper", upper))]
    return out


def c_double(v: float) -> str:
    """A C double literal that reads back as exactly ``v`` (Python's shortest round-trip repr)."""
    if not math.isfinite(v):
        raise ValueError(f"cannot write the non-finite value {v!r} as a C constant")
    return repr(float(v))  # always has a '.' or an exponent, e.g. 2.0, 0.1, 1e-05


def _literal(v: float, unbounded: bool) -> str:
    if unbounded and math.isinf(v):
        return "INFINITY" if v > 0 else "-INFINITY"
    return c_double(v)


def _members(fs: Sequence[Field]) -> str:
    decls = [f"double {f.name}[{f.size}];" if f.size > 1 else f"double {f.name};" for f in fs]
    width = max(len(d) for d in decls)
    return "\n".join(f"    {d:<{width}} /* {f.doc} */" for d, f in zip(decls, fs, strict=True))


def _initialiser(fs: Sequence[Field]) -> str:
    lines = []
    for f in fs:
        vals = [_literal(v, f.unbounded) for v in f.values]
        if f.size == 1:
            lines.append(f"    .{f.name} = {vals[0]},")
        elif f.row and f.size > f.row:
            rows = [", ".join(vals[i:i + f.row]) for i in range(0, f.size, f.row)]
            lines.append(f"    .{f.name} = {{{rows[0]},")
            lines += [f"        {r}," for r in rows[1:-1]]
            lines.append(f"        {rows[-1]}}},")
        else:
            lines.append(f"    .{f.name} = {{{', '.join(vals)}}},")
    width = max(len(line) for line in lines)
    return " \\\n".join(f"{line:<{width}}" for line in lines)


def generate_c(controller, prefix: str = src.DEFAULT_PREFIX, *, source: str | None = None,
               command: str | None = None, estimator: str | None = None, sensing=None,
               sample_time: float | None = None) -> dict[str, str]:
    """The exported files of ``controller`` as ``{file name: text}``.

    Parameters
    ----------
    controller : SingularityFreeAdaptive, PureAdaptiveLinearizing, CertaintyEquivalenceAdaptive or SingularityFreeN
        Exactly one of these classes (a subclass may change the law and is refused).
    prefix : str
        Names of the C symbols and files: ``oa`` gives ``oa_params``, ``OA_NXC``, ``oa_controller.h``.
    source, command : str, optional
        What the controller was built from and the command that regenerates it, for the file headers.
    estimator : str, optional
        Add ``<prefix>_estimator.h/.c``: this state estimator of the sensing chain (``"none"``,
        ``"alpha_beta"``, ``"complementary"``; ``omniadapt.export.estimator``), which turns the encoder
        counts, the pose frames and the gyro into the [xi, xi_dot] that ``oa_output`` reads.
    sensing : Sensing or dict, optional
        With ``estimator``: the robot's sensors and the estimator's parameters (a scenario's ``[sensing]``);
        it must have ``encoder_cpr``.
    sample_time : float, optional
        With ``estimator``: the sample period T [s] it runs at.

    Raises
    ------
    ValueError
        For a controller or an option the export does not support, or an estimator its sensors cannot serve.
    """
    from .. import __version__
    from .estimator import estimator_export, estimator_files
    from .readme import readme

    prefix = check_prefix(prefix)
    law = law_of(controller)
    est = None
    if estimator is not None or sensing is not None or sample_time is not None:
        if estimator is None:
            raise ValueError("sensing and sample_time describe an exported estimator: give estimator = "
                             "'alpha_beta', 'complementary' or 'none' too")
        est = estimator_export(estimator, sensing, sample_time, controller.geometry)
    fs = fields(controller)
    names = state_names(controller)
    nu = controller.geometry.n_wheels
    expected = (*(f"theta_hat_{i}" for i in range(1, 5 + nu)), *(f"a_hat_{i}" for i in range(1, 1 + nu)))
    if names != expected:  # the templates index theta_hat at 0..3 + N (OA_THETA_HAT), a_hat after it (OA_A_HAT)
        raise ValueError(f"{law.name} has the states {names}; the C templates expect {expected}")
    h_row, h_row_doc = _h_row(controller.geometry)
    source = source or f"Built from {law.name} with the gains and geometry exported in OA_DEFAULTS."
    command = command or f"omniadapt export-c --controller {law.kind} --prefix {prefix} --out DIR"
    rb = uses_robust_options(controller)
    projection_doc = law.projection_doc
    if rb:
        projection_doc = ("\n * theta_hat_j clipped into [theta_lower_j, theta_upper_j], a_hat_i into [a_floor_i, "
                          "a_upper_i]\n * (AdaptiveLaw.project_state; comparisons, so a nan stays nan; "
                          "+-INFINITY: no box)")
    subst = {
        "@HEADER_INCLUDES@": src.ROBUST_HEADER_INCLUDES if rb else "",
        "@LAW@": law.name,
        "@VERSION@": __version__,
        "@SOURCE@": source,
        "@COMMAND@": command,
        "@NU@": str(nu),
        "@NXC@": str(len(names)),
        "@H_ROW@": h_row,
        "@H_ROW_DOC@": h_row_doc,
        "@STATE_NAMES@": "\n".join(f" *   xc[{i}] {n}" for i, n in enumerate(names)),
        "@FIELDS@": _members(fs),
        "@DEFAULTS@": _initialiser(fs),
        "@PROJECTION_DOC@": projection_doc,
        "@HELPERS@": law.helpers,
        "@ROBUST_HELPERS@": src.ROBUST_HELPERS if rb else "",
        "@LAW_BODY@": law.body,
        "@ROBUST_CALL@": src.ROBUST_CALL if rb else "",
        "@PROJECTION@": src.ROBUST_PROJECTION if rb else law.projection,
        # inside the robust helpers (after them in this dict, so their own placeholders are filled too)
        "@BAND@": c_double(robust.PROJECTION_BAND),
        "@A_FLOOR_DOC@": law.a_floor_doc,
        "@A_FLOOR@": law.a_floor,
        "@A_LEAK@": law.a_leak,
    }

    def render(text: str) -> str:
        for key, value in subst.items():
            text = text.replace(key, value)
        return re.sub(r"[ \t]+\n", "\n", src.rename(text, prefix))  # no trailing blanks where a doc breaks a line

    files = {
        f"{prefix}_controller.h": render(src.HEADER),
        f"{prefix}_controller.c": render(src.SOURCE),
    }
    if est is not None:
        for name, text in estimator_files(est, render_fields, source, command, __version__).items():
            files[name.replace("oa_", f"{prefix}_", 1)] = render(text)
    example = src.EXAMPLE_MAIN
    for key, value in (src.EXAMPLE_STATE if est is None else src.EXAMPLE_ESTIMATOR).items():
        example = example.replace(key, value)
    if est is not None:
        example = example.replace("@EST_T@", c_double(est.sample_time))
    files["example_main.c"] = render(example)
    files["README.md"] = readme(law, fs, names, prefix, source, command, __version__, estimator=est)
    return files


def render_fields(fs: Sequence[Field]) -> tuple[str, str]:
    """(the struct members, the initialiser) of the parameter fields ``fs``."""
    return _members(fs), _initialiser(fs)


def export_c(controller, out_dir: str | os.PathLike, prefix: str = src.DEFAULT_PREFIX, *, source: str | None = None,
             command: str | None = None, estimator: str | None = None, sensing=None,
             sample_time: float | None = None) -> list[Path]:
    """Write the files of :func:`generate_c` into ``out_dir`` (created if needed); return their paths.

    Everything is rendered, then written to temporary names, before anything is renamed, and the renames run
    with Ctrl-C held off. So a Ctrl-C leaves either the earlier files (if any) or all the new ones, and no error
    leaves a partial file.

    Parameters
    ----------
    controller : SingularityFreeAdaptive, PureAdaptiveLinearizing, CertaintyEquivalenceAdaptive or SingularityFreeN
        Exactly one of these classes (a subclass may change the law and is refused).
    out_dir : str or os.PathLike
        The folder to write into.
    prefix : str
        Names of the C symbols and files, as in :func:`generate_c`.
    source, command : str, optional
        What the controller was built from and the command that regenerates it, for the file headers.
    estimator, sensing, sample_time : optional
        Add the state estimator ``estimator`` of the chain ``sensing`` at the sample period ``sample_time``, as
        in :func:`generate_c`.

    Returns
    -------
    list of Path
        The files written.
    """
    files = generate_c(controller, prefix, source=source, command=command, estimator=estimator, sensing=sensing,
                       sample_time=sample_time)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    temps: list[tuple[Path, Path]] = []
    try:
        for name, text in files.items():
            path = out / name
            tmp = temp_path(path)
            temps.append((path, tmp))
            with os.fdopen(create_new(tmp), "w", encoding="utf-8", newline="\n") as fh:
                fh.write(text)
        with held():
            for path, tmp in temps:
                replace_durably(tmp, path)
    finally:
        for _, tmp in temps:
            Path(tmp).unlink(missing_ok=True)  # gone already if renamed
    return [path for path, _ in temps]
