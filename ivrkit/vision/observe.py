"""One control tick's vision: :func:`observe` runs every stage on a pair of images at once.

Each image is converted to HSV and labelled once (:func:`ivrkit.vision.classify`), then the
spheres are located and the angles fitted, and the orange sphere and box found and located. What
each image needs alone (labels, sphere discs, the orange pieces) can be done for the two images at
once, the second in a thread (``parallel=True``); the results are the same. It is off by default:
on the 2-core machine it measured no faster (15.9 ms a tick against 15.4 ms in turn, median of 150
interleaved, CPU 7.8 ms against 7.7 ms), the work being many small steps that hold the GIL.

>>> import ivrkit
>>> import numpy as np
>>> with ivrkit.Sim(image_size=800) as sim:
...     sim.set_joints([0.0, 0.4, -0.3, 0.6])
...     seen = observe(sim.render(), sim.cameras)
...     truth = sim.truth()
>>> seen.joints.round(2)
array([ 0.4, -0.3,  0.6])
>>> bool(np.linalg.norm(seen.target - truth.target) < 0.02)
True
"""

from dataclasses import dataclass

import numpy as np

from ivrkit.checks import check_array
from ivrkit.render import PARALLEL_MODES, parallel_wanted
from ivrkit.vision.angles import METHODS, _joint_angles
from ivrkit.vision.colours import _classify
from ivrkit.vision.reconstruction import (_check_cameras, _check_images, _locate_spheres,
                                          _sphere_discs)
from ivrkit.vision.target import _detect, _locate_box, _locate_target


@dataclass(frozen=True)
class Observation:
    """What vision makes of one pair of images.

    Attributes
    ----------
    spheres : dict of str -> (3,) float or None, metres
        The joint spheres' centres (:func:`locate_spheres`).
    joints : (3,) float, radians
        q2, q3, q4 (:func:`joint_angles`, joint 1 at 0).
    target, box : (3,) float or None, metres
        The orange sphere's and box's centres (:func:`locate_target`, :func:`locate_box`).
    pixels : tuple of two dicts str -> (2,) float or None
        Per camera, the ``uv`` found for each sphere colour, ``"target"`` and ``"box"``.
    """

    spheres: dict
    joints: np.ndarray
    target: np.ndarray
    box: np.ndarray
    pixels: tuple

    @property
    def end_effector(self):
        """``(3,)`` or None: the red sphere's centre."""
        return self.spheres["red"]

    def __repr__(self):
        def text(p):
            return "None" if p is None else np.array2string(p, precision=3, suppress_small=True)
        return (f"Observation(joints={text(self.joints)}, end_effector={text(self.end_effector)}, "
                f"target={text(self.target)}, box={text(self.box)})")


def observe(images, cameras, *, previous=None, method="least_squares", parallel=False):
    """Run the whole vision of one tick: spheres, joint angles, target and box.

    The same as :func:`locate_spheres`, :func:`joint_angles`, :func:`locate_target` and
    :func:`locate_box` one after the other, but each image is classified (converted to HSV) once.

    Parameters
    ----------
    images : (image1, image2), each (H, W, 3) uint8 RGB
    cameras : (Camera, Camera)
    previous : (3,) float, radians, optional
        The previous tick's joint estimate, for :func:`joint_angles`.
    method : {"least_squares", "closed_form"}
        How :func:`joint_angles` computes the angles.
    parallel : {False, True, "auto"}
        Whether each image's own share (labels, sphere discs, orange pieces) is done for both at
        once, the second image's in a thread; ``"auto"``: as ``Sim(parallel_render="auto")``
        decides. The result is the same (default False: see the module docstring).

    Returns
    -------
    Observation

    Raises
    ------
    TypeError, ValueError
        If ``images`` or ``cameras`` is not a valid pair, or ``previous``, ``method`` or
        ``parallel`` is bad.

    >>> import ivrkit
    >>> with ivrkit.Sim(image_size=800) as sim:
    ...     seen = observe(sim.render(), sim.cameras, previous=[0.0, 0.0, 0.0])
    >>> seen.end_effector.round(2) + 0.0, sorted(seen.pixels[0])
    (array([0., 0., 9.]), ['blue', 'box', 'green', 'red', 'target', 'yellow'])
    """
    images, cameras = _check_images(images), _check_cameras(cameras)
    previous = _check_previous_and_method(previous, method)
    if not (isinstance(parallel, bool) or parallel == "auto"):
        raise ValueError(f"parallel must be one of {PARALLEL_MODES!r}, got {parallel!r}")
    return _combine(_views(images, parallel_wanted(parallel)), cameras, previous, method)


def look(sim, *, previous=None, method="least_squares"):
    """Render both of ``sim``'s cameras and run :func:`observe` on them, each image's share where
    it was drawn.

    Each image's own share of the work (its labels, sphere discs, orange pieces) is done by the
    process that drew it (:meth:`ivrkit.Sim.render_then`): with the render worker, camera 2's
    in the worker while this process draws and reads camera 1. The numbers are the same as
    ``observe(sim.render(), sim.cameras)``, in less time where a second core is free.

    Parameters
    ----------
    sim : ivrkit.Sim
    previous : (3,) float, radians, optional
    method : {"least_squares", "closed_form"}
        As for :func:`observe`.

    Returns
    -------
    images : tuple of two (H, W, 3) uint8 RGB arrays
        What the cameras drew.
    observation : Observation

    Raises
    ------
    ValueError
        If ``previous`` or ``method`` is bad, or ``sim`` is closed.

    >>> import ivrkit
    >>> with ivrkit.Sim(image_size=800) as sim:
    ...     sim.set_joints([0.0, 0.4, -0.3, 0.6])
    ...     images, seen = look(sim)
    ...     same = observe(images, sim.cameras)
    >>> seen.joints.round(2), bool((seen.joints == same.joints).all())
    (array([ 0.4, -0.3,  0.6]), True)
    """
    previous = _check_previous_and_method(previous, method)
    images, views = sim.render_then(_one_view)
    return images, _combine(views, sim.cameras, previous, method)


def _check_previous_and_method(previous, method):
    """``previous`` as a (3,) float array (or None); a ValueError if it or ``method`` is bad."""
    previous = None if previous is None else check_array("previous", previous, (3,))
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS!r}, got {method!r}")
    return previous


def _combine(views, cameras, previous, method):
    """The Observation from both images' :func:`_one_view`."""
    labelled_images, orange = [v[0] for v in views], [v[2] for v in views]
    spheres, uv = _locate_spheres(labelled_images, cameras, [v[1] for v in views])
    pixels = tuple(dict(uv[k], target=orange[k].target, box=orange[k].box) for k in (0, 1))
    return Observation(spheres=spheres, joints=_joint_angles(spheres, previous, method),
                       target=_locate_target(orange, cameras), box=_locate_box(orange, cameras),
                       pixels=pixels)


def _one_view(image):
    """One image's share of the work: its labels, sphere discs, and orange target and box."""
    labelled = _classify(image)
    return labelled, _sphere_discs(labelled), _detect(labelled)


_POOL = []  # the thread that does the second view's share, made on first use


def _views(images, parallel):
    """:func:`_one_view` of each image; in ``parallel``, the second in a thread meanwhile (OpenCV
    and NumPy let go of the GIL in their work on whole images)."""
    if not parallel:
        return [_one_view(image) for image in images]
    if not _POOL:
        from concurrent.futures import ThreadPoolExecutor

        _POOL.append(ThreadPoolExecutor(1, thread_name_prefix="ivrkit-vision"))
    second = _POOL[0].submit(_one_view, images[1])
    return [_one_view(images[0]), second.result()]
