"""Drawing the world's cameras with pybullet's CPU renderer, in this process or in a worker.

pybullet's TinyRenderer draws on one core, so :class:`ivrkit.Sim` draws its two cameras at once
where a second core is free (its :class:`PairRenderer`): camera 2 in a :class:`RenderWorker` (a
process holding a mirror of the world: the same URDFs, the same camera and light), camera 1 in the
Sim's own process. Before each
render the worker is sent the pose of everything that moves (every joint position, the orange
sphere's and box's poses) and the ambient light, so its pixels are bit-identical to the ones the
Sim's own client draws (``tests/test_render.py`` compares them).

The worker is a fresh Python (``sys.executable``) that imports only this module and pybullet; it
reads requests from its stdin and writes raw RGB bytes to its stdout. It starts without re-running
the caller's script (as multiprocessing's "spawn" would, for a script without a ``__main__``
guard), ignores Ctrl-C (the Sim's process handles it), and exits on end of file: when
:meth:`RenderWorker.close` runs, and when the Sim's process dies, however it dies.

>>> from ivrkit.camera import default_cameras
>>> camera = default_cameras(32)[1]
>>> view, projection = camera.gl_view_matrix(), camera.gl_projection_matrix(NEAR, FAR)
>>> light = Light(ambient=0.5, diffuse=0.5, specular=0.05, direction=(1.0, -1.0, 2.0))
>>> with RenderWorker("coloured", 32, view, projection) as worker:
...     client = pybullet.connect(pybullet.DIRECT)
...     bodies = load_world(client, "coloured")
...     worker.request(pose(client, bodies), light.ambient)
...     there, here = worker.result(), draw(client, 32, view, projection, light)[0]
...     pybullet.disconnect(client)
>>> there.shape, bool((there == here).all())
((32, 32, 3), True)
"""

import json
import os
import struct
import subprocess
import sys
import threading
from dataclasses import dataclass

import numpy as np

from ivrkit.checks import check_choice
from ivrkit.data import urdf_path


def import_pybullet():
    """Import pybullet without the build-time banner its C code writes to stderr.

    In a notebook that banner shows as a red stderr box above the first output, which students
    read as an error.

    >>> import_pybullet().__name__
    'pybullet'
    """
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
            import pybullet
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

#: The values of ``SimConfig.parallel_render``, and the environment variable that sets what
#: ``"auto"`` means (``"0"`` off, ``"1"`` on, ``"auto"`` or unset: on with more than one core).
PARALLEL_MODES = ("auto", True, False)
PARALLEL_VARIABLE = "IVRKIT_PARALLEL_RENDER"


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


def draw(client, size, view, projection, light, flags=None):
    """Draw one camera: ``(size, size, 3) uint8`` RGB and the ``(size, size)`` segmentation.

    >>> from ivrkit.camera import default_cameras
    >>> camera, client = default_cameras(32)[0], pybullet.connect(pybullet.DIRECT)
    >>> bodies = load_world(client, "coloured")
    >>> light = Light(ambient=0.5, diffuse=0.5, specular=0.05, direction=(1.0, -1.0, 2.0))
    >>> image, seg = draw(client, 32, camera.gl_view_matrix(),
    ...                   camera.gl_projection_matrix(near=NEAR, far=FAR), light)
    >>> image.shape, image.dtype, seg.shape
    ((32, 32, 3), dtype('uint8'), (32, 32))
    >>> pybullet.disconnect(client)
    """
    flags = pybullet.ER_NO_SEGMENTATION_MASK if flags is None else flags
    _, _, rgba, _, seg = pybullet.getCameraImage(
        size, size, view, projection, lightDirection=list(light.direction),
        lightAmbientCoeff=light.ambient, lightDiffuseCoeff=light.diffuse,
        lightSpecularCoeff=light.specular, shadow=0, renderer=pybullet.ER_TINY_RENDERER,
        flags=flags, physicsClientId=client)
    image = np.asarray(rgba, dtype=np.uint8).reshape(size, size, 4)[..., :3].copy()
    return image, np.asarray(seg).reshape(size, size)


def depth_map(client, size, view, projection):
    """``(size, size)`` float: each pixel's surface distance along the optical axis, metres.

    >>> from ivrkit.camera import default_cameras
    >>> camera, client = default_cameras(32)[0], pybullet.connect(pybullet.DIRECT)
    >>> bodies = load_world(client, "coloured")
    >>> depth = depth_map(client, 32, camera.gl_view_matrix(),
    ...                   camera.gl_projection_matrix(near=NEAR, far=FAR))
    >>> bool(NEAR < depth.min() < depth.max() <= FAR)
    True
    >>> pybullet.disconnect(client)
    """
    _, _, _, buffer, _ = pybullet.getCameraImage(
        size, size, view, projection, renderer=pybullet.ER_TINY_RENDERER,
        flags=pybullet.ER_NO_SEGMENTATION_MASK, physicsClientId=client)
    buffer = np.asarray(buffer, dtype=float).reshape(size, size)
    return FAR * NEAR / (FAR - (FAR - NEAR) * buffer)


def parallel_wanted(setting):
    """Whether a Sim with ``parallel_render=setting`` draws its two cameras at once.

    ``True`` and ``False`` decide; ``"auto"`` asks the environment variable
    :data:`PARALLEL_VARIABLE`, then whether this process may use more than one core.

    Raises
    ------
    ValueError
        If :data:`PARALLEL_VARIABLE` is set to something other than ``"0"``, ``"1"``, ``"auto"``.

    >>> parallel_wanted(False), parallel_wanted(True)
    (False, True)
    """
    if setting != "auto":
        return bool(setting)
    value = os.environ.get(PARALLEL_VARIABLE, "auto").strip().lower() or "auto"
    check_choice(f"the environment variable {PARALLEL_VARIABLE}", value, ("0", "1", "auto"))
    if value != "auto":
        return value == "1"
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return (cores or 1) > 1


class PairRenderer:
    """Draws the world's two cameras: in turn, or at once with a :class:`RenderWorker`.

    With ``parallel``, the first :meth:`render` launches the worker and draws both cameras here
    meanwhile; from the second on, the worker draws camera 2 while this process draws camera 1.
    If the worker stops, camera 2 is drawn here from then on; an interrupt that leaves it out of
    step stops it, and the next render starts another.

    Parameters
    ----------
    robot : {"coloured", "black"}
    size : int, pixels
    views, projections : two sequences of 16 float each
        The cameras' OpenGL matrices.
    parallel : bool
    """

    def __init__(self, robot, size, views, projections, *, parallel):
        self.robot, self.size, self.views, self.projections = robot, size, views, projections
        self.parallel, self._worker = parallel, None

    @property
    def worker_pid(self):
        """The worker's process id while one runs, else None."""
        worker = self._worker
        return None if worker is None or worker.closed else worker.pid

    def render(self, client, bodies, light):
        """Both cameras of the world in ``client`` under ``light``: two ``(H, W, 3) uint8``."""
        worker = self._worker
        if worker is not None and not worker.closed:
            try:
                worker.request(pose(client, bodies), light.ambient)
                first = self.draw(client, 0, light)[0]
                return first, worker.result()
            except RuntimeError:  # the worker stopped: draw camera 2 here from now on
                pass
            except BaseException:  # an interrupt; a worker that lost its stream starts again
                self._worker = None if worker.closed else worker
                raise
        elif self.parallel and worker is None:
            try:
                self._worker = RenderWorker(self.robot, self.size, self.views[1],
                                            self.projections[1], diffuse=light.diffuse,
                                            specular=light.specular, direction=light.direction)
            except (OSError, RuntimeError):  # no process to be had: draw both here
                self.parallel = False
        return tuple(self.draw(client, camera, light)[0] for camera in (0, 1))

    def draw(self, client, camera, light, flags=None):
        """One camera here (:func:`draw`)."""
        return draw(client, self.size, self.views[camera], self.projections[camera], light,
                    flags)

    def close(self):
        """Stop the worker, if one runs."""
        if self._worker is not None:
            self._worker.close()


class RenderWorker:
    """A process that holds a mirror of the world and draws one camera on request.

    It starts at once, without waiting: it reports ready in the first :meth:`result`.

    Parameters
    ----------
    robot : {"coloured", "black"}
    size : int, pixels
    view, projection : sequence of 16 float
        The camera's OpenGL matrices (:meth:`ivrkit.Camera.gl_view_matrix`, ...).
    diffuse, specular : float
        The light's fixed coefficients (the ambient one comes with each request).
    direction : (3,) float
        Direction towards the light.
    """

    def __init__(self, robot, size, view, projection, *, diffuse=0.5, specular=0.05,
                 direction=(1.0, -1.0, 2.0)):
        self.size = size
        self._sequence, self._ready = 0, False
        settings = json.dumps([robot, size, [float(x) for x in view],
                               [float(x) for x in projection], float(diffuse), float(specular),
                               [float(x) for x in direction]]).encode()
        package_parent = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(
            [package_parent] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep)
                                if p]))
        self._process = subprocess.Popen(
            [sys.executable, "-c", "from ivrkit.render import serve; serve()"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env, bufsize=0)
        self.pid = self._process.pid
        self._send(struct.pack("<I", len(settings)) + settings)

    def request(self, values, ambient):
        """Ask for the camera drawn with the world in the :func:`pose` ``values``, and the light's
        ``ambient`` coefficient; :meth:`result` returns it."""
        # Numbered, so that a reply left unread by an interrupted render is never taken for this
        # one: the number goes up before the request leaves, whatever stops it.
        self._sequence += 1
        message = np.concatenate([[self._sequence, ambient], np.asarray(values, dtype=float)])
        self._send(struct.pack("<I", message.nbytes) + message.astype("<f8").tobytes())

    def result(self):
        """``(size, size, 3) uint8`` RGB: the camera asked for by the last :meth:`request`.

        Raises
        ------
        RuntimeError
            If the worker has stopped (it is closed; the Sim falls back to drawing it itself).
        """
        if not self._ready:
            self._read(bytearray(1))
            self._ready = True
        image, number = np.empty((self.size, self.size, 3), dtype=np.uint8), np.zeros(1, "<f8")
        while True:  # replies come in order: older ones are skipped
            self._read(memoryview(number).cast("B"))
            self._read(memoryview(image).cast("B"))
            if number[0] == self._sequence:
                return image

    @property
    def closed(self):
        """True once the worker has been stopped."""
        return self._process is None

    def close(self):
        """Stop the worker and wait for it to exit (so it leaves no zombie). Safe to call twice."""
        process, self._process = self._process, None
        if process is None:
            return
        for stream in (process.stdin, process.stdout):
            try:
                stream.close()
            except OSError:
                pass
        process.terminate()
        process.wait()

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown
            pass

    def _send(self, data):
        try:
            view = memoryview(data)
            while view:
                view = view[self._process.stdin.write(view):]
        except (OSError, ValueError, AttributeError) as error:
            self.close()
            raise RuntimeError(f"the render worker has stopped ({error})") from error

    def _read(self, buffer):
        """Fill ``buffer`` from the worker; on an interrupt the stream is lost: stop the worker."""
        view, done = memoryview(buffer), 0
        try:
            while done < len(view):
                got = self._process.stdout.readinto(view[done:])
                if not got:
                    raise EOFError("end of file")
                done += got
        except BaseException as error:
            self.close()
            if isinstance(error, (OSError, EOFError, ValueError, AttributeError)):
                raise RuntimeError(f"the render worker has stopped ({error})") from error
            raise


def serve():
    """The worker's main loop: ``python -c "from ivrkit.render import serve; serve()"``.

    Reads its settings, then requests, from stdin; writes one byte when ready, then each image's
    raw RGB bytes, to stdout. Returns at end of file on stdin.
    """
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is for the Sim's process
    requests = os.fdopen(os.dup(0), "rb", buffering=0)
    replies = os.fdopen(os.dup(1), "wb", buffering=0)
    with open(os.devnull, "wb") as devnull:  # pybullet's printf must not reach the replies
        os.dup2(devnull.fileno(), 1)
    parent = os.getppid()
    if os.name == "posix":  # belt and braces: exit if the parent dies and no EOF comes
        threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    settings = _read_message(requests)
    if settings is None:
        return
    robot, size, view, projection, diffuse, specular, direction = json.loads(settings)
    client = pybullet.connect(pybullet.DIRECT)
    bodies = load_world(client, robot)
    replies.write(b"\x01")
    while True:
        message = _read_message(requests)
        if message is None:
            return
        values = np.frombuffer(message, dtype="<f8")
        place(client, bodies, values[2:])
        light = Light(float(values[1]), diffuse, specular, tuple(direction))
        image, _ = draw(client, size, view, projection, light)
        try:
            replies.write(values[:1].tobytes() + image.tobytes())
        except OSError:  # the Sim is gone
            return


def _read_message(stream):
    """One message (a 4-byte length, then that many bytes) from ``stream``; None at end of file."""
    header = _read_exactly(stream, 4)
    return None if header is None else _read_exactly(stream, struct.unpack("<I", header)[0])


def _read_exactly(stream, count):
    data = b""
    while len(data) < count:
        chunk = stream.read(count - len(data))
        if not chunk:
            return None
        data += chunk
    return data


def _watch_parent(parent):
    import time

    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(0)
