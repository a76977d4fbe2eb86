"""Compile an exported controller with the system C compiler and call it from Python through ctypes.

For tests, benchmarks and hardware-in-the-loop checks of the very C a robot will run::

    lib = compile_shared(export_dir)                 # cc -std=c99 -Wall -Wextra -Werror -pedantic ... -shared
    cc = CController(lib, controller)                # controller: the Python object that was exported
    cc.init()
    u = cc.output(t, x, ref9); cc.update(t, x, ref9, dt)
    cc.xc                                            # a NumPy view of oa_state.xc
    ce = CEstimator(lib, estimator_export(...))      # an export with an estimator: the same library holds it
    ce.init(x0); x = ce.update(counts, frame, age, gyro)
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from .c_source import DEFAULT_PREFIX
from .generate import check_prefix, fields, state_names

#: The flags the issue promises the export compiles cleanly with.
STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")


def find_compiler() -> str | None:
    """The C compiler: ``$CC`` if set, else the first of cc, gcc, clang on PATH; None if there is none."""
    env = os.environ.get("CC")
    if env:
        return shutil.which(env) or env
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


def compile_c(sources: list[Path], output: Path, *, flags: tuple[str, ...] = (), libs: tuple[str, ...] = ("-lm",),
              cc: str | None = None, timeout: float = 120.0) -> Path:
    """Run ``cc STRICT_FLAGS flags sources -o output libs``; RuntimeError with the compiler's message on failure."""
    cc = cc or find_compiler()
    if cc is None:
        raise RuntimeError("no C compiler found: install one (e.g. gcc) or set CC")
    cmd = [cc, *STRICT_FLAGS, *flags, *map(str, sources), "-o", str(output), *libs]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{proc.stderr.strip()}")
    return output


def compile_shared(export_dir: str | os.PathLike, prefix: str = DEFAULT_PREFIX, *, output: str | os.PathLike | None
                   = None, opt: str = "-O2", cc: str | None = None) -> Path:
    """Compile ``<prefix>_controller.c`` of an export, and ``<prefix>_estimator.c`` if it has one, into a shared
    library (beside them unless ``output``)."""
    prefix = check_prefix(prefix)
    d = Path(export_dir)
    suffix = ".dylib" if sys.platform == "darwin" else ".so"
    out = Path(output) if output else d / f"lib{prefix}_controller{suffix}"
    sources = [d / f"{prefix}_controller.c", d / f"{prefix}_estimator.c"]
    return compile_c([s for s in sources if s.exists()], out, flags=(opt, "-fPIC", "-shared"), cc=cc)


_D = ctypes.POINTER(ctypes.c_double)


class CController:
    """An exported controller loaded from its shared library; buffers are sized from the exported layout.

    ``params`` and ``state`` are plain double arrays laid out as ``oa_params`` and ``oa_state`` (every member is
    a double or an array of doubles, so there is no padding). ``xc`` views the first ``OA_NXC`` doubles of the
    state: the contract puts xc first.
    """

    def __init__(self, library: str | os.PathLike, controller, prefix: str = DEFAULT_PREFIX) -> None:
        prefix = check_prefix(prefix)
        self.lib = ctypes.CDLL(str(library))
        self.fields = fields(controller)
        self.n_states = len(state_names(controller))
        self._params = (ctypes.c_double * sum(f.size for f in self.fields))()
        self._state = (ctypes.c_double * self.n_states)()
        self._x = (ctypes.c_double * 6)()
        self._ref = (ctypes.c_double * 9)()
        self._u = (ctypes.c_double * controller.geometry.n_wheels)()
        self.params = np.frombuffer(self._params, dtype=np.float64)
        self.xc = np.frombuffer(self._state, dtype=np.float64)
        self._xv = np.frombuffer(self._x, dtype=np.float64)
        self._rv = np.frombuffer(self._ref, dtype=np.float64)
        self._uv = np.frombuffer(self._u, dtype=np.float64)
        fn = lambda name: getattr(self.lib, f"{prefix}_{name}")
        self._default, self._init = fn("default_params"), fn("init")
        self._output, self._update = fn("output"), fn("update")
        self._default.argtypes = [_D]
        self._init.argtypes = [_D, _D]
        self._output.argtypes = [_D, _D, ctypes.c_double, _D, _D, _D]
        self._update.argtypes = [_D, _D, ctypes.c_double, _D, _D, ctypes.c_double]
        for f in (self._default, self._init, self._output, self._update):
            f.restype = None
        self._default(self._params)

    def param(self, name: str) -> np.ndarray:
        """The current value of the ``oa_params`` member ``name`` (a view: writing into it changes the params)."""
        start = 0
        for f in self.fields:
            if f.name == name:
                return self.params[start:start + f.size]
            start += f.size
        raise KeyError(f"oa_params has no member {name!r}; members: {', '.join(f.name for f in self.fields)}")

    def init(self) -> None:
        """``oa_init``: the initial estimates."""
        self._init(self._params, self._state)

    def output(self, t: float, x, ref) -> np.ndarray:
        """``oa_output``: wheel voltages (N,) at the measured ``x`` (6,) and ``ref`` (9,)."""
        self._xv[:] = x
        self._rv[:] = ref
        self._output(self._params, self._state, t, self._x, self._ref, self._u)
        return self._uv.copy()

    def update(self, t: float, x, ref, dt: float) -> None:
        """``oa_update``: one sampled step of the estimates, in place in ``xc``."""
        self._xv[:] = x
        self._rv[:] = ref
        self._update(self._params, self._state, t, self._x, self._ref, dt)


_CTYPES = {"double": ctypes.c_double, "long": ctypes.c_long, "int": ctypes.c_int}


class CEstimator:
    """An exported state estimator loaded from its shared library (:func:`compile_shared` of an export made with
    an estimator). ``oa_estimator_state`` is mirrored as a ctypes structure from the export's own member list, so
    its layout (and padding) is the C compiler's.

    Parameters
    ----------
    library : str or os.PathLike
        The shared library.
    export : EstimatorExport
        What was exported (``omniadapt.export.estimator.estimator_export``).
    prefix : str
        The export's prefix.
    """

    def __init__(self, library: str | os.PathLike, export, prefix: str = DEFAULT_PREFIX) -> None:
        prefix = check_prefix(prefix)
        self.lib = ctypes.CDLL(str(library))
        self.export = export

        def ctype(m):
            t = _CTYPES[m.ctype]
            for n in reversed(m.dims(export.macros)):
                t = t * n
            return t

        State = type("State", (ctypes.Structure,), {"_fields_": [(m.name, ctype(m)) for m in export.state]})
        self._params = (ctypes.c_double * sum(f.size for f in export.fields))()
        self.params = np.frombuffer(self._params, dtype=np.float64)
        self.state = State()
        self._x0, self._counts = (ctypes.c_double * 6)(), (ctypes.c_long * 3)()
        self._frame, self._x = (ctypes.c_double * 3)(), (ctypes.c_double * 6)()
        self._xv = np.frombuffer(self._x, dtype=np.float64)
        fn = lambda name: getattr(self.lib, f"{prefix}_estimator_{name}")
        self._default, self._init, self._update = fn("default_params"), fn("init"), fn("update")
        S = ctypes.POINTER(State)
        self._default.argtypes = [_D]
        self._init.argtypes = [_D, S, _D]
        self._update.argtypes = [_D, S, ctypes.POINTER(ctypes.c_long), _D, ctypes.c_int, ctypes.c_double, _D]
        for f in (self._default, self._init, self._update):
            f.restype = None
        self._default(self._params)

    def init(self, x0) -> None:
        """``oa_estimator_init`` at the first sample's state ``x0`` (6,)."""
        self._x0[:] = [float(v) for v in x0]
        self._init(self._params, ctypes.byref(self.state), self._x0)

    def update(self, counts, frame, frame_age: int, gyro: float) -> np.ndarray:
        """``oa_estimator_update``: the estimate (6,) from the counts (3,), the newest frame (3,) or None with its
        age (-1: none), and the gyro's rate."""
        self._counts[:] = [int(c) for c in counts]
        if frame is not None:
            self._frame[:] = [float(v) for v in frame]
        self._update(self._params, ctypes.byref(self.state), self._counts, self._frame if frame is not None else None,
                     int(frame_age), float(gyro), self._x)
        return self._xv.copy()
