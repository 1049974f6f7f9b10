"""Where each camera can see something this tick: the rectangles :func:`~ivrkit.render.draw`
renders, the rest of the view being the background the renderer clears to.

Most of each view is empty (the arm, the spheres, the target and the box cover a median 6 % of an
800 px view, at most 9 %), and pybullet's CPU renderer, like the pybullet-arm64 fork's conversion
of its buffers to Python tuples, costs in proportion to the pixels asked for. So each visual shape
of the world is bounded by a box in its link's frame (:func:`outline`, once), the boxes' corners
are put where the links are now (:func:`corners`, from pybullet's own link states), and every
camera's rectangles are the projected corners' bounds, a few pixels wider, merged where they
overlap or where one rectangle costs no more than two (:func:`rectangles`).

Rectangles are ``(column, row, end column, end row)`` ints, ends exclusive, rows down from the top
of the image, clipped to it: ``image[row:end_row, column:end_column]``.

The arithmetic is elementwise IEEE (no BLAS, no summation whose order a library may change), so
the same pose gives the same rectangles on every build, and hence the same pixels.

>>> from ivrkit.camera import default_cameras
>>> from ivrkit.render.scene import FAR, NEAR, load_world, pybullet
>>> client = pybullet.connect(pybullet.DIRECT)
>>> bodies = load_world(client, "coloured")
>>> for body, position in ((bodies.target, [0, 3, 7]), (bodies.box, [0, -4, 2])):
...     pybullet.resetBasePositionAndOrientation(body, position, [0, 0, 0, 1],
...                                              physicsClientId=client)
>>> camera = default_cameras(800)[0]   # looking along -x: +y is to the right
>>> rectangles(corners(client, outline(client, bodies)), camera.gl_view_matrix(),
...            camera.gl_projection_matrix(NEAR, FAR), 800)   # the box, the upright arm, the target
[(285, 478, 303, 507), (363, 295, 437, 582), (464, 346, 495, 375)]
>>> pybullet.disconnect(client)
"""

import numpy as np

from ivrkit.render.scene import NEAR, pybullet

#: Pixels added on every side of a shape's projected bounds: the renderer samples pixel corners,
#: and a sphere's or cylinder's triangles may stand a little proud of the ideal surface.
MARGIN = 2

#: Pixels one more ``getCameraImage`` call is worth: two rectangles are drawn as one when their
#: union holds no more than this beyond their two areas (each call transforms every triangle of
#: the world and clears its buffers).
CALL_PIXELS = 64 * 64

# The signs of a box's eight corners, in its own frame.
_SIGNS = np.array([[x, y, z] for x in (-1.0, 1.0) for y in (-1.0, 1.0) for z in (-1.0, 1.0)])


def outline(client, bodies):
    """The box around each visual shape of the world's bodies, in its link's frame.

    Returns
    -------
    links : list of (body, link)
        Each shape's body and link (-1: the body's base).
    centres : (n, 3) float, metres
        Each box's centre in its link's frame.
    axes : (n, 3, 3) float
        Each box's half extents along its axes: row k is axis k times its half length, link frame.

    Raises
    ------
    ValueError
        If a shape is neither a sphere, a box, a cylinder nor a capsule (a mesh has no bound here).

    >>> from ivrkit.render.scene import load_world
    >>> client = pybullet.connect(pybullet.DIRECT)
    >>> links, centres, axes = outline(client, load_world(client, "coloured"))
    >>> links[:3], centres[2].tolist(), np.diag(axes[2]).tolist()   # link 1: a cylinder
    ([(0, -1), (0, -1), (0, 0)], [0.0, 0.0, 1.7], [0.35, 0.35, 0.8])
    >>> pybullet.disconnect(client)
    """
    links, centres, axes = [], [], []
    for body in (bodies.robot, bodies.target, bodies.box):
        for shape in pybullet.getVisualShapeData(body, physicsClientId=client):
            _, link, kind, dimensions, _, position, orientation = shape[:7]
            half = _half_extents(kind, dimensions)
            rotation = np.reshape(pybullet.getMatrixFromQuaternion(orientation), (3, 3))
            links.append((body, link))
            centres.append(position)
            axes.append(rotation.T * np.asarray(half)[:, None])
    return links, np.array(centres, dtype=float), np.array(axes, dtype=float)


def _half_extents(kind, dimensions):
    """A shape's half extents along its own axes, from pybullet's visual shape dimensions."""
    if kind == pybullet.GEOM_SPHERE:
        return (dimensions[0],) * 3
    if kind == pybullet.GEOM_BOX:
        return tuple(d / 2 for d in dimensions)
    if kind == pybullet.GEOM_CYLINDER:  # (length, radius), the axis along z
        return dimensions[1], dimensions[1], dimensions[0] / 2
    if kind == pybullet.GEOM_CAPSULE:
        return dimensions[1], dimensions[1], dimensions[0] / 2 + dimensions[1]
    raise ValueError(f"a visual shape must be a sphere, box, cylinder or capsule to be bounded, "
                     f"got pybullet geometry type {kind}")


def corners(client, shapes):
    """``(n, 8, 3) float``, metres: the corners of every :func:`outline` box where its link is now.

    The links' frames come from pybullet's link states (its forward kinematics of the joints as
    they are in ``client``), the bases' from their poses.
    """
    links, centres, axes = shapes
    frames = {}
    for body, link in links:
        if (body, link) in frames:
            continue
        if link < 0:
            position, orientation = pybullet.getBasePositionAndOrientation(
                body, physicsClientId=client)
        else:
            state = pybullet.getLinkState(body, link, computeForwardKinematics=True,
                                          physicsClientId=client)
            position, orientation = state[4], state[5]
        frames[body, link] = (np.array(position, dtype=float), np.reshape(
            pybullet.getMatrixFromQuaternion(orientation), (3, 3)))
    positions = np.array([frames[key][0] for key in links])
    rotations = np.array([frames[key][1] for key in links])
    # In the link frame: centre + sum_k sign_k axis_k; then into the world: R @ that + position.
    local = (centres[:, None, :] + _SIGNS[None, :, 0, None] * axes[:, None, 0]
             + _SIGNS[None, :, 1, None] * axes[:, None, 1]
             + _SIGNS[None, :, 2, None] * axes[:, None, 2])
    return (positions[:, None, :] + rotations[:, None, :, 0] * local[..., 0, None]
            + rotations[:, None, :, 1] * local[..., 1, None]
            + rotations[:, None, :, 2] * local[..., 2, None])


def rectangles(points, view, projection, size):
    """The rectangles of one ``size`` px square camera that can show something of the shapes.

    Parameters
    ----------
    points : (n, 8, 3) float, metres
        Each shape's bounding box corners (:func:`corners`).
    view, projection : sequence of 16 float
        The camera's OpenGL matrices, column-major, as pybullet takes them.
    size : int, pixels

    Returns
    -------
    list of (column, row, end_column, end_row)
        Disjoint, within the image; empty if no shape is in view. The whole image if a corner
        lies nearer the camera than the near plane (its projection does not bound it).

    >>> from ivrkit.camera import default_cameras
    >>> camera = default_cameras(100)[1]
    >>> cube = np.array([[[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (4.5, 6.5)]])
    >>> view, projection = camera.gl_view_matrix(), camera.gl_projection_matrix(1.0, 60.0)
    >>> uv = camera.project(cube[0]).round(2)   # the cube's corners, 17-19 m away
    >>> uv.min(axis=0), uv.max(axis=0)
    (array([45.99, 45.99]), array([53.01, 53.01]))
    >>> rectangles(cube, view, projection, 100)   # those bounds, and MARGIN pixels more
    [(43, 43, 57, 57)]
    >>> rectangles(cube + [0, 0, 40], view, projection, 100)   # far above the view
    []
    """
    x, y, w = _clip_coordinates(np.asarray(points, dtype=float), view, projection)
    if np.any(w <= NEAR):
        return [(0, 0, size, size)]
    # The renderer samples pixel column c at screen x = c, and row r at screen y = size - 1 - r.
    u = (x / w + 1.0) * (size / 2)
    v = (size - 1) - (y / w + 1.0) * (size / 2)
    found = []
    for us, vs in zip(u, v):
        box = (max(int(np.floor(us.min())) - MARGIN, 0), max(int(np.floor(vs.min())) - MARGIN, 0),
               min(int(np.ceil(us.max())) + MARGIN + 1, size),
               min(int(np.ceil(vs.max())) + MARGIN + 1, size))
        if box[0] < box[2] and box[1] < box[3]:
            found.append(box)
    return _merge(found)


def _clip_coordinates(points, view, projection):
    """Clip-space x, y and w of ``points`` (any shape ``(..., 3)``), elementwise."""
    view = np.asarray(view, dtype=float).reshape(4, 4).T  # column-major in, rows out
    projection = np.asarray(projection, dtype=float).reshape(4, 4).T
    eye = [view[i, 0] * points[..., 0] + view[i, 1] * points[..., 1]
           + view[i, 2] * points[..., 2] + view[i, 3] for i in range(4)]
    return tuple(projection[i, 0] * eye[0] + projection[i, 1] * eye[1]
                 + projection[i, 2] * eye[2] + projection[i, 3] * eye[3] for i in (0, 1, 3))


def _merge(boxes):
    """Union the rectangles that overlap, or whose union costs no more than drawing both."""
    boxes = sorted(boxes)
    merged = True
    while merged:
        merged = False
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                a, b = boxes[i], boxes[j]
                union = (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
                overlap = a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]
                if overlap or _area(union) <= _area(a) + _area(b) + CALL_PIXELS:
                    boxes[i] = union
                    del boxes[j]
                    merged = True
                    break
            if merged:
                break
    return sorted(boxes)


def _area(box):
    return (box[2] - box[0]) * (box[3] - box[1])
