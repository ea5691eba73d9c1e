"""The threads of the LAPACK that JAX calls on the CPU (theory 3.8e).

jaxlib's CPU LU factorisations and triangular solves call the LAPACK and BLAS that SciPy's
``cython_lapack``/``cython_blas`` link: in SciPy's wheels its own OpenBLAS
(``scipy.libs/libscipy_openblas-*.so``). That OpenBLAS starts a thread per core and, after a
call on a matrix large enough to split, its threads spin waiting for the next call. XLA's own
thread pool already runs a solve on every core, so the spinning threads took a core from the
Biot-Savart kernels that run next: the rotor's loads kernel took 0.36 ms a call inside the
solve and 0.19 ms with one OpenBLAS thread (measured, session 22); the paper case's gradient
52-64 ms against 34-39 ms, its solve 11.5-16 against 8.6-10.5 ms (one process, alternating).

So once a process computes (:mod:`fduvlm.core` imported), fduvlm sets that OpenBLAS to one
thread, unless the user chose:

* ``FDUVLM_LAPACK_THREADS``: a whole number of threads (>= 1) to set instead, or ``keep`` to
  leave OpenBLAS as it is;
* ``OPENBLAS_NUM_THREADS``, ``GOTO_NUM_THREADS`` or ``OMP_NUM_THREADS`` set: OpenBLAS read
  them itself and is left as it is.

It applies to the whole process: SciPy's dense linear algebra (``scipy.linalg``, OpenMDAO's
``DirectSolver``) runs on that many threads too. NumPy's own OpenBLAS (``numpy.libs``) is not
touched. Where no OpenBLAS is found (another BLAS, another platform) nothing is changed;
:func:`status` says what was done.
"""

from __future__ import annotations

import ctypes
import os

_ENV = "FDUVLM_LAPACK_THREADS"
_USER_VARS = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")
_SETTERS = ("scipy_openblas_set_num_threads", "openblas_set_num_threads")
_GETTERS = ("scipy_openblas_get_num_threads", "openblas_get_num_threads")
_state: dict = {"status": None}  # what limit_lapack_threads did, once per process


def requested():
    """The threads to set (an int), or None to leave OpenBLAS alone, from the environment;
    a bad ``FDUVLM_LAPACK_THREADS`` raises :class:`~fduvlm.FduvlmInputError`."""
    env = os.environ.get(_ENV)
    if env is None:
        if any(os.environ.get(v) for v in _USER_VARS):
            return None
        return 1
    if env.strip().lower() == "keep":
        return None
    from .errors import check_thread_count

    return check_thread_count(_ENV, env, " or 'keep'")


def _loaded_openblas():
    """Paths of the OpenBLAS libraries loaded in this process, NumPy's own left out."""
    try:
        with open("/proc/self/maps") as fh:
            paths = {line.split(None, 5)[-1].strip() for line in fh if "openblas" in line}
    except OSError:
        return []
    return sorted(p for p in paths if p.startswith("/") and "numpy.libs" not in p
                  and ".so" in os.path.basename(p))


def _symbol(lib, names):
    for name in names:
        fn = getattr(lib, name, None)
        if fn is not None:
            return fn
    return None


def limit_lapack_threads() -> dict:
    """Set the threads of the OpenBLAS behind JAX's CPU LAPACK (see the module docstring),
    once per process. Returns :func:`status`."""
    if _state["status"] is not None:
        return _state["status"]
    n = requested()
    out = {"requested": n, "libraries": {}}
    if n is not None:
        try:  # the LAPACK jaxlib calls: loads SciPy's OpenBLAS (jaxlib's first LU would)
            import scipy.linalg.cython_lapack  # noqa: F401
        except ImportError:
            pass
        for path in _loaded_openblas():
            try:
                lib = ctypes.CDLL(path)
            except OSError:
                continue
            setter, getter = _symbol(lib, _SETTERS), _symbol(lib, _GETTERS)
            if setter is None:
                continue
            setter.argtypes, setter.restype = [ctypes.c_int], None
            setter(n)
            out["libraries"][path] = int(getter()) if getter is not None else n
    _state["status"] = out
    return out


def status() -> dict:
    """What :func:`limit_lapack_threads` did: ``requested`` (threads, or None: left alone)
    and ``libraries`` (each OpenBLAS set, with the threads it reports now)."""
    return limit_lapack_threads()
