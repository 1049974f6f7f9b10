"""The render worker: a process with a mirror of the world that draws camera 2 on request.

A request may also name a function to apply to the image where it was drawn (the per-image share
of vision, say): the worker imports it by its module and name, and sends back what it returned
along with the pixels, so that the two cameras' images are drawn *and* processed at once.

The worker is a fresh Python (``sys.executable``) that imports only ivrkit's lower layers and
pybullet (and the modules of the functions it is asked to apply, when first asked); it reads
requests from its stdin and writes raw RGB bytes to its stdout (a pipe costs
about 0.4 ms an 800 px image; shared memory would save 0.2 ms of a 17 ms render, and need a
resource tracker). It starts without re-running the caller's script (as multiprocessing's "spawn"
would, for a script without a ``__main__`` guard), ignores Ctrl-C (the Sim's process handles it),
and exits on end of file: when :meth:`RenderWorker.close` runs, and when the Sim's process dies,
however it dies.
"""

import importlib
import json
import os
import pickle
import struct
import subprocess
import sys
import threading

import numpy as np

from ivrkit.checks import check_choice
from ivrkit.render.regions import corners, outline, rectangles
from ivrkit.render.scene import Light, draw, load_world, place, pose, pybullet

#: The values of ``SimConfig.parallel_render``, and the environment variable that sets what
#: ``"auto"`` means (``"0"`` off, ``"1"`` on, ``"auto"`` or unset: on with more than one core).
PARALLEL_MODES = ("auto", True, False)
PARALLEL_VARIABLE = "IVRKIT_PARALLEL_RENDER"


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
    full_frame : bool
        Draw each whole view, not only the rectangles that can show something
        (:mod:`ivrkit.render.regions`).
    """

    def __init__(self, robot, size, views, projections, *, parallel, full_frame=False):
        self.robot, self.size, self.views, self.projections = robot, size, views, projections
        self.parallel, self.full_frame = parallel, full_frame
        self._worker, self._outline = None, None

    @property
    def worker_pid(self):
        """The worker's process id while one runs, else None."""
        worker = self._worker
        return None if worker is None or worker.closed else worker.pid

    def render(self, client, bodies, light, then=None):
        """Both cameras of the world in ``client`` under ``light``: two ``(H, W, 3) uint8``.

        With ``then``, also ``(then(image1), then(image2))``, each computed in the process that
        drew the image when ``then`` is :func:`importable` (else both here): returns
        ``(images, results)``.
        """
        regions = self.regions(client, bodies)
        worker = self._worker
        if worker is not None and worker._owner != os.getpid():
            worker = self._worker = None  # a forked copy of the Sim draws both itself
            self.parallel = False
        if worker is not None and not worker.closed:
            try:
                address = importable(then)
                worker.request(pose(client, bodies), light.ambient, then=address,
                               regions=regions[1])
                first = self.draw(client, 0, light, regions=regions[0]).image
                done = None if then is None else then(first)
                second, there = worker.result()
                if then is None:
                    return first, second
                if address is None or there is None:  # not to be had there: do it here
                    there = (then(second),)
                return (first, second), (done, there[0])
            except RuntimeError as error:  # the worker stopped: draw camera 2 here from now on
                if not worker.closed:  # the function raised here, not the worker
                    raise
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
        images = tuple(self.draw(client, camera, light, regions=regions[camera]).image
                       for camera in (0, 1))
        return images if then is None else (images, tuple(then(image) for image in images))

    def regions(self, client, bodies):
        """Per camera, the rectangles that can show something of the world in ``client`` now
        (:func:`~ivrkit.render.regions.rectangles`); ``(None, None)`` with ``full_frame``."""
        if self.full_frame:
            return None, None
        if self._outline is None:
            self._outline = outline(client, bodies)
        points = corners(client, self._outline)
        return tuple(rectangles(points, view, projection, self.size)
                     for view, projection in zip(self.views, self.projections))

    def draw(self, client, camera, light, flags=None, *, regions=None, depth=False):
        """One camera here (:func:`draw`), the whole view or only ``regions``."""
        return draw(client, self.size, self.views[camera], self.projections[camera], light,
                    flags, regions=regions, depth=depth)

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
        self._sequence, self._ready, self._functions = 0, False, {}
        settings = json.dumps([robot, size, [float(x) for x in view],
                               [float(x) for x in projection], float(diffuse), float(specular),
                               [float(x) for x in direction]]).encode()
        package_parent = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(
            [package_parent] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep)
                                if p]))
        self._process = subprocess.Popen(
            [sys.executable, "-c", "from ivrkit.render.worker import serve; serve()"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env, bufsize=0)
        self.pid, self._owner = self._process.pid, os.getpid()
        self._send(_message(b"", settings))

    def request(self, values, ambient, then=None, regions=None):
        """Ask for the camera drawn with the world in the :func:`pose` ``values``, and the light's
        ``ambient`` coefficient; :meth:`result` returns it.

        ``regions``: the rectangles to draw (:func:`draw`'s), or None for the whole view.

        ``then``: the ``"module:name"`` of a function (:func:`importable`) to apply to the image
        there; :meth:`result` returns what it gave.
        """
        if then is not None and then not in self._functions:  # the worker imports it once
            self._functions[then] = len(self._functions) + 1
            self._send(_message(b"F", then.encode()))
        # Numbered, so that a reply left unread by an interrupted render is never taken for this
        # one: the number goes up before the request leaves, whatever stops it.
        self._sequence += 1
        header = [self._sequence, ambient, 0 if then is None else self._functions[then],
                  -1 if regions is None else len(regions)]
        rectangles = np.asarray(regions or [], dtype=float).reshape(-1)
        message = np.concatenate([header, rectangles, np.asarray(values, dtype=float)])
        self._send(_message(b"R", message.astype("<f8").tobytes()))

    def result(self):
        """The camera asked for by the last :meth:`request`, and what its function gave.

        Returns
        -------
        image : (size, size, 3) uint8 RGB
        there : 1-tuple or None
            ``(value,)``, what the request's ``then`` returned in the worker; None if the request
            named no function, or the worker could not apply it (it could not import it, the
            function raised, or its value would not pickle): then apply it here.

        Raises
        ------
        RuntimeError
            If the worker has stopped (it is closed; the Sim falls back to drawing it itself).
        """
        try:
            if not self._ready:
                self._read(bytearray(1))
                self._ready = True
            image, number = np.empty((self.size, self.size, 3), np.uint8), np.zeros(2, "<f8")
            while True:  # replies come in order: older ones are skipped
                self._read(memoryview(number).cast("B"))
                self._read(memoryview(image).cast("B"))
                extra = bytearray(int(number[1]))
                if extra:
                    self._read(extra)
                if number[0] == self._sequence:
                    return image, (pickle.loads(extra) if extra else None)
        except BaseException:
            # An interrupt during a read, or between two, leaves the rest of a reply in the pipe,
            # where the next read would take it for the start of one: stop the worker (a new one
            # starts).
            self.close()
            raise

    @property
    def closed(self):
        """True once the worker has been stopped."""
        return self._process is None

    def close(self):
        """Stop the worker and wait for it to exit (so it leaves no zombie). Safe to call twice."""
        process, self._process = self._process, None
        if process is None or os.getpid() != self._owner:  # a forked copy leaves it alone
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
        """Write ``data`` to the worker; an interrupt may leave half a message: stop the worker."""
        try:
            view = memoryview(data)
            while view:
                view = view[self._process.stdin.write(view):]
        except BaseException as error:
            self.close()
            if isinstance(error, (OSError, ValueError, AttributeError)):
                raise RuntimeError(f"the render worker has stopped ({error})") from error
            raise

    def _read(self, buffer):
        """Fill ``buffer`` from the worker (:meth:`result` stops it on an interrupt)."""
        view, done = memoryview(buffer), 0
        try:
            while done < len(view):
                got = self._process.stdout.readinto(view[done:])
                if not got:
                    raise EOFError("end of file")
                done += got
        except (OSError, EOFError, ValueError, AttributeError) as error:
            self.close()
            raise RuntimeError(f"the render worker has stopped ({error})") from error


def serve():
    """The worker's main loop: ``python -c "from ivrkit.render.worker import serve; serve()"``.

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
    functions = [None]  # by number: the functions requests may name, or None if not to be had
    while True:
        message = _read_message(requests)
        if message is None:
            return
        if message[:1] == b"F":
            functions.append(_import(message[1:].decode()))
            continue
        values = np.frombuffer(message, dtype="<f8", offset=1)
        count = int(values[3])
        regions = None if count < 0 else [tuple(int(x) for x in values[4 + 4 * k:8 + 4 * k])
                                          for k in range(count)]
        place(client, bodies, values[4 + 4 * max(count, 0):])
        light = Light(float(values[1]), diffuse, specular, tuple(direction))
        image = draw(client, size, view, projection, light, regions=regions).image
        extra = _apply(functions[int(values[2])], image)
        try:
            for part in (np.array([values[0], len(extra)], "<f8").tobytes(),
                         memoryview(image).cast("B"), extra):
                part = memoryview(part)
                while part:  # a raw write may take only some of the bytes
                    part = part[replies.write(part):]
        except OSError:  # the Sim is gone
            return


def importable(function):
    """``"module:name"`` by which a worker can import ``function``, or None if it cannot.

    A function defined at the top level of a module other than ``__main__`` (a notebook's or a
    script's own functions, lambdas and nested functions are not importable elsewhere).

    >>> importable(parallel_wanted)
    'ivrkit.render.worker:parallel_wanted'
    >>> importable(lambda image: image) is None, importable(None) is None
    (True, True)
    """
    module, name = getattr(function, "__module__", None), getattr(function, "__qualname__", "")
    if module in (None, "__main__") or not name.isidentifier():
        return None
    if getattr(sys.modules.get(module), name, None) is not function:
        return None
    return f"{module}:{name}"


def _import(address):
    """The function at ``"module:name"``, or None if it cannot be imported here."""
    module, name = address.split(":")
    try:
        return getattr(importlib.import_module(module), name)
    except Exception:  # the Sim's process applies it itself
        return None


def _apply(function, image):
    """``function(image)`` pickled, or b"" if there is no function or it raised (the Sim's process
    calls it again, and sees its error there)."""
    if function is None:
        return b""
    try:
        return pickle.dumps((function(image),), protocol=pickle.HIGHEST_PROTOCOL)
    except Exception:
        return b""


def _message(kind, payload):
    """A message: a 4-byte length, then ``kind`` and ``payload``."""
    return struct.pack("<I", len(kind) + len(payload)) + kind + payload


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
