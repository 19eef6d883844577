"""How the library compiles its loops: numba with a cache, or without one where nothing may be written.

This private module owns :func:`compiled`, the decorator of every numba
kernel of the library (the closed loop in ``_kernel``, the batch metrics in
``metrics``), so that all of them cache the same way and fall back the same
way.
"""

from __future__ import annotations

from numba import njit

__all__ = ["compiled"]


def compiled(**options):
    """``njit(cache=True, error_model="numpy", **options)``, or without the cache where numba may write nothing.

    numba caches next to the sources, or in ``~/.cache/numba`` when they are read-only; with neither
    writable (a read-only install and no home folder) it refuses to decorate at all. Then the
    kernels are compiled once per session instead, and nothing is written anywhere.
    numpy's error model: a division by zero gives inf or NaN (which the loops
    already handle) instead of a Python exception, whose check would keep
    loops over several gain sets from compiling to vector instructions.

    >>> double = compiled()(lambda x: 2.0 * x)
    >>> double(1.5)
    3.0
    """
    def decorate(function):
        try:
            return njit(cache=True, error_model="numpy", **options)(function)
        except RuntimeError:   # "cannot cache function ...: no locator available"
            return njit(error_model="numpy", **options)(function)
    return decorate
