"""The arm as a robot description file (URDF), for physics engines and viewers.

This module owns :func:`to_urdf`, which writes the same arm that
:mod:`twolink_lib.dynamics` models as a URDF document: two slender rods on
two joints about the normal of the arm's plane, with each link's mass at
``r_i`` along it, its inertia about the centre of mass, viscous joint damping
``b_i`` and an effort (torque) limit. Any engine that reads URDF (MuJoCo,
Gazebo, PyBullet, Pinocchio) then simulates *our* arm, and
``tests/test_mujoco.py`` checks that MuJoCo's equations match ours.

Frames: from the course's plane to the world
--------------------------------------------
URDF engines put gravity along world -Z, while the course puts it along -y of
the arm's plane. The arm therefore moves in the vertical world X-Z plane:

* course ``x`` = world ``X``, course ``y`` = world ``Z`` (up), and the plane
  normal ``x cross y`` = world ``-Y``;
* the first joint's frame is the base frame turned by ``rpy = (pi/2, 0, 0)``
  (a quarter turn about X, which takes its local y to world Z and its local
  z to world -Y), so inside the link frames the coordinates *are* the course's
  ``(x, y)`` and both joint axes are local ``+z``;
* a positive joint angle is then a counter-clockwise turn seen with ``x`` to the
  right and ``y`` up (looking along world +Y), exactly the course's ``theta1``
  and ``theta2``, and a joint angle of zero points the link along +x.

The base link is fixed to the world (a URDF root without a floating joint);
it holds no mass.

Inertia: what the file says about the axes that never turn
----------------------------------------------------------
In each link frame the rod lies along local x and turns about local z, so only
``izz`` enters the planar dynamics; it is ``arm.I1`` or ``arm.I2``, the inertia
about the centre of mass (``m L**2 / 12`` by default). For the other two axes
the file states a physically sensible rod rather than zeros:

* ``iyy = izz``: a slender rod has ``m L**2 / 12`` about *both* transverse axes;
* ``ixx`` (about the rod's own axis) would be about zero for a slender rod, but
  MuJoCo rejects a zero principal moment and requires the three to satisfy the
  triangle inequality (``ixx + iyy >= izz`` and so on). The file gives the
  rod a nominal radius ``rho = L / 50`` and ``ixx = m rho**2 / 2`` (a solid
  cylinder), capped at ``izz`` so the triangle inequality holds for any
  ``I_i``. With ``iyy = izz`` that is all it takes.

Neither value changes the motion in the plane; they only make the file a
valid rigid body for every engine.

The paper's Gazebo URDF, by contrast, gives each link ``iyy = 0.0104 kg m^2``
at the centre of mass, which is ``m L**2 / 3``: the inertia about the link's
*end*, about four times Table 1's ``m L**2 / 12 = 0.0026 kg m^2``; and it sets
``ixx = izz = 0``, which is not a physical rigid body.

Joints and what URDF cannot say
-------------------------------
The joints are URDF ``continuous`` joints: revolute joints without position
stops, as in the model (``theta`` may wind up past ``pi``; a URDF ``revolute``
joint would need stops). URDF requires a velocity limit next to the effort
limit; the file states 1e4 rad/s, the speed beyond which
:func:`twolink_lib.simulate` declares a run diverged (``dynamics.MAX_SPEED``), so it never binds. URDF
has no gravity: set it in the engine (``g = arm.g`` along world -Z).
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ElementTree

from ._validation import is_real
from .arm import MAX_SPEED, ArmParams

# Characters an XML 1.0 document cannot hold at all, escaped or not (control characters but
# tab, newline and carriage return; lone surrogates; U+FFFE and U+FFFF).
_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]")

__all__ = ["to_urdf", "ROD_RADIUS_FRACTION"]

#: The nominal rod radius as a fraction of the link length, used for the
#: inertia about the rod's own axis and for the visual cylinder.
ROD_RADIUS_FRACTION = 1 / 50


def to_urdf(arm: ArmParams, torque_limit: float = 10.0, name: str = "twolink") -> str:
    """The arm as a URDF document, gravity to be set along world -Z.

    Parameters
    ----------
    arm : ArmParams
        The arm: ``L_i``, ``r_i``, ``m_i``, ``I_i`` (about the centre of mass)
        and the joint damping ``b_i``. ``arm.g`` is not in the file (URDF has
        no gravity); give it to the engine.
    torque_limit : float
        The joints' effort limit in N m, finite and > 0 (URDF needs a number).
    name : str
        The robot's name, non-empty.

    Returns
    -------
    str
        The URDF XML. Links ``base``, ``link1``, ``link2``; joints
        ``joint1`` (base to link1) and ``joint2`` (link1 to link2), both
        ``continuous`` about local z, which is world -Y: the joint angles are
        the course's ``theta1`` and ``theta2`` with the arm in the world X-Z
        plane (course ``x = X``, ``y = Z``).

    Raises
    ------
    TypeError
        If ``arm`` is not an :class:`~twolink_lib.arm.ArmParams`.
    ValueError
        If ``torque_limit`` is not a finite number > 0, or ``name`` is empty or
        holds a character that XML cannot hold (a control character such as
        ``"\x00"``). Characters XML must escape (``<``, ``&``, quotes) are escaped.

    Examples
    --------
    >>> from twolink_lib import PAPER_ARM
    >>> text = to_urdf(PAPER_ARM)
    >>> print(text.splitlines()[0])
    <robot name="twolink">
    >>> [line.strip() for line in text.splitlines() if "damping" in line]
    ['<dynamics damping="0.1" friction="0.0" />', '<dynamics damping="0.1" friction="0.0" />']
    >>> to_urdf(PAPER_ARM, torque_limit=math.inf)
    Traceback (most recent call last):
    ...
    ValueError: torque_limit = inf is not allowed: a URDF effort limit must be a finite number > 0 in N m.
    """
    if not isinstance(arm, ArmParams):
        raise TypeError(f"to_urdf() needs an ArmParams, not {type(arm).__name__}.")
    limit = float(torque_limit) if is_real(torque_limit) else math.nan
    if not (math.isfinite(limit) and limit > 0):
        raise ValueError(f"torque_limit = {torque_limit!r} is not allowed: "
                         "a URDF effort limit must be a finite number > 0 in N m.")
    if not (isinstance(name, str) and name.strip()):
        raise ValueError(f"name = {name!r} is not allowed: the robot needs a non-empty name.")
    bad = _NOT_XML.search(name)
    if bad:
        raise ValueError(f"name = {name!r} is not allowed: it holds {bad.group()!r}, a character that an XML "
                         "file cannot hold; use letters, digits, '_' or '-'.")

    robot = ElementTree.Element("robot", name=name)
    ElementTree.SubElement(robot, "link", name="base")
    links = (("link1", arm.L1, arm.r1, arm.m1, arm.I1, arm.b1),
             ("link2", arm.L2, arm.r2, arm.m2, arm.I2, arm.b2))
    parent, joint_origin = "base", {"xyz": "0 0 0", "rpy": f"{_number(math.pi / 2)} 0 0"}
    for index, (link_name, length, com, mass, inertia, damping) in enumerate(links, start=1):
        _add_rod(robot, link_name, length, com, mass, inertia)
        joint = ElementTree.SubElement(robot, "joint", name=f"joint{index}", type="continuous")
        ElementTree.SubElement(joint, "parent", link=parent)
        ElementTree.SubElement(joint, "child", link=link_name)
        ElementTree.SubElement(joint, "origin", **joint_origin)
        ElementTree.SubElement(joint, "axis", xyz="0 0 1")
        ElementTree.SubElement(joint, "limit", effort=_number(limit), velocity=_number(MAX_SPEED))
        ElementTree.SubElement(joint, "dynamics", damping=_number(damping), friction="0.0")
        # The next joint sits at the end of this link, in the same plane.
        parent, joint_origin = link_name, {"xyz": f"{_number(length)} 0 0", "rpy": "0 0 0"}
    ElementTree.indent(robot)
    return ElementTree.tostring(robot, encoding="unicode") + "\n"


def _add_rod(robot, link_name: str, length: float, com: float, mass: float, inertia: float) -> None:
    """A link along local x: mass at ``com``, inertias as the module docstring explains."""
    radius = ROD_RADIUS_FRACTION * length
    own_axis = min(mass * radius * radius / 2, inertia)   # a product: ** 2 can raise OverflowError
    link = ElementTree.SubElement(robot, "link", name=link_name)
    inertial = ElementTree.SubElement(link, "inertial")
    ElementTree.SubElement(inertial, "origin", xyz=f"{_number(com)} 0 0", rpy="0 0 0")
    ElementTree.SubElement(inertial, "mass", value=_number(mass))
    ElementTree.SubElement(inertial, "inertia", ixx=_number(own_axis), ixy="0", ixz="0",
                           iyy=_number(inertia), iyz="0", izz=_number(inertia))
    visual = ElementTree.SubElement(link, "visual")
    # URDF cylinders lie along local z; a quarter turn about y lays this one along the link.
    ElementTree.SubElement(visual, "origin", xyz=f"{_number(length / 2)} 0 0", rpy=f"0 {_number(math.pi / 2)} 0")
    geometry = ElementTree.SubElement(visual, "geometry")
    ElementTree.SubElement(geometry, "cylinder", radius=_number(radius), length=_number(length))


def _number(value: float) -> str:
    """A float as the shortest text that reads back to the same double."""
    return repr(float(value))
