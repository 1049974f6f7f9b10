"""Drawing only the rectangles that can show something, against drawing the whole view.

The region path is not bit-identical to the full frame: each rectangle is drawn with its own
projection matrix, and pybullet's TinyRenderer then rounds a pixel whose centre lies on a
triangle's edge the other way now and then (measured: 12 pixels in 1.9 million over 120 views of
five worlds, both robots, both lights, 200-800 px; the depth buffer off by one float32 step
elsewhere). So these tests prove what holds instead, on real renders: nothing is ever drawn
outside the rectangles; inside them, all but a few edge pixels in a hundred thousand are the full
frame's, and the segmentation and depth agree the same way; the same calls give the same pixels;
and the borders and empty views are handled.
"""

import numpy as np
import pytest

from conftest import random_joints
from ivrkit import Sim, World
from ivrkit.camera import default_cameras
from ivrkit.render import (BACKGROUND, CLEAR_BUFFER, CLEAR_SEGMENTATION, FAR, NEAR, Light,
                           corners, draw, load_world, outline, place, pybullet, rectangles,
                           to_drawing)

SEGMENTED = pybullet.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX

#: At most this share of the rectangles' pixels may differ from the full frame (a few edge
#: pixels in a hundred thousand; measured 6e-6), and never more than a handful per view.
DIFFERING_SHARE = 1e-4


def inside(regions, size):
    """``(size, size) bool``: the pixels the rectangles cover."""
    covered = np.zeros((size, size), bool)
    for column, row, end_column, end_row in regions:
        covered[row:end_row, column:end_column] = True
    return covered


def assert_as_the_full_frame(part, full, covered, what):
    """Two :class:`~ivrkit.render.Drawing` of one view, drawn in the rectangles and whole."""
    drawn = np.any(full.image != BACKGROUND, axis=2) | (full.segmentation != CLEAR_SEGMENTATION)
    assert not (drawn & ~covered).any(), f"{what}: the full frame shows something outside"
    assert (part.image[~covered] == BACKGROUND).all()
    assert (part.segmentation[~covered] == CLEAR_SEGMENTATION).all()
    assert (part.buffer[~covered] == CLEAR_BUFFER).all()
    assert (full.buffer[~covered] == CLEAR_BUFFER).all(), "the renderer clears to another depth"
    limit = max(3, DIFFERING_SHARE * covered.sum())
    differ = np.any(part.image != full.image, axis=2)
    assert differ.sum() <= limit, f"{what}: {differ.sum()} of {covered.sum()} pixels differ"
    assert (part.segmentation != full.segmentation).sum() <= limit, what
    # Depth: the same surface, to a few float32 steps, wherever the same body is drawn.
    same = part.segmentation == full.segmentation
    steps = np.abs(part.buffer[same] - full.buffer[same]) / np.spacing(np.float32(1.0))
    assert steps.max() <= 4, f"{what}: depth off by {steps.max()} float32 steps"


@pytest.mark.parametrize("robot", ["coloured", "black"])
@pytest.mark.parametrize("lighting", ["fixed", "varying"])
def test_the_rectangles_draw_the_full_frame(rng, robot, lighting):
    worlds = (World.original(), World.for_student("s1234567", course="ivr-2027"))
    for world, size in zip(worlds, (200, 800) if lighting == "fixed" else (317, 512)):
        with Sim(size, lighting, robot=robot, world=world, parallel_render=False) as sim, \
                Sim(size, lighting, robot=robot, world=world, parallel_render=False,
                    full_frame=True) as whole:
            for q in random_joints(rng, 2):
                seconds = float(rng.uniform(0.0, 20.0))
                for each in (sim, whole):
                    each.set_joints(q)
                    each.step(seconds)
                what = f"{world.name}, {size} px, q={np.round(q, 2)}, t={sim.t:.2f}"
                covered = [inside(regions, size) for regions in sim.regions()]
                for camera, (got, want) in enumerate(zip(sim.render(), whole.render())):
                    assert not (np.any(want != BACKGROUND, axis=2) & ~covered[camera]).any()
                    differ = np.any(got != want, axis=2).sum()
                    assert differ <= max(3, DIFFERING_SHARE * covered[camera].sum()), (
                        f"{what}, camera {camera + 1}: {differ} pixels differ")
                for camera, (masks, expected) in enumerate(zip(sim.segmentation(),
                                                               whole.segmentation())):
                    for name in masks:
                        differ = (masks[name] != expected[name]).sum()
                        assert differ <= max(3, DIFFERING_SHARE * covered[camera].sum()), (
                            f"{what}, camera {camera + 1}, {name}: {differ} pixels differ")


def test_the_renderer_draws_the_rectangles_as_the_full_frame_with_depth(rng):
    client = pybullet.connect(pybullet.DIRECT)
    try:
        bodies = load_world(client, "black")
        shapes = outline(client, bodies)
        light = Light(0.3, 0.5, 0.05, (1.0, -1.0, 2.0))
        for size, q in zip((240, 800), random_joints(rng, 2)):
            place(client, bodies, np.concatenate([q, [0.0], [1.0, 3.0, 7.0, 0, 0, 0, 1],
                                                  [2.0, -4.0, 1.0, 0, 0, 0, 1]]))
            for camera in default_cameras(size):
                view, projection = camera.gl_view_matrix(), camera.gl_projection_matrix(NEAR, FAR)
                regions = rectangles(corners(client, shapes), view, projection, size)
                part = draw(client, size, view, projection, light, SEGMENTED, regions=regions,
                            depth=True)
                full = draw(client, size, view, projection, light, SEGMENTED, depth=True)
                assert_as_the_full_frame(part, full, inside(regions, size),
                                         f"{size} px, q={np.round(q, 2)}")
    finally:
        pybullet.disconnect(client)


def test_full_frame_draws_the_whole_view_as_pybullet_does(rng):
    q = random_joints(rng, 1)[0]
    with Sim(120, full_frame=True, parallel_render=False) as sim, \
            Sim(120, parallel_render=False) as regions:
        for world in (sim, regions):
            world.set_joints(q)
        assert sim.regions() == (None, None) and all(regions.regions())
        client = pybullet.connect(pybullet.DIRECT)
        try:  # the same pose drawn whole by pybullet itself
            bodies = load_world(client, "coloured")
            place(client, bodies, np.concatenate([sim.truth().joints, [0.0],
                                                  sim.truth().target, [0, 0, 0, 1],
                                                  sim.truth().box, [0, 0, 0, 1]]))
            config = sim.config
            light = Light(config.ambient, config.diffuse, config.specular,
                          config.light_direction)
            for got, camera in zip(sim.render(), sim.cameras):
                want = draw(client, 120, camera.gl_view_matrix(),
                            camera.gl_projection_matrix(NEAR, FAR), light).image
                assert np.array_equal(got, want)
        finally:
            pybullet.disconnect(client)


def test_the_same_calls_give_the_same_pixels_whichever_way(rng):
    q = random_joints(rng, 3)
    for parallel in (False, True):
        renders = []
        for _ in range(2):
            with Sim(160, "varying", parallel_render=parallel) as sim:
                for joints in q:
                    sim.command(joints)
                    sim.step(0.3)
                    renders.append(sim.render())
        half = len(renders) // 2
        for first, again in zip(renders[:half], renders[half:]):
            assert all(np.array_equal(a, b) for a, b in zip(first, again))


def test_rectangles_at_the_border_are_clipped_and_drawn_like_the_full_frame():
    size, camera = 96, default_cameras(96)[0]
    view, projection = camera.gl_view_matrix(), camera.gl_projection_matrix(NEAR, FAR)
    client = pybullet.connect(pybullet.DIRECT)
    try:
        bodies = load_world(client, "coloured")
        # The target at the right edge of camera 1's view (+y), the box beyond its top.
        for body, position in ((bodies.target, [0.0, 15.1, 5.5]), (bodies.box, [0, 0, 40.0])):
            pybullet.resetBasePositionAndOrientation(body, position, [0, 0, 0, 1],
                                                     physicsClientId=client)
        ball = np.array([[[x, 15.1 + y, 5.5 + z] for x in (-0.4, 0.4) for y in (-0.4, 0.4)
                          for z in (-0.4, 0.4)]])
        found = rectangles(ball, view, projection, size)
        assert len(found) == 1 and found[0][2] == size, found  # clipped at the right edge
        assert rectangles(ball + [0, 0, 40.0], view, projection, size) == []
        light = Light(0.5, 0.5, 0.05, (1.0, -1.0, 2.0))
        full = draw(client, size, view, projection, light, SEGMENTED, depth=True)
        edge = draw(client, size, view, projection, light, SEGMENTED, regions=found, depth=True)
        inside = np.zeros((size, size), bool)
        inside[found[0][1]:found[0][3], found[0][0]:found[0][2]] = True
        assert (edge.segmentation[inside] == bodies.target).any(), "the target is not drawn"
        # Everything but the target is in the full frame too: compare within the rectangle.
        assert np.abs(edge.image[inside].astype(int) - full.image[inside]).max() <= 1
        nothing = draw(client, size, view, projection, light, SEGMENTED, regions=[], depth=True)
        assert (nothing.image == BACKGROUND).all() and (nothing.buffer == CLEAR_BUFFER).all()
        assert (nothing.segmentation == CLEAR_SEGMENTATION).all()
    finally:
        pybullet.disconnect(client)


def test_a_corner_nearer_than_the_near_plane_asks_for_the_whole_view():
    camera = default_cameras(64)[0]  # at (18, 0, 5.5)
    near = np.array([[[17.5 + x, y, z] for x in (-0.1, 0.1) for y in (-1.0, 1.0)
                      for z in (5.0, 6.0)]])
    assert rectangles(near, camera.gl_view_matrix(), camera.gl_projection_matrix(NEAR, FAR),
                      64) == [(0, 0, 64, 64)]


def test_the_forks_tuples_make_the_same_drawing_as_arrays():
    camera, client = default_cameras(48)[1], pybullet.connect(pybullet.DIRECT)
    try:
        load_world(client, "black")
        buffers = pybullet.getCameraImage(48, 48, camera.gl_view_matrix(),
                                          camera.gl_projection_matrix(NEAR, FAR),
                                          renderer=pybullet.ER_TINY_RENDERER, flags=SEGMENTED,
                                          physicsClientId=client)[2:]
    finally:
        pybullet.disconnect(client)
    arrays = to_drawing(tuple(np.asarray(b) for b in buffers), 48, 48, True, True)
    tuples = to_drawing(tuple(tuple(np.asarray(b).reshape(-1).tolist()) for b in buffers),
                        48, 48, True, True)
    for a, b in zip(arrays, tuples):
        assert a.dtype == b.dtype and np.array_equal(a, b)
    assert np.array_equal(arrays.depth(), tuples.depth())


def test_full_frame_must_be_a_bool():
    with pytest.raises(TypeError, match="full_frame must be True or False, got 'yes'"):
        Sim(32, full_frame="yes")
