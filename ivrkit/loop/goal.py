"""The loop's goal: the target, or the target pushed out to ``keep_out`` metres from the box.

>>> keep_out([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], 1.0)  # far from the box: unchanged
array([0., 0., 5.])
"""

import numpy as np

from ivrkit.checks import check_array, check_number
from ivrkit.clearance import BOX_HALF_SIZE, box_offset

def keep_out(target, box, distance):
    """Return the target pushed out to at least ``distance`` from the box's surface.

    .. math::

        x_g = \\begin{cases} p & d(p) \\ge r \\\\
              c + r\\,\\dfrac{p - c}{\\|p - c\\|} & \\text{otherwise} \\end{cases}

    with :math:`c` the point of the box nearest the target :math:`p`, :math:`d(p)=\\|p-c\\|`
    and :math:`r` the keep-out ``distance``. The end effector is the one part of the arm the
    null space cannot move away from the box; aiming it at :math:`x_g` lets it give way.

    Parameters
    ----------
    target : (3,) float, m
    box : (3,) float, m
        The box's centre.
    distance : float, >= 0, m

    Returns
    -------
    (3,) float, m

    Raises
    ------
    ValueError
        On wrong shapes, non-finite values or a negative distance.

    >>> keep_out([0.0, 0.0, 1.0], [0.0, 0.0, 0.0], 1.0)  # 0.6 above the lid: out to 1.0
    array([0. , 0. , 1.4])
    """
    return _keep_out(check_array("target", target, (3,)), check_array("box", box, (3,)),
                     check_number("distance", distance, low=0))


def _keep_out(target, box, distance):
    offset = box_offset(target[None, :], box)[0]
    gap = np.linalg.norm(offset)
    if gap >= distance:
        return target
    if gap < 1e-9:  # inside the box: leave along the direction from its centre
        offset = target - box
        gap = np.linalg.norm(offset)
        if gap < 1e-9:
            offset, gap = np.array([0.0, 0.0, 1.0]), 1.0
        return box + offset / gap * (np.abs(offset / gap) @ BOX_HALF_SIZE + distance)
    return target + offset / gap * (distance - gap)
