"""The world as pybullet draws it: its bodies, their pose, and one camera's image.

The Sim and its render worker (:mod:`ivrkit.render.worker`) build the same world with
:func:`load_world` and draw it with :func:`draw`; :func:`pose` and :func:`place` carry all that
moves from one client to another.
"""

import os
import sys
from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np

from ivrkit.data import urdf_path


def import_pybullet():
    """Import pybullet without the build-time banner its C code writes to stderr.

    In a notebook that banner shows as a red stderr box above the first output, which students
    read as an error.

    >>> import_pybullet().__name__
    'pybullet'
    """
    if sys.modules.get("pybullet") is not None:
        return sys.modules["pybullet"]
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
            try:
                import pybullet
            except ImportError as error:
                raise ImportError("ivrkit.Sim needs the pybullet module, which is not installed "
                                  "here: pip install -r environment.txt") from error
    finally:
        os.dup2(saved, 2)
        os.close(saved)
    return pybullet


pybullet = import_pybullet()

#: The two robots, and the URDF each is built from: ``"black"`` is option 4.3's arm, its joint
#: spheres the links' near-black.
ROBOTS = {"coloured": "robot", "black": "robot_black"}

#: The renderer's clipping planes, metres from the camera.
NEAR, FAR = 1.0, 60.0


@dataclass(frozen=True)
class Light:
    """One render's light: pybullet's coefficients and the direction towards the light."""

    ambient: float
    diffuse: float
    specular: float
    direction: tuple


@dataclass(frozen=True)
class Bodies:
    """pybullet's ids of the world's three bodies in one client."""

    robot: int
    target: int
    box: int


def load_world(client, robot):
    """Load the robot (``"coloured"`` or ``"black"``), the orange sphere and the box.

    Returns
    -------
    Bodies

    >>> client = pybullet.connect(pybullet.DIRECT)
    >>> load_world(client, "black")
    Bodies(robot=0, target=1, box=2)
    >>> pybullet.disconnect(client)
    """
    robot_id = pybullet.loadURDF(urdf_path(ROBOTS[robot]), useFixedBase=True,
                                 flags=pybullet.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client)
    return Bodies(robot_id, pybullet.loadURDF(urdf_path("target_sphere"), physicsClientId=client),
                  pybullet.loadURDF(urdf_path("box"), physicsClientId=client))


def pose(client, bodies):
    """``(n + 14,) float``: every joint's position, then the sphere's and the box's position and
    quaternion -- all that moves in the world.

    >>> client = pybullet.connect(pybullet.DIRECT)
    >>> pose(client, load_world(client, "coloured")).shape   # 5 joints, 2 x 7 of the bodies
    (19,)
    >>> pybullet.disconnect(client)
    """
    joints = range(pybullet.getNumJoints(bodies.robot, physicsClientId=client))
    q = [state[0] for state in pybullet.getJointStates(bodies.robot, joints,
                                                       physicsClientId=client)]
    for body in (bodies.target, bodies.box):
        position, orientation = pybullet.getBasePositionAndOrientation(body,
                                                                       physicsClientId=client)
        q += list(position) + list(orientation)
    return np.array(q, dtype=float)


def place(client, bodies, values):
    """Put the world in ``client`` in the :func:`pose` ``values``.

    >>> client, mirror = (pybullet.connect(pybullet.DIRECT) for _ in range(2))
    >>> bodies, copies = load_world(client, "coloured"), load_world(mirror, "coloured")
    >>> pybullet.resetJointState(bodies.robot, 1, 0.7, physicsClientId=client)
    >>> place(mirror, copies, pose(client, bodies))
    >>> float(pose(mirror, copies)[1])
    0.7
    >>> pybullet.disconnect(client), pybullet.disconnect(mirror)
    (None, None)
    """
    joints = len(values) - 14
    for joint in range(joints):
        pybullet.resetJointState(bodies.robot, joint, values[joint], physicsClientId=client)
    for k, body in enumerate((bodies.target, bodies.box)):
        start = joints + 7 * k
        pybullet.resetBasePositionAndOrientation(body, values[start:start + 3].tolist(),
                                                 values[start + 3:start + 7].tolist(),
                                                 physicsClientId=client)


class Drawing(NamedTuple):
    """One camera as pybullet drew it.

    ``image`` is ``(size, size, 3) uint8`` RGB; ``segmentation`` ``(size, size) int``, each
    pixel's body and link (when the flags ask for it); ``buffer`` the ``(size, size)`` depth
    buffer, 0 at :data:`NEAR` to 1 at :data:`FAR` (:meth:`depth` turns it into metres).
    """

    image: np.ndarray
    segmentation: np.ndarray
    buffer: np.ndarray

    def depth(self):
        """``(size, size)`` float: each pixel's surface distance along the optical axis, metres."""
        buffer = np.asarray(self.buffer, dtype=float).reshape(self.image.shape[:2])
        return FAR * NEAR / (FAR - (FAR - NEAR) * buffer)


def draw(client, size, view, projection, light, flags=None):
    """Draw one camera: its RGB image, segmentation and depth (a :class:`Drawing`).

    >>> from ivrkit.camera import default_cameras
    >>> camera, client = default_cameras(32)[0], pybullet.connect(pybullet.DIRECT)
    >>> bodies = load_world(client, "coloured")
    >>> light = Light(ambient=0.5, diffuse=0.5, specular=0.05, direction=(1.0, -1.0, 2.0))
    >>> drawing = draw(client, 32, camera.gl_view_matrix(),
    ...                camera.gl_projection_matrix(near=NEAR, far=FAR), light)
    >>> drawing.image.shape, drawing.image.dtype, drawing.segmentation.shape
    ((32, 32, 3), dtype('uint8'), (32, 32))
    >>> depth = drawing.depth()
    >>> bool(NEAR < depth.min() < depth.max() <= FAR)
    True
    >>> pybullet.disconnect(client)
    """
    flags = pybullet.ER_NO_SEGMENTATION_MASK if flags is None else flags
    _, _, rgba, buffer, seg = pybullet.getCameraImage(
        size, size, view, projection, lightDirection=list(light.direction),
        lightAmbientCoeff=light.ambient, lightDiffuseCoeff=light.diffuse,
        lightSpecularCoeff=light.specular, shadow=0, renderer=pybullet.ER_TINY_RENDERER,
        flags=flags, physicsClientId=client)
    # RGBA to RGB: OpenCV drops the alpha about 40x faster than numpy's strided copy (2.4 ms
    # for 800 px), the same bytes.
    image = cv2.cvtColor(np.asarray(rgba, dtype=np.uint8).reshape(size, size, 4),
                         cv2.COLOR_RGBA2RGB)
    return Drawing(image, np.asarray(seg).reshape(size, size), buffer)
