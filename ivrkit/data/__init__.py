"""The kit's resource files, and the functions that find and load them.

``ivrkit/data/urdf/`` holds the robot (coloured, and black for option 4.3), the orange target
sphere and the orange box; ``ivrkit/data/templates/`` the two template images for target
detection (``sphere.png`` and ``box.png``, rendered by ``python -m ivrkit templates``). This
module only reads files: it imports no simulator, so vision can load its templates without
reaching back into :mod:`ivrkit.sim`.

>>> sorted(load_templates())
['box', 'sphere']
>>> load_templates()["sphere"].shape
(29, 29, 3)
"""

import functools
from importlib import resources
from pathlib import Path

import cv2

from ivrkit.checks import check_choice

#: The URDF files, by name: the arm, option 4.3's arm with black joint spheres, the orange
#: target sphere and the orange box.
URDF_NAMES = ("robot", "robot_black", "target_sphere", "box")

#: Template names and the files they live in, in ``ivrkit/data/templates/``.
TEMPLATE_FILES = {"sphere": "sphere.png", "box": "box.png"}

#: White pixels kept around each object's outline in a template, pixels.
TEMPLATE_MARGIN = 3


def urdf_path(name):
    """Path of one of the kit's URDF files.

    Parameters
    ----------
    name : {"robot", "robot_black", "target_sphere", "box"}

    Returns
    -------
    str

    Raises
    ------
    ValueError
        If ``name`` is not one of the kit's URDFs.

    >>> Path(urdf_path("robot")).name
    'robot.urdf'
    """
    check_choice("name", name, URDF_NAMES)
    return str(resources.files("ivrkit") / "data" / "urdf" / f"{name}.urdf")


def template_directory():
    """The package's template directory, ``ivrkit/data/templates`` (the root ``templates/``).

    >>> template_directory().name
    'templates'
    """
    return Path(str(resources.files("ivrkit") / "data" / "templates"))


@functools.lru_cache(maxsize=4)
def _load(directory):
    templates = {}
    for name, filename in TEMPLATE_FILES.items():
        path = Path(directory) / filename
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if image is None:
            raise FileNotFoundError(f"template {name!r} not found at {path}; "
                                    "run `python -m ivrkit templates` to render it")
        image = cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
        image.flags.writeable = False
        templates[name] = image
    return templates


def load_templates(directory=None):
    """Read the template images.

    Parameters
    ----------
    directory : str or Path, optional
        The package's template directory by default.

    Returns
    -------
    dict of str -> (h, w, 3) uint8, RGB, read-only
        ``"sphere"`` and ``"box"``.

    Raises
    ------
    FileNotFoundError
        If a template file is missing.

    >>> {name: image.shape for name, image in load_templates().items()}
    {'sphere': (29, 29, 3), 'box': (31, 19, 3)}
    """
    directory = template_directory() if directory is None else Path(directory)
    return dict(_load(str(directory.resolve())))
