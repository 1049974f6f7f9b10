"""The template images for target detection, rendered from the simulator.

The command ``python -m ivrkit templates`` writes them into ``templates/``.

Two templates, as in the report (its ``template-sphere.png`` and ``template-box.png``):
``sphere.png``, the orange target sphere, and ``box.png``, the orange box, each cut from camera 1's
800 px image at t = 7.5 s, when the sphere is 17.5 m from the camera (the middle of its range,
15–20.5 m, over both cameras) and the box 16 m. The arm is turned away (q3 = -π/2, lying along
-x at z = 2.5) so that nothing covers either, and the light is the fixed one. Each crop is
centred on the object's projected centre and leaves a margin of white around it.

The same simulator calls give the same pixels, so running the command again rewrites identical
files; ``tests/test_templates.py`` checks that against the committed ones.

Images of other sizes use these same two files: vision scales them to the image's size.

Loading them is :func:`ivrkit.data.load_templates`; this module renders them (it needs the
simulator, so vision never imports it).

>>> sorted(render_templates())
['box', 'sphere']
"""

import math
from pathlib import Path

import cv2
import numpy as np

from ivrkit import geometry
from ivrkit.data import TEMPLATE_FILES, TEMPLATE_MARGIN, template_directory
from ivrkit.sim import Sim

#: When and how the templates are rendered.
RENDER_TIME = 7.5
RENDER_JOINTS = (0.0, 0.0, -math.pi / 2, 0.0)
IMAGE_SIZE = 800


def render_templates():
    """Render the two template images from the simulator.

    Returns
    -------
    dict of str -> (h, w, 3) uint8, RGB
        ``"sphere"`` and ``"box"``; odd ``h`` and ``w``, the object's centre in the middle pixel.

    >>> templates = render_templates()
    >>> templates["box"].shape[0] > templates["box"].shape[1]     # the box stands upright
    True
    """
    with Sim(image_size=IMAGE_SIZE, lighting="fixed") as sim:
        sim.set_joints(RENDER_JOINTS)
        sim.step(RENDER_TIME)
        image = sim.render()[0]
        camera = sim.cameras[0]
        truth = sim.truth()
    distance_sphere = np.linalg.norm(truth.target - np.asarray(camera.position))
    sphere_half = camera.focal_length * geometry.TARGET_RADIUS / distance_sphere
    box_depth = camera.to_camera(truth.box)[2]
    half_extent = np.asarray(geometry.BOX_SIZE) / 2
    box_half = camera.focal_length * np.array([half_extent[1], half_extent[2]]) / box_depth
    return {"sphere": _crop(image, camera.project(truth.target), (sphere_half, sphere_half)),
            "box": _crop(image, camera.project(truth.box), box_half)}


def _crop(image, centre, half_size):
    """A window of odd size around ``centre`` holding ``half_size`` (u, v) plus the margin."""
    cu, cv = (int(round(c)) for c in centre)
    hu, hv = (int(math.ceil(h)) + TEMPLATE_MARGIN for h in half_size)
    return image[cv - hv:cv + hv + 1, cu - hu:cu + hu + 1].copy()


def write_templates(directory=None):
    """Render the templates and write them as PNG files.

    Parameters
    ----------
    directory : str or Path, optional
        Where to write; the package's template directory by default.

    Returns
    -------
    list of Path
        The files written.

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     [path.name for path in write_templates(folder)]
    ['sphere.png', 'box.png']
    """
    directory = template_directory() if directory is None else Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for name, image in render_templates().items():
        path = directory / TEMPLATE_FILES[name]
        # PNG of fixed compression: the same pixels always give the same bytes.
        ok, data = cv2.imencode(".png", cv2.cvtColor(image, cv2.COLOR_RGB2BGR),
                                [cv2.IMWRITE_PNG_COMPRESSION, 9])
        if not ok:
            raise RuntimeError(f"could not encode the {name} template as PNG")
        path.write_bytes(data.tobytes())
        written.append(path)
    return written


def add_arguments(parser):
    """Options of ``python -m ivrkit templates``.

    >>> import argparse
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> parser.parse_args(["--out", "elsewhere"]).out
    'elsewhere'
    """
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="directory to write sphere.png and box.png into "
                             "(default: the package's templates/)")


def run(args):
    """Render and write the templates; print where they went. Returns the exit code.

    >>> import argparse, tempfile
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     code = run(argparse.Namespace(out=folder))  # doctest: +ELLIPSIS
    /.../sphere.png
    /.../box.png
    >>> code
    0
    """
    for path in write_templates(args.out):
        print(path)
    return 0
