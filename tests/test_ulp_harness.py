"""The one-ulp harness really changes the rounding it claims to, in the library's compiled code too, both ways."""

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from tools.run_tests import ONE_ULP_CACHES, ONE_ULP_DIRECTIONS, one_ulp_cache, one_ulp_environment

PROBE = """
import numpy as np
from twolink_lib import PAPER_ARM, forward_kinematics, paper_scenario, simulate
print(repr(float(np.sin(0.3))), repr(float(np.cos(0.3))))
print(repr(float(forward_kinematics([0.3, 0.0], PAPER_ARM)[0])))   # 0.25 cos + 0.25 cos: exact scaling
print(repr(float(simulate(paper_scenario()).q[:, 0].sum())))   # the whole run: one sample may round back
from twolink_lib import _kernel
from twolink_lib._trig import sin_cos
print(*(repr(float(v)) for v in sin_cos(0.3)))
scenario = paper_scenario()   # a reference of zeros, which the harness cannot move: only the loop's own trigonometry
print(repr(float(_kernel.run(_kernel.pack(scenario, np.zeros((scenario.n_samples, 2))))[0].sum())))
single = np.float32(0.3)   # a board's float32 arithmetic (lesson 11): its own ulp, and it stays float32
print(float(np.sin(single).dtype == np.cos(single).dtype == np.float32), repr(float(np.sin(single))),
      repr(float(np.cos(single))))
"""

TOWARDS = {"up": np.inf, "down": -np.inf}


def run_probe(environment):
    completed = subprocess.run([sys.executable, "-c", PROBE], env=environment, capture_output=True, text=True,
                               timeout=300, check=True)
    return [float(word) for word in completed.stdout.split()]


@pytest.fixture(scope="module")
def exact():
    return run_probe({**os.environ, "TWOLINK_ULP_HARNESS": "0"})


def harness_cache(tmp_path, sin, cos):
    """The numba cache of a run with the functions moved ``sin`` and ``cos``.

    In `make test`, the cache tools/run_tests.py compiled under the harness for the one-ulp notebook
    sessions (which use it at the same time): this test then checks the very kernels those sessions run,
    and costs no compile of its own. Elsewhere an empty folder, so the probe compiles under the harness.
    """
    root = os.environ.get(ONE_ULP_CACHES)
    return one_ulp_cache(root, sin, cos) if root else str(tmp_path)


@pytest.mark.parametrize("sin, cos", ONE_ULP_DIRECTIONS)
def test_the_harness_moves_sin_and_cos_by_an_ulp_and_reaches_the_compiled_kernel(tmp_path, exact, sin, cos):
    shifted = run_probe(one_ulp_environment(harness_cache(tmp_path, sin, cos), sin, cos))
    assert shifted[0] == np.nextafter(exact[0], TOWARDS[sin])   # numpy's sine one ulp in its direction
    assert shifted[1] == np.nextafter(exact[1], TOWARDS[cos])   # and its cosine in its own
    assert shifted[2] != exact[2]                     # the library's formulas see the shifted cos
    assert shifted[3] != exact[3]                     # and so does the compiled closed loop
    assert abs(shifted[3] - exact[3]) < 1e-9          # by round-off, not by a different model
    assert shifted[4] == np.nextafter(exact[4], TOWARDS[sin])   # the engine's own sine and cosine too
    assert shifted[5] == np.nextafter(exact[5], TOWARDS[cos])
    assert shifted[6] != exact[6]                     # in its compiled loop too
    assert abs(shifted[6] - exact[6]) < 1e-9
    assert shifted[7] == exact[7] == 1.0              # float32 in, float32 out, as numpy's own
    single = {"up": np.float32(np.inf), "down": np.float32(-np.inf)}
    assert shifted[8] == np.nextafter(np.float32(exact[8]), single[sin])   # one float32 ulp, not a float64's
    assert shifted[9] == np.nextafter(np.float32(exact[9]), single[cos])


def test_an_unknown_direction_stops_the_interpreter_with_the_reason(tmp_path):
    environment = one_ulp_environment(str(tmp_path), "up", "sideways")
    completed = subprocess.run([sys.executable, "-c", "print('ran')"], env=environment, capture_output=True,
                               text=True, timeout=60)
    assert completed.returncode != 0 and "ran" not in completed.stdout
    assert "TWOLINK_ULP_COS = 'sideways' is not allowed: use 'up' or 'down'" in completed.stderr


def test_one_cache_serves_each_direction_its_own_functions(tmp_path):
    """numpy's shifted sin and cos are cached (a process loads them instead of compiling them), each direction
    under a function of its own: the cache of one never gives the other its results."""
    probe = "import numpy as np; print(repr(float(np.sin(0.3))), repr(float(np.cos(0.3))))"
    for direction in ("up", "down", "up"):
        completed = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120,
                                   env=one_ulp_environment(str(tmp_path), direction, direction), check=True)
        sine, cosine = (float(word) for word in completed.stdout.split())
        assert sine == np.nextafter(np.sin(0.3), TOWARDS[direction])
        assert cosine == np.nextafter(np.cos(0.3), TOWARDS[direction])
    assert {path.name.split("-")[0] for path in tmp_path.rglob("*.nbi")} == {
        "sitecustomize.sin_up", "sitecustomize.sin_down", "sitecustomize.cos_up", "sitecustomize.cos_down"}


HIDDEN = ("octave-cli", "octave", "/usr/bin/octave-cli", b"octave-cli", "roscore")


def test_on_the_stand_in_machine_which_finds_no_octave_nor_ros_but_finds_python(tmp_path):
    """Lessons 06 and 10 take their paths for a machine without GNU Octave and ROS 1; other programs are found."""
    probe = f"import shutil, sys; print([shutil.which(p) is None for p in {(*HIDDEN, sys.executable)!r}])"
    completed = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120,
                               env=one_ulp_environment(harness_cache(tmp_path, "up", "up")), check=True)
    assert completed.stdout.strip() == str([True] * len(HIDDEN) + [False])
    if shutil.which("octave-cli") is None or shutil.which("roscore") is None:
        pytest.skip("GNU Octave or ROS 1 is not installed here, so there was nothing to hide (CI installs both)")
