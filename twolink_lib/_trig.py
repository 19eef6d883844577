"""Sine and cosine in plain arithmetic, for the compiled loop's vector instructions.

This private module owns :func:`sin_cos`, the trigonometry of the fast
engine's equations of motion. numba compiles ``np.sin`` and ``np.cos`` to
calls of the C library, one angle at a time, and those calls were about
two thirds of the engine's time. Written as a reduction and two
polynomials, with no call and no branch, the same arithmetic runs for the
eight gain sets that ``twolink_lib._kernel`` integrates together in one
vector instruction each, about four times faster per set. Every operation
is an IEEE-rounded add, multiply or floor, so a set's result is the same
bits whether its neighbours in the vector are other sets or nothing.

The method (the one of Cody and Waite, and of the fdlibm library):

* reduction: ``k = floor(x 2/pi + 1/2)`` and ``r = x - k pi/2`` with pi/2 in
  three parts, the first two of 33 bits so that ``k * part`` is exact for
  ``|k| < 2**20``, that is ``|x|`` up to about 1.6e6 rad (the engine stops a
  run at ``MAX_ANGLE`` = 1e6 rad);
* on ``|r| <= pi/4``: the odd polynomial of degree 13 for ``sin r`` and the
  even one of degree 12 for ``cos r``, with fdlibm's minimax coefficients;
* the quarter turn ``k mod 4`` swaps and negates the two.

Measured against numpy over 10**6 angles in each of [-pi/4, pi/4], [-10, 10]
and [-1e6, 1e6] rad: within 2 units in the last place of numpy's values and
within 2**-52 of them (``tests/test_trig.py``), so the engine's results move
by round-off only (its tests against the reference engine are unchanged).
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

__all__ = ["sin_cos"]

# pi/2 = _PIO2_HIGH + _PIO2_MIDDLE + _PIO2_LOW; the first two have 33 significant bits.
_PIO2_HIGH = 1.57079632673412561417e+00
_PIO2_MIDDLE = 6.07710050630396597660e-11
_PIO2_LOW = 2.02226624871116645580e-21
_TWO_OVER_PI = 6.36619772367581382433e-01
# sin r = r + r z (S1 + z (S2 + ... + z S6)) and cos r = 1 - z/2 + z^2 (C1 + ... + z C6), z = r^2.
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@register_jitable(forceinline=True)
def sin_cos(x):
    """``(sin x, cos x)`` of a float ``x`` in rad, within 2 units in the last place of numpy's.

    Inlined into its caller (LLVM's ``alwaysinline``), so a loop over
    several angles compiles to vector instructions. Non-finite ``x`` gives
    NaN for both.

    >>> s, c = sin_cos(2.0)
    >>> bool(abs(s - np.sin(2.0)) < 1e-15 and abs(c - np.cos(2.0)) < 1e-15)
    True
    >>> [float(round(v, 12)) + 0.0 for v in sin_cos(-np.pi / 2)]
    [-1.0, 0.0]
    """
    k = np.floor(x * _TWO_OVER_PI + 0.5)
    r = ((x - k * _PIO2_HIGH) - k * _PIO2_MIDDLE) - k * _PIO2_LOW
    z = r * r
    sine = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    cosine = 1.0 - 0.5 * z + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    quarter = k - 4.0 * np.floor(0.25 * k)   # k mod 4, as a float: 0, 1, 2 or 3
    odd = (quarter == 1.0) | (quarter == 3.0)
    s = cosine if odd else sine
    c = sine if odd else cosine
    s = -s if quarter >= 2.0 else s
    c = -c if (quarter == 1.0) | (quarter == 2.0) else c
    return s, c
