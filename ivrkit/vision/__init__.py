"""Vision: from the two camera images (and the two camera models) to 3-D positions and angles.

Only the RGB images and the :class:`ivrkit.Camera` models go in; never the simulator's truth or
its segmentation masks. The stages are modules of their own, in the order the data moves:

- :mod:`ivrkit.vision.colours` — pixels to colours: hue bands in HSV (:func:`colour_mask`,
  :func:`classify`);
- :mod:`ivrkit.vision.detection` — colours to 2-D: sphere centres from their silhouettes
  (:func:`find_spheres`);
- :mod:`ivrkit.vision.reconstruction` — 2-D to 3-D: the naive orthogonal-camera model and
  pinhole ray triangulation (:func:`triangulate`, :func:`locate_spheres`);
- :mod:`ivrkit.vision.angles` — 3-D to joint angles (:func:`joint_angles`);
- :mod:`ivrkit.vision.matching` — the orange sphere and box told apart by template matching
  (:func:`match_templates`);
- :mod:`ivrkit.vision.target` — the orange sphere and box found and located
  (:func:`find_target`, :func:`locate_target`, :func:`locate_box`);
- :mod:`ivrkit.vision.observe` — all of it for one control tick (:func:`observe`; :func:`look`
  renders a Sim's cameras and observes them, each image's share where it was drawn);
- :mod:`ivrkit.vision.joint1` — option 4.1, joint 1 moving: q1..q4 from the spheres, the two
  branches and continuity (:func:`all_joint_angles`, :func:`estimate_motion`);
- :mod:`ivrkit.vision.silhouette` — option 4.3, black joints: the spheres as discs of the dark
  silhouette, without colour (:func:`find_black_spheres`);
- :mod:`ivrkit.vision.black` — those discs located and named by the chain's geometry
  (:func:`locate_black_spheres`).

Any image size works: the pixel sizes are written for the assignment's 800 px cameras and
scaled by the image's height, :func:`image_scale` (the kit's cameras keep an 80° field of view,
so a sphere's disc grows with the image), and the templates are scaled to it
(:func:`ivrkit.vision.matching.scaled_templates`). An image's size is its ``shape``.

This package lists their public names.

>>> import ivrkit
>>> with ivrkit.Sim(image_size=800) as sim:
...     sim.set_joints([0.0, 0.4, -0.3, 0.6])
...     spheres = locate_spheres(sim.render(), sim.cameras)
>>> joint_angles(spheres).round(2)
array([ 0.4, -0.3,  0.6])
"""

from ivrkit.vision.angles import METHODS, arm_points, closed_form_angles, joint_angles
from ivrkit.vision.black import locate_black_spheres
from ivrkit.vision.colours import (COLOURS, HUE_BANDS, LabelledImage, classify, colour_mask,
                                   image_scale)
from ivrkit.vision.detection import Blob, blob, find_spheres, fit_circle, sphere_centre
from ivrkit.vision.matching import TemplateMatch, match_templates, template_masks
from ivrkit.vision.observe import Observation, look, observe
from ivrkit.vision.reconstruction import (
                                          PARENTS,
                                          intersect_rays,
                                          locate_spheres,
                                          locate_spheres_naive,
                                          naive_reconstruction,
                                          naive_scale,
                                          triangulate,
)
from ivrkit.vision.silhouette import dark_mask, find_black_spheres
from ivrkit.vision.target import find_box, find_target, locate_box, locate_target

__all__ = [
    "COLOURS", "HUE_BANDS", "METHODS", "PARENTS", "Blob", "LabelledImage", "Observation",
    "TemplateMatch", "arm_points", "blob", "classify", "closed_form_angles", "colour_mask",
    "find_box", "find_spheres", "find_target", "fit_circle", "image_scale", "intersect_rays",
    "joint_angles", "locate_box", "locate_spheres", "locate_spheres_naive", "locate_target",
    "look", "match_templates", "naive_reconstruction", "naive_scale", "observe", "sphere_centre",
    "template_masks", "triangulate",
    # options 4.1 (joint 1 moving) and 4.3 (black joints)
    "all_joint_angles", "closed_form_branches", "dark_mask", "estimate_motion",
    "find_black_spheres", "locate_black_spheres", "mirror_branch", "observability",
]

# Option 4.1 fits the kit's SymPy-derived forward kinematics: its names load on first use, so
# that ``import ivrkit.vision`` does not import SymPy.
_JOINT1 = ("all_joint_angles", "closed_form_branches", "estimate_motion", "mirror_branch",
           "observability")


def __getattr__(name):
    if name in _JOINT1:
        from ivrkit.vision import joint1
        return getattr(joint1, name)
    raise AttributeError(f"module 'ivrkit.vision' has no attribute {name!r}")
