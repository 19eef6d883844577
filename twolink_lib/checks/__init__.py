"""Checks that teach: feedback on the exercises, one check per task.

This package owns the feedback of the course's exercises (``exercises/``).
Each ``check_*`` function takes what a student wrote (a function, or the
gains of the tuning task), calls it on many inputs, compares every answer with
the library's and prints one of three results:

* **passed**: what was verified, on which inputs and to what tolerance;
* **not yet right**: the first input that went wrong, the expected and the
  received value, and the likely cause. Causes are recognised by computing
  known mistakes on purpose (degrees instead of radians, the other elbow, no
  gravity or no damping, a 1-based index, a lost array dimension, no clipping,
  ...) and finding the one that gives exactly the answer received;
* **not attempted yet**: the function still raises ``NotImplementedError``.

A check never raises because an answer is wrong or missing, so a notebook
runs from top to bottom whatever state it is in. It returns a
:class:`CheckResult`, true when the task passed, whose ``score`` (1.0 or 0.0)
is the number an nbgrader test cell shows and nbgrader records as the grade.

The tuning task is judged by the closed-loop response rather than by
comparison: :func:`response_metrics` measures a run, :class:`TuningSpec`
says what is good enough (both live in :mod:`twolink_lib.metrics` and are
re-exported here for the exercise's locked cells), and :func:`check_tuning`
says which gain to move and why.

Where things are: ``_engine`` (the result type, the report, the comparison
loop and mistake recognition), ``_diagnosis`` (reading a failed call: the student's line, `*` for `@`,
1-based slices, shapes in words, inputs changed in place), ``_inputs`` (the inputs and hints several
checks share), and one module per lesson, ``lesson01`` to ``lesson07``.

Conventions are the library's: radians, ``theta2`` relative to link 1, state
``x = [theta1, theta2, dtheta1, dtheta2]``, SI units.
"""

from ..metrics import TUNING_SPEC, ResponseMetrics, TuningSpec, response_metrics
from ._engine import FAILED, NOT_ATTEMPTED, PASSED, CheckResult
from .lesson01 import check_kinetic_energy, check_mass_matrix, check_potential_energy
from .lesson02 import check_forward_kinematics, check_inverse_kinematics
from .lesson03 import check_state_derivative
from .lesson04 import check_control_loop, check_pid_step
from .lesson05 import check_tuning
from .lesson06 import check_matlab_acceleration, check_matlab_column, check_matlab_final_state, check_matlab_state_split
from .lesson07 import check_linearization, check_loop_stability
from .lesson08 import check_quantise, check_torque_limits
from .lesson09 import check_computed_torque, check_computed_torque_gains, check_gravity_feedforward
from .lesson10 import check_inertia_about_joint, check_ros_pid_step

__all__ = ["CheckResult", "PASSED", "FAILED", "NOT_ATTEMPTED",
           "check_potential_energy", "check_kinetic_energy", "check_mass_matrix",
           "check_forward_kinematics", "check_inverse_kinematics", "check_state_derivative",
           "check_pid_step", "check_control_loop",
           "TuningSpec", "TUNING_SPEC", "ResponseMetrics", "response_metrics", "check_tuning",
           "check_matlab_state_split", "check_matlab_column", "check_matlab_acceleration",
           "check_matlab_final_state", "check_linearization", "check_loop_stability"]
__all__ += ["check_inertia_about_joint", "check_ros_pid_step"]
__all__ += ["check_gravity_feedforward", "check_computed_torque_gains", "check_computed_torque"]
__all__ += ["check_torque_limits", "check_quantise"]
