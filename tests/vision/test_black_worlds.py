"""Option 4.3 in every student's world: the orange box and target pass in front of the spheres.

Each student's world has a box and target path of its own, so at notebook 09's configurations
the box may stand in front of a sphere in one camera. What the notebook's tests ask of a method
(:func:`ivrkit.coursework.poses.sphere_discs`: a sphere clear of the others and of orange is
found to a pixel; both cameras showing it clear, it is located to 5 cm; a sphere the target or
box touches (or, placed by the chain, whose parent it touches) is not judged) must hold for the kit's reference in every world, and still judge
most spheres. Every disc found lies on a sphere, or beside the orange: a dark piece the box
cuts off (link 1's end, s9000004 camera 2) may be a sphere behind it, and one image cannot
tell the two apart. Real renders, judged against the
simulator's truth and segmentation.
"""

import numpy as np
import pytest

import ivrkit
from ivrkit import geometry, vision
from ivrkit.coursework.poses import fair_to_locate, sphere_discs
from ivrkit.world import World

# Worlds where the box hides part of a sphere at these configurations (s9000004, s9000006,
# s9000008), others, and the original.
WORLDS = ("s9000001", "s9000002", "s9000003", "s9000004", "s9000005", "s9000006", "s9000007",
          "s9000008", "s9000009", "s7654321", "s1234567", None)
# Notebook 09's visible configurations, at t = 0 and a few seconds on (the box moves).
CONFIGURATIONS = ([0.0, 0.5, -0.4, 0.9], [0.0, -0.9, 0.3, -1.2], [0.0, 0.31, 0.19, -0.79],
                  [0.0, -0.71, -0.19, 0.17])
TIMES = (0.0, 3.0)


def _scenes(student):
    world = World.original() if student is None else World.for_student(student, course="ivr")
    with ivrkit.Sim(world=world, image_size=800, robot="black") as sim:
        for q in CONFIGURATIONS:
            for t in TIMES:
                sim.set_joints(q)
                sim.step(t - sim.t if t > sim.t else 0.0)
                truth, masks = sim.truth(), sim.segmentation()
                yield q, truth, sim.render(), sim.cameras, sphere_discs(truth, sim.cameras, masks), masks


def _beside_orange(disc, masks):
    """Whether the target or the box shows on the ring 2 px outside ``disc`` (u, v, r px):
    a dark piece the orange cuts off (a link's end, say) may be a sphere behind it, and from
    the pixels the two cannot be told apart."""
    orange = masks["target"] | masks["box"]
    angles = np.linspace(0.0, 2 * np.pi, 48, endpoint=False)
    u = np.rint(disc[0] + (disc[2] + 2) * np.cos(angles)).astype(int)
    v = np.rint(disc[1] + (disc[2] + 2) * np.sin(angles)).astype(int)
    inside = (u >= 0) & (v >= 0) & (u < orange.shape[1]) & (v < orange.shape[0])
    return bool(orange[v[inside], u[inside]].any())


@pytest.mark.parametrize("student", WORLDS)
def test_every_clear_sphere_is_found_and_located_in_every_world(student):
    judged = total = 0
    for q, truth, images, cameras, where, masks in _scenes(student):
        for k, image in enumerate(images):
            discs = vision.find_black_spheres(image)
            assert len(discs) <= 4, f"world {student}, q = {q}, camera {k + 1}: {len(discs)} discs"
            for disc in discs:
                assert any(np.linalg.norm(disc[:2] - d.uv) < d.radius for d in where[k].values()) \
                    or _beside_orange(disc, masks[k]), \
                    f"world {student}, q = {q}, camera {k + 1}: the disc {np.round(disc, 1)} lies on no sphere and beside no orange"
            for colour, d in where[k].items():
                total += 1
                if not d.clear:
                    continue
                judged += 1
                error = np.linalg.norm(discs[:, :2] - d.uv, axis=1)
                nearest = discs[np.argmin(error)] if len(discs) else None
                assert len(discs) and error.min() < 1.0 and abs(nearest[2] - d.radius) < 1.0, (
                    f"world {student}, t = {truth.t:.1f}, q = {q}, camera {k + 1}: {colour} is "
                    f"{np.round([*d.uv, d.radius], 1)} ({d.orange:.0%} behind orange), found "
                    f"{None if nearest is None else np.round(nearest, 1)}; expected within 1 px")
        located = vision.locate_black_spheres(images, cameras)
        for colour in geometry.SPHERE_COLOURS:
            if not fair_to_locate(where, colour):
                continue
            clear = all(where[k][colour].clear for k in (0, 1))
            if located[colour] is None:
                assert not clear, f"world {student}, q = {q}: {colour} clear in both cameras, not located"
                continue
            error, limit = np.linalg.norm(located[colour] - truth.spheres[colour]), 0.05 if clear else 0.15
            assert error <= limit, f"world {student}, q = {q}: {colour} {error:.3f} m off, expected <= {limit} m"
    assert judged >= total / 2, f"world {student}: only {judged} of {total} sphere views judged"
