"""One ulp off: numpy's sin and cos rounded upwards by one unit in the last place.

A stand-in for another CPU, compiler or libm. `make test` puts this folder on
PYTHONPATH for one extra nbval run of every lesson and solution; Python then
imports this module at start-up in every process, notebook kernels included,
and the lessons must print the same text as with the exact functions.

The replacements are numba ufuncs, so the library's compiled kernels, which
call ``np.sin`` and ``np.cos``, compile with them too (with a cache folder of
their own: a kernel cached with the exact functions would hide the change).
"""

import os

if os.environ.get("TWOLINK_ULP_HARNESS") == "1":
    import numpy as np
    from numba import vectorize

    exact_sin, exact_cos = np.sin, np.cos

    @vectorize(["float64(float64)", "float32(float32)"], cache=False)
    def sin_one_ulp_up(x):
        return np.nextafter(exact_sin(x), np.inf)

    @vectorize(["float64(float64)", "float32(float32)"], cache=False)
    def cos_one_ulp_up(x):
        return np.nextafter(exact_cos(x), np.inf)

    np.sin, np.cos = sin_one_ulp_up, cos_one_ulp_up
