"""One control tick's vision: :func:`observe` runs every stage on a pair of images at once.

Each image is converted to HSV and labelled once (:func:`ivrkit.vision.classify`), then the
spheres are located and the angles fitted, and the orange sphere and box found and located.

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
from ivrkit.vision.angles import METHODS, _joint_angles
from ivrkit.vision.colours import _classify
from ivrkit.vision.reconstruction import _check_cameras, _check_images, _locate_spheres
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


def observe(images, cameras, *, previous=None, method="least_squares"):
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

    Returns
    -------
    Observation

    Raises
    ------
    TypeError, ValueError
        If ``images`` or ``cameras`` is not a valid pair, or ``previous`` or ``method`` is bad.

    >>> import ivrkit
    >>> with ivrkit.Sim(image_size=800) as sim:
    ...     seen = observe(sim.render(), sim.cameras, previous=[0.0, 0.0, 0.0])
    >>> seen.end_effector.round(2) + 0.0, sorted(seen.pixels[0])
    (array([0., 0., 9.]), ['blue', 'box', 'green', 'red', 'target', 'yellow'])
    """
    images, cameras = _check_images(images), _check_cameras(cameras)
    previous = None if previous is None else check_array("previous", previous, (3,))
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS!r}, got {method!r}")
    labelled_images = [_classify(image) for image in images]
    spheres, uv = _locate_spheres(labelled_images, cameras)
    orange = [_detect(labelled) for labelled in labelled_images]
    pixels = tuple(dict(uv[k], target=orange[k].target, box=orange[k].box) for k in (0, 1))
    return Observation(spheres=spheres, joints=_joint_angles(spheres, previous, method),
                       target=_locate_target(orange, cameras), box=_locate_box(orange, cameras),
                       pixels=pixels)
