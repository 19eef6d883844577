"""Where the sampled loop is stable, gain by gain: the limits behind the slider ranges and the bars.

This module owns the two poses at which lesson 07 freezes the arm, the stable range of each gain
there (:data:`STABILITY_LIMITS`, written out) and :func:`compute_stability_limits`, which
recomputes them with python-control.
"""

from __future__ import annotations

import math

from ..arm import PAPER_ARM
from ..sampled_loop import loop_spectral_radius, stability_limit
from ..scenario import PAPER_GAINS
from ..trajectory import PAPER_PATH, joint_reference
from .values import GAIN_KEYS

__all__ = ["STABILITY_POSES", "STABILITY_DT", "STABILITY_LIMITS", "compute_stability_limits"]

#: The two poses at rest where lesson 07 freezes the arm to find the sampled loop's limits: the
#: stretched start, and bent on the circle (the reference pose at t = 6 s), in rad.
STABILITY_POSES = {"start": (math.pi / 2, 0.0),
                   "bent": tuple(float(angle) for angle in joint_reference(PAPER_PATH, [6.0], PAPER_ARM)[0])}

#: The sample time at which :data:`STABILITY_LIMITS` hold, in s (the paper's).
STABILITY_DT = 0.01

#: For each gain, the range of that gain alone (the other five at the paper's values) over which
#: the sampled loop frozen at each pose of :data:`STABILITY_POSES` is stable, ``(lowest, highest)``
#: in the gain's units, at ``STABILITY_DT``. Computed by :func:`compute_stability_limits` (the upper
#: ends with :func:`twolink_lib.linear.stability_limit`, the lower ends by bisection of
#: :func:`twolink_lib.linear.loop_spectral_radius`); written out here, to 4 significant digits,
#: because importing python-control would cost the app about 0.8 s before its first paint, and
#: checked against a fresh computation by tests/test_dashboard.py. A PI loop needs some P, so the
#: Kp ranges start above 0; joint 1's Kd, too, has a floor.
STABILITY_LIMITS = {
    "kp1": {"start": (3.729, 67.81), "bent": (1.686, 258.7)},
    "kp2": {"start": (2.395, 26.22), "bent": (2.526, 50.25)},
    "ki1": {"start": (0.0, 459.2), "bent": (0.0, 1228.0)},
    "ki2": {"start": (0.0, 925.0), "bent": (0.0, 308.1)},
    "kd1": {"start": (0.2205, 2.638), "bent": (0.1021, 7.996)},
    "kd2": {"start": (0.0, 0.1854), "bent": (0.0, 1.722)},
}


def compute_stability_limits(dt: float = STABILITY_DT, gains: dict = PAPER_GAINS) -> dict:
    """The stable range of each gain at each pose of :data:`STABILITY_POSES`, the other gains ``gains``.

    Returns
    -------
    dict
        ``{gain: {pose: (lowest, highest)}}`` like :data:`STABILITY_LIMITS`, unrounded.
        ``lowest`` is 0 when the loop is stable with the gain at 0, otherwise the
        smallest stable value (bisection to a relative 1e-6).

    Raises
    ------
    ValueError
        If the loop is unstable at one of the poses with ``gains`` themselves.
    """
    limits = {}
    for name, key in GAIN_KEYS.items():
        limits[name] = {}
        for pose, q in STABILITY_POSES.items():
            def radius(value, key=key, q=q):
                trial = {term: list(values) for term, values in gains.items()}
                trial[key.term][key.joint] = value
                return loop_spectral_radius(PAPER_ARM, q, trial["kp"], trial["ki"], trial["kd"], dt)

            own = gains[key.term][key.joint]
            if not radius(own) < 1.0:
                raise ValueError(f"the loop is unstable at the {pose} pose with {name} = {own:g} itself.")
            low, high = 0.0, own
            if not radius(0.0) < 1.0:
                while high - low > 1e-6 * high:
                    middle = 0.5 * (low + high)
                    low, high = (low, middle) if radius(middle) < 1.0 else (middle, high)
            else:
                high = 0.0
            upper = stability_limit(PAPER_ARM, q, gains["kp"], gains["ki"], gains["kd"], dt, joint=key.joint,
                                    term=key.term)
            limits[name][pose] = (high, upper)
    return limits
