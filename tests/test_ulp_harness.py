"""The one-ulp harness really changes the rounding it claims to, in the library's compiled code too."""

import os
import subprocess
import sys

import numpy as np

from tools.run_tests import one_ulp_environment

PROBE = """
import numpy as np
from twolink_lib import PAPER_ARM, forward_kinematics, paper_scenario, simulate
print(repr(float(np.cos(0.3))))
print(repr(float(forward_kinematics([0.3, 0.0], PAPER_ARM)[0])))   # 0.25 cos + 0.25 cos: exact scaling
print(repr(float(simulate(paper_scenario()).q[:, 0].sum())))   # the whole run: one sample may round back
from twolink_lib import _kernel
from twolink_lib._trig import sin_cos
print(repr(float(sin_cos(0.3)[1])))
scenario = paper_scenario()   # a reference of zeros, which the harness cannot move: only the loop's own trigonometry
print(repr(float(_kernel.run(_kernel.pack(scenario, np.zeros((scenario.n_samples, 2))))[0].sum())))
"""


def run_probe(environment):
    completed = subprocess.run([sys.executable, "-c", PROBE], env=environment, capture_output=True, text=True,
                               timeout=300, check=True)
    return [float(line) for line in completed.stdout.split()]


def test_the_harness_moves_cos_by_an_ulp_and_reaches_the_compiled_kernel(tmp_path):
    exact = run_probe({**os.environ, "TWOLINK_ULP_HARNESS": "0"})
    shifted = run_probe(one_ulp_environment(str(tmp_path)))
    assert shifted[0] == np.nextafter(exact[0], np.inf)   # cos one ulp up
    assert shifted[1] != exact[1]                     # the library's formulas see the shifted cos
    assert shifted[2] != exact[2]                     # and so does the compiled closed loop
    assert abs(shifted[2] - exact[2]) < 1e-9          # by round-off, not by a different model
    assert shifted[3] == np.nextafter(exact[3], np.inf)   # the engine's own cosine one ulp up
    assert shifted[4] != exact[4]                     # in its compiled loop too
    assert abs(shifted[4] - exact[4]) < 1e-9
