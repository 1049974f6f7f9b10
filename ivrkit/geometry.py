"""The world of the assignment, as numbers: robot geometry, colours and joint limits.

Positions are in metres in the world frame (= the robot base frame, origin at the centre of the
yellow sphere, z up); angles in radians. The URDF files in ``urdf/`` carry the same numbers.

>>> from ivrkit import geometry
>>> geometry.SPHERE_COLOURS
('yellow', 'blue', 'green', 'red')
>>> float(sum(geometry.LINK_LENGTHS))  # the end effector's height at q = 0
9.0
"""

import math

import numpy as np

#: Lengths of link 1 (base to joints 2/3), link 2 (to joint 4) and link 3 (to the end effector), m.
LINK_LENGTHS = (2.5, 3.5, 3.0)

#: Radii of the three link cylinders, m.
LINK_RADII = (0.35, 0.2, 0.1)

#: Joint limits, ``(4, 2)`` radians: joint 1 about z, joint 2 about x, joint 3 about y, joint 4 about x.
JOINT_LIMITS = np.array([[-math.pi, math.pi]] + [[-math.pi / 2, math.pi / 2]] * 3)
JOINT_LIMITS.flags.writeable = False

#: Unit joint axes in each joint's parent frame.
JOINT_AXES = ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0))

#: The joint spheres, from the base out; ``red`` marks the end effector.
SPHERE_COLOURS = ("yellow", "blue", "green", "red")

#: Sphere radii, m.
SPHERE_RADII = {"yellow": 0.7, "blue": 0.6, "green": 0.4, "red": 0.3}

#: RGB colours in [0, 1] as the URDF gives them to the renderer.
RGB = {
    "yellow": (1.0, 1.0, 0.0),
    "blue": (0.0, 0.0, 1.0),
    "green": (0.0, 1.0, 0.0),
    "red": (1.0, 0.0, 0.0),
    "orange": (1.0, 0.6, 0.1),
    "link": (0.08, 0.08, 0.08),
    "base": (1.0, 1.0, 1.0),
}

#: Radius of the orange target sphere, m.
TARGET_RADIUS = 0.4

#: Size of the upright orange box (the obstacle) along x, y, z, m.
BOX_SIZE = (0.4, 0.4, 0.8)
