"""observe's two views at once give the same numbers: a thread for the second image's share, or
(vision.look) each image's share done by the process that drew it, the render worker for camera 2.
"""

import numpy as np
import pytest

from ivrkit import Sim, trajectories
from ivrkit.vision import look, observe


def same(x, y):
    return x is y if x is None or y is None else np.array_equal(x, y, equal_nan=True)


def assert_same_observation(got, want, where):
    for name in ("joints", "target", "box"):
        assert same(getattr(got, name), getattr(want, name)), (where, name)
    assert got.spheres.keys() == want.spheres.keys()
    for colour in got.spheres:
        assert same(got.spheres[colour], want.spheres[colour]), (where, colour)
    for view_got, view_want in zip(got.pixels, want.pixels):
        assert view_got.keys() == view_want.keys()
        for key in view_got:
            assert same(view_got[key], view_want[key]), (where, key)


@pytest.mark.parametrize("lighting", ["fixed", "varying"])
def test_the_views_at_once_see_what_they_see_in_turn(lighting):
    with Sim(400, lighting) as sim:
        previous = None
        for tick in range(8):
            sim.command(trajectories.sinusoidal_joints(sim.t))
            sim.step(0.7)
            images = sim.render()
            at_once = observe(images, sim.cameras, previous=previous, parallel=True)
            in_turn = observe(images, sim.cameras, previous=previous, parallel=False)
            assert_same_observation(at_once, in_turn, tick)
            previous = in_turn.joints


@pytest.mark.parametrize("robot, lighting", [("coloured", "fixed"), ("coloured", "varying"),
                                             ("black", "fixed")])
def test_look_sees_with_the_worker_what_observe_sees_in_turn(robot, lighting):
    """The worker's share of camera 2 is computed there; every number is the same as in turn."""
    with Sim(800, lighting, robot=robot, parallel_render=True) as sim, \
            Sim(800, lighting, robot=robot, parallel_render=False) as serial:
        previous = None
        for tick in range(6):
            for world in (sim, serial):
                world.command(trajectories.sinusoidal_joints(world.t))
                world.step(0.9)
            images, seen = look(sim, previous=previous)
            assert sim.render_worker_pid is not None, "look drew camera 2 in the worker"
            serial_images = serial.render()
            for got, want in zip(images, serial_images):
                assert np.array_equal(got, want), tick
            assert_same_observation(seen, observe(serial_images, serial.cameras,
                                                  previous=previous), tick)
            assert_same_observation(look(serial, previous=previous)[1], seen, tick)
            previous = seen.joints


def test_look_checks_its_settings():
    with Sim(64) as sim:
        with pytest.raises(ValueError, match="method must be one of"):
            look(sim, method="guess")
        with pytest.raises(ValueError, match="previous"):
            look(sim, previous=[0.0, 1.0])


def test_parallel_must_be_a_mode():
    with Sim(64) as sim:
        images = sim.render()
    with pytest.raises(ValueError, match=r"parallel must be one of \('auto', True, False\), "
                                         r"got 'yes'"):
        observe(images, sim.cameras, parallel="yes")
