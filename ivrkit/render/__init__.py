"""Drawing the world's cameras with pybullet's CPU renderer, in this process or in a worker.

pybullet's TinyRenderer draws on one core, so :class:`ivrkit.Sim` draws its two cameras at once
where a second core is free (its :class:`PairRenderer`): camera 2 in a :class:`RenderWorker` (a
process holding a mirror of the world: the same URDFs, the same camera and light), camera 1 in the
Sim's own process. Before each render the worker is sent the pose of everything that moves (every
joint position, the orange sphere's and box's poses) and the ambient light, so its pixels are
bit-identical to the ones the Sim's own client draws (``tests/test_render.py`` compares them).

Each view is drawn only where it can show something: :mod:`~ivrkit.render.regions` projects the
bodies' bounding boxes, and :func:`draw` renders those rectangles alone, each with the off-axis
projection of its part of the frustum, onto the background the renderer clears to (about a tenth
of the pixels; ``full_frame`` draws the whole view).

The modules, in data-flow order: :mod:`~ivrkit.render.scene` (the bodies, their pose, one
camera's image), :mod:`~ivrkit.render.regions` (the rectangles each camera can see something in)
and :mod:`~ivrkit.render.worker` (the worker process, and the switch).

>>> from ivrkit.camera import default_cameras
>>> camera = default_cameras(32)[1]
>>> view, projection = camera.gl_view_matrix(), camera.gl_projection_matrix(NEAR, FAR)
>>> light = Light(ambient=0.5, diffuse=0.5, specular=0.05, direction=(1.0, -1.0, 2.0))
>>> with RenderWorker("coloured", 32, view, projection) as worker:
...     client = pybullet.connect(pybullet.DIRECT)
...     bodies = load_world(client, "coloured")
...     worker.request(pose(client, bodies), light.ambient)
...     (there, _), here = worker.result(), draw(client, 32, view, projection, light).image
...     pybullet.disconnect(client)
>>> there.shape, bool((there == here).all())
((32, 32, 3), True)
"""

from ivrkit.render.scene import (BACKGROUND, BUFFERS, CLEAR_BUFFER, CLEAR_SEGMENTATION, FAR,
                                 NEAR, ROBOTS, Bodies, Drawing, Light, draw, import_pybullet,
                                 load_world, place, pose, pybullet, sub_projection, to_drawing)
from ivrkit.render.regions import corners, outline, rectangles
from ivrkit.render.worker import (PARALLEL_MODES, PARALLEL_VARIABLE, PairRenderer, RenderWorker,
                                  importable, parallel_wanted, serve)

__all__ = ["BACKGROUND", "BUFFERS", "CLEAR_BUFFER", "CLEAR_SEGMENTATION", "FAR", "NEAR",
           "PARALLEL_MODES", "PARALLEL_VARIABLE", "ROBOTS", "Bodies", "Light", "Drawing",
           "PairRenderer", "RenderWorker", "corners", "draw", "import_pybullet", "importable",
           "load_world", "outline", "parallel_wanted", "place", "pose", "pybullet",
           "rectangles", "serve", "sub_projection", "to_drawing"]
