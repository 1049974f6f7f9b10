"""The README's figure: both cameras' views with what the kit's vision found in them.

Run from the repository's root, in the environment that ``pip install -r environment.txt`` made::

    python docs/figure.py            # writes docs/kit.png

It renders the report's world (``World.original()``) at one arm pose, finds the joint spheres,
the orange target and the box in each 800 px image with ``ivrkit.vision``, and draws them with
``ivrkit.plots.show_detections`` (open circles: what vision found; black crosses: the
simulator's true projections). The same calls give the same pixels on the same machine, so the
PNG changes only when the kit's rendering or vision (or matplotlib) does.
"""

import sys
from pathlib import Path

import matplotlib.pyplot as plt

import ivrkit
from ivrkit import plots, vision

#: The arm's pose (radians) and the simulated time (seconds) of the picture.
POSE = (0.0, 0.5, 0.6, 0.8)
TIME = 20.0


def main(out="docs/kit.png"):
    """Render, detect and draw; write the PNG to ``out``."""
    with ivrkit.Sim(image_size=800) as sim:
        sim.step(TIME)
        sim.set_joints(POSE)
        images, truth, cameras = sim.render(), sim.truth(), sim.cameras
    found = []
    for image in images:
        parts = dict(vision.find_spheres(image))
        parts["target"] = vision.find_target(image)
        parts["box"] = vision.find_box(image)
        found.append(parts)
    points = {**truth.spheres, "target": truth.target, "box": truth.box}
    projected = [{name: camera.project(p) for name, p in points.items()} for camera in cameras]
    figure, axes = plt.subplots(1, 2, figsize=(9, 4.4))
    plots.show_detections(images, found, truth=projected, axes=axes, zoom=(150, 650, 150, 600))
    figure.suptitle("ivrkit: the two cameras, and what vision found in each", fontsize=11)
    figure.tight_layout()
    figure.savefig(out, dpi=80)
    print(f"wrote {out} ({Path(out).stat().st_size / 1024:.0f} KB)")


if __name__ == "__main__":
    main(*sys.argv[1:])
