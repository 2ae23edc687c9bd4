"""Optional numba compilation of the scalar hot-path kernels.

``njit`` compiles a function with numba (``nopython``, ``cache=True``: the
machine code is written next to the source, in ``__pycache__``, and reused by
later processes) when numba is installed, and leaves it a plain Python
function otherwise — the same source runs either way. Either way the plain
Python function stays reachable as ``kernel.py_func`` (the tests compare the
two).

Set ``COSIM_NO_JIT=1`` in the environment to run the plain Python kernels
even with numba installed (numba's own ``NUMBA_DISABLE_JIT=1`` works too).

numba's cache of a kernel is checked against its own source file only: a kernel
that calls one from another module (``dynamics._structure_step`` calls
``newmark._kept_free_response``) keeps the callee's old machine code when only
the callee's file changes. After editing a kernel in a checkout, delete the
``*.nbi`` / ``*.nbc`` files under ``src/cosim`` (a fresh clone, an installed
release and each FMU's bundled copy compile afresh).
"""

from __future__ import annotations

import os

try:  # pragma: no cover - depends on the environment
    if os.environ.get("COSIM_NO_JIT", "") not in ("", "0"):
        raise ImportError("COSIM_NO_JIT is set")
    from numba import njit as _numba_njit

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - depends on the environment
    _numba_njit = None
    HAVE_NUMBA = False

__all__ = ["HAVE_NUMBA", "njit"]


def njit(fn):
    """Compile ``fn`` with numba (nopython, cached, no fastmath), or return it unchanged.

    No fastmath: the compiled kernels follow IEEE arithmetic like Python does.
    """
    if _numba_njit is None:
        fn.py_func = fn
        return fn
    return _numba_njit(cache=True, nogil=True)(fn)
