"""The project's optional numba accelerator, in one place (``fast`` extra).

``numba`` is the module, or None when it is not installed or the environment variable ``RAILCOSIM_NUMBA=0`` is set
before import; ``AVAILABLE`` says which. Every compiled kernel has a numpy twin that callers use when AVAILABLE is
False, and the tests run both. ``njit(f)`` compiles ``f`` (disk-cached, no fastmath, GIL released) when numba is
available and returns ``f`` unchanged otherwise.
"""

from __future__ import annotations

import os

numba = None
if os.environ.get("RAILCOSIM_NUMBA", "1") != "0":
    try:  # optional accelerator (extra 'fast')
        import numba
    except ImportError:  # pragma: no cover
        numba = None

AVAILABLE = numba is not None

__all__ = ["AVAILABLE", "numba", "njit"]


def njit(f):
    """``numba.njit(cache=True, fastmath=False, nogil=True)(f)`` if numba is available, else ``f``."""
    return numba.njit(cache=True, fastmath=False, nogil=True)(f) if AVAILABLE else f
