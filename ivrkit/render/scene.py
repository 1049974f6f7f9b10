"""The world as pybullet draws it: its bodies, their pose, and one camera's image.

The Sim and its render worker (:mod:`ivrkit.render.worker`) build the same world with
:func:`load_world` and draw it with :func:`draw`; :func:`pose` and :func:`place` carry all that
moves from one client to another.
"""

import os
import struct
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

    ``image`` is ``(size, size, 3) uint8`` RGB; ``segmentation`` ``(size, size) int32``, each
    pixel's body and link (None unless the flags ask for it); ``buffer`` the ``(size, size)
    float32`` depth buffer, 0 at :data:`NEAR` to 1 at :data:`FAR` (None unless asked for;
    :meth:`depth` turns it into metres).
    """

    image: np.ndarray
    segmentation: np.ndarray
    buffer: np.ndarray

    def depth(self):
        """``(size, size)`` float: each pixel's surface distance along the optical axis, metres."""
        buffer = np.asarray(self.buffer, dtype=float).reshape(self.image.shape[:2])
        return FAR * NEAR / (FAR - (FAR - NEAR) * buffer)


#: What the renderer clears a view to, where it draws nothing: white (255 in every channel), the
#: depth buffer's value just short of the far plane, and no body (segmentation -1).
BACKGROUND = 255
CLEAR_BUFFER = np.float32(1.0) - np.float32(2.0 ** -24)
CLEAR_SEGMENTATION = -1

#: How this pybullet hands back its buffers: ``"numpy"`` (the official build: arrays) or
#: ``"tuples"`` (the pybullet-arm64 fork, built without NumPy: Python tuples, which
#: :func:`draw` turns into arrays by the fastest route measured).
BUFFERS = "numpy" if pybullet.isNumpyEnabled() else "tuples"


def draw(client, size, view, projection, light, flags=None, *, regions=None, depth=False):
    """Draw one camera: its RGB image, and its segmentation and depth if asked (a :class:`Drawing`).

    Parameters
    ----------
    client : int
    size : int, pixels
    view, projection : sequence of 16 float
        The camera's OpenGL matrices.
    light : Light
    flags : int or None
        pybullet's ``getCameraImage`` flags (None: no segmentation). With
        ``ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX`` the drawing has its segmentation.
    regions : list of (column, row, end_column, end_row) or None
        Draw only these rectangles of the view (:func:`ivrkit.render.regions.rectangles`), each
        with the off-axis projection of its part of the frustum, onto the background the
        renderer clears to (:data:`BACKGROUND`...); None draws the whole view at once.
    depth : bool
        Whether to keep the depth buffer (it is converted, on the fork, only when asked for).

    >>> from ivrkit.camera import default_cameras
    >>> camera, client = default_cameras(32)[0], pybullet.connect(pybullet.DIRECT)
    >>> bodies = load_world(client, "coloured")
    >>> light = Light(ambient=0.5, diffuse=0.5, specular=0.05, direction=(1.0, -1.0, 2.0))
    >>> view, projection = camera.gl_view_matrix(), camera.gl_projection_matrix(NEAR, FAR)
    >>> drawing = draw(client, 32, view, projection, light,
    ...                pybullet.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX, depth=True)
    >>> drawing.image.shape, drawing.image.dtype, drawing.segmentation.shape
    ((32, 32, 3), dtype('uint8'), (32, 32))
    >>> depth = drawing.depth()
    >>> bool(NEAR < depth.min() < depth.max() <= FAR)
    True
    >>> part = draw(client, 32, view, projection, light, regions=[(8, 4, 24, 28)]).image
    >>> bool((part[:4] == BACKGROUND).all()), part.shape   # nothing drawn above row 4
    (True, (32, 32, 3))
    >>> pybullet.disconnect(client)
    """
    flags = pybullet.ER_NO_SEGMENTATION_MASK if flags is None else flags
    segmented = not flags & pybullet.ER_NO_SEGMENTATION_MASK
    if regions is None:
        return to_drawing(_render(client, size, size, view, projection, light, flags), size, size,
                          segmented, depth)
    image = np.full((size, size, 3), BACKGROUND, np.uint8)  # a memset: 0.1 ms for 800 px
    segmentation = np.full((size, size), CLEAR_SEGMENTATION, np.int32) if segmented else None
    buffer = np.full((size, size), CLEAR_BUFFER, np.float32) if depth else None
    for column, row, end_column, end_row in regions:
        width, height = end_column - column, end_row - row
        part = to_drawing(_render(client, width, height, view, sub_projection(
            projection, size, (column, row, end_column, end_row)), light, flags), width, height,
            segmented, depth)
        for whole, drawn in ((image, part.image), (segmentation, part.segmentation),
                             (buffer, part.buffer)):
            if whole is not None:
                whole[row:end_row, column:end_column] = drawn
    return Drawing(image, segmentation, buffer)


def sub_projection(projection, size, region):
    """The OpenGL projection that draws only ``region`` of a ``size`` px square view, at its pixels.

    The view's frustum narrowed to the rectangle (an off-axis frustum): normalised device
    coordinates scaled and shifted so that the rectangle spans [-1, 1]. Elementwise in Python
    floats, so every build computes the same matrix.

    .. math::

        x' = \\frac{S}{w} x + \\left(\\frac{S - 2 c}{w} - 1\\right) w_c, \\qquad
        y' = \\frac{S}{h} y + \\left(\\frac{S - 2 (S - r_1)}{h} - 1\\right) w_c

    for the rectangle's first column :math:`c`, end row :math:`r_1`, width :math:`w`, height
    :math:`h`, the view's size :math:`S` and clip-space :math:`w_c` (rows count down, the
    renderer's y up).

    >>> from ivrkit.camera import default_cameras
    >>> projection = default_cameras(64)[0].gl_projection_matrix(NEAR, FAR)
    >>> sub_projection(projection, 64, (0, 0, 64, 64)) == list(projection)   # the whole view
    True
    """
    column, row, end_column, end_row = region
    width, height = end_column - column, end_row - row
    scale = (size / width, size / height)
    shift = ((size - 2 * column) / width - 1.0, (size - 2 * (size - end_row)) / height - 1.0)
    matrix = [float(x) for x in projection]
    for col in range(4):  # column-major: entry (i, col) at 4 * col + i; row 3 is clip w
        w = matrix[4 * col + 3]
        for i in (0, 1):
            matrix[4 * col + i] = scale[i] * matrix[4 * col + i] + shift[i] * w
    return matrix


def _render(client, width, height, view, projection, light, flags):
    """pybullet's ``getCameraImage`` with the kit's renderer and light: its three buffers."""
    return pybullet.getCameraImage(
        width, height, view, projection, lightDirection=list(light.direction),
        lightAmbientCoeff=light.ambient, lightDiffuseCoeff=light.diffuse,
        lightSpecularCoeff=light.specular, shadow=0, renderer=pybullet.ER_TINY_RENDERER,
        flags=flags, physicsClientId=client)[2:]


def to_drawing(buffers, width, height, segmented, depth):
    """The :class:`Drawing` of ``getCameraImage``'s RGBA, depth and segmentation buffers.

    The official pybullet hands back NumPy arrays; the pybullet-arm64 fork, built without NumPy,
    Python tuples, which are converted by the fastest routes measured (:data:`BUFFERS`).

    Parameters
    ----------
    buffers : (rgba, depth, segmentation)
        Arrays or flat sequences of ``width * height`` pixels (``* 4`` for the RGBA).
    width, height : int, pixels
    segmented, depth : bool
        Whether to keep the segmentation, and the depth buffer (else they are None, unconverted).

    >>> rgba = [255, 0, 0, 255] * 2 + [0, 0, 255, 255] * 2
    >>> drawing = to_drawing((tuple(rgba), (0.5,) * 4, (0, 0, 1, 1)), 2, 2, True, True)
    >>> drawing.image[:, :, 0].tolist(), drawing.segmentation.tolist(), drawing.buffer.dtype
    ([[255, 255], [0, 0]], [[0, 0], [1, 1]], dtype('float32'))
    """
    rgba, buffer, segmentation = buffers
    # The fork's tuples by the fastest routes measured at 800 px (CPython 3.13): RGBA through
    # bytearray 7 ms (np.asarray 58 ms, bytes 27 ms), the depth through struct 8 ms (np.asarray
    # 16 ms, array.array 13 ms), the segmentation through np.fromiter 14 ms (np.asarray 18 ms).
    if not isinstance(rgba, np.ndarray):
        rgba = np.frombuffer(bytearray(rgba), dtype=np.uint8)
        if depth:
            buffer = np.frombuffer(struct.pack(f"{len(buffer)}f", *buffer), dtype=np.float32)
        if segmented:
            segmentation = np.fromiter(segmentation, dtype=np.int32, count=len(segmentation))
    # RGBA to RGB: OpenCV drops the alpha about 40x faster than numpy's strided copy (2.4 ms
    # for 800 px), the same bytes.
    image = cv2.cvtColor(np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4),
                         cv2.COLOR_RGBA2RGB)
    return Drawing(image,
                   np.asarray(segmentation, np.int32).reshape(height, width) if segmented else None,
                   np.asarray(buffer, np.float32).reshape(height, width) if depth else None)
