"""The simulated world: the 4-joint arm, the orange sphere and box, two cameras, one pybullet client.

:class:`Sim` owns a pybullet physics client in DIRECT mode (no display, CPU rendering) and passes
its client id to every call, so two ``Sim`` objects in one process never interfere. Physics runs
at 240 Hz with gravity; the joints are driven by position motors with finite gains and force
limits, so the arm lags a moving command a little, as Gazebo's position controllers did.

Determinism: the same sequence of calls gives the same pixels and the same numbers, on every
pybullet build (the official one and the pybullet-arm64 fork draw the same rectangles of each
view, :mod:`ivrkit.render.regions`).

>>> import ivrkit
>>> with ivrkit.Sim(image_size=64) as sim:
...     sim.set_joints([0.0, 0.5, 0.0, 0.0])
...     sim.step(0.5)
...     images = sim.render()
...     truth = sim.truth()
>>> images[0].shape, images[0].dtype, truth.t
((64, 64, 3), dtype('uint8'), 0.5)
"""

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ivrkit import geometry
from ivrkit.camera import default_cameras
from ivrkit.checks import check_array, check_choice, check_int, check_number, check_q
from ivrkit.render import (FAR, NEAR, PARALLEL_MODES, ROBOTS, Light, PairRenderer,
                           load_world, parallel_wanted, pybullet)
from ivrkit.world import World


LIGHTING_MODES = ("fixed", "varying")

# Link indices in the URDF (a child link's index is its joint's index).
_JOINTS = (0, 1, 2, 3)
_SPHERE_LINKS = {"blue": 1, "green": 3, "red": 4}
_PART_LINKS = {-1: "yellow", 0: "link1", 1: "blue", 2: "link2", 3: "link3", 4: "red"}


@dataclass(frozen=True)
class SimConfig:
    """Parameters of the simulated world.

    Parameters
    ----------
    image_size : int, pixels
        Width and height of both camera images.
    lighting : {"fixed", "varying"}
        ``"varying"`` sweeps the ambient light with simulated time (the world's
        ``ambient_light``: between 0.1 and 0.7 in the original world, as in Gazebo).
    robot : {"coloured", "black"}
        The arm: ``"coloured"`` (yellow, blue, green and red joint spheres) or ``"black"``
        (option 4.3: the same arm with its spheres the links' near-black, see :data:`ROBOTS`).
    world : ivrkit.World
        The target's and box's paths and the light's sweep (:class:`ivrkit.world.World`); the
        default is :meth:`World.original() <ivrkit.world.World.original>`, the report's world.
    physics_hz : int
        Physics steps per simulated second.
    position_gain, velocity_gain : float
        Gains of pybullet's position motors (its ``positionGain``/``velocityGain``).
    max_torque : (4,) float, newton metres
        Force limit of each joint motor.
    ambient, diffuse, specular : float
        Light coefficients of the ``"fixed"`` lighting (``ambient`` is swept when varying).
    light_direction : (3,) float
        Direction towards the light, world frame.
    parallel_render : {"auto", True, False}
        Whether :meth:`Sim.render` draws the two cameras at once, camera 2 in a worker process
        (:mod:`ivrkit.render`; same pixels, about half the wall-clock time on two free cores).
        ``"auto"``: as the environment variable ``IVRKIT_PARALLEL_RENDER`` says (``0`` off,
        ``1`` on), else on when this process may use more than one core. The grader turns it
        off when ``--jobs`` runs several kernels at once.
    full_frame : bool
        Draw each whole view, as the renderer would unasked. By default (False) only the
        rectangles of each view that can show something of the world are drawn
        (:mod:`ivrkit.render.regions`: the bodies' bounding boxes projected), onto the
        background the renderer clears to: about 5 % of the pixels, the same image but for a
        rare edge pixel (a few in a million) that the narrower frustum rounds the other way,
        and the same on every pybullet build.
    """

    image_size: int = 800
    lighting: Literal["fixed", "varying"] = "fixed"
    robot: Literal["coloured", "black"] = "coloured"
    world: World = World.original()
    physics_hz: int = 240
    position_gain: float = 0.05
    velocity_gain: float = 1.0
    max_torque: tuple = (600.0, 1500.0, 1500.0, 400.0)
    ambient: float = 0.5
    diffuse: float = 0.5
    specular: float = 0.05
    light_direction: tuple = (1.0, -1.0, 2.0)
    parallel_render: object = "auto"
    full_frame: bool = False

    def __post_init__(self):
        check_int("image_size", self.image_size, low=16, high=4096)
        check_choice("lighting", self.lighting, LIGHTING_MODES)
        check_choice("robot", self.robot, tuple(ROBOTS))
        if not isinstance(self.world, World):
            raise TypeError(f"world must be an ivrkit.World, got {type(self.world).__name__}")
        check_int("physics_hz", self.physics_hz, low=60, high=10000)
        for name in ("position_gain", "velocity_gain", "ambient", "diffuse", "specular"):
            check_number(name, getattr(self, name), low=0)
        torque = check_array("max_torque", self.max_torque, (4,))
        if np.any(torque <= 0):
            raise ValueError(f"max_torque must be positive, got {tuple(torque)}")
        object.__setattr__(self, "max_torque", tuple(float(x) for x in torque))
        direction = check_array("light_direction", self.light_direction, (3,))
        object.__setattr__(self, "light_direction", tuple(float(x) for x in direction))
        if not (isinstance(self.parallel_render, bool) or self.parallel_render == "auto"):
            raise ValueError(f"parallel_render must be one of {PARALLEL_MODES!r}, "
                             f"got {self.parallel_render!r}")
        if not isinstance(self.full_frame, bool):
            raise TypeError(f"full_frame must be True or False, got {self.full_frame!r}")


@dataclass(frozen=True)
class Truth:
    """The simulator's ground truth at one instant (for tests and grading, never for vision).

    Attributes
    ----------
    t : float, seconds
    joints : (4,) float, radians
        Measured joint angles (they lag the command a little).
    command : (4,) float, radians
        The joint position targets in force.
    spheres : dict of str -> (3,) float, metres
        Centres of the ``"yellow"``, ``"blue"``, ``"green"`` and ``"red"`` spheres.
    end_effector : (3,) float, metres
        The end effector (the red sphere's centre).
    target, box : (3,) float, metres
        Centres of the orange sphere and of the orange box.
    """

    t: float
    joints: np.ndarray
    command: np.ndarray
    spheres: dict
    end_effector: np.ndarray
    target: np.ndarray
    box: np.ndarray

    def __repr__(self):
        q = np.array2string(self.joints, precision=3, suppress_small=True)
        ee = np.array2string(self.end_effector, precision=3, suppress_small=True)
        return f"Truth(t={self.t:.3f}, joints={q}, end_effector={ee})"


class Sim:
    """The assignment's world in a pybullet client of its own.

    Parameters
    ----------
    image_size : int, pixels
        Width and height of both camera images (default 800).
    lighting : {"fixed", "varying"}
    robot : {"coloured", "black"}
        ``"black"`` builds option 4.3's arm, whose joint spheres are as black as its links
        (default ``"coloured"``).
    world : ivrkit.World or None
        Whose world: the target's and box's paths and the light (None: ``World.original()``).
    **options
        Further fields of :class:`SimConfig`, keyword only.

    Raises
    ------
    ValueError, TypeError
        For a bad parameter; every method raises ValueError once the Sim is closed.

    Examples
    --------
    >>> with Sim(image_size=64, lighting="varying") as sim:
    ...     sim.command([0.0, 0.3, -0.2, 0.1])
    ...     sim.step(1.0)
    ...     q = sim.truth().joints
    >>> bool(np.allclose(q, [0.0, 0.3, -0.2, 0.1], atol=0.02))
    True
    >>> with Sim(image_size=64, robot="black") as sim:
    ...     image = sim.render()[0]
    >>> u, v = sim.cameras[0].project([0.0, 0.0, 0.0]).round().astype(int)   # the yellow sphere
    >>> sim.config.robot, image[v, u].tolist()                               # is near-black
    ('black', [15, 15, 15])
    """

    def __init__(self, image_size=800, lighting="fixed", *, robot="coloured", world=None,
                 **options):
        world = World.original() if world is None else world
        self.config = SimConfig(image_size=image_size, lighting=lighting, robot=robot,
                                world=world, **options)
        self.cameras = default_cameras(self.config.image_size)
        self._steps = 0
        self._client = pybullet.connect(pybullet.DIRECT)
        try:
            self._build()
        except BaseException:
            pybullet.disconnect(physicsClientId=self._client)
            self._client = None
            raise

    def _build(self):
        client = self._client
        pybullet.setGravity(0, 0, -9.81, physicsClientId=client)
        pybullet.setTimeStep(1 / self.config.physics_hz, physicsClientId=client)
        self._bodies = load_world(client, self.config.robot)
        self._robot, self._target, self._box = (self._bodies.robot, self._bodies.target,
                                                self._bodies.box)
        self._view = [cam.gl_view_matrix() for cam in self.cameras]
        self._projection = [cam.gl_projection_matrix(near=NEAR, far=FAR)
                            for cam in self.cameras]
        self._renderer = PairRenderer(self.config.robot, self.config.image_size, self._view,
                                      self._projection,
                                      parallel=parallel_wanted(self.config.parallel_render),
                                      full_frame=self.config.full_frame)
        self._command = np.zeros(4)
        self._drive()
        self._place_targets()

    # -- the public API -------------------------------------------------------------------------

    @property
    def t(self):
        """Simulated time in seconds."""
        self._check_open()
        return self._steps / self.config.physics_hz

    @property
    def world(self):
        """The :class:`ivrkit.World` this Sim runs: the target's and box's paths, the light."""
        return self.config.world

    @property
    def render_worker_pid(self):
        """The render worker's process id while one runs, else None (for tests and the bench)."""
        return self._renderer.worker_pid

    @property
    def closed(self):
        """True once :meth:`close` has run."""
        return self._client is None

    def command(self, q):
        """Set the joint position targets; the motors move the joints there over the next steps.

        Parameters
        ----------
        q : (4,) float, radians
            Targets for joints 1–4, each within its limits (``ivrkit.geometry.JOINT_LIMITS``).

        Raises
        ------
        ValueError
            If ``q`` has the wrong shape, is not finite or is outside the joint limits.
        """
        self._check_open()
        self._command = check_q(q)
        self._drive()

    def set_joints(self, q):
        """Place the joints at ``q`` at once (zero velocity) and hold them there.

        Parameters
        ----------
        q : (4,) float, radians

        Raises
        ------
        ValueError
            If ``q`` has the wrong shape, is not finite or is outside the joint limits.
        """
        self._check_open()
        self._command = check_q(q)
        for joint, angle in zip(_JOINTS, self._command):
            pybullet.resetJointState(self._robot, joint, angle, 0.0, physicsClientId=self._client)
        self._drive()

    def step(self, seconds):
        """Advance the simulation by ``seconds`` (rounded to whole physics steps).

        The target sphere and the box follow their trajectories in simulated time.

        Parameters
        ----------
        seconds : float, >= 0

        Raises
        ------
        ValueError
            If ``seconds`` is negative or not finite.
        """
        self._check_open()
        seconds = check_number("seconds", seconds, low=0)
        for _ in range(round(seconds * self.config.physics_hz)):
            pybullet.stepSimulation(physicsClientId=self._client)
            self._steps += 1
        self._place_targets()

    def render(self):
        """Render both cameras: at once where a second core is free (``parallel_render``).

        The first render starts the worker process and draws both cameras here; from the second
        on, the worker draws camera 2 while this process draws camera 1. The pixels are the same
        either way. Each view is drawn only in the rectangles that can show something
        (:meth:`regions`), onto the background the renderer clears to; ``full_frame=True``
        draws whole views.

        Returns
        -------
        images : tuple of two (H, W, 3) uint8 RGB arrays
            Camera 1's image, then camera 2's.
        """
        self._check_open()
        return self._renderer.render(self._client, self._bodies, self._light())

    def render_then(self, function):
        """Render both cameras and apply ``function`` to each image, each where it was drawn.

        With the render worker running, the worker applies ``function`` to camera 2's image
        while this process draws camera 1 and applies it to that: the per-image share of vision
        (say) runs at once too. That needs ``function`` defined at the top level of an
        importable module (not a notebook's or a script's ``__main__``, not a lambda) and a
        picklable result; otherwise, or without the worker, both are applied here. The result is
        the same either way.

        Parameters
        ----------
        function : callable ``(H, W, 3) uint8 -> object``

        Returns
        -------
        images : tuple of two (H, W, 3) uint8 RGB arrays
        results : tuple of two objects
            ``(function(images[0]), function(images[1]))``.

        Raises
        ------
        TypeError
            If ``function`` is not callable; and whatever ``function`` raises.

        >>> with Sim(image_size=32) as sim:
        ...     images, means = sim.render_then(np.mean)
        >>> bool(means[0] == images[0].mean()), bool(means[1] == images[1].mean())
        (True, True)
        """
        self._check_open()
        if not callable(function):
            raise TypeError(f"function must be callable, got {type(function).__name__}")
        return self._renderer.render(self._client, self._bodies, self._light(), then=function)

    def regions(self):
        """The rectangles of each camera that :meth:`render` draws now (for tests and the bench).

        Returns
        -------
        tuple of two lists of (column, row, end_column, end_row)
            Per camera, the rectangles that can show something (:mod:`ivrkit.render.regions`;
            ends exclusive); both None with ``full_frame=True``, which draws whole views.

        >>> with Sim(image_size=64) as sim:
        ...     first, second = sim.regions()
        >>> all(0 <= c < c1 <= 64 and 0 <= r < r1 <= 64 for c, r, c1, r1 in first + second)
        True
        """
        self._check_open()
        return self._renderer.regions(self._client, self._bodies)

    def segmentation(self):
        """Which part of the world each pixel shows, per camera (for tests and grading only).

        The vision pipeline never uses this: it works from the RGB images alone.

        Returns
        -------
        masks : tuple of two dicts str -> (H, W) bool
            Keys ``"yellow"``, ``"blue"``, ``"green"``, ``"red"`` (the spheres), ``"link1"``,
            ``"link2"``, ``"link3"``, ``"target"`` and ``"box"``. The base disc counts as
            ``"yellow"``'s body but not its pixels: a mask holds only its own colour's visual.
            The black robot's masks carry the same names (its spheres sit where the coloured
            robot's do).
        """
        self._check_open()
        flags = pybullet.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX
        result = []
        regions = self.regions()
        for i in range(2):
            drawing = self._renderer.draw(self._client, i, self._light(), flags,
                                          regions=regions[i], depth=self.config.robot == "black")
            image, seg = drawing.image, drawing.segmentation
            body = seg & ((1 << 24) - 1)
            link = (seg >> 24) - 1
            masks = {name: (body == self._robot) & (link == index)
                     for index, name in _PART_LINKS.items()}
            # The base link holds the white disc and the yellow sphere, link 3 the green sphere
            # and its cylinder: within those links, the sphere is the saturated pixels -- or,
            # on the black robot, the pixels whose surface point lies on the sphere.
            if self.config.robot == "black":
                on_sphere = self._on_sphere(i, drawing.depth(), masks["yellow"] | masks["link3"])
                masks["yellow"] &= on_sphere["yellow"]
                masks["green"] = masks["link3"] & on_sphere["green"]
            else:
                red, green, blue = (image[..., k].astype(int) for k in range(3))
                saturated = np.maximum(red, np.maximum(green, blue)) > 2 * blue + 10
                masks["yellow"] &= saturated
                masks["green"] = masks["link3"] & (green > 2 * np.maximum(red, blue) + 10)
            masks["link3"] &= ~masks["green"]
            masks["target"] = body == self._target
            masks["box"] = body == self._box
            result.append(masks)
        return tuple(result)

    def truth(self):
        """The simulator's ground truth now (see :class:`Truth`)."""
        self._check_open()
        client = self._client
        states = pybullet.getJointStates(self._robot, _JOINTS, physicsClientId=client)
        spheres = {"yellow": np.zeros(3)}
        for colour, link in _SPHERE_LINKS.items():
            state = pybullet.getLinkState(self._robot, link, computeForwardKinematics=True,
                                          physicsClientId=client)
            spheres[colour] = np.array(state[4])
        return Truth(t=self.t, joints=np.array([s[0] for s in states]),
                     command=self._command.copy(), spheres=spheres,
                     end_effector=spheres["red"].copy(),
                     target=self.world.target_position(self.t),
                     box=self.world.box_position(self.t))

    def close(self):
        """Stop the render worker, disconnect the pybullet client. Safe to call twice."""
        if getattr(self, "_renderer", None) is not None:
            self._renderer.close()
        if getattr(self, "_client", None) is not None:
            pybullet.disconnect(physicsClientId=self._client)
            self._client = None

    def __enter__(self):
        self._check_open()
        return self

    def __exit__(self, *exc_info):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown may have torn pybullet down already
            pass

    def __repr__(self):
        state = "closed" if self.closed else f"t={self.t:.3f}"
        robot = "" if self.config.robot == "coloured" else f"robot={self.config.robot!r}, "
        world = "" if self.world.student_id is None else f"world={self.world.name!r}, "
        return (f"Sim(image_size={self.config.image_size}, "
                f"lighting={self.config.lighting!r}, {robot}{world}{state})")

    # -- inside ----------------------------------------------------------------------------------

    def _check_open(self):
        if self._client is None:
            raise ValueError("sim is closed: create a new ivrkit.Sim (or use it inside `with`)")

    def _drive(self):
        config = self.config
        pybullet.setJointMotorControlArray(
            self._robot, _JOINTS, pybullet.POSITION_CONTROL,
            targetPositions=self._command.tolist(), targetVelocities=[0.0] * 4,
            positionGains=[config.position_gain] * 4, velocityGains=[config.velocity_gain] * 4,
            forces=list(config.max_torque), physicsClientId=self._client)

    def _place_targets(self):
        t = self._steps / self.config.physics_hz
        for body, position in ((self._target, self.world.target_position(t)),
                               (self._box, self.world.box_position(t))):
            pybullet.resetBasePositionAndOrientation(body, position.tolist(), (0, 0, 0, 1),
                                                     physicsClientId=self._client)

    def _ambient(self):
        if self.config.lighting == "varying":
            return self.world.ambient_light(self._steps / self.config.physics_hz)
        return self.config.ambient

    def _on_sphere(self, camera, depth, among):
        """Per sphere colour, the pixels of ``camera`` whose visible surface lies on that sphere.

        Each pixel's ``depth`` (metres along the optical axis, from the renderer's depth buffer)
        puts its surface point on the pixel's ray; a point within 5 mm of a sphere's surface is
        that sphere's. Only the pixels of ``among`` ((H, W) bool) are looked at: the others are
        False.
        """
        rows, cols = np.nonzero(among)
        origin, direction = self.cameras[camera].ray(np.column_stack([cols, rows]).astype(float))
        forward = self.cameras[camera].rotation[2]
        points = origin + direction * (depth[rows, cols][:, None] / (direction @ forward)[:, None])
        centres = self.truth().spheres
        on_sphere = {}
        for colour in ("yellow", "green"):
            near = np.linalg.norm(points - centres[colour], axis=1) < (
                geometry.SPHERE_RADII[colour] + 0.005)
            if colour == "yellow":  # the white disc touches its bottom, which no camera sees
                near &= points[:, 2] > 0.005 - geometry.SPHERE_RADII["yellow"]
            on_sphere[colour] = np.zeros(among.shape, bool)
            on_sphere[colour][rows, cols] = near
        return on_sphere

    def _light(self):
        config = self.config
        return Light(self._ambient(), config.diffuse, config.specular, config.light_direction)
