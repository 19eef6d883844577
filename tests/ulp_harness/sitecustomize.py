"""One ulp off: numpy's sin and cos, and the fast engine's own, rounded upwards by one unit in the last place.

A stand-in for another CPU, compiler or libm. `make test` puts this folder on
PYTHONPATH for one extra nbval run of every lesson and solution; Python then
imports this module at start-up in every process, notebook kernels included,
and the lessons must print the same text as with the exact functions.

The replacements of numpy's functions are numba ufuncs, so compiled code
that calls ``np.sin`` and ``np.cos`` compiles with them too. The fast
engine's loop computes its trigonometry itself (``twolink_lib._trig``, so
that it vectorises); an import hook replaces that module's ``sin_cos`` by
one whose results are also one ulp up before the loop is compiled (with a
cache folder of its own: a kernel cached with the exact functions would hide
the change).
"""

import os

if os.environ.get("TWOLINK_ULP_HARNESS") == "1":
    import importlib.abc
    import importlib.machinery
    import sys

    import numpy as np
    from numba import vectorize
    from numba.extending import register_jitable

    exact_sin, exact_cos = np.sin, np.cos

    @vectorize(["float64(float64)", "float32(float32)"], cache=False)
    def sin_one_ulp_up(x):
        return np.nextafter(exact_sin(x), np.inf)

    @vectorize(["float64(float64)", "float32(float32)"], cache=False)
    def cos_one_ulp_up(x):
        return np.nextafter(exact_cos(x), np.inf)

    np.sin, np.cos = sin_one_ulp_up, cos_one_ulp_up

    exact_sin_cos = None   # the engine's own, once twolink_lib._trig has been imported

    @register_jitable(forceinline=True)
    def sin_cos_one_ulp_up(x):
        s, c = exact_sin_cos(x)
        return np.nextafter(s, np.inf), np.nextafter(c, np.inf)

    class ShiftTheEnginesTrigonometry(importlib.abc.MetaPathFinder):
        """Runs twolink_lib._trig as usual, then puts sin_cos_one_ulp_up in place of its sin_cos."""

        def find_spec(self, name, path, target=None):
            if name != "twolink_lib._trig":
                return None
            spec = importlib.machinery.PathFinder.find_spec(name, path)
            run_module = spec.loader.exec_module

            def exec_module(module):
                global exact_sin_cos
                run_module(module)
                exact_sin_cos, module.sin_cos = module.sin_cos, sin_cos_one_ulp_up

            spec.loader.exec_module = exec_module
            return spec

    sys.meta_path.insert(0, ShiftTheEnginesTrigonometry())
