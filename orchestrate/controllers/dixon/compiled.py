r"""The Dixon regulator of :mod:`.dixon` with its per-step arithmetic in a small compiled C kernel.

    ctrl = CompiledDixonRegulator(DixonGains(), setpoint=(0.0, 0.0, 0.0), sample_time=1e-3)

Same block protocol, attributes and numbers as :class:`~.dixon.DixonRegulator` (the C kernel,
``c/dixon_kernel.c`` next to this module, is a line-by-line transcription of its formulas: the log-space ``delta_d``, the closed-form
phase increment of ``step_terms``, the same libm functions and the same order of operations,
compiled with ``-ffp-contract=off`` so no fused multiply-add changes a rounding); the tests
check agreement to 1e-12 and in practice it is bit for bit. Only the hot path is compiled:
``signals``, ``derivative``, ``advance``. Everything else (``command_derivative``, validation,
``repr``) is inherited from the Python class.

One compiled call per sampled step. The sampled master calls ``signals(t, pose, phi)`` and then
``advance(t, h, pose, phi)`` with the same ``t`` and pose. The phase increment over ``[t, t+h]``
does not depend on ``phi``, so ``signals`` evaluates, in the same C call, the 9 signals, ``phi'``
and the increment for the step ``h`` of the previous ``advance`` call (or ``sample_time``);
``advance`` and ``derivative`` then only compare the key ``(t, pose[, h])`` in C and return the
cached value (a cache miss -- the first step without ``sample_time``, another ``h``, another
pose -- evaluates the kernel again, so any call order gives the Python class's numbers).

Backends. ``"extension"`` (default when ``Python.h`` exists): the kernel plus a small CPython
wrapper (``c/dixon_extension.c``; ``METH_FASTCALL``; float64 arrays read and ``out`` written through the buffer protocol,
other sequences element by element; the returned phase made with the NumPy C API), about
0.25 us for ``signals`` and 0.2 us for ``advance``. ``"ctypes"``: the bare kernel through one
ctypes call with a single pointer argument (inputs, parameters and outputs in one buffer);
ctypes' own ~1 us per call makes it only ~1.4x faster than the Python class -- a fallback
for interpreters without development headers.

The C files are package data (``c/dixon_kernel.h``, ``c/dixon_kernel.c``, ``c/dixon_extension.c``),
read with :mod:`importlib.resources` (:func:`kernel_sources`). The library is compiled by
:mod:`orchestrate.native_build` (gcc -O2 -Wall, no FMA) at first use (well under a second) into
``$XDG_CACHE_HOME/wmr-cosim`` (default ``~/.cache/wmr-cosim``), the file name keyed by a hash of
the C files, the flags and (extension) the interpreter and NumPy version; written as a
temporary file and renamed atomically; if that folder cannot be created or written,
``<tempdir>/wmr-cosim-<uid>``, then a fresh temporary folder. Without gcc (or if it fails) the
constructor raises :class:`KernelBuildError` with one line naming gcc.

Errors match the Python class: :class:`~.dixon.MeasurementError` for a non-finite pose,
``OverflowError`` where the Python arithmetic raises it (only with
``delta_min = 0`` at very large ``t``), :class:`~.regulator.StepError` (a ``ValueError``) for ``h < 0``
(the ``"extension"`` backend raises ``ValueError`` itself).
"""

from __future__ import annotations

import ctypes
import math
import shutil
import threading
from ctypes import c_double, c_int, c_void_p
from pathlib import Path
from typing import Sequence

import numpy as np

from orchestrate.errors import WmrCosimError
from orchestrate.native_build import (NativeBuildError, library_path, load_extension, python_extension_flags,
                                       python_include, read_c_source)
from orchestrate.controllers.dixon.radius import ln_floor_sq
from orchestrate.controllers.dixon.regulator import DixonRegulator, MeasurementError, StepError
from orchestrate.controllers.dixon.gains import DixonGains

__all__ = ["CompiledDixonRegulator", "KernelBuildError", "KernelBackendError", "kernel_path", "kernel_sources", "KERNEL_FILES"]

#: The C files of the kernel (package data in ``c/``): ``dixon_kernel.h`` (buffer layout, status bits),
#: ``dixon_kernel.c`` (``dixon_eval``, the transcription of :mod:`.law`, :mod:`.radius`, :mod:`.regulator`) and
#: ``dixon_extension.c`` (the CPython wrapper of the ``"extension"`` backend).
KERNEL_FILES = ("dixon_kernel.h", "dixon_kernel.c")
EXTENSION_FILE = "dixon_extension.c"


def kernel_sources(extension: bool = False) -> dict[str, str]:
    """``{file name: C text}`` of the bare kernel, or (``extension``) of the CPython module.

    Parameters
    ----------
    extension : bool
        Also the CPython wrapper ``dixon_extension.c``.

    Returns
    -------
    dict[str, str]
        File name to text, as :func:`orchestrate.native_build.library_path` compiles them;
        :mod:`orchestrate.cosim.native_loop` links the bare kernel into its loop.
    """
    names = KERNEL_FILES + ((EXTENSION_FILE,) if extension else ())
    return {name: read_c_source(__package__, name) for name in names}

_EXT_NAME = "_wmr_dixon_kernel"
_WHAT = "the compiled Dixon controller"
_S_MEAS, _S_OVF_INV, _S_OVF_STEP, _S_NO_STEP, _S_W_ZERO = 1, 4, 8, 16, 32
_P_N, _O_N = 9, 16
_NAN = math.nan
_BACKENDS = ("auto", "extension", "ctypes")


class KernelBuildError(NativeBuildError):
    """The C kernel could not be compiled or loaded (no gcc, compiler error, unloadable library)."""


class KernelBackendError(WmrCosimError, ValueError):
    """``backend`` is not one of ``"auto"``, ``"extension"``, ``"ctypes"``."""


def kernel_path(kind: str = "extension") -> Path:
    """Path of the compiled kernel library, ``kind`` = ``"extension"`` (CPython module) or ``"ctypes"``
    (compiled now if not cached yet)."""
    if kind == "extension":
        extra, tag = python_extension_flags()
        return library_path(kernel_sources(extension=True), "dixon_kernel_extension", extra=extra, tag=tag,
                            what=_WHAT, error=KernelBuildError)
    return library_path(kernel_sources(), "dixon_kernel_ctypes", what=_WHAT, error=KernelBuildError)


_lock = threading.Lock()
_loaded: dict[str, object] = {}


def _load(kind: str):
    """The extension module or the ctypes ``dixon_eval`` (built and loaded once per process)."""
    with _lock:
        if kind not in _loaded:
            path = kernel_path(kind)
            if kind == "extension":
                mod = load_extension(_EXT_NAME, path, what=_WHAT, error=KernelBuildError)
                mod.set_measurement_error(MeasurementError)
                _loaded[kind] = mod
            else:
                try:
                    fn = ctypes.CDLL(str(path)).dixon_eval_buf
                except OSError as exc:
                    raise KernelBuildError(f"cannot load {_WHAT} {path}: {str(exc).splitlines()[0]}") from None
                fn.argtypes = [c_void_p]
                fn.restype = c_int
                _loaded[kind] = fn
        return _loaded[kind]


def _resolve_backend(backend: str) -> str:
    if backend not in _BACKENDS:
        raise KernelBackendError(f"backend must be one of {', '.join(_BACKENDS)}, got {backend!r}")
    if backend == "auto":
        return "extension" if python_include() is not None else "ctypes"
    if backend == "extension" and python_include() is None:
        raise KernelBuildError("cannot build the compiled Dixon controller as a CPython extension: "
                               "Python.h not found (install the Python development headers, or use backend='ctypes')")
    return backend


class CompiledDixonRegulator(DixonRegulator):
    """:class:`~.dixon.DixonRegulator` with ``signals``/``derivative``/``advance`` in compiled C.

    ``sample_time`` (optional) is the step ``h`` the sampled master will pass to ``advance``;
    without it the first ``advance`` call evaluates the kernel once more and teaches the block ``h``.
    ``backend``: ``"extension"`` (a CPython extension module, ~0.1 us per call), ``"ctypes"``
    (a plain shared library through ctypes, ~3x slower per call; needs no Python headers) or ``"auto"`` (the
    extension when ``Python.h`` is available).
    """

    def __init__(self, gains: DixonGains | None = None, setpoint: Sequence[float] = (0.0, 0.0, 0.0),
                 sample_time: float | None = None, backend: str = "auto"):
        super().__init__(gains, setpoint)
        if sample_time is not None:
            sample_time = float(sample_time)
            if not (math.isfinite(sample_time) and sample_time > 0):
                raise StepError(f"sample_time must be a positive number of seconds, got {sample_time!r}")
        self.sample_time = sample_time
        self._backend_request = backend
        self.backend = _resolve_backend(backend)
        if backend == "auto" and self.backend == "extension":
            try:
                _load("extension")
            except KernelBuildError:   # e.g. headers that do not compile: the ctypes library may still build
                if shutil.which("gcc") is None:
                    raise
                self.backend = "ctypes"
        two_a1 = 2.0 * self._a1
        params = (self._k, self._a1, self._ln_a0sq, ln_floor_sq(self.gains), self._xd, self._yd, self._thd,
                  two_a1, math.log(two_a1))
        self._params = params
        h0 = _NAN if sample_time is None else sample_time
        if self.backend == "extension":
            mod = _load("extension")
            self._ctx = mod.new_ctx(*params, h0)
            self._c_signals, self._c_derivative, self._c_advance = mod.signals, mod.derivative, mod.advance
        else:
            self._fn = _load("ctypes")
            self._cbuf = (c_double * (_P_N + 6 + _O_N))(*params)  # params | inputs | outputs
            self._addr = ctypes.addressof(self._cbuf)
            self._row = np.frombuffer(self._cbuf, dtype=float, count=9, offset=8 * (_P_N + 6))  # signals
            self._h = h0   # step of the increment computed in signals()
            self._kt, self._km, self._kh, self._kst = _NAN, None, _NAN, 0  # key (t, pose, h) and status of _cbuf
            self.signals, self.derivative, self.advance = self._ct_signals, self._ct_derivative, self._ct_advance

    def __repr__(self) -> str:
        st = "" if self.sample_time is None else f", sample_time={self.sample_time!r}"
        return f"CompiledDixonRegulator({self.gains!r}, setpoint={self.setpoint!r}{st})"

    def kernel_parameters(self) -> tuple[float, ...]:
        """The 9 numbers ``dixon_eval`` reads (k, alpha1, ln alpha0^2, ln delta_min^2, setpoint,
        2 alpha1, ln 2 alpha1): what :mod:`orchestrate.cosim.native_loop` hands its C loop."""
        return self._params

    def __reduce__(self):  # capsules and ctypes objects do not pickle: rebuild (process pools, sweeps)
        return (type(self), (self.gains, self.setpoint, self.sample_time, self._backend_request))

    # -- block interface (extension backend) ---------------------------------------------
    def signals(self, t: float, measured: np.ndarray, xc: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Fill ``out`` (``len(signal_names)``) with the signal row at ``t``; ``out[:2]`` are ``(v, omega)``."""
        return self._c_signals(self._ctx, t, measured, xc, np.empty(9) if out is None else out)

    def derivative(self, t: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        """``[phi']`` with ``phi' = k w / delta_d^2 + w Omega_1`` (15)-(16) [rad/s]."""
        return self._c_derivative(self._ctx, t, measured)

    def advance(self, t: float, h: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        """``[phi(t + h)]``, integrating ``phi'`` exactly over ``[t, t + h]`` with the pose (so ``w``) held."""
        return self._c_advance(self._ctx, t, h, measured, xc)

    # -- ctypes backend --------------------------------------------------------------------
    def _ct_eval(self, t, m, phi, h) -> int:
        b = self._cbuf
        b[9], b[10], b[11], b[12], b[13], b[14] = t, m[0], m[1], m[2], phi, h
        st = self._fn(self._addr)
        self._kt, self._km, self._kh, self._kst = t, m, (_NAN if st & _S_NO_STEP else h), st
        if st & _S_MEAS:
            self._km = None
            self._error(t, m)  # raises MeasurementError with the Python class's message
        return st

    @staticmethod
    def _pose(measured) -> list:
        try:
            return measured.tolist()[:3]
        except AttributeError:
            return [float(measured[0]), float(measured[1]), float(measured[2])]

    def _ct_signals(self, t, measured, xc, out=None):
        m = self._pose(measured)
        if self._ct_eval(t, m, float(xc[0]), self._h) & _S_OVF_INV:
            raise OverflowError("math range error")
        if out is None:
            return self._row.copy()
        out[:9] = self._row
        return out

    def _ct_derivative(self, t, measured, xc):
        m = self._pose(measured)
        st = self._kst if (t == self._kt and m == self._km) else self._ct_eval(t, m, 0.0, _NAN)
        if st & _S_OVF_INV:
            raise OverflowError("math range error")
        return np.array((self._cbuf[_P_N + 6 + 9],))

    def _ct_advance(self, t, h, measured, xc):
        if not h >= 0.0:
            raise StepError(f"advance needs a step h >= 0, got {h!r}")
        m = self._pose(measured)
        if t == self._kt and h == self._kh and m == self._km:
            st = self._kst
        else:
            st = self._ct_eval(t, m, 0.0, h)
            self._h = h
        if st & _S_W_ZERO:
            return np.array((float(xc[0]),))
        if st & _S_OVF_STEP:
            raise OverflowError("math range error")
        return np.array((float(xc[0]) + self._cbuf[_P_N + 6 + 10],))
