"""The cameras: where the simulator draws a world point, and which ray a pixel sees.

Pixel convention (everywhere in ivrkit): ``uv`` with u to the right and v down, pixel centres at
integer coordinates, so the top-left pixel's centre is (0, 0) and the image centre of an 800 px
image is (399.5, 399.5). The camera frame has x to the right, y down and z forward (into the
scene); :attr:`Camera.rotation`'s rows are those directions in the world frame, and
:attr:`Camera.focal_length` and :attr:`Camera.principal_point` are in pixels.

:meth:`Camera.project` is the simulator's own projection, the one pybullet's renderer applies to
every vertex it draws: the OpenGL view matrix (:meth:`Camera.gl_view_matrix`) and perspective
matrix (:meth:`Camera.gl_projection_matrix`) take a point in homogeneous coordinates to clip
coordinates, the perspective division to normalised device coordinates (NDC, -1..1 across the
image), and the viewport to pixels, rows counted from the top. :meth:`Camera.ray` inverts the
same matrices. So projection and rendering agree: the same matrices draw the images.

>>> import numpy as np
>>> from ivrkit import Camera
>>> cam = Camera(position=(18, 0, 5.5), look_at=(0, 0, 5.5))
>>> cam.project([0, 0, 5.5])
array([399.5, 399.5])
>>> origin, direction = cam.ray([399.5, 399.5])
>>> direction.round(12) + 0.0   # straight back along -x
array([-1.,  0.,  0.])
"""

from dataclasses import dataclass, field

import numpy as np

from ivrkit.checks import check_array, check_int, check_number, check_points


@dataclass(frozen=True)
class Camera:
    """A pinhole camera with square pixels and no distortion.

    Parameters
    ----------
    position : (3,) float, metres
        Centre of projection in the world frame.
    look_at : (3,) float, metres
        A point on the optical axis.
    up : (3,) float
        World direction that appears up in the image (need not be orthogonal to the axis).
    width, height : int, pixels
    fov : float, degrees
        Vertical field of view, as pybullet's ``computeProjectionMatrixFOV`` takes it.

    Raises
    ------
    ValueError
        If a vector is not finite or of shape (3,), ``up`` is parallel to the optical axis, or a
        size or the field of view is out of range.
    """

    position: tuple = (18.0, 0.0, 5.5)
    look_at: tuple = (0.0, 0.0, 5.5)
    up: tuple = (0.0, 0.0, 1.0)
    width: int = 800
    height: int = 800
    fov: float = 80.0
    rotation: np.ndarray = field(init=False, repr=False, compare=False)
    _view: np.ndarray = field(init=False, repr=False, compare=False)
    _to_clip: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        position = check_array("position", self.position, (3,))
        look_at = check_array("look_at", self.look_at, (3,))
        up = check_array("up", self.up, (3,))
        check_int("width", self.width, low=1)
        check_int("height", self.height, low=1)
        check_number("fov", self.fov, low=0, high=180, low_open=True)
        forward = look_at - position
        if np.linalg.norm(forward) == 0:
            raise ValueError(f"look_at must differ from position, got {tuple(look_at)} for both")
        forward = forward / np.linalg.norm(forward)
        right = np.cross(forward, up)
        if np.linalg.norm(right) < 1e-9:
            raise ValueError(f"up must not be parallel to the optical axis, got up={tuple(up)}")
        right = right / np.linalg.norm(right)
        down = np.cross(forward, right)
        rotation = np.array([right, down, forward])
        rotation.flags.writeable = False
        for name, value in (("position", position), ("look_at", look_at), ("up", up)):
            object.__setattr__(self, name, tuple(float(x) for x in value))
        object.__setattr__(self, "rotation", rotation)
        # The renderer's matrices, once: world -> eye, and world -> clip coordinates.
        view = _matrix(self.gl_view_matrix())
        object.__setattr__(self, "_view", view)
        object.__setattr__(self, "_to_clip", _matrix(self.gl_projection_matrix()) @ view)

    @property
    def focal_length(self):
        """Focal length in pixels (the same along u and v)."""
        return (self.height / 2) / np.tan(np.radians(self.fov) / 2)

    @property
    def principal_point(self):
        """``(2,)`` pixel where the optical axis meets the image."""
        return np.array([(self.width - 1) / 2, (self.height - 1) / 2])

    @property
    def intrinsics(self):
        """``(3, 3)`` matrix K mapping camera-frame directions to homogeneous pixels."""
        f = self.focal_length
        cu, cv = self.principal_point
        return np.array([[f, 0, cu], [0, f, cv], [0, 0, 1.0]])

    def to_camera(self, points):
        """World points ``(n, 3)`` (or ``(3,)``) in the camera frame (x right, y down, z forward):
        the view matrix's eye coordinates (x right, y up, z backward) with y and z turned round.

        >>> Camera().to_camera([0, 0, 5.5])
        array([ 0.,  0., 18.])
        """
        points = np.asarray(points, dtype=float)
        eye = points @ self._view[:3, :3].T + self._view[:3, 3]
        return eye @ _EYE_TO_CAMERA

    def project(self, points):
        """Project world points to pixels, as the simulator's renderer draws them.

        Parameters
        ----------
        points : (n, 3) or (3,) float, metres, world frame

        Returns
        -------
        uv : (n, 2) or (2,) float, pixels
            NaN for a point at or behind the camera's centre of projection.

        Raises
        ------
        ValueError
            If ``points`` has the wrong shape or is not finite.

        >>> cam = Camera(position=(0, -18, 5.5), look_at=(0, 0, 5.5))
        >>> cam.project([[1, 0, 5.5], [0, 0, 6.5]]).round(2)  # +x is to the right, +z up
        array([[425.98, 399.5 ],
               [399.5 , 373.02]])
        """
        points, single = check_points("points", points)
        clip = points @ self._to_clip[:, :3].T + self._to_clip[:, 3]   # (P V) [point, 1]
        w = clip[:, 3]
        with np.errstate(divide="ignore", invalid="ignore"):
            ndc = clip[:, :2] / w[:, None]
        # The viewport: NDC -1..1 spans the image's pixel corners; rows are counted from the top.
        uv = np.column_stack([(ndc[:, 0] + 1) * self.width / 2,
                              self.height - 1 - (ndc[:, 1] + 1) * self.height / 2])
        uv[~(w > 0)] = np.nan
        return uv[0] if single else uv

    def ray(self, uv):
        """The ray of world points that a pixel sees.

        Parameters
        ----------
        uv : (2,) or (n, 2) float, pixels

        Returns
        -------
        origin : (3,) or (n, 3) float, metres
            The camera's centre of projection.
        direction : (3,) or (n, 3) float
            Unit direction of the ray in the world frame.

        Raises
        ------
        ValueError
            If ``uv`` has the wrong shape or is not finite.

        >>> cam = Camera()
        >>> origin, direction = cam.ray(cam.project([1.0, 2.0, 3.0]))
        >>> np.allclose(origin + direction * np.linalg.norm([17, 2, -2.5]), [1, 2, 3])
        True
        """
        uv, single = check_points("uv", uv, dim=2)
        # The viewport and the perspective division undone: the pixel's point on the near plane.
        ndc = np.column_stack([2 * uv[:, 0] / self.width - 1,
                               2 * (self.height - 1 - uv[:, 1]) / self.height - 1,
                               -np.ones(len(uv)), np.ones(len(uv))])
        near = ndc @ np.linalg.inv(self._to_clip).T
        directions = near[:, :3] / near[:, 3:] - np.asarray(self.position)
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
        origins = np.broadcast_to(np.asarray(self.position), directions.shape).copy()
        return (origins[0], directions[0]) if single else (origins, directions)

    def gl_view_matrix(self):
        """The OpenGL view matrix, 16 floats in column-major order, as pybullet takes it."""
        right, down, forward = self.rotation
        view = np.eye(4)
        view[:3, :3] = [right, -down, -forward]
        view[:3, 3] = -view[:3, :3] @ np.asarray(self.position)
        return view.T.reshape(-1).tolist()

    def gl_projection_matrix(self, near=0.1, far=100.0):
        """The OpenGL perspective matrix, 16 floats in column-major order."""
        f = 1 / np.tan(np.radians(self.fov) / 2)
        aspect = self.width / self.height
        # pybullet's CPU renderer draws the ideal pinhole image half a pixel to the right and half
        # a pixel up (it samples pixel corners, not centres, and flips rows). Shifting the frustum
        # by that half pixel makes its images agree with project(): rendered spheres are centred
        # where project() draws their outlines to within 0.21 px, with no offset left above
        # 0.01 px on average (tests/test_camera.py; docs/design.md's "Pixels" convention).
        shift_u, shift_v = 1 / self.width, 1 / self.height
        projection = np.array([
            [f / aspect, 0, shift_u, 0],
            [0, f, shift_v, 0],
            [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)],
            [0, 0, -1, 0],
        ])
        return projection.T.reshape(-1).tolist()


#: Eye coordinates (OpenGL: x right, y up, z backward) to the camera frame (x right, y down,
#: z forward).
_EYE_TO_CAMERA = np.diag([1.0, -1.0, -1.0])


def _matrix(column_major):
    """The ``(4, 4)`` matrix of 16 floats in OpenGL's column-major order."""
    return np.asarray(column_major, dtype=float).reshape(4, 4).T


def default_cameras(image_size=800):
    """The assignment's two cameras, both ``image_size`` square with an 80 degree field of view.

    Camera 1 at (18, 0, 5.5) looks along -x and sees the yz plane (u grows with +y); camera 2 at
    (0, -18, 5.5) looks along +y and sees the xz plane (u grows with +x).

    >>> cam1, cam2 = default_cameras(400)
    >>> cam1.width, cam2.position
    (400, (0.0, -18.0, 5.5))
    """
    size = check_int("image_size", image_size, low=16, high=4096)
    return (Camera((18.0, 0.0, 5.5), (0.0, 0.0, 5.5), width=size, height=size),
            Camera((0.0, -18.0, 5.5), (0.0, 0.0, 5.5), width=size, height=size))
