"""One ulp off: numpy's sin and cos, and the fast engine's own, rounded by one unit in the last place.

A stand-in for another CPU, compiler or libm. `make test` puts this folder on
PYTHONPATH for extra nbval runs of every lesson and solution; Python then
imports this module at start-up in every process, notebook kernels included,
and the lessons must print the same text as with the exact functions.

``TWOLINK_ULP_HARNESS=1`` turns it on. ``TWOLINK_ULP_SIN`` and
``TWOLINK_ULP_COS`` say which way each function's results move, ``up``
(towards +inf, the default) or ``down``: another libm rounds some results
one way and some the other, and a printed digit that survives both
functions moving up can still flip when they move apart.

The replacements of numpy's functions are numba ufuncs, so compiled code
that calls ``np.sin`` and ``np.cos`` compiles with them too. Python calls
them at two to three times a numpy ufunc's cost (numba's own call took ten
times: lesson 11 ran twice as long under the harness), a float32 argument
moves by a float32 ulp and stays float32, and each process loads their
loops from numba's cache rather than compiling them (about 0.3 CPU-s a
notebook kernel). Each direction is a function of its own, so that the
cache never serves one direction's code for the other. The fast engine's
loop computes its trigonometry itself (``twolink_lib._trig``, so
that it vectorises); an import hook replaces that module's ``sin_cos`` by
one whose results move the same ways before the loop is compiled (with a
cache folder of its own: a kernel cached with the exact functions would hide
the change).

On the stand-in machine ``shutil.which`` finds no GNU Octave and no ROS 1
(no ``octave``, ``octave-cli`` or ``roscore``), the way lessons 06 and 10
look for them; a program run by its bare name would still be found. The
lessons print the same either way (what those tools print is not compared,
and lesson 06's check of Octave against the library is left to the strict
session), Octave's closed loop cost lesson 06 some 18 CPU-s in each
direction and the ROS graph lesson 10 some 4, and the lessons take the path
of a student's machine without them, which no other run of `make test` does.
"""

import os

if os.environ.get("TWOLINK_ULP_HARNESS") == "1":
    import importlib.abc
    import importlib.machinery
    import sys

    import numpy as np
    from numba.extending import register_jitable
    from numba.np.ufunc.dufunc import DUFunc

    TOWARDS = {"up": np.inf, "down": -np.inf}
    directions = {name: os.environ.get(f"TWOLINK_ULP_{name.upper()}", "up") for name in ("sin", "cos")}
    for name, direction in directions.items():
        if direction not in TOWARDS:
            sys.exit(f"tests/ulp_harness: TWOLINK_ULP_{name.upper()} = {direction!r} is not allowed: use 'up' or 'down'.")
    # Module-level numbers: numba compiles them into sin_cos_one_ulp_off as constants (the loop that calls it
    # is cached in each direction's own cache folder).
    SIN_TOWARDS, COS_TOWARDS = TOWARDS[directions["sin"]], TOWARDS[directions["cos"]]

    exact_sin, exact_cos = np.sin, np.cos

    # float32 infinities: a float64 one would make a float32 result's neighbour a float64's, which rounds back.
    UP, DOWN = np.float32(np.inf), np.float32(-np.inf)

    # The direction is written in each function's code, not read from a global, because numba's cache keys a
    # function by its code: one function for both directions would load one direction's loops for the other.
    def sin_up(x):
        return np.nextafter(exact_sin(x), UP)

    def sin_down(x):
        return np.nextafter(exact_sin(x), DOWN)

    def cos_up(x):
        return np.nextafter(exact_cos(x), UP)

    def cos_down(x):
        return np.nextafter(exact_cos(x), DOWN)

    class OneUlpOff(DUFunc):
        """A numba ufunc whose loops are all compiled up front, called by Python as the numpy ufunc it builds.

        DUFunc's own ``__call__`` first looks for overrides and for types it could still compile, 1.4 us a
        scalar call against numpy's 0.2: that doubled the time of lessons that call sin and cos from Python.
        """

        def __call__(self, *args, **kws):
            return self.ufunc(*args, **kws)

    def one_ulp_off(function):
        ufunc = OneUlpOff(function, cache=True)
        # float32 first, as in numpy's own loops: numpy takes the first loop an input casts to safely, and
        # float64 first made np.sin of a float32 a float64 (lesson 11's board arithmetic left float32).
        for signature in ("float32(float32)", "float64(float64)"):
            ufunc.add(signature)
        ufunc.disable_compile()
        return ufunc

    functions = {"sin": {"up": sin_up, "down": sin_down}, "cos": {"up": cos_up, "down": cos_down}}
    np.sin, np.cos = (one_ulp_off(functions[name][directions[name]]) for name in ("sin", "cos"))

    exact_sin_cos = None   # the engine's own, once twolink_lib._trig has been imported

    @register_jitable(forceinline=True)
    def sin_cos_one_ulp_off(x):
        s, c = exact_sin_cos(x)
        return np.nextafter(s, SIN_TOWARDS), np.nextafter(c, COS_TOWARDS)

    class ShiftTheEnginesTrigonometry(importlib.abc.MetaPathFinder):
        """Runs twolink_lib._trig as usual, then puts sin_cos_one_ulp_off in place of its sin_cos."""

        def find_spec(self, name, path, target=None):
            if name != "twolink_lib._trig":
                return None
            spec = importlib.machinery.PathFinder.find_spec(name, path)
            run_module = spec.loader.exec_module

            def exec_module(module):
                global exact_sin_cos
                run_module(module)
                exact_sin_cos, module.sin_cos = module.sin_cos, sin_cos_one_ulp_off

            spec.loader.exec_module = exec_module
            return spec

    sys.meta_path.insert(0, ShiftTheEnginesTrigonometry())

    import shutil

    find_program = shutil.which

    def which_but_octave_and_ros(command, *args, **kwargs):
        if os.path.basename(os.fsdecode(command)) in ("octave", "octave-cli", "roscore"):
            return None
        return find_program(command, *args, **kwargs)

    shutil.which = which_but_octave_and_ros
