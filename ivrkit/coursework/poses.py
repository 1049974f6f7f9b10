"""Hard arm poses for the tests of notebooks 02 and 03: the sphere centres of given joint angles,
and the joint angles that hide the red sphere behind the green one in a camera.

The tests draw their own seeded random poses and judge a student's function against the
simulator's truth. Random joint angles rarely hide a sphere wholly, so :func:`hiding_q4` finds
such a pose from the geometry (the camera model and the arm's chain, never the renderer);
:func:`ivrkit.coursework.scenes.seen_fraction` then measures how much of a sphere a render shows.

>>> spheres = arm_spheres([0.0, 0.0, 0.0])
>>> {colour: p.tolist() for colour, p in spheres.items()}
{'yellow': [0.0, 0.0, 0.0], 'blue': [0.0, 0.0, 2.5], 'green': [0.0, 0.0, 6.0], 'red': [0.0, 0.0, 9.0]}
"""

import numpy as np

from ivrkit import geometry
from ivrkit.checks import check_array
from ivrkit.vision import arm_points


def arm_spheres(q, *, noise=0.0, rng=None):
    """The four sphere centres of joint angles ``(q2, q3, q4)`` (joint 1 at 0), as
    ``locate_spheres`` returns them, optionally with noise.

    Parameters
    ----------
    q : (3,) float, radians
    noise : float, metres
        Standard deviation of Gaussian noise added to the green and red centres.
    rng : numpy.random.Generator, optional
        Where the noise comes from (needed when ``noise`` > 0).

    Returns
    -------
    dict of str -> (3,) float, metres
        ``"yellow"`` at the origin, ``"blue"`` at (0, 0, 2.5), ``"green"``, ``"red"``.

    Raises
    ------
    ValueError
        If ``q`` is not a finite ``(3,)`` array, or ``noise`` > 0 without ``rng``.

    >>> arm_spheres([0.0, 0.0, np.pi / 2])["red"].round(6) + 0.0
    array([ 0., -3.,  6.])
    """
    green, red = arm_points(check_array("q", q, (3,)))
    if noise:
        if rng is None:
            raise ValueError(f"rng must be a numpy Generator when noise > 0, got noise={noise!r} "
                             f"and no rng")
        green = green + rng.normal(scale=noise, size=3)
        red = red + rng.normal(scale=noise, size=3)
    return {"yellow": np.zeros(3), "blue": np.array([0.0, 0.0, geometry.LINK_LENGTHS[0]]),
            "green": green, "red": red}


def hiding_q4(q2, q3, camera, *, steps=1001):
    """The q4 that points link 3 straight away from ``camera``, so that the green sphere (r 0.4)
    hides the red one (r 0.3, 3 m further) in that camera's image.

    Whether joint 4 can point link 3 along the camera's ray depends on ``q2`` and ``q3``: for
    camera 2, ``q3`` near 0 and ``q2`` in about [-0.9, 0] do; check the result with
    ``sim.segmentation()``.

    Parameters
    ----------
    q2, q3 : float, radians
    camera : ivrkit.Camera
    steps : int
        How finely q4 is searched over [-pi/2, pi/2].

    Returns
    -------
    float, radians

    >>> from ivrkit.camera import default_cameras
    >>> round(hiding_q4(-0.5, 0.0, default_cameras()[1]), 2)
    -1.07
    """
    position = np.asarray(camera.position, dtype=float)
    candidates = np.linspace(-np.pi / 2, np.pi / 2, int(steps))
    misalignment = []
    for q4 in candidates:
        green, red = arm_points(np.array([q2, q3, q4]))
        ray = (green - position) / np.linalg.norm(green - position)
        misalignment.append(np.arccos(np.clip(ray @ (red - green) / geometry.LINK_LENGTHS[2], -1, 1)))
    return float(candidates[int(np.argmin(misalignment))])
